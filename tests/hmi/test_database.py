"""Patient data validation and the SQLite database: owner-only file,
migrations, transactions, a writer killed mid-write, the teaching choice by
weight."""
from __future__ import annotations

import multiprocessing
import os
import signal
import sqlite3
import stat
import subprocess
import sys
import time

import pytest
from hmi_helpers import ROOT, subject

from rehab_hmi.core.database import MIGRATIONS, SCHEMA_VERSION, Database, default_db_path
from rehab_hmi.core.profile import ProfileError, make_profile


@pytest.mark.parametrize("kw,match", [
    ({"mass_kg": -3}, "weight must be positive"),
    ({"mass_kg": 120}, "weight 120 kg is out of range"),
    ({"height_m": 3.0}, "height 3 m is out of range"),
    ({"height_m": float("nan")}, "height must be finite"),
    ({"muscle_tone": 6}, "muscle tone"),
    ({"muscle_tone": 2.5}, "muscle tone"),
    ({"side": "middle"}, "side"),
    ({"calf_length_m": 1.5}, "calf length"),
    ({"patient_id": "no spaces allowed"}, "patient id"),
    ({"age_years": "old"}, "age must be a number"),
])
def test_bad_patient_data_is_refused_with_the_reason(kw, match):
    base = dict(mass_kg=80, height_m=1.8, age_years=23, muscle_tone=3)
    with pytest.raises(ProfileError, match=match):
        make_profile(**{**base, **kw})


def test_profile_defaults_to_winter_and_a_pseudonymous_id():
    p = make_profile(mass_kg=70, height_m=1.7, age_years=40, muscle_tone=2)
    assert p.patient_id.startswith("P-") and len(p.patient_id) == 10 and p.name == ""
    assert p.calf_m == pytest.approx(0.246 * 1.7) and p.thigh_m == pytest.approx(0.245 * 1.7)


def test_database_file_is_owner_only_and_migrated(tmp_path):
    path = tmp_path / "sub" / "rehab.db"
    with Database(path) as db:
        assert db.schema_version == SCHEMA_VERSION == len(MIGRATIONS)
        db.add_patient(subject(4))
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert stat.S_IMODE(path.parent.stat().st_mode) == 0o700


def test_an_old_schema_is_migrated_and_keeps_its_data(tmp_path):
    path = tmp_path / "old.db"
    con = sqlite3.connect(path)
    con.executescript(MIGRATIONS[0][1] + "; PRAGMA user_version = 1;")
    con.execute("INSERT INTO patients VALUES ('OLD', '', 50, 1.7, 70, 0, 0, 'left', 2, '2020-01-01')")
    con.commit()
    con.close()
    with Database(path) as db:
        assert db.schema_version == SCHEMA_VERSION
        assert db.patient("OLD").mass_kg == 70
        assert db.conn.execute("SELECT COUNT(*) FROM teachings").fetchone()[0] == 0


def test_a_newer_schema_is_refused(tmp_path):
    path = tmp_path / "new.db"
    con = sqlite3.connect(path)
    con.execute(f"PRAGMA user_version = {SCHEMA_VERSION + 1}")
    con.close()
    with pytest.raises(RuntimeError, match="newer"):
        Database(path)


def test_default_path_is_under_the_users_data_dir(monkeypatch, tmp_path):
    monkeypatch.delenv("REHAB_DB", raising=False)
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path))
    assert default_db_path() == tmp_path / "rehab" / "rehab.db"


def test_sessions_results_stops_and_a_failed_write_rolls_back(tmp_path):
    with Database(tmp_path / "r.db") as db:
        db.add_patient(subject(4))
        with pytest.raises(ValueError, match="exists"):
            db.add_patient(subject(4))
        with pytest.raises(ValueError, match="unknown patient"):
            db.start_session("nobody", "passive", "knee_flexion", {})
        sid = db.start_session("S2", "isotonic", "knee_flexion", {"level": "low"})
        db.finish_session(sid, "stopped", "force limit", {"rom_min_deg": 20, "rom_max_deg": 70, "peak_force_n": 151,
                                                          "peak_speed_deg_s": 30, "repetitions": 1},
                          [{"t_s": 1.5, "category": 2, "event": "force_limit", "reason": "151 N > 150 N"}])
        s = db.session(sid)
        assert s["outcome"] == "stopped" and s["peak_force_n"] == 151 and s["stops"][0]["category"] == 2
        # a write that fails half-way leaves nothing of itself
        sid2 = db.start_session("S2", "passive", "knee_flexion", {})
        with pytest.raises(sqlite3.IntegrityError):
            db.finish_session(sid2, "completed", "", {"rom_min_deg": 1}, [{"t_s": 0, "category": 7, "event": "x",
                                                                            "reason": "bad category"}])
        s2 = db.session(sid2)
        assert s2["outcome"] == "running" and s2["rom_min_deg"] is None and s2["stops"] == []


def test_teaching_is_chosen_by_patient_weight(tmp_path):
    with Database(tmp_path / "t.db") as db:
        for pid, m in (("A60", 60.0), ("B80", 80.0)):
            db.add_patient(subject(0, pid, m))
            db.add_teaching(pid, None, "knee_flexion", m, {"t": [0, 1], "q_deg": [20, 30], "f_n": [1, 2]}, 2, 20, 30)
        db.add_patient(subject(0, "C77", 77.0))
        assert db.choose_teaching("knee_flexion", "C77", 77.0, 10).patient_id == "B80"
        assert db.choose_teaching("knee_flexion", "C77", 64.0, 10).patient_id == "A60"
        assert db.choose_teaching("knee_flexion", "C77", 95.0, 10) is None
        assert db.choose_teaching("hip_flexion", "C77", 77.0, 10) is None
        # the patient's own teaching comes first
        db.add_teaching("C77", None, "knee_flexion", 77.0, {"t": [0], "q_deg": [0], "f_n": [0]}, 1, 0, 0)
        assert db.choose_teaching("knee_flexion", "C77", 77.0, 10).patient_id == "C77"


WRITER = """
import sys
sys.path[:0] = {paths!r}
from rehab_hmi.core.database import Database
from rehab_hmi.core.profile import make_profile
db = Database(sys.argv[1])
db.add_patient(make_profile(mass_kg=80, height_m=1.8, age_years=23, muscle_tone=4, patient_id="K"))
i = 0
while True:
    sid = db.start_session("K", "passive", "knee_flexion", {{"i": i, "pad": "x" * 2000}})
    db.finish_session(sid, "completed", "", {{"rom_min_deg": i, "repetitions": i}},
                      [{{"t_s": i, "category": 2, "event": "force_limit", "reason": "r" * 500}}])
    print(sid, flush=True)
    i += 1
"""


def test_a_writer_killed_mid_write_loses_nothing_committed(tmp_path):
    path = tmp_path / "kill.db"
    paths = [str(ROOT / "ros_ws" / "src" / p) for p in ("rehab_contracts", "rehab_control", "rehab_hw_sim", "rehab_hmi", "rehab_bag", "rehab_analysis", "rehab_tools")]
    proc = subprocess.Popen([sys.executable, "-c", WRITER.format(paths=paths), str(path)], stdout=subprocess.PIPE,
                            text=True)
    committed = []
    deadline = time.monotonic() + 30
    try:
        while len(committed) < 40 and time.monotonic() < deadline:
            line = proc.stdout.readline()
            if line:
                committed.append(int(line))
    finally:
        os.kill(proc.pid, signal.SIGKILL)   # mid-write: it is writing the next session
        proc.wait()
    assert len(committed) >= 40
    with Database(path) as db:
        assert db.integrity() == "ok"
        rows = {s["id"]: s for s in db.sessions("K")}
        for sid in committed:      # every session reported as committed is whole
            s = rows[sid]
            assert s["outcome"] == "completed" and s["rom_min_deg"] is not None and s["n_stops"] == 1
        # at most the one in flight is partial (started, not finished)
        assert sum(1 for s in rows.values() if s["outcome"] == "running") <= 1


def _open_at_once(path: str, barrier, patient_id: str, results) -> None:
    """A process that opens (creates, migrates) the database the moment all the others do."""
    try:
        barrier.wait(timeout=60)
        with Database(path) as db:
            db.add_patient(subject(4, patient_id))
        results.put((patient_id, "ok"))
    except Exception as exc:  # noqa: BLE001 - reported to the test
        results.put((patient_id, f"{type(exc).__name__}: {exc}"))


def test_concurrent_first_opens_create_and_migrate_the_schema_once(tmp_path):
    """Issue 11: processes opening a new database at once (released together by a barrier) all get
    it, created and migrated once (the schema check, creation and migration in one write transaction)."""
    ctx = multiprocessing.get_context("spawn")
    n, trials = 6, 6
    failures, counts = [], []
    for trial in range(trials):
        path = tmp_path / f"race{trial}.db"
        barrier, results = ctx.Barrier(n), ctx.Queue()
        procs = [ctx.Process(target=_open_at_once, args=(str(path), barrier, f"C{trial}-{i}", results))
                 for i in range(n)]
        for p in procs:
            p.start()
        got = [results.get(timeout=120) for _ in procs]
        for p in procs:
            p.join(timeout=60)
        failures += [f"trial {trial}: {pid}: {r}" for pid, r in got if r != "ok"]
        with Database(path) as db:
            assert db.schema_version == SCHEMA_VERSION and db.integrity() == "ok"
            counts.append(len(db.patients()))
    assert not failures, "\n".join(failures)
    assert counts == [n] * trials

