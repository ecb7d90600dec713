"""Streaming session analysis: every index of a session, in constant memory.

:class:`SessionAnalyzer` is fed the streams of a session in chunks (any
chunking, in roughly increasing time, as a bag is read) and composes one
accumulator per stream (:mod:`rehab_analysis.streams`), each with a typed
result; :meth:`SessionAnalyzer.result` gathers them in a
:class:`SessionResult`. Plain numpy, no rclpy, no bag I/O:
:mod:`rehab_analysis.bag_analysis` reads the bag and feeds it.

The timeline. ``/joint_states`` samples are joined with the reference, the
command, the patient torque and the applied torque of the same stamp
(:mod:`rehab_analysis.streams.pairing`). With a reference, the analysis
timeline is the paired samples; without, every state sample. On it:

- the tracking indices of :mod:`rehab_analysis.indices` on e = q − qd;
- the torque indices on the torque chosen by ``torque_from``: ``"applied"``
  (what the plant applied over the step that starts at the sample — the
  command after saturation, or the hold torque when it rejected the
  command: the effort of the next ``/joint_states`` message) or
  ``"command"`` (``/rehab/command``, what the controller asked: only for a
  session whose states carry no effort);
- the same tracking/torque/ROM figures per segment: by interpolation method,
  repetition, controller law, exercise mode, disturbance episode and level
  (PSTIL) and safety state — whichever the session recorded.

Beside it, on each stream's own samples: range of motion, robot and patient
torque statistics and work, interaction forces, PSTIL, safety counters and
events, diagnostics.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rehab_analysis.indices import TorqueIndices, TorqueResult, TrackingIndices, TrackingResult
from rehab_analysis.results import JointIndices
from rehab_analysis.streams.diagnostics import DiagnosticsResult, DiagnosticsStats
from rehab_analysis.streams.forces import WrenchResult, WrenchStats
from rehab_analysis.streams.interaction import InteractionResult, InteractionStats
from rehab_analysis.streams.labels import SEGMENT_KINDS, SessionLabels
from rehab_analysis.streams.motion import JointMotion, MotionStats
from rehab_analysis.streams.pairing import FinalRows, StampJoin
from rehab_analysis.streams.pstil import PstilResult, PstilStats
from rehab_analysis.streams.safety import SafetyResult, SafetyStats
from rehab_analysis.streams.segmenter import KindResult, Segmenter
from rehab_analysis.streams.series import SeriesKeeper
from rehab_analysis.streams.torques import JointTorques, TorqueStats

__all__ = [
    "SEGMENT_KINDS",
    "TORQUE_FROM",
    "SessionAnalyzer",
    "SessionResult",
]

#: the timeline torques ``torque_from`` chooses between
TORQUE_FROM = ("applied", "command")


@dataclass(frozen=True)
class Pairing:
    """How the partner streams met the state stamps."""

    matched: dict[str, int]
    unmatched: dict[str, int]
    late_messages: int
    duplicate_stamps: int


@dataclass(frozen=True)
class SessionResult:
    """Every figure of a session, per stream; times from ``origin_ns`` (the first timeline sample)."""

    joints: list[str]
    origin_ns: int
    last_ns: int
    #: timeline samples, and every state sample
    samples: int
    state_samples: int
    #: on the timeline
    tracking: TrackingResult
    torque: TorqueResult
    #: on every state sample
    motion: list[JointMotion]
    torques: list[JointTorques]
    forces: dict[str, WrenchResult]
    interaction: InteractionResult | None
    pstil: PstilResult | None
    safety: SafetyResult | None
    diagnostics: DiagnosticsResult
    segments: dict[str, KindResult]
    modes: list[dict[str, Any]]
    plans: list[dict[str, Any]]
    episodes: list[dict[str, Any]]
    pairing: Pairing

    def per_joint(self) -> dict[str, JointIndices]:
        """The foundation's indices per joint, plus ROM, velocity and torque figures."""
        out: dict[str, JointIndices] = {}
        for j, name in enumerate(self.joints):
            tr, tq, mo, pat = self.tracking, self.torque, self.motion[j], self.torques[j].patient
            out[name] = {
                "mae_rad": tr.mae_rad[j], "sae_rad": tr.sae_rad[j], "rms_rad": tr.rms_rad[j],
                "mae_after_rad": tr.mae_after_rad[j],
                "mat_nm": tq.mat_nm[j], "mart_nm_s": tq.mart_nm_s[j], "mart_0p1s_nm_s": tq.mart_0p1s_nm_s[j],
                "rom_min_rad": mo.rom_min_rad, "rom_max_rad": mo.rom_max_rad, "rom_rad": mo.rom_rad,
                "velocity_peak_rad_s": mo.velocity_peak_rad_s,
                "robot_torque_rms_nm": tq.rms_nm[j],
                "patient_torque_peak_nm": pat.peak if pat else None,
                "patient_torque_rms_nm": pat.rms if pat else None,
            }
        return out


class SessionAnalyzer:
    """Feed the streams of one session (``add_*``), then call :meth:`finish` and :meth:`result`.

    Args:
        joint_names: joints of ``/joint_states``, in column order of every
            per-joint array handed in.
        after_s: start of ``mae_after_rad``, from the first timeline sample [s].
        has_reference: the timeline is the state/reference pairs (else every
            state sample).
        has_command: the session has commands (segments by controller law).
        torque_from: the timeline torque (:data:`TORQUE_FROM`).
        keep_series: keep a thinned copy of the signals (:meth:`series`).
        lag_s: how far behind the newest state stamp a row becomes final.
        series_capacity: rows kept per thinned signal.
        segment_cap: segments listed per kind (totals per label go on).
    """

    def __init__(self, joint_names: Sequence[str], *, after_s: float = 9.0, has_reference: bool = True,
                 has_command: bool = True, torque_from: str = "applied", keep_series: bool = False,
                 lag_s: float = 1.0, series_capacity: int = 20000, segment_cap: int = 500) -> None:
        if torque_from not in TORQUE_FROM:
            raise ValueError(f"torque_from must be one of {TORQUE_FROM}, got {torque_from!r}")
        self.joints = list(joint_names)
        J = len(self.joints)
        self.after_s = after_s
        self.has_reference = has_reference
        self.has_command = has_command
        self.torque_from = torque_from
        self.join = StampJoin(int(lag_s * 1e9))
        self.origin_ns: int | None = None
        self.first_state_ns: int | None = None
        self.last_timeline_ns: int | None = None
        self._prev_ns: int | None = None
        self.samples = 0
        self.state_samples = 0
        self.tracking = TrackingIndices(J, after_s)
        self.torque = TorqueIndices(J, 0.1)
        self.motion = MotionStats(J)
        self.torques = TorqueStats(J)
        self.wrenches: dict[str, WrenchStats] = {}
        self.interaction = InteractionStats()
        self.pstil = PstilStats()
        self.safety = SafetyStats()
        self.diagnostics = DiagnosticsStats()
        self.labels = SessionLabels()
        self.segmenters = {k: Segmenter(k, self.labels.labels[k], J, segment_cap) for k in SEGMENT_KINDS}
        self._kinds_seen: set[str] = set()
        self.series_keeper = SeriesKeeper(keep_series, series_capacity)

    # -- input: the streams ------------------------------------------------
    def add_state(self, ns: NDArray[np.int64], q: NDArray[Any], qdot: NDArray[Any], effort: NDArray[Any]) -> None:
        """/joint_states rows: stamps [ns], position [rad], velocity [rad/s], effort [N m], (n, J)."""
        self.join.add_state(np.asarray(ns, dtype=np.int64), q, qdot, effort)

    def add_reference(self, ns: NDArray[np.int64], qd: NDArray[Any], method: NDArray[Any], repetition: NDArray[Any],
                      plan_id: Sequence[str]) -> None:
        """/rehab/reference rows: desired position [rad] (n, J), method id, repetition, plan id."""
        self.join.add("ref", {"ns": np.asarray(ns, dtype=np.int64), "qd": qd,
                              "method": np.asarray(method, dtype=np.int64),
                              "rep": np.asarray(repetition, dtype=np.int64), "plan": list(plan_id)})

    def add_command(self, ns: NDArray[np.int64], tau: NDArray[Any], law: Sequence[str]) -> None:
        """/rehab/command rows: commanded joint torque [N m] (n, J) and law name."""
        self.torques.add_command(tau)
        self.join.add("cmd", {"ns": np.asarray(ns, dtype=np.int64), "tau": tau, "law": self.labels.law_ids(law)})

    def add_patient(self, ns: NDArray[np.int64], tau_p: NDArray[Any]) -> None:
        """/rehab/patient/effort rows: the patient's voluntary joint torque [N m] (n, J)."""
        ns = np.asarray(ns, dtype=np.int64)
        self.torques.add_patient(tau_p)
        self.series_keeper.add("patient", ns, tau_p)
        self.join.add("patient", {"ns": ns, "tau": tau_p})

    def add_interaction(self, ns: NDArray[np.int64], voluntary: NDArray[Any], robot: NDArray[Any], vforce: NDArray[Any],
                        static: NDArray[Any], measured: NDArray[Any], mode: NDArray[Any]) -> None:
        """/rehab/interaction rows: estimated voluntary and robot torque [N m] (n, J), voluntary
        force [N] (n, 3), static and measured pressing force [N], assist/resist mode."""
        if len(ns) == 0:
            return
        self.torques.add_interaction(voluntary, robot)
        fv = self.interaction.add(vforce, static, measured, mode)
        self.series_keeper.add("interaction", np.asarray(ns, dtype=np.int64), voluntary, measured, static, fv)

    def add_wrench(self, topic: str, ns: NDArray[np.int64], force: NDArray[Any], torque: NDArray[Any]) -> None:
        """A WrenchStamped topic: force [N] and torque [N m] at the sensor, (n, 3) each."""
        fm = self.wrenches.setdefault(topic, WrenchStats()).add(force, torque)
        self.series_keeper.add("wrench:" + topic, np.asarray(ns, dtype=np.int64), fm, force)

    def add_pstil(self, ns: NDArray[np.int64], rho_max: NDArray[Any], level: NDArray[Any]) -> None:
        """/rehab/pstil rows: ρ_max in [0, 1] and the disturbance level."""
        ns = np.asarray(ns, dtype=np.int64)
        level = np.asarray(level, dtype=np.int64)
        self.pstil.add(rho_max, level)
        self.labels.add_disturbance(ns, level)
        self.series_keeper.add("pstil", ns, np.asarray(rho_max, dtype=np.float64), level)

    def add_mode(self, ns: int, exercise: str, law: str) -> None:
        """One /rehab/mode message (latched)."""
        self.labels.add_mode(ns, exercise, law)

    def add_plan(self, ns: int, plan_id: str, exercise: str, method: str, repetitions: int) -> None:
        """One /rehab/plan message (latched)."""
        self.labels.add_plan(ns, plan_id, exercise, method, repetitions)

    def add_episodes(self, episodes: Sequence[dict[str, Any]]) -> None:
        """The plant's disturbance episodes (see :meth:`SessionLabels.add_episodes`)."""
        self.labels.add_episodes(episodes)

    def add_safety(self, ns: int, source: str, state: int, reason: str, latched: bool,
                   counters: dict[str, int], saturated_joints: Sequence[str] = ()) -> None:
        """One /rehab/safety message: its state, reason and cumulative counters."""
        self.safety.add(ns, source, state, reason, latched, counters, saturated_joints)
        self.labels.add_safety_state(ns, source, state)

    def add_diagnostics(self, items: Sequence[tuple[int, int, str, str]]) -> None:
        """DiagnosticStatus entries: (stamp [ns], level, name, message)."""
        self.diagnostics.add(items)

    # -- finalisation -------------------------------------------------------
    def advance(self) -> None:
        """Finalise the rows the newest state stamp is ``lag_s`` past."""
        wm = self.join.watermark()
        if wm is not None:
            self._finalize(wm)

    def finish(self) -> None:
        """Finalise every row still waiting (end of the bag)."""
        self._finalize(None)

    def _finalize(self, wm: int | None) -> None:
        rows = self.join.take(wm)
        if rows is not None:
            self._add_rows(rows)

    def _add_rows(self, rows: FinalRows) -> None:
        ns, q, qdot, eff = rows.ns, rows.q, rows.qdot, rows.effort
        n, J = ns.size, len(self.joints)
        if self.first_state_ns is None:
            self.first_state_ns = int(ns[0])
        self.state_samples += n
        # every state sample: ROM, velocity, applied torque, work
        dt = np.diff(np.concatenate(([self._prev_ns if self._prev_ns is not None else ns[0]], ns))) * 1e-9
        self._prev_ns = int(ns[-1])
        self.motion.add(q, qdot)
        self.torques.add_states(eff, qdot, dt)
        # partners with the same stamps
        ref, cmd, pat = rows.partners["ref"], rows.partners["cmd"], rows.partners["patient"]
        qd = ref.column("qd", n, J)
        method = ref.column("method", n, fill=-1)
        paired = np.zeros(n, dtype=bool)
        paired[ref.at] = True
        rep_label = np.full(n, -1, dtype=np.int64)
        if ref.rows is not None and ref.at.size:
            plan, rep = ref.rows["plan"], ref.rows["rep"]
            rep_label[ref.at] = self.labels.repetition_ids([plan[i] for i in ref.idx], rep[ref.idx])
        tau_cmd = cmd.column("tau", n, J)
        law = cmd.column("law", n, fill=-1)
        if pat.rows is not None and pat.at.size:
            self.torques.add_patient_work(pat.column("tau", n, J), qdot, dt, int(pat.at.size))
        tau_all = {"command": tau_cmd, "applied": rows.partners["applied"].column("tau", n, J)}
        # the timeline
        tl = paired if self.has_reference else np.ones(n, dtype=bool)
        if not tl.any():
            return
        t_ns = ns[tl]
        if self.origin_ns is None:
            self.origin_ns = int(t_ns[0])
        self.last_timeline_ns = int(t_ns[-1])
        self.samples += int(t_ns.size)
        t = (t_ns - self.origin_ns) * 1e-9
        e = q[tl] - qd[tl]
        tau = tau_all[self.torque_from][tl]
        self.tracking.add(e, t)
        self.torque.add(t, tau)
        # segments
        qt = q[tl]
        kinds = self.labels.timeline(t_ns, method[tl] if self.has_reference else None,
                                     rep_label[tl] if self.has_reference else None,
                                     law[tl] if self.has_command else None)
        for kind, lab in kinds.items():
            self._kinds_seen.add(kind)
            self.segmenters[kind].add(lab, t_ns, e, tau, qt)
        self.series_keeper.add("timeline", t_ns, qt, qd[tl], tau, eff[tl], method[tl])

    # -- output ---------------------------------------------------------------
    def _origin(self) -> int:
        return self.origin_ns if self.origin_ns is not None else (self.first_state_ns or 0)

    def result(self) -> SessionResult:
        """Every figure so far (a read: more rows may be added after it)."""
        origin = self._origin()
        last = self.last_timeline_ns if self.last_timeline_ns is not None else origin
        j = self.join
        return SessionResult(
            joints=list(self.joints), origin_ns=origin, last_ns=last, samples=self.samples,
            state_samples=self.state_samples, tracking=self.tracking.result(), torque=self.torque.result(),
            motion=self.motion.result(), torques=self.torques.result(),
            forces={topic: w.result() for topic, w in sorted(self.wrenches.items())},
            interaction=self.interaction.result(), pstil=self.pstil.result(), safety=self.safety.result(origin),
            diagnostics=self.diagnostics.result(origin),
            segments={k: self.segmenters[k].result(self.joints, origin) for k in SEGMENT_KINDS
                      if k in self._kinds_seen},
            modes=[dict(m) for m in self.labels.modes], plans=[dict(p) for p in self.labels.plans],
            episodes=list(self.labels.episodes),
            pairing=Pairing(dict(j.matched), dict(j.unmatched), j.late_messages, j.duplicate_stamps))

    def series(self) -> dict[str, dict[str, NDArray[Any]]]:
        """The thinned signals (``keep_series``), times in s from the timeline's start.

        Keys: ``timeline`` (t, q, qd, tau, effort, method), ``patient`` (t,
        tau), ``interaction`` (t, voluntary, measured, static, vforce),
        ``pstil`` (t, rho_max, level), ``wrench:<topic>`` (t, magnitude, force).
        """
        return self.series_keeper.result(self._origin())

    def label_runs(self) -> dict[str, list[tuple[float, float, str]]]:
        """(start [s], end [s], label) of every listed segment per kind, for timelines (a pure read)."""
        origin = self.origin_ns or 0
        return {kind: self.segmenters[kind].runs(origin) for kind in SEGMENT_KINDS if kind in self._kinds_seen}
