"""What acts on the patient's limb besides the robot, and what the limb's
force sensors read: the simulated patient (:mod:`patient_motion`), the
therapist's hand (:mod:`therapist`) and the thigh and calf sensors
(:mod:`limb_sensors`), for Physiotherobot (akdogan2011).

The plant adds :meth:`torque` to the motor torque over each period (both act
on the one rigid body the simulation integrates) and, after the step, tells
:meth:`observe` the state and the period's acceleration, from which the
sensors are read. A scenario is plain data (``from_dict``: the plant node's
``limb_scenario`` YAML file):

    patient: {behaviour: move, joint: knee_flexion, rom_deg: [20, 80], speed_deg_s: 16, ...}
    therapist: {joint: knee_flexion, rom_deg: [20, 70], ...}     # optional
    sensors: {noise_std_n: 0.2, seed: 0}
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path as FsPath

import numpy as np
import yaml

from rehab_contracts.robot_model import RobotModel
from rehab_hw_sim.core.limb_sensors import LimbForceSensors
from rehab_hw_sim.core.patient_motion import PatientConfig, PatientMotion
from rehab_hw_sim.core.therapist import TherapistHand, therapist_config


@dataclass
class LimbInteraction:
    model: RobotModel
    patient: PatientMotion | None = None
    therapist: TherapistHand | None = None
    sensors: LimbForceSensors | None = None
    tau_limb: np.ndarray = field(default=None)            # muscle + hand torque of the last period
    readings: dict[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = self.model.nq
        if self.tau_limb is None:
            self.tau_limb = np.zeros(n)
        if self.sensors is None:
            self.sensors = LimbForceSensors(self.model)
        self.patient_tau = np.zeros(n)
        self.therapist_tau = np.zeros(n)
        self.readings = {k: np.zeros(3) for k in ("thigh", "calf")}

    @classmethod
    def from_dict(cls, model: RobotModel, d: dict | None) -> "LimbInteraction":
        d = dict(d or {})
        unknown = set(d) - {"patient", "therapist", "sensors"}
        if unknown:
            raise ValueError(f"unknown scenario section(s) {sorted(unknown)}: patient, therapist, sensors")
        s = dict(d.get("sensors") or {})
        sensors = LimbForceSensors(model, float(s.get("noise_std_n", 0.2)), s.get("bias_n"), int(s.get("seed", 0)))
        patient = PatientMotion(model, PatientConfig.from_dict(d["patient"])) if d.get("patient") else None
        therapist = TherapistHand(model, therapist_config(d["therapist"])) if d.get("therapist") else None
        return cls(model, patient, therapist, sensors)

    @classmethod
    def from_file(cls, model: RobotModel, path: str) -> "LimbInteraction":
        return cls.from_dict(model, yaml.safe_load(FsPath(path).read_text()) or {})

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Muscle + hand torque on the limb for the coming period [N m]."""
        n = self.model.nq
        self.patient_tau = self.patient.torque(t, q, v) if self.patient else np.zeros(n)
        self.therapist_tau = self.therapist.torque(t, q, v) if self.therapist else np.zeros(n)
        self.tau_limb = self.patient_tau + self.therapist_tau
        return self.tau_limb

    def relax(self) -> None:
        """Brakes on: nothing moves, nothing is pushed."""
        self.tau_limb = np.zeros(self.model.nq)

    def observe(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> None:
        """Read the sensors at the end of a period with acceleration `a`."""
        self.readings = self.sensors.read(q, v, a, self.tau_limb)

    def tare(self) -> None:
        self.sensors.tare()


class LimbTorqueAdapter:
    """Stands in for a PlantSimulation's voluntary-torque model: the torque the
    patient and the therapist put on the limb, from the plant's state (the
    plant calls ``patient.torque(*reference)`` when patient_share > 0; the
    reference is not used: this patient has its own intent)."""

    def __init__(self, sim, interaction: LimbInteraction) -> None:
        self.sim, self.interaction = sim, interaction

    def torque(self, qd, qd_dot, qd_ddot) -> np.ndarray:  # noqa: ARG002
        return self.interaction.torque(self.sim.t, self.sim.q, self.sim.v)


def attach(sim, interaction: LimbInteraction) -> LimbInteraction:
    """Wire `interaction` into a PlantSimulation without changing its code: the
    adapter replaces its patient model (the sim needs patient_share > 0 and a
    reference each step), and its ``integrate`` is wrapped so that the sensors are
    read after every period with that period's acceleration."""
    if sim.config.patient_share <= 0:
        raise ValueError("the limb interaction needs the plant's patient_share > 0 (it enables the patient torque)")
    sim.patient = LimbTorqueAdapter(sim, interaction)
    original = sim.integrate
    dt = sim.config.dt

    def integrate(tau, brakes, reference):
        v0 = sim.v.copy()
        original(tau, brakes, reference)
        if brakes:
            interaction.relax()
        interaction.observe(sim.q, sim.v, (sim.v - v0) / dt)

    sim.integrate = integrate   # PlantSimulation.step and the simulated hardware component both integrate here
    interaction.torque(sim.t, sim.q, sim.v)
    interaction.observe(sim.q, sim.v, np.zeros_like(sim.v))
    sim.limb = interaction
    return interaction
