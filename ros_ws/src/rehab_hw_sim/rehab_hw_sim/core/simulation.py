"""One step of the simulated robot + patient, without ROS.

The plant node wraps this class; the in-process batch runner drives it
directly, so both produce the same numbers.

Order of one step k (period dt, time t_k = k dt):

1. the safety layer turns the controller's command for step k (or None) into
   the motor torque, or engages the brakes;
2. the patient adds its voluntary torque, from the reference of step k
   (zhang2011: 20 % of the inverse-dynamics torque of the reference on the
   nominal model), and its disturbance episodes' torque at t_k from the state
   (pan2013; ``core/disturbance.py``);
3. RK4 integrates the "real" plant (scaled M, V, G and viscous friction) over
   dt with both torques held;
4. the sensors are read at t_{k+1}: the encoder quantises q; the force sensor
   (zhang2011's pedal, or a contact sensor at any frame) reads the limb's
   weight and the patient's torque applied during the step.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rehab_contracts.robot_model import RobotModel
from rehab_hw_sim.core.disturbance import DisturbanceModel, parse_episodes
from rehab_hw_sim.core.integrator import rk4_step_floats
from rehab_hw_sim.core.patient import VoluntaryTorqueModel
from rehab_hw_sim.core.real_plant import RealPlant
from rehab_hw_sim.core.safety_layer import SafetyLayer, SafetyLimits, SafetyState
from rehab_hw_sim.core.sensors import ContactForceSensor, Encoder, PedalForceSensor


@dataclass
class PlantConfig:
    dt: float = 0.001
    mass_scale: float = 0.8          # zhang2011: real M is 20 % below M0
    coriolis_scale: float = 0.8
    gravity_scale: float = 0.8
    viscous_friction: float = 1.2    # zhang2011: k_r
    patient_share: float = 0.2       # zhang2011: patient supplies 20 %
    encoder_resolution_rad: float = 2 * np.pi / 2**17
    pedal_frame: str = "foot"
    pedal_noise_std_n: float = 0.5
    pedal_bias_n: tuple[float, float, float] = (0.0, 0.0, 0.0)
    thigh_mass_kg: float = 15.2      # m_t of eq. 6, not given: defaults to m1
    crus_mass_kg: float = 12.51      # m_c of eq. 6, not given: defaults to m2
    seed: int = 0
    initial_positions: tuple[float, ...] = ()
    effort_limits: tuple[float, ...] = ()   # empty: the URDF's
    velocity_limits: tuple[float, ...] = ()
    watchdog_s: float = 0.05
    hold_kp: float = 2000.0
    hold_kd: float = 100.0
    force_sensor: str = "pedal"      # pedal (zhang2011 eq. 6) | contact (any frame, e.g. pan2013's handle)
    contact_mass_kg: float = 0.0     # contact sensor: mass of the limb resting on the support
    payload_frame: str = ""          # a point mass the controller's model does not know (pehlivan2013's
    payload_kg: float = 0.0          #   relaxed hand, 1 kg at the handle)
    disturbances: str = ""           # "kind start_s duration_s size_nm; ..." (core/disturbance.py)
    disturbance_scale: float = 1.0
    disturbance_joint: int = 0
    disturbance_jitter: float = 0.2
    twitch_pulse_s: float = 0.05
    twitch_rate_hz: float = 3.0
    tremor_hz: tuple[float, float] = (5.0, 7.0)
    disturbance_ramp_s: float = 0.15
    push_velocity_scale: float = 0.02

    @classmethod
    def from_params(cls, p: dict, n: int, dt: float) -> "PlantConfig":
        """From the plant node's parameter table (names as there)."""
        return cls(
            dt=dt, mass_scale=p["mass_scale"], coriolis_scale=p["coriolis_scale"],
            gravity_scale=p["gravity_scale"], viscous_friction=p["viscous_friction"],
            patient_share=p["patient_share"], encoder_resolution_rad=p["encoder_resolution_rad"],
            pedal_frame=p["pedal_frame"], pedal_noise_std_n=p["pedal_noise_std_n"],
            pedal_bias_n=tuple(float(b) for b in (p["pedal_bias_n"] or [0.0, 0.0, 0.0])),
            thigh_mass_kg=p["thigh_mass_kg"], crus_mass_kg=p["crus_mass_kg"], seed=int(p["seed"]),
            initial_positions=_vec(p["initial_positions"], n, "initial_positions"),
            effort_limits=_vec(p["effort_limits"], n, "effort_limits"),
            velocity_limits=_vec(p["velocity_limits"], n, "velocity_limits"),
            watchdog_s=p["watchdog_s"], hold_kp=p["hold_kp"], hold_kd=p["hold_kd"],
            force_sensor=p.get("force_sensor", "pedal"), contact_mass_kg=p.get("contact_mass_kg", 0.0),
            payload_frame=p.get("payload_frame", ""), payload_kg=p.get("payload_kg", 0.0),
            disturbances=p.get("disturbances", ""), disturbance_scale=p.get("disturbance_scale", 1.0),
            disturbance_joint=int(p.get("disturbance_joint", 0)),
            disturbance_jitter=p.get("disturbance_jitter", 0.2), twitch_pulse_s=p.get("twitch_pulse_s", 0.05),
            twitch_rate_hz=p.get("twitch_rate_hz", 3.0),
            tremor_hz=tuple(float(f) for f in p.get("tremor_hz", [5.0, 7.0])),
            disturbance_ramp_s=p.get("disturbance_ramp_s", 0.15),
            push_velocity_scale=p.get("push_velocity_scale", 0.02),
        )


def _vec(values, n: int, name: str) -> tuple[float, ...]:
    """A per-joint parameter: [] or [0] means "use the default" (a zero limit
    is never meant; a zero start position is the default anyway)."""
    vals = [float(v) for v in values]
    if not vals or (len(vals) == 1 and vals[0] == 0.0):
        return ()
    if len(vals) != n:
        raise ValueError(f"parameter {name} needs {n} values, got {len(vals)}")
    return tuple(vals)


@dataclass
class Measurement:
    t: float
    step: int
    q: np.ndarray            # encoder reading [rad]
    v: np.ndarray            # joint velocity [rad/s]
    effort: np.ndarray       # motor torque applied over the last step [N m]
    patient_torque: np.ndarray
    pedal_force: np.ndarray  # force the limb applies on the pedal, world axes [N]
    brakes: bool = False


@dataclass
class PlantSimulation:
    model: RobotModel
    config: PlantConfig = field(default_factory=PlantConfig)

    def __post_init__(self) -> None:
        c = self.config
        if c.dt <= 0:
            raise ValueError("dt must be positive")
        n = self.model.nq
        dynamics = self.model.with_payload(c.payload_frame, c.payload_kg) if c.payload_frame and c.payload_kg \
            else self.model
        self.plant = RealPlant(dynamics, c.mass_scale, c.coriolis_scale, c.gravity_scale, c.viscous_friction)
        self.patient = VoluntaryTorqueModel(self.model, c.patient_share)
        self.encoder = Encoder(c.encoder_resolution_rad)
        if c.force_sensor not in ("pedal", "contact"):
            raise ValueError(f"force_sensor must be 'pedal' or 'contact', not {c.force_sensor!r}")
        if not c.pedal_frame:
            self.pedal = None
        elif c.force_sensor == "pedal":
            self.pedal = PedalForceSensor(
                self.model, c.pedal_frame, c.thigh_mass_kg, c.crus_mass_kg,
                c.pedal_noise_std_n, tuple(c.pedal_bias_n), c.seed,
            )
        else:
            self.pedal = ContactForceSensor(self.model, c.pedal_frame, c.pedal_noise_std_n, tuple(c.pedal_bias_n),
                                            c.seed, c.contact_mass_kg)
        if len(c.tremor_hz) != 2:
            raise ValueError("tremor_hz needs two values (lowest, highest frequency)")
        self.disturbance = DisturbanceModel(
            parse_episodes(c.disturbances), n, c.disturbance_joint, c.seed, c.disturbance_scale,
            c.disturbance_jitter, c.twitch_pulse_s, c.twitch_rate_hz, (c.tremor_hz[0], c.tremor_hz[1]),
            c.disturbance_ramp_s, c.push_velocity_scale)
        effort = np.asarray(c.effort_limits or self.model.effort_limit, dtype=float)
        velocity = np.asarray(c.velocity_limits or self.model.velocity_limit, dtype=float)
        self.safety = SafetyLayer(
            SafetyLimits(effort, self.model.lower, self.model.upper, velocity, c.watchdog_s, c.hold_kp, c.hold_kd),
            gravity=self.model.gravity,
        )
        q0 = np.asarray(c.initial_positions, dtype=float) if len(c.initial_positions) else np.zeros(n)
        if q0.shape != (n,):
            raise ValueError(f"initial_positions needs {n} values, got {q0.size}")
        if np.any(q0 < self.model.lower) or np.any(q0 > self.model.upper):
            raise ValueError(f"initial_positions {q0.tolist()} outside the joint limits")
        self.q = q0
        self.v = np.zeros(n)
        self.step_index = 0
        self.effort = np.zeros(n)
        self.patient_torque = np.zeros(n)

    @property
    def t(self) -> float:
        return self.step_index * self.config.dt

    @property
    def joint_names(self) -> list[str]:
        return self.model.joint_names

    def measure(self) -> Measurement:
        force = self.pedal.read(self.q, self.patient_torque) if self.pedal else np.zeros(3)
        return Measurement(
            t=self.t, step=self.step_index, q=self.encoder.read(self.q), v=self.v.copy(),
            effort=self.effort.copy(), patient_torque=self.patient_torque.copy(),
            pedal_force=force, brakes=self.safety.state == SafetyState.ESTOP,
        )

    def step(self, command: np.ndarray | None, reference: tuple[np.ndarray, np.ndarray, np.ndarray] | None,
             fresh: bool | None = None) -> None:
        """Advance one period with `command` (None: missing/rejected) and the
        patient following `reference` = (qd, qd_dot, qd_ddot) (None: relaxed).
        `fresh` says whether the command arrived for this step (default: it
        did when it is not None); only fresh commands feed the watchdog."""
        tau, brakes = self.safety.apply(self.t, self.q, self.v, command, fresh)
        if brakes:
            self.v = np.zeros_like(self.v)
            self.effort = tau
            self.patient_torque = np.zeros_like(tau)
        else:
            self.patient_torque = (
                self.patient.torque(*reference) if reference is not None and self.config.patient_share > 0
                else np.zeros(tau.shape)
            )
            if self.disturbance.active_any:
                self.patient_torque = self.patient_torque + self.disturbance.torque(self.t, self.q, self.v)
            self.effort = tau
            total = (tau + self.patient_torque).tolist()
            q, v = rk4_step_floats(lambda q, v: self.plant.acceleration_floats(q, v, total),
                                   self.q.tolist(), self.v.tolist(), self.config.dt)
            self.q, self.v = np.array(q), np.array(v)
        self.step_index += 1
