"""HMI test helpers (akdogan2011), imported by the tests of this directory;
named uniquely so that it never clashes with another directory's helpers."""
from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RULES = ROOT / "ros_ws" / "src" / "rehab_hmi" / "rules" / "akdogan2011.yaml"


from ros_harness import Harness, params  # noqa: E402,F401 - re-exported for this directory's tests


def subject(tone: int, pid: str = "S2", mass: float = 80.0):
    """The paper's subject: 80 kg, 1.80 m, 0.55 m calf."""
    from rehab_hmi.core.profile import make_profile

    return make_profile(mass_kg=mass, height_m=1.8, age_years=23, muscle_tone=tone, calf_length_m=0.55,
                        patient_id=pid)
