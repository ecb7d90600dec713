"""``hardware.canopen.*`` figures: the CANopen component in a realtime loop
over emulated drives (printed, never asserted).

The loop is the session's (read: SYNC and the TPDOs; the zhang2011
controller on the circle; write: the RPDOs), paced by the wall clock at
`rate_hz`; the emulated drives run in their own process on the loopback bus
(:mod:`rehab_hw_canopen.loopback_bus`) (``drives="process"``, as real drives are other
devices) or in this process on the virtual bus (``drives="inprocess"``). A
period is late when its read → compute → write ends after the next
period's start; the TPDO wait is 5 periods here (a late TPDO makes its
period late; none within 5 periods is a fault and ends the run, reported).

    python -m rehab_hw_canopen.bench --rate 500 --seconds 60
    python -m rehab_hw_canopen.bench --rate 1000 --seconds 60
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from rehab_contracts.hardware_interface import HardwareCommand, HardwareFault, HardwareState
from rehab_contracts.robot_model import RobotModel
from rehab_control.core.controller_core import ControllerCore
from rehab_control.core.reference_stream import build_stream
from rehab_hw_canopen.driver import CanopenHardware
from rehab_hw_canopen.session import default_drives_config
from rehab_hw_sim.core.robots import resolve_robot_urdf
from rehab_tools.inprocess import CONTROLLER, INTERPOLATOR, PLANT, node_parameters
from rehab_tools.nodeset import load_nodeset

#: the issue's goal: at 500 Hz over the emulated bus, at most 1 % late periods
GOAL_LATE_SHARE_500HZ = 0.01
#: the bench's TPDO wait [periods]: a late TPDO makes its period late; none within this is a fault
TPDO_TIMEOUT_PERIODS = 5


def loopback_spec() -> str:
    """A loopback bus of its own (a random free port on 127.0.0.1)."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"loopback:{s.getsockname()[1]}"


def start_drives_process(bus: str, robot: str, initial: list[float], rate_hz: float,
                         timeout_s: float = 60.0) -> subprocess.Popen:
    """The emulated drives in their own process; returns once it printed ``ready``."""
    cmd = [sys.executable, "-m", "rehab_hw_canopen.emulator.process", "--bus", bus, "--robot", robot,
           "--rate", str(rate_hz)]
    if initial:
        cmd += ["--initial", ",".join(repr(float(x)) for x in initial)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=dict(os.environ))
    deadline = time.monotonic() + timeout_s
    assert proc.stdout is not None
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if line.strip() == "ready":
            return proc
        if not line and proc.poll() is not None:
            raise RuntimeError(f"emulated drives exited: {proc.stderr.read() if proc.stderr else ''}")
    proc.kill()
    raise RuntimeError("emulated drives did not start")


def run_loop(rate_hz: float = 500.0, seconds: float = 10.0, drives: str = "process", nodeset: str = "zhang2011",
             bus: str | None = None, ready: bool = False, drives_yaml: str = "") -> dict[str, Any]:
    """The realtime loop's figures (see module doc); `ready` prints ``ready`` once active (for tests)."""
    ns = load_nodeset(nodeset)
    pp, cp, ip = (node_parameters(ns, *spec) for spec in (PLANT, CONTROLLER, INTERPOLATOR))
    period = 1.0 / rate_hz
    model = RobotModel.from_urdf_string(resolve_robot_urdf(pp["robot"]).read_text())
    cp = dict(cp, rate_hz=rate_hz)
    core = ControllerCore.from_table(RobotModel.from_urdf_string(model.urdf), cp)
    stream = build_stream(RobotModel.from_urdf_string(model.urdf), dict(ip, rate_hz=rate_hz), period)
    raw = yaml.safe_load(Path(drives_yaml).read_text()) if drives_yaml else default_drives_config(pp["robot"])
    proc, robot = None, None
    initial = list(pp.get("initial_positions") or [])
    if drives == "process":
        raw["bus"] = bus or loopback_spec()
        if bus is None:
            proc = start_drives_process(raw["bus"], pp["robot"], initial, rate_hz)
    else:
        from rehab_hw_canopen.config import parse_config
        from rehab_hw_canopen.emulator.robot import EmulatedRobot
        from rehab_hw_sim.core.simulation import PlantConfig

        raw["bus"] = f"virtual:bench-{os.getpid()}"
        plant = PlantConfig(dt=period, initial_positions=tuple(initial), pedal_frame="")
        robot = EmulatedRobot(model, plant, parse_config(raw, model.joint_names)).start()
    if not drives_yaml:
        raw["tpdo_timeout_s"] = TPDO_TIMEOUT_PERIODS * period
    hw = CanopenHardware.from_config(model, raw, period)
    state, command = HardwareState.for_info(hw.info), HardwareCommand.for_info(hw.info)
    steps = int(round(seconds * rate_hz))
    work = np.zeros(steps)
    late = 0
    fault = ""
    done = 0
    try:
        hw.on_configure()
        hw.on_activate()
        if ready:
            print("ready", flush=True)
        start = time.perf_counter() + 0.01
        refs = {}
        for k in range(steps):
            t0 = start + k * period
            while (now := time.perf_counter()) < t0:
                if t0 - now > 0.0003:
                    time.sleep(t0 - now - 0.0002)
            hw.read(k * period, period, state)
            q, v = state.position, state.velocity
            if k == 0:
                refs[0] = stream.sample(0, q)
            refs[k + 1] = stream.sample(k + 1, q)
            r = refs.pop(k)
            c = core.step(k * period, period, q, v, r.q, r.qd, r.qdd, None)
            command.effort[:] = c.tau
            hw.write(k * period, period, command)
            end = time.perf_counter()
            work[k] = end - t0
            late += end > t0 + period
            done = k + 1
    except HardwareFault as exc:
        fault = str(exc)
        hw.on_error(fault)
    finally:
        hw.shutdown()
        if robot is not None:
            robot.stop()
        if proc is not None:
            proc.terminate()
            proc.wait(10)
    w = work[:done] if done else np.zeros(1)
    return {"rate_hz": rate_hz, "seconds": seconds, "drives": drives, "periods": done,
            "late_share": late / done if done else 1.0, "work_p50_ms": float(np.percentile(w, 50) * 1e3),
            "work_p99_ms": float(np.percentile(w, 99) * 1e3), "work_max_ms": float(w.max() * 1e3),
            "fault": fault}


def run_canopen_bench(seconds: float = 60.0, rates: tuple[float, ...] = (500.0, 1000.0), drives: str = "process",
                      json_out: bool = False) -> dict[str, Any]:
    """``hardware.canopen.<rate>hz.*`` for each rate; the 500 Hz goal printed beside it."""
    report: dict[str, Any] = {}
    for rate in rates:
        r = run_loop(rate, seconds, drives)
        key = f"hardware.canopen.{int(rate)}hz"
        for name in ("late_share", "work_p50_ms", "work_p99_ms", "work_max_ms", "periods"):
            report[f"{key}.{name}"] = r[name]
        report[f"{key}.fault"] = r["fault"]
        if not json_out:
            goal = f" (goal <= {GOAL_LATE_SHARE_500HZ:.0%})" if rate == 500 else " (reported)"
            print(f"{key}: late {r['late_share']:.2%}{goal}, work p50 {r['work_p50_ms']:.3f} ms, p99 "
                  f"{r['work_p99_ms']:.3f} ms, max {r['work_max_ms']:.3f} ms over {r['periods']} periods, drives "
                  f"{drives}" + (f"; FAULT {r['fault']}" if r["fault"] else ""))
    if json_out:
        print(json.dumps(report, indent=2))
    return report


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m rehab_hw_canopen.bench", description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--rate", type=float, action="append", default=None, help="loop rate [Hz] (repeatable)")
    ap.add_argument("--drives", choices=("process", "inprocess"), default="process")
    ap.add_argument("--bus", default=None, help="run the loop only, against drives already on this bus")
    ap.add_argument("--ready", action="store_true", help="print 'ready' once the drives are enabled")
    ap.add_argument("--drives-yaml", default="", help="--bus: the drives YAML (default: the robot's shipped one)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    if args.seconds <= 0:
        print("--seconds must be positive", file=sys.stderr)
        return 2
    if args.bus:
        r = run_loop(args.rate[0] if args.rate else 500.0, args.seconds, "process", bus=args.bus, ready=args.ready,
                     drives_yaml=args.drives_yaml)
        print(json.dumps(r))
        return 0 if not r["fault"] else 1
    run_canopen_bench(args.seconds, tuple(args.rate or (500.0, 1000.0)), args.drives, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
