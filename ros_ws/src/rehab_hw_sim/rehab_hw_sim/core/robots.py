"""Where a robot's URDF is, and the complete copy of it the graph is given.

``robot`` (the plant's parameter, ``rehab up --robot``) is one of

- a built-in robot name: ``urdf/<robot>.urdf`` of this package;
- a URDF file path;
- ``package://PKG/path/in/it.urdf``: a file of a ROS package or of a
  pinned Python package that installs a ``share/PKG`` (example-robot-data:
  ``package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf``).

:func:`resolve_robot_urdf` returns the file the plant reads and publishes on
``/robot_description``. Where the URDF lacks limits or names meshes by
``package://`` URI, that is a completed copy (limits filled, with a warning
naming each joint; meshes as ``file://`` where the package is found, a
warning naming the package where not) in a cache directory keyed by the
text's hash, so every node of the graph and the bag get the same complete
description.
"""
from __future__ import annotations

import hashlib
import logging
import os
import tempfile
from pathlib import Path

from rehab_contracts.urdf_description import (
    LimitFill,
    complete_limits,
    find_package,
    package_dirs,
    resolve_package_uris,
)

_LOG = logging.getLogger("rehab.robots")
CACHE_ENV = "REHAB_URDF_CACHE"
"""Directory for completed URDF copies (default ``<tmp>/rehab-urdf``)."""


def _builtin_dirs() -> list[Path]:
    dirs = []
    try:
        from ament_index_python.packages import get_package_share_directory

        dirs.append(Path(get_package_share_directory("rehab_hw_sim")) / "urdf")
    except Exception:  # noqa: BLE001 - not installed: use the source tree
        pass
    dirs.append(Path(__file__).resolve().parents[2] / "urdf")
    return dirs


def source_urdf(robot: str) -> Path:
    """The URDF file `robot` names, as written (ValueError if there is none)."""
    if robot.startswith("package://"):
        pkg, _, rest = robot[len("package://"):].partition("/")
        base = find_package(pkg, package_dirs())
        if base is None:
            raise ValueError(f"robot {robot}: package '{pkg}' not found (ROS_PACKAGE_PATH, the ament index, "
                             "the Python environment's share)")
        path = base / rest
        if not path.is_file():
            raise ValueError(f"robot {robot}: no file {path}")
        return path
    p = Path(robot)
    if p.suffix in (".urdf", ".xml") or os.sep in robot:
        if not p.is_file():
            raise ValueError(f"robot URDF file not found: {robot}")
        return p
    for d in _builtin_dirs():
        c = d / f"{robot}.urdf"
        if c.is_file():
            return c
    raise ValueError(f"unknown robot '{robot}': no {robot}.urdf in rehab_hw_sim/urdf (give a URDF path or "
                     "package://PKG/file.urdf)")


def complete_urdf(xml: str, fill: LimitFill | None = None, mesh_dirs: list[Path] | None = None) \
        -> tuple[str, list[str]]:
    """The URDF with its limits completed and its package:// URIs resolved, and
    the warnings saying what was changed or could not be."""
    from rehab_contracts.robot_model import _gravity_extent

    limits = complete_limits(xml, fill, gravity_extent=_gravity_extent)
    uris = resolve_package_uris(limits.xml, mesh_dirs or [])
    return uris.xml, limits.warnings + uris.warnings


def cache_dir() -> Path:
    return Path(os.environ.get(CACHE_ENV) or Path(tempfile.gettempdir()) / "rehab-urdf")


def write_completed(source: Path, xml: str) -> Path:
    """`xml` in the cache, named after `source` and the text's hash (written once)."""
    digest = hashlib.sha256(xml.encode()).hexdigest()[:16]
    d = cache_dir()
    d.mkdir(parents=True, exist_ok=True)
    out = d / f"{source.stem}-{digest}.urdf"
    if not out.is_file():
        tmp = out.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(xml, encoding="utf-8")
        tmp.replace(out)
    return out


def resolve_robot_urdf(robot: str) -> Path:
    """The URDF file of `robot` the graph is given: the source itself when it is
    complete, else its completed copy (module docstring); the warnings are logged."""
    src = source_urdf(robot)
    xml = src.read_text(encoding="utf-8")
    done, warnings = complete_urdf(xml, mesh_dirs=list(src.resolve().parents)[:6])  # the package holding it
    for w in warnings:
        _LOG.warning("%s: %s", src.name, w)
    return src if done == xml else write_completed(src, done)
