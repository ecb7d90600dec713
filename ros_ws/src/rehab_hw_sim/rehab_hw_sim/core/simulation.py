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

import math
from dataclasses import dataclass, field

import numpy as np

from rehab_contracts.hardware_interface import HardwareFault
from rehab_contracts.params import setting, settings_from
from rehab_contracts.robot_model import RobotModel
from rehab_contracts.zhang2011_model import DEFAULT_PARAMS as LEG
from rehab_hw_sim.core.disturbance import DisturbanceModel, parse_episodes
from rehab_hw_sim.core.integrator import rk4_step_floats
from rehab_hw_sim.core.patient import VoluntaryTorqueModel
from rehab_hw_sim.core.plant_core import safety_layer_for
from rehab_hw_sim.core.real_plant import RealPlant
from rehab_hw_sim.core.safety_layer import SafetyState
from rehab_hw_sim.core.sensors import ContactForceSensor, Encoder, PedalForceSensor


@dataclass
class PlantConfig:
    """The simulated plant's settings; the plant node declares the
    :func:`setting` fields as its parameters (``rehab params plant``)."""

    dt: float = 0.001
    mass_scale: float = setting(0.8, "real plant M = mass_scale * M0 (zhang2011: 0.8)", 0.01, 10.0)
    coriolis_scale: float = setting(0.8, "real plant V = coriolis_scale * V0 (zhang2011: 0.8)", 0.0, 10.0)
    gravity_scale: float = setting(0.8, "real plant G = gravity_scale * G0 (zhang2011: 0.8)", 0.0, 10.0)
    viscous_friction: float = setting(1.2, "viscous friction k_r [N m s/rad] (zhang2011: 1.2)", 0.0, 1000.0)
    patient_share: float = setting(0.2, "share of the reference's inverse-dynamics torque the patient supplies "
                                   "(zhang2011: 0.2)", 0.0, 1.0)
    encoder_resolution_rad: float = setting(2 * np.pi / 2**17, "encoder quantum [rad]; 0 = ideal", 0.0, 0.1)
    encoder_resolution_m: float = setting(1e-6, "linear encoder quantum of prismatic joints [m]; 0 = ideal", 0.0,
                                          0.01)
    pedal_frame: str = setting("foot", "URDF frame of the pedal force sensor; empty = no sensor")
    pedal_noise_std_n: float = setting(0.5, "pedal force noise standard deviation [N]", 0.0, 100.0)
    pedal_bias_n: tuple[float, float, float] = setting((0.0, 0.0, 0.0), "pedal force bias x, y, z [N] (removed "
                                                       "by /rehab/tare)")
    thigh_mass_kg: float = setting(LEG.m1, "m_t of zhang2011 eq. 6 (not given: m1)", 0.0, 200.0)
    crus_mass_kg: float = setting(LEG.m2, "m_c of zhang2011 eq. 6 (not given: m2)", 0.0, 200.0)
    seed: int = setting(0, "seed of every random source of the plant", 0, 2**31 - 1)
    # per joint, () = the URDF's (the node's [0] means the same: _vec)
    initial_positions: tuple[float, ...] = ()
    effort_limits: tuple[float, ...] = ()
    velocity_limits: tuple[float, ...] = ()
    watchdog_s: float = setting(0.05, "no valid command for this long (simulated time) -> latched safe hold [s]",
                                0.001, 10.0)
    hold_kp: float = setting(1e5, "ceiling of the safe hold's stiffness [N m/rad] (below it the hold is derived "
                             "from the robot's inertia, the period and the joint limits)", 1.0, 1e5)
    hold_kd: float = setting(1e4, "ceiling of the safe hold's damping [N m s/rad]", 0.0, 1e4)
    force_sensor: str = setting("pedal", "force sensor model at pedal_frame: pedal (zhang2011 eq. 6, 2-link leg) "
                                "or contact (any robot: what the patient's torque adds, plus the resting limb's "
                                "weight)", choices=("pedal", "contact"))
    contact_mass_kg: float = setting(0.0, "contact sensor: mass of the limb resting on the support [kg]", 0.0,
                                     200.0)
    payload_frame: str = setting("", "frame of a payload the published URDF (the controller's model) does not "
                                 "have; empty = none")
    payload_kg: float = setting(0.0, "payload mass at payload_frame [kg] (pehlivan2013: the relaxed hand, 1 kg)",
                                0.0, 100.0)
    disturbances: str = setting("", "patient disturbance episodes 'kind start_s duration_s size_nm; ...', kind "
                                "twitch, tremor or push (against the motion); empty = none (pan2013)")
    disturbance_scale: float = setting(1.0, "multiplies every episode's size (a session's small vs large)", 0.0,
                                       100.0)
    disturbance_joint: int = setting(0, "joint index the disturbance acts on", 0, 64)
    disturbance_jitter: float = setting(0.2, "relative seeded jitter of each episode's and pulse's size", 0.0,
                                        0.99)
    twitch_pulse_s: float = setting(0.05, "duration of one twitch half-sine pulse [s]", 0.001, 10.0)
    twitch_rate_hz: float = setting(3.0, "mean rate of twitch pulses inside a twitch episode [Hz]", 0.01, 1000.0)
    tremor_hz: tuple[float, float] = setting((5.0, 7.0), "tremor frequency range [Hz]: each burst draws one "
                                             "uniformly")
    disturbance_ramp_s: float = setting(0.15, "raised-cosine ramp of tremor and push episodes [s]", 0.0, 10.0)
    push_velocity_scale: float = setting(0.02, "push against the motion: -size tanh(qdot / this) [rad/s]", 1e-6,
                                         100.0)

    def __post_init__(self) -> None:
        if len(self.pedal_bias_n) != 3:
            raise ValueError(f"parameter pedal_bias_n needs 3 values (x, y, z), got {len(self.pedal_bias_n)}")
        if len(self.tremor_hz) != 2:
            raise ValueError(f"parameter tremor_hz needs 2 values (low, high), got {len(self.tremor_hz)}")

    @classmethod
    def from_params(cls, p: dict, n: int, dt: float) -> "PlantConfig":
        """From the plant node's parameter table (names as there)."""
        return settings_from(cls, p, dt=dt,
                             initial_positions=_vec(p.get("initial_positions", ()), n, "initial_positions"),
                             effort_limits=_vec(p.get("effort_limits", ()), n, "effort_limits"),
                             velocity_limits=_vec(p.get("velocity_limits", ()), n, "velocity_limits"))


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
        kinds = getattr(self.model, "joint_kinds", ())
        self.encoder = Encoder([c.encoder_resolution_m if k == "prismatic" else c.encoder_resolution_rad
                                for k in kinds] if "prismatic" in kinds else c.encoder_resolution_rad)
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
        self.safety = safety_layer_for(self.model, c)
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
        did when it is not None); only fresh commands feed the watchdog.
        Raises :class:`HardwareFault` (in the safe state already) when the
        dynamics give a non-finite state."""
        tau, brakes = self.safety.apply(self.t, self.q, self.v, command, fresh)
        self.integrate(tau, brakes, reference)

    def integrate(self, tau: np.ndarray, brakes: bool,
                  reference: tuple[np.ndarray, np.ndarray, np.ndarray] | None) -> None:
        """Advance one period with the motor torque `tau` as the safety layer
        let it through (`brakes`: torque off, the joints held): the patient,
        the disturbance and the physics, without the safety layer (the
        simulated hardware component's ``write``)."""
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
            if not all(math.isfinite(x) for x in q + v):
                self._non_finite(q, v, total)
            self.q, self.v = np.array(q), np.array(v)
        self.step_index += 1

    def _non_finite(self, q: list[float], v: list[float], total: list[float]) -> None:
        """The dynamics gave a non-finite state: the plant's own fault (the
        commands are finite, the safety layer checked them), never the
        commander's. The state is unusable, so the safe state is the brakes:
        the limb stays at its last finite position, at rest, torque off; the
        period counts as done and :class:`HardwareFault` says what happened."""
        k = self.step_index
        fault = HardwareFault("plant", f"non-finite state from the dynamics in step {k} (q {q}, qdot {v}, "
                                       f"torque {total}): the simulated plant's own fault, not the commander's; "
                                       "brakes on, torque off")
        self.safety.emergency_stop(self.t, str(fault), keep_torque=False)
        self.v = np.zeros_like(self.v)
        self.effort = np.zeros_like(self.effort)
        self.patient_torque = np.zeros_like(self.patient_torque)
        self.step_index += 1
        raise fault
