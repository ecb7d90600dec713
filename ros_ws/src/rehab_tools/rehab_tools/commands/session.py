"""rehab session start|list|show: a therapy session on the simulated robot, recorded.

    rehab session start --patient ID --exercise NAME [--movement knee_flexion] [--level L] [--rom A B]
                        [--speed DEG_S] [--reps N] [--load KG] [--duration S] [--scenario FILE]
    rehab session list [--patient ID]
    rehab session show ID [--plot FILE.png]
    rehab session web [--host 127.0.0.1] [--port 8080] [--password-file F] [--tls-cert C --tls-key K]
                      [--mode lockstep|realtime]

`start` checks the exercise against the rules and the patient (and refuses it
with the reason, recorded as a refused session), writes the patient's
Physiotherobot URDF and the simulated patient's scenario, runs the akdogan2011
node set (plant, controller, hmi, recorder) in lockstep and starts the exercise
through the hmi's /rehab/hmi/start_exercise (as the screen does: `web`),
records the bag under bags/, and stores the results, the stops and (teach) the taught motion in the
database. `show` prints a session and plots ROM and forces over the patient's
sessions as a PNG.
"""
from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Mapping
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypedDict

import yaml

from rehab_tools.hmi_db import add_db_argument, format_sessions, open_db

if TYPE_CHECKING:
    from rehab_tools.nodeset import NodeSet
    from rehab_tools.runner import RunResult


class SessionOutput(TypedDict):
    """``rehab session start --json``: the session as the database holds it (rehab_hmi.core.database's
    record: id, patient, exercise, parameters, outcome, results, stops, ...) and the node set's problems."""

    session: dict[str, Any] | None
    problems: list[str]


def cmd_start(args: argparse.Namespace) -> int:
    from rehab_hmi.core.exercise_plan import ExerciseRequest, Refusal, plan_exercise
    from rehab_hmi.core.rules import RuleError, load_rules
    from rehab_hmi.hmi_messages import start_request
    from rehab_hmi.web.records import record_results
    from rehab_tools.nodeset import NodeSetError, load_nodeset
    from rehab_tools.scenarios import default_scenario, expected_duration_s
    from rehab_tools.session_graph import patient_overrides

    out = (lambda m: print(m, file=sys.stderr)) if args.json else print
    try:
        rules = load_rules(args.rules)
    except RuleError as exc:
        print(f"rehab session start: {exc}", file=sys.stderr)
        return 2
    db = open_db(args)
    with db:
        prof = db.patient(args.patient)
        if prof is None:
            print(f"rehab session start: unknown patient {args.patient} (rehab patient list)", file=sys.stderr)
            return 2
        req = ExerciseRequest(args.exercise, args.movement, args.level or "", tuple(args.rom or ()), args.speed or 0.0,
                              args.reps or 0, args.load or 0.0, args.duration or 0.0)
        params = {"exercise": args.exercise, "movement": args.movement, "level": args.level, "rom_deg": args.rom,
                  "speed_deg_s": args.speed, "repetitions": args.reps, "load_kg": args.load}
        try:
            spec = plan_exercise(rules, prof, req)
            teaching = None
            if args.exercise in ("replay", "reactive"):
                band = rules.data["robototherapy"]["teaching_weight_band_kg"]
                teaching = db.choose_teaching(args.movement, prof.patient_id, prof.mass_kg, band)
                if teaching is None:
                    raise Refusal(f"{args.exercise} needs a stored teaching of {args.movement} by this patient or "
                                  f"one within {band:g} kg of {prof.mass_kg:g} kg: run a teach session first")
                if not args.rom:   # the taught range is the exercise's ROM
                    req = ExerciseRequest(req.exercise, req.movement, req.level,
                                          (round(teaching.min_position_deg, 3), round(teaching.max_position_deg, 3)),
                                          req.speed_deg_s, req.repetitions, req.load_kg, req.duration_s)
                    args.rom = list(req.rom_deg)
                    spec = plan_exercise(rules, prof, req)
        except Refusal as exc:
            sid = db.start_session(prof.patient_id, args.exercise, args.movement, params)
            db.finish_session(sid, "refused", str(exc))
            print(f"rehab session start: refused (session {sid} recorded as refused): {exc}", file=sys.stderr)
            return 2
        root = Path.cwd()
        stamp = datetime.now().strftime("%Y%m%d_%H%M%S_%f")
        bag = Path(args.bag) if args.bag else root / "bags" / f"akdogan2011_{prof.patient_id}_{args.exercise}_{stamp}"
        work = bag.parent / (bag.name + ".session")
        scen = yaml.safe_load(Path(args.scenario).read_text()) if args.scenario else default_scenario(spec)
        results_file = work / "results.json"
        overrides = patient_overrides(prof, spec, rules, work, scen) + [
            f"hmi.movement={args.movement}", f"hmi.duration_s={float(args.duration or 0.0)}",
            f"hmi.results_file={results_file}"]
        if args.rules:
            overrides.append(f"hmi.rules_file={Path(args.rules).resolve()}")
        if teaching is not None:
            tf = work / "teaching.json"
            tf.write_text(json.dumps({**teaching.data, "max_force_n": teaching.max_force_n}))
            overrides.append(f"hmi.teaching_file={tf}")
        duration = expected_duration_s(spec)
        sid = db.start_session(prof.patient_id, args.exercise, args.movement, spec.parameters(), str(bag))
        out(f"[rehab session] session {sid}: {args.exercise} on {args.movement} for {prof.patient_id}, "
            f"{duration:.1f} s simulated; bag {bag}")
        try:
            res, refused = run_through_service(start_request(prof, req), load_nodeset("akdogan2011"), duration,
                                               bag, overrides, out)
        except NodeSetError as exc:
            db.finish_session(sid, "failed", str(exc))
            print(f"rehab session start: {exc}", file=sys.stderr)
            return 2
        if refused:
            db.finish_session(sid, "refused", refused)
            print(f"rehab session start: the hmi refused (session {sid}): {refused}", file=sys.stderr)
            return 2
        if not results_file.is_file():
            why = "; ".join(res.problems) or "the hmi wrote no results"
            db.finish_session(sid, "failed", why)
            print(f"rehab session start: session {sid} failed: {why}", file=sys.stderr)
            return 1
        r = json.loads(results_file.read_text())
        outcome = record_results(db, sid, r)
        if args.exercise == "teach" and r.get("teaching"):
            t = r["teaching"]
            tid = db.add_teaching(prof.patient_id, sid, args.movement, prof.mass_kg,
                                  {k: t[k] for k in ("t", "q_deg", "f_n")}, t["max_force_n"], t["min_position_deg"],
                                  t["max_position_deg"])
            out(f"[rehab session] stored teaching {tid} ({len(t['t'])} samples, max force {t['max_force_n']:.1f} N)")
        s = db.session(sid)
    if args.json:
        output: SessionOutput = {"session": s, "problems": res.problems}
        print(json.dumps(output, default=str))
    else:
        print(format_session(s))
        if res.problems:
            print("node set problems: " + "; ".join(res.problems))
    return 0 if outcome in ("completed", "stopped") else 1


def run_through_service(request: Any, ns: NodeSet, duration: float, bag: Path, overrides: list[str],
                        log: Callable[[str], None]) -> tuple[RunResult, str]:
    """Bring up the node set (the hmi without an exercise) and start the exercise through the hmi's
    /rehab/hmi/start_exercise, as the screen does; (the run's result, the hmi's refusal or "")."""
    import os
    import threading

    from rehab_tools.hmi_client import start_exercise
    from rehab_tools.isolation import DomainLease, isolated_env
    from rehab_tools.runner import run_nodeset

    with DomainLease() as lease:
        saved = dict(os.environ)
        assert lease.domain_id is not None   # held from DomainLease.__enter__ on
        os.environ.update(isolated_env(lease.domain_id))
        stop = threading.Event()
        out: dict[str, Any] = {}

        def run() -> None:
            try:
                out["result"] = run_nodeset(ns, duration_s=duration, bag=bag, overrides=overrides, log=log,
                                            lease=lease, stop=stop)
            except Exception as exc:  # noqa: BLE001 - handed to the caller below
                out["error"] = exc

        graph = threading.Thread(target=run, name="graph")
        graph.start()
        try:
            accepted, reason = start_exercise(request, alive=graph.is_alive)
            if not accepted:
                stop.set()
            graph.join()
        finally:
            stop.set()
            graph.join()
            os.environ.clear()
            os.environ.update(saved)
    if "error" in out:
        raise out["error"]
    return out["result"], ("" if accepted else reason)


def format_session(s: Mapping[str, Any]) -> str:
    p = s["parameters"]
    lines = [f"session {s['id']}: patient {s['patient_id']}, {s['exercise']} on {s['movement']}, {s['outcome']}"
             + (f" ({s['reason']})" if s["reason"] else ""),
             f"  started {s['started_at']}, ended {s['ended_at'] or '-'}; bag {s['bag_path'] or '-'}"]
    if p:
        def fmt(v: object) -> str:
            if isinstance(v, float):
                return f"{v:g}" if abs(v) >= 1e-3 else "0"
            if isinstance(v, list):
                return "[" + ", ".join(fmt(x) for x in v) + "]"
            return str(v)

        lines.append("  parameters: " + ", ".join(f"{k} {fmt(v)}" for k, v in p.items() if v not in (None, "", 0, 0.0)))
    if s.get("rom_min_deg") is not None:
        lines.append(f"  ROM reached {s['rom_min_deg']:.1f}..{s['rom_max_deg']:.1f} deg, peak force "
                     f"{s['peak_force_n']:.1f} N, peak speed {s['peak_speed_deg_s']:.1f} deg/s, repetitions "
                     f"{s['repetitions']}")
    m = s.get("metrics") or {}
    keys = [k for k in m if k not in ("phases", "outcome")]
    if keys:
        lines.append("  " + ", ".join(f"{k} {round(m[k], 3) if isinstance(m[k], float) else m[k]}" for k in keys))
    if m.get("phases"):
        lines.append("  modes: " + " -> ".join(f"{ph['phase']} ({ph['law']}, {ph['t']:.2f} s)" for ph in m["phases"]))
    for st in s.get("stops", []):
        lines.append(f"  stop at {st['t_s']:.3f} s: category {st['category']} ({st['event']}): {st['reason']}")
    return "\n".join(lines)


def cmd_list(args: argparse.Namespace) -> int:
    with open_db(args) as db:
        rows = db.sessions(args.patient)
    print(format_sessions(rows) if rows else "no sessions yet")
    return 0


def plot_history(rows: list[dict[str, Any]], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    done = [r for r in rows if r.get("rom_min_deg") is not None]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    x = list(range(1, len(done) + 1))
    labels = [f"{r['id']}\n{r['exercise']}" for r in done]
    ax1.vlines(x, [r["rom_min_deg"] for r in done], [r["rom_max_deg"] for r in done], lw=6, color="tab:blue")
    ax1.set_ylabel("ROM reached [deg]")
    ax1.set_title(title)
    ax1.grid(alpha=0.3)
    ax2.bar(x, [r["peak_force_n"] for r in done], color="tab:orange")
    for xi, r in zip(x, done, strict=False):
        if r.get("n_stops"):
            ax2.annotate("stop", (xi, r["peak_force_n"]), ha="center", va="bottom", color="red")
    ax2.set_ylabel("peak force [N]")
    ax2.set_xticks(x, labels, fontsize=7)
    ax2.set_xlabel("session")
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def cmd_show(args: argparse.Namespace) -> int:
    with open_db(args) as db:
        s = db.session(args.id)
        if s is None:
            print(f"rehab session show: unknown session {args.id}", file=sys.stderr)
            return 2
        history = db.sessions(s["patient_id"])
    print(format_session(s))
    png = Path(args.plot) if args.plot else Path.cwd() / f"session_{s['patient_id']}_history.png"
    plot_history(history, png, f"patient {s['patient_id']}: ROM and peak force over {len(history)} sessions")
    print(f"  plot of the patient's sessions: {png}")
    return 0


def cmd_web(args: argparse.Namespace) -> int:
    """The therapist's screen with the graph behind it (rehab_tools.web_session)."""
    import os

    from rehab_hmi.core.rules import RuleError, load_rules
    from rehab_hmi.web_node import serve
    from rehab_tools.isolation import DomainLease, isolated_env
    from rehab_tools.nodeset import NodeSetError
    from rehab_tools.web_session import GraphLauncher

    try:
        rules = load_rules(args.rules)
        lease = DomainLease(args.domain_id).__enter__()
    except (RuleError, NodeSetError) as exc:
        print(f"rehab session web: {exc}", file=sys.stderr)
        return 2
    try:
        assert lease.domain_id is not None   # held from DomainLease.__enter__ on
        os.environ.update(isolated_env(lease.domain_id))
        launcher = GraphLauncher(lease, rules, Path(args.bags).resolve(), mode=args.mode,
                                 scenario=Path(args.scenario) if args.scenario else None, rules_file=args.rules,
                                 log=lambda m: print(m, flush=True))
        ros = ["web", "--ros-args", "-p", f"host:={args.host}", "-p", f"port:={args.port}"]
        for name, value in (("db", args.db), ("password_file", args.password_file), ("rules_file", args.rules),
                            ("tls_cert", args.tls_cert), ("tls_key", args.tls_key)):
            if value:
                ros += ["-p", f"{name}:={Path(value).resolve()}"]
        print(f"[rehab session web] ROS_DOMAIN_ID={lease.domain_id}; bags under {args.bags}; {args.mode}", flush=True)
        return serve(ros, launcher)
    finally:
        lease.__exit__(None, None, None)


def register(sub: Any) -> None:
    p = sub.add_parser("session", help="therapy sessions: start (on the simulated robot, recorded), list, show")
    ps = p.add_subparsers(dest="session_command", required=True)
    st = ps.add_parser("start", help="run an exercise for a patient on the simulated robot and record it")
    st.add_argument("--patient", required=True, help="patient id (rehab patient list)")
    st.add_argument("--exercise", required=True, help="passive, active, active_assistive, isometric, isotonic, "
                    "isokinetic, teach, replay, reactive")
    st.add_argument("--movement", default="knee_flexion", choices=("knee_flexion", "hip_flexion", "hip_abduction"))
    st.add_argument("--level", default=None, help="isotonic: low, medium, high, very_high")
    st.add_argument("--rom", type=float, nargs=2, metavar=("A", "B"), help="ROM [deg]: start A, far end B")
    st.add_argument("--speed", type=float, default=None, help="speed [deg/s]")
    st.add_argument("--reps", type=int, default=None, help="repetitions")
    st.add_argument("--load", type=float, default=None, help="isometric load [kg]")
    st.add_argument("--duration", type=float, default=None, help="teach/active: seconds to watch")
    st.add_argument("--scenario", default=None, help="the simulated patient/therapist (YAML; default per exercise)")
    st.add_argument("--bag", default=None, help="bag directory (default bags/akdogan2011_<patient>_<exercise>_<date>)")
    st.add_argument("--json", action="store_true")
    st.set_defaults(func=cmd_start)
    ls = ps.add_parser("list", help="list sessions")
    ls.add_argument("--patient", default=None)
    ls.set_defaults(func=cmd_list)
    sh = ps.add_parser("show", help="one session's results, and a PNG of the patient's sessions")
    sh.add_argument("id", type=int)
    sh.add_argument("--plot", default=None, help="PNG file (default session_<patient>_history.png)")
    sh.set_defaults(func=cmd_show)
    w = ps.add_parser("web", help="the therapist's screen (a web page) with the graph behind it; prints its address")
    w.add_argument("--host", default="127.0.0.1", help="address to bind (beyond loopback needs --password-file)")
    w.add_argument("--port", type=int, default=8080, help="TCP port (0 = any free one)")
    w.add_argument("--password-file", default=None,
                   help="file holding the hashed password (python -m rehab_hmi.web.security < password)")
    w.add_argument("--tls-cert", default=None, help="TLS certificate (PEM): serve https (with --tls-key)")
    w.add_argument("--tls-key", default=None, help="TLS private key (PEM)")
    w.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep",
                   help="the graph's time (lockstep: exact, as fast as the machine goes)")
    w.add_argument("--bags", default="bags", help="directory for the sessions' bags")
    w.add_argument("--scenario", default=None, help="the simulated patient (YAML; default relaxed)")
    w.add_argument("--domain-id", type=int, default=None)
    w.set_defaults(func=cmd_web)
    for q in (st, ls, sh, w):
        add_db_argument(q)
        q.add_argument("--rules", default=None, help="rule file (default: the shipped akdogan2011 rules)")
