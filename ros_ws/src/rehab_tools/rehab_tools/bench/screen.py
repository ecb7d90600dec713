"""rehab bench --screen: the 1 kHz loop's figures with the therapist's screen
open, against the same run without it (and with the web node but no page).

The default node set (zhang2011, its loop and recorder composed in one
process) runs in realtime for `seconds`; in the second run the screen's web
node (rehab_hmi web, its own process) joins the graph and a headless
Chromium shows its live page the whole time. The composed loop publishes its
topics on DDS only while a reader outside the process exists, so the second
run carries the page's real cost to the loop: the plant's late periods and
deadline misses, and the tracking after 9 s, are printed for both, with the
frames the page drew and the web node's CPU.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import tempfile
from pathlib import Path
from typing import Any


def _cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _run(seconds: float, web_node: bool, page: bool, tmp: Path) -> dict[str, Any]:
    from rehab_analysis.bag_analysis import analyze_bag
    from rehab_tools.bench.loop import _last_reports
    from rehab_tools.browser import chromium
    from rehab_tools.isolation import DomainLease, isolated_env
    from rehab_tools.nodeset import load_nodeset
    from rehab_tools.runner import run_nodeset
    from rehab_tools.web_process import wait_for_url, web_node_command

    bag = tmp / f"screen_{int(web_node)}{int(page)}"
    out: dict[str, Any] = {"web_node": web_node, "page_open": page}
    with DomainLease() as lease:
        env = {**os.environ, **isolated_env(lease.domain_id)}
        web = driver = None
        log = tmp / f"web_{int(page)}.log"
        if web_node:
            with open(log, "w") as f:
                web = subprocess.Popen(web_node_command("port:=0", f"db:={tmp / 'rehab.db'}"), stdout=f,
                                       stderr=subprocess.STDOUT, env=env, start_new_session=True)
            url = wait_for_url(log, web, timeout_s=30.0)
            if page:
                driver = chromium(tmp / "profile")
                driver.get(url + "live")
            cpu0 = _cpu_s(web.pid)
        try:
            res = run_nodeset(load_nodeset("zhang2011"), duration_s=seconds, mode="realtime", bag=bag,
                              log=lambda m: None, lease=lease, wall_timeout_s=max(120.0, 5 * seconds))
            if web_node:
                out["web_cpu_share"] = (_cpu_s(web.pid) - cpu0) / seconds
            if page:
                out["page_frames"] = int(driver.execute_script(
                    "return +document.getElementById('st-frames').textContent"))
        finally:
            if driver is not None:
                driver.quit()
            if web is not None:
                os.killpg(web.pid, signal.SIGINT)
                web.wait(30)
    v = _last_reports(bag, "finished")["finished"]
    periods = max(1, int(v.get("steps", 0)))
    summary = analyze_bag(bag, after_s=9.0)
    after = [summary["per_joint"][j].get("mae_after_rad") for j in summary["joints"]]
    out.update(periods=periods, late_periods=int(v.get("late_periods", 0)),
               late_share=int(v.get("late_periods", 0)) / periods, deadline_misses=int(v.get("deadline_misses", 0)),
               latency_us={k: float(v[f"latency_us_{k}"]) for k in ("p50", "p99", "p999") if f"latency_us_{k}" in v},
               mae_after_9s_rad=max((a for a in after if a is not None), default=None), faults=summary.get("faults", 0),
               ok=res.ok, problems=res.problems)
    return out


RUNS = {"without_page": "no screen", "web_node_only": "web node", "with_page": "live page open"}


def run_screen_bench(seconds: float = 20.0, json_out: bool = False) -> dict[str, Any]:
    with tempfile.TemporaryDirectory() as tmp:
        report = {"seconds": seconds, "without_page": _run(seconds, False, False, Path(tmp)),
                  "web_node_only": _run(seconds, True, False, Path(tmp)),
                  "with_page": _run(seconds, True, True, Path(tmp))}
    report["ok"] = all(report[k]["ok"] for k in RUNS)
    if json_out:
        print(json.dumps(report, default=float))
        return report
    print(f"realtime 1 kHz, zhang2011 composed with its recorder, {seconds:g} s each:")
    print(f"{'':<15} {'late periods':>16} {'deadline misses':>16} {'latency p50/p99 us':>20} {'max|e| t>=9s':>13}")
    for key, label in RUNS.items():
        r = report[key]
        lat = r["latency_us"]
        print(f"{label:<15} {r['late_periods']:>7} ({100 * r['late_share']:.2f} %) {r['deadline_misses']:>16} "
              f"{lat.get('p50', float('nan')):>9.0f}/{lat.get('p99', float('nan')):<10.0f} "
              f"{r['mae_after_9s_rad'] or float('nan'):>13.5f}")
    w = report["with_page"]
    print(f"the page drew {w['page_frames']} frames ({w['page_frames'] / seconds:.1f}/s); the web node used "
          f"{100 * w['web_cpu_share']:.0f} % of a core ({100 * report['web_node_only']['web_cpu_share']:.0f} % "
          "with no page open)")
    for key in RUNS:
        for p in report[key]["problems"]:
            print(f"problem ({key}): {p}")
    return report
