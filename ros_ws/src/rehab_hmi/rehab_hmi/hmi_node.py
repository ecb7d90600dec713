"""hmi: the therapist's rule engine (akdogan2011 section 3.2, "Human-Machine
Interface"). (Over 400 lines: one node's configuration, inputs, exercise
loop, services and outputs around one session; the engine is plain Python in
core/, the messages are built in hmi_messages, the parameters declared in
core/settings.) From the patient profile and the chosen exercise it decides and
publishes the controller mode (/rehab/mode: law, gains, impedance) and the
exercise plan (/rehab/plan: ROM, speed, repetitions, load), watches the
session (joint states, the thigh and calf force sensors, the plant's safety)
through the safety supervisor, changes the mode when the rules say so, and
publishes the reference the exercise needs (/rehab/reference: the passive
path, or the impedance's equilibrium that follows the limb).

The rule engine, the exercise state machine and the supervisor are plain
classes (rehab_hmi.core.rules, exercise_plan, exercise_session,
supervisor); this node only moves messages. Lockstep: on the state (and both
wrenches) of step k it publishes the reference of step k+1 (the first state
also gets its own); a new mode takes effect at the controller when it
arrives.

Services: /rehab/hmi/start_exercise (rehab_msgs/StartExercise), and
/rehab/hmi/emergency_stop, /rehab/hmi/reset (rehab_msgs/StopReset): only the
therapist's side (requester 'therapist...', 'cli...', 'hmi...') may reset.
The force sensors are tared (/rehab/tare) before a session starts.
A `rules_file` set at run time that fails validation is refused with the
line and the reason, and the node keeps its last valid rules.
A StartExercise request with a value outside its declaration
(core/settings: type, finiteness, range, choices) is refused with the
field's name and one WARN; the node's parameters and session stay as they
were.
"""
from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger

from rehab_contracts.codes import SafetyState
from rehab_contracts.common_params import RATE_HZ, wait_subscribers
from rehab_contracts.diagnostics import ERROR, WARN, Diagnostics
from rehab_contracts.node_main import WALL_CLOCK, run_node
from rehab_contracts.params import Param, declare_parameters, parameter_guard, params_of, settings_from
from rehab_contracts.qos import LATCHED_QOS, LOOP_QOS, SAFETY_QOS
from rehab_contracts.rehab_node import RehabNode
from rehab_contracts.robot_model import RobotModel
from rehab_contracts.stamps import ns_to_stamp, period_ns, step_of
from rehab_contracts.topics import (
    ESTOP_SERVICE,
    FORCE_SENSORS,
    HMI_ESTOP_SERVICE,
    HMI_PAUSE_SERVICE,
    HMI_RESET_SERVICE,
    HMI_STOP_SERVICE,
    JOINT_STATES,
    MODE,
    PLAN,
    REFERENCE,
    RESULTS,
    ROBOT_DESCRIPTION,
    SAFETY,
    START_SERVICE,
    TARE_SERVICE,
    WRENCH_PREFIX,
)
from rehab_hmi.core.exercise_plan import ExerciseRequest, ExerciseSpec, ModeSpec, Refusal, plan_exercise
from rehab_hmi.core.exercise_session import ExerciseSession
from rehab_hmi.core.profile import ProfileError, make_profile
from rehab_hmi.core.rules import JOINTS, RuleStore, load_rules
from rehab_hmi.core.settings import ExerciseSettings, HmiSettings, PatientSettings, start_settings
from rehab_hmi.hmi_messages import RESULTS_QOS, mode_message, plan_message, reference_message, start_fields
from rehab_msgs.msg import ControlMode, ExercisePlan, Reference, SafetyStatus
from rehab_msgs.srv import StartExercise, StopReset

PARAMETERS: list[Param] = [
    *params_of(HmiSettings, skip=("teaching_file", "results_file", "tare", "idle_hold")),
    RATE_HZ,
    *params_of(PatientSettings),
    *params_of(ExerciseSettings),
    *params_of(HmiSettings, skip=("rules_file",)),
    wait_subscribers("the first reference", REFERENCE, default=2),
]
THERAPIST_STOPS = {HMI_PAUSE_SERVICE: ("therapist_pause", 2), HMI_STOP_SERVICE: ("therapist_stop", 1)}
SENSORS = FORCE_SENSORS


class HmiNode(RehabNode):
    def __init__(self, **kwargs) -> None:
        super().__init__("hmi", **kwargs)
        self.diag = Diagnostics(self, hardware_id="rehab_hmi")
        self.p = declare_parameters(self, PARAMETERS)
        self.add_on_set_parameters_callback(parameter_guard(PARAMETERS, self.on_parameters))
        self.rate_hz = float(self.p["rate_hz"])
        self.dt = period_ns(self.rate_hz) * 1e-9
        self.store = RuleStore(load_rules(self.p["rules_file"] or None))
        self.model: RobotModel | None = None
        self.spec: ExerciseSpec | None = None
        self.session: ExerciseSession | None = None
        self.refused: str | None = None
        self.states: dict[int, JointState] = {}
        self.wrenches: dict[str, dict[int, np.ndarray]] = {s: {} for s in SENSORS}
        self.last_step = -1
        self.tared = not self.p["tare"]
        self.done = False
        self.results_written = False
        self.started = False      # the session's first step (its mode and start) is done

        self.pub_mode = self.create_publisher(ControlMode, MODE, LATCHED_QOS)
        self.pub_plan = self.create_publisher(ExercisePlan, PLAN, LATCHED_QOS)
        self.pub_ref = self.loop_publisher(Reference, REFERENCE)
        self.open_when_matched(self.pub_ref, self.p["wait_subscribers"], self.try_step)
        self.pub_safety = self.create_publisher(SafetyStatus, SAFETY, SAFETY_QOS)
        self.create_subscription(String, ROBOT_DESCRIPTION, self.on_description, LATCHED_QOS)
        self.loop_subscription(JointState, JOINT_STATES, self.on_state)
        for s in SENSORS:
            self.loop_subscription(WrenchStamped, WRENCH_PREFIX + s, lambda m, s=s: self.on_wrench(s, m),
                                     LOOP_QOS)
        self.create_subscription(SafetyStatus, SAFETY, self.on_safety, SAFETY_QOS)
        self.create_service(StartExercise, START_SERVICE, self.on_start_service)
        self.create_service(StopReset, HMI_ESTOP_SERVICE, self.on_estop_service)
        self.create_service(StopReset, HMI_RESET_SERVICE, self.on_reset_service)
        for name, (event, category) in THERAPIST_STOPS.items():
            self.create_service(StopReset, name, lambda rq, rs, e=event, c=category: self.on_therapist_stop(rq, rs, e, c))
        self.pub_results = self.create_publisher(String, RESULTS, RESULTS_QOS)
        self.tare_client = self.create_client(Trigger, TARE_SERVICE)
        self.estop_client = self.create_client(StopReset, ESTOP_SERVICE)
        self.plant_fault: str | None = None
        self.create_timer(0.01, self.supervise, clock=WALL_CLOCK)
        self.tare_pending = False

    # ------------------------------------------------------------ configuration
    def on_parameters(self, changes: dict) -> str | None:
        if "rules_file" in changes:
            reason = self.store.reload(changes["rules_file"] or str(load_rules().source))
            if reason:
                self.diag.report(WARN, "rejected rules", f"{reason}; keeping the last valid rules")
                return reason
        self.p.update(changes)
        return None

    def profile(self):
        p = settings_from(PatientSettings, self.p)
        return make_profile(mass_kg=p.mass_kg, height_m=p.height_m, age_years=p.age_years,
                            muscle_tone=p.muscle_tone, side=p.side, thigh_length_m=p.thigh_length_m or None,
                            calf_length_m=p.calf_length_m or None, patient_id=p.patient_id,
                            max_mass_kg=self.store.rules.data["device"]["max_patient_mass_kg"])

    def request_from_params(self) -> ExerciseRequest:
        return settings_from(ExerciseSettings, self.p).request()

    def on_description(self, msg: String) -> None:
        try:
            model = RobotModel.from_urdf_string(msg.data)
        except Exception as exc:  # noqa: BLE001
            self.diag.report(ERROR, "rejected robot_description", f"cannot load the URDF: {exc}")
            return
        if list(model.joint_names) != list(JOINTS):
            self.diag.report(ERROR, "rejected robot_description",
                             f"the HMI drives Physiotherobot ({', '.join(JOINTS)}), not {model.joint_names}")
            return
        self.model = model
        if self.p["exercise"] and self.spec is None and self.refused is None:
            self.prepare(self.request_from_params())

    def prepare(self, req: ExerciseRequest, from_service: bool = False) -> str | None:
        """Plan the exercise (rules, patient, device) or refuse it with the reason. A refusal of the
        start-up exercise ends the node (nothing runs); one asked for by the service is only answered."""
        try:
            prof = self.profile()
            spec = plan_exercise(self.store.rules, prof, req)
            teaching, taught_max = None, None
            if req.exercise in ("replay", "reactive"):
                if not self.p["teaching_file"]:
                    raise Refusal(f"{req.exercise} needs a stored teaching (teaching_file)")
                teaching = json.loads(Path(self.p["teaching_file"]).read_text())
                taught_max = teaching.get("max_force_n")
            session = ExerciseSession(spec, self.model, self.dt, teaching, taught_max)
        except (Refusal, ProfileError, ValueError, OSError) as exc:
            if from_service:
                self.diag.report(WARN, "exercise refused", str(exc))
            else:
                self.refuse(str(exc))
            return str(exc)
        self.spec, self.session = spec, session
        session.supervisor.tared = self.tared
        self.publish_plan(spec)
        self.get_logger().info(f"exercise {req.exercise} on {req.movement} accepted for {prof.patient_id}")
        self.request_tare()
        return None

    def refuse(self, reason: str) -> None:
        self.refused = reason
        self.session = None
        self.diag.report(ERROR, "exercise refused", reason)
        self.publish_safety(SafetyStatus.STATE_STOPPED, f"exercise refused: {reason}", 0, latched=True)
        self.write_results({"outcome": "refused", "reason": reason})
        self.done = True

    def request_tare(self) -> None:
        if self.tared or self.tare_pending:
            return
        if not self.tare_client.service_is_ready():
            return  # supervise() retries
        self.tare_pending = True
        fut = self.tare_client.call_async(Trigger.Request())
        fut.add_done_callback(self.on_tared)

    def on_tared(self, fut) -> None:
        self.tare_pending = False
        res = fut.result()
        if res is not None and res.success:
            self.tared = True
            if self.session is not None:
                self.session.supervisor.tared = True
            self.get_logger().info(f"force sensors tared: {res.message}")
            self.try_step()
        else:
            self.diag.report(ERROR, "tare failed", res.message if res else "no answer")

    def supervise(self) -> None:
        if self.session is not None and not self.tared:
            self.request_tare()

    # ------------------------------------------------------------ inputs
    def on_state(self, msg: JointState) -> None:
        k = step_of(msg.header.stamp, self.rate_hz)
        self.states[k] = msg
        self.try_step()

    def on_wrench(self, sensor: str, msg: WrenchStamped) -> None:
        k = step_of(msg.header.stamp, self.rate_hz)
        f = msg.wrench.force
        self.wrenches[sensor][k] = np.array([f.x, f.y, f.z])
        self.try_step()

    def on_safety(self, msg: SafetyStatus) -> None:
        if msg.source == self.get_name():
            return
        if msg.state in (SafetyStatus.STATE_SAFE_HOLD, SafetyStatus.STATE_ESTOP):
            self.plant_fault = f"{msg.source} {msg.state_name}: {msg.reason}"

    def try_step(self) -> None:
        if self.model is None or not self.gate_open:
            return
        if self.p["idle_hold"] and (self.session is None or not self.tared):
            self.hold_idle()
            return
        if self.session is None or not self.tared:
            return
        for k in sorted(self.states):
            if k <= self.last_step:
                del self.states[k]
                continue
            if any(k not in self.wrenches[s] for s in SENSORS):
                return
            self.process(k, self.states.pop(k), {s: self.wrenches[s].pop(k) for s in SENSORS})
            for s in SENSORS:
                for old in [x for x in self.wrenches[s] if x <= k]:
                    del self.wrenches[s][old]

    def hold_idle(self) -> None:
        """No exercise yet (idle_hold): the reference of step k+1 is the limb's position at step k."""
        for k in sorted(self.states):
            js = self.states.pop(k)
            for s in SENSORS:
                for old in [x for x in self.wrenches[s] if x <= k]:
                    del self.wrenches[s][old]
            if k <= self.last_step:
                continue
            q = self.joint_vectors(js)
            if q is None:
                continue
            hold = (q[0], np.zeros(len(JOINTS)), np.zeros(len(JOINTS)))   # q[0]: the positions
            if self.last_step < 0:
                self.publish_reference(k, hold)
            self.publish_reference(k + 1, hold)
            self.last_step = k

    def joint_vectors(self, js: JointState) -> tuple[np.ndarray, np.ndarray] | None:
        index = {n: i for i, n in enumerate(js.name)}
        try:
            return (np.array([js.position[index[n]] for n in JOINTS]),
                    np.array([js.velocity[index[n]] for n in JOINTS]))
        except (KeyError, IndexError):
            self.diag.report(WARN, "rejected joint state", f"joint state lacks {JOINTS}")
            return None

    def process(self, k: int, js: JointState, forces: dict[str, np.ndarray]) -> None:
        qv = self.joint_vectors(js)
        if qv is None:
            return
        q, v = qv
        t = k * self.dt
        if not self.started:
            try:
                out = self.session.start(t, q)
            except ValueError as exc:
                if self.p["idle_hold"]:   # an exercise the service started: refuse it, keep holding
                    self.diag.report(WARN, "exercise refused", str(exc))
                    self.write_results({"outcome": "refused", "reason": str(exc)})
                    self.session = self.spec = None
                    self.publish_reference(k + 1, (q, np.zeros(len(JOINTS)), np.zeros(len(JOINTS))))
                    self.last_step = k
                    return
                self.refuse(str(exc))
                return
            self.started = True
            self.publish_mode(out.mode)
            if self.last_step < 0:
                self.publish_reference(k, out.reference)
        fault, self.plant_fault = self.plant_fault, None
        if self.session.phase == "stopped":
            fault = None
        out = self.session.step(t, q, v, forces, fault)
        self.last_step = k
        for e in out.events:
            self.get_logger().info(e)
        if out.mode is not None:
            self.publish_mode(out.mode)
        if out.estop:
            self.call_estop(out.estop)
        if self.session.supervisor.stop is not None:
            st = self.session.supervisor.stop
            self.publish_safety(SafetyStatus.STATE_STOPPED, f"{st.event}: {st.reason}", st.category, latched=True,
                                step=k, once=True)
        self.publish_reference(k + 1, out.reference)
        if out.finished and not self.results_written:
            self.finish(k)

    def finish(self, k: int) -> None:
        s = self.session
        res = s.results()
        res.update(outcome=s.outcome, reason=s.reason, stops=[x.as_dict() for x in s.supervisor.history],
                   events=s.events, exercise=self.spec.exercise, movement=self.spec.movement,
                   parameters=self.spec.parameters())
        if self.spec.exercise == "teach":
            res["teaching"] = s.teaching_record()
        self.write_results(res)
        if s.outcome == "completed":
            self.publish_safety(SafetyStatus.STATE_FINISHED, "exercise completed", 0, latched=False, step=k)
        self.done = True

    def write_results(self, res: dict) -> None:
        self.results_written = True
        text = json.dumps(res, default=float)
        if self.p["results_file"]:
            Path(self.p["results_file"]).write_text(text)
        self.pub_results.publish(String(data=text))

    # ------------------------------------------------------------ services
    def on_start_service(self, request: StartExercise.Request, response: StartExercise.Response):
        if self.session is not None and not self.session.finished:
            response.accepted, response.reason = False, "an exercise is running"
            return response
        if self.model is None:
            response.accepted, response.reason = False, "no robot description yet"
            return response
        try:   # every value against its declaration first: a bad one changes nothing
            patient, exercise = start_settings(*start_fields(request), settings_from(PatientSettings, self.p),
                                               settings_from(ExerciseSettings, self.p))
        except ValueError as exc:
            self.diag.report(WARN, "rejected start request", f"{exc}; nothing changed")
            response.accepted, response.reason = False, str(exc)
            return response
        self.p.update(dataclasses.asdict(patient))
        req = exercise.request()
        self.refused, self.spec, self.session, self.started = None, None, None, False
        if not self.p["idle_hold"]:
            self.last_step = -1
        self.done = self.results_written = False
        reason = self.prepare(req, from_service=True)
        response.accepted, response.reason = reason is None, reason or "accepted"
        return response

    def on_estop_service(self, request: StopReset.Request, response: StopReset.Response):
        t = max(self.last_step, 0) * self.dt
        if self.session is not None:
            out = self.session.emergency_stop(t, request.requester, request.reason)
            if out.estop:
                self.call_estop(out.estop)
        else:
            self.call_estop(f"{request.requester}: {request.reason}")
        response.success, response.message = True, "emergency stop: brakes on, torque off (category 0), latched"
        return response

    def on_reset_service(self, request: StopReset.Request, response: StopReset.Response):
        if self.session is None:
            response.success, response.message = False, "no session"
            return response
        ok, msg = self.session.supervisor.reset(request.requester)
        response.success, response.message = ok, msg
        if ok:
            self.publish_safety(SafetyStatus.STATE_OK, msg, 0, latched=False)
        else:
            self.diag.report(WARN, "reset refused", msg)
        return response

    def on_therapist_stop(self, request: StopReset.Request, response: StopReset.Response, event: str,
                          category: int):
        """The therapist's pause (category 2, held) or stop (category 1, then brakes and torque off)."""
        if self.session is None or self.session.finished:
            response.success, response.message = False, "no exercise is running"
            return response
        t = max(self.last_step, 0) * self.dt
        out = self.session.therapist_stop(t, event, category, f"{request.requester}: {request.reason or event}")
        if out is None:
            response.success, response.message = False, "a stop is already latched: reset it first"
            return response
        self.publish_mode(out.mode)
        if out.estop:
            self.call_estop(out.estop)
        response.success, response.message = True, f"category {category} stop ({event})"
        return response

    def call_estop(self, reason: str) -> None:
        self.diag.report(ERROR, "emergency stop", reason)
        if self.estop_client.service_is_ready():
            self.estop_client.call_async(StopReset.Request(requester="hmi", reason=reason))

    # ------------------------------------------------------------ outputs
    def publish_mode(self, mode: ModeSpec | None) -> None:
        if mode is None:
            return
        stamp_ns = max(self.last_step, 0) * period_ns(self.rate_hz)
        self.pub_mode.publish(mode_message(mode, stamp_ns, WRENCH_PREFIX + self.spec.sensor))
        self.get_logger().info(f"mode: {mode.exercise}/{mode.phase}: {mode.law}")

    def publish_plan(self, spec: ExerciseSpec) -> None:
        self.pub_plan.publish(plan_message(spec, self.store.rules.version))

    def publish_reference(self, k: int, ref) -> None:
        s = self.session
        position_control = bool(s and s.mode and s.mode.law == "pid_gravity")
        plan_id = f"{self.spec.exercise}:{s.phase}" if self.spec else ""
        self.pub_ref.publish(reference_message(k, k * period_ns(self.rate_hz), ref, position_control, plan_id,
                                               int(s.reps) if s else 0))

    def publish_safety(self, state: int, reason: str, category: int, latched: bool, step: int = 0,
                       once: bool = False) -> None:
        key = (state, reason)
        if once and getattr(self, "_last_safety", None) == key:
            return
        self._last_safety = key
        m = SafetyStatus()
        m.header.stamp = ns_to_stamp(step * period_ns(self.rate_hz))
        m.source = self.get_name()
        m.state = state
        m.state_name = SafetyState(state).name
        m.stop_category = int(category)
        m.reason = reason
        m.latched = latched
        m.step = int(step)
        self.pub_safety.publish(m)


NODE_CLASS = HmiNode


def main(args: list[str] | None = None) -> int:
    # A refused exercise ends the node (and so the node set: nothing is run).
    return run_node(HmiNode, args, done=lambda n: n.refused is not None, linger_s=0.5)


if __name__ == "__main__":
    raise SystemExit(main())

