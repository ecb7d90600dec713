"""A bag whose writer died: what is on disk, how it is read, how it is repaired.

The MCAP file of an open SessionBagWriter is copied as it stands: that copy
is exactly what a SIGKILL at that moment leaves (the chunks the writer has
handed to the OS are in the file, the one it is filling is not). The copy
is then read by the raw scan, refused or reported by the commands, and
repaired by ``rehab bag recover``; rosbags and the mcap reader must read
the repaired bag, and its counts must match metadata.yaml.
"""
from __future__ import annotations

import json
import random
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer
from rosbags.highlevel import AnyReader

from rehab_bag.mcap_scan import has_footer, scan_mcap
from rehab_bag.reader import BagReadError, BagStream, load_session, reading_unclosed_bags
from rehab_bag.recover import RecoverError, recover_bag
from rehab_bag.typestore import msgdef_for, rehab_typestore
from rehab_bag.writer import SessionBagWriter
from rehab_tools import cli

TS = rehab_typestore()
T = TS.types
MS = 1_000_000
T0 = 7 * 10**9 + 3
NAMES = ["hip", "knee"]


def _state(i: int) -> bytes:
    ns = T0 + i * MS
    h = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
                                 frame_id="")
    msg = T["sensor_msgs/msg/JointState"](header=h, name=NAMES, position=np.array([i / 1024, -i / 2048]),
                                           velocity=np.array([0.5, -0.25]), effort=np.array([1.0, float(i)]))
    return bytes(TS.serialize_cdr(msg, "sensor_msgs/msg/JointState"))


def _diag(i: int) -> bytes:
    ns = T0 + i * MS
    h = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
                                 frame_id="")
    st = T["diagnostic_msgs/msg/DiagnosticStatus"](level=1, name="plant", message=f"m{i}", hardware_id="",
                                                   values=[])
    return bytes(TS.serialize_cdr(T["diagnostic_msgs/msg/DiagnosticArray"](header=h, status=[st]),
                                  "diagnostic_msgs/msg/DiagnosticArray"))


class FrozenClock:
    """A wall clock that only moves when told (the wall-time bound out of the way)."""

    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def write_and_kill(path: Path, n: int, clock=None) -> tuple[Path, list[tuple[str, int, bytes]]]:
    """Write ``n`` states at 1 kHz (and a diagnostic every 100 ms), then leave a copy of the file
    as a SIGKILL would; returns (killed bag directory, what was written in order)."""
    written: list[tuple[str, int, bytes]] = []
    w = SessionBagWriter(path / "live", clock=clock or FrozenClock())
    w.add_topic("/joint_states", "sensor_msgs/msg/JointState")
    w.add_topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray")
    w.add_topic("/robot_description", "std_msgs/msg/String")  # never written
    for i in range(n):
        items = [("/joint_states", _state(i))] + ([("/diagnostics", _diag(i))] if i % 100 == 50 else [])
        for topic, cdr in items:
            w.write_raw(topic, T0 + i * MS, cdr)
            written.append((topic, T0 + i * MS, cdr))
    killed = path / "killed"
    killed.mkdir()
    shutil.copyfile(w.file, killed / "killed.mcap")
    w.close()
    return killed, written


@pytest.fixture
def killed(tmp_path):
    return write_and_kill(tmp_path, 2345)


def _read_all(bag: Path, **kw) -> list[tuple[str, int, bytes]]:
    with BagStream(bag, **kw) as b:
        return list(b.messages())


def test_a_killed_writer_loses_only_the_chunk_it_was_filling(killed):
    bag, written = killed
    scan = scan_mcap(bag / "killed.mcap")
    assert not has_footer(bag / "killed.mcap") and not scan.complete
    got = _read_all(bag, read_unclosed=True)
    # what is there is what was written first, byte for byte, nothing missing in between
    assert got == written[: len(got)]
    lost_s = (written[-1][1] - got[-1][1]) * 1e-9
    assert lost_s < 0.1  # at most one chunk of 0.1 s of log time
    assert len(got) >= len([w for w in written if w[1] <= written[-1][1] - 100 * MS])
    # the topics are there, also the one without a message
    with BagStream(bag, read_unclosed=True) as b:
        assert {t: i.count for t, i in b.topics.items()} == {
            "/joint_states": sum(t == "/joint_states" for t, _, _ in got),
            "/diagnostics": sum(t == "/diagnostics" for t, _, _ in got), "/robot_description": 0}
        assert b.storage == "mcap" and b.unclosed is not None
        assert b.unclosed.messages == len(got) == b.message_count


def test_the_wall_clock_bounds_a_chunk_when_messages_stop(tmp_path):
    clock = FrozenClock()
    w = SessionBagWriter(tmp_path / "b", clock=clock)
    w.add_topic("/joint_states", "sensor_msgs/msg/JointState")
    for i in range(5):  # 4 ms of log time: no chunk is due
        w.write_raw("/joint_states", T0 + i * MS, _state(i))
    assert not w.flush_if_due() and scan_mcap(w.file).message_count == 0
    clock.t = 0.1  # the recorder's timer, 0.1 s later
    assert w.flush_if_due() and scan_mcap(w.file).message_count == 5
    assert not w.flush_if_due()  # nothing open
    w.close()


def test_cut_anywhere_the_scan_reads_a_prefix_and_never_raises(killed, tmp_path):
    bag, written = killed
    data = (bag / "killed.mcap").read_bytes()
    rng = random.Random(11)
    cuts = sorted({rng.randrange(8, len(data)) for _ in range(40)} | {8, 9, len(data) - 1})
    previous = 0
    for cut in cuts:
        f = tmp_path / f"cut{cut}.mcap"
        f.write_bytes(data[:cut])
        got = _read_all(f, read_unclosed=True)
        assert got == written[: len(got)], cut
        assert len(got) >= previous  # more bytes never mean fewer messages
        previous = len(got)
        assert scan_mcap(f).valid_end <= cut


def test_a_damaged_chunk_ends_the_scan_there(killed, tmp_path):
    bag, written = killed
    data = bytearray((bag / "killed.mcap").read_bytes())
    first, second = scan_mcap(bag / "killed.mcap").segments[:2]
    data[second.offset + 200] ^= 0xFF  # a flipped byte inside the second chunk's messages
    f = tmp_path / "damaged.mcap"
    f.write_bytes(bytes(data))
    scan = scan_mcap(f)
    assert "damaged record" in scan.stopped and scan.valid_end == second.offset
    assert _read_all(f, read_unclosed=True) == written[: sum(first.counts.values())]


def test_refused_by_default_read_inside_reading_unclosed_bags(killed):
    bag, written = killed
    for opener in (BagStream, load_session):
        with pytest.raises(BagReadError, match=r"bag not closed \(recorder killed\?\).*no metadata.yaml.*"
                                               r"rehab bag recover"):
            opener(bag)
    with reading_unclosed_bags() as seen:
        n = len(_read_all(bag))
        s = load_session(bag)  # the same bag again: reported once
    assert len(seen) == 1 and seen[0].messages == n and seen[0].path == bag
    assert s.state_ns.size == sum(t == "/joint_states" for t, _, _ in written[:n])
    assert seen[0].notice() == (f"bag not closed (recorder killed?): recovered {n} messages, "
                                f"{seen[0].duration_s:.3f} s; run `rehab bag recover {bag}` to repair it")
    with pytest.raises(BagReadError):  # outside the block: refused again
        BagStream(bag)


def test_a_complete_mcap_without_metadata_is_not_unclosed(tmp_path):
    bag, written = write_and_kill(tmp_path, 500)
    live = tmp_path / "live"
    (live / "metadata.yaml").unlink()  # a complete MCAP file that came without its metadata.yaml
    with reading_unclosed_bags() as seen:
        got = _read_all(live)
    assert seen == [] and got == written
    with BagStream(live) as b:  # read without being asked to
        assert b.unclosed is None and b.message_count == len(written)
    rec = recover_bag(live)
    assert rec.action == "metadata" and rec.messages == len(written)
    meta = yaml.safe_load((live / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["message_count"] == len(written)
    assert recover_bag(live).action == "closed"


def _check_readable(bag: Path, expected: list[tuple[str, int, bytes]]) -> dict:
    """rosbags and the mcap reader read ``bag`` and find ``expected``; counts match metadata.yaml."""
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    want: dict[str, int] = {}
    for topic, _, _ in expected:
        want[topic] = want.get(topic, 0) + 1
    assert {t: c for t, c in counts.items() if c} == want
    assert meta["message_count"] == len(expected)
    assert meta["starting_time"]["nanoseconds_since_epoch"] == expected[0][1]
    assert meta["duration"]["nanoseconds"] == expected[-1][1] - expected[0][1]
    with AnyReader([bag]) as reader:  # the bag's own definitions only
        got = [(c.topic, log, bytes(raw)) for c, log, raw in reader.messages()]
        assert {c.topic: c.msgcount for c in reader.connections} == counts
    assert sorted(got, key=lambda m: m[1]) == sorted(expected, key=lambda m: m[1])
    (file,) = [bag / f for f in meta["relative_file_paths"]]
    with file.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        in_file = {c.topic: summary.statistics.channel_message_counts.get(cid, 0)
                   for cid, c in summary.channels.items()}
        assert in_file == counts
        assert [(c.topic, m.log_time, m.data) for _, c, m in reader.iter_messages(log_time_order=False)] == expected
        for schema in summary.schemas.values():
            assert schema.encoding == "ros2msg" and schema.data.decode() == msgdef_for(TS, schema.name)
    return counts


def test_recover_rebuilds_summary_footer_and_metadata(killed):
    bag, written = killed
    n = len(_read_all(bag, read_unclosed=True))
    rec = recover_bag(bag)
    assert rec.action == "rebuilt" and rec.messages == n and rec.orphans == 0
    assert rec.counts == {t: c for t, c in _check_readable(bag, written[:n]).items() if c}
    assert has_footer(bag / "killed.mcap") and not list(bag.glob(".*recovering"))
    with BagStream(bag) as b:  # closed now: read without being asked to
        assert b.unclosed is None and b.topics["/robot_description"].count == 0
    assert recover_bag(bag).action == "closed"


def test_a_bag_cut_in_its_summary_keeps_every_message(tmp_path):
    """metadata.yaml there, the MCAP's end lost (disk full while closing): every message is in the data."""
    _, written = write_and_kill(tmp_path, 800)
    bag = tmp_path / "live"
    (f,) = bag.glob("*.mcap")
    f.write_bytes(f.read_bytes()[:-40])
    with pytest.raises(BagReadError, match="has no footer .*truncated.*rehab bag recover"):
        BagStream(bag)
    assert _read_all(bag, read_unclosed=True) == written
    rec = recover_bag(bag)
    assert rec.data_complete and rec.messages == len(written) and "only the summary was missing" in rec.describe()
    _check_readable(bag, written)


def test_recover_keeps_the_original_when_asked(killed):
    bag, _ = killed
    before = (bag / "killed.mcap").read_bytes()
    rec = recover_bag(bag, keep=True)
    assert rec.kept == bag / "killed.mcap.unclosed" and rec.kept.read_bytes() == before
    with BagStream(bag) as b:  # the kept file does not count as a second MCAP file
        assert b.message_count == rec.messages


def test_recover_copies_a_bare_file_and_unchunked_messages(tmp_path):
    """An .mcap file of another writer, messages outside chunks, cut short."""
    path = tmp_path / "other.mcap"
    with path.open("wb") as f:
        w = Writer(f, use_chunking=False, compression=CompressionType.NONE)
        w.start("ros2", "other")
        sid = w.register_schema("sensor_msgs/msg/JointState", "ros2msg",
                                msgdef_for(TS, "sensor_msgs/msg/JointState").encode())
        cid = w.register_channel("/joint_states", "cdr", sid, {"offered_qos_profiles": ""})
        for i in range(300):
            w.add_message(cid, T0 + i * MS, _state(i), T0 + i * MS + 5, sequence=i)
        w.finish()
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    got = _read_all(path, read_unclosed=True)
    assert 0 < len(got) < 300 and [raw for _, _, raw in got] == [_state(i) for i in range(len(got))]
    rec = recover_bag(path)
    assert rec.messages == len(got) and has_footer(path)
    assert not (tmp_path / "metadata.yaml").exists()
    with path.open("rb") as f:
        msgs = [m for _, _, m in make_reader(f).iter_messages()]
    # publish times and sequence numbers are the file's own
    assert [(m.sequence, m.publish_time - m.log_time) for m in msgs] == [(i, 5) for i in range(len(got))]


def test_recover_refuses_what_it_cannot_repair(tmp_path):
    live = SessionBagWriter(tmp_path / "live")  # a running recorder holds its lock
    live.add_topic("/joint_states", "sensor_msgs/msg/JointState")
    live.write_raw("/joint_states", T0, _state(0))
    with pytest.raises(RecoverError, match="being written by a running recorder"):
        recover_bag(tmp_path / "live")
    live.close()
    (tmp_path / "notes.txt").write_text("no bag")
    (tmp_path / "empty.mcap").write_bytes(b"\x89MCAP0\r\n")
    for path, words in ((tmp_path / "nothing", "does not exist"), (tmp_path / "notes.txt", "only MCAP"),
                        (tmp_path / "empty.mcap", "nothing to recover")):
        with pytest.raises(RecoverError, match=words):
            recover_bag(path)


def test_rehab_analyze_reports_an_unclosed_bag_then_reads_it_repaired(killed, capfd):
    bag, written = killed
    n = len(_read_all(bag, read_unclosed=True))
    states = sum(t == "/joint_states" for t, _, _ in written[:n])
    assert cli.main(["analyze", str(bag), "--json"]) == 0
    out, err = capfd.readouterr()
    notice = err.splitlines()[0]
    assert notice.startswith(f"rehab analyze: bag not closed (recorder killed?): recovered {n} messages, ")
    assert notice.endswith(f"run `rehab bag recover {bag}` to repair it") and err.count("\n") == 1
    before = json.loads(out)
    assert before["state_samples"] == states and before["notes"][0] == notice.removeprefix("rehab analyze: ")
    assert cli.main(["analyze", str(bag)]) == 0  # the table, the notice on stderr only
    out, err = capfd.readouterr()
    assert f"{states} samples" in out and "not closed" not in out and "not closed" in err
    for command in (["report", str(bag), "--out", str(bag.parent / "r")], ["compare", str(bag)], ["play", str(bag)]):
        assert cli.main(command) == 2  # the other commands refuse it, saying what to do
        assert "rehab bag recover" in capfd.readouterr().err

    assert cli.main(["bag", "recover", str(bag)]) == 0
    assert f"recovered {n} messages" in capfd.readouterr().out
    assert cli.main(["analyze", str(bag), "--json"]) == 0
    out, err = capfd.readouterr()
    after = json.loads(out)
    assert err == "" and after["notes"] == before["notes"][1:]
    assert after["per_joint"] == before["per_joint"] and after["duration_s"] == before["duration_s"]


def test_rehab_bag_info_and_its_errors(killed, capfd):
    bag, _ = killed
    assert cli.main(["bag", "info", str(bag), "--json"]) == 0
    info = json.loads(capfd.readouterr().out)
    assert info["state"].startswith("bag not closed") and info["topics"]["/robot_description"]["count"] == 0
    assert cli.main(["bag", "recover", str(bag / "nothing")]) == 2
    assert capfd.readouterr().err.startswith("rehab bag recover: ")
    assert cli.main(["bag", "info", str(bag / "nothing")]) == 2
    assert "does not exist" in capfd.readouterr().err
