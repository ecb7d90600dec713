"""pan2013's robot: the Barrett WAM's joint 3 with the subject's arm on its
support, reduced to that one joint (``urdf/pan2013_wam_j3.urdf``).

Why reduced: pan2013 runs a horizontal shoulder flexion/extension "respecting
to the third joint of the WAM" and reports only that joint; the other joints
hold the posture. We take the WAM upright (J1 = J2 = 0, so J3's axis is
vertical) with the elbow J4 locked at 90° (the forearm horizontal): turning
J3 swings forearm, end effector and the subject's arm in a horizontal plane,
gravity does not load J3, and the only dynamics J3 sees are the inertias of
everything it carries plus friction. A 4-DOF model with J1, J2, J4 servoed
still would add three stiff loops that change nothing the paper measures
and cost the 10-minute reproduction time; so J1, J2 and J4 are fixed joints
at that posture and Pinocchio merges what they carry into J3's body.

What J3 carries (world frame = WAM frame 2 at J1 = J2 = 0, z up, J3 about z;
q3 = 0 points the forearm along +x; positive q3 = horizontal flexion):

- WAM link 3 (upper arm) and link 4 (elbow + 4-DOF blank forearm) with
  Barrett's published inertial parameters (WAM Inertial Specifications
  AC-02, as in libbarrett's wam4 configuration) in their DH frames
  (Barrett DH: link 3 a = 0.045, d = 0.55, α = −π/2; link 4 a = −0.045,
  α = π/2; tool plate d = 0.35 beyond frame 4);
- the reflected rotor inertia of J3's drive: motors M2 and M3 (0.00011831
  kg m² each at the rotor) through the J2/J3 differential's 16.8155 ratio:
  2 × 0.00011831 × 16.8155² = 0.0669 kg m², a disc on the axis (URDF has no
  armature field; for one joint the effect is the same);
- at the tool plate (frame ``handle``, 0.395 m from the axis): the force
  sensor and the arm support, 0.8 kg together (not given: assumed);
- the subject's arm resting on the support, shoulder on J3's axis, upper arm
  and forearm horizontal, elbow flexed so the wrist is at the support:
  segments of a 75 kg, 1.75 m adult male (the paper's volunteer is "a
  healthy adult male", no figures) from Winter's anthropometric table
  (Biomechanics and Motor Control of Human Movement, Table 4.1): upper arm
  0.028 M, length 0.186 H, COM 0.436 from proximal, radius of gyration 0.322
  L; forearm 0.016 M, 0.146 H, 0.430, 0.303; hand 0.006 M, 0.108 H, 0.506,
  0.297 (continuing the forearm's line).

The joint: range ±2.74 rad (WAM J3 ±157°), 50 N m (the continuous 1.49 N m of
two motors through 16.8155), 3 rad/s. The plant's friction (viscous_friction
in the pan2013 node set) is the drive's, reflected the same way
(7.549e-5 N m/rpm per motor: 0.41 N m s/rad), plus the relaxed shoulder's
passive damping (0.5 N m s/rad, assumed). The encoder: 655360 counts per
revolution of J3 (libbarrett), 9.59e-6 rad.
"""
from __future__ import annotations

import math

import numpy as np

SUBJECT_MASS_KG = 75.0
SUBJECT_HEIGHT_M = 1.75
# Winter Table 4.1: mass fraction, length / H, COM from proximal / L, radius of gyration / L
WINTER = {"upper_arm": (0.028, 0.186, 0.436, 0.322), "forearm": (0.016, 0.146, 0.430, 0.303),
          "hand": (0.006, 0.108, 0.506, 0.297)}
# Barrett WAM, inertial specifications AC-02 (4-DOF): mass, COM and inertia about the COM in the link's DH frame
LINK3 = (1.80228141, (-0.03825858, 0.20750770, 0.00003309),
         (0.13671601, -0.01680434, 0.00000510, 0.00588354, -0.00000530, 0.13951371))
LINK4 = (1.06513649, (0.01095471, -0.00002567, 0.14053900),
         (0.03952350, 0.00000189, 0.00003117, 0.04008214, 0.00000131, 0.00210299))
ROTOR_INERTIA = 2 * 0.00011831 * 16.8155 ** 2
SUPPORT_MASS_KG = 0.8
TOOL_D = 0.35


def _rot(rpy):
    r, p, y = rpy
    rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    return rz @ ry @ rx


# fixed transforms (xyz, rpy) of the URDF's chain
FRAME3 = ((0.045, 0.0, 0.55), (-math.pi / 2, 0.0, 0.0))          # Transz(d) Transx(a) Rotx(-pi/2)
FRAME4 = ((0.0, -0.045, 0.0), (math.pi / 2, 0.0, math.pi / 2))    # Rotz(q4=pi/2) Transx(-a) Rotx(pi/2)


def _pose(xyz, rpy):
    T = np.eye(4)
    T[:3, :3] = _rot(rpy)
    T[:3, 3] = xyz
    return T


def handle_pose() -> np.ndarray:
    """The tool plate (force sensor) in the J3 frame at q3 = 0."""
    return _pose(*FRAME3) @ _pose(*FRAME4) @ _pose((0.0, 0.0, TOOL_D), (0.0, 0.0, 0.0))


def subject_arm(mass_kg: float = SUBJECT_MASS_KG, height_m: float = SUBJECT_HEIGHT_M):
    """(mass, COM (3,), inertia about the COM (3, 3)) of the subject's arm in the
    J3 frame at q3 = 0, and the segments' [(name, mass, COM, inertia)]."""
    wrist = handle_pose()[:3, 3]
    d = float(np.hypot(wrist[0], wrist[1]))
    lu = WINTER["upper_arm"][1] * height_m
    lf = WINTER["forearm"][1] * height_m
    if not abs(lu - lf) <= d <= lu + lf:
        raise ValueError("the subject's arm cannot reach the support")
    xe = (lu * lu - lf * lf + d * d) / (2 * d)
    ye = -math.sqrt(max(lu * lu - xe * xe, 0.0))   # elbow to the lateral (-y) side
    z = wrist[2]
    shoulder, elbow, wr = np.array([0.0, 0.0, z]), np.array([xe, ye, z]), np.array([d, 0.0, z])
    u_f = (wr - elbow) / np.linalg.norm(wr - elbow)
    hand_end = wr + WINTER["hand"][1] * height_m * u_f
    segments = []
    for name, (a, b) in (("upper_arm", (shoulder, elbow)), ("forearm", (elbow, wr)), ("hand", (wr, hand_end))):
        frac, _, com, gyr = WINTER[name]
        m = frac * mass_kg
        length = float(np.linalg.norm(b - a))
        u = (b - a) / length
        c = a + com * (b - a)
        k = gyr * length
        inertia = m * k * k * (np.eye(3) - np.outer(u, u)) + 1e-6 * np.outer(u, u)
        segments.append((name, m, c, inertia))
    mass = sum(s[1] for s in segments)
    com = sum(s[1] * s[2] for s in segments) / mass
    inertia = np.zeros((3, 3))
    for _, m, c, i in segments:
        r = c - com
        inertia += i + m * (np.dot(r, r) * np.eye(3) - np.outer(r, r))
    return mass, com, inertia, segments


def j3_inertia() -> float:
    """Inertia about J3's axis of everything J3 carries [kg m²] (the URDF's M(q))."""
    total = ROTOR_INERTIA
    T3 = _pose(*FRAME3)
    T4 = T3 @ _pose(*FRAME4)
    for T, (m, c, i6) in ((T3, LINK3), (T4, LINK4)):
        ixx, ixy, ixz, iyy, iyz, izz = i6
        inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        R = T[:3, :3]
        p = R @ np.asarray(c) + T[:3, 3]
        total += (R @ inertia @ R.T)[2, 2] + m * (p[0] ** 2 + p[1] ** 2)
    h = handle_pose()[:3, 3] + handle_pose()[:3, :3] @ np.array([0.0, 0.0, 0.02])
    total += SUPPORT_MASS_KG * (h[0] ** 2 + h[1] ** 2) + SUPPORT_MASS_KG * 0.04 ** 2 / 2
    m, com, inertia, _ = subject_arm()
    total += inertia[2, 2] + m * (com[0] ** 2 + com[1] ** 2)
    return float(total)


def _f(x: float) -> str:
    return f"{x:.8g}"


def urdf() -> str:
    """The URDF text of ``urdf/pan2013_wam_j3.urdf`` (tests check the file equals it)."""
    m_arm, c_arm, i_arm, segs = subject_arm()
    seg_text = "; ".join(f"{n} {m:.3f} kg at ({c[0]:.3f}, {c[1]:.3f})" for n, m, c, _ in segs)

    def inertia_xml(i6):
        ixx, ixy, ixz, iyy, iyz, izz = i6
        return (f'<inertia ixx="{_f(ixx)}" ixy="{_f(ixy)}" ixz="{_f(ixz)}" iyy="{_f(iyy)}" iyz="{_f(iyz)}" '
                f'izz="{_f(izz)}"/>')

    def origin(xyz, rpy):
        return (f'<origin xyz="{" ".join(_f(v) for v in xyz)}" rpy="{" ".join(_f(v) for v in rpy)}"/>')

    support_i = SUPPORT_MASS_KG * 0.04 ** 2 / 2
    arm6 = (i_arm[0, 0], i_arm[0, 1], i_arm[0, 2], i_arm[1, 1], i_arm[1, 2], i_arm[2, 2])
    return f"""<?xml version="1.0"?>
<!--
  pan2013: Barrett WAM joint 3 (horizontal shoulder flexion/extension) with the
  subject's arm on its support, reduced to that one joint. GENERATED by
  rehab_hw_sim/core/pan2013_arm.py (its docstring has the sources and the
  reasons); do not edit by hand.

  World = WAM frame 2 with J1 = J2 = 0 (upright), z up, gravity -z: J3 turns
  about the vertical, so gravity does not load it. q = 0: forearm along +x;
  q > 0 = horizontal flexion. J4 locked at 90 deg (forearm horizontal).
  Inertia about the axis of everything J3 carries: {j3_inertia():.4f} kg m^2
  (rotor {ROTOR_INERTIA:.4f}, link 3, link 4, sensor + support {SUPPORT_MASS_KG} kg at 0.395 m,
  subject's arm {m_arm:.2f} kg: {seg_text}).
-->
<robot name="pan2013_wam_j3">
  <link name="base_link"/>

  <joint name="wam_j3" type="revolute">
    <parent link="base_link"/>
    <child link="wam_j3_drive"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.74" upper="2.74" effort="50" velocity="3.0"/>
  </joint>

  <!-- reflected rotor inertia of M2 + M3 through the 16.8155 differential -->
  <link name="wam_j3_drive">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-06" ixy="0" ixz="0" iyy="1e-06" iyz="0" izz="{_f(ROTOR_INERTIA)}"/>
    </inertial>
  </link>

  <joint name="wam_frame3" type="fixed">
    <parent link="wam_j3_drive"/>
    <child link="wam_link3"/>
    {origin(*FRAME3)}
  </joint>

  <!-- WAM link 3 (upper arm), Barrett AC-02, in DH frame 3 -->
  <link name="wam_link3">
    <inertial>
      {origin(LINK3[1], (0.0, 0.0, 0.0))}
      <mass value="{_f(LINK3[0])}"/>
      {inertia_xml(LINK3[2])}
    </inertial>
  </link>

  <!-- elbow J4 locked at pi/2 -->
  <joint name="wam_j4_locked" type="fixed">
    <parent link="wam_link3"/>
    <child link="wam_link4"/>
    {origin(*FRAME4)}
  </joint>

  <!-- WAM link 4 (elbow + 4-DOF blank forearm), Barrett AC-02, in DH frame 4 -->
  <link name="wam_link4">
    <inertial>
      {origin(LINK4[1], (0.0, 0.0, 0.0))}
      <mass value="{_f(LINK4[0])}"/>
      {inertia_xml(LINK4[2])}
    </inertial>
  </link>

  <joint name="wam_toolplate" type="fixed">
    <parent link="wam_link4"/>
    <child link="handle"/>
    <origin xyz="0 0 {_f(TOOL_D)}" rpy="0 0 0"/>
  </joint>

  <!-- force sensor + arm support at the tool plate (frame "handle": the force sensor) -->
  <link name="handle">
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <mass value="{_f(SUPPORT_MASS_KG)}"/>
      <inertia ixx="{_f(support_i)}" ixy="0" ixz="0" iyy="{_f(support_i)}" iyz="0" izz="{_f(support_i)}"/>
    </inertial>
  </link>

  <joint name="subject_arm_on_support" type="fixed">
    <parent link="wam_j3_drive"/>
    <child link="subject_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <!-- the subject's arm (Winter's table, 75 kg 1.75 m), shoulder on the J3 axis -->
  <link name="subject_arm">
    <inertial>
      {origin(tuple(c_arm), (0.0, 0.0, 0.0))}
      <mass value="{_f(m_arm)}"/>
      {inertia_xml(arm6)}
    </inertial>
  </link>
</robot>
"""


if __name__ == "__main__":  # regenerate the URDF: python -m rehab_hw_sim.core.pan2013_arm > urdf/pan2013_wam_j3.urdf
    print(urdf(), end="")
