"""Reading a SessionAnalyzer (result, label_runs, series) changes nothing: reading it while the
session is still being fed, or twice, gives the same figures as never reading it."""
from __future__ import annotations

import numpy as np
import pytest

from rehab_analysis.session_analyzer import SessionAnalyzer

from .helpers import DT_NS, NAMES, QD, QDOT, T0_NS, TAU, TAU_P, E, N, Q

CHUNK = 170  # rows per feed: label changes fall inside chunks and runs stay open across them


def _feed(an: SessionAnalyzer, lo: int, hi: int) -> None:
    k = np.arange(lo, hi)
    ns = T0_NS + k * DT_NS
    an.add_state(ns, Q[lo:hi], QDOT[lo:hi], TAU[lo:hi])
    an.add_reference(ns, QD[lo:hi], np.where(k < 1000, 0, 1), k // 500, ["plan"] * k.size)
    an.add_command(ns, TAU[lo:hi], ["pd" if i < 1000 else "impedance" for i in k])
    an.add_patient(ns, TAU_P[lo:hi])
    an.add_pstil(ns, np.where((k >= 600) & (k < 800), 0.9, 0.1), np.where((k >= 600) & (k < 800), 2, 0))
    for i in k[k % 100 == 0]:
        state = 1 if 1200 <= i < 1300 else 0
        an.add_safety(int(T0_NS + i * DT_NS), "plant", state, "watchdog" if state else "", bool(state),
                      {"deadline_misses": int(i // 300)})
    an.advance()


def _analyse(read_between: bool) -> SessionAnalyzer:
    an = SessionAnalyzer(NAMES, after_s=1.5, keep_series=True)
    for lo in range(0, N, CHUNK):
        _feed(an, lo, min(N, lo + CHUNK))
        if read_between:
            an.label_runs()
            an.label_runs()
            an.result()
            an.series()
    an.finish()
    return an


def test_reads_between_chunks_change_nothing():
    quiet, read = _analyse(False), _analyse(True)
    assert read.label_runs() == quiet.label_runs()
    assert read.result() == quiet.result()
    runs = quiet.label_runs()
    assert [label for _, _, label in runs["law"]] == ["pd", "impedance"]
    assert [label for _, _, label in runs["disturbance"]] == ["none", "large", "none"]
    law = quiet.result().segments["law"]
    assert law.count == 2 and [s.samples for s in law.segments] == [1000, 1000]


def test_a_read_reports_the_open_run_and_the_session_goes_on():
    an = SessionAnalyzer(NAMES, after_s=1.5, lag_s=0.0)
    _feed(an, 0, 700)  # with no lag every row fed is final; the "pd" run is still open
    first = an.label_runs()["law"]
    assert first == an.label_runs()["law"]
    assert [label for _, _, label in first] == ["pd"] and first[0][1] == pytest.approx(0.7, abs=1e-12)
    seg = an.result().segments["law"]
    assert seg.count == 1 and seg.segments[0].samples == 700
    assert seg.by_label["pd"].per_joint["hip"].mae_rad == abs(E[:700, 0]).max()
    _feed(an, 700, N)
    an.finish()
    law = an.result().segments["law"]
    assert law.count == 2 and [s.samples for s in law.segments] == [1000, 1000]
    assert law.by_label["pd"].segments == 1
