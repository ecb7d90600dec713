"""plant: the simulated robot + patient, and its hardware safety layer.

(Over 400 lines: one hardware driver's wiring — inputs, services, the
commander's supervision, stepping in two modes, outputs; everything it
computes is in core/, its parameter table in plant_parameters.py.)

A driver for real hardware would replace only this node. It publishes the
joint states (effort = the torque the motors applied), the force sensors'
wrenches, the patient's torque (ground truth of the simulation), the URDF
and the safety status; it takes effort commands from the one commander that
holds its command claim (/rehab/claim_command). Every other command is
rejected, counted and reported; a second answer to one step carrying the
holder's identity (someone copies it off the wire) puts it in safe hold.

Lockstep (default): the plant owns /clock and steps when the holder's
command for the current step has arrived (and, when the patient follows the
reference, the reference for that step). A live commander is waited for (the
session stays exact under load); only a silent one (``lockstep_timeout_s`` of
wall time) makes it step with its hold torque, counted. A commander that
leaves the graph (dies) puts the plant in safe hold at once, and the plant
then steps with its hold torque at the wall clock's pace.
Realtime: it steps on the wall clock once the commander has answered step
0; a late command is a counted deadline miss and the previous command is
held for that period.

Disturbance episodes (pan2013; ``core/disturbance.py``) are published on
/diagnostics (level OK, name ``plant: disturbance episodes``, one key/value
group ``episode<i>.<field>`` per episode) when stepping starts and again when
the session finishes, so a recorded bag says which parts were disturbed.
"""
from __future__ import annotations

import contextlib
import signal
import time

import numpy as np
from geometry_msgs.msg import WrenchStamped
from rclpy.duration import Duration
from rclpy.qos import HistoryPolicy, QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger

from rehab_contracts import cdr_layout
from rehab_contracts.cdr_layout import LayoutCache
from rehab_contracts.diagnostics import ERROR, OK, WARN, Diagnostics
from rehab_contracts.loop_manager import HARDWARE
from rehab_contracts.node_main import WALL_CLOCK, run_node
from rehab_contracts.params import declare_parameters
from rehab_contracts.peer_fault import PEER_DIED_SIGNAL, peer_fault_reason, read_peer_deaths
from rehab_contracts.qos import LATCHED_QOS, LOOP_QOS, SAFETY_QOS
from rehab_contracts.rehab_node import RehabNode
from rehab_contracts.robot_model import RobotModel
from rehab_contracts.stamps import ns_to_stamp, period_ns
from rehab_contracts.timed_reader import TimedReader
from rehab_contracts.topics import (
    CLAIM_SERVICE,
    CLOCK,
    COMMAND,
    ESTOP_SERVICE,
    JOINT_STATES,
    PATIENT_EFFORT,
    REFERENCE,
    RESET_SERVICE,
    ROBOT_DESCRIPTION,
    SAFETY,
    TARE_SERVICE,
    WRENCH_PREFIX,
)
from rehab_hw_sim.core.command_gate import FOREIGN, INVALID, WRONG_STEP, CommandGate, RejectionDigest
from rehab_hw_sim.core.latency import LatencyStats
from rehab_hw_sim.core.plant_core import PlantCore, safety_layer_for
from rehab_hw_sim.core.robots import resolve_robot_urdf
from rehab_hw_sim.core.safety_layer import SafetyState
from rehab_hw_sim.core.simulation import PlantConfig
from rehab_hw_sim.hardware.loader import SIM, driver_config, make_component
from rehab_hw_sim.plant_parameters import PARAMETERS
from rehab_msgs.msg import EffortCommand, Reference, SafetyStatus
from rehab_msgs.srv import ClaimCommand, StopReset

__all__ = ["PARAMETERS", "PlantNode", "main"]

REJECTED = {FOREIGN: "rejected foreign command", WRONG_STEP: "rejected command (wrong step)",
            INVALID: "rejected command"}
# The command reader keeps every sample until the plant takes it (reliable
# flow control holds a flooding writer back), so no command reaches the
# plant uncounted and a flood never overwrites the holder's.
COMMAND_READER_QOS = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=LOOP_QOS.reliability,
                                durability=LOOP_QOS.durability)


class PlantNode(RehabNode):
    linger_s = 0.5
    loop_role = HARDWARE

    def __init__(self, **kwargs) -> None:
        super().__init__("plant", **kwargs)
        self.diag = Diagnostics(self, hardware_id="rehab_hw_sim")
        self.p = declare_parameters(self, PARAMETERS)
        p = self.p
        urdf_path = resolve_robot_urdf(p["robot"])
        self.urdf = urdf_path.read_text()
        self.model = RobotModel.from_urdf_string(self.urdf)
        n = self.model.nq
        self.rate_hz = float(p["rate_hz"])
        self.period_ns = period_ns(self.rate_hz)
        dt = self.period_ns * 1e-9
        # The hardware component (the simulation, or a driver) below the
        # plant's own safety layer, limits and watchdog (core/plant_core.py).
        cfg = PlantConfig.from_params(p, n, dt)
        spec = p["hardware"]
        self.hw = make_component(spec, self.model, p if spec == SIM else driver_config(spec, p), dt)
        self.sim = PlantCore(self.hw, safety_layer_for(self.model, cfg), dt)
        self.sim.safety.limits.reset_ramp_s = float(p["reset_ramp_s"])
        self.sim.configure()
        self.faults_reported = 0
        self.limb = getattr(self.hw, "limb", None)
        self.names = list(self.model.joint_names)
        self.gate = CommandGate(self.names, published=-1)   # commands are due once their step's state is out
        self.rejections = RejectionDigest()                   # rejection WARNs: the first few, then summaries
        self.name_index = self.gate.index
        self.lockstep = p["mode"] == "lockstep"
        self.max_steps = int(round(p["duration_s"] * self.rate_hz)) if p["duration_s"] > 0 else None
        self.need_reference = p["patient_share"] > 0

        # Outputs
        rate = float(p["publish_rate_hz"])
        self.pub_state = self.loop_publisher(JointState, JOINT_STATES, rate_hz=rate)
        self.pub_clock = self.loop_publisher(Clock, CLOCK, LOOP_QOS)
        self.pub_patient = self.loop_publisher(JointState, PATIENT_EFFORT, rate_hz=rate)
        self.pub_wrench = self.loop_publisher(WrenchStamped, WRENCH_PREFIX + p["wrench_sensor"], rate_hz=rate) \
            if p["wrench_sensor"] in self.sim.info.force_sensors else None
        # every other force sensor of the component (the limb's thigh and calf cuffs)
        self.pub_limb = {name: self.loop_publisher(WrenchStamped, WRENCH_PREFIX + name, rate_hz=rate)
                         for name in self.sim.info.force_sensors if name != p["wrench_sensor"]}
        self.pub_safety = self.loop_publisher(SafetyStatus, SAFETY, SAFETY_QOS, typed=False)
        self.pub_description = self.create_publisher(String, ROBOT_DESCRIPTION, LATCHED_QOS)
        self.pub_description.publish(String(data=self.urdf))
        # The loop topics' CDR layouts (no message object per message)
        self.lay_state = cdr_layout.joint_state(self.names)
        self.lay_patient = cdr_layout.joint_state(self.names, position=False, velocity=False)
        self.lay_clock = cdr_layout.clock()
        self.lay_safety = LayoutCache(cdr_layout.safety_status, limit=16)
        self.wrench_out = {}
        if self.pub_wrench is not None:
            self.wrench_out[p["wrench_sensor"]] = (self.pub_wrench, cdr_layout.wrench_stamped(p["pedal_frame"]))
        for name, pub in self.pub_limb.items():
            self.wrench_out[name] = (pub, cdr_layout.wrench_stamped(name + "_sensor"))
        self.wrench_topics = {name: WRENCH_PREFIX + name for name in self.wrench_out}

        # Inputs. Composed with its commander, the holder's commands come
        # directly; what DDS still delivers is foreign traffic (or the copy
        # of a direct command), handled by on_dds_command.
        # Alone in its process, every command comes from DDS, taken with when it was sent (the
        # gate refuses one sent before its step's state went out, whenever it is taken).
        self.cmd_reader = (None if self.composed else
                           TimedReader(self, EffortCommand, COMMAND, COMMAND_READER_QOS, self.drain_commands))
        self.sub_cmd = (self.cmd_reader.subscription if self.cmd_reader is not None else
                        self.loop_subscription(EffortCommand, COMMAND, self.on_command, COMMAND_READER_QOS,
                                               dds_callback=self.on_dds_command))
        # The reference is read only when the patient model follows it.
        self.sub_ref = (self.loop_subscription(Reference, REFERENCE, self.on_reference)
                        if self.need_reference else None)
        self.create_service(ClaimCommand, CLAIM_SERVICE, self.on_claim)
        self.create_service(StopReset, ESTOP_SERVICE, self.on_estop)
        self.create_service(StopReset, RESET_SERVICE, self.on_reset)
        self.create_service(Trigger, TARE_SERVICE, self.on_tare)

        # Step bookkeeping
        self.command: np.ndarray | None = None      # valid command for the current step
        self.command_resolved = False               # the current step's command arrived (valid or not)
        self.last_command = np.zeros(n)              # realtime: held on a deadline miss
        self.references: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self.last_reference: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self.counters = {"deadline_misses": 0, "lockstep_timeouts": 0, "commander_faults": 0, "late_periods": 0}
        self.latency = LatencyStats()            # state published -> its command accepted
        self.late_tolerance_ns = self.period_ns // 5
        self.started = False
        self.answered = False                       # realtime: the commander answered step 0
        self.finished = False
        self.free_running_since: float | None = None  # lockstep without a commander: wall-paced hold
        self.free_steps = 0
        self.peer_fault: str | None = None
        self.wait_since = time.monotonic()
        self.ready_since: float | None = None
        self.last_safety = (-1, "")
        self.wall_start = 0.0
        self._graph_check = 0.0
        self._node_seen = True           # the holder's node at the last graph check
        self._absent_since: float | None = None   # since when the holder is missing from the graph
        self._draining = False
        self.late_counted = False     # commands counted after the last status (draining() sends it again)
        self._ack_wait_since: float | None = None    # draining(): since when the plant waits for acks
        self._closing = False             # finish(): the reader's queue counted before the last status
        self.published_ns = time.perf_counter_ns()
        self.loop_finish = False                    # managed: the session's last state is out, finish after it
        try:
            signal.signal(PEER_DIED_SIGNAL, self._on_peer_died_signal)
        except ValueError:  # not the main thread (tests): the runner's signal is not needed there
            pass

        self.create_timer(0.005, self.supervise, clock=WALL_CLOCK)
        self.tick_timer = (None if self.lockstep or self.composed else
                           self.create_timer(1.0 / self.rate_hz, self.realtime_tick, clock=WALL_CLOCK))
        self.get_logger().info(
            f"plant '{p['robot']}' ({n} joints: {', '.join(self.names)}), {p['mode']} at {self.rate_hz:g} Hz")

    # ------------------------------------------------------------------ hooks
    def session_done(self) -> bool:
        return self.finished and self.p["exit_when_finished"]

    #: after the session, how long the plant waits for its readers to acknowledge its last states [s]
    ACK_WAIT_S = 5.0

    def draining(self) -> bool:
        """After the session: commands counted since its last status get a
        last status again; and the plant stays while a reliable reader has
        not acknowledged its last states (at most ACK_WAIT_S: a writer's
        unacknowledged samples die with its process — a loaded CI run's
        recorder lost the last 379 states of a distributed session so)."""
        if self.late_counted:
            with self.manager.lock if self.manager is not None else contextlib.nullcontext():
                self.late_counted = False
                self.publish_safety(force=True, finished=True)
        if self.composed or not self.started:
            return False
        now = time.monotonic()
        if self._ack_wait_since is None:
            self._ack_wait_since = now
        if now - self._ack_wait_since >= self.ACK_WAIT_S:
            return False
        pubs = [self.pub_state, self.pub_patient, self.pub_safety, *(pub for pub, _ in self.wrench_out.values())]
        return not all(pub.wait_for_all_acked(Duration(seconds=0)) for pub in pubs)

    def take_periodic(self):
        """Realtime: hand the period to the process's own loop (run_nodes'
        Ticker, or the loop manager's: a dedicated, precise period) instead
        of an executor timer."""
        if self.composed and not self.lockstep:
            return self.period_ns, self.realtime_tick
        if self.tick_timer is None:
            return None
        self.destroy_timer(self.tick_timer)
        self.tick_timer = None
        return self.period_ns, self.realtime_tick

    def on_peer_fault(self, reason: str) -> None:
        """A node of the session failed: safe hold now, recorded."""
        self.commander_lost(reason)

    def _on_peer_died_signal(self, signum, frame) -> None:  # noqa: ARG002
        self.peer_fault = "runner"   # what died is read from the runner's file (take_peer_fault)

    def take_peer_fault(self) -> None:
        """The runner's word that a node died (SIGUSR1): safe hold, recorded, naming what died."""
        self.peer_fault = None
        self.commander_lost(peer_fault_reason(read_peer_deaths(), self.gate.claim.holder))

    def stopping(self) -> None:
        """Stopped before the session's end (SIGINT, SIGTERM, SIGHUP): the
        safe state, recorded, and no more steps, so the loop goes quiet and
        the recorder (composed: in this process) drains and closes the bag."""
        if not self.finished and self.started:
            self.sim.safety.enter_safe_hold(self.sim.t, self.sim.q, "plant stopped mid-session")
            self.publish_safety(force=True)
            self.finished = True
            # the recorder (another process) must have it before this one goes (at most 5 s: the runner
            # waits 10 s for a process to stop; a loaded machine's recorder may take more than 0.5 s to ack)
            getattr(self.pub_safety, "dds", self.pub_safety).wait_for_all_acked(Duration(seconds=5.0))

    def close(self) -> None:
        """Closed before the session's end: the safe state first, recorded;
        then the hardware component lets go of its device (a driver's bus)."""
        self.stopping()
        shutdown = getattr(self.hw, "shutdown", None)
        if callable(shutdown):
            try:
                shutdown()
            except Exception as exc:  # noqa: BLE001 - closing must finish; say what failed
                self.get_logger().error(f"hardware shutdown failed: {exc!r}")

    def destroy_node(self) -> None:
        if self.cmd_reader is not None:
            self.cmd_reader.close()
        super().destroy_node()

    # ------------------------------------------------------------------ time
    def stamp(self, step: int | None = None):
        return ns_to_stamp((self.sim.step_index if step is None else step) * self.period_ns)

    # ------------------------------------------------------------------ inputs
    def on_dds_command(self, msg: EffortCommand) -> None:
        """Composed: DDS carries only copies of the holder's direct commands
        (dropped) and foreign traffic (rejected, counted)."""
        if msg.commander == self.gate.claim.holder and msg.claim == self.gate.claim.claim:
            return
        self.on_command(msg)

    def on_command(self, msg: EffortCommand, sent_ns: int | None = None) -> None:
        """`sent_ns`: when it was sent (DDS's source timestamp), where the reader knows."""
        if self.finished:
            if self.started:
                # taken before the end, handled after it (an executor callback that waited for the loop's
                # lock while the session finished): counted, nothing applied; the last status is sent again
                verdict = self.gate.check(msg.commander, int(msg.claim), int(msg.step), self.sim.step_index,
                                          msg.name, msg.effort, sent_ns)
                self.late_counted = self.late_counted or verdict.kind is not None
            return
        verdict = self.gate.check(msg.commander, int(msg.claim), int(msg.step), self.sim.step_index,
                                  msg.name, msg.effort, sent_ns)
        if self._closing:      # the session's end: only counted, nothing applied (finish())
            if verdict.kind is not None:
                self.reject(verdict.kind, verdict.reason)
            return
        if verdict.kind is not None:
            self.reject(verdict.kind, verdict.reason)
            if verdict.impersonation and self.started:
                self.sim.safety.enter_safe_hold(self.sim.t, self.sim.q, f"command stream impersonated: {verdict.reason}")
                self.publish_safety()   # on the change only: one status per impersonating command was a burst
                # of thousands that pushed the hold's own status out of a reader's history (lost from the bag)
            if verdict.kind == INVALID and self.lockstep and self.started:
                # The holder answered this step with a bad command: step now
                # with the hold torque (lockstep never deadlocks).
                self.command, self.command_resolved = None, True
                self.try_advance()
            return
        self.latency.add(time.perf_counter_ns() - self.published_ns)
        if self.lockstep:
            self.command, self.command_resolved = verdict.tau, True
            self.try_advance()
        else:
            self.command = verdict.tau
            if not self.answered and self.started:
                self.answered = True
                self.sim.safety.last_valid_t = self.sim.t  # the first period starts now

    def drain_commands(self) -> None:
        """Take every command DDS holds for the plant now, each period, not
        one per executor turn: composed (the executor gets a turn between
        loop deliveries) or realtime (one turn per period, if time is left),
        a flood from a foreign publisher would otherwise overflow the
        reader's history, its commands lost uncounted, and delay the holder's."""
        sub = getattr(self.sub_cmd, "dds", self.sub_cmd)
        if sub is None or self._draining:
            return
        self._draining = True
        try:
            while not self.finished:
                with sub.handle:
                    taken = sub.handle.take_message(sub.msg_type, sub.raw)
                if taken is None:
                    return
                if self.cmd_reader is not None:
                    self.on_command(taken[0], taken[1].get("source_timestamp"))
                else:
                    sub.callback(taken[0])
        finally:
            self._draining = False

    def reject(self, kind: str, reason: str) -> None:
        """Counted by the gate already; reported one by one only at first
        (a flood must not flood /diagnostics), then in summaries."""
        if self.rejections.note(kind, reason):
            self.diag.report(WARN, REJECTED[kind], reason, stamp=self.stamp())

    def report_rejections(self, force: bool = False) -> None:
        for kind, n, last in self.rejections.due(time.monotonic(), force):
            self.diag.report(WARN, REJECTED[kind], f"{n} more since the last report ({self.gate.rejected[kind]} in "
                             f"all); the last: {last}", stamp=self.stamp(), values={"since_last_report": n},
                             log=False)

    def on_reference(self, msg: Reference) -> None:
        n = len(self.names)
        if not (len(msg.name) == len(msg.position) == len(msg.velocity) == len(msg.acceleration) == n) or \
                any(nm not in self.name_index for nm in msg.name):
            self.diag.report(WARN, "rejected reference", "reference does not match the robot's joints",
                             stamp=self.stamp())
            return
        vals = np.array([msg.position, msg.velocity, msg.acceleration], dtype=float)
        if not np.all(np.isfinite(vals)):
            self.diag.report(WARN, "rejected reference", "reference has non-finite values", stamp=self.stamp())
            return
        order = [self.name_index[nm] for nm in msg.name]
        ref = np.empty((3, n))
        ref[:, order] = vals
        if msg.step >= self.sim.step_index:
            self.references[int(msg.step)] = (ref[0], ref[1], ref[2])
        self.last_reference = (ref[0], ref[1], ref[2])
        if self.lockstep:
            self.try_advance()

    # ------------------------------------------------------------------ services
    def on_claim(self, request: ClaimCommand.Request, response: ClaimCommand.Response):
        claim = self.gate.claim
        if request.release:
            ok, message = claim.release(request.commander)
        else:
            ok, message = claim.request(request.commander, self.node_alive)
            if ok:
                self.free_running_since = None
        self.diag.report(OK if ok else WARN, "command claim", message, stamp=self.stamp())
        response.granted, response.claim, response.holder, response.message = ok, claim.claim, claim.holder, message
        self.publish_safety(force=True)
        return response

    def on_estop(self, request: StopReset.Request, response: StopReset.Response):
        reason = f"requested by {request.requester or 'unknown'}: {request.reason or 'no reason given'}"
        self.sim.safety.emergency_stop(self.sim.t, reason)
        # the wall time the plant was in ESTOP (a session's e-stop latency, `rehab bench`)
        self.diag.report(ERROR, "emergency stop", reason, stamp=self.stamp(),
                         values={"wall_time_s": f"{time.time():.6f}"})
        self.publish_safety(force=True)
        response.success, response.message = True, "emergency stop engaged (brakes on, torque off, latched)"
        return response

    def on_reset(self, request: StopReset.Request, response: StopReset.Response):
        cleared = self.sim.reset()
        self.diag.report(OK, "reset", f"{cleared} cleared by {request.requester or 'unknown'}",
                         stamp=self.stamp())
        self.publish_safety(force=True)
        response.success, response.message = True, f"cleared {cleared}"
        return response

    def on_tare(self, request: Trigger.Request, response: Trigger.Response):
        tare = getattr(self.hw, "tare", None)
        tared = tare() if callable(tare) else None
        if tared is None:
            response.success, response.message = False, "this plant has no force sensor"
            return response
        response.success, response.message = True, f"{tared} force sensor(s) tared"
        return response

    # ------------------------------------------------------------------ the commander
    def node_alive(self, name: str) -> bool:
        return name in self.get_node_names()

    #: the holder must be missing from the graph this long before it counts as gone [s]: on a loaded machine
    #: discovery may drop a starved process's endpoints for a moment (a commander that died is reported by the
    #: runner at once, and a silent one trips the watchdog or the lockstep timeout whatever the graph says)
    COMMANDER_ABSENT_S = 0.5

    def commander_present(self, now: float) -> bool:
        """Is the claim holder still there? Its command publisher matched
        (checked every call) and its node in the graph (every 0.1 s), or
        missing for less than COMMANDER_ABSENT_S."""
        holder = self.gate.claim.holder
        if not holder:
            return False
        seen = self.sub_cmd.get_publisher_count() >= 1
        if seen and now - self._graph_check >= 0.1:
            self._graph_check = now
            seen = self.composed or self.node_alive(holder)
            self._node_seen = seen
        elif seen:
            seen = self._node_seen
        if seen:
            self._absent_since = None
            return True
        if self._absent_since is None:
            self._absent_since = now
        return now - self._absent_since < self.COMMANDER_ABSENT_S

    def commander_lost(self, reason: str) -> None:
        """Safe hold within this period, recorded; in lockstep the plant then
        steps with its hold torque at the wall clock's pace."""
        if self.free_running_since is not None or self.finished:
            return
        self.counters["commander_faults"] += 1
        self.sim.safety.enter_safe_hold(self.sim.t, self.sim.q, reason)
        self.diag.report(ERROR, "commander lost", reason, stamp=self.stamp())
        self.publish_safety(force=True)
        if self.lockstep and self.started:
            self.free_running_since, self.free_steps = time.monotonic(), 0
            if not self.composed:   # managed, the loop steps (with the hold torque, at the wall clock's pace)
                self.command, self.command_resolved = None, True
                self.advance(force=True)

    # ------------------------------------------------------------------ stepping
    def supervise(self) -> None:
        """Start once the graph is there; watch the commander; in lockstep,
        step with the hold torque when it is silent or gone."""
        if self.finished:
            return
        self.report_rejections()
        if self.started:
            self.drain_commands()   # waiting for the holder: take what DDS queued (a flood) here, not one per turn
        now = time.monotonic()
        if not self.started:
            self.wait_for_graph(now)
            return
        if self.peer_fault is not None:
            self.take_peer_fault()
        elif self.free_running_since is None and not self.commander_present(now):
            holder = self.gate.claim.holder
            self.commander_lost(f"commander '{holder}' left the graph" if holder
                                else "no commander holds the command claim")
        if not self.lockstep:
            return
        if self.free_running_since is not None and self.composed:
            return
        if self.free_running_since is not None:
            due = int((now - self.free_running_since) * self.rate_hz)
            while self.free_steps < due and not self.finished:
                self.free_steps += 1
                self.command, self.command_resolved = None, True
                self.advance(force=True)
            return
        limit = self.p["start_timeout_s"] if self.sim.step_index == 0 else self.p["lockstep_timeout_s"]
        if now - self.wait_since > limit:
            missing = "command" if not self.command_resolved else "reference"
            self.counters["lockstep_timeouts"] += 1
            self.diag.report(WARN, "lockstep timeout",
                             f"no {missing} for step {self.sim.step_index} within {limit} s", stamp=self.stamp())
            # A silent input is a lost one: safe hold, then the hold torque at the wall clock's pace.
            who = f"commander '{self.gate.claim.holder}'" if missing == "command" else "the reference"
            self.commander_lost(f"{who} silent for {limit} s (no {missing} for step {self.sim.step_index})")

    def wait_for_graph(self, now: float) -> None:
        """Start once the graph is there (both modes): matched endpoints, not
        just discovered ones, so step 0 is not lost, and the command claim
        held, so only the holder's commands are applied."""
        ready = (self.pub_state.get_subscription_count() >= self.p["wait_subscribers"]
                 and self.sub_cmd.get_publisher_count() >= 1 and bool(self.gate.claim.holder)
                 and (not self.need_reference or self.sub_ref.get_publisher_count() >= 1))
        if ready and self.ready_since is None:
            self.ready_since = now
        if ready and now - self.ready_since >= self.p["start_grace_s"]:
            self.start()
        elif self.p["start_timeout_s"] > 0 and now - self.wait_since > self.p["start_timeout_s"]:
            self.diag.report(ERROR, "start timeout",
                             f"graph not ready after {self.p['start_timeout_s']} s "
                             f"({self.pub_state.get_subscription_count()} state subscribers, "
                             f"{self.sub_cmd.get_publisher_count()} command publishers, command claim held by "
                             f"'{self.gate.claim.holder or 'nobody'}'); starting anyway")
            self.start()

    def start(self) -> None:
        self.sim.activate()
        self.started = True
        self.wall_start = self.wait_since = time.monotonic()
        self.publish_episodes()
        if not self.composed:    # managed: the loop's first period reads and broadcasts state 0
            self.publish_measurement()

    def publish_episodes(self) -> None:
        """The disturbance episodes on /diagnostics (OK), for the bag's analysis."""
        d = getattr(self.hw, "disturbance", None)
        if d is None or not d.episodes:
            return
        values: dict = {"scale": d.scale, "seed": self.p["seed"], "joint": self.names[d.joint],
                        "episodes": len(d.episodes)}
        for i, ep in enumerate(d.describe()):
            for key, v in ep.items():
                values[f"episode{i}.{key}"] = v
        kinds = ", ".join(f"{e['kind']} {e['start_s']:g}+{e['duration_s']:g} s" for e in d.describe())
        self.diag.report(OK, "disturbance episodes", f"{len(d.episodes)} episode(s): {kinds}",
                         stamp=self.stamp(), values=values, log=False)

    def try_advance(self) -> None:
        if not self.started or self.finished or not self.command_resolved or self.free_running_since is not None:
            return
        if self.need_reference and self.sim.step_index not in self.references:
            return
        self.advance()

    def advance(self, force: bool = False) -> None:
        k = self.sim.step_index
        ref = self.references.pop(k, None)
        if ref is None and self.need_reference and not force:
            return
        self.sim.step(self.command, ref)
        for old in [s for s in self.references if s <= k]:
            del self.references[old]
        self.command, self.command_resolved = None, False
        self.after_step()

    def realtime_tick(self, late_ns: int | None = None) -> None:
        if self.finished or not self.started:
            return
        if self.peer_fault is not None:
            # in this period: at 1 kHz under load the executor (supervise) may be many turns behind,
            # and the runner stops the session half a second after its signal
            self.take_peer_fault()
        self.drain_commands()
        if not self.answered:
            return
        if late_ns is not None and late_ns > self.late_tolerance_ns:
            self.counters["late_periods"] += 1
        cmd, fresh = self.command, self.command is not None
        if cmd is None:
            # Deadline miss: hold the previous command for this period; it
            # does not feed the watchdog, so a silent controller still trips it.
            self.counters["deadline_misses"] += 1
            cmd = self.last_command if self.sim.step_index > 0 else None
        else:
            self.last_command = cmd
        self.command = None
        ref = self.references.pop(self.sim.step_index, None) or self.last_reference
        self.sim.step(cmd, ref, fresh=fresh)
        self.references = {s: r for s, r in self.references.items() if s >= self.sim.step_index}
        self.after_step()

    def after_step(self) -> None:
        self.wait_since = time.monotonic()
        if len(self.sim.faults) > self.faults_reported:
            self.report_faults()
        if self.composed:
            return   # the next period's loop_read broadcasts the state (and the loop ends the session)
        self.drain_commands()
        if self.max_steps is not None and self.sim.step_index >= self.max_steps:
            self.publish_measurement()
            self.finish()
            return
        self.publish_measurement()

    def finish(self) -> None:
        # what the command reader still holds arrived during the session: counted (a foreign flood's
        # last commands) before the last status says how many were rejected; nothing is applied now
        self._closing = True
        self.drain_commands()
        self.finished = True
        self.report_rejections(force=True)
        self.publish_episodes()
        wall = time.monotonic() - self.wall_start
        rtf = self.sim.t / wall if wall > 0 else float("inf")
        self.publish_safety(force=True, finished=True)
        counts = {**self.counters, **{f"rejected_{k}": v for k, v in self.gate.rejected.items()},
                  **self.latency.summary()}
        self.diag.report(OK, "finished", f"{self.sim.step_index} steps in {wall:.3f} s wall", stamp=self.stamp(),
                         values={"steps": self.sim.step_index, "sim_s": f"{self.sim.t:.6f}", "wall_s": f"{wall:.6f}",
                                 "real_time_factor": f"{rtf:.4f}", **counts}, log=False)
        self.get_logger().info(
            f"finished: {self.sim.step_index} steps, {self.sim.t:.3f} s simulated in {wall:.2f} s wall "
            f"(real-time factor {rtf:.2f}); timeouts {self.counters['lockstep_timeouts']}, "
            f"rejected {self.gate.rejected_total} ({self.gate.rejected}), "
            f"deadline misses {self.counters['deadline_misses']}")

    # ------------------------------------------------------------------ the managed loop (loop_manager)
    def loop_started(self) -> bool:
        return self.started and not self.finished

    def loop_done(self) -> bool:
        return self.finished

    def loop_free_running(self) -> bool:
        return self.free_running_since is not None

    def loop_ready(self) -> bool:
        return True

    def loop_read(self, ls) -> None:
        """Period k begins: state k read and broadcast (safety status first)."""
        k = self.sim.step_index
        self.publish_measurement()
        st = self.sim.state
        ls.step, ls.stamp_ns, ls.state, ls.names = k, k * self.period_ns, st, self.names
        for name, topic in self.wrench_topics.items():
            ls.wrench[topic] = st.forces[name]
        if self.max_steps is not None and k >= self.max_steps:
            self.loop_finish = True

    def loop_write(self, ls) -> None:
        """Period k ends: the controller's command k through the claim gate
        and the safety layer, one step of the hardware."""
        if self.finished:
            return
        if self.loop_finish:
            self.finish()
            return
        k = self.sim.step_index
        sample = ls.refs.get(k)
        ref = (sample.q, sample.qd, sample.qdd) if sample is not None and self.need_reference else None
        if self.lockstep:
            if self.free_running_since is not None:
                self.sim.step(None, ref)
                self.after_step()
                return
            tau = self.loop_command(ls, k)
            if ls.command is None:
                self.commander_lost(f"commander '{self.gate.claim.holder}' gave no command for step {k}")
            self.sim.step(tau, ref)
        else:
            if ls.late_ns is not None and ls.late_ns > self.late_tolerance_ns:
                self.counters["late_periods"] += 1
            tau = self.loop_command(ls, k)
            fresh = tau is not None
            if tau is None:
                self.counters["deadline_misses"] += 1
                tau = self.last_command if k > 0 else None
            else:
                self.last_command = tau
                if not self.answered:
                    self.answered = True
                    self.sim.safety.last_valid_t = self.sim.t
            self.sim.step(tau, ref or self.last_reference, fresh=fresh)
            if ref is not None:
                self.last_reference = ref
        self.after_step()

    def loop_command(self, ls, k: int):
        """The controller's answer for step k through the command gate (None: none or rejected)."""
        if ls.command is None:
            return None
        commander, claim, step, names, effort = ls.command
        verdict = self.gate.check(commander, claim, step, k, names, effort)
        if verdict.kind is not None:
            self.reject(verdict.kind, verdict.reason)
            if verdict.impersonation:
                self.sim.safety.enter_safe_hold(self.sim.t, self.sim.q, f"command stream impersonated: {verdict.reason}")
                self.publish_safety()   # on the change only (see on_command)
            return None
        self.latency.add(time.perf_counter_ns() - self.published_ns)   # state broadcast -> its command accepted
        return verdict.tau

    def loop_abort(self, reason: str) -> None:
        """The plant's own code failed in the loop: safe hold, recorded, no more steps."""
        self.sim.safety.enter_safe_hold(self.sim.t, self.sim.q, reason)
        self.diag.report(ERROR, "plant failed", reason, stamp=self.stamp())
        self.publish_safety(force=True)
        self.finished = True

    def loop_report(self, values: dict, final: bool) -> None:
        """The loop manager's counters (periods, late, skipped, DDS publishes skipped) on /diagnostics."""
        bad = int(values.get("skipped", 0)) or int(values.get("dds_skipped", 0)) or int(values.get("faults", 0))
        text = ", ".join(f"{k} {v}" for k, v in values.items())
        self.diag.report(WARN if bad else OK, "loop manager", text, stamp=self.stamp(), values=values, log=final)

    def report_faults(self) -> None:
        """The hardware component's new faults on /diagnostics and the safety status."""
        for reason in self.sim.faults[self.faults_reported:]:
            self.diag.report(ERROR, "plant fault", reason, stamp=self.stamp())
        self.faults_reported = len(self.sim.faults)
        self.publish_safety(force=True)

    # ------------------------------------------------------------------ outputs
    def publish_measurement(self) -> None:
        """Publish step k's measurements: what the controller waits for first
        (state, wrench), then what only the recorder reads. The message
        objects are reused: building fresh ones costs more than the physics."""
        m = self.sim.read()
        ns = m.step * self.period_ns
        sec, nsec = cdr_layout.stamp_parts(ns)
        # A change of safety state goes before the state it concerns: the
        # controller and interpolator freeze on the step the plant did.
        self.publish_safety(force=m.step % self.p["safety_every"] == 0)
        self.published_ns = time.perf_counter_ns()
        self.gate.publish(m.step, time.time_ns())   # its commands are due from now (never a step twice)
        self.pub_state.publish_cdr(self.lay_state.pack(sec, nsec, m.position.tolist(), m.velocity.tolist(),
                                                       m.effort.tolist()), ns)
        for name, (pub, lay) in self.wrench_out.items():
            f = m.forces[name].tolist()
            pub.publish_cdr(lay.pack(sec, nsec, f[0], f[1], f[2], 0.0, 0.0, 0.0), ns)
        if m.patient_effort is not None:
            self.pub_patient.publish_cdr(self.lay_patient.pack(sec, nsec, m.patient_effort.tolist()), ns)
        if m.step % self.p["clock_every"] == 0:
            self.pub_clock.publish_cdr(self.lay_clock.pack(sec, nsec), ns)
            if self.manager is not None:
                self.manager.set_time(ns)       # the process's own nodes: from the loop, not over DDS

    def publish_safety(self, force: bool = False, finished: bool = False) -> None:
        s = self.sim.safety
        key = (int(s.state), s.reason)
        if not force and key == self.last_safety and not s.saturated_joints:
            return
        if key != self.last_safety and s.state != SafetyState.OK:
            self.diag.report(ERROR, "safety", f"{s.state.name}: {s.reason}", stamp=self.stamp())
        self.last_safety = key
        msg = SafetyStatus()
        ns = self.sim.step_index * self.period_ns
        msg.header.stamp = ns_to_stamp(ns)
        msg.source = self.get_name()
        state = SafetyState.FINISHED if finished and s.state == SafetyState.OK else SafetyState(s.state)
        msg.state = int(state)
        msg.state_name = state.name
        msg.reason = s.reason
        msg.latched = s.state != SafetyState.OK
        msg.step = self.sim.step_index
        msg.deadline_misses = self.counters["deadline_misses"]
        msg.late_periods = self.counters["late_periods"]
        msg.lockstep_timeouts = self.counters["lockstep_timeouts"]
        msg.commander_faults = self.counters["commander_faults"]
        msg.rejected_commands = self.gate.rejected_total
        msg.rejected_invalid = self.gate.rejected[INVALID]
        msg.rejected_wrong_step = self.gate.rejected[WRONG_STEP]
        msg.rejected_foreign = self.gate.rejected[FOREIGN]
        msg.commander = self.gate.claim.holder
        msg.saturations = s.saturations
        msg.saturated_joints = [self.names[i] for i in s.saturated_joints]
        sec, nsec = cdr_layout.stamp_parts(ns)
        data = self.lay_safety.get((msg.source, msg.state_name, msg.reason, msg.commander,
                                    tuple(msg.saturated_joints))).pack(
            sec, nsec, msg.state, msg.stop_category, msg.latched, msg.step, msg.deadline_misses, msg.late_periods,
            msg.lockstep_timeouts, msg.rejected_commands, msg.rejected_invalid,
            msg.rejected_wrong_step, msg.rejected_foreign, msg.commander_faults, msg.saturations)
        self.pub_safety.publish(msg, data)


NODE_CLASS = PlantNode


def main(args: list[str] | None = None) -> int:
    return run_node(PlantNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
