"""Control laws: plain classes with no rclpy, one concept each.

Every law maps a :class:`~rehab_control.core.laws.base.LawInput` to joint
torques; the controller node only moves messages in and out.
"""
from rehab_control.core.laws.base import ControlLaw, LawInput
from rehab_control.core.laws.computed_torque import ComputedTorqueLaw
from rehab_control.core.laws.pd_gravity import PDGravityLaw

LAWS: dict[str, type] = {
    ComputedTorqueLaw.name: ComputedTorqueLaw,
    PDGravityLaw.name: PDGravityLaw,
}

__all__ = ["ControlLaw", "LawInput", "ComputedTorqueLaw", "PDGravityLaw", "LAWS"]
