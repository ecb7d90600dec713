"""Issue 11: the torque indices are on what the plant applied, never on what was commanded.

A hand-built session written as the plant writes one: the controller floods it
with NaN commands (rejected: the plant steps with its hold torque) and 1e12 N m
commands (saturated at the joint's limit); each state carries in its effort the
torque the plant applied over the step before it.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rehab_analysis.bag_analysis import analyze_bag
from rehab_analysis.text import format_analysis
from rehab_bag.typestore import rehab_typestore
from rehab_bag.writer import SessionBagWriter

T = rehab_typestore().types
N = 1000
DT_NS = 1_000_000
NAMES = ["hip", "knee"]
LIMIT_NM, HOLD_NM, NORMAL_NM = 30.0, 1.5, 2.0
k = np.arange(N)
NAN_STEPS = (k >= 300) & (k < 350)   # rejected by the plant (non-finite)
WILD_STEPS = (k >= 350) & (k < 400)  # finite, saturated at the limit
COMMAND = np.column_stack([np.where(NAN_STEPS, np.nan, np.where(WILD_STEPS, 1e12, NORMAL_NM)), np.full(N, -1.0)])
APPLIED = np.column_stack([np.where(NAN_STEPS, HOLD_NM, np.where(WILD_STEPS, LIMIT_NM, NORMAL_NM)), np.full(N, -1.0)])


def _header(ns: int):
    return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
                                    frame_id="")


def write_flooded_session(path: Path, effort: bool = True) -> None:
    with SessionBagWriter(path) as bag:
        for topic, msgtype in (("/joint_states", "sensor_msgs/msg/JointState"),
                               ("/rehab/reference", "rehab_msgs/msg/Reference"),
                               ("/rehab/command", "rehab_msgs/msg/EffortCommand")):
            bag.add_topic(topic, msgtype)
        for i in range(N):
            ns = i * DT_NS
            # state i: the effort applied over step i - 1 (nothing before step 0)
            applied = APPLIED[i - 1] if i else np.zeros(2)
            bag.write("/joint_states", ns, T["sensor_msgs/msg/JointState"](
                header=_header(ns), name=NAMES, position=np.full(2, i / 4096), velocity=np.zeros(2),
                effort=applied.copy() if effort else np.zeros(0)))
            bag.write("/rehab/reference", ns, T["rehab_msgs/msg/Reference"](
                header=_header(ns), step=i, name=NAMES, position=np.zeros(2), velocity=np.zeros(2),
                acceleration=np.zeros(2), method=0, plan_id="", repetition=0))
            bag.write("/rehab/command", ns, T["rehab_msgs/msg/EffortCommand"](
                header=_header(ns), step=i, name=NAMES, effort=COMMAND[i].copy(), law="flood",
                commander="controller", claim=1))


@pytest.fixture(scope="module")
def flooded(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("flood") / "session"
    write_flooded_session(path)
    return path


def test_mat_and_mart_are_on_the_applied_effort(flooded):
    res = analyze_bag(flooded, after_s=0.5)
    assert res["torque_source"] == "/joint_states effort (applied)"
    hip, knee = res["per_joint"]["hip"], res["per_joint"]["knee"]
    assert hip["mat_nm"] == LIMIT_NM                                   # not 1e12
    # the largest step: hold torque -> saturated limit, in one 1 ms step
    assert hip["mart_nm_s"] == pytest.approx((LIMIT_NM - HOLD_NM) / 1e-3, rel=1e-9)
    # 0.1 s windows: normal -> limit (samples 250-299 -> 350-399) and back
    assert hip["mart_0p1s_nm_s"] == pytest.approx((LIMIT_NM - NORMAL_NM) / 0.1, rel=1e-9)
    assert knee["mat_nm"] == 1.0 and knee["mart_nm_s"] == 0.0
    assert res["torque_samples"]["hip"] == N - 1
    # the segments' MAT too
    assert res["segments"]["law"]["by_label"]["flood"]["per_joint"]["hip"]["mat_nm"] == LIMIT_NM
    # the command stream's own statistics still show what was asked (NaN skipped)
    command = res["torques"]["hip"]["command"]
    assert command["peak_nm"] == 1e12 and command["samples"] == N - NAN_STEPS.sum()
    text = format_analysis(res)
    assert "torque from /joint_states effort (applied)" in text and "1e+12" not in text.split("\n\n")[0]


def test_segments_report_uses_the_applied_effort_too(flooded):
    from rehab_analysis.segment_report import analyze_segments, format_segments

    r = analyze_segments(flooded)
    assert r["torque_source"] == "/joint_states effort (applied)"
    assert r["whole"]["mat_nm"] == [LIMIT_NM, 1.0]
    assert r["whole"]["mart_nm_s"][0] == pytest.approx((LIMIT_NM - HOLD_NM) / 1e-3, rel=1e-9)
    assert "torque from /joint_states effort (applied)" in format_segments(r)


def test_without_effort_the_command_is_used_and_the_text_says_so(tmp_path):
    path = tmp_path / "noeffort"
    write_flooded_session(path, effort=False)
    res = analyze_bag(path, after_s=0.5)
    assert res["per_joint"]["hip"]["mat_nm"] == 1e12
    text = format_analysis(res)
    assert "torque from /rehab/command (no effort in /joint_states)" in text
    assert "note: the bag's /joint_states messages carry no effort" in text
