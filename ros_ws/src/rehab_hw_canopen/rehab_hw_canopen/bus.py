"""Opening a python-can bus from the ``--can`` spec.

    virtual[:channel]        python-can's in-process virtual bus (default channel "rehab")
    loopback[:port]          between processes of this host, TCP on 127.0.0.1
                             (rehab_hw_canopen.loopback_bus; no kernel CAN module needed)
    socketcan:can0           a real bus (Linux SocketCAN), or any python-can
                             "interface:channel" (pcan:PCAN_USBBUS1, kvaser:0, ...)
"""
from __future__ import annotations

import can

DEFAULT_VIRTUAL_CHANNEL = "rehab"
#: a canopen Network's notifier receive timeout: how long closing the bus may wait for its thread [s]
NOTIFIER_CYCLE_S = 0.1


def parse_spec(spec: str) -> tuple[str, str | None]:
    """'interface[:channel]' -> (interface, channel or None)."""
    spec = spec.strip()
    if not spec:
        raise ValueError("the CAN bus spec is empty (e.g. 'virtual', 'loopback', 'socketcan:can0')")
    interface, _, channel = spec.partition(":")
    return interface, (channel or None)


def open_bus(spec: str, bitrate: int = 1_000_000) -> can.BusABC:
    """A python-can bus for `spec` (ValueError with the spec named when it cannot be opened)."""
    interface, channel = parse_spec(spec)
    try:
        if interface == "virtual":
            return can.Bus(interface="virtual", channel=channel or DEFAULT_VIRTUAL_CHANNEL,
                           receive_own_messages=False)
        if interface == "loopback":
            from rehab_hw_canopen.loopback_bus import DEFAULT_PORT, LoopbackBus

            return LoopbackBus(channel or DEFAULT_PORT)
        return can.Bus(interface=interface, channel=channel, bitrate=bitrate)
    except (can.CanError, OSError, ValueError, ImportError, NotImplementedError) as exc:
        raise ValueError(f"cannot open CAN bus {spec!r}: {exc}") from exc
