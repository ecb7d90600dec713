"""A bag missing topics, a truncated MCAP (recorder killed), an empty bag and a
file that is not a bag: every command gets a clear one-line message and a
non-zero exit, never a traceback — except ``rehab analyze`` on a bag that was
not closed (MCAP without footer), which says so in one line and analyses what
it can read (tests/bag/test_recover.py)."""
from __future__ import annotations

import os
import shutil

import pytest

from rehab_bag.writer import SessionBagWriter
from rehab_tools import cli

from .helpers import env_for, executable, rehab, write_known_session

COMMANDS = (["analyze"], ["report", "--out", "{tmp}/report"], ["compare"], ["play"])
#: bags not closed: refused with the command that repairs them; analyze reads them
UNCLOSED = ("truncated mcap", "recorder killed")


@pytest.fixture(scope="module")
def broken(tmp_path_factory, sample):
    """name -> (path, words the message must contain)."""
    base = tmp_path_factory.mktemp("broken")
    cases = {}
    # a bag without /joint_states
    no_states = base / "no_joint_states"
    write_known_session(no_states, topics={"/rehab/command", "/rehab/reference"})
    cases["missing topics"] = (no_states, ["has no /joint_states topic", "its topics"])
    # the sample with its MCAP cut in half: metadata.yaml is there, the footer is not
    cut = base / "truncated"
    shutil.copytree(sample, cut)
    (mcap,) = cut.glob("*.mcap")
    os.truncate(mcap, mcap.stat().st_size // 2)
    cases["truncated mcap"] = (cut, ["truncated", "recorder"])
    # the recorder killed: an MCAP file without footer and no metadata.yaml
    killed = base / "killed"
    killed.mkdir()
    (killed / "killed.mcap").write_bytes(mcap.read_bytes()[:50_000])
    cases["recorder killed"] = (killed, ["no metadata.yaml", "not closed"])
    # an empty bag: topics, no messages
    empty = base / "empty"
    with SessionBagWriter(empty) as bag:
        bag.add_topic("/joint_states", "sensor_msgs/msg/JointState")
    cases["empty bag"] = (empty, ["is empty"])
    # files that are not bags
    text = base / "notes.txt"
    text.write_text("not a bag\n")
    cases["text file"] = (text, ["not a rosbag2 bag"])
    fake = base / "fake.mcap"
    fake.write_bytes(b"\x00" * 4096)
    cases["fake mcap"] = (fake, ["not a readable rosbag2 bag", "not an MCAP file"])
    plain = base / "plain_dir"
    plain.mkdir()
    cases["plain directory"] = (plain, ["no metadata.yaml"])
    cases["missing path"] = (base / "nothing_here", ["does not exist"])
    return cases


@pytest.mark.parametrize("command", COMMANDS, ids=lambda c: c[0])
def test_every_command_refuses_every_broken_bag(broken, command, tmp_path, capfd):
    for name, (path, words) in broken.items():
        if command[0] == "play" and name == "missing topics":
            continue  # any bag plays; its own case below
        argv = [a.format(tmp=tmp_path) for a in command]
        code = cli.main([argv[0], str(path), *argv[1:]])
        out, err = capfd.readouterr()
        if name in UNCLOSED:
            assert f"`rehab bag recover {path}` to repair it" in err, (command[0], name, err)
            if command[0] == "analyze":
                assert err.startswith("rehab analyze: bag not closed (recorder killed?): recovered ")
                assert "Traceback" not in err
                continue
        assert code != 0, (command[0], name, out, err)
        # (after any progress lines of a batch: `rehab compare` shows its bags' progress on stderr)
        lines = [ln for ln in err.splitlines() if not ln.startswith(f"[{command[0]}] ")]
        assert lines and lines[0].startswith(f"rehab {command[0]}:"), (command[0], name, code, out, err)
        assert "Traceback" not in err
        for w in words:
            assert w in err, (command[0], name, w, err)


def test_play_refuses_topics_the_bag_lacks_and_a_start_past_its_end(sample, capfd):
    assert cli.main(["play", str(sample), "--topics", "/joint_states", "/rehab/no_such_topic"]) == 2
    err = capfd.readouterr().err
    assert "rehab play: topic(s) /rehab/no_such_topic not in the bag; its topics:" in err
    assert cli.main(["play", str(sample), "--start", "1000"]) == 2
    assert "past the end of the bag" in capfd.readouterr().err


def test_no_traceback_from_a_fresh_process(broken):
    env = env_for(int(os.environ.get("ROS_DOMAIN_ID", "0")))
    for name in ("empty bag", "text file", "missing topics", "truncated mcap"):
        path, words = broken[name]
        r = rehab("analyze", str(path), env=env) if name != "truncated mcap" else rehab("report", str(path), env=env)
        assert r.returncode == 2, (name, r.stdout, r.stderr)
        assert "Traceback" not in r.stderr and r.stderr.count("\n") == 1, (name, r.stderr)
        assert words[0] in r.stderr
    path, _ = broken["truncated mcap"]
    r = rehab("analyze", str(path), env=env)  # what the complete chunks hold, and one line saying so
    assert r.returncode == 0 and r.stderr.startswith("rehab analyze: bag not closed") and r.stderr.count("\n") == 1
    assert "samples" in r.stdout


def test_player_executable_refuses_a_broken_bag_with_exit_code_2(broken):
    import subprocess

    path, _ = broken["truncated mcap"]
    r = subprocess.run([str(executable("player")), "--ros-args", "-p", f"bag_path:={path}"], capture_output=True,
                       text=True, timeout=60, env=env_for(int(os.environ.get("ROS_DOMAIN_ID", "0"))))
    assert r.returncode == 2 and "truncated" in r.stdout + r.stderr
    assert "Traceback" not in r.stdout + r.stderr
