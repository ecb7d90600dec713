"""The hmi's messages from the engine's plain values: the controller mode
(rehab_msgs/ControlMode), the exercise plan (ExercisePlan), the reference
(Reference), the StartExercise request a client sends, and the QoS of the
session results. No node: the hmi node publishes them, its clients (the web
screen, the CLI) build requests and read results.
"""
from __future__ import annotations

from typing import Any

from rclpy.qos import QoSProfile
from trajectory_msgs.msg import JointTrajectoryPoint

from rehab_contracts.codes import METHOD_NAMES, Method
from rehab_contracts.stamps import ns_to_stamp
from rehab_hmi.core.exercise_plan import ExerciseRequest, ExerciseSpec, ModeSpec
from rehab_hmi.core.exercises.phases import Reference as JointReference
from rehab_hmi.core.rules import JOINTS
from rehab_msgs.msg import ControlMode, ExercisePlan, PatientProfile, Reference
from rehab_msgs.srv import StartExercise

RESULTS_QOS = QoSProfile(depth=10)   # /rehab/results: reliable, volatile (the exercises that end while one listens)


def start_request(prof, req: ExerciseRequest) -> StartExercise.Request:
    """The /rehab/hmi/start_exercise request for a patient (core.profile.Profile) and an exercise (its
    duration_s is the node's parameter: the service has no field for it)."""
    return StartExercise.Request(
        patient=PatientProfile(patient_id=prof.patient_id, mass_kg=float(prof.mass_kg), height_m=float(prof.height_m),
                               age_years=float(prof.age_years), thigh_length_m=float(prof.thigh_length_m),
                               calf_length_m=float(prof.calf_length_m), side=prof.side,
                               muscle_tone=int(prof.muscle_tone)),
        exercise=req.exercise, level=req.level or "", rom_deg=[float(x) for x in req.rom_deg],
        speed_deg_s=float(req.speed_deg_s), repetitions=int(req.repetitions), load_kg=float(req.load_kg),
        movement=req.movement)


def start_fields(request: StartExercise.Request) -> tuple[dict[str, Any], dict[str, Any]]:
    """The patient's and the exercise's fields of a StartExercise request, by their settings' names
    (rehab_hmi.core.settings.start_settings checks and merges them)."""
    pr = request.patient
    patient = {"patient_id": pr.patient_id, "mass_kg": pr.mass_kg, "height_m": pr.height_m, "age_years": pr.age_years,
               "thigh_length_m": pr.thigh_length_m, "calf_length_m": pr.calf_length_m, "side": pr.side,
               "muscle_tone": int(pr.muscle_tone)}
    exercise = {"exercise": request.exercise, "movement": request.movement, "level": request.level,
                "rom_deg": list(request.rom_deg), "speed_deg_s": request.speed_deg_s,
                "repetitions": int(request.repetitions), "load_kg": request.load_kg}
    return patient, exercise


def mode_message(mode: ModeSpec, stamp_ns: int, wrench_topic: str) -> ControlMode:
    """The controller mode: law, gains, impedance and the law's parameters."""
    m = ControlMode()
    m.header.stamp = ns_to_stamp(stamp_ns)
    m.exercise = mode.exercise
    m.law = mode.law
    m.joint_names = list(JOINTS)
    m.kp, m.ki, m.kv = ([float(x) for x in v] for v in (mode.kp, mode.ki, mode.kv))
    m.impedance_mass = [float(x) for x in mode.impedance_mass]
    m.impedance_damping = [float(x) for x in mode.impedance_damping]
    m.impedance_stiffness = [float(x) for x in mode.impedance_stiffness]
    m.wrench_topic = wrench_topic
    m.interaction = ControlMode.INTERACTION_NONE
    m.parameter_names = list(mode.params)
    m.parameter_values = [float(v) for v in mode.params.values()]
    return m


def plan_message(spec: ExerciseSpec, rules_version: int) -> ExercisePlan:
    """The exercise plan: an LSPB start -> end -> start, repetitions times, in the ROM, and its limits."""
    msg = ExercisePlan()
    msg.plan_id = f"{spec.profile.patient_id}:{spec.exercise}:{spec.movement}"
    msg.exercise = spec.exercise
    msg.method = METHOD_NAMES[Method.LSPB]
    msg.joint_names = list(JOINTS)
    pose = spec.start_pose()
    pts = [spec.rom[0]] + [spec.rom[1], spec.rom[0]] * spec.repetitions
    for a in pts:
        q = list(pose)
        q[spec.j] = a
        msg.waypoints.append(JointTrajectoryPoint(positions=[float(x) for x in q]))
    msg.speed = float(spec.speed)
    msg.repetitions = int(spec.repetitions)
    lo, hi = sorted(spec.rom)
    msg.rom_min = [float(pose[i]) if i != spec.j else lo for i in range(len(JOINTS))]
    msg.rom_max = [float(pose[i]) if i != spec.j else hi for i in range(len(JOINTS))]
    msg.load_kg = float(spec.load_kg)
    extra = {"load_force_n": spec.load_force_n, "load_torque_nm": spec.load_torque_nm,
             "force_limit_n": spec.force_limit_n, "speed_limit_rad_s": spec.speed_limit,
             "rules_version": float(rules_version)}
    msg.parameter_names = list(extra)
    msg.parameter_values = [float(v) for v in extra.values()]
    return msg


def reference_message(k: int, stamp_ns: int, ref: JointReference, position_control: bool, plan_id: str,
                      repetition: int) -> Reference:
    """The reference of step k: LSPB under position control (pid_gravity), else a hold."""
    m = Reference()
    m.header.stamp = ns_to_stamp(stamp_ns)
    m.step = k
    m.name = list(JOINTS)
    m.position = [float(x) for x in ref[0]]
    m.velocity = [float(x) for x in ref[1]]
    m.acceleration = [float(x) for x in ref[2]]
    m.method = Reference.METHOD_LSPB if position_control else Reference.METHOD_HOLD
    m.plan_id = plan_id
    m.repetition = repetition
    return m
