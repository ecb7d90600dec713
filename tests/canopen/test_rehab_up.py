"""`rehab up zhang2011 --hardware canopen --can virtual`: a whole recorded
session of the graph over emulated CiA 402 drives (the plant node's hardware
component is the CANopen driver; the drives emulate the simulated plant),
tracking as the simulated plant does within one encoder count."""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
ENCODER_COUNT_RAD = 2 * math.pi / 2**17        # the zhang2011 set's encoder (rehab_hw_sim PlantConfig)


def rehab_up(tmp_path: Path, name: str, *args: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}   # a free domain of its own
    out = subprocess.run([sys.executable, "-m", "rehab_tools.cli", "up", "zhang2011", "--duration", "3",
                          "--bag", str(tmp_path / name), "--json", *args],
                         cwd=ROOT, capture_output=True, text=True, timeout=600, env=env)
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout)


def test_a_session_over_emulated_drives_tracks_like_the_simulated_plant(tmp_path):
    sim = rehab_up(tmp_path, "sim")
    can = rehab_up(tmp_path, "canopen", "--hardware", "canopen", "--can", "virtual")
    assert can["ok"] and can["problems"] == []
    a, b = can["analysis"], sim["analysis"]
    assert a["samples"] == b["samples"] == 3001
    assert a["faults"] == 0
    for joint, s in b["per_joint"].items():
        c = a["per_joint"][joint]
        for key in ("mae_rad", "rms_rad"):
            assert abs(c[key] - s[key]) <= ENCODER_COUNT_RAD, (joint, key, c[key], s[key])


def test_canopen_options_are_checked_before_anything_starts(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}
    out = subprocess.run([sys.executable, "-m", "rehab_tools.cli", "up", "zhang2011", "--can", "virtual",
                          "--bag", str(tmp_path / "x")], cwd=ROOT, capture_output=True, text=True, timeout=120,
                         env=env)
    assert out.returncode == 2
    assert "--can and --hardware-config need --hardware canopen" in out.stderr
    assert not (tmp_path / "x").exists()


def test_rehab_bench_canopen_reports_the_hardware_keys():
    """`rehab bench --canopen`: the driver's realtime loop over emulated drives in their own process, its
    figures under the hardware.canopen.<rate>hz keys (figures only: nothing about their size is asserted)."""
    out = subprocess.run([sys.executable, "-m", "rehab_tools.cli", "bench", "--canopen", "--realtime-s", "1",
                          "--rate", "100", "--json"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    report = json.loads(out.stdout)
    assert report["hardware.canopen.100hz.periods"] > 0
    assert 0.0 <= report["hardware.canopen.100hz.late_share"] <= 1.0
    assert {"work_p50_ms", "work_p99_ms", "work_max_ms", "fault"} <= {k.rsplit(".", 1)[1] for k in report}
