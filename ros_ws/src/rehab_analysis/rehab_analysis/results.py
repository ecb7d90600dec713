"""The shapes of the analysis results as JSON objects (TypedDicts: plain dicts at run time).

:func:`~rehab_analysis.bag_analysis.analyze_bag` gives a :class:`BagAnalysis`
(``rehab analyze --json`` prints it; ``rehab up --json`` under ``analysis``),
:func:`~rehab_analysis.segment_report.analyze_segments` a
:class:`SegmentReport` (``rehab segments --json``). The figures come from
the dataclasses of :mod:`rehab_analysis.session_analyzer` and its streams;
these types say which keys the JSON has and what each holds, so that a key
renamed or dropped is a type error, not a silent change of the output
(``tests/analysis/test_result_keys.py`` checks the output against them).
"""
from __future__ import annotations

from typing import Any, NotRequired, TypedDict

from rehab_analysis.streams.diagnostics import DiagnosticsSummary
from rehab_analysis.streams.forces import WrenchResult
from rehab_analysis.streams.interaction import InteractionResult
from rehab_analysis.streams.pstil import PstilResult
from rehab_analysis.streams.safety import SafetySummary
from rehab_analysis.streams.segmenter import KindSummary
from rehab_analysis.streams.torques import JointTorquesSummary

__all__ = [
    "BagAnalysis",
    "JointIndices",
    "MissingFigure",
    "ModeRecord",
    "PairingCounts",
    "PlanRecord",
    "SegmentIndices",
    "SegmentReport",
]


class JointIndices(TypedDict):
    """One joint's figures (``per_joint``): pan2013 / zhang2011 tracking and torque indices on the
    timeline, range of motion and torques on every state sample; None without data."""

    mae_rad: float | None
    sae_rad: float | None
    rms_rad: float | None
    mae_after_rad: float | None
    mat_nm: float | None
    mart_nm_s: float | None
    mart_0p1s_nm_s: float | None
    rom_min_rad: float | None
    rom_max_rad: float | None
    rom_rad: float | None
    velocity_peak_rad_s: float | None
    robot_torque_rms_nm: float | None
    patient_torque_peak_nm: float | None
    patient_torque_rms_nm: float | None


class PairingCounts(TypedDict):
    """How the partner streams met the state stamps (``pairing``)."""

    matched: dict[str, int]
    unmatched: dict[str, int]
    late_messages: int
    duplicate_stamps: int


class MissingFigure(TypedDict):
    """A figure the bag lacks the topics for (``missing``)."""

    figure: str
    needs: str
    why: str


class ModeRecord(TypedDict):
    """A /rehab/mode message (``modes``); ``t_s`` from the analysis origin."""

    stamp_ns: int
    exercise: str
    law: str
    t_s: float


class PlanRecord(TypedDict):
    """A /rehab/plan message (``plans``); ``t_s`` from the analysis origin."""

    stamp_ns: int
    plan_id: str
    exercise: str
    method: str
    repetitions: int
    t_s: float


class BagAnalysis(TypedDict):
    """The session analysis of one bag (see :func:`~rehab_analysis.bag_analysis.analyze_bag`).

    The last seven keys are what the streaming analysis adds about the
    reading; :func:`~rehab_analysis.bag_analysis.analyze_session` (a
    session loaded into memory) has none of them.
    """

    bag: str
    duration_s: float
    samples: int
    joints: list[str]
    per_joint: dict[str, JointIndices]
    after_s: float
    topics: dict[str, int]
    #: /diagnostics statuses at level ERROR; None when the bag has no /diagnostics
    faults: int | None
    t0_s: float
    torque_source: str
    torque_samples: dict[str, int]
    timeline: str
    state_samples: int
    all_joints: list[str]
    torques: dict[str, JointTorquesSummary]
    #: per WrenchStamped topic
    forces: dict[str, WrenchResult]
    interaction: InteractionResult | None
    pstil: PstilResult | None
    safety: SafetySummary | None
    diagnostics: DiagnosticsSummary
    segments: dict[str, KindSummary]
    modes: list[ModeRecord]
    #: the plant's disturbance episodes as it reports them (kind, start_s, duration_s, size_nm, ...)
    episodes: list[dict[str, Any]]
    plans: list[PlanRecord]
    pairing: PairingCounts
    storage: NotRequired[str]
    messages: NotRequired[int]
    missing: NotRequired[list[MissingFigure]]
    notes: NotRequired[list[str]]
    warnings: NotRequired[list[str]]
    #: per topic read: "header stamp" or "log time (why)"
    time: NotRequired[dict[str, str]]
    #: messages decoded per topic
    read: NotRequired[dict[str, int]]


class SegmentIndices(TypedDict):
    """pan2013's indices over one segment (whole run, disturbed, undisturbed), per joint."""

    mae_rad: list[float | None]
    sae_rad: list[float]
    samples: int
    mat_nm: list[float | None]
    mart_nm_s: list[float | None]
    mart_0p1s_nm_s: list[float | None]
    #: share of the segment's samples per interpolation method
    method_share: dict[str, float]


class SegmentReport(TypedDict):
    """``rehab segments``: the indices per segment of a bag."""

    tail_s: float
    episodes: list[dict[str, Any]]
    whole: SegmentIndices
    disturbed: SegmentIndices
    undisturbed: SegmentIndices
    bag: NotRequired[str]
    joints: NotRequired[list[str]]
    samples: NotRequired[int]
    torque_source: NotRequired[str]
