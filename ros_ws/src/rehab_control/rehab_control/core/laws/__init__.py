"""Control laws: plain classes with no rclpy, one concept each.

Every law maps a :class:`~rehab_control.core.laws.base.LawInput` to joint
torques and is built from the controller's parameter table with
``from_params(model, params)``; the controller node only moves messages.
"""
from rehab_control.core.laws.admittance_pid import AdmittancePIDLaw
from rehab_control.core.laws.base import ControlLaw, LawInput
from rehab_control.core.laws.computed_torque import ComputedTorqueLaw
from rehab_control.core.laws.impedance import ImpedanceLaw
from rehab_control.core.laws.limb_impedance import LimbImpedanceLaw
from rehab_control.core.laws.pd import PDLaw
from rehab_control.core.laws.pd_gravity import PDGravityLaw
from rehab_control.core.laws.pid_gravity import PIDGravityLaw
from rehab_control.core.laws.rbf_computed_torque import RBFComputedTorqueLaw
from rehab_control.core.laws.slotine_li_rbf import SlotineLiRBFLaw

LAWS: dict[str, type] = {
    law.name: law
    for law in (PDLaw, ComputedTorqueLaw, RBFComputedTorqueLaw, PDGravityLaw, PIDGravityLaw, AdmittancePIDLaw,
                ImpedanceLaw, SlotineLiRBFLaw, LimbImpedanceLaw)
}

__all__ = ["ControlLaw", "LawInput", "LAWS", "ComputedTorqueLaw", "RBFComputedTorqueLaw", "PDGravityLaw",
           "PIDGravityLaw", "AdmittancePIDLaw", "ImpedanceLaw", "SlotineLiRBFLaw", "PDLaw",
           "LimbImpedanceLaw"]
