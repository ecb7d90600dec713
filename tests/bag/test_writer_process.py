"""The bag's writer process, both senders: a thread of its own, and the
loop's own `pump()` between periods, which never waits — not even on a
writer that has stopped reading (SIGSTOP) — and loses nothing."""
from __future__ import annotations

import os
import select
import signal
import threading
import time

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from rehab_bag.recorder_node import _qos_yaml
from rehab_bag.typestore import rehab_typestore
from rehab_bag.writer_process import PUMP_MIN, BagWriterProcess
from rehab_contracts.qos import LOOP_QOS

STORE = rehab_typestore()
T = STORE.types
TOPIC, MSGTYPE = "/joint_states", "sensor_msgs/msg/JointState"
QOS = _qos_yaml(LOOP_QOS)                    # what the recorder hands over for a loop topic


def state_cdr(i: int, joints: int = 2) -> bytes:
    header = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=i // 1000, nanosec=i % 1000 * 10**6),
                                      frame_id="base_link")
    msg = T[MSGTYPE](header=header, name=[f"j{k}" for k in range(joints)], position=np.full(joints, i / 1000.0),
                     velocity=np.zeros(joints), effort=np.zeros(joints))
    return bytes(STORE.serialize_cdr(msg, MSGTYPE))


def positions(bag) -> list[float]:
    with AnyReader([bag], default_typestore=STORE) as r:
        return [r.deserialize(raw, c.msgtype).position[0] for c, _, raw in r.messages()]


@pytest.mark.parametrize("threaded", [True, False])
def test_every_message_reaches_the_bag(tmp_path, threaded):
    w = BagWriterProcess(tmp_path / "bag", 0.1, threaded=threaded)
    w.add_topic(TOPIC, MSGTYPE, QOS, latched=False, stamped=True)
    for i in range(3000):
        w.write(TOPIC, state_cdr(i))
        if not threaded and i % 10 == 9:
            w.pump()
    w.close()
    assert w.counts[TOPIC] == 3000 and w.lost == 0
    assert positions(tmp_path / "bag") == [i / 1000.0 for i in range(3000)]


def test_the_loops_pump_never_waits_on_a_stopped_writer(tmp_path):
    """The child stopped (SIGSTOP) while more than its pipe holds is handed
    over: no pump waits (the rest is kept in the queue); resumed, the pumps
    drain it and the bag has every message in order."""
    w = BagWriterProcess(tmp_path / "bag", 0.1, threaded=False)
    w.add_topic(TOPIC, MSGTYPE, QOS, latched=False, stamped=True)
    big = 64                                  # joints: ~1.6 kB a message
    n = 4 * 65536 // len(state_cdr(0, big))   # four times the pipe's default buffer
    assert not os.get_blocking(w.fd)
    os.kill(w.proc.pid, signal.SIGSTOP)
    rescued = threading.Event()               # a pump that blocked would hang the test: resume it after 60 s

    def rescue() -> None:
        rescued.set()
        os.kill(w.proc.pid, signal.SIGCONT)

    timer = threading.Timer(60.0, rescue)
    timer.start()
    try:
        longest = 0.0
        for i in range(n):
            w.write(TOPIC, state_cdr(i, big))
            t0 = time.perf_counter()
            w.pump()
            longest = max(longest, time.perf_counter() - t0)
        print(f"\n{n} messages handed to a stopped writer; longest pump {longest * 1e3:.2f} ms")
        assert not rescued.is_set(), "a pump waited for the stopped writer"
        assert w.pending > 0                  # the pipe is full: the rest waits in the queue, not in a write
    finally:
        timer.cancel()
        os.kill(w.proc.pid, signal.SIGCONT)
    end = time.monotonic() + 60
    while w.pending and time.monotonic() < end:
        w.drain()
        select.select([], [w.fd], [], 0.1)      # until the resumed writer has read some: the pipe takes more
    assert w.pending == 0
    w.close()
    assert w.counts[TOPIC] == n and w.lost == 0
    assert positions(tmp_path / "bag") == [i / 1000.0 for i in range(n)]


def test_a_pump_waits_for_a_batch_and_drain_sends_the_rest(tmp_path):
    w = BagWriterProcess(tmp_path / "bag", 0.1, threaded=False)
    w.add_topic(TOPIC, MSGTYPE, QOS, latched=False, stamped=True)
    for i in range(PUMP_MIN - 2):
        w.write(TOPIC, state_cdr(i))
    assert w.pump() == 0 and w.pending == PUMP_MIN - 1        # the ADD and the messages: one batch later
    w.write(TOPIC, state_cdr(PUMP_MIN - 2))
    assert w.pump() == PUMP_MIN - 1 and w.pending == 0
    w.write(TOPIC, state_cdr(PUMP_MIN - 1))
    assert w.pump() == 0 and w.drain() == 1 and w.pending == 0
    w.close()
    assert w.counts[TOPIC] == PUMP_MIN
    assert positions(tmp_path / "bag") == [i / 1000.0 for i in range(PUMP_MIN)]
