"""Control laws: plain classes with no rclpy, one concept each.

Every law maps a :class:`~rehab_control.core.laws.base.LawInput` to joint
torques and is built from its typed settings, ``LAWS[name](model,
settings)``, where ``LAWS[name].Settings`` is the law's settings dataclass
(its fields declared once with rehab_contracts.params.setting; the shared
gain groups are in :mod:`gains`). The controller node declares the union of
every law's fields (:data:`LAW_PARAMETERS`) and checks a mode message against
the same declarations (:func:`law_settings`).
"""
from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from rehab_contracts.params import Param, accept_values, merged_params
from rehab_control.core.laws.admittance_pid import AdmittancePIDLaw, AdmittancePIDSettings
from rehab_control.core.laws.base import ControlLaw, LawInput
from rehab_control.core.laws.computed_torque import ComputedTorqueLaw, ComputedTorqueSettings
from rehab_control.core.laws.gains import LawSettings
from rehab_control.core.laws.impedance import ImpedanceLaw, ImpedanceSettings
from rehab_control.core.laws.limb_impedance import LimbImpedanceLaw, LimbImpedanceSettings
from rehab_control.core.laws.pd import PDLaw, PDSettings
from rehab_control.core.laws.pd_gravity import PDGravityLaw, PDGravitySettings
from rehab_control.core.laws.pid_gravity import PIDGravityLaw, PIDGravitySettings
from rehab_control.core.laws.rbf_computed_torque import RBFComputedTorqueLaw, RBFComputedTorqueSettings
from rehab_control.core.laws.slotine_li_rbf import SlotineLiRBFLaw, SlotineLiRBFSettings

LAWS: dict[str, type] = {
    law.name: law
    for law in (PDLaw, ComputedTorqueLaw, RBFComputedTorqueLaw, PDGravityLaw, PIDGravityLaw, AdmittancePIDLaw,
                ImpedanceLaw, SlotineLiRBFLaw, LimbImpedanceLaw)
}

#: every law's settings fields, each name once (a shared gain is one declaration)
LAW_PARAMETERS: list[Param] = merged_params([law.Settings for law in LAWS.values()])
LAW_TABLE: dict[str, Param] = {p.name: p for p in LAW_PARAMETERS}


def law_class(name: str) -> type:
    """The law called `name` (ValueError naming the laws otherwise)."""
    if name not in LAWS:
        raise ValueError(f"unknown law '{name}'; laws are {sorted(LAWS)}")
    return LAWS[name]


def law_for(settings: LawSettings) -> type:
    """The law `settings` are the settings of (each law has its own class)."""
    for law in LAWS.values():
        if type(settings) is law.Settings:
            return law
    raise ValueError(f"{type(settings).__name__} is not the settings of a law of {sorted(LAWS)}")


def law_settings(name: str, values: Mapping[str, Any]) -> LawSettings:
    """The settings of law `name` from parameter values by name (any law's
    names; those of other laws are kept by the caller, not used here).

    Every value is checked against its declaration first (type, range,
    finiteness; a single number for a per-joint field is one value for all
    joints): raises ValueError with the reason."""
    cls = law_class(name).Settings
    checked = accept_values(LAW_TABLE, values)
    kwargs = {}
    for f in dataclasses.fields(cls):
        if f.name in checked:
            v = checked[f.name]
            kwargs[f.name] = tuple(v) if isinstance(f.default, tuple) else v
    return cls(**kwargs)


def settings_values(settings: LawSettings) -> dict[str, Any]:
    """The parameter values of a law's settings, by name (tuples as lists)."""
    return {f.name: list(v) if isinstance(v := getattr(settings, f.name), tuple) else v
            for f in dataclasses.fields(settings) if f.name in LAW_TABLE}


__all__ = ["ControlLaw", "LawInput", "LawSettings", "LAWS", "LAW_PARAMETERS", "LAW_TABLE", "law_class", "law_for", "law_settings",
           "settings_values", "ComputedTorqueLaw", "RBFComputedTorqueLaw", "PDGravityLaw", "PIDGravityLaw",
           "AdmittancePIDLaw", "ImpedanceLaw", "SlotineLiRBFLaw", "PDLaw", "LimbImpedanceLaw",
           "ComputedTorqueSettings", "RBFComputedTorqueSettings", "PDGravitySettings", "PIDGravitySettings",
           "AdmittancePIDSettings", "ImpedanceSettings", "SlotineLiRBFSettings", "PDSettings",
           "LimbImpedanceSettings"]
