"""The plant's command gate (no rclpy): claim holder, then step id, then
validity; every rejection counted by kind; the holder's identity answering
one step twice is an impersonation."""
from __future__ import annotations

import math

import numpy as np

from rehab_hw_sim.core.command_gate import FOREIGN, INVALID, WRONG_STEP, CommandGate

NAMES = ["hip_flexion", "knee_flexion"]


def held_gate() -> CommandGate:
    gate = CommandGate(NAMES)
    assert gate.claim.request("controller", lambda _name: True)[0]
    return gate


def test_the_holders_command_for_this_step_is_accepted_in_the_robots_joint_order():
    gate = held_gate()
    v = gate.check("controller", 1, 7, 7, ["knee_flexion", "hip_flexion"], [2.0, 1.0])
    assert v.kind is None and np.array_equal(v.tau, [1.0, 2.0])
    assert gate.rejected_total == 0


def test_checks_run_claim_then_step_then_validity_and_are_counted_by_kind():
    gate = held_gate()
    # a foreign command is foreign whatever else is wrong with it
    assert gate.check("intruder", 1, 3, 7, NAMES, [math.nan, 0.0]).kind == FOREIGN
    assert gate.check("controller", 2, 7, 7, NAMES, [0.0, 0.0]).kind == FOREIGN      # an old or guessed claim
    assert gate.check("controller", 1, 6, 7, NAMES, [math.nan]).kind == WRONG_STEP
    assert gate.check("controller", 1, 8, 7, NAMES, [0.0, 0.0]).kind == WRONG_STEP
    assert gate.check("controller", 1, 7, 7, NAMES, [math.nan, 0.0]).kind == INVALID
    assert gate.rejected == {FOREIGN: 2, WRONG_STEP: 2, INVALID: 1} and gate.rejected_total == 5


def test_a_second_answer_with_the_holders_identity_is_an_impersonation():
    gate = held_gate()
    assert gate.check("controller", 1, 7, 7, NAMES, [1.0, 2.0]).kind is None
    copy = gate.check("controller", 1, 7, 7, NAMES, [9.0, 9.0])      # same step, before the plant stepped
    late = gate.check("controller", 1, 7, 8, NAMES, [9.0, 9.0])      # same step, after it
    assert copy.kind == late.kind == FOREIGN and copy.impersonation and late.impersonation
    # a late answer to a step that was never answered (a lockstep timeout) is only stale
    stale = gate.check("controller", 1, 8, 9, NAMES, [0.0, 0.0])
    assert stale.kind == WRONG_STEP and not stale.impersonation
    # a new claim (the holder died, another took over) starts afresh
    gate.claim.holder = ""
    assert gate.claim.request("controller2", lambda _name: False)[0]
    assert gate.check("controller2", 2, 7, 7, NAMES, [0.0, 0.0]).kind is None
