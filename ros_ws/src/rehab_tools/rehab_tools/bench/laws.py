"""rehab bench --laws: compute time of every control law per step, in-process.

Each law runs in the controller's core (law + voluntary-torque estimate off)
on the zhang2011 2-link leg along its foot circle, on the nominal plant, and
every step's `ControllerCore.step` is timed with perf_counter_ns. Goal:
under 100 µs median for every law, so that the laws never limit the 1 kHz
loop. Printed, never asserted.
"""
from __future__ import annotations

import json
import time

import numpy as np

GAINS = {"pd_gravity": {"kp": [400.0], "kv": [40.0]}, "pid_gravity": {"kp": [400.0], "kv": [40.0]},
         "admittance_pid": {"kp": [400.0], "kv": [40.0]}, "pd": {"kp": [400.0], "kv": [40.0]},
         "slotine_li_rbf": {"sl_rbf_min": [0.2, -1.3], "sl_rbf_max": [0.8, -0.7]}}


def time_law(name: str, steps: int = 3000) -> dict:
    from rehab_contracts.robot_model import RobotModel
    from rehab_control.core.circle_trajectory import FootCircle
    from rehab_control.core.controller_core import ControllerCore, ControllerSettings
    from rehab_hw_sim.core.robots import resolve_robot_urdf
    from rehab_hw_sim.core.simulation import PlantConfig, PlantSimulation

    model = RobotModel.from_urdf_file(resolve_robot_urdf("zhang2011_leg"))
    circle = FootCircle()
    q0, _, _ = circle.sample(0.0)
    sim = PlantSimulation(model, PlantConfig(mass_scale=1, coriolis_scale=1, gravity_scale=1, viscous_friction=0,
                                             patient_share=0, pedal_frame="", initial_positions=tuple(q0)))
    core = ControllerCore.named(RobotModel.from_urdf_string(model.urdf), name, GAINS.get(name, {}),
                                ControllerSettings(compensate_voluntary=False))
    force = np.zeros(3) if getattr(core.law, "uses_force", False) else None
    times = np.empty(steps)
    for k in range(steps):
        m = sim.measure()
        qd, vd, ad = circle.sample(k * 1e-3)
        t0 = time.perf_counter_ns()
        out = core.step(k * 1e-3, 1e-3, m.q, m.v, qd, vd, ad, force)
        times[k] = (time.perf_counter_ns() - t0) / 1000.0
        sim.step(out.tau, None)
    warm = times[100:]
    return {"law": name, "steps": steps, "median_us": float(np.median(warm)), "p99_us": float(np.percentile(warm, 99))}


def run_laws_bench(steps: int = 3000, json_out: bool = False) -> dict:
    from rehab_control.core.laws import LAWS

    rows = [time_law(name, steps) for name in sorted(LAWS)]
    report = {"robot": "zhang2011_leg", "laws": rows, "goal_median_us": 100.0,
              "all_under_goal": all(r["median_us"] < 100.0 for r in rows), "ok": True}
    if json_out:
        print(json.dumps(report))
        return report
    print(f"control law compute time per step, in-process, zhang2011 2-link leg ({steps} steps):")
    print(f"  {'law':<22} {'median us':>10} {'p99 us':>9}  goal < 100 us median")
    for r in rows:
        print(f"  {r['law']:<22} {r['median_us']:>10.1f} {r['p99_us']:>9.1f}  "
              f"{'met' if r['median_us'] < 100 else 'NOT met'}")
    return report


if __name__ == "__main__":
    run_laws_bench()
