"""Write a session bag with SessionBagWriter, read it back three ways, analyse it."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer

from rehab_analysis.bag_analysis import AnalysisError, analyze_bag, format_summary
from rehab_bag.reader import load_session
from rehab_bag.typestore import msgdef_for, rehab_msg_dir, rehab_typestore
from rehab_bag.writer import SessionBagWriter, has_leading_stamp, stamp_ns_from_cdr

TS = rehab_typestore()
N = 1000  # samples at 1 kHz
T0_NS = 5_000_000_000  # session starts at a stamp of 5 s
DT_NS = 1_000_000
NAMES = ["hip", "knee"]
QOS = """- history: keep_last
  depth: 10
  reliability: reliable
  durability: volatile
  deadline: {sec: 9223372036, nsec: 854775807}
  lifespan: {sec: 9223372036, nsec: 854775807}
  liveliness: automatic
  liveliness_lease_duration: {sec: 9223372036, nsec: 854775807}
  avoid_ros_namespace_conventions: false"""

k = np.arange(N)
# Dyadic values: q = qd + e is exact in float64, so q - qd == e exactly.
QD = np.column_stack([k / 1024.0, -k / 2048.0])
E_HIP = (k % 8) / 1024.0
E_KNEE = np.where(k == 300, 0.25, -1.0 / 512.0)
E = np.column_stack([E_HIP, E_KNEE])
Q = QD + E
TAU_HIP = np.where(k >= 600, 5.0, 2.0)
TAU_KNEE = -0.01 * k
TAU = np.column_stack([TAU_HIP, TAU_KNEE])
# What the plant applies: the command saturated at the hip's 4 N m limit. It reports the torque of
# step i (the command answering state i) in the effort of state i + 1.
APPLIED = np.clip(TAU, [-4.0, -50.0], [4.0, 50.0])
EFFORT = np.vstack([np.zeros((1, 2)), APPLIED[:-1]])

Time = TS.types["builtin_interfaces/msg/Time"]
Header = TS.types["std_msgs/msg/Header"]
JointState = TS.types["sensor_msgs/msg/JointState"]
Reference = TS.types["rehab_msgs/msg/Reference"]
EffortCommand = TS.types["rehab_msgs/msg/EffortCommand"]
Clock = TS.types["rosgraph_msgs/msg/Clock"]
DiagnosticArray = TS.types["diagnostic_msgs/msg/DiagnosticArray"]
DiagnosticStatus = TS.types["diagnostic_msgs/msg/DiagnosticStatus"]


def _header(ns: int, frame: str = "") -> object:
    return Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id=frame)


def _state(i: int, effort: bool = True) -> object:
    ns = T0_NS + i * DT_NS
    return JointState(
        header=_header(ns, "base"),
        name=list(NAMES),
        position=Q[i].copy(),
        velocity=np.array([0.5, -0.25]),
        effort=EFFORT[i].copy() if effort else np.zeros(0),
    )


def _reference(i: int) -> object:
    ns = T0_NS + i * DT_NS
    # names in the other order than /joint_states
    return Reference(
        header=_header(ns),
        step=i,
        name=["knee", "hip"],
        position=QD[i, ::-1].copy(),
        velocity=np.array([-1 / 2.048, 1 / 1.024]),
        acceleration=np.zeros(2),
        method=Reference.METHOD_LSPB if i < 500 else Reference.METHOD_LINEAR,
        plan_id="plan-1",
        repetition=0,
    )


def _command(i: int) -> object:
    ns = T0_NS + i * DT_NS
    return EffortCommand(
        header=_header(ns), step=i, name=list(NAMES), effort=TAU[i].copy(), law="pid",
        commander="controller", claim=1,
    )


def _diag(ns: int, level: int, name: str, message: str) -> object:
    return DiagnosticArray(
        header=_header(ns),
        status=[
            DiagnosticStatus(level=level, name=name, message=message, hardware_id="sim", values=[])
        ],
    )


def write_session(path: Path, *, reference: bool = True, command: bool = True, effort: bool = True) -> dict:
    """The hand-built session; returns what was written per topic."""
    written: dict[str, list[tuple[int, bytes]]] = {}

    def raw(bag: SessionBagWriter, topic: str, msg: object, msgtype: str, delay_ns: int = 0):
        cdr = bytes(TS.serialize_cdr(msg, msgtype))
        log = stamp_ns_from_cdr(cdr) + delay_ns
        bag.write_raw(topic, log, cdr)
        written.setdefault(topic, []).append((log, cdr))

    with SessionBagWriter(path) as bag:
        bag.add_topic("/clock", "rosgraph_msgs/msg/Clock")
        bag.add_topic("/joint_states", "sensor_msgs/msg/JointState", QOS)
        if reference:
            bag.add_topic("/rehab/reference", "rehab_msgs/msg/Reference")
        if command:
            bag.add_topic("/rehab/command", "rehab_msgs/msg/EffortCommand")
        bag.add_topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray")
        for i in range(N):
            ns = T0_NS + i * DT_NS
            raw(bag, "/clock", Clock(clock=Time(sec=ns // 10**9, nanosec=ns % 10**9)),
                "rosgraph_msgs/msg/Clock")
            if reference:
                if i % 2:
                    raw(bag, "/rehab/reference", _reference(i), "rehab_msgs/msg/Reference")
                else:
                    bag.write("/rehab/reference", ns, _reference(i))
                    written.setdefault("/rehab/reference", []).append(
                        (ns, bytes(TS.serialize_cdr(_reference(i), "rehab_msgs/msg/Reference")))
                    )
            if i % 3:
                raw(bag, "/joint_states", _state(i, effort), "sensor_msgs/msg/JointState")
            else:
                bag.write("/joint_states", ns, _state(i, effort))
                written.setdefault("/joint_states", []).append(
                    (ns, bytes(TS.serialize_cdr(_state(i, effort), "sensor_msgs/msg/JointState")))
                )
            if command:
                raw(bag, "/rehab/command", _command(i), "rehab_msgs/msg/EffortCommand", 300_000)
        raw(bag, "/diagnostics", _diag(T0_NS, 0, "plant", "ok"),
            "diagnostic_msgs/msg/DiagnosticArray")
        raw(bag, "/diagnostics", _diag(T0_NS + 400 * DT_NS, 2, "plant", "torque saturated"),
            "diagnostic_msgs/msg/DiagnosticArray")
        counts = bag.counts
    assert bag.closed
    bag.close()  # idempotent
    return {"written": written, "counts": counts}


@pytest.fixture(scope="module")
def session_bag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    path = tmp_path_factory.mktemp("bags") / "session"
    info = write_session(path)
    return path, info


# ---------------------------------------------------------------------------
def test_typestore_has_every_rehab_msg() -> None:
    names = {p.stem for p in rehab_msg_dir().glob("*.msg")}
    assert {"EffortCommand", "Reference", "SafetyStatus", "InteractionState"} <= names
    for name in names:
        assert f"rehab_msgs/msg/{name}" in TS.fielddefs
    assert rehab_typestore() is TS  # cached


def test_type_hashes_match_rosidl() -> None:
    """Our parsed definitions hash like rosidl's generated type descriptions."""
    share = Path(rehab_msg_dir())
    jsons = sorted(share.glob("*.json"))
    # rosidl installs one type description per message: they must be there
    assert len(jsons) == len(list(share.glob("*.msg"))), f"type descriptions missing in {share}"
    for path in jsons:
        desc = json.loads(path.read_text())
        want = desc["type_hashes"][0]
        assert TS.hash_rihs01(want["type_name"]) == want["hash_string"], path.name


def test_msgdef_for() -> None:
    text = msgdef_for(TS, "rehab_msgs/msg/EffortCommand")
    main, *deps = text.split("=" * 80 + "\n")
    assert main.splitlines()[0] == "std_msgs/Header header"
    assert "float64[] effort" in main
    assert [d.splitlines()[0] for d in deps] == [
        "MSG: std_msgs/Header",
        "MSG: builtin_interfaces/Time",
    ]


def test_metadata_counts_match_file(session_bag: tuple[Path, dict]) -> None:
    path, info = session_bag
    meta = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9
    assert meta["storage_identifier"] == "mcap"
    meta_counts = {
        t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]
    }
    expected = {"/clock": N, "/joint_states": N, "/rehab/reference": N,
                "/rehab/command": N, "/diagnostics": 2}
    assert meta_counts == expected == info["counts"]
    assert meta["message_count"] == sum(expected.values())
    assert meta["starting_time"]["nanoseconds_since_epoch"] == T0_NS
    assert meta["duration"]["nanoseconds"] == (N - 1) * DT_NS + 300_000
    qos = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
           for t in meta["topics_with_message_count"]}
    assert qos["/joint_states"][0]["depth"] == 10
    assert qos["/joint_states"][0]["reliability"] == "reliable"

    mcap_files = [path / f for f in meta["relative_file_paths"]]
    assert [f.suffix for f in mcap_files] == [".mcap"]
    with mcap_files[0].open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        by_topic = {c.topic: summary.statistics.channel_message_counts.get(cid, 0)
                    for cid, c in summary.channels.items()}
        assert by_topic == expected
        seen: dict[str, int] = {}
        for _, channel, _ in reader.iter_messages():
            seen[channel.topic] = seen.get(channel.topic, 0) + 1
        assert seen == expected


def test_schemas_are_ros2msg(session_bag: tuple[Path, dict]) -> None:
    path, _ = session_bag
    with (path / "session.mcap").open("rb") as f:
        summary = make_reader(f).get_summary()
    assert len(summary.schemas) == 5
    for schema in summary.schemas.values():
        assert schema.encoding == "ros2msg"
        assert schema.data.decode() == msgdef_for(TS, schema.name)
    for channel in summary.channels.values():
        assert channel.message_encoding == "cdr"
        assert "offered_qos_profiles" in channel.metadata


def test_payloads_anyreader(session_bag: tuple[Path, dict]) -> None:
    path, info = session_bag
    got: dict[str, list[tuple[int, bytes]]] = {}
    with AnyReader([path]) as reader:  # only the bag's own definitions
        for conn, log, raw in reader.messages():
            got.setdefault(conn.topic, []).append((log, bytes(raw)))
        conn = next(c for c in reader.connections if c.topic == "/rehab/reference")
        first = reader.deserialize(got["/rehab/reference"][1][1], conn.msgtype)
    for topic, items in info["written"].items():
        assert sorted(got[topic]) == sorted(items), topic
    assert first.name == ["knee", "hip"]
    np.testing.assert_array_equal(first.position, QD[1, ::-1])
    assert first.step == 1 and first.plan_id == "plan-1"


def test_payloads_mcap_reader(session_bag: tuple[Path, dict]) -> None:
    path, info = session_bag
    states = []
    commands = []
    with (path / "session.mcap").open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages(
            topics=["/joint_states", "/rehab/command"]
        ):
            assert message.log_time == message.publish_time
            if channel.topic == "/joint_states":
                assert message.log_time == decoded.header.stamp.sec * 10**9 + decoded.header.stamp.nanosec
                states.append(decoded)
            else:
                commands.append((message.log_time, decoded))
    assert len(states) == N and len(commands) == N
    np.testing.assert_array_equal([s.position for s in states], Q)
    assert states[0].name == NAMES and states[0].header.frame_id == "base"
    np.testing.assert_array_equal([c.effort for _, c in commands], TAU)
    assert [c.step for _, c in commands] == list(range(N))
    assert commands[0][0] == T0_NS + 300_000
    raw_cmds = [cdr for _, cdr in info["written"]["/rehab/command"]]
    with (path / "session.mcap").open("rb") as f:
        data = [m.data for _, c, m in make_reader(f).iter_messages(topics=["/rehab/command"])]
    assert data == raw_cmds


def test_load_session_matches_names(session_bag: tuple[Path, dict]) -> None:
    path, _ = session_bag
    s = load_session(path)
    assert s.joint_names == NAMES
    np.testing.assert_array_equal(s.state_ns, T0_NS + k * DT_NS)
    np.testing.assert_array_equal(s.state_t, (T0_NS + k * DT_NS) * 1e-9)
    np.testing.assert_array_equal(s.q, Q)
    np.testing.assert_array_equal(s.qd, QD)  # reordered by name
    np.testing.assert_array_equal(s.qd_dot[0], [1 / 1.024, -1 / 2.048])
    np.testing.assert_array_equal(s.tau, TAU)
    np.testing.assert_array_equal(s.effort_applied, EFFORT)
    np.testing.assert_array_equal(s.ref_step, k)
    assert s.method[0] == 0 and s.method[-1] == 1
    assert s.topics["/clock"] == N and s.topics["/diagnostics"] == 2
    assert [d[1:] for d in s.diagnostics] == [(0, "plant", "ok"), (2, "plant", "torque saturated")]
    assert s.diagnostics[1][0] == pytest.approx(5.4)


def test_analyze_known_indices(session_bag: tuple[Path, dict]) -> None:
    path, _ = session_bag
    res = analyze_bag(path, after_s=0.5)
    assert res["bag"] == str(path)
    assert res["samples"] == N
    assert res["duration_s"] == pytest.approx(0.999, abs=1e-12)
    assert res["joints"] == NAMES
    assert res["after_s"] == 0.5
    assert res["faults"] == 1
    assert res["torque_source"] == "/joint_states effort (applied)"
    assert res["torque_samples"] == {"hip": N - 1, "knee": N - 1}  # the last command was never applied
    assert res["topics"]["/joint_states"] == N
    hip, knee = res["per_joint"]["hip"], res["per_joint"]["knee"]
    # hip: e = (k % 8) / 1024
    assert hip["mae_rad"] == 7 / 1024
    assert hip["sae_rad"] == (N // 8) * 28 / 1024
    assert hip["rms_rad"] == pytest.approx(np.sqrt(140 / 8) / 1024, rel=1e-14)
    assert hip["mae_after_rad"] == 7 / 1024
    # knee: -1/512 except 0.25 at k = 300 (before t = 0.5 s)
    assert knee["mae_rad"] == 0.25
    assert knee["sae_rad"] == pytest.approx((N - 1) / 512 + 0.25, rel=1e-14)
    assert knee["rms_rad"] == pytest.approx(np.sqrt(((N - 1) / 512**2 + 0.0625) / N), rel=1e-14)
    assert knee["mae_after_rad"] == 1 / 512
    # hip torque: 2 N m stepping at k = 600 to the 5 N m command, applied as the 4 N m limit
    assert hip["mat_nm"] == 4.0
    assert hip["mart_nm_s"] == pytest.approx(2000.0, rel=1e-9)
    assert hip["mart_0p1s_nm_s"] == pytest.approx(20.0, rel=1e-12)
    assert res["torques"]["hip"]["command"]["peak_nm"] == 5.0  # what was asked is still reported
    # knee torque: ramp -10 N m/s; its last command (-9.99 N m) was never applied
    assert knee["mat_nm"] == pytest.approx(9.98, rel=1e-14)
    assert knee["mart_nm_s"] == pytest.approx(10.0, rel=1e-9)
    assert knee["mart_0p1s_nm_s"] == pytest.approx(10.0, rel=1e-9)
    table = format_summary(res)
    assert table.count("\n") == 4 and "hip" in table and "knee" in table
    # zhang2011's default window: no samples after 9 s in a 1 s session
    assert analyze_bag(path)["per_joint"]["hip"]["mae_after_rad"] is None


def test_analyze_without_command_uses_the_applied_effort(tmp_path: Path) -> None:
    path = tmp_path / "nocmd"
    write_session(path, command=False)
    res = analyze_bag(path, after_s=0.5)
    assert res["torque_source"] == "/joint_states effort (applied)"
    assert res["per_joint"]["hip"]["mat_nm"] == 4.0
    assert res["per_joint"]["hip"]["mae_rad"] == 7 / 1024


def test_states_without_effort_fall_back_to_the_command_and_say_so(tmp_path: Path) -> None:
    path = tmp_path / "noeffort"
    write_session(path, effort=False)
    res = analyze_bag(path, after_s=0.5)
    assert res["torque_source"] == "/rehab/command (no effort in /joint_states)"
    assert res["per_joint"]["hip"]["mat_nm"] == 5.0 and res["torque_samples"]["hip"] == N
    assert any("carry no effort" in n and "not what the plant applied" in n for n in res["notes"])
    assert "torque from /rehab/command (no effort in /joint_states)" in format_summary(res)
    neither = tmp_path / "neither"
    write_session(neither, effort=False, command=False)
    res = analyze_bag(neither, after_s=0.5)
    assert res["torque_source"] == "none (no effort in /joint_states, no /rehab/command)"
    assert res["per_joint"]["hip"]["mat_nm"] is None and res["per_joint"]["hip"]["mae_rad"] == 7 / 1024


def test_sqlite_bag_reads_too(tmp_path: Path) -> None:
    path = tmp_path / "sqlite"
    with Writer(path, version=9, storage_plugin=StoragePlugin.SQLITE3) as w:
        cs = w.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=TS)
        cr = w.add_connection("/rehab/reference", "rehab_msgs/msg/Reference", typestore=TS)
        for i in range(N):
            ns = T0_NS + i * DT_NS
            w.write(cs, ns, TS.serialize_cdr(_state(i), "sensor_msgs/msg/JointState"))
            w.write(cr, ns, TS.serialize_cdr(_reference(i), "rehab_msgs/msg/Reference"))
    s = load_session(path)
    np.testing.assert_array_equal(s.q - s.qd, E)
    assert analyze_bag(path, after_s=0.5)["per_joint"]["knee"]["mae_rad"] == 0.25


def test_mixed_layouts_decode_like_rosbags(tmp_path: Path) -> None:
    """Messages with other names order, other frame ids or empty arrays."""
    path = tmp_path / "mixed"
    with SessionBagWriter(path) as bag:
        bag.add_topic("/joint_states", "sensor_msgs/msg/JointState")
        for i in range(40):
            msg = _state(i)
            if i % 4 == 1:
                msg.name = ["knee", "hip"]
                msg.position = msg.position[::-1].copy()
            if i % 5 == 2:
                msg.header.frame_id = "other_frame"
            if i % 7 == 3:
                msg.effort = np.zeros(0)
            # written out of stamp order
            bag.write("/joint_states", T0_NS + (40 - i) * DT_NS, msg)
    s = load_session(path)
    np.testing.assert_array_equal(s.q, Q[:40])
    assert np.isnan(s.effort_applied[3]).all() and not np.isnan(s.effort_applied[4]).any()


# ---------------------------------------------------------------------------
def test_stamp_ns_from_cdr() -> None:
    ns = 1_712_345_678_901_234_567
    sec, nsec = divmod(ns, 10**9)
    hdr = Header(stamp=Time(sec=sec, nanosec=nsec), frame_id="f")
    cases = {
        "sensor_msgs/msg/JointState": JointState(header=hdr, name=[], position=np.zeros(0),
                                                 velocity=np.zeros(0), effort=np.zeros(0)),
        "geometry_msgs/msg/WrenchStamped": TS.types["geometry_msgs/msg/WrenchStamped"](
            header=hdr,
            wrench=TS.types["geometry_msgs/msg/Wrench"](
                force=TS.types["geometry_msgs/msg/Vector3"](x=1.0, y=2.0, z=3.0),
                torque=TS.types["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
            ),
        ),
        "rosgraph_msgs/msg/Clock": Clock(clock=Time(sec=sec, nanosec=nsec)),
        "diagnostic_msgs/msg/DiagnosticArray": DiagnosticArray(header=hdr, status=[]),
        "rehab_msgs/msg/EffortCommand": EffortCommand(header=hdr, step=3, name=["a"],
                                                      effort=np.ones(1), law="x", commander="c", claim=1),
    }
    for msgtype, msg in cases.items():
        assert has_leading_stamp(msgtype), msgtype
        for little in (True, False):
            cdr = bytes(TS.serialize_cdr(msg, msgtype, little_endian=little))
            assert cdr[1] == int(little)
            assert stamp_ns_from_cdr(cdr) == ns, (msgtype, little)
    assert stamp_ns_from_cdr(memoryview(bytes(TS.serialize_cdr(cases["rosgraph_msgs/msg/Clock"],
                                                                "rosgraph_msgs/msg/Clock")))) == ns
    for name in TS.fielddefs:
        if name.startswith("rehab_msgs/msg/"):
            assert has_leading_stamp(name) == (name != "rehab_msgs/msg/PatientProfile"), name
    assert not has_leading_stamp("std_msgs/msg/String")
    assert stamp_ns_from_cdr(b"\x00\x01\x00\x00\x01") is None  # too short
    assert stamp_ns_from_cdr(b"\x00\x03\x00\x00" + bytes(8)) is None  # PL_CDR_LE


def test_writer_refuses_overwrite_and_unknown(tmp_path: Path) -> None:
    path = tmp_path / "bag"
    with SessionBagWriter(path) as bag:
        bag.add_topic("/joint_states", "sensor_msgs/msg/JointState")
        with pytest.raises(ValueError, match="already added"):
            bag.add_topic("/joint_states", "sensor_msgs/msg/JointState")
        with pytest.raises(ValueError, match="unknown message type"):
            bag.add_topic("/x", "nope_msgs/msg/Nope")
        with pytest.raises(KeyError, match="add_topic first"):
            bag.write_raw("/y", 0, b"\x00\x01\x00\x00")
    with pytest.raises(RuntimeError, match="closed"):
        bag.write_raw("/joint_states", 0, b"\x00\x01\x00\x00")
    with pytest.raises(FileExistsError, match="refusing to overwrite"):
        SessionBagWriter(path)


def test_not_a_bag(tmp_path: Path) -> None:
    plain = tmp_path / "plain"
    plain.mkdir()
    (plain / "notes.txt").write_text("hello")
    with pytest.raises(AnalysisError, match="not a rosbag2 bag"):
        analyze_bag(plain)
    with pytest.raises(AnalysisError, match="does not exist"):
        analyze_bag(tmp_path / "missing")


def test_empty_bag(tmp_path: Path) -> None:
    path = tmp_path / "empty"
    with SessionBagWriter(path) as bag:
        bag.add_topic("/joint_states", "sensor_msgs/msg/JointState")
        bag.add_topic("/rehab/reference", "rehab_msgs/msg/Reference")
    with pytest.raises(AnalysisError, match="is empty"):
        analyze_bag(path)
    bare = tmp_path / "bare"
    SessionBagWriter(bare).close()
    with pytest.raises(AnalysisError, match="is empty"):
        analyze_bag(bare)


def test_bag_without_reference(tmp_path: Path) -> None:
    path = tmp_path / "noref"
    write_session(path, reference=False)
    with pytest.raises(AnalysisError, match="no /rehab/reference topic"):
        analyze_bag(path)


def test_session_types_take_the_column_path() -> None:
    """The vectorised decoding applies to the session's message types."""
    from rehab_bag.cdr_columns import make_layout

    for msgtype, msg in (
        ("sensor_msgs/msg/JointState", _state(7)),
        ("rehab_msgs/msg/Reference", _reference(7)),
        ("rehab_msgs/msg/EffortCommand", _command(7)),
    ):
        for little in (True, False):
            layout, _ = make_layout(TS, msgtype, bytes(TS.serialize_cdr(msg, msgtype, little_endian=little)))
            assert layout is not None, (msgtype, little)
