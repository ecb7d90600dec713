"""The emulated drives in a process of their own, the master in another, on
the loopback bus (TCP on 127.0.0.1): when the master dies
(SIGKILL, no goodbye), every drive's heartbeat consumer catches it and the
drives stop: FAULT 0x8130 with the brakes holding the joints."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import canopen
import yaml
from rig import START, TIMEOUT_S, drives_yaml, wait_until

from rehab_hw_canopen import cia402 as od
from rehab_hw_canopen.bench import loopback_spec, start_drives_process
from rehab_hw_canopen.bus import open_bus
from rehab_hw_canopen.cia402 import State, decode_state
from rehab_hw_canopen.config import CONFIG_DIR


def observer(spec: str) -> tuple[canopen.Network, list[canopen.RemoteNode]]:
    """A second master on the bus that only reads, by SDO."""
    net = canopen.Network(open_bus(spec))
    net.connect()
    nodes = []
    for node_id in (1, 2):
        node = canopen.RemoteNode(node_id, str(CONFIG_DIR.parent / "eds" / "cia402_servo.eds"))
        net.add_node(node)
        node.sdo.RESPONSE_TIMEOUT = 2.0
        nodes.append(node)
    return net, nodes


def test_drives_quick_stop_when_the_master_is_killed(tmp_path) -> None:
    spec = loopback_spec()
    drives = start_drives_process(spec, "zhang2011_leg", list(START), 200.0)
    # a master that survives a loaded machine (late TPDOs, slow heartbeats) until it is killed
    config = drives_yaml(bus=spec)
    config["heartbeat"] = {"master_period_ms": 10, "drive_period_ms": 10, "drive_timeout_ms": 1000,
                           "master_timeout_ms": 3000}
    (tmp_path / "drives.yaml").write_text(yaml.safe_dump(config))
    master = None
    net = None
    try:
        master = subprocess.Popen(
            [sys.executable, "-m", "rehab_hw_canopen.bench", "--bus", spec, "--rate", "100", "--seconds", "600",
             "--ready", "--drives-yaml", str(tmp_path / "drives.yaml")], stdout=subprocess.PIPE,
            stderr=subprocess.PIPE, text=True, env=dict(os.environ))
        assert master.stdout is not None
        deadline = time.monotonic() + 60
        line = ""
        while time.monotonic() < deadline and line.strip() != "ready":
            line = master.stdout.readline()
            assert line or master.poll() is None, master.stderr.read() if master.stderr else ""
        assert line.strip() == "ready"
        net, nodes = observer(spec)
        # the master runs the session: both drives enabled, the leg moving on the circle
        wait_until(lambda: all(decode_state(n.sdo[od.STATUSWORD].raw) == State.OPERATION_ENABLED for n in nodes),
                   timeout_s=TIMEOUT_S, what="drives enabled by the master")
        p0 = [n.sdo[od.POSITION_ACTUAL].raw for n in nodes]
        wait_until(lambda: [n.sdo[od.POSITION_ACTUAL].raw for n in nodes] != p0, what="the leg moving")
        master.send_signal(signal.SIGKILL)
        master.wait(10)
        # the drives' consumer of the master's heartbeat (0x1016, written by the master at configure)
        wait_until(lambda: all(decode_state(n.sdo[od.STATUSWORD].raw) == State.FAULT for n in nodes),
                   timeout_s=TIMEOUT_S, what="both drives in FAULT after the master died")
        assert [n.sdo[od.ERROR_CODE].raw for n in nodes] == [0x8130, 0x8130]
        assert all(n.sdo[od.CONSUMER_HEARTBEAT_TIME][1].raw >> 16 == 127 for n in nodes)
        held = [n.sdo[od.POSITION_ACTUAL].raw for n in nodes]
        time.sleep(0.2)            # (nothing decides on this sleep: the position must simply not change)
        assert [n.sdo[od.POSITION_ACTUAL].raw for n in nodes] == held
    finally:
        if master is not None and master.poll() is None:
            master.kill()
        if net is not None:
            net.disconnect()
        drives.terminate()
        drives.wait(10)


def test_emcy_from_a_drive_in_another_process_quick_stops_every_drive() -> None:
    from rig import MODEL

    from rehab_contracts.hardware_interface import HardwareCommand, HardwareFault, HardwareState
    from rehab_hw_canopen.driver import CanopenHardware

    spec = loopback_spec()
    period = 0.01
    drives = start_drives_process(spec, "zhang2011_leg", list(START), 1 / period)
    hw = CanopenHardware.from_config(MODEL, drives_yaml(bus=spec), period)
    net = None
    try:
        hw.on_configure()
        hw.on_activate()
        state, command = HardwareState.for_info(hw.info), HardwareCommand.for_info(hw.info)
        for _ in range(10):
            hw.read(0.0, period, state)
            command.effort[:] = MODEL.gravity(state.position) * 0.8
            hw.write(0.0, period, command)
        drives.send_signal(signal.SIGUSR1)
        try:
            for _ in range(100000):
                hw.read(0.0, period, state)
                hw.write(0.0, period, command)
            raise AssertionError("no fault")
        except HardwareFault as exc:
            fault = exc
        assert fault.code == 0x2310 and "joint hip_flexion (node 1): emergency 0x2310" in str(fault)
        assert hw.quick_stops
        net, nodes = observer(spec)
        states = [decode_state(n.sdo[od.STATUSWORD].raw) for n in nodes]
        assert states == [State.FAULT, State.QUICK_STOP_ACTIVE]      # stopped before anything is shut down
        hw.on_error(str(fault))
    finally:
        hw.shutdown()
        if net is not None:
            net.disconnect()
        drives.terminate()
        drives.wait(10)
