"""The loopback CAN bus (TCP on 127.0.0.1): every frame reaches every other
bus on the port, not its sender; a bus whose hub is gone says so."""
from __future__ import annotations

import can
import pytest

from rehab_hw_canopen.bench import loopback_spec
from rehab_hw_canopen.bus import open_bus


def test_frames_reach_every_other_bus() -> None:
    spec = loopback_spec()
    hub, a, b = (open_bus(spec) for _ in range(3))
    try:
        frames = [can.Message(arbitration_id=0x181, data=bytes([1, 2, 3]), is_extended_id=False),
                  can.Message(arbitration_id=0x1ABCDEF, data=bytes(8), is_extended_id=True),
                  can.Message(arbitration_id=0x701, is_remote_frame=True, dlc=1, is_extended_id=False)]
        for f in frames:
            a.send(f)
        for bus in (hub, b):
            got = [bus.recv(10.0) for _ in frames]
            assert [(m.arbitration_id, m.is_extended_id, m.is_remote_frame, bytes(m.data)) for m in got] == [
                (f.arbitration_id, f.is_extended_id, f.is_remote_frame, bytes(f.data)) for f in frames]
        assert a.recv(0.2) is None                     # not echoed to the sender
    finally:
        for bus in (a, b, hub):
            bus.shutdown()


def test_a_bus_whose_hub_is_gone_says_so() -> None:
    spec = loopback_spec()
    hub, a = open_bus(spec), open_bus(spec)
    try:
        hub.shutdown()
        with pytest.raises(can.CanOperationError, match="hub on port .* is gone"):
            for _ in range(100):
                a.recv(10.0)
    finally:
        a.shutdown()
