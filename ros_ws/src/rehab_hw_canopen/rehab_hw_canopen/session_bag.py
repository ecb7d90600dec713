"""A CANopen session's steps as a bag (rehab_bag's writer), for ``rehab analyze``.

Per step k, stamped k·period: /joint_states (the drives' position,
velocity and torque actual, as the plant publishes the applied effort), /rehab/reference, /rehab/command and
/rehab/patient/effort (the emulator's ground truth) — the loop topics the
session analysis reads, with the recorder's QoS."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from rehab_bag.typestore import rehab_typestore
from rehab_bag.writer import SessionBagWriter
from rehab_tools.bench.synthetic import LOOP_QOS
from rehab_tools.inprocess import InProcessRun


def write_session_bag(run: InProcessRun, path: Path | str, law: str = "canopen session") -> Path:
    """Write `run` to a bag at `path` (a directory, as the recorder's); returns it."""
    store = rehab_typestore()
    T = store.types
    names = list(run.joint_names)
    empty = np.zeros(0)
    effort = run.extras.get("effort", run.tau)
    topics = {"/joint_states": "sensor_msgs/msg/JointState", "/rehab/reference": "rehab_msgs/msg/Reference",
              "/rehab/command": "rehab_msgs/msg/EffortCommand", "/rehab/patient/effort": "sensor_msgs/msg/JointState"}
    with SessionBagWriter(path, store) as bag:
        for topic, msgtype in topics.items():
            bag.add_topic(topic, msgtype, LOOP_QOS)
        period_ns = int(round((run.t[1] - run.t[0]) * 1e9)) if run.t.size > 1 else 1_000_000
        for k in range(run.t.size):
            ns = k * period_ns
            hdr = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000,
                                                                                 nanosec=ns % 1_000_000_000),
                                           frame_id="")
            bag.write("/joint_states", ns, T["sensor_msgs/msg/JointState"](
                header=hdr, name=names, position=run.q[k], velocity=run.v[k], effort=effort[k]))
            bag.write("/rehab/reference", ns, T["rehab_msgs/msg/Reference"](
                header=hdr, step=k, name=names, position=run.qd[k], velocity=run.qd_dot[k],
                acceleration=run.qd_ddot[k], method=int(run.method[k]), plan_id="", repetition=0))
            bag.write("/rehab/command", ns, T["rehab_msgs/msg/EffortCommand"](
                header=hdr, step=k, name=names, effort=run.tau[k], law=law, commander="controller", claim=1))
            bag.write("/rehab/patient/effort", ns, T["sensor_msgs/msg/JointState"](
                header=hdr, name=names, position=empty, velocity=empty, effort=run.patient[k]))
    return Path(path)
