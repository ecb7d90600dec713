"""rehab bench --batch: the in-process batch runner's speed (``rehab sim``, the
reproductions' seeds).

Each node set (default: zhang2011, the default set, and pan2013) runs its
full duration in ``rehab_tools.inprocess.run_inprocess`` ``repeats`` times
in this process; the best run counts (the machines are shared: the best
is the least disturbed). Figures per set:

- ``rtf``: simulated seconds per wall second (batch.rtf, goal >= 20x real
  time at 1 kHz);
- ``cpu_rtf``: simulated seconds per second of this process's CPU time,
  which a loaded machine disturbs less than the wall clock;
- ``us_per_step``: wall time of one 1 ms step (plant, reference, controller
  and, for pan2013, the PSTIL evaluator).

The 1-minute load average is printed beside them: with more runnable
processes than the 2 cores, every figure drops. Printed, never asserted.
"""
from __future__ import annotations

import json
import os
import sys
import time

GOAL_RTF = 20.0
NODESETS = ("zhang2011", "pan2013")


def time_nodeset(name: str, repeats: int = 3) -> dict:
    from rehab_tools.inprocess import run_inprocess
    from rehab_tools.nodeset import load_nodeset

    best_wall = best_cpu = float("inf")
    run = None
    for _ in range(max(1, repeats)):
        ns = load_nodeset(name)
        w0, c0 = time.perf_counter(), time.process_time()
        run = run_inprocess(ns)
        best_wall = min(best_wall, time.perf_counter() - w0)
        best_cpu = min(best_cpu, time.process_time() - c0)
    sim_s = float(run.t[-1])
    steps = int(run.t.size)
    return {"nodeset": name, "sim_s": sim_s, "steps": steps, "repeats": max(1, repeats), "wall_s": best_wall,
            "cpu_s": best_cpu, "rtf": sim_s / best_wall, "cpu_rtf": sim_s / best_cpu,
            "us_per_step": best_wall / steps * 1e6, "goal_met": sim_s / best_wall >= GOAL_RTF}


def run_batch_bench(nodesets: tuple[str, ...] = NODESETS, repeats: int = 3, json_out: bool = False) -> dict:
    load_before = os.getloadavg()[0]
    rows = [time_nodeset(name, repeats) for name in nodesets]
    report = {"batch": {r["nodeset"]: r for r in rows}, "goal_rtf": GOAL_RTF,
              "load_avg_1min": [load_before, os.getloadavg()[0]], "cpus": os.cpu_count(), "ok": True}
    if json_out:
        print(json.dumps(report))
        return report
    print(f"in-process batch runner, best of {max(1, repeats)} (load average {load_before:.2f} -> "
          f"{os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs):")
    print(f"  {'node set':<12} {'sim s':>6} {'wall s':>7} {'batch.rtf':>10} {'cpu rtf':>8} {'us/step':>8}  "
          f"goal >= {GOAL_RTF:.0f}x")
    for r in rows:
        print(f"  {r['nodeset']:<12} {r['sim_s']:>6.1f} {r['wall_s']:>7.2f} {r['rtf']:>9.1f}x {r['cpu_rtf']:>7.1f}x "
              f"{r['us_per_step']:>8.1f}  {'met' if r['goal_met'] else 'NOT met'}")
    sys.stdout.flush()
    return report


if __name__ == "__main__":
    run_batch_bench()
