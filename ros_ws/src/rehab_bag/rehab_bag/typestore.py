"""Typestore with the ROS 2 Jazzy types plus the project's ``rehab_msgs``.

No rclpy import: this is used by the recorder, the bag reader and the tests.
The message definitions are read from the installed ``rehab_msgs`` share
directory when the ament index knows the package, else from the source tree
(``ros_ws/src/rehab_msgs/msg``).
"""
from __future__ import annotations

import functools
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from rosbags.interfaces import MessageDefinitionFormat, Nodetype
from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

__all__ = ["REHAB_MSGS_PACKAGE", "bag_typestore", "msgdef_for", "rehab_msg_dir", "rehab_typestore"]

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
    types: dict[str, Any] = {}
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


def _parse_definition(msgtype: str, fmt: MessageDefinitionFormat, text: str) -> dict[str, Any]:
    """The types one connection's definition (ros2msg or ros2idl, with its dependencies) defines."""
    if fmt == MessageDefinitionFormat.MSG:
        return dict(get_types_from_msg(text, msgtype))
    sep = "=" * 80 + "\n"
    types: dict[str, Any] = {}
    if text.startswith(f"{sep}IDL: "):
        for block in text.split(sep)[1:]:
            types.update(get_types_from_idl(block.split("\n", 1)[1]))
    else:
        types.update(get_types_from_idl(text))
    return types


def _unresolved(store: Typestore, msgtype: str) -> str | None:
    """The first type ``msgtype`` needs that ``store`` does not define (None: all defined)."""
    todo, seen = [msgtype], set()
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        if name not in store.fielddefs:
            return name
        fdefs: list[tuple[str, tuple[Any, Any]]] = store.fielddefs[name][1]
        for _, (kind, arg) in fdefs:
            if kind == Nodetype.NAME:
                todo.append(arg)
            elif kind in (Nodetype.ARRAY, Nodetype.SEQUENCE) and arg[0][0] == Nodetype.NAME:
                todo.append(arg[0][1])
    return None


def bag_typestore(connections: Iterable[Any], default: Typestore | None
                  ) -> tuple[Typestore, dict[str, str], dict[str, str]]:
    """The types to decode a bag's connections with, why the topics it cannot decode are not, and
    which topics are decoded with ``default``'s definition because the bag's does not parse.

    The bag's own definitions first (each connection's on its own: one that
    does not parse, e.g. a service event's ``*_Event`` schema, does not stop
    the others), then ``default``'s for every type the bag does not define
    (the project's: ROS 2 Jazzy's standard messages and ``rehab_msgs``).

    Returns:
        (typestore, {topic: why its messages cannot be decoded},
        {topic: why ``default``'s definition of its type is used}).
    """
    connections = list(connections)
    types: dict[str, Any] = {}
    bad_def: dict[str, str] = {}
    for conn in connections:
        if conn.msgdef.format == MessageDefinitionFormat.NONE or conn.msgtype in types or conn.msgtype in bad_def:
            continue
        try:
            types.update(_parse_definition(conn.msgtype, conn.msgdef.format, conn.msgdef.data))
        except Exception as exc:  # noqa: BLE001 - rosbags' parsers raise many kinds for text they do not take
            if "\n---" in conn.msgdef.data:
                why = "a service's request --- response text, not a message definition"
            else:
                why = (str(exc).strip().splitlines() or [type(exc).__name__])[0][:120]
            bad_def[conn.msgtype] = f"its definition in the bag does not parse ({why})"
    merged = {k: v for k, v in (default.fielddefs.items() if default is not None else ()) if k not in types}
    merged.update(types)
    store = get_typestore(Stores.EMPTY)
    store.register(merged)
    undecodable: dict[str, str] = {}
    substituted: dict[str, str] = {}
    for conn in connections:
        fmt = getattr(conn.ext, "serialization_format", "cdr")
        if fmt != "cdr":
            undecodable[conn.topic] = f"serialization format {fmt!r}, not CDR"
            continue
        missing = _unresolved(store, conn.msgtype)
        if missing is None:
            if conn.msgtype in bad_def:
                substituted[conn.topic] = f"{bad_def[conn.msgtype]}; read with the project's definition of {conn.msgtype}"
            continue
        if conn.msgtype in bad_def and missing == conn.msgtype:
            undecodable[conn.topic] = f"type {conn.msgtype}: {bad_def[conn.msgtype]}"
        elif missing == conn.msgtype:
            undecodable[conn.topic] = (f"type {conn.msgtype} is defined neither in the bag nor among the "
                                       "ROS 2 Jazzy and rehab_msgs types the project knows")
        else:
            undecodable[conn.topic] = f"type {conn.msgtype} needs {missing}, defined neither in the bag nor here"
    return store, undecodable, substituted
