"""rehab bench --analysis: analysis throughput and memory against rosbags' raw read rate.

1. Two synthetic 1 kHz session bags (:mod:`rehab_tools.bench.synthetic`), a
   short one (2 minutes) and a long one (10 minutes), in a temporary
   directory.
2. Per bag, each in a fresh child process (so the memory figures are its
   own): *raw*, rosbags alone reading and deserialising every message
   (``BagStream.decoded``: ``AnyReader.messages`` + ``deserialize``); *analysis*, what ``rehab
   analyze`` runs (the streaming session analysis); and *load_session*, the
   foundation's in-memory loader, for contrast.
3. The ratio analysis rate / raw rate on the long bag (goal ≥ 0.5), and the
   peak RSS of each child: the analysis's must not grow with the bag's
   length.

Messages per second count every message of the bag. Figures are printed,
never asserted (the machines are shared and noisy).
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _rss_mib() -> float:
    """Current RSS [MiB] (Linux /proc), else the peak."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
    except OSError:
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _child(kind: str, bag: str) -> dict:
    """One measurement in this (fresh) process."""
    if kind == "raw":
        from rehab_bag.reader import BagStream

        base = _rss_mib()
        t0 = time.perf_counter()
        n = 0
        with BagStream(Path(bag)) as reader:
            for _ in reader.decoded():
                n += 1
        elapsed = time.perf_counter() - t0
    elif kind == "analysis":
        from rehab_analysis.bag_analysis import run_analysis

        base = _rss_mib()
        t0 = time.perf_counter()
        result = run_analysis(bag, require_reference=False).result
        elapsed = time.perf_counter() - t0
        n = result["messages"]
    elif kind == "load_session":
        from rehab_analysis.bag_analysis import analyze_session
        from rehab_bag.reader import load_session

        base = _rss_mib()
        t0 = time.perf_counter()
        session = load_session(bag)
        analyze_session(session)
        elapsed = time.perf_counter() - t0
        n = session.message_count
    else:
        raise ValueError(kind)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return {"kind": kind, "messages": n, "seconds": elapsed, "messages_per_s": n / elapsed,
            "rss_base_mib": base, "rss_peak_mib": peak, "rss_growth_mib": peak - base}


def _measure(kind: str, bag: Path) -> dict:
    out = subprocess.run([sys.executable, "-m", "rehab_tools.bench.analysis", "--child", kind, str(bag)],
                         capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise RuntimeError(f"{kind} measurement of {bag} failed:\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def run_analysis_bench(minutes: float = 10.0, short_minutes: float = 2.0, json_out: bool = False,
                       keep: str | None = None, with_load_session: bool = True) -> dict:
    from rehab_tools.bench.synthetic import write_synthetic_session

    def log(msg: str) -> None:
        if not json_out:
            print(msg, flush=True)

    tmp = tempfile.TemporaryDirectory(prefix="rehab_bench_") if keep is None else None
    base = Path(keep) if keep is not None else Path(tmp.name)
    base.mkdir(parents=True, exist_ok=True)
    report: dict = {"bags": {}, "goal_ratio": 0.5}
    try:
        kinds = ["raw", "analysis"] + (["load_session"] if with_load_session else [])
        for label, mins in (("short", short_minutes), ("long", minutes)):
            bag = base / f"synthetic_{mins:g}min"
            if not bag.exists():
                log(f"[bench] writing a {mins:g}-minute 1 kHz session bag ({bag}) ...")
                t0 = time.perf_counter()
                counts = write_synthetic_session(bag, mins * 60.0)
                gen_s = time.perf_counter() - t0
            else:
                counts, gen_s = None, 0.0
            size = sum(p.stat().st_size for p in bag.iterdir()) / 2**20
            entry = {"minutes": mins, "path": str(bag), "size_mib": size, "write_s": gen_s,
                     "messages": sum(counts.values()) if counts else None}
            for kind in kinds:
                log(f"[bench]   {label}: {kind} ...")
                entry[kind] = _measure(kind, bag)
            entry["messages"] = entry["raw"]["messages"]
            entry["ratio"] = entry["analysis"]["messages_per_s"] / entry["raw"]["messages_per_s"]
            report["bags"][label] = entry
        short, long = report["bags"]["short"], report["bags"]["long"]
        report["ratio"] = long["ratio"]
        report["goal_met"] = long["ratio"] >= report["goal_ratio"]
        report["analysis_peak_rss_growth_mib"] = {k: v["analysis"]["rss_growth_mib"] for k, v in report["bags"].items()}
        report["memory_flat"] = long["analysis"]["rss_growth_mib"] <= 1.25 * short["analysis"]["rss_growth_mib"] + 16
    finally:
        if tmp is not None:
            tmp.cleanup()
    if json_out:
        print(json.dumps(report))
        return report
    print()
    print("analysis vs rosbags raw read+deserialise, synthetic session bags:")
    print(f"  {TOPICS_NOTE}")
    head = f"  {'bag':<10} {'messages':>10} {'MiB':>7} {'what':<13} {'msgs/s':>10} {'s':>7} {'RSS base':>9} " \
           f"{'RSS peak':>9} {'growth':>7}"
    print(head)
    for e in report["bags"].values():
        for kind in kinds:
            m = e[kind]
            bag_label = f"{e['minutes']:g} min"
            print(f"  {bag_label:<10} {e['messages']:>10} {e['size_mib']:>7.0f} {kind:<13} "
                  f"{m['messages_per_s']:>10.0f} {m['seconds']:>7.2f} {m['rss_base_mib']:>8.0f}M "
                  f"{m['rss_peak_mib']:>8.0f}M {m['rss_growth_mib']:>6.0f}M")
    for e in report["bags"].values():
        print(f"  ratio analysis / raw, {e['minutes']:g} min: {e['ratio']:.2f}")
    print(f"  goal: analysis at >= {report['goal_ratio']} x the raw rate on the {long['minutes']:g}-minute bag: "
          f"{'met' if report['goal_met'] else 'NOT met'} ({report['ratio']:.2f}x)")
    print(f"  analysis memory growth {short['minutes']:g} min -> {long['minutes']:g} min: "
          f"{short['analysis']['rss_growth_mib']:.0f} MiB -> {long['analysis']['rss_growth_mib']:.0f} MiB "
          f"({'flat' if report['memory_flat'] else 'GROWS'})")
    sys.stdout.flush()
    return report


TOPICS_NOTE = ("7 topics at 1 kHz (joint states, reference, command, pedal wrench, patient effort, interaction, "
               "PSTIL), /clock at 100 Hz, /rehab/safety at 10 Hz")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--child", nargs=2, metavar=("KIND", "BAG"))
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(_child(*args.child)))
        return 0
    run_analysis_bench()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
