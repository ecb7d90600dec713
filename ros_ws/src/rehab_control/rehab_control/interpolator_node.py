"""interpolator: turns the exercise into a reference stream.

Sources (parameter ``source``):

- ``circle``: the zhang2011 foot circle through inverse kinematics;
- ``plan``: an exercise plan through via points, with the ``method`` LSPB,
  linear, pulse linear (pan2013 eq. 3), cubic or quintic spline, or
  pan2013's ``dynamic`` strategy (LSPB, linear under small and pulse linear
  under large disturbance, from the PSTIL). The plan comes from the
  ``plan_*`` parameters and/or an ExercisePlan on /rehab/plan (transient
  local); a plan is checked when it arrives (reachable via points, positive
  durations, finite values, the sampled trajectory inside the limits and the
  maximum step per period) and one that fails is rejected with a WARN on
  /diagnostics while the last safe plan goes on.

When it receives the joint state of step k it publishes the reference for
step k+1, so the reference is never on the critical path of a step (the very
first state also gets its own step's reference). The dynamic strategy's
choice for reference k+1 uses the PSTIL of step k (published by the
evaluator on state k−1): the node waits for that message if it is late (at
most ``pstil_timeout_s`` of wall time, then it keeps the last level and
warns), so the references never depend on message timing. Every reference
is clamped to the joint limits and to a maximum step per control period
(pehlivan2013 eq. 11); every clamp is counted on /diagnostics.
"""
from __future__ import annotations

import time

import numpy as np
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from rehab_contracts import cdr_layout
from rehab_contracts.cdr_layout import LayoutCache
from rehab_contracts.codes import SafetyState
from rehab_contracts.common_params import RATE_HZ, wait_subscribers
from rehab_contracts.diagnostics import ERROR, OK, WARN, Diagnostics
from rehab_contracts.loop_manager import INTERPOLATOR, PUBLISH_RATE
from rehab_contracts.node_main import WALL_CLOCK, run_node
from rehab_contracts.params import Param, declare_parameters, start_only_guard
from rehab_contracts.qos import LATCHED_QOS, LOOP_QOS, SAFETY_QOS
from rehab_contracts.rehab_node import RehabNode
from rehab_contracts.robot_model import RobotModel
from rehab_contracts.stamps import ns_to_stamp, period_ns, step_of
from rehab_contracts.topics import JOINT_STATES, PLAN, PSTIL, REFERENCE, ROBOT_DESCRIPTION, SAFETY
from rehab_control.core.interpolation.plan import PlanError, make_plan
from rehab_control.core.reference_stream import STREAM_PARAMETERS, StreamSettings, make_stream
from rehab_control.core.resumable_stream import ResumableStream
from rehab_msgs.msg import ExercisePlan, PstilState, Reference, SafetyStatus

P = Param
#: the node's table: the shared rows, its own two and every field of the stream's settings
PARAMETERS: list[Param] = [
    PUBLISH_RATE,
    RATE_HZ,
    wait_subscribers("the first reference", REFERENCE, "controller, plant, evaluator, recorder"),
    P("resume_blend_s", 0.5, "after the plant's reset: the reference restarts from where the limb is and blends "
      "onto the stream over this long [s]", 0.0, 60.0),
    P("pstil_timeout_s", 0.5, "dynamic: wall time to wait for a late PSTIL before keeping the last level", 0.001,
      60.0),
    *STREAM_PARAMETERS,
]


class InterpolatorNode(RehabNode):
    loop_role = INTERPOLATOR

    def __init__(self, **kwargs) -> None:
        super().__init__("interpolator", **kwargs)
        self.diag = Diagnostics(self, hardware_id="rehab_control")
        self.p = declare_parameters(self, PARAMETERS)
        self.add_on_set_parameters_callback(start_only_guard(PARAMETERS))
        self.settings = StreamSettings.from_values(self.p)  # ValueError for inconsistent settings: refuse to start
        self.rate_hz = float(self.p["rate_hz"])
        self.period_ns = period_ns(self.rate_hz)
        self.dt = self.period_ns * 1e-9
        self.model: RobotModel | None = None
        self.stream: ResumableStream | None = None
        self.pending: list[JointState] = []
        self.waiting: list[tuple[JointState, float]] = []   # states waiting for their PSTIL
        self.pstil: dict[int, PstilState] = {}
        self.last_pstil_step = -1
        self.pending_plan: ExercisePlan | None = None
        self.published_up_to = -1
        self.plant_stopped = False
        self.pub = self.loop_publisher(Reference, REFERENCE, rate_hz=self.p["publish_rate_hz"])
        self.lay_ref = LayoutCache(lambda plan_id: cdr_layout.reference(self.model.joint_names, plan_id))
        self._ls = None                  # managed: the loop's state of this period
        self.create_subscription(String, ROBOT_DESCRIPTION, self.on_description, LATCHED_QOS)
        self.loop_subscription(JointState, JOINT_STATES, self.on_state)
        self.create_subscription(ExercisePlan, PLAN, self.on_plan, LATCHED_QOS)
        self.loop_subscription(PstilState, PSTIL, self.on_pstil, LOOP_QOS)
        self.loop_subscription(SafetyStatus, SAFETY, self.on_safety, SAFETY_QOS)
        self.create_timer(0.05, self.check_pstil_timeout, clock=WALL_CLOCK)
        self.open_when_matched(self.pub, self.p["wait_subscribers"], self.flush_pending)

    def on_safety(self, msg: SafetyStatus) -> None:
        """The plant's safe hold or e-stop holds the reference; its reset
        restarts it from where the limb is (ResumableStream)."""
        if not msg.commander or self.stream is None:
            return  # only the plant names its commander; the hmi publishes here too
        stopped = msg.state in (SafetyState.SAFE_HOLD, SafetyState.ESTOP)
        if stopped and not self.plant_stopped:
            self.stream.stop(max(int(msg.step), self.published_up_to + 1))
        elif not stopped and self.plant_stopped and msg.state == SafetyState.OK:
            self.stream.resume(self.published_up_to + 1)
        self.plant_stopped = stopped

    def flush_pending(self) -> None:
        if self.model is None or not self.gate_open:
            return
        pending, self.pending = self.pending, []
        for js in pending:
            self.on_state(js)

    def on_description(self, msg: String) -> None:
        try:
            model = RobotModel.from_urdf_string(msg.data)
            stream = ResumableStream(make_stream(model, self.settings, self.dt), self.dt, self.p["resume_blend_s"])
        except Exception as exc:  # noqa: BLE001 - a bad description is rejected, not fatal
            self.diag.report(ERROR, "rejected configuration", str(exc))
            return
        self.model, self.stream = model, stream
        if self.pending_plan is not None:
            plan, self.pending_plan = self.pending_plan, None
            self.on_plan(plan)
        self.flush_pending()

    # ------------------------------------------------------------------ plans
    def on_plan(self, msg: ExercisePlan) -> None:
        if self.model is None:
            self.pending_plan = msg  # latched: apply once the robot is known
            return
        what = msg.plan_id or "(no id)"
        if not hasattr(self.stream, "set_plan"):
            self.diag.report(WARN, "rejected plan", f"plan {what}: this interpolator's source is "
                             f"'{self.p['source']}', not 'plan'")
            return
        try:
            method = msg.method or self.settings.parameter_plan.method
            last = self.stream.guard.last
            plan = make_plan(
                list(msg.joint_names), self.model.joint_names, [list(w.positions) for w in msg.waypoints],
                [w.time_from_start.sec + w.time_from_start.nanosec * 1e-9 for w in msg.waypoints],
                method=method, speed=float(msg.speed),
                velocities=[list(w.velocities) for w in msg.waypoints] if all(w.velocities for w in msg.waypoints)
                and msg.waypoints else None,
                accelerations=[list(w.accelerations) for w in msg.waypoints]
                if all(w.accelerations for w in msg.waypoints) and msg.waypoints else None,
                blend_time_s=float(msg.blend_time), repetitions=int(msg.repetitions), plan_id=msg.plan_id,
                rom_min=list(msg.rom_min), rom_max=list(msg.rom_max),
                start_position=None if last is None else last.copy(),
                max_duration_s=self.settings.plan.max_plan_duration_s)
            start = max(self.published_up_to + 1, step_of(msg.header.stamp, self.rate_hz))
            self.stream.set_plan(plan, start - self.stream.offset)  # the stream's own time
        except (PlanError, ValueError) as exc:
            self.diag.report(WARN, "rejected plan", f"plan {what}: {exc}; the last safe plan goes on")
            return
        self.diag.report(OK, "plan", f"plan {what}: {plan.method}, {len(plan.times)} via points, "
                         f"{plan.duration_s:g} s from step {start}", log=True)

    # ------------------------------------------------------------------ PSTIL
    def on_pstil(self, msg: PstilState) -> None:
        k = int(msg.step)
        if k <= self.last_pstil_step:
            return
        self.pstil[k] = msg
        if self.waiting:
            waiting, self.waiting = self.waiting, []
            for js, _ in waiting:
                self.on_state(js)

    def check_pstil_timeout(self) -> None:
        if not self.waiting or time.monotonic() - self.waiting[0][1] < self.p["pstil_timeout_s"]:
            return
        waiting, self.waiting = self.waiting, []
        js = waiting[0][0]
        k = step_of(js.header.stamp, self.rate_hz)
        self.diag.report(WARN, "late PSTIL", f"no PSTIL for step {k} within {self.p['pstil_timeout_s']} s: "
                         "keeping the last disturbance level", stamp=js.header.stamp)
        self.pstil[k] = None
        for js, _ in waiting:
            self.on_state(js)

    # ------------------------------------------------------------------ steps
    def on_state(self, msg: JointState) -> None:
        if self.model is None or not self.gate_open:
            self.pending = [msg]  # only the newest state matters; memory stays bounded
            return
        k = step_of(msg.header.stamp, self.rate_hz)
        pstil = None
        if getattr(self.stream, "needs_pstil", False) and k >= 1 and self.published_up_to >= 0:
            if self.waiting or k not in self.pstil:
                self.waiting.append((msg, time.monotonic()))
                return
            pstil = self.pstil.pop(k)
            self.last_pstil_step = k
            for old in [s for s in self.pstil if s < k]:
                del self.pstil[old]
        q_actual = self.measured_position(msg)
        if self.published_up_to < k:
            self.publish(k, q_actual)
        self.publish(k + 1, q_actual, pstil)

    def measured_position(self, msg: JointState) -> np.ndarray | None:
        """The state's positions in the robot's joint order (None when it does
        not name every joint once or a position is not finite)."""
        names = list(msg.name)
        if sorted(names) != sorted(self.model.joint_names) or len(msg.position) != len(names):
            return None
        q = np.asarray([msg.position[names.index(j)] for j in self.model.joint_names], dtype=float)
        return q if np.all(np.isfinite(q)) else None

    def publish(self, k: int, q_actual: np.ndarray | None = None, pstil=None) -> None:
        try:
            r = self.stream.sample(k, q_actual, pstil)
        except ValueError as exc:
            self.diag.report(ERROR, "reference", f"cannot sample the reference of step {k}: {exc}")
            return
        ns = k * self.period_ns
        if r.clamped:
            n = self.stream.guard.clamps
            if n == 1 or n % 1000 == 0:
                self.diag.report(WARN, "reference clamped",
                                 f"reference for step {k} clamped to the joint limits / max step ({n} so far)",
                                 stamp=ns_to_stamp(ns), values={"clamps": n}, log=n == 1)
        sec, nsec = cdr_layout.stamp_parts(ns)
        self.pub.publish_cdr(self.lay_ref.get(self.stream.plan_id).pack(
            sec, nsec, k, r.q.tolist(), r.qd.tolist(), r.qdd.tolist(), int(r.method),
            int(getattr(r, "repetition", 0))), ns)
        self.published_up_to = max(self.published_up_to, k)
        if self._ls is not None:
            self._ls.refs[k] = r

    # ------------------------------------------------------------------ the managed loop (loop_manager)
    def loop_ready(self) -> bool:
        return self.model is not None and self.gate_open

    def loop_update(self, ls) -> None:
        """Reference k (the first period only) and k+1 from state k; the
        dynamic strategy's with the PSTIL of step k (the evaluator's of the
        period before)."""
        self._ls = ls
        k = ls.step
        for old in [s for s in ls.refs if s < k]:
            del ls.refs[old]
        pstil = None
        if getattr(self.stream, "needs_pstil", False) and k >= 1 and self.published_up_to >= 0:
            pstil = ls.pstil.pop(k, None)
            self.last_pstil_step = k
            for old in [s for s in ls.pstil if s < k]:
                del ls.pstil[old]
        q_actual = ls.state.position.copy()
        if self.published_up_to < k:
            self.publish(k, q_actual)
        self.publish(k + 1, q_actual, pstil)


NODE_CLASS = InterpolatorNode


def main(args: list[str] | None = None) -> int:
    return run_node(InterpolatorNode, args)

if __name__ == "__main__":
    raise SystemExit(main())
