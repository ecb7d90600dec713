"""A URDF as a ROS engineer writes it, made complete enough to simulate.

Pure XML work (no Pinocchio, no rclpy): the joint table of a URDF, the
limits it lacks filled in (with a warning that names each joint), and its
``package://`` mesh URIs resolved to ``file://`` where the package can be
found.

What urdfdom (and so Pinocchio's parser) refuses or silently mis-reads:

- a revolute or prismatic joint without ``<limit>``: "The XML stream does not
  contain a valid URDF model" - a ``<limit>`` is added;
- ``lower == upper`` (both 0 when left out), ``effort`` or ``velocity`` 0 or
  missing: the robot could not move, or every command would saturate at
  0 N m - each is filled from :class:`LimitFill`. The effort fill needs the
  robot's gravity torques, so :func:`complete_limits` takes a callback that
  gives them (:mod:`rehab_contracts.robot_model` builds it from Pinocchio).

Mimic joints keep their own limits (they are not commanded); fixed joints
are left as they are (Pinocchio merges them into their parent body).
"""
from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

from rehab_contracts.params import setting

MOVING_TYPES = ("revolute", "continuous", "prismatic")
"""URDF joint types with one degree of freedom (what a serial robot's joints are)."""


@dataclass(frozen=True)
class UrdfJoint:
    """One ``<joint>`` of a URDF: what robot_state_publisher needs of it."""

    name: str
    type: str                      # revolute, continuous, prismatic, fixed, ... (as written)
    parent: str
    child: str
    mimic: str | None = None       # the joint it follows, if any
    multiplier: float = 1.0
    offset: float = 0.0


@dataclass
class LimitFill:
    """What a joint gets where its URDF gives no usable limit (each fill is warned about)."""

    position_rad: float = setting(math.pi, "revolute joint without limits (or lower == upper): +- this [rad]",
                                  1e-3, 100.0)
    position_m: float = setting(1.0, "prismatic joint without limits: +- this [m]", 1e-4, 100.0)
    velocity_rad_s: float = setting(3.0, "revolute or continuous joint without a velocity limit [rad/s]", 1e-3,
                                    1e3)
    velocity_m_s: float = setting(1.0, "prismatic joint without a velocity limit [m/s]", 1e-4, 1e3)
    effort_gravity_factor: float = setting(3.0, "joint without an effort limit: this many times the largest "
                                           "gravity torque (force) it holds over its range", 1.0, 1e3)
    effort_min: float = setting(1.0, "... and at least this [N m or N]", 1e-3, 1e6)


@dataclass
class Completion:
    """The completed URDF text and what was filled."""

    xml: str
    warnings: list[str] = field(default_factory=list)
    changed: bool = False


def parse(xml: str) -> ET.Element:
    """The ``<robot>`` element; ValueError naming the problem for text that is not a URDF."""
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as exc:
        raise ValueError(f"the robot description is not valid XML: {exc}") from exc
    if root.tag != "robot":
        raise ValueError(f"the robot description's root element is <{root.tag}>, not <robot>")
    return root


def joints(root: ET.Element) -> list[UrdfJoint]:
    """Every ``<joint>`` in document order."""
    out = []
    for j in root.findall("joint"):
        parent, child, mimic = j.find("parent"), j.find("child"), j.find("mimic")
        out.append(UrdfJoint(
            name=j.get("name", ""), type=j.get("type", ""),
            parent=parent.get("link", "") if parent is not None else "",
            child=child.get("link", "") if child is not None else "",
            mimic=mimic.get("joint") if mimic is not None else None,
            multiplier=float(mimic.get("multiplier", 1.0)) if mimic is not None else 1.0,
            offset=float(mimic.get("offset", 0.0)) if mimic is not None else 0.0))
    return out


def root_link(table: Iterable[UrdfJoint], root: ET.Element) -> str:
    """The link no joint has as its child (the robot's base)."""
    children = {j.child for j in table}
    links = [link.get("name", "") for link in root.findall("link")]
    roots = [name for name in links if name not in children]
    return roots[0] if roots else (links[0] if links else "")


def _float(el: ET.Element, name: str) -> float:
    try:
        return float(el.get(name, "0"))
    except ValueError:
        return 0.0


def _fmt(x: float) -> str:
    return repr(float(x))


def complete_limits(xml: str, fill: LimitFill | None = None,
                    gravity_extent: Callable[[str], dict[str, float]] | None = None) -> Completion:
    """Fill every missing or degenerate ``<limit>`` of the URDF's moving joints.

    `gravity_extent(xml)` gives, per joint name, the largest |gravity torque|
    [N m] (force [N]) over the joint range, computed on the XML with every
    other limit already filled; without it (or for a joint it does not name)
    an unknown effort gets ``fill.effort_min``.
    """
    fill = fill or LimitFill()
    root = parse(xml)
    warnings: list[str] = []
    needs_effort: list[ET.Element] = []
    for j in root.findall("joint"):
        kind = j.get("type", "")
        if kind not in MOVING_TYPES:
            continue
        name = j.get("name", "")
        prismatic = kind == "prismatic"
        limit = j.find("limit")
        if limit is None:
            limit = ET.SubElement(j, "limit")
            warnings.append(f"joint '{name}' has no <limit>: limits filled in")
        if kind != "continuous" and j.find("mimic") is None:
            lo, hi = _float(limit, "lower"), _float(limit, "upper")
            if not hi > lo:
                span = fill.position_m if prismatic else fill.position_rad
                limit.set("lower", _fmt(-span))
                limit.set("upper", _fmt(span))
                unit = "m" if prismatic else "rad"
                warnings.append(f"joint '{name}': position limits [{lo:g}, {hi:g}] replaced by +-{span:g} {unit}")
        elif kind != "continuous" and (limit.get("lower") is None or limit.get("upper") is None):
            limit.set("lower", limit.get("lower", "0"))  # a mimic joint: urdfdom needs them, nothing reads them
            limit.set("upper", limit.get("upper", "0"))
        if not _float(limit, "velocity") > 0:
            v = fill.velocity_m_s if prismatic else fill.velocity_rad_s
            limit.set("velocity", _fmt(v))
            if j.find("mimic") is None:
                warnings.append(f"joint '{name}': no velocity limit, {v:g} {'m/s' if prismatic else 'rad/s'} used")
        if not _float(limit, "effort") > 0:
            limit.set("effort", _fmt(fill.effort_min))
            if j.find("mimic") is None:
                needs_effort.append(j)
    if needs_effort:
        extent = gravity_extent(ET.tostring(root, encoding="unicode")) if gravity_extent else {}
        for j in needs_effort:
            name = j.get("name", "")
            prismatic = j.get("type") == "prismatic"
            g = float(extent.get(name, 0.0))
            effort = max(fill.effort_min, fill.effort_gravity_factor * g)
            limit = j.find("limit")
            assert limit is not None   # every joint without one got one above
            limit.set("effort", _fmt(effort))
            unit = "N" if prismatic else "N m"
            warnings.append(f"joint '{name}': no effort limit, {effort:.4g} {unit} used "
                            f"({fill.effort_gravity_factor:g} x its largest gravity load {g:.4g} {unit})")
    if not warnings:
        return Completion(xml, [], False)
    return Completion(ET.tostring(root, encoding="unicode"), warnings, True)


# ---------------------------------------------------------------------------- package:// URIs
def package_dirs(extra: Iterable[str | Path] = ()) -> list[Path]:
    """Where a ``package://NAME/...`` can live: `extra`, ROS_PACKAGE_PATH, every
    ament prefix's ``share``, and the ``share`` of the Python environment's
    prefixes (cmeel wheels such as example-robot-data install there)."""
    import sys

    dirs: list[Path] = [Path(e) for e in extra]
    for var in ("ROS_PACKAGE_PATH",):
        dirs += [Path(p) for p in os.environ.get(var, "").split(os.pathsep) if p]
    dirs += [Path(p) / "share" for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    for prefix in {sys.prefix, sys.exec_prefix}:
        for site in Path(prefix).glob("lib/python*/site-packages/cmeel.prefix/share"):
            dirs.append(site)
        dirs.append(Path(prefix) / "share")
    out, seen = [], set()
    for d in dirs:
        if d.is_dir() and d not in seen:
            seen.add(d)
            out.append(d)
    return out


def find_package(name: str, dirs: Iterable[Path]) -> Path | None:
    """The directory of package `name` under one of `dirs` (``dirs/name``), or None."""
    for d in dirs:
        cand = d / name
        if cand.is_dir():
            return cand
    return None


def resolve_package_uris(xml: str, extra_dirs: Iterable[str | Path] = ()) -> Completion:
    """Every ``package://NAME/rest`` filename (meshes) -> ``file:///abs/rest`` where
    NAME is found (:func:`package_dirs`); the ones that cannot be resolved are
    left and each package named once in the warnings."""
    if "package://" not in xml:
        return Completion(xml, [], False)
    root = parse(xml)
    dirs = package_dirs(extra_dirs)
    missing: dict[str, int] = {}
    changed = False
    for el in root.iter():
        uri = el.get("filename")
        if not uri or not uri.startswith("package://"):
            continue
        pkg, _, rest = uri[len("package://"):].partition("/")
        base = find_package(pkg, dirs)
        target = base / rest if base is not None else None
        if target is not None and target.exists():
            el.set("filename", target.resolve().as_uri())
            changed = True
        else:
            missing[pkg] = missing.get(pkg, 0) + 1
    warnings = [f"{n} mesh URI(s) of package '{pkg}' left as package:// (the package is not on "
                "ROS_PACKAGE_PATH, the ament index or the Python environment's share)"
                for pkg, n in sorted(missing.items())]
    if not changed:
        return Completion(xml, warnings, False)
    return Completion(ET.tostring(root, encoding="unicode"), warnings, True)
