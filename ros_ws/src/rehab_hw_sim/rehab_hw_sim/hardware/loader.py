"""Which hardware component a plant runs: ``sim`` (the simulated robot +
patient) or a ``package.module:Class`` spec, built by the convention every
component follows: ``Cls.from_config(model, config, period_s)``."""
from __future__ import annotations

import importlib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from rehab_contracts.hardware_interface import HardwareInterface
from rehab_contracts.robot_model import RobotModel

SIM = "sim"
SIM_SPEC = "rehab_hw_sim.hardware.simulated:SimulatedHardware"


def component_class(spec: str) -> type:
    """'sim' or 'package.module:Class' -> the class (ValueError with a clear message otherwise)."""
    spec = SIM_SPEC if spec == SIM else spec
    module, sep, name = spec.partition(":")
    if not sep or not module or not name:
        raise ValueError(f"hardware must be 'sim' or 'package.module:Class', got {spec!r}")
    try:
        cls = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"cannot load hardware component {spec!r}: {exc}") from exc
    if not callable(getattr(cls, "from_config", None)):
        raise ValueError(f"hardware component {spec!r} has no from_config(model, config, period_s)")
    return cls


def load_config(path: str) -> dict[str, Any]:
    """A driver's YAML configuration file ('' = none)."""
    if not path:
        return {}
    import yaml

    try:
        data = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f"hardware_config {path!r}: {exc}") from exc
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ValueError(f"hardware_config {path!r}: expected a mapping, got {type(data).__name__}")
    return data


def make_component(spec: str, model: RobotModel, config: Mapping[str, Any], period_s: float) -> HardwareInterface:
    hw = component_class(spec).from_config(model, config, period_s)
    if not isinstance(hw, HardwareInterface):
        raise ValueError(f"hardware component {spec!r} does not implement HardwareInterface "
                         "(info, lifecycle, on_configure/on_activate/on_deactivate/on_error, read, write)")
    if list(hw.info.joint_names) != list(model.joint_names):
        raise ValueError(f"hardware component {spec!r} has joints {list(hw.info.joint_names)}, the robot "
                         f"description {list(model.joint_names)}")
    return hw
