"""rehab play BAG: republish a recorded session on ROS 2 with its original timing.

Runs the player node (``ros2 run rehab_bag player`` does the same) in this
process, in the environment's ROS_DOMAIN_ID. The bag and the options are
checked first, so a bad bag is a one-line message and exit code 2.
"""
from __future__ import annotations

import argparse
import sys
from collections.abc import Mapping
from typing import Any


def _yaml_str(text: str) -> str:
    """A parameter value that YAML reads back as exactly this string."""
    return "'" + text.replace("'", "''") + "'"


def _yaml_list(items: list[str]) -> str:
    return "[" + ", ".join(_yaml_str(x) for x in items) + "]"


def player_arguments(args: argparse.Namespace) -> list[str]:
    """The ``--ros-args`` of the player node for these options."""
    params = {
        "bag_path": _yaml_str(str(args.bag)),
        "rate": repr(float(args.rate)),
        "loop": "true" if args.loop else "false",
        "paused": "true" if args.paused else "false",
        "topics": _yaml_list(args.topics or ["*"]),
        "exclude": _yaml_list(args.exclude or [""]),
        "start_s": repr(float(args.start)),
        "duration_s": repr(float(args.duration)),
        "clock_hz": repr(float(args.clock)),
        "wait_subscribers": str(int(args.wait_subscribers)),
    }
    out = ["--ros-args", "-r", f"__node:={args.name}"]
    for k, v in params.items():
        out += ["-p", f"{k}:={v}"]
    return out


def unplayable(topics: Mapping[str, Any], undecodable: dict[str, str]) -> dict[str, str]:
    """topic -> why it cannot be published here (its Python message type is not installed, or its
    messages are not CDR)."""
    from rehab_contracts.messages import message_class

    out = {}
    for topic, info in topics.items():
        why = undecodable.get(topic, "")
        if "not CDR" in why:
            out[topic] = why
            continue
        try:
            message_class(info.msgtype)
        except (ImportError, AttributeError, ValueError):
            out[topic] = f"type {info.msgtype} is not installed here"
    return out


def cmd_play(args: argparse.Namespace) -> int:
    from rehab_bag.playback import PlaybackError, select_topics
    from rehab_bag.reader import BagReadError, BagStream
    from rehab_contracts.topics import CLOCK

    if not args.rate > 0:
        print("rehab play: --rate must be positive", file=sys.stderr)
        return 2
    try:
        with BagStream(args.bag) as bag:
            if bag.message_count == 0:
                listed = sum((bag.declared or {}).values())
                raise BagReadError(f"bag {args.bag} is empty: it contains no messages"
                                   + (f" (its metadata.yaml lists {listed})" if listed else ""))
            chosen = select_topics(bag.topics, args.topics or ["*"], args.exclude or [])
            bad = unplayable({t: bag.topics[t] for t in chosen}, bag.undecodable)
            length_s = (bag.end_ns - bag.start_ns) * 1e-9
            if args.start >= length_s:
                raise PlaybackError(f"--start {args.start:g} s is past the end of the bag ({length_s:.3f} s)")
            notes = bag.count_notes()
    except (BagReadError, PlaybackError) as exc:
        print(f"rehab play: {exc}", file=sys.stderr)
        return 2
    for topic, why in sorted(bad.items()):
        print(f"rehab play: cannot play {topic}: {why}", file=sys.stderr)
    if bad and not args.skip_bad:
        print(f"rehab play: {len(bad)} topic(s) of {args.bag} cannot be played (--skip-bad plays the others)",
              file=sys.stderr)
        return 2
    chosen = [t for t in chosen if t not in bad]
    if not chosen:
        print(f"rehab play: bag {args.bag}: no topic left to play", file=sys.stderr)
        return 2
    for note in notes:
        print(f"rehab play: note: {note} (the storage's messages are played)", file=sys.stderr)
    played = sum(bag.topics[t].count for t in chosen if not (args.clock and t == CLOCK))
    print(f"[rehab play] {args.bag}: {len(chosen)} topics, {played} messages, {length_s:.3f} s of bag at rate "
          f"{args.rate:g}{' (loop)' if args.loop else ''}", flush=True)
    from rehab_bag.player_node import main

    args.exclude = list(args.exclude or []) + sorted(bad)
    return main(player_arguments(args))


def register(sub: Any) -> None:
    s = sub.add_parser("play", help="play a recorded session back into the graph (original timing x rate)")
    s.add_argument("bag", help="bag directory (or .mcap/.db3 file)")
    s.add_argument("--rate", type=float, default=1.0, help="playback speed (bag s per wall s)")
    s.add_argument("--loop", action="store_true", help="start again at the end")
    s.add_argument("--topics", nargs="+", default=[], metavar="TOPIC", help="only these topics (globs allowed)")
    s.add_argument("--exclude", nargs="+", default=[], metavar="TOPIC", help="not these topics (globs allowed)")
    s.add_argument("--start", type=float, default=0.0, help="start this far into the bag [s]")
    s.add_argument("--duration", type=float, default=0.0, help="play this much of the bag [s]; 0 = to the end")
    s.add_argument("--clock", type=float, nargs="?", const=100.0, default=0.0, metavar="HZ",
                   help="publish /clock from the bag at HZ (default 100) instead of a recorded /clock")
    s.add_argument("--wait-subscribers", type=int, default=0, metavar="N",
                   help="wait until every played topic has N subscribers before starting")
    s.add_argument("--paused", action="store_true", help="start paused (rehab param set /player paused false)")
    s.add_argument("--name", default="player", help="node name")
    s.add_argument("--skip-bad", action="store_true",
                   help="play the other topics when some cannot be played (type not installed, not CDR)")
    s.set_defaults(func=cmd_play)
