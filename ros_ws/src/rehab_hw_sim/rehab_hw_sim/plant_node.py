"""plant: the simulated robot + patient, and its hardware safety layer.

A driver for real hardware would replace only this node. It publishes the
joint states, the pedal wrench, the patient's torque (ground truth of the
simulation), the URDF and the safety status; it takes effort commands.

Lockstep (default): the plant owns /clock and steps when the command for the
current step has arrived (and, when the patient follows the reference, the
reference for that step). It never waits forever: after
``lockstep_timeout_s`` of wall time it steps with its own hold torque.
Realtime: it steps on the wall clock; a late command is a counted deadline
miss and the previous command is held for that period.

Disturbance episodes (pan2013; ``core/disturbance.py``) are published on
/diagnostics (level OK, name ``plant: disturbance episodes``, one key/value
group ``episode<i>.<field>`` per episode) when stepping starts and again when
the session finishes, so a recorded bag says which parts were disturbed.
"""
from __future__ import annotations

import math
import time

import numpy as np
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger

from rehab_contracts.diagnostics import ERROR, OK, WARN, Diagnostics
from rehab_contracts.node_main import WALL_CLOCK, run_node
from rehab_contracts.params import Param, declare_parameters
from rehab_contracts.qos import LATCHED_QOS, LOOP_QOS, SAFETY_QOS
from rehab_contracts.robot_model import RobotModel
from rehab_contracts.stamps import ns_to_stamp, period_ns
from rehab_contracts.topics import (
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
from rehab_hw_sim.core.robots import resolve_robot_urdf
from rehab_hw_sim.core.safety_layer import SafetyState
from rehab_hw_sim.core.simulation import PlantConfig, PlantSimulation
from rehab_msgs.msg import EffortCommand, Reference, SafetyStatus
from rehab_msgs.srv import StopReset

P = Param
PARAMETERS: list[Param] = [
    P("robot", "zhang2011_leg", "built-in robot name (urdf/<robot>.urdf of rehab_hw_sim) or a URDF file path"),
    P("mode", "lockstep", "lockstep: step when the command arrives; realtime: step on the wall clock",
      choices=("lockstep", "realtime")),
    P("rate_hz", 1000.0, "control and simulation rate [Hz]", 10.0, 10000.0),
    P("duration_s", 0.0, "stop stepping after this much simulated time [s]; 0 = run until stopped", 0.0, 1e6),
    P("exit_when_finished", True, "the process exits when duration_s is reached"),
    P("mass_scale", 0.8, "real plant M = mass_scale * M0 (zhang2011: 0.8)", 0.01, 10.0),
    P("coriolis_scale", 0.8, "real plant V = coriolis_scale * V0 (zhang2011: 0.8)", 0.0, 10.0),
    P("gravity_scale", 0.8, "real plant G = gravity_scale * G0 (zhang2011: 0.8)", 0.0, 10.0),
    P("viscous_friction", 1.2, "viscous friction k_r [N m s/rad] (zhang2011: 1.2)", 0.0, 1000.0),
    P("patient_share", 0.2, "share of the reference's inverse-dynamics torque the patient supplies (zhang2011: 0.2)",
      0.0, 1.0),
    P("encoder_resolution_rad", 2 * math.pi / 2**17, "encoder quantum [rad]; 0 = ideal", 0.0, 0.1),
    P("pedal_frame", "foot", "URDF frame of the pedal force sensor; empty = no sensor"),
    P("wrench_sensor", "pedal", "sensor name: the wrench goes to /rehab/wrench/<name>"),
    P("pedal_noise_std_n", 0.5, "pedal force noise standard deviation [N]", 0.0, 100.0),
    P("pedal_bias_n", [0.0, 0.0, 0.0], "pedal force bias x, y, z [N] (removed by /rehab/tare)"),
    P("thigh_mass_kg", 15.2, "m_t of zhang2011 eq. 6 (not given: m1)", 0.0, 200.0),
    P("crus_mass_kg", 12.51, "m_c of zhang2011 eq. 6 (not given: m2)", 0.0, 200.0),
    P("seed", 0, "seed of every random source of the plant", 0, 2**31 - 1),
    P("initial_positions", [0.0], "initial joint positions [rad]; [] or one 0 = all zero"),
    P("effort_limits", [0.0], "torque saturation per joint [N m]; [0] = the URDF's effort limits"),
    P("velocity_limits", [0.0], "overspeed limit per joint [rad/s]; [0] = the URDF's velocity limits"),
    P("watchdog_s", 0.05, "no valid command for this long (simulated time) -> latched safe hold [s]", 0.001, 10.0),
    P("hold_kp", 2000.0, "safe-hold stiffness [N m/rad]", 1.0, 1e5),
    P("hold_kd", 100.0, "safe-hold damping [N m s/rad]", 0.0, 1e4),
    P("lockstep_timeout_s", 0.5, "lockstep: wall time to wait for a command before stepping with the hold torque",
      0.001, 60.0),
    P("wait_subscribers", 1, "start stepping (both modes) once /joint_states has this many matched subscribers",
      0, 100),
    P("start_timeout_s", 30.0, "lockstep: start anyway (with an ERROR) after this long waiting for the graph; "
      "also how long step 0 waits for its command", 0.001, 600.0),
    P("start_grace_s", 0.3, "wall time between the graph being ready and step 0 (discovery settles)", 0.0, 10.0),
    P("clock_every", 10, "publish /clock every N steps (nodes are driven by message stamps, /clock serves "
      "their timers and logs)", 1, 1000),
    P("safety_every", 100, "publish /rehab/safety every N steps (and on every change)", 1, 100000),
    P("force_sensor", "pedal", "force sensor model at pedal_frame: pedal (zhang2011 eq. 6, 2-link leg) or "
      "contact (any robot: what the patient's torque adds, plus the resting limb's weight)",
      choices=("pedal", "contact")),
    P("contact_mass_kg", 0.0, "contact sensor: mass of the limb resting on the support [kg]", 0.0, 200.0),
    P("payload_frame", "", "frame of a payload the published URDF (the controller's model) does not have; "
      "empty = none"),
    P("payload_kg", 0.0, "payload mass at payload_frame [kg] (pehlivan2013: the relaxed hand, 1 kg)", 0.0, 100.0),
    P("disturbances", "", "patient disturbance episodes 'kind start_s duration_s size_nm; ...', kind twitch, "
      "tremor or push (against the motion); empty = none (pan2013)"),
    P("disturbance_scale", 1.0, "multiplies every episode's size (a session's small vs large)", 0.0, 100.0),
    P("disturbance_joint", 0, "joint index the disturbance acts on", 0, 64),
    P("disturbance_jitter", 0.2, "relative seeded jitter of each episode's and pulse's size", 0.0, 0.99),
    P("twitch_pulse_s", 0.05, "duration of one twitch half-sine pulse [s]", 0.001, 10.0),
    P("twitch_rate_hz", 3.0, "mean rate of twitch pulses inside a twitch episode [Hz]", 0.01, 1000.0),
    P("tremor_hz", [5.0, 7.0], "tremor frequency range [Hz]: each burst draws one uniformly"),
    P("disturbance_ramp_s", 0.15, "raised-cosine ramp of tremor and push episodes [s]", 0.0, 10.0),
    P("push_velocity_scale", 0.02, "push against the motion: -size tanh(qdot / this) [rad/s]", 1e-6, 100.0),
    P("limb_scenario", "", "akdogan2011: YAML file of the limb's scenario (simulated patient, therapist's hand, "
      "thigh and calf sensors: rehab_hw_sim.core.limb_interaction); publishes /rehab/wrench/thigh and "
      "/rehab/wrench/calf; needs patient_share > 0; empty = none"),
]


class PlantNode(Node):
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
        cfg = PlantConfig.from_params(p, n, self.period_ns * 1e-9)
        self.sim = PlantSimulation(self.model, cfg)
        self.limb = None
        if p["limb_scenario"]:
            from rehab_hw_sim.core.limb_interaction import LimbInteraction, attach

            self.limb = attach(self.sim, LimbInteraction.from_file(self.model, p["limb_scenario"]))
        self.names = list(self.model.joint_names)
        self.name_index = {nm: i for i, nm in enumerate(self.names)}
        self.lockstep = p["mode"] == "lockstep"
        self.max_steps = int(round(p["duration_s"] * self.rate_hz)) if p["duration_s"] > 0 else None
        self.need_reference = p["patient_share"] > 0

        # Outputs
        self.pub_state = self.create_publisher(JointState, JOINT_STATES, LOOP_QOS)
        self.pub_clock = self.create_publisher(Clock, CLOCK, LOOP_QOS)
        self.pub_patient = self.create_publisher(JointState, PATIENT_EFFORT, LOOP_QOS)
        self.pub_wrench = (
            self.create_publisher(WrenchStamped, WRENCH_PREFIX + p["wrench_sensor"], LOOP_QOS)
            if p["pedal_frame"] else None
        )
        self.pub_limb = ({name: self.create_publisher(WrenchStamped, WRENCH_PREFIX + name, LOOP_QOS)
                          for name in ("thigh", "calf")} if self.limb is not None else {})
        self.pub_safety = self.create_publisher(SafetyStatus, SAFETY, SAFETY_QOS)
        self.pub_description = self.create_publisher(String, ROBOT_DESCRIPTION, LATCHED_QOS)
        self.pub_description.publish(String(data=self.urdf))
        self.msg_state = JointState(name=self.names)
        self.msg_patient = JointState(name=self.names)
        self.msg_wrench = WrenchStamped()
        self.msg_wrench.header.frame_id = p["pedal_frame"]

        # Inputs
        self.sub_cmd = self.create_subscription(EffortCommand, COMMAND, self.on_command, LOOP_QOS)
        # The reference is read only when the patient model follows it: one
        # reader less on the loop's busiest topic otherwise (every delivery
        # costs CPU on the loop, DESIGN.md).
        self.sub_ref = (self.create_subscription(Reference, REFERENCE, self.on_reference, LOOP_QOS)
                        if self.need_reference else None)
        self.create_service(StopReset, ESTOP_SERVICE, self.on_estop)
        self.create_service(StopReset, RESET_SERVICE, self.on_reset)
        self.create_service(Trigger, TARE_SERVICE, self.on_tare)

        # Step bookkeeping
        self.command: np.ndarray | None = None      # valid command for the current step
        self.command_resolved = False               # the current step's command arrived (valid or not)
        self.last_command = np.zeros(n)              # realtime: held on a deadline miss
        self.references: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self.last_reference: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self.counters = {"deadline_misses": 0, "lockstep_timeouts": 0, "rejected_commands": 0}
        self.started = False
        self.finished = False
        self.wait_since = time.monotonic()
        self.ready_since: float | None = None
        self.last_safety = (-1, "")
        self.wall_start = 0.0

        if self.lockstep:
            self.create_timer(0.005, self.lockstep_supervise, clock=WALL_CLOCK)
        else:
            self.create_timer(1.0 / self.rate_hz, self.realtime_tick, clock=WALL_CLOCK)
        self.get_logger().info(
            f"plant '{p['robot']}' ({n} joints: {', '.join(self.names)}), {p['mode']} at {self.rate_hz:g} Hz")

    # ------------------------------------------------------------------ time
    def stamp(self, step: int | None = None):
        return ns_to_stamp((self.sim.step_index if step is None else step) * self.period_ns)

    # ------------------------------------------------------------------ inputs
    def on_command(self, msg: EffortCommand) -> None:
        if self.finished:
            return
        current = self.sim.step_index
        if self.lockstep and msg.step != current:
            what = "stale" if msg.step < current else "future"
            self.reject(f"{what} command for step {msg.step} (plant is at step {current})", count=False)
            return
        reason = self.validate_command(msg)
        if reason is not None:
            self.reject(reason)
            if self.lockstep:
                # Step now with the hold torque: lockstep never deadlocks.
                self.command, self.command_resolved = None, True
                self.try_advance()
            return
        tau = np.empty(len(self.names))
        for nm, e in zip(msg.name, msg.effort, strict=False):
            tau[self.name_index[nm]] = e
        if self.lockstep:
            self.command, self.command_resolved = tau, True
            self.try_advance()
        else:
            self.command = tau

    def validate_command(self, msg: EffortCommand) -> str | None:
        n = len(self.names)
        if len(msg.name) != n or len(msg.effort) != n:
            return f"command has {len(msg.name)} names and {len(msg.effort)} efforts, the robot has {n} joints"
        unknown = [nm for nm in msg.name if nm not in self.name_index]
        if unknown:
            return f"command names unknown joint(s) {unknown}; joints are {self.names}"
        if len(set(msg.name)) != n:
            return f"command names a joint twice: {list(msg.name)}"
        bad = [nm for nm, e in zip(msg.name, msg.effort, strict=False) if not math.isfinite(e)]
        if bad:
            return f"command has non-finite effort for {bad}"
        return None

    def reject(self, reason: str, count: bool = True) -> None:
        if count:
            self.counters["rejected_commands"] += 1
        self.diag.report(WARN, "rejected command", reason, stamp=self.stamp())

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
    def on_estop(self, request: StopReset.Request, response: StopReset.Response):
        reason = f"requested by {request.requester or 'unknown'}: {request.reason or 'no reason given'}"
        self.sim.safety.emergency_stop(self.sim.t, reason)
        self.diag.report(ERROR, "emergency stop", reason, stamp=self.stamp())
        self.publish_safety(force=True)
        response.success, response.message = True, "emergency stop engaged (brakes on, torque off, latched)"
        return response

    def on_reset(self, request: StopReset.Request, response: StopReset.Response):
        cleared = self.sim.safety.reset(self.sim.t)
        self.diag.report(OK, "reset", f"{cleared} cleared by {request.requester or 'unknown'}",
                         stamp=self.stamp())
        self.publish_safety(force=True)
        response.success, response.message = True, f"cleared {cleared}"
        return response

    def on_tare(self, request: Trigger.Request, response: Trigger.Response):
        if self.limb is not None:
            self.limb.tare()
            if self.sim.pedal is None:
                response.success, response.message = True, "thigh and calf force sensors tared"
                return response
        if self.sim.pedal is None:
            response.success, response.message = False, "this plant has no force sensor"
            return response
        self.sim.pedal.tare()
        response.success, response.message = True, "pedal force sensor tared"
        return response

    # ------------------------------------------------------------------ stepping
    def lockstep_supervise(self) -> None:
        """Start once the graph is there; step with the hold torque on a timeout."""
        if self.finished:
            return
        now = time.monotonic()
        if not self.started:
            self.wait_for_graph(now)
            return
        # The first step may wait as long as the graph needs to settle (the
        # controller holds its first command until all its readers matched).
        limit = self.p["start_timeout_s"] if self.sim.step_index == 0 else self.p["lockstep_timeout_s"]
        if now - self.wait_since > limit:
            missing = "command" if not self.command_resolved else "reference"
            self.counters["lockstep_timeouts"] += 1
            self.diag.report(WARN, "lockstep timeout",
                             f"no {missing} for step {self.sim.step_index} within "
                             f"{limit} s: stepping with the hold torque",
                             stamp=self.stamp())
            if not self.command_resolved:
                self.command, self.command_resolved = None, True
            self.advance(force=True)

    def wait_for_graph(self, now: float) -> None:
        """Start once the graph is there (both modes): matched endpoints, not
        just discovered ones, so step 0 is not lost and a realtime session
        does not trip the watchdog before the controller is up."""
        ready = (self.pub_state.get_subscription_count() >= self.p["wait_subscribers"]
                 and self.sub_cmd.get_publisher_count() >= 1
                 and (not self.need_reference or self.sub_ref.get_publisher_count() >= 1))
        if ready and self.ready_since is None:
            self.ready_since = now
        if ready and now - self.ready_since >= self.p["start_grace_s"]:
            self.start()
        elif self.p["start_timeout_s"] > 0 and now - self.wait_since > self.p["start_timeout_s"]:
            self.diag.report(ERROR, "start timeout",
                             f"graph not ready after {self.p['start_timeout_s']} s "
                             f"({self.pub_state.get_subscription_count()} state subscribers, "
                             f"{self.sub_cmd.get_publisher_count()} command publishers); starting anyway")
            self.start()

    def start(self) -> None:
        self.started = True
        self.wall_start = self.wait_since = time.monotonic()
        self.publish_episodes()
        self.publish_measurement()

    def publish_episodes(self) -> None:
        """The disturbance episodes on /diagnostics (OK), for the bag's analysis."""
        d = self.sim.disturbance
        if not d.episodes:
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
        if not self.started or self.finished or not self.command_resolved:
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

    def realtime_tick(self) -> None:
        if self.finished:
            return
        if not self.started:
            self.wait_for_graph(time.monotonic())
            if self.started:
                # the first period starts now: the watchdog counts from here
                self.sim.safety.last_valid_t = self.sim.t
            return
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
        if self.max_steps is not None and self.sim.step_index >= self.max_steps:
            self.publish_measurement()
            self.finish()
            return
        self.publish_measurement()

    def finish(self) -> None:
        self.finished = True
        self.publish_episodes()
        wall = time.monotonic() - self.wall_start
        rtf = self.sim.t / wall if wall > 0 else float("inf")
        self.publish_safety(force=True, finished=True)
        self.diag.report(OK, "finished", f"{self.sim.step_index} steps in {wall:.3f} s wall", stamp=self.stamp(),
                         values={"steps": self.sim.step_index, "sim_s": f"{self.sim.t:.6f}", "wall_s": f"{wall:.6f}",
                                 "real_time_factor": f"{rtf:.4f}", **self.counters}, log=False)
        self.get_logger().info(
            f"finished: {self.sim.step_index} steps, {self.sim.t:.3f} s simulated in {wall:.2f} s wall "
            f"(real-time factor {rtf:.2f}); timeouts {self.counters['lockstep_timeouts']}, "
            f"rejected {self.counters['rejected_commands']}, deadline misses {self.counters['deadline_misses']}")

    # ------------------------------------------------------------------ outputs
    def publish_measurement(self) -> None:
        """Publish step k's measurements: what the controller waits for first
        (state, wrench), then what only the recorder reads. The message
        objects are reused: building fresh ones costs more than the physics."""
        m = self.sim.measure()
        stamp = self.stamp(m.step)
        js = self.msg_state
        js.header.stamp = stamp
        js.position = m.q.tolist()
        js.velocity = m.v.tolist()
        js.effort = m.effort.tolist()
        self.pub_state.publish(js)
        if self.pub_wrench is not None:
            w = self.msg_wrench
            w.header.stamp = stamp
            w.wrench.force.x, w.wrench.force.y, w.wrench.force.z = (float(f) for f in m.pedal_force)
            self.pub_wrench.publish(w)
        for name, pub in self.pub_limb.items():
            lw = WrenchStamped()
            lw.header.stamp = stamp
            lw.header.frame_id = name + "_sensor"
            lw.wrench.force.x, lw.wrench.force.y, lw.wrench.force.z = (float(f) for f in self.limb.readings[name])
            pub.publish(lw)
        pe = self.msg_patient
        pe.header.stamp = stamp
        pe.effort = m.patient_torque.tolist()
        self.pub_patient.publish(pe)
        if m.step % self.p["clock_every"] == 0:
            self.pub_clock.publish(Clock(clock=stamp))
        self.publish_safety(force=m.step % self.p["safety_every"] == 0)

    def publish_safety(self, force: bool = False, finished: bool = False) -> None:
        s = self.sim.safety
        key = (int(s.state), s.reason)
        if not force and key == self.last_safety and not s.saturated_joints:
            return
        if key != self.last_safety and s.state != SafetyState.OK:
            self.diag.report(ERROR, "safety", f"{s.state.name}: {s.reason}", stamp=self.stamp())
        self.last_safety = key
        msg = SafetyStatus()
        msg.header.stamp = self.stamp()
        msg.source = self.get_name()
        state = SafetyStatus.STATE_FINISHED if finished and s.state == SafetyState.OK else int(s.state)
        msg.state = state
        msg.state_name = {0: "OK", 1: "SAFE_HOLD", 2: "ESTOP", 3: "STOPPED", 4: "FINISHED"}[state]
        msg.reason = s.reason
        msg.latched = s.state != SafetyState.OK
        msg.step = self.sim.step_index
        msg.deadline_misses = self.counters["deadline_misses"]
        msg.lockstep_timeouts = self.counters["lockstep_timeouts"]
        msg.rejected_commands = self.counters["rejected_commands"]
        msg.saturations = s.saturations
        msg.saturated_joints = [self.names[i] for i in s.saturated_joints]
        self.pub_safety.publish(msg)


def main(args: list[str] | None = None) -> int:
    return run_node(PlantNode, args, done=lambda n: n.finished and n.p["exit_when_finished"], linger_s=0.5)

if __name__ == "__main__":
    raise SystemExit(main())
