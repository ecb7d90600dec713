"""The HMI's exercises (akdogan2011 section 5), one class each, by the rules'
exercise name: ``EXERCISES[name](session)`` (the session in
:mod:`rehab_hmi.core.exercise_session` builds it)."""
from rehab_hmi.core.exercises.active_assistive import ActiveAssistiveExercise
from rehab_hmi.core.exercises.base import Exercise, Phase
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

__all__ = ["EXERCISES", "Exercise", "Phase", "PassiveExercise", "ActiveExercise", "ActiveAssistiveExercise",
           "IsometricExercise", "IsotonicExercise", "IsokineticExercise", "TeachExercise", "ReplayExercise",
           "ReactiveExercise"]
