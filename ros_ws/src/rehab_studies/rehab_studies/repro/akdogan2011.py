"""rehab repro akdogan2011: Physiotherobot's exercise modes under the HMI's rules.

(Over 400 lines: one paper's six experiments, each a short function of its
section with the figures it needs, then their claims, the report and the
isotonic claim map; split by experiment, one reading of the paper would be
scattered over six files that always change together.)

Every experiment runs the HMI's exercise session, the controller core and the
plant simulation (Physiotherobot + the patient's leg from Winter's table, the
simulated patient or therapist, the thigh and calf sensors) in-process, in the
lockstep graph's order (rehab_tools.exercise_sim): the same cores as the nodes
of ``rehab session start``. Subject: the paper's 80 kg, 180 cm, 0.55 m calf.

- passive: knee 20 -> 80 deg at 20 deg/s (section 5.1, Fig. 9);
- isometric: 4 kg at 57.6 deg (section 5.2, Fig. 10, eqs. 15-16);
- isotonic: knee, four levels x three speeds (16, 32, 48 deg/s), a patient
  moving through the ROM at that speed (section 5.3, Table 8);
- isokinetic: knee 20 deg/s, hip 30 deg/s (section 5.4, Figs. 11-12);
- active assistive: knee ROM 60 deg, the patient reaching only 40 deg
  (section 5.5, Fig. 13);
- robototherapy: teaching by the therapist's hand, the stored teaching chosen
  by patient weight from the database, direct therapy (replay) and reactive
  therapy against a resisting patient (section 5.6).

The paper's numbers come from healthy subjects on the real robot; the
simulated patients are ours (rehab_hw_sim.core.patient_motion). Each claim is
reported as it comes out; Medium and High isotonic cells are reported, not
judged (their Md and Kd rank in opposite orders, docs/papers.md).
"""
from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

STUDY = "akdogan2011"
SPEEDS = {"slow": 16.0, "moderate": 32.0, "fast": 48.0}
LEVELS = ("low", "medium", "high", "very_high")
# Table 8 (knee, peak resisting force N): (extension, flexion) per level and speed
TABLE8 = {
    "low": {"slow": ("8-10", "17-20"), "moderate": ("10-13", "20-22"), "fast": ("15-20", "30")},
    "medium": {"slow": ("10-15", "23-26"), "moderate": ("21", "30"), "fast": ("20-25", "40")},
    "high": {"slow": ("11-18", "30-45"), "moderate": ("26-27", "40-42"), "fast": ("30-35", "50")},
    "very_high": {"slow": ("23-36", "40-50"), "moderate": ("27", "50-55"), "fast": ("40-45", "55-60")},
}
PAPER_ISOMETRIC_N = 33.07
ROM_TOL_DEG = 0.5          # the limb may pass the ROM by the PID's tracking error, at most this
ISOKINETIC_BAND_DEG_S = (-1.5, 4.0)   # the paper's hip: 31-34 deg/s at 30 deg/s
REINIT_TOL_DEG = 2.0       # re-initialised: back at the taught start within this


def add_arguments(parser) -> None:
    parser.add_argument("--quick", action="store_true", help="isotonic: only the slow and fast speeds")


def _subject(tone: int, pid: str = "S2", mass: float = 80.0):
    from rehab_hmi.core.profile import make_profile

    return make_profile(mass_kg=mass, height_m=1.80, age_years=23, muscle_tone=tone, calf_length_m=0.55,
                        patient_id=pid)


def exp_passive(rules) -> dict[str, Any]:
    import numpy as np

    from rehab_hmi.core.exercise_plan import ExerciseRequest
    from rehab_tools.exercise_sim import simulate

    res = simulate(rules, _subject(0), ExerciseRequest("passive", "knee_flexion", rom_deg=(20, 80), speed_deg_s=20,
                                                       repetitions=2), {}, 40)
    r = res.results
    a = res.session.arrays()
    moving = a["phase"] == "moving"
    ref_speed = np.degrees(np.abs(np.diff(a["qd"]) / 0.001)).max()
    return {"rom_deg": [20, 80], "speed_deg_s": 20, "repetitions": r["repetitions"],
            "max_tracking_error_deg": r["metrics"]["max_tracking_error_deg"],
            "limb_rom_deg": [r["rom_min_deg"], r["rom_max_deg"]],
            "limb_beyond_rom_deg": r["metrics"]["beyond_rom_deg"],
            "reference_beyond_rom_deg": float(max(0.0, np.degrees(a["qd"][moving]).max() - 80,
                                                  20 - np.degrees(a["qd"][moving]).min())),
            "reference_peak_speed_deg_s": float(ref_speed), "outcome": r["metrics"]["outcome"]}


def exp_isometric(rules) -> dict[str, Any]:
    from rehab_hmi.core.exercise_plan import ExerciseRequest
    from rehab_tools.exercise_sim import simulate

    scen = {"patient": {"behaviour": "hold", "joint": "knee_flexion", "rom_deg": [20, 57.6], "speed_deg_s": 20,
                        "kp_nm_rad": 1500, "kd_nm_s_rad": 40, "ki_nm_rad_s": 3000}}
    res = simulate(rules, _subject(4), ExerciseRequest("isometric", "knee_flexion", rom_deg=(20, 57.6), load_kg=4,
                                                       repetitions=1), scen, 40)
    m = res.results["metrics"]
    return {"load_kg": 4, "angle_deg": 57.6, "calf_m": 0.55, "formula_force_n": m.get("load_force_n"),
            "paper_force_n": PAPER_ISOMETRIC_N, "measured_mean_force_n": m.get("mean_force_n"),
            "angle_change_during_load_deg": m.get("angle_change_deg"),
            "load_torque_nm": res.spec.load_torque_nm, "outcome": m["outcome"],
            "phases": [f"{p['t']:.2f} s {p['phase']}" for p in m["phases"]]}


ISOTONIC_FORCE_LIMIT_N = 300.0


def isotonic_rules(rules):
    """The rules with the knee's safety force limit raised from 150 N to
    ISOTONIC_FORCE_LIMIT_N, so that every isotonic cell completes its stroke
    (with 150 N the Very high / fast cell stops at the limit, as the
    supervisor must)."""
    import copy

    from rehab_hmi.core.rules import RuleBook

    raised = RuleBook(copy.deepcopy(rules.data), rules.source + " (knee force limit raised for the sweep)")
    raised.data["safety"]["limits"]["knee_flexion"]["force_n"] = ISOTONIC_FORCE_LIMIT_N
    return raised


def isotonic_cell(rules, level: str, name: str, speed: float) -> dict[str, Any]:
    """One level x speed of Table 8 (``rules`` from :func:`isotonic_rules`)."""
    from rehab_hmi.core.exercise_plan import ExerciseRequest
    from rehab_tools.exercise_sim import simulate

    scen = {"patient": {"behaviour": "move", "joint": "knee_flexion", "rom_deg": [20, 80], "speed_deg_s": speed,
                        "repetitions": 1, "gravity_support": 0.0}}
    res = simulate(rules, _subject(4), ExerciseRequest("isotonic", "knee_flexion", level=level, rom_deg=(20, 80),
                                                       speed_deg_s=speed, repetitions=1), scen, 30)
    m = res.results["metrics"]
    return {"speed_deg_s": speed, "flexion_peak_n": m["peak_force_positive_motion_n"],
            "extension_peak_n": m["peak_force_negative_motion_n"],
            "paper_extension_n": TABLE8[level][name][0], "paper_flexion_n": TABLE8[level][name][1],
            "outcome": m["outcome"], "stops": [s.as_dict() for s in res.session.supervisor.history]}


def isotonic_table(cells: dict[str, dict[str, Any]]) -> dict[str, Any]:
    return {"rom_deg": [20, 80], "force_limit_n": ISOTONIC_FORCE_LIMIT_N, "note": "flexion = the knee angle increasing (the calf lowering); peak of the "
            "force at the calf sensor while the limb moves faster than 0.3 x the set speed", "cells": cells}


def exp_isokinetic(rules) -> dict[str, Any]:
    from rehab_hmi.core.exercise_plan import ExerciseRequest
    from rehab_tools.exercise_sim import simulate

    out = {}
    for mv, sp, rom, push in (("knee_flexion", 20.0, (20, 80), 20.0), ("hip_flexion", 30.0, (0, 40), 40.0)):
        scen = {"patient": {"behaviour": "push", "joint": mv, "rom_deg": list(rom), "repetitions": 1,
                            "gravity_support": 1.0, "push_nm": push}}
        res = simulate(rules, _subject(4), ExerciseRequest("isokinetic", mv, rom_deg=rom, speed_deg_s=sp,
                                                           repetitions=1), scen, 30)
        m = res.results["metrics"]
        out[mv] = {"set_speed_deg_s": sp, "patient_push_nm": push, "holding_s": m.get("holding_s", 0.0),
                   "speed_p5_deg_s": m.get("holding_speed_p5_deg_s"), "speed_p95_deg_s": m.get("holding_speed_p95_deg_s"),
                   "speed_min_deg_s": m.get("holding_speed_min_deg_s"),
                   "speed_max_deg_s": m.get("holding_speed_max_deg_s"), "outcome": m["outcome"],
                   "stops": [s.as_dict() for s in res.session.supervisor.history],
                   "paper": "knee: speed held at 20 deg/s (Fig. 11); hip: 31-34 deg/s at 30 deg/s (Fig. 12)"}
    return out


def exp_active_assistive(rules) -> dict[str, Any]:
    import numpy as np

    from rehab_hmi.core.exercise_plan import ExerciseRequest
    from rehab_tools.exercise_sim import simulate

    scen = {"patient": {"behaviour": "reach", "joint": "knee_flexion", "rom_deg": [0, 60], "reach_deg": 40,
                        "speed_deg_s": 15, "gravity_support": 0.0, "kp_nm_rad": 300}}
    res = simulate(rules, _subject(2), ExerciseRequest("active_assistive", "knee_flexion", rom_deg=(0, 60),
                                                       repetitions=1), scen, 30)
    r = res.results
    a = res.session.arrays()
    sw = r["metrics"].get("switch")
    push, t = a["push"], a["t"]
    thr = rules.exercise("active_assistive")["assist_after_force_n"]
    pushed = np.flatnonzero(push >= thr)
    crossing = None
    if pushed.size:
        after = np.flatnonzero(push[pushed[0]:] < 0)
        if after.size:
            crossing = float(t[pushed[0] + after[0]])
    return {"rom_deg": [0, 60], "patient_reach_deg": 40, "switch": sw, "first_zero_crossing_t_s": crossing,
            "rom_reached_deg": r["rom_max_deg"], "final_deg": float(np.degrees(a["q"][-1])),
            "repetitions": r["repetitions"], "outcome": r["metrics"]["outcome"]}


def exp_robototherapy(rules, db_path: Path) -> dict[str, Any]:
    import numpy as np

    from rehab_hmi.core.database import Database
    from rehab_hmi.core.exercise_plan import ExerciseRequest
    from rehab_tools.exercise_sim import simulate

    out: dict[str, Any] = {}
    teacher = _subject(0, "T80", 80.0)
    with Database(db_path) as db:
        db.add_patient(teacher)
        sid = db.start_session(teacher.patient_id, "teach", "knee_flexion", {})
        th = {"therapist": {"joint": "knee_flexion", "rom_deg": [20, 70], "speed_deg_s": 20, "repetitions": 2}}
        res = simulate(rules, teacher, ExerciseRequest("teach", "knee_flexion", rom_deg=(20, 70), duration_s=12.5),
                       th, 30)
        rec = res.session.teaching_record()
        tid = db.add_teaching(teacher.patient_id, sid, "knee_flexion", teacher.mass_kg,
                              {k: rec[k] for k in ("t", "q_deg", "f_n")}, rec["max_force_n"], rec["min_position_deg"],
                              rec["max_position_deg"])
        db.finish_session(sid, "completed", results=res.results)
        out["teach"] = {"teaching_id": tid, "max_force_n": rec["max_force_n"],
                        "position_range_deg": [rec["min_position_deg"], rec["max_position_deg"]],
                        "samples": len(rec["t"]), "duration_s": rec["t"][-1]}
        # a second patient of 78 kg: the rule base picks the stored teaching by weight
        patient = _subject(0, "P78", 78.0)
        db.add_patient(patient)
        band = rules.data["robototherapy"]["teaching_weight_band_kg"]
        chosen = db.choose_teaching("knee_flexion", patient.patient_id, patient.mass_kg, band)
        heavy = db.choose_teaching("knee_flexion", "nobody", 100.0, band)
        out["choice"] = {"patient_kg": patient.mass_kg, "chosen_teaching": chosen.id if chosen else None,
                         "teacher_kg": chosen.patient_mass_kg if chosen else None, "band_kg": band,
                         "for_a_100_kg_patient": heavy.id if heavy else None}
    taught = chosen.data if chosen else rec
    rep = simulate(rules, patient, ExerciseRequest("replay", "knee_flexion", rom_deg=(20, 70), repetitions=1), {}, 40,
                   teaching=taught, taught_max_force_n=chosen.max_force_n if chosen else None)
    out["replay"] = {"max_error_vs_taught_deg": rep.results["metrics"].get("max_tracking_error_deg"),
                     "outcome": rep.results["metrics"]["outcome"]}
    resisting = _subject(2, "P78r", 78.0)
    scen = {"patient": {"behaviour": "resist", "joint": "knee_flexion", "resist_onset_s": 1.5, "resist_ramp_s": 1.0,
                        "resist_stiffness_nm_rad": 400, "max_torque_nm": 100,
                            "resist_direction": 1.0}}
    rea = simulate(rules, resisting, ExerciseRequest("reactive", "knee_flexion", rom_deg=(20, 70), repetitions=1),
                   scen, 40, teaching=taught, taught_max_force_n=chosen.max_force_n if chosen else None)
    a = rea.session.arrays()
    stops = [s.as_dict() for s in rea.session.supervisor.history]
    out["reactive"] = {"events": rea.session.events, "stops": stops,
                       "taught_force_limit_n": rea.session.taught_force_limit,
                       "final_deg": float(np.degrees(a["q"][-1])), "taught_start_deg": float(taught["q_deg"][0]),
                       "outcome": rea.results["metrics"]["outcome"],
                       "phases": [p["phase"] for p in rea.results["metrics"]["phases"]]}
    return out


def evaluate(r: dict[str, Any]) -> dict[str, bool]:
    c: dict[str, bool] = {}
    p = r["passive"]
    c["passive: ROM never exceeded (reference never beyond it, limb within 0.5 deg)"] = bool(
        p["reference_beyond_rom_deg"] <= 1e-9 and p["limb_beyond_rom_deg"] <= ROM_TOL_DEG)
    c["passive: tracks at the set speed (error < 1 deg, reference at 20 deg/s)"] = bool(
        p["max_tracking_error_deg"] < 1.0 and abs(p["reference_peak_speed_deg_s"] - 20) < 0.5)
    i = r["isometric"]
    c["isometric: held force within 2 % of the formula's 33.13 N"] = bool(
        i["measured_mean_force_n"] is not None and abs(i["measured_mean_force_n"] - i["formula_force_n"])
        <= 0.02 * i["formula_force_n"])
    c["isometric: formula's force within 0.5 % of the paper's 33.07 N"] = bool(
        abs(i["formula_force_n"] - PAPER_ISOMETRIC_N) <= 0.005 * PAPER_ISOMETRIC_N)
    cells = r["isotonic"]["cells"]
    speeds = list(next(iter(cells.values())))

    def val(lv, sp, d):
        v = cells[lv][sp][f"{d}_peak_n"]
        return -1.0 if v is None else v

    c["isotonic: Very high above Low in every cell"] = all(
        val("very_high", sp, d) > val("low", sp, d) for sp in speeds for d in ("flexion", "extension"))
    rises = {f"{lv} {d}": all(val(lv, a, d) < val(lv, b, d) for a, b in zip(speeds[:-1], speeds[1:], strict=False))
             for lv in LEVELS for d in ("flexion", "extension")}
    r["isotonic"]["rises_with_speed"] = rises
    c["isotonic: force rises with speed (every level and direction)"] = all(rises.values())
    c["isotonic: flexion above extension (every cell)"] = all(
        val(lv, sp, "flexion") > val(lv, sp, "extension") for lv in LEVELS for sp in speeds)
    lo, hi = ISOKINETIC_BAND_DEG_S
    for mv, k in r["isokinetic"].items():
        ok = k["speed_p5_deg_s"] is not None and k["holding_s"] >= 0.5 and \
            k["set_speed_deg_s"] + lo <= k["speed_p5_deg_s"] and k["speed_p95_deg_s"] <= k["set_speed_deg_s"] + hi
        c[f"isokinetic {mv}: speed band held ({k['set_speed_deg_s']:g} {lo:+g}/{hi:+g} deg/s, 5-95 %, >= 0.5 s)"] = \
            bool(ok)
    aa = r["active_assistive"]
    sw = aa["switch"]
    c["active assistive: the switch to position control happens where the force crosses zero"] = bool(
        sw is not None and not sw["reached"] and abs(sw["push_n"]) < 1.0 and aa["first_zero_crossing_t_s"] is not None
        and abs(sw["t"] - aa["first_zero_crossing_t_s"]) <= 0.02)
    c["active assistive: position control completes the ROM and returns the limb"] = bool(
        aa["rom_reached_deg"] >= 59.0 and abs(aa["final_deg"]) <= 1.0)
    rt = r["robototherapy"]
    c["robototherapy: the teaching is chosen by patient weight"] = bool(
        rt["choice"]["chosen_teaching"] == rt["teach"]["teaching_id"] and rt["choice"]["for_a_100_kg_patient"] is None)
    c["robototherapy: replay follows the taught motion (error < 1 deg)"] = bool(
        rt["replay"]["max_error_vs_taught_deg"] is not None and rt["replay"]["max_error_vs_taught_deg"] < 1.0)
    stops = rt["reactive"]["stops"]
    c["robototherapy: a resisting patient hits the force limit, the robot stops and re-initialises"] = bool(
        stops and stops[0]["event"] in ("force_limit", "taught_force_limit") and "reinit" in
        [e.split(": ", 1)[-1] for e in rt["reactive"]["events"]]
        and abs(rt["reactive"]["final_deg"] - rt["reactive"]["taught_start_deg"]) <= REINIT_TOL_DEG)
    return c


def run_step(job: tuple) -> dict[str, Any]:
    """One experiment of the study (a worker's job): ``(name,)``, or
    ``("isotonic", level, speed name, speed)`` for one cell of Table 8."""
    from rehab_hmi.core.rules import load_rules

    rules = load_rules()
    name = job[0]
    if name == "isotonic":
        return isotonic_cell(isotonic_rules(rules), *job[1:])
    if name == "robototherapy":
        with tempfile.TemporaryDirectory() as tmp:
            return exp_robototherapy(rules, Path(tmp) / "repro.db")
    return EXPERIMENTS[name](rules)


EXPERIMENTS = {"passive": exp_passive, "isometric": exp_isometric, "isokinetic": exp_isokinetic,
               "active_assistive": exp_active_assistive}


def run(args) -> int:
    from rehab_studies.batch import Batches, BatchOptions
    from rehab_studies.map_table import map_verdicts, shipped_maps

    t0 = time.monotonic()
    speeds = {k: v for k, v in SPEEDS.items() if not getattr(args, "quick", False) or k != "moderate"}
    report: dict[str, Any] = {"study": STUDY, "subject": {"mass_kg": 80, "height_m": 1.8, "calf_m": 0.55}}
    jobs = [("passive",), ("isometric",), *[("isotonic", lv, name, sp) for lv in LEVELS for name, sp in speeds.items()],
            ("isokinetic",), ("active_assistive",), ("robototherapy",)]
    try:
        options = BatchOptions.from_args(args)
    except ValueError as exc:
        print(f"rehab repro akdogan2011: {exc}", file=sys.stderr)
        return 2
    with Batches(options) as batches:
        out = batches.map(run_step, jobs, "akdogan2011", on_result=lambda i, r: {"experiment": list(jobs[i])})
    cells: dict[str, dict[str, Any]] = {lv: {} for lv in LEVELS}
    for job, result in zip(jobs, out, strict=True):
        if job[0] == "isotonic":
            cells[job[1]][job[2]] = result
        else:
            report[job[0]] = result
    report["isotonic"] = isotonic_table(cells)
    report["claims"] = evaluate(report)
    report["maps"] = map_verdicts(shipped_maps(STUDY))
    report["wall_s"] = round(time.monotonic() - t0, 1)
    if args.json:
        print(json.dumps(report, default=float))
    else:
        print(format_report(report))
    return 0


def _f(v, nd=1) -> str:
    return "-" if v is None else f"{v:.{nd}f}"


def format_report(r: dict[str, Any]) -> str:
    from rehab_studies.map_table import format_map_verdicts

    L = ["akdogan2011 — Physiotherobot exercise modes (in-process: plant + controller + HMI cores), subject "
         "80 kg, 1.80 m, calf 0.55 m", ""]
    p = r["passive"]
    L.append(f"passive knee 20 -> 80 deg at 20 deg/s, {p['repetitions']} repetitions: max tracking error "
             f"{p['max_tracking_error_deg']:.3f} deg; limb {p['limb_rom_deg'][0]:.2f}..{p['limb_rom_deg'][1]:.2f} deg "
             f"(beyond the ROM by {p['limb_beyond_rom_deg']:.3f} deg), reference beyond it by "
             f"{p['reference_beyond_rom_deg']:.3f} deg")
    i = r["isometric"]
    L.append(f"isometric 4 kg at 57.6 deg: held force {_f(i['measured_mean_force_n'], 2)} N; formula m g sin(57.6) = "
             f"{i['formula_force_n']:.2f} N; paper 33.07 N (its subject pushed 40-44 N); knee torque "
             f"{abs(i['load_torque_nm']):.2f} N m; angle change while loaded {_f(i['angle_change_during_load_deg'], 2)} deg")
    L.append("")
    L.append("isotonic knee, peak force at the calf sensor [N] (ours | Table 8), extension / flexion "
             f"(knee force limit raised to {r['isotonic']['force_limit_n']:g} N for the sweep):")
    cells = r["isotonic"]["cells"]
    speeds = list(next(iter(cells.values())))
    L.append(f"{'level':<10} " + " ".join(f"{s + ' ' + str(int(cells['low'][s]['speed_deg_s'])) + ' deg/s':>34}"
                                           for s in speeds))
    for lv in LEVELS:
        row = []
        for s in speeds:
            cc = cells[lv][s]
            mark = " *" if cc["stops"] else ""
            row.append(f"{_f(cc['extension_peak_n'])} / {_f(cc['flexion_peak_n'])} | {cc['paper_extension_n']} / "
                       f"{cc['paper_flexion_n']}{mark}")
        L.append(f"{lv:<10} " + " ".join(f"{x:>34}" for x in row))
    rises = r["isotonic"].get("rises_with_speed", {})
    if rises:
        L.append("  rises with speed: " + ", ".join(f"{k} {'yes' if v else 'NO'}" for k, v in rises.items()))
    if any(cells[lv][s]["stops"] for lv in LEVELS for s in speeds):
        L.append("  * the safety supervisor stopped that run at its force limit (the peak is where it stopped)")
    L.append("")
    for mv, k in r["isokinetic"].items():
        L.append(f"isokinetic {mv} at {k['set_speed_deg_s']:g} deg/s: held for {k['holding_s']:.2f} s, speed 5-95 % "
                 f"{_f(k['speed_p5_deg_s'])}..{_f(k['speed_p95_deg_s'])} deg/s (min {_f(k['speed_min_deg_s'])}, max "
                 f"{_f(k['speed_max_deg_s'])}); {k['outcome']}"
                 + (f" ({k['stops'][0]['event']}: {k['stops'][0]['reason']})" if k["stops"] else ""))
    aa = r["active_assistive"]
    sw = aa["switch"] or {}
    L.append(f"active assistive knee ROM 0 -> 60 deg, patient reaching 40 deg: switch to PID at t = {_f(sw.get('t'), 3)} s, "
             f"{_f(sw.get('q_deg'))} deg, patient force {_f(sw.get('push_n'), 2)} N (first zero crossing at "
             f"{_f(aa['first_zero_crossing_t_s'], 3)} s); ROM reached {aa['rom_reached_deg']:.1f} deg, back at "
             f"{aa['final_deg']:.1f} deg")
    rt = r["robototherapy"]
    L.append(f"robototherapy: taught {rt['teach']['samples']} samples over {rt['teach']['duration_s']:.1f} s, range "
             f"{rt['teach']['position_range_deg'][0]:.1f}..{rt['teach']['position_range_deg'][1]:.1f} deg, max force "
             f"{rt['teach']['max_force_n']:.1f} N; a {rt['choice']['patient_kg']:g} kg patient gets teaching "
             f"{rt['choice']['chosen_teaching']} ({rt['choice']['teacher_kg']} kg, band {rt['choice']['band_kg']} kg)")
    L.append(f"  replay: max error vs the taught motion {_f(rt['replay']['max_error_vs_taught_deg'], 3)} deg")
    st = rt["reactive"]["stops"]
    L.append(f"  reactive, resisting patient: phases {' -> '.join(rt['reactive']['phases'])}; "
             + (f"stop: {st[0]['event']} (category {st[0]['category']}): {st[0]['reason']}; " if st else "no stop; ")
             + f"final {rt['reactive']['final_deg']:.1f} deg (taught start {rt['reactive']['taught_start_deg']:.1f})")
    L.append("")
    for name, ok in r["claims"].items():
        L.append(f"  {'PASS' if ok else 'FAIL'}  {name}")
    if r.get("maps"):
        L += ["", "Across the shipped claim maps (docs/maps; rehab repro akdogan2011 --map):"]
        L += format_map_verdicts(r["maps"], r["maps"])
    L.append(f"  ({r['wall_s']} s wall)")
    return "\n".join(L)


# ---------------------------------------------------------------------------- claim map (``--map``)
#: the simulated patient is deterministic; the seed draws the thigh and calf sensors' noise
MAP_SEEDS = 1
#: a tie is rerun with this many seeds (the sensors' noise is the only random part)
MAP_TIE_SEEDS = 5
MAP_AXES = {
    "limb_gravity": "isotonic rule limb_gravity: 1 = the robot also carries the leg's weight, through the calf "
                    "sensor (the rules' isotonic); 0 = it compensates only the mechanism",
    "patient_gravity_support": "share of the leg's weight the simulated patient carries themselves (the "
                               "isotonic study: 0)",
    "level": "isotonic level: low | medium | high | very_high",
}
MAP_DEFAULTS = {"limb_gravity": 1, "patient_gravity_support": 0.0, "level": "low"}


def map_base(args) -> dict[str, Any]:
    return dict(MAP_DEFAULTS)


def map_jobs(cell: dict[str, Any], seeds: list[int], extra: list[str]) -> list[tuple]:
    if cell["level"] not in LEVELS:
        raise ValueError(f"level must be one of {', '.join(LEVELS)}, not {cell['level']!r}")
    if cell["limb_gravity"] not in (0, 1):
        raise ValueError(f"limb_gravity must be 0 or 1, not {cell['limb_gravity']!r}")
    support = float(cell["patient_gravity_support"])
    if not 0.0 <= support <= 1.0:
        raise ValueError(f"patient_gravity_support must be in [0, 1], not {support}")
    return [(cell["level"], name, sp, int(cell["limb_gravity"]), support, seed)
            for name, sp in SPEEDS.items() for seed in seeds]


def map_run_job(job: tuple) -> dict[str, Any]:
    """One isotonic stroke (as the study runs it) with the rules' limb_gravity,
    the patient's own gravity support and the sensors' seed: the peak forces
    in flexion and extension."""
    from rehab_hmi.core.exercise_plan import ExerciseRequest
    from rehab_hmi.core.rules import load_rules
    from rehab_tools.exercise_sim import simulate

    level, name, sp, limb_gravity, support, seed = job
    rules = isotonic_rules(load_rules())
    rules.data["exercises"]["isotonic"]["limb_gravity"] = limb_gravity
    scen = {"patient": {"behaviour": "move", "joint": "knee_flexion", "rom_deg": [20, 80], "speed_deg_s": sp,
                        "repetitions": 1, "gravity_support": support}}
    res = simulate(rules, _subject(4), ExerciseRequest("isotonic", "knee_flexion", level=level, rom_deg=(20, 80),
                                                       speed_deg_s=sp, repetitions=1), scen, 30, seed=seed)
    m = res.results["metrics"]
    return {"speed": name, "seed": seed, "flexion": m["peak_force_positive_motion_n"],
            "extension": m["peak_force_negative_motion_n"], "stopped": bool(res.session.supervisor.history)}


def map_claims(cell: dict[str, Any], results: dict[tuple, dict[str, Any]], seeds: list[int]) -> dict[str, Any]:
    """Per seed the worst step of each claim (relative); over seeds the verdict."""
    import numpy as np

    from rehab_studies.verdicts import seeded_verdict

    by = {(r["speed"], r["seed"]): r for r in results.values()}
    order = [s for s in SPEEDS if (s, seeds[0]) in by]

    def val(sp: str, d: str, seed: int) -> float:
        v = by[(sp, seed)][d]
        return -1.0 if v is None else float(v)

    def mean(sp: str, d: str) -> float:
        return float(np.mean([val(sp, d, s) for s in seeds]))

    out: dict[str, Any] = {}
    for d in ("flexion", "extension"):
        worst = [min((val(b, d, s) - val(a, d, s)) / max(abs(val(a, d, s)), 1e-9)
                     for a, b in zip(order[:-1], order[1:], strict=False)) for s in seeds]
        out[f"isotonic {d}: force rises with speed"] = seeded_verdict(
            worst, " < ".join(f"{mean(sp, d):.1f}" for sp in order) + " N")
    gaps = [min((val(sp, "flexion", s) - val(sp, "extension", s)) / max(abs(val(sp, "extension", s)), 1e-9)
                for sp in order) for s in seeds]
    out["isotonic: flexion above extension"] = seeded_verdict(
        gaps, ", ".join(f"{sp} {mean(sp, 'flexion'):.1f}/{mean(sp, 'extension'):.1f} N" for sp in order))
    return out
