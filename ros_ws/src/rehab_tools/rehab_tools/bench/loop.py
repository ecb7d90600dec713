"""rehab bench --loop: the loop's figures, measured in one run.

1. Transport: the round trip of a sensor_msgs/JointState between two rclpy
   processes with the graph's loop QoS (this process and the `loop_echo`
   executable), for the EventsExecutor the graph uses and for the
   SingleThreadedExecutor: median and p99 round trip, the rate it allows
   (1 / median) and this process's CPU per round trip.
2. Lockstep: the default node set (plant, controller, interpolator and the
   recorder) for `duration_s` of simulated time; steps per second as a
   real-time factor at 1 kHz and as a fraction of the transport's rate.

Goals (printed, never asserted: the machines are shared and noisy): at
least 1.0x real time, and at least half the transport's rate.
"""
from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def transport_round_trip(steps: int, executor_kind: str, domain_id: int) -> dict:
    import rclpy
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from rehab_contracts.qos import LOOP_QOS
    from rehab_tools.bench.loop_echo import PING, PONG
    from rehab_tools.nodeset import NodeSpec

    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), REHAB_EXECUTOR=executor_kind)
    exe = NodeSpec("loop_echo", "rehab_tools", "loop_echo").executable_path()
    echo = subprocess.Popen([str(exe)], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.environ["ROS_DOMAIN_ID"] = str(domain_id)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        node = Node("loop_bench", context=ctx)
        got: list[float] = []
        pub = node.create_publisher(JointState, PING, LOOP_QOS)
        sub = node.create_subscription(JointState, PONG, lambda m: got.append(time.perf_counter()), LOOP_QOS)
        if executor_kind == "events":
            from rclpy.experimental import EventsExecutor

            executor = EventsExecutor(context=ctx)
        else:
            from rclpy.executors import SingleThreadedExecutor

            executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        end = time.monotonic() + 30
        while (pub.get_subscription_count() < 1 or sub.get_publisher_count() < 1) and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        if pub.get_subscription_count() < 1:
            raise RuntimeError("loop_echo did not come up within 30 s")
        js = JointState(name=["hip_flexion", "knee_flexion"], position=[0.1, 0.2], velocity=[0.0, 0.0],
                        effort=[0.0, 0.0])
        for _ in range(200):  # warm-up
            k = len(got)
            pub.publish(js)
            while len(got) == k:
                executor.spin_once(timeout_sec=1.0)
        rtt = []
        ru0 = resource.getrusage(resource.RUSAGE_SELF)
        for _ in range(steps):
            k = len(got)
            t = time.perf_counter()
            pub.publish(js)
            while len(got) == k:
                executor.spin_once(timeout_sec=1.0)
            rtt.append(got[-1] - t)
        ru1 = resource.getrusage(resource.RUSAGE_SELF)
        executor.shutdown()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
        echo.terminate()
        echo.wait(timeout=10)
    r = np.asarray(rtt) * 1e6
    cpu = (ru1.ru_utime + ru1.ru_stime - ru0.ru_utime - ru0.ru_stime) / steps * 1e6
    return {"executor": executor_kind, "round_trips": steps, "median_us": float(np.median(r)),
            "p99_us": float(np.percentile(r, 99)), "rate_hz": float(1e6 / np.median(r)),
            "cpu_us_per_round_trip": float(cpu)}


def lockstep_rate(duration_s: float, domain_id: int) -> dict:
    from rehab_bag.reader import BagStream
    from rehab_tools.nodeset import load_nodeset
    from rehab_tools.runner import run_nodeset

    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / "bench"
        res = run_nodeset(load_nodeset("zhang2011"), duration_s=duration_s, bag=bag, log=lambda m: None,
                          domain_id=domain_id)
        values = {}
        with BagStream(bag) as r:
            for _, _, msg in r.decoded(["/diagnostics"]):
                for st in msg.status:
                    if st.name.endswith(": finished"):
                        values = {kv.key: kv.value for kv in st.values}
    if not values:
        raise RuntimeError(f"the plant did not report its timing; problems: {res.problems}")
    steps, wall = int(values["steps"]), float(values["wall_s"])
    return {"nodeset": "zhang2011", "recorder": True, "steps": steps, "wall_s": wall,
            "steps_per_s": steps / wall, "real_time_factor": float(values["real_time_factor"]),
            "lockstep_timeouts": int(values.get("lockstep_timeouts", 0)), "ok": res.ok, "problems": res.problems}


def run_loop_bench(steps: int = 3000, duration_s: float = 10.0, json_out: bool = False) -> dict:
    base = 1 + os.getpid() % 90
    transport = {k: transport_round_trip(steps, k, base + i) for i, k in enumerate(("events", "single"))}
    loop = lockstep_rate(duration_s, base + 5)
    rate = transport["events"]["rate_hz"]
    report = {
        "transport": transport,
        "lockstep": loop,
        "fraction_of_transport_rate": loop["steps_per_s"] / rate,
        "executor_cpu_ratio_single_over_events": transport["single"]["cpu_us_per_round_trip"]
        / transport["events"]["cpu_us_per_round_trip"],
        "goals": {"real_time_factor>=1.0": loop["real_time_factor"] >= 1.0,
                  "fraction_of_transport>=0.5": loop["steps_per_s"] / rate >= 0.5},
        "ok": loop["ok"],
    }
    if json_out:
        print(json.dumps(report))
        return report
    print("transport round trip, JointState between two rclpy processes (loop QoS):")
    print(f"  {'executor':<8} {'median us':>10} {'p99 us':>9} {'rate Hz':>9} {'CPU us/rt':>10}")
    for k, t in transport.items():
        print(f"  {k:<8} {t['median_us']:>10.1f} {t['p99_us']:>9.1f} {t['rate_hz']:>9.0f} "
              f"{t['cpu_us_per_round_trip']:>10.1f}")
    print(f"  CPU per round trip, single/events: {report['executor_cpu_ratio_single_over_events']:.2f}x")
    print(f"lockstep, node set zhang2011 with the recorder, {loop['steps']} steps:")
    print(f"  {loop['steps_per_s']:.0f} steps/s = {loop['real_time_factor']:.2f}x real time at 1 kHz "
          f"(goal >= 1.0: {'met' if report['goals']['real_time_factor>=1.0'] else 'NOT met'})")
    print(f"  {report['fraction_of_transport_rate']:.2f} of the transport's rate "
          f"(goal >= 0.5: {'met' if report['goals']['fraction_of_transport>=0.5'] else 'NOT met'})")
    if loop["problems"]:
        print("  problems: " + "; ".join(loop["problems"]))
    sys.stdout.flush()
    return report
