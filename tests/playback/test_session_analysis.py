"""The session analysis of a hand-built bag with known errors, torques, forces,
segments and safety events gives the known figures — in any chunking, from
MCAP and SQLite, with log times unlike the stamps (as ``ros2 bag record``)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from rehab_analysis.bag_analysis import AnalysisError, analyze_bag, load_and_analyze, run_analysis
from rehab_tools import cli

from .helpers import QD, N, write_known_session

AFTER = 1.5


@pytest.fixture(scope="module")
def result(known_bag):
    return analyze_bag(known_bag, after_s=AFTER)


def test_foundation_indices(result):
    assert result["samples"] == N and result["joints"] == ["hip", "knee"]
    assert result["duration_s"] == pytest.approx((N - 1) * 1e-3, abs=1e-12)
    assert result["t0_s"] == pytest.approx(2.0)
    # the known session's states carry the torque of the step they start (the plant's carry the
    # previous step's): the applied torque of sample k is the effort of state k + 1
    assert result["torque_source"] == "/joint_states effort (applied)"
    assert result["torque_samples"] == {"hip": N - 1, "knee": N - 1}
    hip, knee = result["per_joint"]["hip"], result["per_joint"]["knee"]
    # hip: e = 1/128 for k < 1000, -1/64 after
    assert hip["mae_rad"] == 1 / 64
    assert hip["sae_rad"] == 1000 / 128 + 1000 / 64
    assert hip["rms_rad"] == pytest.approx(math.sqrt((1000 / 128**2 + 1000 / 64**2) / N), rel=1e-14)
    assert hip["mae_after_rad"] == 1 / 64
    assert knee["mae_rad"] == 1 / 256 and knee["rms_rad"] == pytest.approx(1 / 256, rel=1e-14)
    # robot torque: hip 10 -> 20 N m at k = 1499 (the effort of state 1500), knee -5 N m
    assert hip["mat_nm"] == 20.0 and knee["mat_nm"] == 5.0
    assert hip["mart_nm_s"] == pytest.approx(10_000.0, rel=1e-9)
    assert hip["mart_0p1s_nm_s"] == pytest.approx(100.0, rel=1e-12)
    assert knee["mart_nm_s"] == 0.0 and knee["mart_0p1s_nm_s"] == 0.0
    assert result["faults"] == 1


def test_rom_torques_and_work(result):
    hip, knee = result["per_joint"]["hip"], result["per_joint"]["knee"]
    assert hip["rom_min_rad"] == 1 / 128
    assert hip["rom_max_rad"] == QD[-1, 0] - 1 / 64
    assert knee["rom_max_rad"] == 1 / 256 and knee["rom_min_rad"] == QD[-1, 1] + 1 / 256
    assert hip["rom_rad"] == pytest.approx(hip["rom_max_rad"] - hip["rom_min_rad"])
    assert hip["velocity_peak_rad_s"] == 0.5 and knee["velocity_peak_rad_s"] == 0.25
    assert hip["patient_torque_peak_nm"] == 3.0 and knee["patient_torque_rms_nm"] == pytest.approx(1.0)
    tq = result["torques"]
    assert tq["hip"]["command"]["peak_nm"] == 20.0 and tq["hip"]["command"]["samples"] == N
    assert tq["hip"]["applied"]["mean_nm"] == pytest.approx((1500 * 10 + 500 * 20) / N)
    assert tq["hip"]["patient"]["rms_nm"] == pytest.approx(3.0)
    assert tq["hip"]["patient_estimated"]["peak_nm"] == 2.5
    assert tq["hip"]["robot_interaction"]["peak_nm"] == 17.0
    # work = sum tau * qdot * dt over the 1999 steps after the first sample
    assert tq["hip"]["robot_work_j"] == pytest.approx(1499 * 10 * 0.5e-3 + 500 * 20 * 0.5e-3, rel=1e-12)
    assert tq["knee"]["robot_work_j"] == pytest.approx(1999 * 5 * 0.25e-3, rel=1e-12)
    assert tq["hip"]["patient_work_j"] == pytest.approx(1999 * 3 * 0.5e-3, rel=1e-12)
    assert tq["knee"]["patient_work_j"] == pytest.approx(1999 * 1 * 0.25e-3, rel=1e-12)


def test_forces_and_interaction(result):
    pedal = result["forces"]["/rehab/wrench/pedal"]
    assert pedal["samples"] == N
    assert pedal["force_peak_n"] == 100.0
    assert pedal["force_mean_n"] == pytest.approx((1500 * 50 + 500 * 100) / N)
    assert pedal["force_axis_peak_n"] == [60.0, 0.0, 80.0]
    inter = result["interaction"]
    assert inter["measured_force_peak_n"] == 109.0
    assert inter["measured_force_mean_n"] == pytest.approx(104.5)
    assert inter["static_force_mean_n"] == 120.0
    assert inter["voluntary_force_peak_n"] == pytest.approx(5.0)
    assert inter["share"] == {"none": 0.0, "assist": 0.25, "resist": 0.75}


def test_safety_deadline_misses_and_diagnostics(result):
    s = result["safety"]
    assert s["messages"] == N // 100
    assert s["deadline_misses"] == 7 and s["saturations"] == 3
    assert s["safe_holds"] == 1 and s["estops"] == 0
    assert [(round(e["t_s"], 6), e["state"], e["reason"], e["latched"]) for e in s["events"]] == [
        (1.2, "safe_hold", "watchdog", True), (1.3, "ok", "", False)]
    assert s["sources"]["plant"]["saturated_joints"] == ["hip"]
    d = result["diagnostics"]
    assert (d["messages"], d["errors"], d["warnings"]) == (4, 1, 2)
    assert d["by_name"][0]["name"] == "plant: watchdog"
    assert d["by_name"][1]["count"] == 2
    assert result["pstil"]["share"]["large"] == pytest.approx(0.1)
    assert result["pstil"]["rho_max_peak"] == 0.9


def _labels(result, kind):
    return [(s["label"], s["samples"]) for s in result["segments"][kind]["segments"]]


def test_segments(result):
    seg = result["segments"]
    assert _labels(result, "method") == [("lspb", 1000), ("linear", 1000)]
    lspb, linear = seg["method"]["by_label"]["lspb"], seg["method"]["by_label"]["linear"]
    assert lspb["per_joint"]["hip"]["mae_rad"] == 1 / 128 and linear["per_joint"]["hip"]["mae_rad"] == 1 / 64
    assert lspb["per_joint"]["hip"]["mat_nm"] == 10.0 and linear["per_joint"]["hip"]["mat_nm"] == 20.0
    assert linear["start_s"] == pytest.approx(1.0) and linear["duration_s"] == pytest.approx(1.0)
    assert lspb["per_joint"]["hip"]["sae_rad"] == 1000 / 128
    assert _labels(result, "repetition") == [(f"known #{r}", 500) for r in range(4)]
    assert _labels(result, "law") == [("pd", 1000), ("impedance", 1000)]
    assert _labels(result, "mode") == [("passive / pd", 1000), ("active_assistive / impedance", 1000)]
    assert _labels(result, "disturbance") == [("none", 600), ("large", 200), ("none", 1200)]
    dist = seg["disturbance"]["by_label"]
    assert dist["none"]["segments"] == 2 and dist["none"]["samples"] == 1800
    assert dist["large"]["per_joint"]["hip"]["mae_rad"] == 1 / 128
    assert _labels(result, "safety") == [("ok", 1200), ("safe_hold", 100), ("ok", 700)]
    # the plant's episodes: tremor from 2.3 s for 0.2 s of plant time = samples 300..499
    assert _labels(result, "episode") == [("undisturbed", 300), ("tremor", 200), ("undisturbed", 1500)]
    assert seg["episode"]["by_label"]["tremor"]["per_joint"]["hip"]["mae_rad"] == 1 / 128
    assert result["episodes"][0]["kind"] == "tremor" and result["episodes"][0]["size_nm"] == 1.5
    assert result["missing"] == []


def test_chunking_and_log_times_do_not_change_the_result(known_bag, result, tmp_path):
    small = run_analysis(known_bag, AFTER, chunk_messages=37).result
    shifted_bag = tmp_path / "record_like"
    # log times are wall-clock receive times, far from the stamps, as `ros2 bag record` writes them
    write_known_session(shifted_bag, log_offset_ns=1_765_000_000_000_000_000)
    shifted = analyze_bag(shifted_bag, AFTER)
    for other in (small, shifted):
        for key in ("samples", "per_joint", "torques", "forces", "interaction", "safety", "segments", "pstil"):
            assert _close(other[key], result[key]), key


def test_sqlite_bag_gives_the_same(result, tmp_path):
    bag = tmp_path / "sqlite"
    write_known_session(bag, storage="sqlite3")
    got = analyze_bag(bag, AFTER)
    assert got["storage"] == "sqlite3" and result["storage"] == "mcap"
    for key in ("per_joint", "torques", "forces", "safety", "segments"):
        assert _close(got[key], result[key]), key


def test_foundation_in_memory_path_agrees(known_bag, result):
    mem = load_and_analyze(known_bag, AFTER)
    for j in ("hip", "knee"):
        for key in ("mae_rad", "sae_rad", "rms_rad", "mae_after_rad", "mat_nm", "mart_nm_s", "mart_0p1s_nm_s"):
            assert mem["per_joint"][j][key] == pytest.approx(result["per_joint"][j][key], rel=1e-12), (j, key)


def test_a_bag_with_only_joint_states_says_what_it_lacks(tmp_path, capsys):
    bag = tmp_path / "states_only"
    write_known_session(bag, topics={"/joint_states"})
    with pytest.raises(AnalysisError, match="no /rehab/reference topic"):
        analyze_bag(bag)  # the foundation's contract (rehab up)
    res = analyze_bag(bag, require_reference=False)
    assert res["samples"] == N and res["torque_source"] == "/joint_states effort (applied)"
    assert res["per_joint"]["hip"]["mae_rad"] is None
    assert res["per_joint"]["hip"]["mat_nm"] == 20.0  # JointState.effort
    assert res["per_joint"]["hip"]["rom_min_rad"] == 1 / 128
    needs = {m["needs"].split()[0] for m in res["missing"]}
    assert {"/rehab/reference", "/rehab/command", "/rehab/safety", "/rehab/wrench/*", "/rehab/pstil"} <= needs
    assert cli.main(["analyze", str(bag)]) == 0
    out = capsys.readouterr().out
    assert "this bag lacks the topics for:" in out and "needs /rehab/reference" in out
    assert cli.main(["analyze", str(bag), "--strict"]) == 3
    capsys.readouterr()
    assert cli.main(["analyze", str(bag), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["missing"]


def test_cli_analyze_prints_every_section(known_bag, capsys):
    assert cli.main(["analyze", str(known_bag), "--after", str(AFTER), "--segments"]) == 0
    out = capsys.readouterr().out
    for text in ("MAE [rad]", "range of motion", "patient peak", "/rehab/wrench/pedal", "deadline misses 7",
                 "safe_hold (latched): watchdog", "by interpolation method", "by disturbance level", "large"):
        assert text in out, text
    assert cli.main(["analyze", str(known_bag), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["per_joint"]["hip"]["mae_rad"] == 1 / 64


def test_sample_bag(sample):
    res = analyze_bag(sample, after_s=1.0)
    assert res["samples"] == res["topics"]["/joint_states"] > 1000
    assert res["faults"] == 0 and res["safety"]["deadline_misses"] == 0
    assert res["forces"]["/rehab/wrench/pedal"]["samples"] == res["samples"]
    for j in res["joints"]:
        pj = res["per_joint"][j]
        assert pj["mae_rad"] < 0.5 and pj["rom_rad"] > 0.1 and pj["patient_torque_peak_nm"] > 0


def _close(a, b) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_close(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(_close(x, y) for x, y in zip(a, b, strict=False))
    if isinstance(a, float) and isinstance(b, float):
        return a == pytest.approx(b, rel=1e-9, abs=1e-12)
    return a == b or (isinstance(a, float) and np.isnan(a) and np.isnan(b))


def test_a_reference_off_the_state_stamps(tmp_path):
    """Strict (rehab up): an error. rehab analyze: the states analysed, the reason listed."""
    from rehab_bag.typestore import rehab_typestore
    from rehab_bag.writer import SessionBagWriter

    T = rehab_typestore().types
    bag = tmp_path / "off_stamps"

    def hdr(ns):
        return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
                                        frame_id="")

    with SessionBagWriter(bag) as w:
        w.add_topic("/joint_states", "sensor_msgs/msg/JointState")
        w.add_topic("/rehab/reference", "rehab_msgs/msg/Reference")
        for i in range(200):
            ns = 10**9 + i * 10**6
            w.write("/joint_states", ns, T["sensor_msgs/msg/JointState"](
                header=hdr(ns), name=["a"], position=np.array([i / 256]), velocity=np.zeros(1), effort=np.ones(1)))
            w.write("/rehab/reference", ns + 500_000, T["rehab_msgs/msg/Reference"](
                header=hdr(ns + 500_000), step=i, name=["a"], position=np.zeros(1), velocity=np.zeros(1),
                acceleration=np.zeros(1), method=0, plan_id="", repetition=0))
    with pytest.raises(AnalysisError, match="no /rehab/reference stamp equals a /joint_states stamp"):
        analyze_bag(bag)
    res = analyze_bag(bag, require_reference=False)
    assert res["samples"] == 200 and res["per_joint"]["a"]["mae_rad"] is None
    assert res["per_joint"]["a"]["rom_max_rad"] == 199 / 256 and res["per_joint"]["a"]["mat_nm"] == 1.0
    assert any("no /rehab/reference stamp equals" in m["why"] for m in res["missing"])
