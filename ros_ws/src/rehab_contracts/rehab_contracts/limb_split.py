"""Robot-only and limb-only models from one URDF whose patient limb is in
links named ``*_limb`` (rehab_hw_sim.core.physiotherobot, ``split=True``).

The controller knows its own mechanism (braces, links): the robot-only
model. The patient's limb rests in the braces and its load reaches the robot
through the force sensors; the limb-only model gives its weight and inertia
(computed from the patient's data, akdogan2011 section 3.2), which the HMI
rules may ask the robot to carry (``limb_gravity``). A URDF without ``*_limb``
links is all robot: the limb model then has no mass.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from rehab_contracts.robot_model import RobotModel

LIMB_SUFFIX = "_limb"
# Keyed by the URDF text, not by id(model): an id is reused once its model
# is garbage collected, and would hand another patient's limb to this one.
_CACHE: dict[str, tuple[RobotModel, RobotModel, bool]] = {}
_CACHE_SIZE = 32


def _strip(urdf: str, keep_limb: bool) -> str:
    root = ET.fromstring(urdf)
    for link in root.findall("link"):
        is_limb = link.get("name", "").endswith(LIMB_SUFFIX)
        if is_limb != keep_limb:
            for inertial in link.findall("inertial"):
                link.remove(inertial)
    return ET.tostring(root, encoding="unicode")


def has_limb(urdf: str) -> bool:
    root = ET.fromstring(urdf)
    return any(lk.get("name", "").endswith(LIMB_SUFFIX) and lk.find("inertial") is not None
               for lk in root.findall("link"))


def split_model(model: RobotModel) -> tuple[RobotModel, RobotModel, bool]:
    """(robot-only model, limb-only model, whether the URDF has a limb), cached
    per URDF text (a model without a limb maps to itself)."""
    key = model.urdf
    hit = _CACHE.get(key)
    if hit is not None:
        return hit if hit[2] else (model, model, False)
    if has_limb(model.urdf):
        robot = RobotModel.from_urdf_string(_strip(model.urdf, keep_limb=False))
        limb = RobotModel.from_urdf_string(_strip(model.urdf, keep_limb=True))
        out = (robot, limb, True)
    else:
        out = (model, model, False)
    if len(_CACHE) >= _CACHE_SIZE:
        _CACHE.pop(next(iter(_CACHE)))
    _CACHE[key] = out
    return out


def limb_gravity(model: RobotModel, q: np.ndarray) -> np.ndarray:
    """Joint torque of the limb's weight (zero when the URDF has no limb links)."""
    robot, limb, present = split_model(model)
    return limb.gravity(q) if present else np.zeros(model.nq)


def limb_inverse_dynamics(model: RobotModel, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
    robot, limb, present = split_model(model)
    return limb.inverse_dynamics(q, v, a) if present else np.zeros(model.nq)
