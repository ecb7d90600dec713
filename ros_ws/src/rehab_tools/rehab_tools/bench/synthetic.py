"""A synthetic session bag of any length, written fast (for ``rehab bench --analysis``).

The bag has the topics and rates of the default node set at 1 kHz
(``/joint_states``, ``/rehab/reference``, ``/rehab/command``,
``/rehab/wrench/pedal``, ``/rehab/patient/effort``, ``/rehab/interaction``,
``/rehab/pstil`` every step, ``/clock`` every 10, ``/rehab/safety`` every
100, ``/rehab/mode`` every 2 minutes, ``/robot_description`` and a final
``/diagnostics``), written with :class:`~rehab_bag.writer.SessionBagWriter`
like the recorder. It does not go through the graph: each topic's message is
serialised once by rosbags as a template, and the stamps and values of a
block of steps are written into copies of it with numpy at the offsets the
bag reader's layout finds — so the payloads are exactly what rosbags would
serialise (checked on the first message of every block).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from rehab_bag.cdr_columns import make_layout
from rehab_bag.typestore import rehab_typestore
from rehab_bag.writer import SessionBagWriter
from rehab_contracts.topics import (
    CLOCK,
    COMMAND,
    DIAGNOSTICS,
    INTERACTION,
    JOINT_STATES,
    MODE,
    PATIENT_EFFORT,
    PEDAL_WRENCH,
    PSTIL,
    REFERENCE,
    ROBOT_DESCRIPTION,
    SAFETY,
    SESSION_TOPICS,
)

__all__ = ["write_synthetic_session"]

JOINTS = ("hip_flexion", "knee_flexion")
BLOCK = 10000
LOOP_QOS = ("- history: 1\n  depth: 2000\n  reliability: 1\n  durability: 2\n  deadline:\n    sec: 0\n"
            "    nsec: 0\n  lifespan:\n    sec: 0\n    nsec: 0\n  liveliness: 0\n  liveliness_lease_duration:\n"
            "    sec: 0\n    nsec: 0\n  avoid_ros_namespace_conventions: false\n")
LATCHED_QOS = LOOP_QOS.replace("depth: 2000", "depth: 1").replace("durability: 2", "durability: 1")


def _templates(store):
    T = store.types
    hdr = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id="")
    z2 = np.zeros(2)
    v3 = T["geometry_msgs/msg/Vector3"]

    def template(topic: str, **fields):
        return SESSION_TOPICS[topic], T[SESSION_TOPICS[topic]](**fields)

    return {
        JOINT_STATES: template(JOINT_STATES, header=hdr, name=list(JOINTS), position=z2, velocity=z2, effort=z2),
        REFERENCE: template(REFERENCE, header=hdr, step=0, name=list(JOINTS), position=z2, velocity=z2,
                            acceleration=z2, method=5, plan_id="synthetic", repetition=0),
        COMMAND: template(COMMAND, header=hdr, step=0, name=list(JOINTS), effort=z2, law="computed_torque",
                          commander="controller", claim=1),
        PEDAL_WRENCH: template(PEDAL_WRENCH, header=hdr, wrench=T["geometry_msgs/msg/Wrench"](force=v3(x=0.0, y=0.0, z=0.0),
                                                                                torque=v3(x=0.0, y=0.0, z=0.0))),
        PATIENT_EFFORT: template(PATIENT_EFFORT, header=hdr, name=list(JOINTS), position=np.zeros(0),
                                 velocity=np.zeros(0), effort=z2),
        INTERACTION: template(INTERACTION, header=hdr, step=0, name=list(JOINTS), voluntary_torque=z2,
                              robot_torque=z2, voluntary_force=v3(x=0.0, y=0.0, z=0.0), static_force=0.0,
                              measured_force=0.0, mode=1),
        PSTIL: template(PSTIL, header=hdr, step=0, name=list(JOINTS), position_feature=z2, velocity_feature=z2,
                        error_range=z2, chi_p=z2, chi_v=z2, rho=z2, rho_max=0.0, level=0),
        CLOCK: template(CLOCK, clock=T["builtin_interfaces/msg/Time"](sec=0, nanosec=0)),
    }


class _Block:
    """Copies of one template with fields written as columns."""

    def __init__(self, store, msgtype: str, msg) -> None:
        self.store, self.msgtype, self.msg = store, msgtype, msg
        raw = bytes(store.serialize_cdr(msg, msgtype))
        layout, _ = make_layout(store, msgtype, raw)
        if layout is None:
            raise RuntimeError(f"no fixed layout for {msgtype}")
        self.template = np.frombuffer(raw, dtype=np.uint8)
        self.fields = layout.fields

    def rows(self, n: int, values: dict[str, np.ndarray]) -> np.ndarray:
        buf = np.tile(self.template, (n, 1))
        for path, col in values.items():
            off, dt, count, _ = self.fields[path]
            arr = np.ascontiguousarray(np.asarray(col, dtype=dt).reshape(n, count))
            buf[:, off:off + count * dt.itemsize] = arr.view(np.uint8).reshape(n, -1)
        return buf


def _stamp(prefix: str, ns: np.ndarray) -> dict[str, np.ndarray]:
    return {f"{prefix}.sec": ns // 1_000_000_000, f"{prefix}.nanosec": ns % 1_000_000_000}


def write_synthetic_session(path: Path | str, duration_s: float, rate_hz: float = 1000.0, seed: int = 0) -> dict:
    """Write a session of ``duration_s`` at ``rate_hz``; returns the message counts per topic."""
    store = rehab_typestore()
    rng = np.random.default_rng(seed)
    period = int(round(1e9 / rate_hz))
    steps = int(round(duration_s * rate_hz)) + 1
    blocks = {t: _Block(store, ty, m) for t, (ty, m) in _templates(store).items()}
    T = store.types
    with SessionBagWriter(path, store) as bag:
        for topic, (msgtype, _) in _templates(store).items():
            bag.add_topic(topic, msgtype, LOOP_QOS)
        for topic, qos in ((SAFETY, LATCHED_QOS.replace("depth: 1", "depth: 200")), (MODE, LATCHED_QOS),
                           (ROBOT_DESCRIPTION, LATCHED_QOS), (DIAGNOSTICS, LOOP_QOS.replace("2000", "500"))):
            bag.add_topic(topic, SESSION_TOPICS[topic], qos)
        bag.write(ROBOT_DESCRIPTION, 0, T["std_msgs/msg/String"](data="<robot name='synthetic'/>"))
        methods = np.array([0, 1, 2, 5])
        for b0 in range(0, steps, BLOCK):
            k = np.arange(b0, min(steps, b0 + BLOCK), dtype=np.int64)
            n = k.size
            ns = k * period
            t = ns * 1e-9
            w = 2 * np.pi / 4.0
            qd = np.column_stack([0.7 + 0.25 * np.sin(w * t), -1.25 + 0.3 * np.cos(w * t)])
            e = 0.004 * np.sin(np.outer(t, [3.0, 5.0])) + rng.normal(0, 1e-4, (n, 2))
            q = qd + e
            qdot = np.column_stack([0.25 * w * np.cos(w * t), -0.3 * w * np.sin(w * t)])
            tau = np.column_stack([45 + 10 * np.sin(w * t), 12 + 3 * np.cos(w * t)]) + rng.normal(0, 0.2, (n, 2))
            tau_p = 0.25 * tau
            force = np.column_stack([20 * np.sin(w * t), np.zeros(n), 100 + 5 * np.cos(w * t)])
            rho = np.clip(0.5 + 0.5 * np.sin(2 * np.pi * t / 37.0), 0, 1)
            level = np.where(rho > 0.8, 2, np.where(rho > 0.5, 1, 0))
            method = methods[(t // 30).astype(np.int64) % methods.size]
            st = _stamp("header.stamp", ns)
            rows = {
                JOINT_STATES: blocks[JOINT_STATES].rows(n, {**st, "position": q, "velocity": qdot,
                                                                   "effort": tau}),
                REFERENCE: blocks[REFERENCE].rows(n, {**st, "step": k, "position": qd,
                                                                         "velocity": qdot, "method": method}),
                COMMAND: blocks[COMMAND].rows(n, {**st, "step": k, "effort": tau}),
                PEDAL_WRENCH: blocks[PEDAL_WRENCH].rows(n, {
                    **st, "wrench.force.x": force[:, 0], "wrench.force.y": force[:, 1],
                    "wrench.force.z": force[:, 2]}),
                PATIENT_EFFORT: blocks[PATIENT_EFFORT].rows(n, {**st, "effort": tau_p}),
                INTERACTION: blocks[INTERACTION].rows(n, {
                    **st, "step": k, "voluntary_torque": tau_p, "robot_torque": tau - tau_p,
                    "voluntary_force.x": force[:, 0] * 0.2, "voluntary_force.z": force[:, 2] * 0.2,
                    "static_force": np.full(n, 120.0), "measured_force": force[:, 2]}),
                PSTIL: blocks[PSTIL].rows(n, {**st, "step": k, "rho": np.column_stack([rho, rho]),
                                                                 "rho_max": rho, "level": level}),
            }
            ck = k % 10 == 0
            rows[CLOCK] = blocks[CLOCK].rows(int(ck.sum()), _stamp("clock", ns[ck]))
            # the template path must give what rosbags serialises
            first = store.deserialize_cdr(rows[JOINT_STATES][0].tobytes(), SESSION_TOPICS[JOINT_STATES])
            assert first.header.stamp.sec * 10**9 + first.header.stamp.nanosec == ns[0]
            assert np.array_equal(first.position, q[0])
            clock_i = 0
            for i in range(n):
                s = int(ns[i])
                if k[i] % 120000 == 0:
                    mode = T["rehab_msgs/msg/ControlMode"](
                        header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](
                            sec=s // 10**9, nanosec=s % 10**9), frame_id=""),
                        exercise=("passive", "active_assistive", "isotonic")[(k[i] // 120000) % 3],
                        law="computed_torque", joint_names=list(JOINTS), kp=np.zeros(0), ki=np.zeros(0),
                        kv=np.zeros(0), impedance_mass=np.zeros(0), impedance_damping=np.zeros(0),
                        impedance_stiffness=np.zeros(0), wrench_topic="", interaction=1, parameter_names=[],
                        parameter_values=np.zeros(0))
                    bag.write(MODE, s, mode)
                for topic in (JOINT_STATES, PEDAL_WRENCH, PATIENT_EFFORT, COMMAND,
                              INTERACTION, REFERENCE, PSTIL):
                    bag.write_raw(topic, s, rows[topic][i].tobytes())
                if ck[i]:
                    bag.write_raw(CLOCK, s, rows[CLOCK][clock_i].tobytes())
                    clock_i += 1
                if k[i] % 100 == 0:
                    bag.write(SAFETY, s, _safety(T, s, int(k[i])))
        end = int((steps - 1) * period)
        diag = T["diagnostic_msgs/msg/DiagnosticArray"](
            header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](
                sec=end // 10**9, nanosec=end % 10**9), frame_id=""),
            status=[T["diagnostic_msgs/msg/DiagnosticStatus"](level=0, name="plant: finished",
                                                              message=f"{steps} steps", hardware_id="synthetic",
                                                              values=[])])
        bag.write(DIAGNOSTICS, end, diag)
        return bag.counts


def _safety(T, ns: int, step: int):
    return T["rehab_msgs/msg/SafetyStatus"](
        header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9,
                                                                               nanosec=ns % 10**9), frame_id=""),
        source="plant", state=0, state_name="OK", stop_category=0, reason="", latched=False, step=step,
        deadline_misses=step // 50000, late_periods=0, lockstep_timeouts=0, rejected_commands=0,
        rejected_invalid=0, rejected_wrong_step=0, rejected_foreign=0, commander_faults=0, commander="controller",
        saturations=0, saturated_joints=[])
