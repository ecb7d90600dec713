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
#: a lockstep session's wait for a driver's process data in a period [s] (realtime: the driver's own, one period)
LOCKSTEP_TPDO_TIMEOUT_S = 2.0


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


def driver_config(spec: str, params: Mapping[str, Any]) -> dict[str, Any]:
    """A driver's configuration from the plant's parameters: its YAML file
    (``hardware_config``), the bus from ``hardware_bus`` when given, and for a
    component that emulates its robot on the simulated plant (its class says
    ``takes_plant_settings``) the plant's own settings under ``plant`` (start
    pose, model error, patient, seed: the node set's, as the sim gets them)."""
    config = load_config(str(params.get("hardware_config", "")))
    if params.get("hardware_bus"):
        config["bus"] = str(params["hardware_bus"])
    if params.get("mode") == "lockstep" and not config.get("tpdo_timeout_s"):
        # lockstep waits for the drives' process data as it waits for a live commander (not one period)
        config["tpdo_timeout_s"] = LOCKSTEP_TPDO_TIMEOUT_S
    if getattr(component_class(spec), "takes_plant_settings", False):
        from rehab_contracts.params import params_of
        from rehab_hw_sim.core.simulation import PlantConfig

        names = {p.name for p in params_of(PlantConfig)} | {"initial_positions", "effort_limits", "velocity_limits"}
        # the session's settings win over the file's (the file may give a robot's own defaults)
        config["plant"] = {**dict(config.get("plant") or {}), **{k: v for k, v in params.items() if k in names}}
    return config


def make_component(spec: str, model: RobotModel, config: Mapping[str, Any], period_s: float) -> HardwareInterface:
    hw = component_class(spec).from_config(model, config, period_s)
    if not isinstance(hw, HardwareInterface):
        raise ValueError(f"hardware component {spec!r} does not implement HardwareInterface "
                         "(info, lifecycle, on_configure/on_activate/on_deactivate/on_error, read, write)")
    if list(hw.info.joint_names) != list(model.joint_names):
        raise ValueError(f"hardware component {spec!r} has joints {list(hw.info.joint_names)}, the robot "
                         f"description {list(model.joint_names)}")
    return hw
