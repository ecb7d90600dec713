"""The therapist's screen with the graph behind it (`rehab session web`):
the launcher rehab_hmi's web node calls to bring up the akdogan2011 node set
for a patient, and the bag plots of its results pages.

The node set runs with no duration (until the screen stops or another
patient's session starts), the hmi holding the limb between exercises
(`idle_hold`), so that several exercises run one after another in one graph
and one bag; each starts through /rehab/hmi/start_exercise. The simulated
patient is relaxed (passive), whatever the exercise: give a scenario file
for another behaviour. The web node's process holds the session's ROS domain
lease, and the node set runs in the same domain.
"""
from __future__ import annotations

import threading
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from rehab_hmi.core.exercise_plan import ExerciseSpec
from rehab_hmi.core.profile import Profile
from rehab_hmi.core.rules import RuleBook
from rehab_tools.isolation import DomainLease
from rehab_tools.nodeset import NodeSetError, load_nodeset
from rehab_tools.runner import RunResult, run_nodeset
from rehab_tools.session_graph import patient_overrides

MAX_POINTS = 2000


class GraphLauncher:
    def __init__(self, lease: DomainLease, rules: RuleBook, bags: Path, *, mode: str = "lockstep",
                 scenario: Path | None = None, rules_file: str | None = None, log=print) -> None:
        self.lease, self.rules, self.bags, self.mode = lease, rules, bags, mode
        self.scenario, self.rules_file, self.log = scenario, rules_file, log
        self.lock = threading.Lock()
        self.thread: threading.Thread | None = None
        self.stop_event = threading.Event()
        self.patient: str | None = None
        self.bag: Path | None = None
        self.result: RunResult | None = None
        self.error = ""

    def running(self) -> bool:
        return self.thread is not None and self.thread.is_alive()

    def state(self) -> dict[str, Any]:
        note = self.error or ("; ".join(self.result.problems) if self.result and not self.running() else "")
        return {"running": self.running(), "patient": self.patient if self.running() else None,
                "bag": str(self.bag) if self.bag else None, "mode": self.mode, "note": note}

    def ensure(self, prof: Profile, spec: ExerciseSpec) -> str:
        """The graph for this patient, started if it is not running (another patient's is stopped first)."""
        with self.lock:
            if self.running() and self.patient == prof.patient_id:
                return str(self.bag)
            self._stop()
            stamp = datetime.now().strftime("%Y%m%d_%H%M%S_%f")
            bag = self.bags / f"akdogan2011_{prof.patient_id}_web_{stamp}"
            scen = yaml.safe_load(self.scenario.read_text()) if self.scenario else \
                {"patient": {"behaviour": "relaxed", "joint": spec.joint}}
            overrides = patient_overrides(prof, spec, self.rules, bag.parent / (bag.name + ".session"), scen)
            overrides += ["hmi.idle_hold=true", f"hmi.movement={spec.movement}"]
            if self.rules_file:
                overrides.append(f"hmi.rules_file={Path(self.rules_file).resolve()}")
            ns = load_nodeset("akdogan2011")
            ns.duration_s = None
            if self.mode == "realtime" and not ns.processes:   # one process per node misses 1 ms periods
                ns.processes = {"loop": [n.name for n in ns.nodes]}
            self.stop_event = threading.Event()
            self.patient, self.bag, self.result, self.error = prof.patient_id, bag, None, ""

            def run() -> None:
                try:
                    self.result = run_nodeset(ns, duration_s=None, mode=self.mode, bag=bag, overrides=overrides,
                                              log=self.log, lease=self.lease, stop=self.stop_event)
                except NodeSetError as exc:
                    self.error = str(exc)
                    self.log(f"[rehab session web] {exc}")

            self.thread = threading.Thread(target=run, name="graph", daemon=True)
            self.thread.start()
            return str(bag)

    def _stop(self) -> None:
        if self.thread is not None:
            self.stop_event.set()
            self.thread.join(timeout=60)
            self.thread = None

    def close(self) -> None:
        with self.lock:
            self._stop()

    def series(self, session: dict[str, Any]) -> dict[str, Any] | None:
        """The exercise joint's desired and actual angle and its torque from the session's bag, over the
        exercise's window (its metrics' bag_window_s), at most MAX_POINTS samples."""
        from rehab_bag.reader import load_session

        bag = session.get("bag_path")
        if not bag:
            return None
        if self.running() and self.bag is not None and Path(bag) == self.bag:
            return {"note": "the bag is still being recorded: its plots are here once the graph has stopped "
                            "(another patient's session, or the screen stopped)"}
        try:
            s = load_session(bag)
        except Exception as exc:  # noqa: BLE001 - any unreadable bag is a note on the page, not an error page
            return {"note": f"cannot read the bag {bag}: {exc}"}
        joint = self.rules.movement(session["movement"])["joint"]
        j = s.joint_names.index(joint)
        window = (session.get("metrics") or {}).get("bag_window_s")
        t0, t1 = (window if window else (s.state_t[0] if s.state_t.size else 0.0, float("inf")))
        keep = (s.state_t >= t0) & (s.state_t <= t1)
        idx = np.nonzero(keep)[0]
        step = max(1, idx.size // MAX_POINTS)
        idx = idx[::step]
        t = s.state_t[idx]
        qd = np.interp(t, s.ref_t, s.qd[:, j]) if s.ref_t.size else np.full(t.shape, np.nan)
        tau = np.interp(t, s.cmd_t, s.tau[:, j]) if s.cmd_t.size else np.full(t.shape, np.nan)
        return {"joint": joint, "t": t.tolist(), "q_deg": np.degrees(s.q[idx, j]).tolist(),
                "qd_deg": np.degrees(qd).tolist(), "tf": t.tolist(), "force_n": tau.tolist(), "sensor": "torque [N m]",
                # the 3D replay: every joint's angle at the same samples, and the URDF the bag recorded
                "joints": list(s.joint_names), "q_all_deg": np.degrees(s.q[idx, :]).T.tolist(),
                "urdf": robot_description_of(bag),
                "note": "" if window else "the whole bag (no exercise window recorded)"}


def robot_description_of(bag: str | Path) -> str | None:
    """The last /robot_description a bag recorded (the plant latches it), or None."""
    from rehab_bag.reader import BagStream
    from rehab_contracts.topics import ROBOT_DESCRIPTION

    urdf = None
    with BagStream(bag) as stream:
        for _topic, _t, msg in stream.decoded([ROBOT_DESCRIPTION]):
            urdf = msg.data
    return urdf
