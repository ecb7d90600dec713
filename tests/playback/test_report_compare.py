"""rehab report: PNG plots and one self-contained HTML page with every plot
inline and the tables; rehab compare: one table across sessions."""
from __future__ import annotations

import base64
import csv
import io
import json
import re

from rehab_analysis.report import PLOTS, write_report
from rehab_tools import cli

from .helpers import write_known_session

PNG = b"\x89PNG\r\n\x1a\n"


def test_report_of_the_sample_has_every_plot_inline(sample, tmp_path, capfd):
    out = tmp_path / "report"
    assert cli.main(["report", str(sample), "--out", str(out), "--after", "1"]) == 0
    printed = capfd.readouterr().out
    page = (out / "report.html").read_text()
    images = re.findall(r"src='data:image/png;base64,([A-Za-z0-9+/=]+)'", page)
    assert len(images) == len(PLOTS) == 6
    for name, data in zip(PLOTS, images, strict=False):
        png = (out / f"{name}.png").read_bytes()
        assert png.startswith(PNG) and base64.b64decode(data) == png, name
        assert f"{name}.png" in printed
    # self-contained: nothing fetched from elsewhere
    assert not re.search(r"(src|href)=['\"](?!data:)", page)
    for heading in ("Tracking and torque indices", "Range of motion", "Robot and patient torque",
                    "Interaction forces", "Deadline misses and safety events", "Segments", "Topics"):
        assert f"<h2>{heading}</h2>" in page
    assert "hip_flexion" in page and "/rehab/wrench/pedal" in page and "transient local" in page
    assert "lacks the topics for" in page and "/rehab/pstil" in page  # the sample has no PSTIL


def test_report_of_a_bag_lacking_topics_says_which_plots_are_missing(tmp_path):
    bag = tmp_path / "states_only"
    write_known_session(bag, topics={"/joint_states"})
    rep = write_report(bag, tmp_path / "r")
    assert set(rep.plots) == {"tracking", "torques"}
    assert set(rep.skipped) == {"error", "forces", "interpolation", "modes"}
    page = rep.html.read_text()
    assert page.count("data:image/png;base64,") == 2
    assert "forces: not drawn: needs a WrenchStamped topic" in page


def test_report_default_directory_is_beside_the_bag(known_bag):
    rep = write_report(known_bag, after_s=1.5)
    assert rep.html == known_bag.parent / "session.report" / "report.html"
    assert set(rep.plots) == set(PLOTS)
    assert "safe_hold" in rep.html.read_text()


def test_compare_one_table_across_sessions(sample, known_bag, tmp_path, capfd):
    assert cli.main(["compare", str(sample), str(known_bag), "--label", "sample", "known", "--after", "1.5"]) == 0
    out = capfd.readouterr().out
    lines = out.splitlines()
    assert lines[0].split()[:4] == ["session", "joint", "MAE", "[rad]"]
    assert lines[2].startswith("sample") and "hip_flexion" in lines[2]
    known = next(line for line in lines if line.startswith("known"))
    assert known.split()[1:3] == ["hip", "0.01562"]  # MAE 1/64
    assert cli.main(["compare", str(sample), str(known_bag), "--json"]) == 0
    rows = json.loads(capfd.readouterr().out)["rows"]
    assert [(r["session"], r["joint"]) for r in rows] == [
        ("sample", "hip_flexion"), ("sample", "knee_flexion"), ("session", "hip"), ("session", "knee")]
    assert rows[2]["deadline_misses"] == 7 and rows[2]["peak_force_n"] == 100.0
    assert cli.main(["compare", str(known_bag), str(tmp_path / "missing"), "--csv"]) == 1
    out, err = capfd.readouterr()
    table = list(csv.DictReader(io.StringIO(out)))
    assert len(table) == 2 and float(table[0]["mae_rad"]) == 1 / 64
    assert "rehab compare: not analysed:" in err and "does not exist" in err
