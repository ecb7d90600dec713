"""One control step, without ROS: the law, the voluntary-torque estimate,
the interaction torque and the bumpless switch between laws.

The controller node and the in-process runner both call :meth:`step`, so a
graph run and an in-process run of the same study give the same torques.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from rehab_contracts.common_params import crus_mass_kg, thigh_mass_kg
from rehab_contracts.params import CheckedSettings, accept_values, setting, settings_from
from rehab_contracts.robot_model import RobotModel
from rehab_control.core.laws import (
    LAW_PARAMETERS,
    LAW_TABLE,
    LawInput,
    LawSettings,
    law_class,
    law_for,
    law_settings,
    settings_values,
)
from rehab_control.core.laws.computed_torque import ComputedTorqueSettings
from rehab_control.core.voluntary_estimator import estimate_voluntary_torque, interaction_mode


@dataclass(frozen=True)
class ControllerSettings(CheckedSettings):
    """What the controller does around the law (node parameters of the same names)."""

    compensate_voluntary: bool = setting(
        True, "estimate the patient's voluntary torque from the force sensor and supply only the rest "
        "(zhang2011 eqs. 6-7)")
    sensor_frame: str = setting("foot", "URDF frame of that force sensor")
    thigh_mass_kg: float = thigh_mass_kg()
    crus_mass_kg: float = crus_mass_kg()
    switch_blend_s: float = setting(0.1, "bumpless switch: the torque difference at a law switch decays with "
                                    "this time constant [s]", 0.0, 10.0)


@dataclass
class ControlOutput:
    tau: np.ndarray                  # what the robot is commanded [N m]
    tau_law: np.ndarray              # the law's own output (before compensation and blending)
    tau_voluntary: np.ndarray        # estimated voluntary torque of the patient
    voluntary_force: np.ndarray | None = None   # (x, z) at the sensor [N]
    static_force: float = 0.0
    pressing_force: float = 0.0
    mode: str = "none"               # assist | resist | none


class ControllerCore:
    """The controller's per-step computation.

    Bumpless switching: when the law changes, the first command of the new
    law equals the last command of the old one, and the difference decays
    with time constant ``switch_blend_s``; so a switch adds no torque step
    beyond the new law's own change from one step to the next. Integrators
    and adaptive weights of the new law start from zero (its ``reset``)."""

    def __init__(self, model: RobotModel, law: LawSettings | None = None,
                 settings: ControllerSettings | None = None) -> None:
        """`law`: a law's settings (``LAWS[name].Settings``, e.g.
        ``PIDGravitySettings(kp=(300.0,))``); None = computed torque with its defaults."""
        self.model = model
        self.settings = settings or ControllerSettings()
        law = law if law is not None else ComputedTorqueSettings()
        #: the current value of every law parameter by name: a switch to another
        #: law takes the values set so far (as the node's parameters do)
        self.values: dict[str, Any] = {p.name: p.default for p in LAW_PARAMETERS}
        self.law = self.build(law)
        self.values.update(settings_values(law))
        self.last_tau: np.ndarray | None = None
        self.blend: np.ndarray | None = None
        self.blend_t0 = 0.0
        self.switch_pending = False

    @classmethod
    def named(cls, model: RobotModel, name: str, values: Mapping[str, Any] | None = None,
              settings: ControllerSettings | None = None) -> ControllerCore:
        """Law `name` with parameter values by name (a node's table, a
        mode's changes: checked against the declarations; others' names kept
        for later switches). Raises ValueError."""
        values = {k: v for k, v in (values or {}).items() if k in LAW_TABLE}
        core = cls(model, law_settings(name, values), settings)
        core.values.update(accept_values(LAW_TABLE, values))
        return core

    def build(self, settings: LawSettings):
        """The law of `settings` on this robot (ValueError when they do not suit it)."""
        return law_for(settings)(self.model, settings)

    @classmethod
    def from_table(cls, model: RobotModel, values: Mapping[str, Any]) -> ControllerCore:
        """From the controller node's parameter values by name (``law``, the
        :class:`ControllerSettings` fields and the law parameters)."""
        return cls.named(model, values["law"], values, settings_from(ControllerSettings, values))

    @property
    def law_name(self) -> str:
        return self.law.name

    @property
    def compensate_voluntary(self) -> bool:
        return self.settings.compensate_voluntary

    @property
    def sensor_frame(self) -> str:
        return self.settings.sensor_frame

    def configure(self, settings: ControllerSettings) -> None:
        """New settings around the law (the law and its state stay)."""
        self.settings = settings

    def apply(self, settings: LawSettings) -> None:
        """Switch to (or re-tune) the law of `settings`; raises ValueError and
        keeps the old law when the settings do not suit this robot."""
        law = self.build(settings)
        if law.name != self.law.name and self.last_tau is not None:
            self.switch_pending = True
        elif law.name == self.law.name:
            law.carry_over(self.law)  # re-tuning keeps what an adaptive law learnt
        self.law = law
        self.values.update(settings_values(settings))

    def select(self, name: str, changes: Mapping[str, Any] | None = None) -> None:
        """Switch to (or re-tune) law `name` with parameter changes by name
        (any law's: kept for later switches). Every value is checked against
        its declaration (type, range, finite); raises ValueError and keeps
        the old law and values when one is not acceptable."""
        law_class(name)
        checked = accept_values(LAW_TABLE, changes or {})
        self.apply(law_settings(name, {**self.values, **checked}))
        self.values.update(checked)

    def step(self, t: float, dt: float, q: np.ndarray, v: np.ndarray, qd: np.ndarray, vd: np.ndarray,
             ad: np.ndarray, force: np.ndarray | None = None) -> ControlOutput:
        tau_ext = None
        frame = self.settings.sensor_frame
        if force is not None and frame and self.law.uses_force:
            jac = self.model.frame_jacobian(q, frame)[:3]
            tau_ext = jac.T @ force
        tau_law = self.law.compute(LawInput(t=t, q=q, v=v, qd=qd, vd=vd, ad=ad, dt=dt, tau_ext=tau_ext))
        compensate = self.settings.compensate_voluntary and force is not None
        out = ControlOutput(tau=tau_law, tau_law=tau_law, tau_voluntary=None if compensate else np.zeros(tau_law.shape))
        if compensate:
            tau_vol, f_vol, fs, pressing = estimate_voluntary_torque(
                self.model, frame, q, force, self.settings.thigh_mass_kg, self.settings.crus_mass_kg)
            out.tau_voluntary, out.voluntary_force = tau_vol, f_vol
            out.static_force, out.pressing_force = float(fs), float(pressing)
            out.mode = interaction_mode(pressing, fs)
            out.tau = tau_law - tau_vol
        if self.switch_pending:
            self.blend = self.last_tau - out.tau
            self.blend_t0 = t
            self.switch_pending = False
        if self.blend is not None:
            tc = self.settings.switch_blend_s
            decay = math.exp(-(t - self.blend_t0) / tc) if tc > 0 else 0.0
            if decay < 1e-6:
                self.blend = None
            else:
                out.tau = out.tau + self.blend * decay
        self.last_tau = out.tau
        return out

