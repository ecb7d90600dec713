"""rehab topic list|info|echo|hz: the topics of a running graph (like ``ros2 topic``).

Runs in the environment's ROS_DOMAIN_ID (``rehab up`` prints the one of its
node set), e.g. ``ROS_DOMAIN_ID=88 rehab topic hz /joint_states``.
"""
from __future__ import annotations

import argparse
import json
import sys
import time


def _err(msg: str) -> int:
    print(f"rehab topic: {msg}", file=sys.stderr)
    return 2


def cmd_list(args: argparse.Namespace, g) -> int:
    g.settle()
    for t in g.topics(include_hidden=args.all):
        line = t.name
        if args.show_types or args.verbose:
            line += f" [{', '.join(t.types)}]"
        if args.verbose:
            line += f"  {t.publishers} publisher(s), {t.subscribers} subscriber(s)"
        print(line)
    return 0


def _qos_text(q) -> str:
    text = f"{q.reliability.name.lower()}, {q.durability.name.lower()}"
    if q.history.name.lower() not in ("unknown", "system_default"):
        text += f", {q.history.name.lower()} {q.depth}"
    return text


def cmd_info(args: argparse.Namespace, g) -> int:
    g.settle()
    msgtype = g.wait_for_topic(args.topic, args.timeout)
    pubs, subs = g.publishers_info(args.topic), g.subscriptions_info(args.topic)
    print(f"Type: {msgtype}")
    print(f"Publisher count: {len(pubs)}")
    for i in pubs:
        print(f"  {i.node_namespace.rstrip('/')}/{i.node_name}: {_qos_text(i.qos_profile)}")
    print(f"Subscription count: {len(subs)}")
    for i in subs:
        print(f"  {i.node_namespace.rstrip('/')}/{i.node_name}: {_qos_text(i.qos_profile)}")
    return 0


def cmd_echo(args: argparse.Namespace, g) -> int:
    import yaml

    from rehab_tools.introspection import message_to_data

    count = 1 if args.once else args.count
    got = {"n": 0}

    def on_msg(msg) -> None:
        if count and got["n"] >= count:
            return
        got["n"] += 1
        data = message_to_data(msg, arrays=not args.no_arr)
        for part in (args.field.split(".") if args.field else []):
            data = data[part] if isinstance(data, dict) and part in data else None
        if args.json:
            print(json.dumps(data), flush=True)
        else:
            text = yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=120).rstrip()
            print(text + "\n---", flush=True)

    sub, _ = g.subscribe(args.topic, on_msg, timeout=args.timeout)
    end = time.monotonic() + args.duration if args.duration else None
    try:
        while not (count and got["n"] >= count) and (end is None or time.monotonic() < end):
            g.executor.spin_once(timeout_sec=0.05)
    finally:
        g.node.destroy_subscription(sub)
    if count and got["n"] < count:
        print(f"rehab topic echo: {got['n']} of {count} message(s) within {args.duration:g} s",
              file=sys.stderr)
        return 1
    return 0


def cmd_hz(args: argparse.Namespace, g) -> int:
    from rehab_tools.rates import RateMeter

    meter = RateMeter(args.window)
    sub, _ = g.subscribe(args.topic, lambda _raw: meter.add(time.monotonic()), raw=True, timeout=args.timeout)
    start = time.monotonic()
    next_print = start + 1.0
    try:
        while not args.duration or time.monotonic() - start < args.duration:
            g.executor.spin_once(timeout_sec=0.02)
            if not args.json and time.monotonic() >= next_print:
                next_print += 1.0
                rep = meter.report()
                print(rep.format() if rep else "no new messages", flush=True)
    finally:
        g.node.destroy_subscription(sub)
    rep = meter.report()
    if args.json:
        print(json.dumps({"topic": args.topic, "messages": meter.messages,
                          **({} if rep is None else {"rate_hz": rep.rate_hz, "min_s": rep.min_s,
                                                     "max_s": rep.max_s, "std_s": rep.std_s,
                                                     "window": rep.window})}))
    return 0 if rep is not None else 1


def cmd_topic(args: argparse.Namespace, graph=None) -> int:
    """Run the action; ``graph`` is an open GraphClient to reuse (else one is made for the call)."""
    from rehab_tools.introspection import run_action

    return run_action("topic", {"list": cmd_list, "info": cmd_info, "echo": cmd_echo, "hz": cmd_hz}, args, graph, interrupted_code=0)


def register(sub) -> None:
    s = sub.add_parser("topic", help="topics of a running graph: list, info, echo, hz (like ros2 topic)")
    s.add_argument("--discovery", type=float, default=3.0, help="wait at most this long for discovery [s]")
    acts = s.add_subparsers(dest="action", required=True)
    a = acts.add_parser("list", help="the topics")
    a.add_argument("-t", "--show-types", action="store_true")
    a.add_argument("-v", "--verbose", action="store_true", help="types and publisher/subscriber counts")
    a.add_argument("-a", "--all", action="store_true", help="also hidden topics")
    a = acts.add_parser("info", help="type, publishers and subscribers with their QoS")
    a.add_argument("topic")
    a.add_argument("--timeout", type=float, default=5.0)
    a = acts.add_parser("echo", help="print the messages of a topic")
    a.add_argument("topic")
    a.add_argument("--once", action="store_true", help="one message, then exit")
    a.add_argument("-n", "--count", type=int, default=0, help="exit after N messages")
    a.add_argument("--field", default="", help="print only this field (a.b.c)")
    a.add_argument("--no-arr", action="store_true", help="summarise arrays")
    a.add_argument("--json", action="store_true", help="one JSON object per message")
    a.add_argument("--timeout", type=float, default=5.0, help="wait this long for a publisher [s]")
    a.add_argument("--duration", type=float, default=0.0, help="give up after this long [s]; 0 = never")
    a = acts.add_parser("hz", help="the rate of a topic")
    a.add_argument("topic")
    a.add_argument("-w", "--window", type=int, default=10000, help="periods averaged")
    a.add_argument("--duration", type=float, default=0.0, help="stop after this long [s]; 0 = at Ctrl-C")
    a.add_argument("--json", action="store_true", help="print one JSON summary at the end")
    a.add_argument("--timeout", type=float, default=5.0, help="wait this long for a publisher [s]")
    for p in acts.choices.values():
        p.set_defaults(func=cmd_topic)
