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


def test_a_command_is_due_only_once_its_steps_state_is_out():
    """The plant has stepped to 8 but not yet published state 8: a command
    for step 8 (sent ahead, by anyone) is not due; once state 8 is out it is."""
    gate = held_gate()
    gate.publish(7)
    assert gate.check("controller", 1, 7, 7, NAMES, [0.0, 0.0]).kind is None
    early = gate.check("controller", 1, 8, 8, NAMES, [1.0, 1.0])     # the plant is at 8, state 8 not out
    assert early.kind == WRONG_STEP and "not due" in early.reason and not early.impersonation
    gate.publish(8)
    v = gate.check("controller", 1, 8, 8, NAMES, [2.0, 2.0])         # the holder's own answer is not blocked
    assert v.kind is None and np.array_equal(v.tau, [2.0, 2.0])
    assert gate.rejected == {FOREIGN: 0, WRONG_STEP: 1, INVALID: 0}


def test_a_command_sent_before_its_steps_state_went_out_is_not_due_when_taken_after_it():
    """Sent ahead for step 8 while the plant was at 7, queued in its reader,
    taken only once state 8 is out: its source timestamp gives it away. The
    holder's answer, sent after the state, is accepted; a transport that
    says nothing of when a command was sent is checked as before."""
    gate = held_gate()
    gate.publish(8, wall_ns=3_000_000)
    ahead = gate.check("controller", 1, 8, 8, NAMES, [9.0, 9.0], sent_ns=1_000_000)
    assert ahead.kind == WRONG_STEP and "2000 us before" in ahead.reason and not ahead.impersonation
    v = gate.check("controller", 1, 8, 8, NAMES, [2.0, 2.0], sent_ns=3_000_050)
    assert v.kind is None and np.array_equal(v.tau, [2.0, 2.0])     # not taken for a second answer either
    gate.publish(9)
    assert gate.check("controller", 1, 9, 9, NAMES, [0.0, 0.0], sent_ns=5).kind is None   # no publish time known
    assert gate.rejected == {FOREIGN: 0, WRONG_STEP: 1, INVALID: 0}


def test_rejections_are_reported_first_one_by_one_then_in_summaries():
    from rehab_hw_sim.core.command_gate import RejectionDigest

    d = RejectionDigest(first=3, period_s=1.0)
    alone = [d.note(FOREIGN, f"r{i}") for i in range(1000)]
    assert alone[:3] == [True] * 3 and not any(alone[3:])
    assert d.due(0.0) == []                                    # the period starts
    assert d.note(WRONG_STEP, "w")                             # each kind's first ones alone
    assert d.due(0.5) == []
    assert d.due(1.0) == [(FOREIGN, 997, "r999")]              # every one accounted for
    assert d.due(5.0) == []
    d.note(FOREIGN, "last")
    assert d.due(5.1, force=True) == [(FOREIGN, 1, "last")]
