"""An akdogan2011 exercise in-process: the plant simulation (Physiotherobot +
the patient's limb, the simulated patient or therapist, the thigh and calf
sensors), the controller core and the HMI's exercise session, called in the
order of the lockstep graph:

    step k:  plant measures state k and the sensors     -> /joint_states, /rehab/wrench/{thigh,calf}
             controller: command k from state k, reference k, the movement's sensor k
             hmi: checks step k, returns reference k+1 (and a mode, applied from step k+1)
             plant: step k with command k

The same cores as the graph's nodes (plant, controller, hmi); no ROS. This is
what ``rehab repro akdogan2011`` runs, and what the tests drive.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rehab_contracts.robot_model import RobotModel
from rehab_control.core.controller_core import ControllerCore, ControllerSettings
from rehab_control.core.laws import PIDGravitySettings
from rehab_hmi.core.exercise_plan import ExerciseRequest, ExerciseSpec, plan_exercise
from rehab_hmi.core.exercise_session import ExerciseSession
from rehab_hmi.core.profile import Profile
from rehab_hmi.core.rules import RuleBook
from rehab_hw_sim.core.limb_interaction import LimbInteraction, attach
from rehab_hw_sim.core.physiotherobot import physiotherobot_urdf
from rehab_hw_sim.core.safety_layer import SafetyState
from rehab_hw_sim.core.simulation import PlantConfig, PlantSimulation

SENSOR_FRAME = {"thigh": "thigh_sensor", "calf": "calf_sensor"}


class PhysiotherobotPlant:
    """PlantSimulation + LimbInteraction (patient, therapist, thigh/calf sensors),
    attached as the plant node attaches them (rehab_hw_sim.core.limb_interaction.attach)."""

    def __init__(self, model: RobotModel, scenario: dict | None, q0: list[float], friction: float, seed: int = 0,
                 dt: float = 0.001) -> None:
        cfg = PlantConfig(dt=dt, mass_scale=1.0, coriolis_scale=1.0, gravity_scale=1.0, viscous_friction=friction,
                          patient_share=1.0, pedal_frame="", seed=seed, initial_positions=tuple(q0))
        self.sim = PlantSimulation(model, cfg)
        scen = dict(scenario or {})
        scen.setdefault("sensors", {}).setdefault("seed", seed)
        self.interaction = attach(self.sim, LimbInteraction.from_dict(model, scen))
        self.dt = dt

    def tare(self) -> None:
        self.interaction.tare()

    def step(self, command: np.ndarray | None) -> None:
        self.sim.step(command, (self.sim.q, np.zeros_like(self.sim.v), np.zeros_like(self.sim.v)))


@dataclass
class SimResult:
    spec: ExerciseSpec
    session: ExerciseSession
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    limb_tau: np.ndarray
    forces: dict[str, np.ndarray]
    safety_events: list
    extras: dict[str, Any] = field(default_factory=dict)

    @property
    def results(self) -> dict[str, Any]:
        return self.session.results()


def simulate(rules: RuleBook, profile: Profile, request: ExerciseRequest, scenario: dict | None = None,
             max_duration_s: float = 60.0, seed: int = 0, teaching: dict | None = None,
             taught_max_force_n: float | None = None, dt: float = 0.001, linger_s: float = 0.2,
             q0: Sequence[float] | None = None) -> SimResult:
    spec = plan_exercise(rules, profile, request)
    urdf = physiotherobot_urdf(profile.mass_kg, profile.height_m, profile.thigh_length_m or None,
                               profile.calf_length_m or profile.calf_m, split=True)
    model = RobotModel.from_urdf_string(urdf)
    q0 = spec.start_pose() if q0 is None else [float(x) for x in q0]   # else where the limb was left
    plant = PhysiotherobotPlant(model, scenario, q0, rules.data["device"]["mechanism_friction_nm_s_rad"], seed, dt)
    core = ControllerCore(RobotModel.from_urdf_string(urdf), PIDGravitySettings(),
                          ControllerSettings(compensate_voluntary=False, sensor_frame=SENSOR_FRAME[spec.sensor]))
    session = ExerciseSession(spec, RobotModel.from_urdf_string(urdf), dt, teaching, taught_max_force_n)
    plant.tare()
    session.supervisor.tared = True
    m = plant.sim.measure()
    first = session.start(0.0, m.q)
    core.select(first.mode.law, first.mode.changes())
    ref = first.reference
    steps = int(round(max_duration_s / dt))
    log = {k: [] for k in ("t", "q", "qd", "tau", "limb", "thigh", "calf")}
    end_at = None
    for k in range(steps + 1):
        m = plant.sim.measure()
        t = k * dt
        forces = {name: f.copy() for name, f in plant.interaction.readings.items()}
        c = core.step(t, dt, m.q, m.v, ref[0], ref[1], ref[2], forces[spec.sensor])
        fault = None
        if plant.sim.safety.state != SafetyState.OK and session.phase not in ("stopped",):
            fault = f"plant {plant.sim.safety.state.name}: {plant.sim.safety.reason}"
        out = session.step(t, m.q, m.v, forces, fault)
        if out.mode is not None:
            core.select(out.mode.law, out.mode.changes())
        if out.estop:
            plant.sim.safety.emergency_stop(t, out.estop)
        log["t"].append(t)
        log["q"].append(m.q)
        log["qd"].append(ref[0])
        log["tau"].append(c.tau)
        log["limb"].append(plant.interaction.tau_limb.copy())
        log["thigh"].append(forces["thigh"])
        log["calf"].append(forces["calf"])
        plant.step(c.tau if np.all(np.isfinite(c.tau)) else None)
        ref = out.reference
        if out.finished and end_at is None:
            end_at = t + linger_s
        if end_at is not None and t >= end_at:
            break
    if not session.finished:
        session.finish("timeout", f"not finished within {max_duration_s:g} s")
    arr = {k: np.asarray(v) for k, v in log.items()}
    return SimResult(spec, session, arr["t"], arr["q"], arr["qd"], arr["tau"], arr["limb"],
                     {"thigh": arr["thigh"], "calf": arr["calf"]}, list(plant.sim.safety.events))
