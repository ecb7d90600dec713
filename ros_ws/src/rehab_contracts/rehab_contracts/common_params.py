"""Parameter rows every node of the loop shares, declared once.

``rate_hz`` is the plant's step rate every node turns stamps into step ids
with; ``wait_subscribers`` holds a node's first loop message until its topic
has enough matched subscribers. The masses of the limb the zhang2011
voluntary-torque estimate uses (eq. 6) are read by the plant's sensor model
and the controller alike.
"""
from __future__ import annotations

from typing import Any

from rehab_contracts.params import Param, setting
from rehab_contracts.zhang2011_model import DEFAULT_PARAMS as LEG

RATE_HZ = Param("rate_hz", 1000.0, "plant rate [Hz]: step id = stamp / period", 10.0, 10000.0)


def wait_subscribers(what: str, topic: str, who: str = "", default: int = 1) -> Param:
    """The ``wait_subscribers`` row: hold `what` (the node's first loop
    message) until `topic` has this many matched subscribers (`who`: which)."""
    return Param("wait_subscribers", default, f"hold {what} until {topic} has this many matched subscribers"
                 + (f" ({who})" if who else ""), 0, 100)


def thigh_mass_kg() -> Any:
    """Settings field m_t of zhang2011 eq. 6 [kg] (not given: the plant's m1)."""
    return setting(LEG.m1, "m_t of zhang2011 eq. 6 (not given: m1)", 0.0, 200.0)


def crus_mass_kg() -> Any:
    """Settings field m_c of zhang2011 eq. 6 [kg] (not given: the plant's m2)."""
    return setting(LEG.m2, "m_c of zhang2011 eq. 6 (not given: m2)", 0.0, 200.0)
