"""Streaming session analysis: every index of a session, in constant memory.

:class:`SessionAnalyzer` is fed the streams of a session in chunks (any
chunking, in roughly increasing time, as a bag is read) and keeps only
accumulators, the rows of the last ``lag_s`` seconds still waiting for their
partners, and (on request) a bounded, evenly thinned copy of the signals for
plots. Plain numpy, no rclpy, no bag I/O: :mod:`rehab_analysis.bag_analysis` reads the
bag and feeds it.

The timeline. ``/joint_states`` samples are matched with the reference, the
command and the patient torque that carry the *same stamp* (exact integer
nanoseconds: the graph stamps step k of the plant with k × period and every
message answering it with that stamp). With a reference, the analysis
timeline is the paired samples (as the foundation's ``analyze_bag``);
without, every state sample. Duplicated stamps keep their first message.
Rows are final once the newest state stamp is ``lag_s`` past them; a
message arriving later than that for an already final stamp is counted in
``late_messages`` and left out.

Indices (SI units, per joint): the tracking indices of
:mod:`~rehab_analysis.metrics` on e = q − qd, torque indices on the command
(or ``JointState.effort`` without one), range of motion, robot and patient
torque statistics and work, interaction forces, safety counters and events,
diagnostics, and the same tracking/torque/ROM figures per segment: by
interpolation method, repetition, controller law, exercise mode, disturbance
level (PSTIL) and safety state — whichever the session recorded.
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rehab_analysis.step_function import StepFunction
from rehab_analysis.streaming import Decimator, RateMax, RunningStats, WindowRateMax
from rehab_contracts.codes import INTERACTION_MODES, METHOD_NAMES, PSTIL_LEVELS, SAFETY_STATES

__all__ = [
    "INTERACTION_MODES",
    "METHOD_NAMES",
    "PSTIL_LEVELS",
    "SAFETY_STATES",
    "SEGMENT_KINDS",
    "SessionAnalyzer",
]

#: most severe first, for the safety label of several sources
_SAFETY_SEVERITY = {2: 5, 1: 4, 3: 3, 0: 1, 4: 0}

#: segment kinds and where their labels come from
SEGMENT_KINDS: dict[str, str] = {
    "method": "/rehab/reference method",
    "repetition": "/rehab/reference plan_id and repetition",
    "law": "/rehab/command law",
    "mode": "/rehab/mode exercise and law",
    "episode": "the plant's 'disturbance episodes' status on /diagnostics",
    "disturbance": "/rehab/pstil level",
    "safety": "/rehab/safety state",
}

DIAG_ERROR = 2
DIAG_WARN = 1

#: label of timeline samples a kind has no label for
_NO_LABEL = {
    "method": "(no reference)",
    "repetition": "(no reference)",
    "law": "(no command)",
    "mode": "(before the first mode)",
    "episode": "undisturbed",
    "disturbance": "(before the first PSTIL state)",
    "safety": "(before the first status)",
}


# ---------------------------------------------------------------------------
# rows waiting for their partners
# ---------------------------------------------------------------------------
class _Pending:
    """Rows of one stream not yet final, in arrival order; column 'ns' is the stamp."""

    def __init__(self) -> None:
        self.parts: list[dict[str, Any]] = []
        self.rows = 0

    def add(self, cols: dict[str, Any]) -> None:
        n = len(cols["ns"])
        if n:
            self.parts.append(cols)
            self.rows += n

    def take(self, wm_ns: int | None) -> dict[str, Any] | None:
        """Remove and return the rows with stamp ≤ ``wm_ns`` (all with None)."""
        if not self.parts:
            return None
        if len(self.parts) == 1:
            allc = self.parts[0]
        else:
            allc = {k: _concat([p[k] for p in self.parts]) for k in self.parts[0]}
        self.parts = []
        self.rows = 0
        if wm_ns is None:
            return allc
        sel = allc["ns"] <= wm_ns
        if sel.all():
            return allc
        rest = {k: _pick(v, ~sel) for k, v in allc.items()}
        self.add(rest)
        if not sel.any():
            return None
        return {k: _pick(v, sel) for k, v in allc.items()}


def _concat(items: list[Any]) -> Any:
    if isinstance(items[0], np.ndarray):
        return np.concatenate(items)
    out: list[Any] = []
    for it in items:
        out.extend(it)
    return out


def _pick(v: Any, mask: NDArray[np.bool_] | NDArray[np.intp]) -> Any:
    if isinstance(v, np.ndarray):
        return v[mask]
    idx = np.nonzero(mask)[0] if mask.dtype == bool else mask
    return [v[i] for i in idx]


def _unique_first(ns: NDArray[np.int64]) -> tuple[NDArray[np.int64], NDArray[np.intp]]:
    return np.unique(ns, return_index=True)


class _Labels:
    """Label strings of one segment kind as small integer ids."""

    def __init__(self) -> None:
        self.names: list[str] = []
        self._ids: dict[str, int] = {}

    def id(self, name: str) -> int:
        i = self._ids.get(name)
        if i is None:
            i = self._ids[name] = len(self.names)
            self.names.append(name)
        return i

    def ids(self, names: Sequence[str]) -> NDArray[np.int64]:
        return np.fromiter((self.id(x) for x in names), dtype=np.int64, count=len(names))


# ---------------------------------------------------------------------------
# segments
# ---------------------------------------------------------------------------
class _SegStats:
    """Tracking, torque and ROM figures of one segment (or label), per joint."""

    def __init__(self, joints: int) -> None:
        self.joints = joints
        self.start_ns = 0
        self.end_ns = 0
        self.samples = 0
        self.segments = 0
        self.duration_ns = 0
        self.e_n = np.zeros(joints, dtype=np.int64)
        self.e_max = np.full(joints, -np.inf)
        self.e_sum = np.zeros(joints)
        self.e_sq = np.zeros(joints)
        self.tau_max = np.full(joints, -np.inf)
        self.q_min = np.full(joints, np.inf)
        self.q_max = np.full(joints, -np.inf)

    def merge_row(self, r: dict[str, Any], k: int) -> None:
        """Add run ``k`` of the reduced arrays ``r``."""
        if self.samples == 0:
            self.start_ns = int(r["start"][k])
        self.end_ns = int(r["end"][k])
        self.samples += int(r["n"][k])
        self.e_n += r["e_n"][k]
        self.e_max = np.maximum(self.e_max, r["e_max"][k])
        self.e_sum += r["e_sum"][k]
        self.e_sq += r["e_sq"][k]
        self.tau_max = np.maximum(self.tau_max, r["tau_max"][k])
        self.q_min = np.minimum(self.q_min, r["q_min"][k])
        self.q_max = np.maximum(self.q_max, r["q_max"][k])

    def merge(self, other: _SegStats) -> None:
        if other.samples == 0:
            return
        if self.samples == 0:
            self.start_ns = other.start_ns
        self.start_ns = min(self.start_ns, other.start_ns)
        self.end_ns = max(self.end_ns, other.end_ns)
        self.samples += other.samples
        self.segments += other.segments
        self.duration_ns += other.duration_ns
        self.e_n += other.e_n
        self.e_max = np.maximum(self.e_max, other.e_max)
        self.e_sum += other.e_sum
        self.e_sq += other.e_sq
        self.tau_max = np.maximum(self.tau_max, other.tau_max)
        self.q_min = np.minimum(self.q_min, other.q_min)
        self.q_max = np.maximum(self.q_max, other.q_max)

    def per_joint(self, joints: Sequence[str]) -> dict[str, dict[str, float | None]]:
        out = {}
        for j, name in enumerate(joints):
            n = int(self.e_n[j])
            out[name] = {
                "mae_rad": float(self.e_max[j]) if n else None,
                "rms_rad": float(np.sqrt(self.e_sq[j] / n)) if n else None,
                "sae_rad": float(self.e_sum[j]) if n else None,
                "mat_nm": _fin(self.tau_max[j]),
                "rom_min_rad": _fin(self.q_min[j]),
                "rom_max_rad": _fin(self.q_max[j]),
                "rom_rad": _fin(self.q_max[j] - self.q_min[j]),
            }
        return out


def _fin(x: float) -> float | None:
    x = float(x)
    return x if np.isfinite(x) else None


class _Segmenter:
    """Maximal runs of one label over the timeline, and totals per label."""

    def __init__(self, kind: str, labels: _Labels, joints: int, cap: int) -> None:
        self.kind = kind
        self.labels = labels
        self.joints = joints
        self.cap = cap
        self.closed: list[tuple[int, _SegStats]] = []
        self.current: tuple[int, _SegStats] | None = None
        self.by_label: dict[int, _SegStats] = {}
        self.count = 0
        self.truncated = False
        self._last_ns: int | None = None
        self.period_ns = 0

    def add(self, label: NDArray[np.int64], ns: NDArray[np.int64], e: NDArray[np.float64],
            tau: NDArray[np.float64], q: NDArray[np.float64]) -> None:
        n = label.size
        if n == 0:
            return
        starts = np.flatnonzero(np.concatenate(([True], label[1:] != label[:-1])))
        ends = np.concatenate((starts[1:], [n])) - 1
        fe = np.isfinite(e)
        ae = np.where(fe, np.abs(e), 0.0)
        red = {
            "start": ns[starts],
            "end": ns[ends],
            "n": np.diff(np.concatenate((starts, [n]))),
            "e_n": np.add.reduceat(fe.astype(np.int64), starts, axis=0),
            "e_max": np.maximum.reduceat(np.where(fe, ae, -np.inf), starts, axis=0),
            "e_sum": np.add.reduceat(ae, starts, axis=0),
            "e_sq": np.add.reduceat(np.where(fe, e * e, 0.0), starts, axis=0),
            "tau_max": np.maximum.reduceat(np.where(np.isfinite(tau), np.abs(tau), -np.inf), starts, axis=0),
            "q_min": np.minimum.reduceat(np.where(np.isfinite(q), q, np.inf), starts, axis=0),
            "q_max": np.maximum.reduceat(np.where(np.isfinite(q), q, -np.inf), starts, axis=0),
        }
        # nominal period: the smallest stamp step seen (a run's duration counts it once)
        if n >= 2:
            d = np.diff(ns)
            d = d[d > 0]
            if d.size:
                p = int(d.min())
                self.period_ns = p if not self.period_ns else min(self.period_ns, p)
        for k in range(starts.size):
            lab = int(label[starts[k]])
            if self.current is not None and self.current[0] == lab:
                self.current[1].merge_row(red, k)
                continue
            self._close()
            seg = _SegStats(self.joints)
            seg.segments = 1
            seg.merge_row(red, k)
            self.current = (lab, seg)
            self.count += 1

    def _close(self) -> None:
        if self.current is None:
            return
        lab, seg = self.current
        seg.duration_ns = seg.end_ns - seg.start_ns + self.period_ns
        total = self.by_label.setdefault(lab, _SegStats(self.joints))
        total.merge(seg)
        if len(self.closed) < self.cap:
            self.closed.append((lab, seg))
        else:
            self.truncated = True
        self.current = None

    def result(self, joints: Sequence[str], origin_ns: int) -> dict[str, Any]:
        self._close()

        def row(lab: int, s: _SegStats) -> dict[str, Any]:
            return {
                "label": self.labels.names[lab],
                "start_s": (s.start_ns - origin_ns) * 1e-9,
                "end_s": (s.end_ns - origin_ns) * 1e-9,
                "duration_s": s.duration_ns * 1e-9,
                "samples": s.samples,
                "segments": s.segments,
                "per_joint": s.per_joint(joints),
            }

        return {
            "source": SEGMENT_KINDS[self.kind],
            "count": self.count,
            "truncated": self.truncated,
            "segments": [row(lab, s) for lab, s in self.closed],
            "by_label": {self.labels.names[lab]: row(lab, s) for lab, s in sorted(self.by_label.items())},
        }


# ---------------------------------------------------------------------------
# the analyzer
# ---------------------------------------------------------------------------
def _stats_dict(s: RunningStats, unit: str) -> dict[str, Any] | None:
    if s.n == 0:
        return None
    return {f"peak_{unit}": s.peak, f"rms_{unit}": s.rms, f"mean_{unit}": s.mean,
            f"mean_abs_{unit}": s.mean_abs, "samples": s.n}


class SessionAnalyzer:
    """Feed the streams of one session (``add_*``), then call :meth:`result`.

    Args:
        joint_names: joints of ``/joint_states``, in column order of every
            per-joint array handed in.
        after_s: start of ``mae_after_rad``, from the first timeline sample [s].
        has_reference: the timeline is the state/reference pairs (else every
            state sample).
        has_command: torque indices on the command (else ``JointState.effort``).
        keep_series: keep a thinned copy of the signals (:meth:`series`).
        lag_s: how far behind the newest state stamp a row becomes final.
        series_capacity: rows kept per thinned signal.
        segment_cap: segments listed per kind (totals per label go on).
    """

    def __init__(self, joint_names: Sequence[str], *, after_s: float = 9.0, has_reference: bool = True,
                 has_command: bool = True, keep_series: bool = False, lag_s: float = 1.0,
                 series_capacity: int = 20000, segment_cap: int = 500) -> None:
        self.joints = list(joint_names)
        J = len(self.joints)
        self.after_s = after_s
        self.has_reference = has_reference
        self.has_command = has_command
        self.keep_series = keep_series
        self.lag_ns = int(lag_s * 1e9)
        self.cap = series_capacity
        self._pend = {k: _Pending() for k in ("state", "ref", "cmd", "patient")}
        self._max_state_ns: int | None = None
        self._last_state_ns = np.iinfo(np.int64).min
        self._last_final_wm: int | None = None
        self.origin_ns: int | None = None
        self.first_state_ns: int | None = None
        self.last_timeline_ns: int | None = None
        self.samples = 0
        self.state_samples = 0
        self.late_messages = 0
        self.duplicate_stamps = 0
        self.unmatched = {"ref": 0, "cmd": 0, "patient": 0}
        self.matched = {"ref": 0, "cmd": 0, "patient": 0}
        # tracking and torque on the timeline
        self.err = [RunningStats() for _ in range(J)]
        self.err_after = [RunningStats() for _ in range(J)]
        self.tau = [RunningStats() for _ in range(J)]
        self.tau_rate = [RateMax() for _ in range(J)]
        self.tau_win = [WindowRateMax(0.1) for _ in range(J)]
        # every state sample
        self.q = [RunningStats() for _ in range(J)]
        self.qdot = [RunningStats() for _ in range(J)]
        self.applied = [RunningStats() for _ in range(J)]
        self.work_robot = np.zeros(J)
        self.work_patient = np.zeros(J)
        self._work_patient_n = 0
        self._prev_ns: int | None = None
        # torques on their own samples
        self.cmd_stats = [RunningStats() for _ in range(J)]
        self.patient = [RunningStats() for _ in range(J)]
        self.vol_est = [RunningStats() for _ in range(J)]
        self.robot_inter = [RunningStats() for _ in range(J)]
        # interaction and forces
        self.inter_measured = RunningStats()
        self.inter_static = RunningStats()
        self.inter_vforce = RunningStats()
        self.inter_modes = np.zeros(3, dtype=np.int64)
        self.inter_n = 0
        self.wrench: dict[str, dict[str, Any]] = {}
        # labels and segments
        self.labels = {k: _Labels() for k in SEGMENT_KINDS}
        self.steps = {"mode": StepFunction(), "episode": StepFunction(), "disturbance": StepFunction(),
                      "safety": StepFunction()}
        self.episodes: list[dict[str, Any]] = []
        self._safety_src: dict[str, StepFunction] = {}
        self.segmenters = {k: _Segmenter(k, self.labels[k], J, segment_cap) for k in SEGMENT_KINDS}
        self._kinds_seen: set[str] = set()
        # pstil
        self.rho_max = RunningStats()
        self.pstil_n = 0
        self.pstil_levels = np.zeros(3, dtype=np.int64)
        # safety and diagnostics
        self.safety_n = 0
        self.safety_sources: dict[str, dict[str, Any]] = {}
        self.safety_events: list[dict[str, Any]] = []
        self.safety_events_dropped = 0
        self.diag_n = 0
        self.faults = 0
        self.warnings = 0
        self.diag_by_name: dict[str, dict[str, Any]] = {}
        self.modes: list[dict[str, Any]] = []
        self.plans: list[dict[str, Any]] = []
        # thinned signals for plots
        self._dec: dict[str, Decimator] = {}

    # -- helpers -----------------------------------------------------------
    def _decimate(self, name: str, *cols: NDArray) -> None:
        if self.keep_series:
            self._dec.setdefault(name, Decimator(self.cap)).add(*cols)

    # -- input: the streams ------------------------------------------------
    def add_state(self, ns: NDArray[np.int64], q: NDArray, qdot: NDArray, effort: NDArray) -> None:
        """/joint_states rows: stamps [ns], position [rad], velocity [rad/s], effort [N m], (n, J)."""
        ns = np.asarray(ns, dtype=np.int64)
        if ns.size == 0:
            return
        self._pend["state"].add({"ns": ns, "q": q, "qdot": qdot, "eff": effort})
        top = int(ns.max())
        self._max_state_ns = top if self._max_state_ns is None else max(self._max_state_ns, top)

    def add_reference(self, ns: NDArray[np.int64], qd: NDArray, method: NDArray, repetition: NDArray,
                      plan_id: Sequence[str]) -> None:
        """/rehab/reference rows: desired position [rad] (n, J), method id, repetition, plan id."""
        self._pend["ref"].add({"ns": np.asarray(ns, dtype=np.int64), "qd": qd,
                               "method": np.asarray(method, dtype=np.int64),
                               "rep": np.asarray(repetition, dtype=np.int64), "plan": list(plan_id)})

    def add_command(self, ns: NDArray[np.int64], tau: NDArray, law: Sequence[str]) -> None:
        """/rehab/command rows: commanded joint torque [N m] (n, J) and law name."""
        for j in range(len(self.joints)):
            self.cmd_stats[j].add(tau[:, j])
        self._pend["cmd"].add({"ns": np.asarray(ns, dtype=np.int64), "tau": tau,
                               "law": self.labels["law"].ids(law)})

    def add_patient(self, ns: NDArray[np.int64], tau_p: NDArray) -> None:
        """/rehab/patient/effort rows: the patient's voluntary joint torque [N m] (n, J)."""
        for j in range(len(self.joints)):
            self.patient[j].add(tau_p[:, j])
        self._decimate("patient", np.asarray(ns, dtype=np.int64), tau_p)
        self._pend["patient"].add({"ns": np.asarray(ns, dtype=np.int64), "tau": tau_p})

    def add_interaction(self, ns: NDArray[np.int64], voluntary: NDArray, robot: NDArray, vforce: NDArray,
                        static: NDArray, measured: NDArray, mode: NDArray) -> None:
        """/rehab/interaction rows: estimated voluntary and robot torque [N m] (n, J), voluntary
        force [N] (n, 3), static and measured pressing force [N], assist/resist mode."""
        n = len(ns)
        if n == 0:
            return
        self.inter_n += n
        for j in range(len(self.joints)):
            self.vol_est[j].add(voluntary[:, j])
            self.robot_inter[j].add(robot[:, j])
        fv = np.linalg.norm(vforce, axis=1)
        self.inter_vforce.add(fv)
        self.inter_static.add(static)
        self.inter_measured.add(measured)
        m = np.asarray(mode, dtype=np.int64)
        self.inter_modes += np.bincount(np.clip(m, 0, 2), minlength=3)[:3]
        self._decimate("interaction", np.asarray(ns, dtype=np.int64), voluntary, measured, static, fv)

    def add_wrench(self, topic: str, ns: NDArray[np.int64], force: NDArray, torque: NDArray) -> None:
        """A WrenchStamped topic: force [N] and torque [N m] at the sensor, (n, 3) each."""
        w = self.wrench.setdefault(topic, {"force": RunningStats(), "torque": RunningStats(),
                                           "axes": [RunningStats() for _ in range(3)]})
        fm = np.linalg.norm(force, axis=1)
        w["force"].add(fm)
        w["torque"].add(np.linalg.norm(torque, axis=1))
        for k in range(3):
            w["axes"][k].add(force[:, k])
        self._decimate("wrench:" + topic, np.asarray(ns, dtype=np.int64), fm, force)

    def add_pstil(self, ns: NDArray[np.int64], rho_max: NDArray, level: NDArray) -> None:
        """/rehab/pstil rows: ρ_max in [0, 1] and the disturbance level."""
        ns = np.asarray(ns, dtype=np.int64)
        level = np.asarray(level, dtype=np.int64)
        self.pstil_n += ns.size
        self.rho_max.add(rho_max)
        self.pstil_levels += np.bincount(np.clip(level, 0, 2), minlength=3)[:3]
        names = [PSTIL_LEVELS.get(int(v), str(int(v))) for v in range(3)]
        ids = np.array([self.labels["disturbance"].id(x) for x in names])
        self.steps["disturbance"].add(ns, ids[np.clip(level, 0, 2)])
        self._decimate("pstil", ns, np.asarray(rho_max, dtype=np.float64), level)

    def add_mode(self, ns: int, exercise: str, law: str) -> None:
        """One /rehab/mode message (latched)."""
        label = f"{exercise or '-'} / {law or '-'}"
        self.modes.append({"stamp_ns": int(ns), "exercise": exercise, "law": law})
        self.steps["mode"].add(np.array([ns]), np.array([self.labels["mode"].id(label)]))

    def add_plan(self, ns: int, plan_id: str, exercise: str, method: str, repetitions: int) -> None:
        """One /rehab/plan message (latched)."""
        self.plans.append({"stamp_ns": int(ns), "plan_id": plan_id, "exercise": exercise,
                           "method": method, "repetitions": int(repetitions)})

    def add_episodes(self, episodes: Sequence[dict[str, Any]]) -> None:
        """Disturbance episodes as the plant reports them: ``kind``, ``start_s``, ``duration_s`` (plant time,
        from stamp 0) and whatever else it gives. A repeated identical report is ignored."""
        if list(episodes) == self.episodes or not episodes:
            return
        self.episodes = [dict(e) for e in episodes]
        bounds = sorted({round(float(e["start_s"]) * 1e9) for e in episodes}
                        | {round((float(e["start_s"]) + float(e["duration_s"])) * 1e9) for e in episodes})
        labels = self.labels["episode"]
        t, v = [], []
        for b in bounds:
            active = [str(e["kind"]) for e in episodes
                      if round(float(e["start_s"]) * 1e9) <= b < round((float(e["start_s"]) + float(e["duration_s"]))
                                                                       * 1e9)]
            t.append(b)
            v.append(labels.id("+".join(active) if active else _NO_LABEL["episode"]))
        step = StepFunction()
        step.add(np.array(t, dtype=np.int64), np.array(v, dtype=np.int64))
        self.steps["episode"] = step

    def add_safety(self, ns: int, source: str, state: int, reason: str, latched: bool,
                   counters: dict[str, int], saturated_joints: Sequence[str] = ()) -> None:
        """One /rehab/safety message: its state, reason and cumulative counters."""
        self.safety_n += 1
        src = self.safety_sources.get(source)
        if src is None:
            src = self.safety_sources[source] = {"messages": 0, "state": None, "counters": {},
                                                  "saturated_joints": set()}
        src["messages"] += 1
        for k, v in counters.items():
            src["counters"][k] = max(int(v), src["counters"].get(k, 0))
        src["saturated_joints"].update(saturated_joints)
        if src["state"] != state:
            if src["state"] is not None or state != 0:
                event = {"stamp_ns": int(ns), "source": source,
                         "state": SAFETY_STATES.get(state, str(state)), "reason": reason, "latched": bool(latched)}
                if len(self.safety_events) < 1000:
                    self.safety_events.append(event)
                else:
                    self.safety_events_dropped += 1
            src["state"] = state
        step = self._safety_src.setdefault(source, StepFunction(default=0))
        step.add(np.array([ns]), np.array([state]))

    def add_diagnostics(self, items: Sequence[tuple[int, int, str, str]]) -> None:
        """DiagnosticStatus entries: (stamp [ns], level, name, message)."""
        for ns, level, name, message in items:
            self.diag_n += 1
            if level == DIAG_ERROR:
                self.faults += 1
            elif level == DIAG_WARN:
                self.warnings += 1
            d = self.diag_by_name.get(name)
            if d is None:
                if len(self.diag_by_name) >= 200:
                    continue
                d = self.diag_by_name[name] = {"name": name, "level": level, "count": 0,
                                               "first_ns": int(ns), "message": message}
            d["count"] += 1
            d["level"] = max(d["level"], level)
            d["message"] = message

    # -- finalisation -------------------------------------------------------
    def advance(self) -> None:
        """Finalise the rows the newest state stamp is ``lag_s`` past."""
        if self._max_state_ns is None:
            return
        wm = self._max_state_ns - self.lag_ns
        if self._last_final_wm is not None and wm <= self._last_final_wm:
            return
        self._last_final_wm = wm
        self._finalize(wm)

    def _match(self, key: str, ns: NDArray[np.int64], wm: int | None) -> tuple[NDArray, NDArray, dict | None]:
        """Rows of stream ``key`` with the stamps ``ns``: (index into ns, index into rows, rows)."""
        rows = self._pend[key].take(wm)
        if rows is None:
            return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp), None
        rns, first = _unique_first(rows["ns"])
        _, ia, ib = np.intersect1d(ns, rns, assume_unique=True, return_indices=True)
        self.matched[key] += int(ia.size)
        self.unmatched[key] += int(rows["ns"].size - ia.size)
        return ia, first[ib], rows

    def _safety_labels(self, ns: NDArray[np.int64]) -> NDArray[np.int64]:
        """Label id of the most severe state over the sources at each time (-1: none yet)."""
        severity = np.array([_SAFETY_SEVERITY[k] for k in range(5)])
        worst = np.full(ns.shape, -1, dtype=np.int64)
        rank = np.full(ns.shape, -1, dtype=np.int64)
        for step in self._safety_src.values():
            state = np.clip(step.at(ns), 0, 4)
            r = severity[state]
            better = r > rank
            worst[better] = state[better]
            rank[better] = r[better]
        names = self.labels["safety"]
        ids = np.array([names.id(SAFETY_STATES[k]) for k in range(5)])
        return np.where(worst >= 0, ids[np.clip(worst, 0, 4)], -1)

    def _finalize(self, wm: int | None) -> None:
        st = self._pend["state"].take(wm)
        if st is None:
            return
        ns_all = st["ns"]
        ns, first = _unique_first(ns_all)
        self.duplicate_stamps += int(ns_all.size - ns.size)
        fresh = ns > self._last_state_ns
        self.late_messages += int((~fresh).sum())
        ns, first = ns[fresh], first[fresh]
        if ns.size == 0:
            for key in ("ref", "cmd", "patient"):
                self._match(key, ns, wm)
            return
        self._last_state_ns = int(ns[-1])
        J = len(self.joints)
        n = ns.size
        q, qdot, eff = st["q"][first], st["qdot"][first], st["eff"][first]
        if self.first_state_ns is None:
            self.first_state_ns = int(ns[0])
        self.state_samples += n

        # every state sample: ROM, velocity, applied torque, work
        dt = np.diff(np.concatenate(([self._prev_ns if self._prev_ns is not None else ns[0]], ns))) * 1e-9
        self._prev_ns = int(ns[-1])
        for j in range(J):
            self.q[j].add(q[:, j])
            self.qdot[j].add(qdot[:, j])
            self.applied[j].add(eff[:, j])
        p_robot = eff * qdot
        self.work_robot += np.nansum(p_robot * dt[:, None], axis=0)

        # partners with the same stamps
        qd = np.full((n, J), np.nan)
        method = np.full(n, -1, dtype=np.int64)
        rep_label = np.full(n, -1, dtype=np.int64)
        ia, ib, ref = self._match("ref", ns, wm)
        paired = np.zeros(n, dtype=bool)
        if ref is not None and ia.size:
            qd[ia] = ref["qd"][ib]
            method[ia] = ref["method"][ib]
            paired[ia] = True
            reps = self.labels["repetition"]
            plan = ref["plan"]
            rep = ref["rep"]
            rep_label[ia] = [reps.id(f"{plan[i] or 'plan'} #{int(rep[i])}") for i in ib]
        tau_cmd = np.full((n, J), np.nan)
        law = np.full(n, -1, dtype=np.int64)
        ia, ib, cmd = self._match("cmd", ns, wm)
        if cmd is not None and ia.size:
            tau_cmd[ia] = cmd["tau"][ib]
            law[ia] = cmd["law"][ib]
        ia, ib, pat = self._match("patient", ns, wm)
        if pat is not None and ia.size:
            tau_p = np.full((n, J), np.nan)
            tau_p[ia] = pat["tau"][ib]
            self.work_patient += np.nansum(tau_p * qdot * dt[:, None], axis=0)
            self._work_patient_n += int(ia.size)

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
        tau = (tau_cmd if self.has_command else eff)[tl]
        after = t >= self.after_s
        for j in range(J):
            self.err[j].add(e[:, j])
            if after.any():
                self.err_after[j].add(e[after, j])
            self.tau[j].add(tau[:, j])
            self.tau_rate[j].add(t, tau[:, j])
            self.tau_win[j].add(t, tau[:, j])

        # segments
        qt = q[tl]
        kinds: dict[str, NDArray[np.int64]] = {}
        if self.has_reference:
            mnames = self.labels["method"]
            mids = np.array([mnames.id(METHOD_NAMES.get(m, str(m))) for m in range(7)])
            mt = method[tl]
            kinds["method"] = np.where((mt >= 0) & (mt < 7), mids[np.clip(mt, 0, 6)], -1)
            kinds["repetition"] = rep_label[tl]
        if self.has_command:
            kinds["law"] = law[tl]
        if self.steps["mode"]:
            kinds["mode"] = self.steps["mode"].at(t_ns)
        if self.steps["episode"]:
            ep = self.steps["episode"].at(t_ns)
            kinds["episode"] = np.where(ep >= 0, ep, self.labels["episode"].id(_NO_LABEL["episode"]))
        if self.steps["disturbance"]:
            kinds["disturbance"] = self.steps["disturbance"].at(t_ns)
            self.steps["disturbance"].prune(int(t_ns[-1]))
        if self._safety_src:
            kinds["safety"] = self._safety_labels(t_ns)
            for step in self._safety_src.values():
                step.prune(int(t_ns[-1]))
        for kind, lab in kinds.items():
            unknown = lab < 0
            if unknown.any():
                lab = lab.copy()
                lab[unknown] = self.labels[kind].id(_NO_LABEL[kind])
            self._kinds_seen.add(kind)
            self.segmenters[kind].add(lab, t_ns, e, tau, qt)

        self._decimate("timeline", t_ns, qt, qd[tl], tau, eff[tl], method[tl])

    # -- output ---------------------------------------------------------------
    def finish(self) -> None:
        """Finalise every row still waiting (end of the bag)."""
        self._finalize(None)

    def per_joint(self) -> dict[str, dict[str, float | None]]:
        """The foundation's indices per joint, plus ROM and torque figures."""
        out = {}
        for j, name in enumerate(self.joints):
            err, tau = self.err[j], self.tau[j]
            out[name] = {
                "mae_rad": err.peak,
                "sae_rad": err.sum_abs if err.n else None,
                "rms_rad": err.rms,
                "mae_after_rad": self.err_after[j].peak,
                "mat_nm": tau.peak,
                "mart_nm_s": self.tau_rate[j].result,
                "mart_0p1s_nm_s": self.tau_win[j].result,
                "rom_min_rad": self.q[j].min if self.q[j].n else None,
                "rom_max_rad": self.q[j].max if self.q[j].n else None,
                "rom_rad": (self.q[j].max - self.q[j].min) if self.q[j].n else None,
                "velocity_peak_rad_s": self.qdot[j].peak,
                "robot_torque_rms_nm": tau.rms,
                "patient_torque_peak_nm": self.patient[j].peak,
                "patient_torque_rms_nm": self.patient[j].rms,
            }
        return out

    def torques(self) -> dict[str, dict[str, Any]]:
        """Robot and patient torque statistics and work per joint."""
        out = {}
        for j, name in enumerate(self.joints):
            out[name] = {
                "command": _stats_dict(self.cmd_stats[j], "nm"),
                "applied": _stats_dict(self.applied[j], "nm"),
                "robot_interaction": _stats_dict(self.robot_inter[j], "nm"),
                "patient": _stats_dict(self.patient[j], "nm"),
                "patient_estimated": _stats_dict(self.vol_est[j], "nm"),
                "robot_work_j": float(self.work_robot[j]) if self.applied[j].n else None,
                "patient_work_j": float(self.work_patient[j]) if self._work_patient_n else None,
            }
        return out

    def forces(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for topic, w in sorted(self.wrench.items()):
            f, m = w["force"], w["torque"]
            out[topic] = {
                "samples": f.n,
                "force_peak_n": f.peak,
                "force_mean_n": f.mean,
                "force_rms_n": f.rms,
                "force_axis_peak_n": [a.peak for a in w["axes"]],
                "torque_peak_nm": m.peak,
                "torque_mean_nm": m.mean,
            }
        return out

    def interaction(self) -> dict[str, Any] | None:
        if not self.inter_n:
            return None
        total = int(self.inter_modes.sum()) or 1
        return {
            "samples": self.inter_n,
            "measured_force_peak_n": self.inter_measured.peak,
            "measured_force_mean_n": self.inter_measured.mean,
            "static_force_mean_n": self.inter_static.mean,
            "voluntary_force_peak_n": self.inter_vforce.peak,
            "voluntary_force_mean_n": self.inter_vforce.mean,
            "share": {INTERACTION_MODES[k]: float(self.inter_modes[k]) / total for k in range(3)},
        }

    def safety(self, origin_ns: int) -> dict[str, Any] | None:
        if not self.safety_n:
            return None
        keys = ("deadline_misses", "lockstep_timeouts", "rejected_commands", "saturations")
        totals = {k: sum(s["counters"].get(k, 0) for s in self.safety_sources.values()) for k in keys}
        events = []
        for e in self.safety_events:
            item = {k: v for k, v in e.items() if k != "stamp_ns"}
            item["t_s"] = (e["stamp_ns"] - origin_ns) * 1e-9
            events.append(item)
        return {
            "messages": self.safety_n,
            **totals,
            "sources": {name: {"messages": s["messages"],
                               "final_state": SAFETY_STATES.get(s["state"], str(s["state"])),
                               **{k: s["counters"].get(k, 0) for k in keys},
                               "saturated_joints": sorted(s["saturated_joints"])}
                        for name, s in sorted(self.safety_sources.items())},
            "events": events,
            "events_dropped": self.safety_events_dropped,
            "estops": sum(1 for e in events if e["state"] == "estop"),
            "safe_holds": sum(1 for e in events if e["state"] == "safe_hold"),
        }

    def diagnostics(self, origin_ns: int) -> dict[str, Any]:
        items = sorted(self.diag_by_name.values(), key=lambda d: (-d["level"], d["first_ns"]))
        return {
            "messages": self.diag_n,
            "errors": self.faults,
            "warnings": self.warnings,
            "by_name": [{"name": d["name"], "level": d["level"], "count": d["count"],
                         "first_s": (d["first_ns"] - origin_ns) * 1e-9, "message": d["message"]}
                        for d in items],
        }

    def segments(self, origin_ns: int) -> dict[str, Any]:
        return {k: self.segmenters[k].result(self.joints, origin_ns)
                for k in SEGMENT_KINDS if k in self._kinds_seen}

    def pstil(self) -> dict[str, Any] | None:
        if not self.pstil_n:
            return None
        return {"samples": self.pstil_n, "rho_max_peak": self.rho_max.peak, "rho_max_mean": self.rho_max.mean,
                "share": {PSTIL_LEVELS[k]: float(self.pstil_levels[k]) / self.pstil_n for k in range(3)}}

    def series(self) -> dict[str, dict[str, NDArray]]:
        """The thinned signals (``keep_series``), times in s from the timeline's start.

        Keys: ``timeline`` (t, q, qd, tau, effort, method), ``patient`` (t,
        tau), ``interaction`` (t, voluntary, measured, static, vforce),
        ``pstil`` (t, rho_max, level), ``wrench:<topic>`` (t, magnitude, force).
        """
        origin = self.origin_ns if self.origin_ns is not None else (self.first_state_ns or 0)
        names = {
            "timeline": ("t", "q", "qd", "tau", "effort", "method"),
            "patient": ("t", "tau"),
            "interaction": ("t", "voluntary", "measured", "static", "vforce"),
            "pstil": ("t", "rho_max", "level"),
        }
        out: dict[str, dict[str, NDArray]] = {}
        for key, dec in self._dec.items():
            cols = dec.columns()
            if not cols:
                continue
            labels = names.get(key, ("t", "magnitude", "force"))
            d = dict(zip(labels, cols, strict=False))
            d["t"] = (d["t"] - origin) * 1e-9
            d["stride"] = np.array(dec.stride)
            out[key] = d
        return out

    def label_runs(self) -> dict[str, list[tuple[float, float, str]]]:
        """(start [s], end [s], label) of every listed segment per kind, for timelines."""
        origin = self.origin_ns or 0
        out = {}
        for kind in SEGMENT_KINDS:
            if kind not in self._kinds_seen:
                continue
            seg = self.segmenters[kind]
            seg._close()
            out[kind] = [((s.start_ns - origin) * 1e-9, (s.start_ns + s.duration_ns - origin) * 1e-9,
                          self.labels[kind].names[lab]) for lab, s in seg.closed]
        return out
