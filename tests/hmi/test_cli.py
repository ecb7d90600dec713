"""The therapist's CLI: rehab patient add|list|show and rehab session
list|show (tables, the PNG) and the refusals of session start (no graph is
started for a refused exercise)."""
from __future__ import annotations

import pytest

from rehab_hmi.core.database import Database
from rehab_tools.cli import main


@pytest.fixture
def db(tmp_path, monkeypatch):
    path = tmp_path / "rehab.db"
    monkeypatch.setenv("REHAB_DB", str(path))
    monkeypatch.chdir(tmp_path)
    return path


def test_patient_add_list_show(db, capsys):
    assert main(["patient", "add", "--id", "S2", "--weight", "80", "--height", "1.80", "--age", "23", "--tone", "4",
                 "--calf", "0.55", "--name", "Subject II"]) == 0
    out = capsys.readouterr().out
    assert "added patient S2" in out and "isotonic" in out
    assert main(["patient", "list"]) == 0
    out = capsys.readouterr().out
    assert "S2" in out and "Subject II" in out and "0.550" in out and "0.441" in out
    assert main(["patient", "show", "S2"]) == 0
    out = capsys.readouterr().out
    assert "muscle tone 4" in out and "(Winter)" in out and "sessions: 0" in out


@pytest.mark.parametrize("argv,why", [
    (["--weight", "-5", "--height", "1.8", "--age", "30", "--tone", "2"], "weight must be positive"),
    (["--weight", "80", "--height", "2.9", "--age", "30", "--tone", "2"], "height"),
    (["--weight", "130", "--height", "1.8", "--age", "30", "--tone", "2"], "out of range"),
    (["--weight", "80", "--height", "1.8", "--age", "30", "--tone", "7"], "muscle tone"),
])
def test_bad_patient_data_is_refused(db, capsys, argv, why):
    assert main(["patient", "add", *argv]) == 2
    assert why in capsys.readouterr().err
    assert main(["patient", "list"]) == 0 and "no patients" in capsys.readouterr().out


def test_session_start_refuses_with_the_reason_and_records_it(db, capsys):
    main(["patient", "add", "--id", "T1", "--weight", "70", "--height", "1.7", "--age", "60", "--tone", "1"])
    capsys.readouterr()
    assert main(["session", "start", "--patient", "T1", "--exercise", "isotonic", "--level", "low"]) == 2
    err = capsys.readouterr().err
    assert "refused" in err and "Table 1" in err
    assert main(["session", "start", "--patient", "T1", "--exercise", "replay"]) == 2
    assert "teaching" in capsys.readouterr().err
    assert main(["session", "start", "--patient", "nobody", "--exercise", "passive"]) == 2
    assert "unknown patient" in capsys.readouterr().err
    with Database(db) as d:
        rows = d.sessions("T1")
    assert [r["outcome"] for r in rows] == ["refused", "refused"] and "Table 1" in rows[0]["reason"]


def test_session_list_and_show_with_the_plot(db, capsys, tmp_path):
    main(["patient", "add", "--id", "S2", "--weight", "80", "--height", "1.8", "--age", "23", "--tone", "4"])
    with Database(db) as d:
        for i, (ex, rom, f) in enumerate((("isotonic", 55.0, 40.0), ("isotonic", 60.0, 45.0), ("isokinetic", 58, 60))):
            sid = d.start_session("S2", ex, "knee_flexion", {"level": "low"}, f"bags/s{i}")
            stops = [{"t_s": 2.0, "category": 2, "event": "force_limit", "reason": "x"}] if i == 2 else []
            d.finish_session(sid, "completed" if i < 2 else "stopped", "", {"rom_min_deg": 20.0, "rom_max_deg": rom,
                             "peak_force_n": f, "peak_speed_deg_s": 32.0, "repetitions": 3,
                             "metrics": {"beyond_rom_deg": 0.1}}, stops)
    capsys.readouterr()
    assert main(["session", "list", "--patient", "S2"]) == 0
    out = capsys.readouterr().out
    assert out.count("isotonic") == 2 and "20.0..60.0" in out and "stopped" in out
    png = tmp_path / "h.png"
    assert main(["session", "show", "3", "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "category 2 (force_limit)" in out and str(png) in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 5000
    assert main(["session", "show", "99"]) == 2
