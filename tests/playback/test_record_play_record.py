"""Record → play → record again: the real recorder node re-records what
``rehab play`` publishes from the sample bag (recorded by the stack), and the
two bags hold the same messages in the same order on each topic, their
timestamps shifted by one constant per topic. Separate processes in their own
DDS domain; the player waits for the recorder on every topic (readiness on
the topics, not a sleep); both are always stopped."""
from __future__ import annotations

import subprocess
import sys

from rosbags.highlevel import AnyReader

from rehab_bag.typestore import rehab_typestore
from rehab_bag.writer import has_leading_stamp, stamp_ns_from_cdr

from .helpers import ROOT, domain, env_for, executable, stop


def _messages(bag) -> dict[str, list[tuple[int, bytes]]]:
    out: dict[str, list[tuple[int, bytes]]] = {}
    with AnyReader([bag], default_typestore=rehab_typestore()) as r:
        types = {c.topic: c.msgtype for c in r.connections}
        for conn, log, raw in r.messages():
            out.setdefault(conn.topic, []).append((log, bytes(raw)))
    return out, types


def test_record_play_record_gives_the_same_messages(sample, tmp_path):
    env = env_for(domain(20))
    again = tmp_path / "again"
    rec = subprocess.Popen([str(executable("recorder")), "--ros-args", "-p", f"bag_path:={again}"], env=env,
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        play = subprocess.run([sys.executable, "-m", "rehab_tools.cli", "play", str(sample), "--wait-subscribers", "1"],
                              capture_output=True, text=True, timeout=90, env=env, cwd=ROOT)
        assert play.returncode == 0, play.stdout + play.stderr
    finally:
        stop(rec)
    log = rec.stdout.read()
    assert rec.returncode == 0, log
    first, types = _messages(sample)
    second, _ = _messages(again)
    played = {t for t, items in first.items() if items}
    assert {t for t, items in second.items() if items} == played
    store = rehab_typestore()
    for topic in sorted(played):
        a, b = first[topic], second[topic]
        assert [raw for _, raw in a] == [raw for _, raw in b], topic  # same messages, same order
        if has_leading_stamp(types[topic], store):
            # The recorder logs a message at its header stamp; a stamp of 0 (plant step 0) counts as
            # none and gets the latest stamp seen, which depends on which topic arrived first: those
            # are left out of the shift.
            shifts = {lb - la for (la, raw), (lb, _) in zip(a, b, strict=False) if stamp_ns_from_cdr(raw)}
            assert len(shifts) == 1, (topic, sorted(shifts)[:5])  # one constant per topic
