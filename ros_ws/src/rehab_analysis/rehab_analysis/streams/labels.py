"""The label of every timeline sample, per segment kind, from the streams that carry it.

Labels are strings kept as small integer ids (:class:`Labels`). Per-sample
labels (interpolation method, repetition, controller law) come with the
reference and the command; latched or sparse ones (exercise mode, the
plant's disturbance episodes, PSTIL level, safety state) are step functions
of time (:class:`~rehab_analysis.step_function.StepFunction`) evaluated at
the samples' stamps. A sample a kind has no label for gets that kind's
:data:`NO_LABEL`.
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rehab_analysis.step_function import StepFunction
from rehab_contracts.codes import METHOD_NAMES, PSTIL_LEVELS, SAFETY_STATES

__all__ = ["NO_LABEL", "SEGMENT_KINDS", "Labels", "SessionLabels"]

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

#: label of timeline samples a kind has no label for
NO_LABEL = {
    "method": "(no reference)",
    "repetition": "(no reference)",
    "law": "(no command)",
    "mode": "(before the first mode)",
    "episode": "undisturbed",
    "disturbance": "(before the first PSTIL state)",
    "safety": "(before the first status)",
}

#: most severe first, for the safety label of several sources
_SAFETY_SEVERITY = {2: 5, 1: 4, 3: 3, 0: 1, 4: 0}
_N_METHODS = 7


class Labels:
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


class SessionLabels:
    """The labelling streams of a session and the records they leave (modes, plans, episodes)."""

    def __init__(self) -> None:
        self.labels = {k: Labels() for k in SEGMENT_KINDS}
        self.steps = {"mode": StepFunction(), "episode": StepFunction(), "disturbance": StepFunction()}
        self.safety_sources: dict[str, StepFunction] = {}
        self.episodes: list[dict[str, Any]] = []
        self.modes: list[dict[str, Any]] = []
        self.plans: list[dict[str, Any]] = []

    # -- the labelling streams ---------------------------------------------
    def law_ids(self, law: Sequence[str]) -> NDArray[np.int64]:
        return self.labels["law"].ids(law)

    def repetition_ids(self, plan: Sequence[str], rep: NDArray[np.int64]) -> list[int]:
        reps = self.labels["repetition"]
        return [reps.id(f"{p or 'plan'} #{int(r)}") for p, r in zip(plan, rep, strict=True)]

    def add_disturbance(self, ns: NDArray[np.int64], level: NDArray[np.int64]) -> None:
        """PSTIL levels at their stamps."""
        names = [PSTIL_LEVELS.get(int(v), str(int(v))) for v in range(3)]
        ids = np.array([self.labels["disturbance"].id(x) for x in names])
        self.steps["disturbance"].add(ns, ids[np.clip(level, 0, 2)])

    def add_mode(self, ns: int, exercise: str, law: str) -> None:
        """One /rehab/mode message (latched)."""
        self.modes.append({"stamp_ns": int(ns), "exercise": exercise, "law": law})
        label = f"{exercise or '-'} / {law or '-'}"
        self.steps["mode"].add(np.array([ns]), np.array([self.labels["mode"].id(label)]))

    def add_plan(self, ns: int, plan_id: str, exercise: str, method: str, repetitions: int) -> None:
        """One /rehab/plan message (latched): recorded, it labels nothing."""
        self.plans.append({"stamp_ns": int(ns), "plan_id": plan_id, "exercise": exercise,
                           "method": method, "repetitions": int(repetitions)})

    def add_episodes(self, episodes: Sequence[dict[str, Any]]) -> None:
        """Disturbance episodes as the plant reports them: ``kind``, ``start_s``, ``duration_s`` (plant
        time, from stamp 0) and whatever else it gives. A repeated identical report is ignored."""
        if list(episodes) == self.episodes or not episodes:
            return
        self.episodes = [dict(e) for e in episodes]
        spans = [(round(float(e["start_s"]) * 1e9), round((float(e["start_s"]) + float(e["duration_s"])) * 1e9),
                  str(e["kind"])) for e in episodes]
        bounds = sorted({a for a, _, _ in spans} | {b for _, b, _ in spans})
        labels = self.labels["episode"]
        values = []
        for b in bounds:
            active = [kind for a, end, kind in spans if a <= b < end]
            values.append(labels.id("+".join(active) if active else NO_LABEL["episode"]))
        step = StepFunction()
        step.add(np.array(bounds, dtype=np.int64), np.array(values, dtype=np.int64))
        self.steps["episode"] = step

    def add_safety_state(self, ns: int, source: str, state: int) -> None:
        step = self.safety_sources.setdefault(source, StepFunction(default=0))
        step.add(np.array([ns]), np.array([state]))

    # -- labelling the timeline --------------------------------------------
    def _safety(self, ns: NDArray[np.int64]) -> NDArray[np.int64]:
        """Label id of the most severe state over the sources at each time (-1: none yet)."""
        severity = np.array([_SAFETY_SEVERITY[k] for k in range(5)])
        worst = np.full(ns.shape, -1, dtype=np.int64)
        rank = np.full(ns.shape, -1, dtype=np.int64)
        for step in self.safety_sources.values():
            state = np.clip(step.at(ns), 0, 4)
            r = severity[state]
            better = r > rank
            worst[better] = state[better]
            rank[better] = r[better]
        names = self.labels["safety"]
        ids = np.array([names.id(SAFETY_STATES[k]) for k in range(5)])
        return np.where(worst >= 0, ids[np.clip(worst, 0, 4)], -1)

    def timeline(self, t_ns: NDArray[np.int64], method: NDArray[np.int64] | None,
                 repetition: NDArray[np.int64] | None, law: NDArray[np.int64] | None) -> dict[str, NDArray[np.int64]]:
        """Label ids of the final timeline samples at ``t_ns`` per kind the session has (None: no such
        stream); sparse streams forget the change points these samples no longer need."""
        kinds: dict[str, NDArray[np.int64]] = {}
        if method is not None:
            mnames = self.labels["method"]
            mids = np.array([mnames.id(METHOD_NAMES.get(m, str(m))) for m in range(_N_METHODS)])
            ok = (method >= 0) & (method < _N_METHODS)
            kinds["method"] = np.where(ok, mids[np.clip(method, 0, _N_METHODS - 1)], -1)
        if repetition is not None:
            kinds["repetition"] = repetition
        if law is not None:
            kinds["law"] = law
        if self.steps["mode"]:
            kinds["mode"] = self.steps["mode"].at(t_ns)
        if self.steps["episode"]:
            ep = self.steps["episode"].at(t_ns)
            kinds["episode"] = np.where(ep >= 0, ep, self.labels["episode"].id(NO_LABEL["episode"]))
        if self.steps["disturbance"]:
            kinds["disturbance"] = self.steps["disturbance"].at(t_ns)
            self.steps["disturbance"].prune(int(t_ns[-1]))
        if self.safety_sources:
            kinds["safety"] = self._safety(t_ns)
            for step in self.safety_sources.values():
                step.prune(int(t_ns[-1]))
        for kind, lab in kinds.items():
            unknown = lab < 0
            if unknown.any():
                lab = lab.copy()
                lab[unknown] = self.labels[kind].id(NO_LABEL[kind])
                kinds[kind] = lab
        return kinds
