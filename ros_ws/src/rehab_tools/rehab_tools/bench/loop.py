"""rehab bench: the loop's figures on this machine, measured in one run.

1. transport: the round trip of a sensor_msgs/JointState between two rclpy
   processes with the loop QoS (this process and `loop_echo`), EventsExecutor
   (and the SingleThreadedExecutor, for the CPU ratio): rtt p50/p99/p99.9,
   the rate 1/p50 allows.
2. lockstep: the default node set (zhang2011, recorder included) composed as
   the set says (one container: the loop manager) and distributed (one
   process per node): steps/s, µs per step, real-time factor, fraction of the
   transport's rate; ``overhead_ratio`` = managed µs per step / the batch
   runner's µs per step, taken pair by pair (each managed session followed
   by one batch run of the same set: the machine's speed drifts by more than
   10 % between the parts of one bench run here), the mean of the pairs'
   ratios; and the managed loop without
   the recorder, for ``recorder.loop_cost_us`` (what recording adds to a
   period): LOCKSTEP_PAIRS sessions with and without it alternated, the
   figures the means of each (a single pair's difference was within the
   machine's run-to-run spread: 22-42 µs from one pair, 3-8 µs from two).
3. realtime: the composed default set at 1 kHz for `realtime_s` (60 s) with
   the recorder: share of late periods, latency from a state published to
   its command accepted (p50/p99/p99.9), deadline misses, faults, tracking
   after 9 s (zhang2011's claim).
4. batch: the in-process runner (`rehab sim`) on the default set: real-time factor.
5. recorder: messages/s and bytes/min of the realtime bag, and messages lost
   (loop messages the plant's step count implies minus those in the bag).
6. realtime, again: with an outside DDS reader of /joint_states
   (``realtime.with_reader``), with the web screen's node running
   (``realtime.with_screen``), and ``realtime.estop_ms``: an e-stop called at
   step 2000 of a 5 s realtime session, request to answer (the plant
   answers once it is in ESTOP).

Goals are printed beside each figure; nothing here is asserted (shared,
noisy machines): realtime late ≤ 0.1 %, no fault, tracking < 0.005 rad after
9 s; lockstep composed ≥ 2× real time and ≥ 0.5 of the transport's rate;
batch ≥ 20× real time; recorder lost = 0.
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
from typing import Any

import numpy as np

#: topics the plant's N steps give N+1 messages of (state 0..N), in the bag
LOOP_TOPICS = ("/joint_states", "/rehab/command", "/rehab/patient/effort", "/rehab/wrench/pedal",
               "/rehab/interaction")
GOALS = {"realtime.late_share": 0.001, "lockstep.rtf": 2.0, "lockstep.fraction_of_transport": 0.5,
         "batch.rtf": 20.0, "tracking_after_9s_rad": 0.005, "lockstep.overhead_ratio": 2.0,
         "realtime.latency_us.p999": 500.0, "realtime.estop_ms": 5.0, "recorder.loop_cost_us": 20.0}


def transport_round_trip(steps: int, executor_kind: str, domain_id: int) -> dict[str, Any]:
    import rclpy
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from rehab_contracts.qos import LOOP_QOS
    from rehab_tools.bench.loop_echo import PING, PONG
    from rehab_tools.nodeset import NodeSpec

    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), REHAB_EXECUTOR=executor_kind)
    exe = NodeSpec("loop_echo", "rehab_tools", "loop_echo").executable_path()
    echo = subprocess.Popen([str(exe)], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    saved = os.environ.get("ROS_DOMAIN_ID")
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
        rtt: list[float] = []
        ru0 = resource.getrusage(resource.RUSAGE_SELF)
        for i in range(steps + 200):  # the first 200 warm up
            k = len(got)
            t = time.perf_counter()
            pub.publish(js)
            while len(got) == k:
                executor.spin_once(timeout_sec=1.0)
            if i == 199:
                ru0 = resource.getrusage(resource.RUSAGE_SELF)
            if i >= 200:
                rtt.append(got[-1] - t)
        ru1 = resource.getrusage(resource.RUSAGE_SELF)
        executor.shutdown()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
        echo.terminate()
        echo.wait(timeout=10)
        if saved is None:
            os.environ.pop("ROS_DOMAIN_ID", None)
        else:
            os.environ["ROS_DOMAIN_ID"] = saved
    r = np.asarray(rtt) * 1e6
    cpu = (ru1.ru_utime + ru1.ru_stime - ru0.ru_utime - ru0.ru_stime) / steps * 1e6
    p50, p99, p999 = np.percentile(r, [50, 99, 99.9])
    return {"executor": executor_kind, "round_trips": steps, "rtt_us": {"p50": p50, "p99": p99, "p999": p999},
            "rate_hz": 1e6 / p50, "cpu_us_per_round_trip": cpu}


def _last_reports(bag: Path, *names: str) -> dict[str, dict[str, str]]:
    """The values of the last /diagnostics status whose name ends with ": NAME", for each name
    ("finished": the plant's timing; "loop manager": periods, late, skipped, worst lateness)."""
    from rehab_bag.reader import BagStream

    values: dict[str, dict[str, str]] = {n: {} for n in names}
    with BagStream(bag) as r:
        for _, _, msg in r.decoded(["/diagnostics"]):
            for st in msg.status:
                for n in names:
                    if st.name.endswith(f": {n}"):
                        values[n] = {kv.key: kv.value for kv in st.values}
    return values


def without_recorder(ns: Any) -> Any:
    """The set without its recorder (every start gate counts one reader fewer)."""
    from rehab_tools.runner import RECORDER

    rec = {n.name for n in ns.nodes if n.role == RECORDER}
    ns.nodes = [n for n in ns.nodes if n.name not in rec]
    ns.processes = {k: [m for m in v if m not in rec] for k, v in ns.processes.items()}
    for n in ns.nodes:
        if int(n.parameters.get("wait_subscribers", 0)) > 0:
            n.parameters["wait_subscribers"] = int(n.parameters["wait_subscribers"]) - 1
    return ns


def _estop_wall_s(bag: Path) -> float | None:
    """The wall time the plant reports it entered ESTOP (its first e-stop report)."""
    from rehab_bag.reader import BagStream

    with BagStream(bag) as r:
        for _, _, msg in r.decoded(["/diagnostics"]):
            for st in msg.status:
                if st.name.endswith(": emergency stop"):
                    for kv in st.values:
                        if kv.key == "wall_time_s":
                            return float(kv.value)
    return None


def session(duration_s: float, *, mode: str = "lockstep", distributed: bool = False,
            keep: Path | None = None, recorder: bool = True, probe: list[str] | None = None,
            overrides: tuple[str, ...] = ()) -> dict[str, Any]:
    """One run of the default set; the plant's timing and the bag's figures.
    `recorder` False: no recorder (the plant's timing from its log);
    `overrides`: NODE.NAME=VALUE as `rehab up --set`;
    `probe`: a rehab_tools.bench.probe process in the session's domain."""
    from rehab_analysis.bag_analysis import analyze_bag
    from rehab_tools.isolation import DomainLease, isolated_env
    from rehab_tools.nodeset import load_nodeset
    from rehab_tools.runner import run_nodeset

    with tempfile.TemporaryDirectory() as tmp:
        bag = (keep or Path(tmp)) / f"bench_{mode}_{'distributed' if distributed else 'composed'}"
        ns = load_nodeset("zhang2011") if recorder else without_recorder(load_nodeset("zhang2011"))
        probe_out: dict[str, Any] = {}
        with DomainLease() as lease:
            proc = None if not probe else subprocess.Popen(
                [sys.executable, "-m", "rehab_tools.bench.probe", *probe], env=isolated_env(lease.domain_id),
                stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
            try:
                res = run_nodeset(ns, duration_s=duration_s, mode=mode, bag=bag if recorder else None,
                                  overrides=list(overrides), log=lambda m: None, distributed=distributed, lease=lease,
                                  wall_timeout_s=max(120.0, 20 * duration_s))
                if proc is not None:
                    out, _ = proc.communicate(timeout=60)
                    lines = out.strip().splitlines()
                    probe_out = json.loads(lines[-1]) if lines else {}
            finally:
                if proc is not None and proc.poll() is None:
                    proc.kill()
        if not recorder:
            return {"steps": int(duration_s * 1000), **_plant_log_timing(res.logs), "ok": res.ok,
                    "problems": res.problems}
        reports = _last_reports(bag, "finished", "loop manager")
        values, loop_values = reports["finished"], reports["loop manager"]
        estop_wall = _estop_wall_s(bag)
        if not values:
            raise RuntimeError(f"the plant did not report its timing; problems: {res.problems}")
        summary = analyze_bag(bag, after_s=9.0)
        size = sum(f.stat().st_size for f in bag.iterdir() if f.is_file())
    steps, wall = int(values["steps"]), float(values["wall_s"])
    counts = dict(summary.get("topics", {}))
    lost = {t: steps + 1 - int(counts.get(t, 0)) for t in LOOP_TOPICS if t in counts}
    messages = sum(int(v) for v in counts.values())
    after = [summary["per_joint"][j].get("mae_after_rad") for j in summary["joints"]]
    return {"mode": mode, "distributed": distributed, "steps": steps, "wall_s": wall, "steps_per_s": steps / wall,
            "us_per_step": wall / steps * 1e6, "probe": probe_out, "estop_wall_s": estop_wall,
            "rtf": float(values["real_time_factor"]), "values": values, "loop": loop_values,
            "faults": summary.get("faults", 0),
            "mae_after_9s_rad": max((a for a in after if a is not None), default=None),
            "recorder": {"messages": messages, "msgs_per_s": messages / wall, "bytes": size,
                         "bytes_per_min": size / (steps / 1000.0) * 60.0, "lost": sum(max(0, v) for v in lost.values()),
                         "lost_by_topic": lost},
            "ok": res.ok, "problems": res.problems}


def _plant_log_timing(logs: Path) -> dict[str, float]:
    """The plant's "finished: N steps, ... in W s wall" line (a session without a bag)."""
    import re

    for f in sorted(logs.glob("*.log")):
        m = re.search(r"finished: (\d+) steps, [\d.]+ s simulated in ([\d.]+) s wall", f.read_text(errors="replace"))
        if m:
            steps, wall = int(m.group(1)), float(m.group(2))
            return {"steps": steps, "wall_s": wall, "us_per_step": wall / steps * 1e6}
    raise RuntimeError(f"no plant timing in {logs}")


def _realtime_figures(rt: dict[str, Any]) -> dict[str, Any]:
    v = rt["values"]
    periods = max(1, rt["steps"])
    return {"periods": rt["steps"], "late_periods": int(v.get("late_periods", 0)),
            "skipped_periods": int(rt["loop"]["skipped"]) if "skipped" in rt["loop"] else None,
            "late_share": int(v.get("late_periods", 0)) / periods, "deadline_misses": int(v.get("deadline_misses", 0)),
            "latency_us": {k: float(v[f"latency_us_{k}"]) for k in ("p50", "p99", "p999") if f"latency_us_{k}" in v},
            "faults": rt["faults"], "ok": rt["ok"], "problems": rt["problems"],
            # what held the loop: each stall explained (the loop manager's report), the longest lock holds
            "stalls": [x.strip() for x in rt["loop"].get("stalls", "").split("|") if x.strip()],
            "longest_holds": rt["loop"].get("longest_holds", "")}


#: lockstep sessions with and without the recorder, alternated (recorder.loop_cost_us is their difference)
LOCKSTEP_PAIRS = 2


def run_loop_bench(steps: int = 3000, duration_s: float = 10.0, realtime_s: float = 60.0,
                   json_out: bool = False, parts: tuple[str, ...] = ("transport", "lockstep", "realtime", "batch",
                                                                     "estop", "reader", "screen"),
                   keep: Path | None = None) -> dict[str, Any]:
    from rehab_tools.isolation import DomainLease

    report: dict[str, Any] = {"goals": GOALS}
    if "transport" in parts:
        with DomainLease() as lease:
            tr = {k: transport_round_trip(steps, k, lease.domain_id) for k in ("events", "single")}
        report["transport"] = {**tr["events"], "single": tr["single"],
                               "cpu_ratio_single_over_events": tr["single"]["cpu_us_per_round_trip"]
                               / tr["events"]["cpu_us_per_round_trip"]}
    if "lockstep" in parts:
        # with and without the recorder alternated, A B A B (the difference of two runs of ~220 us a step
        # is within the machine's run-to-run spread); the figures are the means of each pair
        # Each managed session is followed by a batch run of the same set, so the overhead ratio is taken
        # pair by pair (the machine's speed drifts between parts of one bench run by more than 10 % here)
        from rehab_tools.bench.batch import time_nodeset

        withs, bares, batch_us = [], [], []
        for _ in range(LOCKSTEP_PAIRS):
            withs.append(session(duration_s))
            batch_us.append(time_nodeset("zhang2011", repeats=2)["us_per_step"])    # best of 2: no import time
            bares.append(session(duration_s, recorder=False))
        distributed = session(duration_s, distributed=True)
        us_with = sum(r["us_per_step"] for r in withs) / len(withs)
        us_bare = sum(r["us_per_step"] for r in bares) / len(bares)
        report["lockstep"] = {"steps_per_s": 1e6 / us_with, "rtf": sum(r["rtf"] for r in withs) / len(withs),
                              "us_per_step": us_with, "us_per_step_without_recorder": us_bare,
                              "runs_us_per_step": [r["us_per_step"] for r in withs],
                              "runs_us_per_step_without_recorder": [r["us_per_step"] for r in bares],
                              "runs_batch_us_per_step": batch_us,
                              "overhead_ratio": sum(r["us_per_step"] / b for r, b in zip(withs, batch_us, strict=True))
                              / len(withs),
                              "runs_overhead_ratio": [r["us_per_step"] / b for r, b in zip(withs, batch_us,
                                                                                            strict=True)],
                              "distributed_rtf": distributed["rtf"],
                              "distributed_steps_per_s": distributed["steps_per_s"],
                              "composed_over_distributed": 1e6 / us_with / distributed["steps_per_s"],
                              "ok": all(r["ok"] for r in withs) and distributed["ok"],
                              "problems": [p for r in withs for p in r["problems"]] + distributed["problems"]}
        if "transport" in report:
            report["lockstep"]["fraction_of_transport"] = 1e6 / us_with / report["transport"]["rate_hz"]
    if "realtime" in parts:
        rt = session(realtime_s, mode="realtime", keep=keep)
        report["realtime"] = {
            **_realtime_figures(rt), "seconds": realtime_s, "wall_s": rt["wall_s"],
            "worst_late_us": float(rt["loop"]["worst_late_us"]) if "worst_late_us" in rt["loop"] else None,
            "mae_after_9s_rad": rt["mae_after_9s_rad"]}
        report["recorder"] = rt["recorder"]
    if "lockstep" in report:
        report.setdefault("recorder", {})["loop_cost_us"] = (report["lockstep"]["us_per_step"]
                                                             - report["lockstep"]["us_per_step_without_recorder"])
    if "writer" in parts:
        # who sends the bag's frames to the writer process: the loop's thread between periods (the
        # default) or a sender thread of its own; realtime sessions alternated, A B A B, in this run
        runs: dict[str, list[dict[str, Any]]] = {"loop": [], "thread": []}
        for _ in range(2):
            for name, flag in (("loop", "false"), ("thread", "true")):
                runs[name].append(_realtime_figures(session(
                    max(5.0, realtime_s / 4), mode="realtime", overrides=(f"recorder.writer_thread={flag}",))))
        report["writer"] = {name: {"late_share": sum(r["late_share"] for r in rs) / len(rs),
                                   "latency_us_p999": max(r["latency_us"].get("p999", 0.0) for r in rs),
                                   "runs": rs} for name, rs in runs.items()}
        loop_late = report["writer"]["loop"]["late_share"]
        report["writer"]["late_ratio_thread_over_loop"] = (report["writer"]["thread"]["late_share"] / loop_late
                                                           if loop_late else None)
    if "estop" in parts:
        es = session(5.0, mode="realtime", probe=["estop", "--after-step", "2000"])
        rt_ = report.setdefault("realtime", {})
        stopped = es.get("estop_wall_s")
        called = es["probe"].get("called_at")
        # request -> plant in ESTOP: the plant's own wall time of the stop (its /diagnostics report)
        rt_["estop_ms"] = (stopped - called) * 1e3 if stopped is not None and called is not None else None
        rt_["estop_rtt_ms"] = es["probe"].get("estop_ms")     # ... and the answer back to the caller
    if "reader" in parts:
        rd = session(realtime_s, mode="realtime", probe=["reader", "--seconds", str(realtime_s + 120)])
        report.setdefault("realtime", {})["with_reader"] = {**_realtime_figures(rd),
                                                            "received": rd["probe"].get("received")}
    if "screen" in parts:
        from rehab_tools.bench.screen import _run

        try:
            with tempfile.TemporaryDirectory() as tmp:
                sc = _run(realtime_s, True, True, Path(tmp))
            report.setdefault("realtime", {})["with_screen"] = {k: sc[k] for k in (
                "late_share", "late_periods", "periods", "deadline_misses", "latency_us", "ok", "problems")}
        except Exception as exc:  # noqa: BLE001 - no browser here: said, not faked
            report.setdefault("realtime", {})["with_screen"] = {"late_share": None, "not_measured": str(exc)}
    if "batch" in parts:
        from rehab_tools.bench.batch import time_nodeset

        report["batch"] = time_nodeset("zhang2011", repeats=3)
    report["ok"] = all(report[k].get("ok", True) for k in ("lockstep", "realtime") if k in report)
    if json_out:
        print(json.dumps(report, default=float))
    else:
        print_report(report)
    return report


def _goal(value: float | None, goal: float, smaller: bool = False) -> str:
    if value is None:
        return "not measured"
    met = value <= goal if smaller else value >= goal
    return f"goal {'<=' if smaller else '>='} {goal:g}: {'met' if met else 'NOT met'}"


def print_report(r: dict[str, Any]) -> None:
    if "transport" in r:
        t = r["transport"]
        print("transport: JointState round trip between two rclpy processes (loop QoS, EventsExecutor)")
        print(f"  rtt p50 {t['rtt_us']['p50']:.0f} us, p99 {t['rtt_us']['p99']:.0f} us, "
              f"p99.9 {t['rtt_us']['p999']:.0f} us; rate {t['rate_hz']:.0f} Hz; CPU single/events "
              f"{t['cpu_ratio_single_over_events']:.2f}x")
    if "lockstep" in r:
        s = r["lockstep"]
        print("lockstep: default set (zhang2011) with the recorder")
        print(f"  composed    {s['steps_per_s']:7.0f} steps/s = {s['rtf']:.2f}x real time "
              f"({_goal(s['rtf'], GOALS['lockstep.rtf'])})")
        print(f"  distributed {s['distributed_steps_per_s']:7.0f} steps/s = {s['distributed_rtf']:.2f}x real time; "
              f"composed/distributed {s['composed_over_distributed']:.2f}x")
        print(f"  managed {s['us_per_step']:.0f} us/step ({s['us_per_step_without_recorder']:.0f} without the "
              "recorder)" + (f"; overhead ratio over the batch runner {s['overhead_ratio']:.2f} "
                             f"({_goal(s['overhead_ratio'], GOALS['lockstep.overhead_ratio'], smaller=True)})"
                             if "overhead_ratio" in s else ""))
        if "fraction_of_transport" in s:
            print(f"  composed = {s['fraction_of_transport']:.2f} of the transport's rate "
                  f"({_goal(s['fraction_of_transport'], GOALS['lockstep.fraction_of_transport'])})")
    if "periods" in r.get("realtime", {}):
        s = r["realtime"]
        lat = s["latency_us"]
        print(f"realtime: composed default set at 1 kHz for {s['seconds']:g} s with the recorder")
        met = s["late_share"] <= GOALS["realtime.late_share"]
        print(f"  late periods {s['late_periods']} of {s['periods']} = {100 * s['late_share']:.3f} % "
              f"(goal <= {100 * GOALS['realtime.late_share']:g} %: {'met' if met else 'NOT met'}); deadline misses "
              f"{s['deadline_misses']}; skipped periods {s.get('skipped_periods')} (goal 0), worst start "
              f"{s.get('worst_late_us')} us late; faults {s['faults']}; {s['wall_s']:.2f} s wall")
        if lat:
            print(f"  latency state -> command accepted: p50 {lat['p50']:.0f} us, p99 {lat['p99']:.0f} us, "
                  f"p99.9 {lat['p999']:.0f} us")
        for stall in s.get("stalls", []):
            print(f"  stall: {stall}")
        if s.get("longest_holds"):
            print(f"  longest executor callbacks under the loop's lock: {s['longest_holds']}")
        mae = s["mae_after_9s_rad"]
        print(f"  max |e| after 9 s {'(run shorter than 9 s)' if mae is None else f'{mae:.5f} rad'} "
              f"({_goal(mae, GOALS['tracking_after_9s_rad'], smaller=True)})")
    rt = r.get("realtime", {})
    if "estop_ms" in rt:
        rtt = rt.get("estop_rtt_ms")
        print(f"  e-stop request -> plant in ESTOP: {rt['estop_ms'] or float('nan'):.2f} ms "
              f"({_goal(rt['estop_ms'], GOALS['realtime.estop_ms'], smaller=True)}); answer back to the caller "
              f"after {rtt or float('nan'):.2f} ms")
    for key, what in (("with_reader", "an outside DDS reader of /joint_states"),
                      ("with_screen", "the web screen's node and live page")):
        if key in rt:
            x = rt[key]
            share = x.get("late_share")
            print(f"  with {what}: late share " + ("not measured: " + x.get("not_measured", "")
                                                   if share is None else f"{100 * share:.3f} %"))
    if "recorder" in r:
        s = r["recorder"]
        if "lost" in s:
            print(f"recorder: {s['msgs_per_s']:.0f} msgs/s, {s['bytes_per_min'] / 2**20:.1f} MiB/min, lost {s['lost']} "
                  f"(goal 0: {'met' if s['lost'] == 0 else 'NOT met'})")
        if "loop_cost_us" in s:
            print(f"recorder: adds {s['loop_cost_us']:.1f} us to a managed lockstep period "
                  f"({_goal(s['loop_cost_us'], GOALS['recorder.loop_cost_us'], smaller=True)})")
    if "writer" in r:
        w = r["writer"]
        ratio = w["late_ratio_thread_over_loop"]
        print(f"writer: realtime late share with the frames sent from the loop's thread {100 * w['loop']['late_share']:.3f} %"
              f", from a sender thread {100 * w['thread']['late_share']:.3f} % (p99.9 {w['loop']['latency_us_p999']:.0f}"
              f" / {w['thread']['latency_us_p999']:.0f} us; thread / loop "
              + ("n/a" if ratio is None else f"{ratio:.2f}x") + f"; {len(w['loop']['runs'])} runs each, alternated)")
    if "batch" in r:
        s = r["batch"]
        print(f"batch: rehab sim zhang2011, {s['sim_s']:g} s in {s['wall_s']:.2f} s (best of {s['repeats']}) = "
              f"{s['rtf']:.1f}x real time ({_goal(s['rtf'], GOALS['batch.rtf'])})")
    for k in ("lockstep", "realtime"):
        for p in r.get(k, {}).get("problems", []):
            print(f"  {k} problem: {p}")
    sys.stdout.flush()
