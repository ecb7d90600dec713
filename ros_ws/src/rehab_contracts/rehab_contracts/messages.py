"""Message classes by type name."""
from __future__ import annotations


def message_class(msgtype: str):
    """'pkg/msg/Type' -> the Python message class (rosidl_runtime_py's
    get_message, which has no wheel here)."""
    import importlib

    parts = msgtype.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3:
        raise ValueError(f"not a message type name: {msgtype!r}")
    pkg, kind, name = parts
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
