"""rehab bench: benchmarks that print figures (no flag: the loop suite in one
run, rehab_tools.bench.loop; --loop: transport and lockstep only; --laws:
control laws; --analysis: bag analysis; --batch: the in-process batch
runner; --screen: the realtime loop with the therapist's live page open;
--canopen: the CANopen driver's realtime loop over emulated drives, the
``hardware.canopen.*`` keys)."""
from __future__ import annotations

import argparse
import sys


def cmd_bench(args: argparse.Namespace) -> int:
    if args.realtime_s <= 0 or args.duration <= 0 or args.steps <= 0:
        print("rehab bench: --realtime-s, --duration and --steps must be positive", file=sys.stderr)
        return 2
    ok = True
    if args.screen:
        from rehab_tools.bench.screen import run_screen_bench

        return 0 if run_screen_bench(seconds=args.screen_s, json_out=args.json)["ok"] else 1
    if args.canopen:
        # the CANopen driver's loop against emulated drives in their own process; rehab_hw_canopen builds on
        # rehab_tools (dependencies one way), so its bench runs as its own module, as `rehab up` loads a driver
        import subprocess

        cmd = [sys.executable, "-m", "rehab_hw_canopen.bench", "--seconds", f"{args.realtime_s:g}"]
        for rate in args.rate or (500.0, 1000.0):
            cmd += ["--rate", f"{rate:g}"]
        return subprocess.call(cmd + (["--json"] if args.json else []))
    if args.studies:  # claim-map throughput and scaling (rehab_studies.studies_bench)
        from rehab_studies.studies_bench import run_studies_bench

        return 0 if run_studies_bench(cells=args.cells, json_out=args.json)["ok"] else 1
    if not (args.loop or args.analysis or args.laws or args.batch):
        # the whole loop suite, one run: transport, lockstep composed and distributed, realtime, batch
        from rehab_tools.bench.loop import run_loop_bench

        kw = {"parts": tuple(p.strip() for p in args.parts.split(",") if p.strip())} if args.parts else {}
        report = run_loop_bench(steps=args.steps, duration_s=args.duration, realtime_s=args.realtime_s,
                                json_out=args.json, **kw)
        return 0 if report.get("ok") else 1
    if args.batch:
        from rehab_tools.bench.batch import NODESETS, run_batch_bench

        run_batch_bench(tuple(args.nodeset or NODESETS), repeats=args.repeats, json_out=args.json)
    if args.laws:
        from rehab_tools.bench.laws import run_laws_bench

        run_laws_bench(steps=args.steps, json_out=args.json)
    if args.loop:
        from rehab_tools.bench.loop import run_loop_bench

        report = run_loop_bench(steps=args.steps, duration_s=args.duration, json_out=args.json,
                                parts=("transport", "lockstep"))
        ok = ok and report.get("ok", False)
    if args.analysis:
        from rehab_tools.bench.analysis import run_analysis_bench

        if not (args.minutes > 0 and args.short_minutes > 0):
            print("rehab bench: --minutes and --short-minutes must be positive", file=sys.stderr)
            return 2
        run_analysis_bench(minutes=args.minutes, short_minutes=args.short_minutes, json_out=args.json,
                           keep=args.keep_bags, with_load_session=not args.no_load_session)
    return 0 if ok else 1


def register(sub) -> None:
    s = sub.add_parser("bench", help="benchmarks that print figures")
    s.add_argument("--loop", action="store_true", help="only the transport round trip and lockstep steps per second "
                   "(no flag: the whole loop suite, realtime and batch included)")
    s.add_argument("--realtime-s", type=float, default=60.0, help="length of the realtime run [s]")
    s.add_argument("--parts", default="", metavar="A,B", help="the loop suite's parts to run (transport, lockstep, "
                   "realtime, batch, estop, reader, screen; default all; writer: the bag's sender, loop thread vs "
                   "a thread of its own, alternated realtime runs, not in the default suite)")
    s.add_argument("--laws", action="store_true", help="compute time per control step of every law, in-process")
    s.add_argument("--steps", type=int, default=3000, help="round trips (--loop) or control steps (--laws)")
    s.add_argument("--duration", type=float, default=10.0, help="simulated seconds of the lockstep run")
    s.add_argument("--analysis", action="store_true",
                   help="bag analysis throughput vs rosbags' raw read rate, and its memory, on synthetic bags")
    s.add_argument("--minutes", type=float, default=10.0, help="--analysis: length of the long bag [min]")
    s.add_argument("--short-minutes", type=float, default=2.0, help="--analysis: length of the short bag [min]")
    s.add_argument("--keep-bags", default=None, metavar="DIR",
                   help="--analysis: write (or reuse) the synthetic bags in DIR instead of a temporary one")
    s.add_argument("--no-load-session", action="store_true",
                   help="--analysis: skip the foundation's in-memory loader")
    s.add_argument("--batch", action="store_true",
                   help="the in-process batch runner's real-time factor on the zhang2011 and pan2013 node sets")
    s.add_argument("--nodeset", action="append", default=None, metavar="NAME",
                   help="--batch: time this node set instead (repeatable)")
    s.add_argument("--repeats", type=int, default=3, help="--batch: runs per node set, the best counts")
    s.add_argument("--screen", action="store_true",
                   help="the realtime loop with the therapist's live page open (web node + headless Chromium) vs not")
    s.add_argument("--screen-s", type=float, default=20.0, help="--screen: seconds of each realtime run")
    s.add_argument("--studies", action="store_true",
                   help="a claim map's cells/s at 1 and 2 Dask workers, the scaling, a 64-worker projection")
    s.add_argument("--cells", type=int, default=8, help="--studies: cells of the map")
    s.add_argument("--canopen", action="store_true",
                   help="the CANopen driver's realtime loop over emulated CiA 402 drives in their own process: "
                   "hardware.canopen.<rate>hz.* (--realtime-s seconds each)")
    s.add_argument("--rate", type=float, action="append", default=None, metavar="HZ",
                   help="--canopen: loop rate (repeatable; default 500 and 1000)")
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=cmd_bench)
