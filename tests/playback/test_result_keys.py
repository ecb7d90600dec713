"""The analysis's JSON has exactly the keys its TypedDicts declare (rehab_analysis.results and the
streams' summaries), at every level, for a session that exercises every stream; and `rehab analyze
--json` prints that same object."""
from __future__ import annotations

import json
import os
import types
import typing
from typing import Any, Union, get_args, get_origin, get_type_hints

from rehab_analysis.bag_analysis import analyze_bag
from rehab_analysis.results import BagAnalysis, SegmentReport
from rehab_analysis.segment_report import analyze_segments

from .helpers import rehab, write_known_session


def _is_typeddict(tp: Any) -> bool:
    return isinstance(tp, type) and typing.is_typeddict(tp)


def _check(value: Any, tp: Any, where: str, seen: set[str]) -> None:
    """Assert that ``value`` has the shape of ``tp``: a TypedDict's keys exactly (required ones all
    present, no undeclared one), recursing into dict values, list items and optional values."""
    origin = get_origin(tp)
    if origin in (Union, types.UnionType):
        if value is None:
            assert type(None) in get_args(tp), f"{where}: None where {tp} is declared"
            return
        inner = [a for a in get_args(tp) if a is not type(None)]
        if len(inner) == 1:
            _check(value, inner[0], where, seen)
        return
    if _is_typeddict(tp):
        assert isinstance(value, dict), f"{where}: {type(value).__name__}, expected {tp.__name__}"
        declared = tp.__required_keys__ | tp.__optional_keys__
        assert set(value) <= declared, f"{where}: undeclared keys {sorted(set(value) - declared)}"
        assert tp.__required_keys__ <= set(value), f"{where}: missing {sorted(tp.__required_keys__ - set(value))}"
        seen.add(tp.__name__)
        hints = get_type_hints(tp)
        for key, item in value.items():
            _check(item, hints[key], f"{where}.{key}", seen)
        return
    if origin is dict:
        assert isinstance(value, dict), f"{where}: {type(value).__name__}, expected a dict"
        _, vt = get_args(tp)
        for key, item in value.items():
            _check(item, vt, f"{where}[{key!r}]", seen)
        return
    if origin is list:
        assert isinstance(value, list), f"{where}: {type(value).__name__}, expected a list"
        (it,) = get_args(tp)
        for k, item in enumerate(value):
            _check(item, it, f"{where}[{k}]", seen)


def test_bag_analysis_has_the_declared_keys_at_every_level(known_bag, tmp_path):
    result = analyze_bag(known_bag, require_reference=False)
    seen: set[str] = set()
    _check(result, BagAnalysis, "result", seen)
    # a bag with the loop topics only: the figures it lacks are listed
    bare = tmp_path / "bare"
    write_known_session(bare, topics={"/joint_states", "/rehab/reference"})
    lacking = analyze_bag(bare, require_reference=False)
    assert lacking["missing"]
    _check(lacking, BagAnalysis, "bare", seen)
    # every stream of the known session was present, so every summary type was checked
    assert {"BagAnalysis", "JointIndices", "PairingCounts", "MissingFigure", "ModeRecord", "DiagnosticsSummary",
            "DiagnosticName", "SafetySummary", "SafetySource", "SafetyEvent", "KindSummary", "SegmentSummary",
            "JointTorquesSummary", "TorqueSummary", "WrenchResult", "InteractionResult",
            "PstilResult"} <= seen, seen
    # the streaming analysis adds every reading key
    assert BagAnalysis.__optional_keys__ <= set(result)


def test_cli_json_is_the_analysis(known_bag):
    r = rehab("analyze", str(known_bag), "--json", env=dict(os.environ))
    assert r.returncode == 0, r.stderr
    printed = json.loads(r.stdout)
    expected = json.loads(json.dumps(analyze_bag(known_bag, require_reference=False)))
    assert printed == expected
    _check(printed, BagAnalysis, "json", set())


def test_segment_report_has_the_declared_keys(known_bag):
    seen: set[str] = set()
    _check(analyze_segments(known_bag), SegmentReport, "segments", seen)
    assert {"SegmentReport", "SegmentIndices"} <= seen
