"""Typestore with the ROS 2 Jazzy types plus the project's ``rehab_msgs``.

No rclpy import: this is used by the recorder, the bag reader and the tests.
The message definitions are read from the installed ``rehab_msgs`` share
directory when the ament index knows the package, else from the source tree
(``ros_ws/src/rehab_msgs/msg``).
"""
from __future__ import annotations

import functools
from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

__all__ = ["REHAB_MSGS_PACKAGE", "msgdef_for", "rehab_msg_dir", "rehab_typestore"]

REHAB_MSGS_PACKAGE = "rehab_msgs"


def _installed_msg_dir() -> Path | None:
    """The ``msg`` directory of the installed ``rehab_msgs`` package, if any."""
    try:
        from ament_index_python.packages import (  # noqa: PLC0415
            PackageNotFoundError,
            get_package_share_directory,
        )
    except ImportError:
        return None
    try:
        share = Path(get_package_share_directory(REHAB_MSGS_PACKAGE))
    except (PackageNotFoundError, LookupError, ValueError, OSError):
        return None
    msg_dir = share / "msg"
    return msg_dir if any(msg_dir.glob("*.msg")) else None


def _source_msg_dir() -> Path | None:
    """The source tree's ``rehab_msgs/msg``, searched upwards from this file."""
    for parent in Path(__file__).resolve().parents:
        for cand in (
            parent / REHAB_MSGS_PACKAGE / "msg",
            parent / "src" / REHAB_MSGS_PACKAGE / "msg",
            parent / "ros_ws" / "src" / REHAB_MSGS_PACKAGE / "msg",
        ):
            if cand.is_dir() and any(cand.glob("*.msg")):
                return cand
    return None


def rehab_msg_dir() -> Path:
    """Directory holding the ``rehab_msgs`` ``.msg`` files.

    Raises:
        FileNotFoundError: neither an installed nor a source copy was found.
    """
    found = _installed_msg_dir() or _source_msg_dir()
    if found is None:
        raise FileNotFoundError(
            f"cannot find the {REHAB_MSGS_PACKAGE} .msg files: the package is not "
            "in the ament index and ros_ws/src/rehab_msgs/msg is not above "
            f"{Path(__file__).resolve()}"
        )
    return found


@functools.lru_cache(maxsize=1)
def rehab_typestore() -> Typestore:
    """rosbags' ROS 2 Jazzy typestore with every ``rehab_msgs/msg/*`` registered.

    The result is cached: treat it as read-only (register further types in a
    store of your own).
    """
    store = get_typestore(Stores.ROS2_JAZZY)
    types: dict = {}
    for path in sorted(rehab_msg_dir().glob("*.msg")):
        name = f"{REHAB_MSGS_PACKAGE}/msg/{path.stem}"
        types.update(get_types_from_msg(path.read_text(encoding="utf-8"), name))
    store.register(types)
    return store


def msgdef_for(typestore: Typestore, msgtype: str) -> str:
    """Concatenated ros2msg definition of ``msgtype``, as stored in MCAP schemas.

    The main definition comes first, then one block per dependency, each
    introduced by a line of 80 ``=`` and ``MSG: pkg/Type``. This is the
    text rosbags' ``Writer.add_connection`` computes from a typestore, so a
    bag written by :class:`~rehab_bag.writer.SessionBagWriter`
    carries exactly this schema.
    """
    msgdef, _ = typestore.generate_msgdef(msgtype, ros_version=2)
    return msgdef
