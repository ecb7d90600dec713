"""The emulated drives in a process of their own (``emulated_drives``).

    emulated_drives --bus loopback:47402 --robot zhang2011_leg \\
                    [--drives drives.yaml] [--initial 0.49,-0.99] [--rate 1000]

One LocalNode per joint of the drives' YAML, sharing the simulated plant of
the robot (the plant's default parameters; the patient relaxed: no
reference crosses the bus). SIGUSR1 trips the first joint's drive (EMCY
0x2310), for tests. It prints ``ready`` once the drives are on the
bus and runs until SIGTERM or SIGINT. On the ``loopback`` bus (TCP on
127.0.0.1) the drives and the master are separate processes of this host
without a kernel CAN module; on a real bus this process is the real drives.
"""
from __future__ import annotations

import argparse
import signal
import sys
import threading
from pathlib import Path

import yaml

from rehab_contracts.robot_model import RobotModel
from rehab_hw_canopen.config import CONFIG_DIR, parse_config
from rehab_hw_canopen.emulator.robot import EmulatedRobot
from rehab_hw_sim.core.robots import resolve_robot_urdf
from rehab_hw_sim.core.simulation import PlantConfig

#: the error code SIGUSR1 trips the first drive with (CiA 402: continuous over-current)
INJECTED_FAULT = 0x2310


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="emulated_drives", description=__doc__.split("\n\n")[0])
    ap.add_argument("--bus", default="loopback", help="bus spec (default loopback, TCP on 127.0.0.1)")
    ap.add_argument("--robot", default="zhang2011_leg", help="robot URDF name (rehab_hw_sim/urdf)")
    ap.add_argument("--drives", default="", help="drives YAML (default: the shipped one of the robot)")
    ap.add_argument("--initial", default="", help="initial joint positions [rad], comma separated")
    ap.add_argument("--rate", type=float, default=1000.0, help="integration rate before the master sets 0x1006 [Hz]")
    args = ap.parse_args(argv)
    model = RobotModel.from_urdf_string(resolve_robot_urdf(args.robot).read_text())
    path = Path(args.drives) if args.drives else CONFIG_DIR / f"{args.robot}.yaml"
    try:
        config = parse_config(yaml.safe_load(path.read_text()), model.joint_names)
        initial = tuple(float(x) for x in args.initial.split(",")) if args.initial else ()
        plant = PlantConfig(dt=1.0 / args.rate, initial_positions=initial, pedal_frame="")
    except (OSError, ValueError, yaml.YAMLError) as exc:
        print(f"emulated_drives: {exc}", file=sys.stderr)
        return 2
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    signal.signal(signal.SIGINT, lambda *_: done.set())
    with EmulatedRobot(model, plant, config, bus=args.bus) as robot:
        # SIGUSR1: the first joint's drive trips (continuous over-current), as a test's fault
        signal.signal(signal.SIGUSR1, lambda *_: threading.Thread(
            target=robot.drives[0].fault, args=(INJECTED_FAULT, "SIGUSR1: injected over-current")).start())
        print("ready", flush=True)
        done.wait()
    return 0


if __name__ == "__main__":
    sys.exit(main())
