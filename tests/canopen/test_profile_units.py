"""The CiA 402 state machine tables, the error names, joint <-> drive units
and the drives' YAML checks (no bus)."""
from __future__ import annotations

import math

import pytest
from rig import MODEL, drives_yaml

from rehab_hw_canopen import cia402
from rehab_hw_canopen.cia402 import Command, State, decode_state, next_command_to_enable, transition
from rehab_hw_canopen.config import ConfigError, parse_config
from rehab_hw_canopen.error_codes import error_name
from rehab_hw_canopen.units import AxisScaling


@pytest.mark.parametrize("state", list(State))
def test_statusword_of_every_state_decodes_to_it(state: State) -> None:
    sw = cia402.STATUSWORD_OF[state] | cia402.STATUS_REMOTE | cia402.STATUS_VOLTAGE_ENABLED * (
        state in (State.READY_TO_SWITCH_ON, State.SWITCHED_ON, State.OPERATION_ENABLED))
    assert decode_state(sw) == state


@pytest.mark.parametrize("start", [s for s in State if s not in (State.NOT_READY_TO_SWITCH_ON,
                                                                  State.FAULT_REACTION_ACTIVE)])
def test_walk_to_operation_enabled_from_every_state(start: State) -> None:
    state, seen = start, []
    while state != State.OPERATION_ENABLED:
        command = next_command_to_enable(state)
        assert command is not None, f"stuck in {state}"
        seen.append(command)
        state = transition(state, command)
        assert len(seen) < 6, seen
    expected = {State.FAULT: 4, State.SWITCH_ON_DISABLED: 3, State.READY_TO_SWITCH_ON: 2, State.SWITCHED_ON: 1,
                State.QUICK_STOP_ACTIVE: 1, State.OPERATION_ENABLED: 0}[start]
    assert len(seen) == expected


def test_quick_stop_and_its_release() -> None:
    assert transition(State.OPERATION_ENABLED, Command.QUICK_STOP) == State.QUICK_STOP_ACTIVE
    # option 6 stays in quick stop and may enable again (transition 16); option 2 may not
    assert transition(State.QUICK_STOP_ACTIVE, Command.ENABLE_OPERATION, 6) == State.OPERATION_ENABLED
    assert transition(State.QUICK_STOP_ACTIVE, Command.ENABLE_OPERATION, 2) == State.QUICK_STOP_ACTIVE
    assert transition(State.QUICK_STOP_ACTIVE, Command.DISABLE_VOLTAGE) == State.SWITCH_ON_DISABLED
    assert transition(State.FAULT, Command.ENABLE_OPERATION) == State.FAULT
    assert cia402.decode_command(0x0F) == Command.ENABLE_OPERATION
    assert cia402.decode_command(0x02) == Command.QUICK_STOP
    assert cia402.decode_command(0x80) == Command.FAULT_RESET


def test_error_names() -> None:
    assert error_name(0x8130) == "0x8130 heartbeat or life guard error"
    assert error_name(0x2310) == "0x2310 continuous over-current"
    assert error_name(0x4399) == "0x4399 temperature error"


def test_revolute_units_round_trip_and_direction() -> None:
    s = AxisScaling(4096, 32.0, 2.0, direction=-1, offset_counts=1000)
    assert s.counts_per_unit == pytest.approx(4096 * 32 / (2 * math.pi))
    assert s.resolution == pytest.approx(2 * math.pi / 2**17)
    q = 0.7
    c = s.counts(q)
    assert c == 1000 - round(q * s.counts_per_unit)
    assert abs(s.position(c) - q) <= s.resolution / 2
    assert s.velocity(s.velocity_value(1.5)) == pytest.approx(1.5, abs=s.resolution)
    # torque: 1 per mille = 2 N m / 1000 x 32 at the joint; direction flips the sign
    assert s.effort_per_mille == pytest.approx(0.064)
    assert s.torque_per_mille(6.4) == -100
    assert s.effort(-100) == pytest.approx(6.4)


def test_torque_limit_in_drive_units() -> None:
    s = AxisScaling(4096, 32.0, 2.0)
    assert s.limit_per_mille(10.0) == 156                      # floor(10 / 0.064): never above the limit
    assert s.limit_per_mille(10.0) * s.effort_per_mille <= 10.0
    assert s.torque_per_mille(50.0, 156) == 156
    assert s.torque_per_mille(-50.0, 156) == -156
    assert s.torque_per_mille(float("nan"), 156) == 0


def test_motor_rpm_and_prismatic_units() -> None:
    s = AxisScaling(1000, 10.0, 1.0, velocity_unit="motor_rpm")
    # 1 rad/s at the joint = 10 rad/s at the motor = 95.49 rpm
    assert s.velocity_value(1.0) == round(10 * 60 / (2 * math.pi))
    p = AxisScaling(1000, 2.0, 1.0, prismatic=True, lead_m=0.005)
    assert p.counts(0.005) == 2000                             # one screw turn = two motor turns
    assert p.effort_per_mille == pytest.approx(1.0 / 1000 * 2 * math.pi * 2 / 0.005)
    with pytest.raises(ValueError, match="lead_m"):
        AxisScaling(1000, prismatic=True)


@pytest.mark.parametrize("change, match", [
    (lambda d: d["drives"].pop(), "no drive for \\['knee_flexion'\\]"),
    (lambda d: d["drives"][1].update(node_id=1), "node ids must be unique"),
    (lambda d: d["drives"][0].update(direction=2), "direction must be 1 or -1"),
    (lambda d: d["drives"][0].update(gearratio=3), "unknown key"),
    (lambda d: d["drives"][0].update(eds="nope.eds"), "no such file"),
    (lambda d: d["drives"][0].update(rated_torque_mnm=1000, torque_constant_nm_per_a=0.1, rated_current_a=5),
     "disagrees"),
    (lambda d: d.update(master_node_id=2), "master_node_id"),
])
def test_yaml_mistakes_are_named(change, match) -> None:
    raw = drives_yaml()
    change(raw)
    with pytest.raises(ConfigError, match=match):
        parse_config(raw, MODEL.joint_names)


def test_a_drive_with_a_screw_lead_is_a_prismatic_joint() -> None:
    raw = drives_yaml()
    raw["drives"][0]["lead_m"] = 0.005
    config = parse_config(raw, MODEL.joint_names)
    hip = config.drive_for("hip_flexion")
    assert hip.prismatic and not config.drive_for("knee_flexion").prismatic
    s = hip.scaling(2000)
    assert s.prismatic and s.counts(0.005) == 4096 * 32      # one screw turn = 32 motor turns


def test_component_refuses_a_bad_yaml_and_names_an_unopenable_bus() -> None:
    from rehab_contracts.hardware_interface import HardwareFault
    from rehab_hw_canopen.driver import CanopenHardware

    raw = drives_yaml()
    raw["drives"][0]["gear_ratio"] = -2
    with pytest.raises(ValueError, match=r"canopen hardware_config: drives\[0\] \(hip_flexion\): gear_ratio must be > 0"):
        CanopenHardware.from_config(MODEL, raw, 0.001)
    hw = CanopenHardware.from_config(MODEL, drives_yaml(bus="no_such_interface:x"), 0.001)
    with pytest.raises(HardwareFault, match="cannot open CAN bus 'no_such_interface:x'"):
        hw.on_configure()
