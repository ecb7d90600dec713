"""Physiotherobot (akdogan2011): the 3-DOF leg robot with the patient's limb,
as a URDF that Pinocchio loads, scaled from the patient's mass and height.

Joints (the patient lies supine, the leg along +x on the bed, z up):

- ``hip_abduction`` (axis 0, link 0, about z): abduction positive, toward +y;
- ``hip_flexion`` (axis 1, θ1): the thigh's angle from the bed, positive
  lifts the thigh (axis 0 −1 0);
- ``knee_flexion`` (axis 2, θ2): the calf's angle *relative to the thigh*,
  positive flexes the knee (the calf drops below the thigh line, axis 0 1 0).
  The paper's knee motor sits at the base and drives the knee through a
  parallelogram, so the motor turns the calf's absolute angle θ1 − θ2; the
  URDF's serial chain uses the relative angle, and the HMI converts.

Ranges of motion (robot, akdogan2011): knee −35°/90°, hip flexion
−15°/45°, hip abduction 0°/120°. Actuators (motor stall torque × gear ratio,
the continuous torque the motors hold; the gearboxes are rated above it):
axis 0 1.15 × 80 = 92 N m, axis 1 4.7 × 40 = 188 N m, axis 2 1.15 × 100 =
115 N m; speeds 6000 rpm / gear = 450, 900, 360 °/s.

Segments: Winter's anthropometric table (D. A. Winter, Biomechanics and
Motor Control of Human Movement, Table 4.1): thigh length 0.245 H, mass
0.100 M, COM 0.433 from the hip, radius of gyration 0.323 about the COM;
leg (calf) length 0.246 H, mass 0.0465 M, COM 0.433 from the knee, radius of
gyration 0.302; the foot (0.0145 M) is lumped at the calf's end. The paper's
subject (80 kg, 180 cm) has a 0.55 m calf to the sensor, longer than Winter's
0.443 m: a measured length overrides the table. The robot's own braces add
``brace_thigh_kg`` and ``brace_calf_kg`` (not given by the paper: 2.0 and 1.5
kg, uniform along the segment). Force/torque sensors: frames
``thigh_sensor`` (at 0.6 of the thigh) and ``calf_sensor`` (at the calf's
end, where the paper's load and sensor radius are).

Two forms of the same robot + leg (same joints, frames, limits, and the same
combined masses, COMs and inertias, to round-off): lumped (the shipped
``urdf/physiotherobot.urdf``: each of ``thigh`` and ``calf`` is limb + brace)
and ``split=True``, where the patient's thigh and calf are fixed child links
``thigh_limb`` and ``calf_limb`` of the braces ``thigh`` and ``calf``.
Pinocchio merges them for the dynamics; the URDF text keeps them apart, so
that :mod:`rehab_contracts.limb_split` can build the robot-only model (what
the controller knows of its own mechanism) and the limb-only model (what the
force sensors carry between the limb and the braces).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

# akdogan2011 device figures
ROM_DEG = {"hip_abduction": (0.0, 120.0), "hip_flexion": (-15.0, 45.0), "knee_flexion": (-35.0, 90.0)}
TORQUE_NM = {"hip_abduction": 1.15 * 80, "hip_flexion": 4.7 * 40, "knee_flexion": 1.15 * 100}
SPEED_DEG_S = {"hip_abduction": 6000 * 6 / 80, "hip_flexion": 6000 * 6 / 40, "knee_flexion": 6000 * 6 / 100}

# Winter's table
THIGH_LEN, THIGH_MASS, THIGH_COM, THIGH_GYR = 0.245, 0.100, 0.433, 0.323
CALF_LEN, CALF_MASS, CALF_COM, CALF_GYR = 0.246, 0.0465, 0.433, 0.302
FOOT_MASS = 0.0145

# Physiotherobot's braces and the thigh sensor's place (not given by the paper: ours)
BRACE_THIGH_KG = 2.0
BRACE_CALF_KG = 1.5
THIGH_SENSOR_FRACTION = 0.6


@dataclass(frozen=True)
class LegSegments:
    thigh_length_m: float
    calf_length_m: float
    thigh_mass_kg: float
    calf_mass_kg: float          # calf + foot
    thigh_com_m: float
    calf_com_m: float
    thigh_inertia: float         # about the COM, perpendicular axes [kg m^2]
    calf_inertia: float


def segments(mass_kg: float, height_m: float, thigh_length_m: float | None = None,
             calf_length_m: float | None = None, brace_thigh_kg: float = BRACE_THIGH_KG,
             brace_calf_kg: float = BRACE_CALF_KG) -> LegSegments:
    """Limb + brace segments of a patient (patients up to 100 kg, akdogan2011)."""
    if not 20.0 <= mass_kg <= 100.0:
        raise ValueError(f"patient mass {mass_kg} kg outside 20..100 kg (the device is rated for 100 kg)")
    if not 1.0 <= height_m <= 2.2:
        raise ValueError(f"patient height {height_m} m outside 1.0..2.2 m")
    lt = thigh_length_m or THIGH_LEN * height_m
    lc = calf_length_m or CALF_LEN * height_m
    if not (0.2 <= lt <= 0.7 and 0.2 <= lc <= 0.8):
        raise ValueError(f"segment lengths thigh {lt:.3f} m, calf {lc:.3f} m are not plausible")
    mt_limb, mc_limb = THIGH_MASS * mass_kg, (CALF_MASS + FOOT_MASS) * mass_kg
    mt, mc = mt_limb + brace_thigh_kg, mc_limb + brace_calf_kg
    # COM: limb at Winter's fraction, foot lumped at the calf's end, braces uniform
    ct = (mt_limb * THIGH_COM * lt + brace_thigh_kg * lt / 2) / mt
    cc_limb = (CALF_MASS * mass_kg * CALF_COM * lc + FOOT_MASS * mass_kg * lc) / mc_limb
    cc = (mc_limb * cc_limb + brace_calf_kg * lc / 2) / mc
    it = mt_limb * (THIGH_GYR * lt) ** 2 + mt_limb * (THIGH_COM * lt - ct) ** 2 \
        + brace_thigh_kg * lt ** 2 / 12 + brace_thigh_kg * (lt / 2 - ct) ** 2
    ic = CALF_MASS * mass_kg * ((CALF_GYR * lc) ** 2 + (CALF_COM * lc - cc) ** 2) \
        + FOOT_MASS * mass_kg * (lc - cc) ** 2 + brace_calf_kg * (lc ** 2 / 12 + (lc / 2 - cc) ** 2)
    return LegSegments(lt, lc, mt, mc, ct, cc, it, ic)


def physiotherobot_urdf(mass_kg: float = 80.0, height_m: float = 1.80, thigh_length_m: float | None = None,
                        calf_length_m: float | None = 0.55, split: bool = False) -> str:
    """The URDF of Physiotherobot with this patient's leg: lumped (each segment limb + brace), or with
    `split` the limb in its own links ``thigh_limb`` and ``calf_limb`` (module docstring)."""
    d = 9 if split else 6        # the split form's digits keep its combined inertias equal to round-off
    if split:
        limb = segments(mass_kg, height_m, thigh_length_m, calf_length_m, brace_thigh_kg=0.0, brace_calf_kg=0.0)
        lt, lc = limb.thigh_length_m, limb.calf_length_m
    else:
        s = segments(mass_kg, height_m, thigh_length_m, calf_length_m)
        lt, lc = s.thigh_length_m, s.calf_length_m

    def limit(j: str) -> str:
        lo, hi = (math.radians(a) for a in ROM_DEG[j])
        return (f'<limit lower="{lo:.6f}" upper="{hi:.6f}" effort="{TORQUE_NM[j]:.1f}" '
                f'velocity="{math.radians(SPEED_DEG_S[j]):.4f}"/>')

    def inertial(m: float, c: float, i: float) -> str:
        return (f'<inertial><origin xyz="{c:.{d}f} 0 0" rpy="0 0 0"/><mass value="{m:.{d}f}"/>'
                f'<inertia ixx="{1e-4 * m:.{d}g}" ixy="0" ixz="0" iyy="{i:.{d}f}" iyz="0" izz="{i:.{d}f}"/></inertial>')

    def limb_link(segment: str, m: float, c: float, i: float) -> str:
        return (f"""
  <link name="{segment}_limb">{inertial(m, c, i)}</link>
  <joint name="{segment}_limb_joint" type="fixed">
    <parent link="{segment}"/><child link="{segment}_limb"/><origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>""")

    if split:
        header = (f"""<!-- Physiotherobot (akdogan2011) with a {mass_kg:g} kg, {height_m:g} m patient's leg (thigh {lt:.3f} m,
     calf {lc:.3f} m), the limb in links thigh_limb and calf_limb. Generated by
     rehab_hw_sim.core.physiotherobot.physiotherobot_urdf(split=True). -->""")
        thigh = inertial(BRACE_THIGH_KG, lt / 2, BRACE_THIGH_KG * lt ** 2 / 12)
        calf = inertial(BRACE_CALF_KG, lc / 2, BRACE_CALF_KG * lc ** 2 / 12)
        thigh_limb = limb_link("thigh", limb.thigh_mass_kg, limb.thigh_com_m, limb.thigh_inertia)
        calf_limb = limb_link("calf", limb.calf_mass_kg, limb.calf_com_m, limb.calf_inertia)
    else:
        header = (f"""<!-- Physiotherobot (akdogan2011) with a {mass_kg:g} kg, {height_m:g} m patient's leg.
     Generated by rehab_hw_sim.core.physiotherobot.physiotherobot_urdf(); see its docstring
     for the joints' zeros and directions, the ranges, actuators and anthropometry. -->""")
        thigh = inertial(s.thigh_mass_kg, s.thigh_com_m, s.thigh_inertia)
        calf = inertial(s.calf_mass_kg, s.calf_com_m, s.calf_inertia)
        thigh_limb = calf_limb = ""

    return f"""<?xml version="1.0"?>
{header}
<robot name="physiotherobot">
  <link name="base_link"/>
  <link name="abduction_link">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="hip_abduction" type="revolute">
    <parent link="base_link"/><child link="abduction_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    {limit("hip_abduction")}
  </joint>
  <link name="thigh">{thigh}</link>
  <joint name="hip_flexion" type="revolute">
    <parent link="abduction_link"/><child link="thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 -1 0"/>
    {limit("hip_flexion")}
  </joint>{thigh_limb}
  <link name="calf">{calf}</link>
  <joint name="knee_flexion" type="revolute">
    <parent link="thigh"/><child link="calf"/>
    <origin xyz="{lt:.{d}f} 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    {limit("knee_flexion")}
  </joint>{calf_limb}
  <link name="thigh_sensor"/>
  <joint name="thigh_sensor_joint" type="fixed">
    <parent link="thigh"/><child link="thigh_sensor"/>
    <origin xyz="{THIGH_SENSOR_FRACTION * lt:.{d}f} 0 0" rpy="0 0 0"/>
  </joint>
  <link name="calf_sensor"/>
  <joint name="calf_sensor_joint" type="fixed">
    <parent link="calf"/><child link="calf_sensor"/>
    <origin xyz="{lc:.{d}f} 0 0" rpy="0 0 0"/>
  </joint>
</robot>
"""


if __name__ == "__main__":  # regenerate the shipped default: python -m rehab_hw_sim.core.physiotherobot
    from pathlib import Path

    out = Path(__file__).resolve().parents[2] / "urdf" / "physiotherobot.urdf"
    out.write_text(physiotherobot_urdf())
    print(f"wrote {out}")
