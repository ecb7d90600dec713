"""The HMI's exercises (akdogan2011 section 5), one class each, by the rules'
exercise name: ``EXERCISES[name](setup, session)``. The session in
:mod:`rehab_hmi.core.exercise_session` builds it and hands it only an
:class:`ExerciseSetup` and itself as a :class:`SessionControl`
(:mod:`.context`): the exercises never import the session."""
from rehab_hmi.core.exercises.active_assistive import ActiveAssistiveExercise
from rehab_hmi.core.exercises.base import Exercise, Phase
from rehab_hmi.core.exercises.context import ExerciseSetup, SessionControl
from rehab_hmi.core.exercises.free import ActiveExercise, IsokineticExercise, IsotonicExercise
from rehab_hmi.core.exercises.isometric import IsometricExercise
from rehab_hmi.core.exercises.passive import PassiveExercise
from rehab_hmi.core.exercises.reactive import ReactiveExercise
from rehab_hmi.core.exercises.replay import ReplayExercise
from rehab_hmi.core.exercises.teach import TeachExercise

EXERCISES: dict[str, type[Exercise]] = {
    ex.name: ex
    for ex in (PassiveExercise, ActiveExercise, ActiveAssistiveExercise, IsometricExercise, IsotonicExercise,
               IsokineticExercise, TeachExercise, ReplayExercise, ReactiveExercise)
}

__all__ = ["EXERCISES", "Exercise", "ExerciseSetup", "SessionControl", "Phase", "PassiveExercise", "ActiveExercise", "ActiveAssistiveExercise",
           "IsometricExercise", "IsotonicExercise", "IsokineticExercise", "TeachExercise", "ReplayExercise",
           "ReactiveExercise"]
