"""The law parameter changes a rehab_msgs/ControlMode asks for, checked.

The message carries the common gains as per-joint arrays (kp, ki, kv and the
impedance) and any other law parameter as a name/value pair. Every value is
checked against the parameter's declaration (the same one the controller
node's parameters have: type, range, finiteness) and the message's own
shape: names matched one to one with values, no name twice, joints the
robot's. The first violation raises ValueError with the reason.
"""
from __future__ import annotations

from typing import Any

from rehab_contracts.params import accept_values
from rehab_control.core.laws import LAW_TABLE

#: the per-joint arrays of ControlMode (empty = keep the current values)
ARRAY_FIELDS = ("kp", "ki", "kv", "impedance_mass", "impedance_damping", "impedance_stiffness")


def mode_changes(msg: Any, joint_names: list[str]) -> dict[str, Any]:
    """Checked parameter changes of `msg` (law parameters by name; per-joint
    arrays in the robot's joint order). Raises ValueError."""
    names, values = list(msg.parameter_names), list(msg.parameter_values)
    if len(names) != len(values):
        raise ValueError(f"{len(names)} parameter names but {len(values)} values")
    order = None
    if msg.joint_names:
        given = list(msg.joint_names)
        if sorted(given) != sorted(joint_names) or len(set(given)) != len(given):
            raise ValueError(f"joint_names {given} are not the robot's joints {joint_names}")
        order = [given.index(n) for n in joint_names]
    changes: dict[str, Any] = {}
    for field in ARRAY_FIELDS:
        array = [float(v) for v in getattr(msg, field)]
        if not array:
            continue
        if order is not None and len(array) == len(order):
            array = [array[i] for i in order]
        changes[field] = array
    for name, value in zip(names, values, strict=True):
        if name in changes:
            raise ValueError(f"parameter '{name}' is given twice")
        changes[name] = float(value)
    return accept_values(LAW_TABLE, changes)
