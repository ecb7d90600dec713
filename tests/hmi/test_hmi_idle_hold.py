"""The hmi node of the therapist's screen, launch-free: with `idle_hold` it holds the limb until an exercise
comes through /rehab/hmi/start_exercise, takes the therapist's pause and stop, publishes each exercise's
results, and runs several exercises one after another without a restart."""
from __future__ import annotations

import json

from std_msgs.msg import String
from test_hmi_node import D, start

from rehab_contracts.topics import HMI_PAUSE_SERVICE, HMI_RESET_SERVICE, HMI_STOP_SERVICE, RESULTS, START_SERVICE
from rehab_hmi.core.exercise_plan import ExerciseRequest
from rehab_hmi.core.profile import make_profile
from rehab_hmi.core.rules import JOINTS
from rehab_hmi.hmi_messages import RESULTS_QOS, start_request
from rehab_msgs.srv import StartExercise, StopReset

K = JOINTS.index("knee_flexion")
Q0 = [2 * D, 40 * D, 20 * D]


def call(harness, client, request):
    assert client.wait_for_service(5)
    fut = client.call_async(request)
    assert harness.spin_until(fut.done, 5)
    return fut.result()


def test_idle_hold_then_exercises_through_the_service_pause_stop_and_results(harness):
    node, g = start(harness, muscle_tone=0, idle_hold=True)
    results = []
    g.node.create_subscription(String, RESULTS, lambda m: results.append(json.loads(m.data)), RESULTS_QOS)
    assert harness.spin_until(lambda: node.model is not None, 10)
    for k in range(3):                               # no exercise: the reference is where the limb is
        g.send(k, Q0)
        assert harness.spin_until(lambda k=k: k + 1 in g.refs, 5), k
    assert 0 in g.refs and g.refs[3].position[K] == Q0[K] and not g.modes
    prof = make_profile(mass_kg=80, height_m=1.8, age_years=23, muscle_tone=0, calf_length_m=0.55, patient_id="S2")
    start_cli = g.node.create_client(StartExercise, START_SERVICE)
    r = call(harness, start_cli, start_request(prof, ExerciseRequest("passive", "knee_flexion", rom_deg=(20.0, 80.0),
                                                                      speed_deg_s=20.0, repetitions=1)))
    assert r.accepted, r.reason
    assert harness.spin_until(lambda: g.tares == 1 and node.tared, 5)
    k = 3
    for _ in range(200):                             # the exercise goes on from the same step stream
        g.send(k, [Q0[0], Q0[1], g.refs[k].position[K]])
        assert harness.spin_until(lambda k=k: k + 1 in g.refs, 5), k
        k += 1
    assert g.modes and g.modes[-1].exercise == "passive" and g.refs[k].position[K] > Q0[K]
    assert g.refs[k].plan_id.startswith("passive:")
    pause = g.node.create_client(StopReset, HMI_PAUSE_SERVICE)
    stop = g.node.create_client(StopReset, HMI_STOP_SERVICE)
    r = call(harness, pause, StopReset.Request(requester="therapist:anna", reason="a break"))
    assert r.success and "category 2" in r.message
    assert node.session.supervisor.stop.category == 2 and node.session.supervisor.stop.event == "therapist_pause"
    r = call(harness, stop, StopReset.Request(requester="therapist:anna"))
    assert not r.success and "latched" in r.message
    for _ in range(600):                             # the controlled stop (0.3 s) and its settling, held
        g.send(k, [Q0[0], Q0[1], g.refs[k].position[K]])
        assert harness.spin_until(lambda k=k: k + 1 in g.refs, 5), k
        k += 1
    assert harness.spin_until(lambda: results, 5)
    assert results[-1]["outcome"] == "stopped" and "therapist_pause" in results[-1]["reason"]
    assert abs(g.refs[k].velocity[K]) < 1e-9       # held where it stopped
    # a second exercise in the same graph, after the therapist's reset; the step stream goes on
    assert call(harness, g.node.create_client(StopReset, HMI_RESET_SERVICE),
                StopReset.Request(requester="therapist:anna")).success
    r = call(harness, start_cli, start_request(prof, ExerciseRequest("passive", "knee_flexion", rom_deg=(20.0, 70.0),
                                                                      speed_deg_s=20.0, repetitions=1)))
    assert r.accepted, r.reason
    for _ in range(50):
        g.send(k, [Q0[0], Q0[1], g.refs[k].position[K]])
        assert harness.spin_until(lambda k=k: k + 1 in g.refs, 5), k
        k += 1
    assert node.session.spec.rom[1] == 70 * D and g.refs[k].plan_id.startswith("passive:")
    assert not node.session.supervisor.stopped
    r = call(harness, stop, StopReset.Request(requester="therapist:anna"))
    assert r.success and node.session.supervisor.stop.category == 1
