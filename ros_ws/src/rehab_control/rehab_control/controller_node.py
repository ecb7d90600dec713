"""controller: one node, many laws, switched by parameter or the mode topic.

For plant step k it waits for the joint state k, the reference k and (when
it compensates the patient's voluntary torque) the pedal wrench k, then
publishes exactly one effort command answering step k. The law itself is a
plain class in ``core/laws``; this node only moves messages.
"""
from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from rehab_contracts import cdr_layout
from rehab_contracts.cdr_layout import LayoutCache
from rehab_contracts.codes import SafetyState
from rehab_contracts.common_params import RATE_HZ, wait_subscribers
from rehab_contracts.diagnostics import ERROR, WARN, Diagnostics, check_vector
from rehab_contracts.loop_manager import CONTROLLER, PUBLISH_RATE
from rehab_contracts.node_main import WALL_CLOCK, run_node
from rehab_contracts.params import Param, declare_parameters, parameter_guard, params_of, settings_from, start_only
from rehab_contracts.qos import LATCHED_QOS, SAFETY_QOS
from rehab_contracts.rehab_node import RehabNode
from rehab_contracts.robot_model import RobotModel
from rehab_contracts.stamps import ns_to_stamp, stamp_to_ns, step_of
from rehab_contracts.topics import (
    CLAIM_SERVICE,
    COMMAND,
    INTERACTION,
    JOINT_STATES,
    MODE,
    PEDAL_WRENCH,
    REFERENCE,
    ROBOT_DESCRIPTION,
    SAFETY,
)
from rehab_control.core.controller_core import ControllerCore, ControllerSettings
from rehab_control.core.laws import LAW_PARAMETERS, LAW_TABLE, LAWS
from rehab_control.mode_changes import mode_changes
from rehab_msgs.msg import ControlMode, EffortCommand, InteractionState, Reference, SafetyStatus
from rehab_msgs.srv import ClaimCommand

LAW = Param("law", "computed_torque", "control law", choices=tuple(sorted(LAWS)))
WRENCH_TOPIC = Param("wrench_topic", PEDAL_WRENCH, "force sensor: voluntary-torque estimate and "
                     "impedance laws; empty = none")
#: the node's table: its own rows, the controller core's settings and every law's settings fields
PARAMETERS: list[Param] = [
    PUBLISH_RATE, LAW, RATE_HZ, WRENCH_TOPIC,
    wait_subscribers("the first command", COMMAND, "plant, recorder: no command of a session is lost"),
    *params_of(ControllerSettings),
    *LAW_PARAMETERS,
]
CORE_KEYS = {p.name for p in params_of(ControllerSettings)}
#: read once when the node starts (their subscriptions, gate and step ids are built from them)
START_KEYS = {RATE_HZ.name, WRENCH_TOPIC.name, "wait_subscribers"}


#: plant safety states in which the controller freezes its integrators and adaptation
FROZEN_STATES = (SafetyState.SAFE_HOLD, SafetyState.ESTOP)


class ControllerNode(RehabNode):
    loop_role = CONTROLLER

    def __init__(self, **kwargs) -> None:
        super().__init__("controller", **kwargs)
        self.diag = Diagnostics(self, hardware_id="rehab_control")
        self.p = declare_parameters(self, PARAMETERS)
        self.add_on_set_parameters_callback(parameter_guard(PARAMETERS, self.on_parameters))
        self.rate_hz = float(self.p["rate_hz"])
        self.model: RobotModel | None = None
        self.core: ControllerCore | None = None
        self.names: list[str] = []
        self.index: dict[str, int] = {}
        self.states: dict[int, tuple[np.ndarray, np.ndarray, object]] = {}
        self.refs: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self.wrenches: dict[int, np.ndarray] = {}
        self.last_ref: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self.pending_mode: ControlMode | None = None
        self.steps_done = 0
        self.frozen = False          # the plant is in safe hold or e-stop: no integration, no adaptation
        self.frozen_steps = 0
        self.claim = 0               # the plant's command claim (0 = not granted yet)
        self.claim_pending = False

        self.commander = self.get_name()
        # CDR layouts of the command (per law name) and the interaction state
        self.lay_cmd = LayoutCache(lambda law: cdr_layout.effort_command(self.names, law, self.commander))
        self.lay_inter = LayoutCache(lambda _: cdr_layout.interaction_state(self.names))
        self._ls = None                  # managed: the loop's state of this period
        self.pub_cmd = self.loop_publisher(EffortCommand, COMMAND, rate_hz=self.p["publish_rate_hz"])
        self.pub_inter = self.loop_publisher(InteractionState, INTERACTION, rate_hz=self.p["publish_rate_hz"])
        self.create_subscription(String, ROBOT_DESCRIPTION, self.on_description, LATCHED_QOS)
        self.loop_subscription(JointState, JOINT_STATES, self.on_state)
        self.loop_subscription(Reference, REFERENCE, self.on_reference)
        self.loop_subscription(SafetyStatus, SAFETY, self.on_safety, SAFETY_QOS)
        self.create_subscription(ControlMode, MODE, self.on_mode, LATCHED_QOS)
        self.wrench_sub = None
        if self.p["wrench_topic"]:
            self.wrench_sub = self.loop_subscription(WrenchStamped, self.p["wrench_topic"], self.on_wrench)
        self.claim_client = self.create_client(ClaimCommand, CLAIM_SERVICE)
        self.claim_timer = self.create_timer(0.05, self.request_claim, clock=WALL_CLOCK)
        self.open_when_matched(self.pub_cmd, self.p["wait_subscribers"], self.answer_newest)

    @property
    def law(self):
        """The law in use (None before the robot description arrived)."""
        return None if self.core is None else self.core.law

    # ------------------------------------------------------------ configuration
    def on_description(self, msg: String) -> None:
        try:
            model = RobotModel.from_urdf_string(msg.data)
        except Exception as exc:  # noqa: BLE001 - any parser error is a rejected input
            self.diag.report(ERROR, "rejected robot_description", f"cannot load the URDF: {exc}")
            return
        try:
            core = self.make_core(model, self.p)
        except ValueError as exc:
            self.diag.report(ERROR, "bad gains", str(exc))
            return
        self.model, self.core = model, core
        self.names = list(model.joint_names)
        self.index = {n: i for i, n in enumerate(self.names)}
        self.get_logger().info(f"model loaded ({', '.join(self.names)}); law {core.law_name}")
        if self.pending_mode is not None:  # a latched mode that came before the model
            mode, self.pending_mode = self.pending_mode, None
            self.on_mode(mode)
        # Inputs that came before the model: check them now, references in step order.
        for k in sorted(self.refs):
            if isinstance(self.refs[k], tuple) and len(self.refs[k]) == 2 and self.refs[k][0] == "raw":
                self.refs[k] = self.parse_reference(self.refs[k][1])
        for k in sorted(self.states):
            names, (pos, vel), stamp = self.states[k]
            reason = self.check_joint_vectors(names, [pos, vel], "joint state")
            if reason:
                self.diag.report(WARN, "rejected joint state", reason, stamp=stamp)
                del self.states[k]
        for k in sorted(self.states):
            self.try_compute(k)

    @staticmethod
    def make_core(model: RobotModel, p: dict) -> ControllerCore:
        return ControllerCore.from_table(model, p)

    def on_parameters(self, changes: dict) -> str | None:
        """Parameters set at run time (already checked against their
        declarations by the guard): re-tune or switch the law, or change
        the settings around it; a refusal keeps everything as it was."""
        fixed = {k: v for k, v in changes.items() if k in START_KEYS}
        if fixed:
            return start_only(fixed)
        p = {**self.p, **changes}
        if self.core is None:
            self.p = p
            return None
        try:
            settings = settings_from(ControllerSettings, p) if CORE_KEYS & set(changes) else None
            if "law" in changes or LAW_TABLE.keys() & set(changes):
                self.core.select(p["law"], {k: v for k, v in changes.items() if k in LAW_TABLE})
        except ValueError as exc:
            return str(exc)
        if settings is not None:
            self.core.configure(settings)
        self.p = p
        return None

    def on_mode(self, msg: ControlMode) -> None:
        """A mode message switches the law and re-tunes it. It is checked
        against the same declarations as the node's parameters (type, range,
        finiteness, names matched to values, joints) before anything is
        used: a bad one is rejected with one WARN and the previous law kept."""
        if msg.law and msg.law not in LAWS:
            self.diag.report(WARN, "rejected mode", f"unknown law '{msg.law}'; laws are {sorted(LAWS)}; law kept")
            return
        if self.core is None:
            self.pending_mode = msg  # latched: it is not sent again, apply it once the model is there
            return
        name = msg.law or self.core.law_name
        try:
            changes = mode_changes(msg, self.names)
            self.core.select(name, changes)
        except ValueError as exc:
            self.diag.report(WARN, "rejected mode", f"{exc}; law kept")
            return
        self.p.update(law=name, **changes)
        self.get_logger().info(f"mode: exercise '{msg.exercise}', law {name}, {changes}")

    # ------------------------------------------------------------ inputs
    def on_state(self, msg: JointState) -> None:
        k = step_of(msg.header.stamp, self.rate_hz)
        if self.model is not None:
            reason = self.check_joint_vectors(msg.name, [msg.position, msg.velocity], "joint state")
            if reason:
                self.diag.report(WARN, "rejected joint state", reason, stamp=msg.header.stamp)
                return
        self.states[k] = (msg.name, (list(msg.position), list(msg.velocity)), msg.header.stamp)
        self.try_compute(k)

    def on_reference(self, msg: Reference) -> None:
        k = int(msg.step)
        if self.model is None:
            self.refs[k] = ("raw", msg)
            return
        self.refs[k] = self.parse_reference(msg)
        self.try_compute(k)

    def parse_reference(self, msg: Reference):
        reason = self.check_joint_vectors(msg.name, [msg.position, msg.velocity, msg.acceleration], "reference")
        if reason:
            self.diag.report(WARN, "rejected reference",
                             reason + "; holding the last valid reference position", stamp=msg.header.stamp)
            if self.last_ref is None:
                return None
            return (self.last_ref[0], np.zeros(len(self.names)), np.zeros(len(self.names)))
        order = [self.index[n] for n in msg.name]
        out = np.empty((3, len(self.names)))
        out[:, order] = np.array([msg.position, msg.velocity, msg.acceleration], dtype=float)
        # The last valid reference as received: a bad reference k+1 may come
        # before step k is answered (the interpolator runs a step ahead).
        self.last_ref = (out[0], out[1], out[2])
        return self.last_ref

    def on_wrench(self, msg: WrenchStamped) -> None:
        k = step_of(msg.header.stamp, self.rate_hz)
        f = msg.wrench.force
        force = np.array([f.x, f.y, f.z])
        if not np.all(np.isfinite(force)):
            self.diag.report(WARN, "rejected wrench", "non-finite force; voluntary torque taken as zero",
                             stamp=msg.header.stamp)
            force = None
        self.wrenches[k] = force
        self.try_compute(k)

    def check_joint_vectors(self, names, vectors, what: str) -> str | None:
        n = len(self.names)
        if len(names) != n:
            return f"{what} has {len(names)} joint names, the robot has {n}"
        unknown = [x for x in names if x not in self.index]
        if unknown:
            return f"{what} names unknown joint(s) {unknown}"
        for v in vectors:
            reason = check_vector(v, n, what)
            if reason:
                return reason
        return None

    def answer_newest(self) -> None:
        """Once the gate is open and the claim held: answer only the newest
        state (older ones are stale)."""
        if self.states and self.gate_open and self.claim:
            newest = max(self.states)
            self.states = {newest: self.states[newest]}
            self.try_compute(newest)

    # ------------------------------------------------------------ the command claim
    def request_claim(self) -> None:
        """Claim the plant's command interface (exactly one commander)."""
        if self.claim or self.claim_pending or self.core is None or not self.claim_client.service_is_ready():
            return  # a controller without a working law (no model yet, or refused gains) does not claim
        self.claim_pending = True
        future = self.claim_client.call_async(ClaimCommand.Request(commander=self.get_name()))
        future.add_done_callback(self.on_claim_answer)

    def on_claim_answer(self, future) -> None:
        self.claim_pending = False
        res = future.result()
        if res is None or not res.granted:
            self.diag.report(ERROR, "command claim refused",
                             (res.message if res is not None else "no answer") + "; no command is sent")
            return
        self.claim = int(res.claim)
        self.destroy_timer(self.claim_timer)
        self.get_logger().info(f"command claim {self.claim} granted")
        for k in sorted(self.states):  # inputs that came before the claim, in step order
            self.try_compute(k)

    # ------------------------------------------------------------ lifecycle on safety events
    def on_safety(self, msg: SafetyStatus) -> None:
        """Freeze integrators and adaptation while the plant holds or is
        stopped; resume where they were on reset (the plant ramps the
        torque back in, the interpolator restarts from the limb)."""
        if msg.commander != self.get_name():
            return  # not the plant this controller commands (the hmi's supervisor publishes here too)
        frozen = msg.state in FROZEN_STATES
        if frozen != self.frozen:
            self.frozen = frozen
            self.get_logger().info(("frozen: " if frozen else "resumed: ") + f"plant {msg.state_name} {msg.reason}")

    # ------------------------------------------------------------ the step
    def try_compute(self, k: int) -> None:
        if self.core is None or not self.gate_open or not self.claim or k not in self.states:
            return
        ref = self.refs.get(k)
        if k not in self.refs:
            return
        needs_force = self.wrench_sub is not None and (
            self.core.compensate_voluntary or self.core.law.uses_force)
        if needs_force and k not in self.wrenches:
            return
        names, (pos, vel), stamp = self.states.pop(k)
        self.refs.pop(k)
        force = self.wrenches.pop(k, None) if needs_force else None
        for d in (self.states, self.refs, self.wrenches):
            for old in [s for s in d if s < k]:
                del d[old]
        order = [self.index[n] for n in names]
        q = np.empty(len(self.names))
        v = np.empty(len(self.names))
        q[order], v[order] = pos, vel
        self.compute(k, stamp_to_ns(stamp), q, v, ref, force)

    # ------------------------------------------------------------ the managed loop (loop_manager)
    def loop_ready(self) -> bool:
        return self.core is not None and self.gate_open and bool(self.claim)

    def loop_update(self, ls) -> None:
        """Command k from state k, reference k and wrench k (the loop's typed state)."""
        k = ls.step
        r = ls.refs.get(k)
        if r is None:
            return
        force = None
        if self.wrench_sub is not None and (self.core.compensate_voluntary or self.core.law.uses_force):
            f = ls.wrench.get(self.p["wrench_topic"])
            if f is not None:
                force = np.array(f, dtype=float)
                if not all(map(math.isfinite, force.tolist())):
                    self.diag.report(WARN, "rejected wrench", "non-finite force; voluntary torque taken as zero",
                                     stamp=ns_to_stamp(ls.stamp_ns))
                    force = None
        self._ls = ls
        self.compute(k, ls.stamp_ns, ls.state.position.copy(), ls.state.velocity.copy(), (r.q, r.qd, r.qdd), force)

    def compute(self, k: int, stamp_ns: int, q: np.ndarray, v: np.ndarray, ref, force) -> None:
        """Command k (both ways: messages alone, typed in the managed loop)."""
        if ref is None:  # rejected first reference: hold where we are
            ref = (q.copy(), np.zeros_like(q), np.zeros_like(q))
        if self.frozen:
            self.publish_command(stamp_ns, k, [0.0] * len(self.names), self.core.law_name + ":frozen")
            self.frozen_steps += 1
            return
        out = self.core.step(stamp_ns * 1e-9, 1.0 / self.rate_hz, q, v, ref[0], ref[1], ref[2], force)
        robot = out.tau
        effort = robot.tolist()
        if not all(map(math.isfinite, effort)):
            self.diag.report(ERROR, "law output", f"{self.core.law_name} produced a non-finite torque; "
                             "sending none (the plant holds)", stamp=ns_to_stamp(stamp_ns))
            return
        self.publish_command(stamp_ns, k, effort, self.core.law_name)
        if out.voluntary_force is not None:
            sec, nsec = cdr_layout.stamp_parts(stamp_ns)
            mode = InteractionState.MODE_ASSIST if out.mode == "assist" else InteractionState.MODE_RESIST
            self.pub_inter.publish_cdr(self.lay_inter.get(0).pack(
                sec, nsec, k, out.tau_voluntary.tolist(), robot.tolist(), float(out.voluntary_force[0]), 0.0,
                float(out.voluntary_force[1]), float(out.static_force), float(out.pressing_force), mode), stamp_ns)

    def publish_command(self, stamp_ns: int, k: int, effort: list[float], law: str) -> None:
        sec, nsec = cdr_layout.stamp_parts(stamp_ns)
        self.pub_cmd.publish_cdr(self.lay_cmd.get(law).pack(sec, nsec, k, effort, self.claim), stamp_ns)
        if self._ls is not None:
            self._ls.command = (self.commander, self.claim, k, self.names, effort)
        self.steps_done += 1


NODE_CLASS = ControllerNode


def main(args: list[str] | None = None) -> int:
    return run_node(ControllerNode, args)

if __name__ == "__main__":
    raise SystemExit(main())
