"""The CANopen component against emulated CiA 402 drives on a virtual bus
(in-process): configure, the power state machine, process data, units, the
torque limit, and every fault ending with the drives quick-stopped."""
from __future__ import annotations

import re
import threading
import time
from pathlib import Path

import can
import numpy as np
import pytest
from rig import MODEL, PERIOD_S, Rig, drives_yaml, wait_until

from rehab_contracts.hardware_interface import HardwareFault, Lifecycle
from rehab_hw_canopen.cia402 import Mode, State
from rehab_hw_canopen.config import EDS_DIR
from rehab_hw_canopen.emulator.drive import DriveOptions

STOPPED = (State.QUICK_STOP_ACTIVE, State.FAULT, State.SWITCH_ON_DISABLED)


def all_stopped(rig: Rig) -> bool:
    """Every emulated drive has its torque off (quick stop, fault or disabled) and the brakes hold."""
    return all(d.state in STOPPED for d in rig.robot.drives)


# ---------------------------------------------------------------- start-up
@pytest.mark.parametrize("start", [State.NOT_READY_TO_SWITCH_ON, State.SWITCH_ON_DISABLED, State.READY_TO_SWITCH_ON,
                                   State.SWITCHED_ON, State.OPERATION_ENABLED, State.QUICK_STOP_ACTIVE, State.FAULT])
def test_power_state_machine_from_every_start_state(start: State) -> None:
    options = {"hip_flexion": DriveOptions(start_state=start, start_error_code=0x2310)}
    with Rig(options=options) as rig:
        rig.hw.on_configure()
        # configured: no torque, whatever the drive was doing
        assert rig.robot.drive("hip_flexion").state not in (State.OPERATION_ENABLED, State.QUICK_STOP_ACTIVE)
        rig.hw.on_activate()
        assert [d.state for d in rig.robot.drives] == [State.OPERATION_ENABLED] * 2
        assert rig.hw.lifecycle == Lifecycle.ACTIVE
        assert all(d.mode == Mode.CYCLIC_SYNC_TORQUE for d in rig.robot.drives)
        rig.period()
        assert rig.robot.syncs == 1


def test_fault_that_does_not_reset_is_named_and_the_other_drive_stopped() -> None:
    options = {"knee_flexion": DriveOptions(start_state=State.FAULT, start_error_code=0x4310, persistent_fault=True)}
    master = drives_yaml(enable_timeout_s=0.3)
    with Rig(master=master, options=options) as rig:
        rig.hw.on_configure()
        with pytest.raises(HardwareFault, match=r"node 2.*does not reset: 0x4310 motor over-temperature") as err:
            rig.hw.on_activate()
        assert err.value.code == 0x4310
        wait_until(lambda: all_stopped(rig), what="both drives stopped")
        assert rig.hw.lifecycle == Lifecycle.ERROR


def test_drive_that_never_answers() -> None:
    with Rig(omit=("knee_flexion",)) as rig:
        with pytest.raises(HardwareFault, match=r"joint knee_flexion \(node 2\): no answer to an SDO read of "
                                                r"0x1000:00 .*node id 2"):
            rig.hw.on_configure()
        assert rig.hw.lifecycle == Lifecycle.ERROR
        assert rig.robot.drive("hip_flexion").state != State.OPERATION_ENABLED


def test_profile_torque_when_the_drive_has_no_cst() -> None:
    master = drives_yaml()
    master["drives"][1]["eds"] = "cia402_servo_pt_only.eds"
    with Rig(master=master).up() as rig:
        assert rig.robot.drive("knee_flexion").mode == Mode.PROFILE_TORQUE
        assert rig.robot.drive("hip_flexion").mode == Mode.CYCLIC_SYNC_TORQUE
        rig.period()


def test_pdo_mapping_mismatch_is_one_line_and_nothing_moves() -> None:
    options = {"knee_flexion": DriveOptions(fixed_tpdo_mapping=True)}
    with Rig(options=options) as rig:
        q0 = rig.robot.q.copy()
        with pytest.raises(HardwareFault) as err:
            rig.hw.on_configure()
        text = str(err.value)
        assert "\n" not in text
        assert re.search(r"joint knee_flexion \(node 2\): TPDO1 mapping mismatch: the drive keeps "
                         r"\[0x6041:00 \(16 bits\), 0x6064:00 \(32 bits\)\], the driver needs", text)
        with pytest.raises(HardwareFault):
            rig.hw.on_activate()
        assert all(d.state != State.OPERATION_ENABLED for d in rig.robot.drives)
        np.testing.assert_array_equal(rig.robot.q, q0)


def test_eds_without_a_mappable_object_is_refused_before_the_bus(tmp_path: Path) -> None:
    text = (EDS_DIR / "cia402_servo.eds").read_text()
    section = text.index("[6077]")
    end = text.index("PDOMapping=1", section)
    eds = tmp_path / "no_torque_pdo.eds"
    eds.write_text(text[:end] + "PDOMapping=0" + text[end + len("PDOMapping=1"):])
    master = drives_yaml()
    master["drives"][0]["eds"] = str(eds)
    with Rig(master=master, emulated=drives_yaml()) as rig:
        with pytest.raises(HardwareFault, match=r"joint hip_flexion \(node 1\) EDS no_torque_pdo.eds: TPDO1 object "
                                                r"0x6077:00 \(Torque actual value\) is not PDO-mappable"):
            rig.hw.on_configure()
        assert rig.robot.syncs == 0


def test_rated_torque_disagreeing_with_the_yaml() -> None:
    master = drives_yaml()
    master["drives"][0]["rated_torque_mnm"] = 1500
    with Rig(master=master, emulated=drives_yaml()) as rig:
        with pytest.raises(HardwareFault, match=r"rated torque 0x6076 is 2000 mN m on the drive, 1500 mN m"):
            rig.hw.on_configure()


# ---------------------------------------------------------------- process data and units
def test_state_units_direction_and_offset_end_to_end() -> None:
    raw = drives_yaml()
    raw["drives"][1].update(direction=-1, offset_counts=12345)
    raw["drives"][0].update(direction=1, offset_counts=-777)
    with Rig(master=raw).up() as rig:
        for _ in range(50):
            s = rig.period()
        res = 2 * np.pi / 2**17
        # the master reads the emulated drive's true joint state to within one increment
        assert np.all(np.abs(s.position - rig.robot.q) <= res)
        rig.hw.read(rig.k * PERIOD_S, PERIOD_S, rig.state)
        np.testing.assert_allclose(rig.state.position, rig.robot.q, atol=res)
        # a joint torque reaches the joint with its sign, whichever way the motor is mounted
        rig.command.effort[:] = [5.0, -3.0]
        rig.hw.write(0.0, PERIOD_S, rig.command)
        wait_until(lambda: rig.robot.drive("knee_flexion").commanded_torque() < -2.9, what="torque at the drive")
        assert rig.robot.drive("hip_flexion").commanded_torque() == pytest.approx(5.0, abs=0.064)
        assert rig.robot.drive("knee_flexion").commanded_torque() == pytest.approx(-3.0, abs=0.064)
        assert rig.robot.drive("knee_flexion").target_torque > 0        # reversed motor: positive per mille


def test_torque_limit_is_the_drives_in_per_mille() -> None:
    raw = drives_yaml()
    raw["drives"][0]["torque_limit_nm"] = 10.0
    with Rig(master=raw).up() as rig:
        hip = rig.robot.drive("hip_flexion")
        assert hip.max_torque == 156                   # floor(10 N m / 0.064 N m per mille), 0x6072
        assert rig.robot.drive("knee_flexion").max_torque == 3125   # the URDF's 200 N m
        rig.period((50.0, 0.0))
        wait_until(lambda: hip.target_torque == 156, what="the clipped target torque")
        assert hip.commanded_torque() == pytest.approx(156 * 0.064)
        assert hip.commanded_torque() <= 10.0
        # the drive clips too, whatever it is sent
        hip._apply_write(0x6071, 0, 3000)
        assert hip.commanded_torque() == pytest.approx(156 * 0.064)


def test_brakes_quick_stop_and_release() -> None:
    with Rig().up() as rig:
        rig.period()
        rig.period(brakes=True)
        wait_until(lambda: all(d.state == State.QUICK_STOP_ACTIVE for d in rig.robot.drives), what="quick stop")
        s = rig.period(brakes=True)
        assert s.brakes
        q = rig.robot.q.copy()
        rig.period(brakes=True)
        np.testing.assert_array_equal(rig.robot.q, q)          # held
        rig.period()                                           # released: transition 16
        wait_until(lambda: all(d.state == State.OPERATION_ENABLED for d in rig.robot.drives), what="re-enabled")
        rig.period()


def test_deactivate_quick_stops_then_disables() -> None:
    with Rig().up() as rig:
        rig.period()
        rig.hw.on_deactivate()
        assert rig.hw.quick_stops[-1][1] == "deactivate"
        assert all(d.state == State.SWITCH_ON_DISABLED for d in rig.robot.drives)
        assert rig.hw.lifecycle == Lifecycle.INACTIVE
        rig.period()                                           # the state is still read, no torque
        assert rig.robot.braked


# ---------------------------------------------------------------- faults
def expect_fault_then_stopped(rig: Rig, match: str) -> HardwareFault:
    """Run periods until the component raises; at that moment the quick stop
    is already sent to every drive, and they stop before anything is shut down."""
    with pytest.raises(HardwareFault, match=match) as err:
        for _ in range(5000):
            rig.period()
    assert rig.hw.quick_stops, "the fault was raised before a quick stop was sent"
    wait_until(lambda: all_stopped(rig), what="every drive stopped")
    rig.hw.on_error(str(err.value))
    assert rig.hw.lifecycle == Lifecycle.ERROR
    assert all_stopped(rig)
    rig.period()                                               # after the fault the state is still read
    return err.value


def test_emcy_mid_session() -> None:
    with Rig().up() as rig:
        for _ in range(20):
            rig.period()
        rig.robot.drive("knee_flexion").fault(0x2310, "test: over-current")
        fault = expect_fault_then_stopped(rig, r"joint knee_flexion \(node 2\): emergency 0x2310 continuous "
                                                r"over-current")
        assert fault.code == 0x2310
        assert rig.robot.drive("hip_flexion").state == State.QUICK_STOP_ACTIVE
        assert rig.robot.drive("knee_flexion").state == State.FAULT


def test_drive_leaving_operation_enabled_without_emcy() -> None:
    with Rig().up() as rig:
        rig.period()
        rig.robot.drive("hip_flexion").apply_controlword(0x06)      # someone else shut it down
        expect_fault_then_stopped(rig, r"joint hip_flexion \(node 1\): the drive left operation enabled: now "
                                       r"ready to switch on")


def test_heartbeat_stopping() -> None:
    raw = drives_yaml()
    raw["heartbeat"]["master_timeout_ms"] = 300
    with Rig(master=raw).up() as rig:
        rig.period()
        rig.robot.drive("knee_flexion").node.nmt.stop_heartbeat()
        fault = expect_fault_then_stopped(rig, r"joint knee_flexion \(node 2\): heartbeat lost: last heard \d+ ms "
                                               r"ago \(timeout 300 ms\)")
        assert fault.code == 0x8130


def test_missing_tpdo_in_a_period() -> None:
    raw = drives_yaml(tpdo_timeout_s=0.5)
    with Rig(master=raw).up() as rig:
        rig.period()
        rig.robot.drive("hip_flexion").on_sync = lambda: None      # the drive stops sending its TPDOs
        expect_fault_then_stopped(rig, r"no TPDO within 500.0 ms of SYNC \d+ \(missing from: joint hip_flexion "
                                       r"\(node 1\)\)")


def test_send_error_is_a_fault() -> None:
    with Rig().up() as rig:
        rig.period()
        rig.hw.network.bus.shutdown()                          # the adapter is gone (bus-off, unplugged)
        with pytest.raises(HardwareFault, match=r"canopen bus: .*send error on the bus|the bus stopped receiving"):
            for _ in range(10):
                rig.period()
        rig.hw.on_error("bus gone")                            # must not raise
        assert rig.hw.lifecycle == Lifecycle.ERROR


def test_frame_flood_from_a_foreign_node() -> None:
    """A node the YAML does not name floods the bus with its process data,
    emergencies and boot-ups: the component ignores it and keeps its period."""
    with Rig().up() as rig:
        flood = can.Bus(interface="virtual", channel=rig.master["bus"].split(":", 1)[1])
        stop = threading.Event()
        sent = [0]

        def spam() -> None:
            foreign = 0x33
            frames = [can.Message(arbitration_id=cob + foreign, data=data, is_extended_id=False) for cob, data in
                      ((0x180, bytes(8)), (0x280, bytes(4)), (0x80, bytes([0x10, 0x23, 1, 0, 0, 0, 0, 0])),
                       (0x700, bytes([0])), (0x580, bytes(8)))]
            while not stop.is_set():
                for f in frames:
                    flood.send(f)
                    sent[0] += 1
                time.sleep(0)

        t = threading.Thread(target=spam, daemon=True)
        t.start()
        try:
            wait_until(lambda: sent[0] > 500, what="the flood under way")
            for _ in range(100):
                s = rig.period()
        finally:
            stop.set()
            t.join(5)
            flood.shutdown()
        assert sent[0] > 1000
        assert not rig.hw.faults
        assert all(d.state == State.OPERATION_ENABLED for d in rig.robot.drives)
        np.testing.assert_allclose(s.position, rig.robot.q, atol=2 * np.pi / 2**17)


def test_reset_after_a_fault_configures_and_activates_again() -> None:
    with Rig().up() as rig:
        rig.period()
        rig.robot.drive("hip_flexion").fault(0x7305, "test: encoder")
        expect_fault_then_stopped(rig, r"0x7305 incremental encoder 1 fault")
        rig.hw.on_configure()
        rig.hw.on_activate()
        assert all(d.state == State.OPERATION_ENABLED for d in rig.robot.drives)
        for _ in range(5):
            rig.period()
        assert MODEL.nq == 2
