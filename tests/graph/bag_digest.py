"""Per-topic digests of a bag's payloads (the lockstep bag's fingerprint).

`python tests/graph/bag_digest.py NODESET DURATION OUT.json [--distributed]`
records NODESET for DURATION s in lockstep with the installed code and
writes, per topic, the message count and the SHA-256 of the payloads in
order: the fixture the managed loop's bag is checked against
(tests/graph/test_managed_loop.py; fixtures/<set>_lockstep_1s.json). The committed fixture was recorded by
the code before the loop manager existed (the composed graph of the direct
bus), so the test holds the bag to what it was."""
from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

#: the plant's /diagnostics reports hold wall-clock times: not part of the fingerprint
UNSTABLE = frozenset({"/diagnostics"})


def digest(bag: Path) -> dict[str, dict[str, object]]:
    from rehab_bag.reader import BagStream

    out: dict[str, tuple[int, object]] = {}
    with BagStream(bag) as r:
        for topic, _, raw in r.messages():
            if topic in UNSTABLE:
                continue
            n, h = out.get(topic, (0, hashlib.sha256()))
            h.update(len(raw).to_bytes(4, "little"))
            h.update(bytes(raw))
            out[topic] = (n + 1, h)
    return {t: {"count": n, "sha256": h.hexdigest()} for t, (n, h) in sorted(out.items())}


def main(argv: list[str]) -> int:
    import tempfile

    from rehab_tools.nodeset import load_nodeset
    from rehab_tools.runner import run_nodeset

    name, duration, out = argv[0], float(argv[1]), Path(argv[2])
    with tempfile.TemporaryDirectory() as tmp:
        res = run_nodeset(load_nodeset(name), duration_s=duration, bag=Path(tmp) / "bag", log=print,
                          wall_timeout_s=300, distributed="--distributed" in argv)
        if not res.ok:
            print(res.problems, file=sys.stderr)
            return 1
        out.write_text(json.dumps({"nodeset": name, "duration_s": duration, "topics": digest(res.bag)},
                                  indent=1, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
