"""The exercises see the session only through ExerciseSetup and
SessionControl (rehab_hmi.core.exercises.context): no exercise module imports
the session, and an exercise runs against any object with those ten members."""
from __future__ import annotations

import ast
from dataclasses import dataclass, field
from pathlib import Path

from hmi_helpers import subject

import rehab_hmi.core.exercises as exercises_pkg
from rehab_hmi.core.exercise_plan import ExerciseRequest, ModeSpec, plan_exercise
from rehab_hmi.core.exercises import EXERCISES, ExerciseSetup, Phase, SessionControl
from rehab_hmi.core.rules import load_rules

PACKAGE = Path(exercises_pkg.__file__).parent


def imported_modules(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return out


def test_no_exercise_module_imports_the_session():
    files = sorted(PACKAGE.glob("*.py"))
    assert len(files) >= 10
    for path in files:
        mods = imported_modules(path)
        assert not any(m.startswith("rehab_hmi.core.exercise_session") for m in mods), path.name
        assert "ExerciseSession" not in path.read_text().replace("rehab_hmi.core.exercise_session", ""), path.name


@dataclass
class Recorder:
    """A SessionControl that only records what the exercise does."""

    t0: float = 0.0
    phase: Phase = Phase.IDLE
    phase_t: float = 0.0
    reps: int = 0
    finished: bool = False
    entered: list[Phase] = field(default_factory=list)
    modes: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    outcome: str = ""

    def enter(self, phase: Phase, t: float) -> None:
        self.phase, self.phase_t = phase, t
        self.entered.append(phase)

    def set_mode(self, mode: ModeSpec, t: float) -> ModeSpec:
        self.modes.append(mode.phase)
        return mode

    def set_reps(self, n: int) -> None:
        self.reps = n

    def note(self, text: str) -> None:
        self.notes.append(text)

    def finish(self, outcome: str, reason: str = "") -> None:
        self.finished, self.outcome = True, outcome


def test_an_exercise_runs_against_the_narrow_interface_alone():
    """Passive, two repetitions, a limb that follows the reference: the exercise enters its phase,
    counts both repetitions and completes, seeing nothing but the setup and the recorder."""
    spec = plan_exercise(load_rules(), subject(0), ExerciseRequest("passive", "knee_flexion", rom_deg=(20.0, 60.0),
                                                                   speed_deg_s=40.0, repetitions=2))
    setup, session = ExerciseSetup.of(spec, 0.001), Recorder()
    control: SessionControl = session
    ex = EXERCISES["passive"](setup, control)
    mode = ex.start(0.0, spec.rom[0])
    assert mode.law == "pid_gravity" and session.entered == [Phase.MOVING]
    k, qj, seen = 0, spec.rom[0], []
    while not session.finished and k < 60_000:
        k += 1
        ref, _ = ex.step(k * setup.dt, qj, 0.0, 0.0)
        qj = float(ref[0][spec.j])
        seen.append(qj)
        assert all(ref[0][i] == setup.hold[i] for i in range(len(setup.hold)) if i != spec.j)   # others held
    assert session.outcome == "completed" and session.reps == 2
    lo, hi = sorted(spec.rom)
    assert lo - 1e-9 <= min(seen) and max(seen) <= hi + 1e-9 and max(seen) > hi - 1e-3   # the ROM, reached


def test_a_bad_stored_teaching_is_refused_with_the_reason():
    import math

    import pytest

    from rehab_hmi.core.exercises.taught import check_teaching

    good = {"t": [0.0, 1.0], "q_deg": [30.0, 40.0], "f_n": [0.0, 5.0]}
    check_teaching(good, 5.0)
    for bad, why in (({**good, "q_deg": [30.0, math.nan]}, "q_deg"), ({**good, "t": [1.0, 0.0]}, "increase"),
                     ({"t": [0.0], "q_deg": [1.0]}, "f_n"), ({**good, "f_n": [0.0]}, "one length"),
                     ({**good, "t": "abc"}, "t"), ([1, 2], "JSON object")):
        with pytest.raises(ValueError, match=why):
            check_teaching(bad)
    for force in (math.inf, -1.0, "9"):
        with pytest.raises(ValueError, match="max_force_n"):
            check_teaching(good, force)
