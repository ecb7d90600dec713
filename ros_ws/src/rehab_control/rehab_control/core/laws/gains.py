"""The gain groups several laws share, each declared once (default, meaning,
range; rehab_contracts.params.setting). A law's settings dataclass derives
from the groups it uses and adds its own fields, so ``kp`` is written once
however many laws take it; the controller node declares the union of every
law's fields (:func:`rehab_control.core.laws.law_parameters`).

Per-joint gains are tuples: one value applies to every joint.
"""
from __future__ import annotations

from dataclasses import dataclass

from rehab_contracts.params import CheckedSettings, setting


class LawSettings(CheckedSettings):
    """Base of every law's settings dataclass (``LAWS[name].Settings``)."""


@dataclass(frozen=True)
class PDGains(LawSettings):
    """Proportional and derivative gains (zhang2011 eq. 8: Kp 16, Kv 8)."""

    kp: tuple[float, ...] = setting((16.0,), "proportional gain per joint (one value: all joints) "
                                    "(zhang2011: 16; pan2013 PID: 300)", 0.0, 1e7)
    kv: tuple[float, ...] = setting((8.0,), "derivative gain per joint (zhang2011: 8; pan2013 PID: 1.5)", 0.0, 1e6)


@dataclass(frozen=True)
class PIDGains(PDGains):
    """PD plus the integral of pan2013 eq. 5 (Ki 0.5) with its anti-windup bound."""

    ki: tuple[float, ...] = setting((0.5,), "integral gain per joint (pan2013: 0.5)", 0.0, 1e7)
    integral_limit: tuple[float, ...] = setting((1.0,), "PID anti-windup: |∫e dt| <= this [rad s]", 0.0, 1e3)


@dataclass(frozen=True)
class ImpedanceGains(LawSettings):
    """The target impedance Md, Dd, Kd per joint (impedance, admittance, limb impedance)."""

    impedance_mass: tuple[float, ...] = setting((1.0,), "impedance/admittance Md per joint [kg m^2]", 1e-6, 1e6)
    impedance_damping: tuple[float, ...] = setting((20.0,), "impedance/admittance Dd per joint [N m s/rad]",
                                                   0.0, 1e7)
    impedance_stiffness: tuple[float, ...] = setting((100.0,), "impedance/admittance Kd per joint [N m/rad]",
                                                     0.0, 1e8)
