"""pstil_evaluator: the physical state of the training impaired limb (pan2013 §II).

For each plant step k it waits for the joint state k and the reference k,
takes the tracking errors e_p = q − q_ref and e_v = q̇ − q̇_ref per joint, and
publishes on /rehab/pstil the PSTIL of step k+1: eq. 1's features over the
last n errors (k+1−n … k), χp and χv (eq. 2, scaled into the paper's
domains), ρ per joint from the Mamdani inference of Table 1, ρ_max and the
disturbance level. The interpolator's dynamic strategy uses the PSTIL of
step k for the reference of step k+1, which it computes on state k: this
message comes a full step before it is needed. The computation is
``core/pstil/evaluator.py``; this node only moves messages.
"""
from __future__ import annotations

import numpy as np
from sensor_msgs.msg import JointState

from rehab_contracts import cdr_layout
from rehab_contracts.common_params import RATE_HZ, wait_subscribers
from rehab_contracts.diagnostics import WARN, Diagnostics, check_vector
from rehab_contracts.loop_manager import PUBLISH_RATE
from rehab_contracts.loop_roles import EVALUATOR
from rehab_contracts.node_main import run_node
from rehab_contracts.params import Param, declare_parameters, params_of, settings_from, start_only_guard
from rehab_contracts.qos import LOOP_DEPTH
from rehab_contracts.rehab_node import RehabNode
from rehab_contracts.stamps import period_ns, step_of
from rehab_contracts.topics import JOINT_STATES, PSTIL, REFERENCE
from rehab_control.core.pstil.evaluator import PstilEvaluator, PstilSettings
from rehab_msgs.msg import PstilState, Reference

PARAMETERS: list[Param] = [
    PUBLISH_RATE,
    RATE_HZ,
    wait_subscribers("the first PSTIL", PSTIL, "interpolator, recorder"),
    *params_of(PstilSettings),
]


class PstilEvaluatorNode(RehabNode):
    loop_role = EVALUATOR

    def __init__(self, **kwargs) -> None:
        super().__init__("pstil_evaluator", **kwargs)
        self.diag = Diagnostics(self, hardware_id="rehab_control")
        self.p = declare_parameters(self, PARAMETERS)
        self.add_on_set_parameters_callback(start_only_guard(PARAMETERS))
        self.settings = settings_from(PstilSettings, self.p)
        PstilEvaluator(1, self.settings)  # raises ValueError for inconsistent settings: refuse to start
        self.rate_hz = float(self.p["rate_hz"])
        self.names: list[str] | None = None
        self.evaluator: PstilEvaluator | None = None
        self.states: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self.refs: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self.next_step: int | None = None
        self.held: list[tuple[bytes, int]] = []
        self.lay: cdr_layout.Layout | None = None
        self._ls = None                  # managed: the loop's state of this period
        self.pub = self.loop_publisher(PstilState, PSTIL, rate_hz=self.p["publish_rate_hz"])
        self.loop_subscription(JointState, JOINT_STATES, self.on_state)
        self.loop_subscription(Reference, REFERENCE, self.on_reference)
        self.open_when_matched(self.pub, self.p["wait_subscribers"], self.publish_held)

    def publish_held(self) -> None:
        held, self.held = self.held, []
        for data, ns in held:
            self.pub.publish_cdr(data, ns)

    def on_state(self, msg: JointState) -> None:
        names = list(msg.name)
        if self.names is None:
            if len(set(names)) != len(names) or not names:
                self.diag.report(WARN, "rejected joint state", f"bad joint names {names}", stamp=msg.header.stamp)
                return
            self.names = names
            self.evaluator = PstilEvaluator(len(names), self.settings)
        vec = self.vectors(names, [msg.position, msg.velocity], "joint state", msg.header.stamp)
        if vec is None:
            return
        k = step_of(msg.header.stamp, self.rate_hz)
        self.states[k] = (vec[0], vec[1])
        self.try_evaluate()

    def on_reference(self, msg: Reference) -> None:
        if self.names is None:
            self.refs[int(msg.step)] = ("raw", msg)  # checked once the joint names are known
            return
        vec = self.vectors(list(msg.name), [msg.position, msg.velocity], "reference", msg.header.stamp)
        if vec is None:
            return
        self.refs[int(msg.step)] = (vec[0], vec[1])
        self.try_evaluate()

    def vectors(self, names: list[str], values, what: str, stamp) -> list[np.ndarray] | None:
        if sorted(names) != sorted(self.names) or len(names) != len(self.names):
            self.diag.report(WARN, f"rejected {what}", f"joints {names} do not match {self.names}", stamp=stamp)
            return None
        order = [self.names.index(n) for n in names]
        out = []
        for v in values:
            reason = check_vector(v, len(self.names), what)
            if reason:
                self.diag.report(WARN, f"rejected {what}", reason, stamp=stamp)
                return None
            a = np.empty(len(self.names))
            a[order] = v
            out.append(a)
        return out

    def try_evaluate(self) -> None:
        for k in sorted(self.refs):
            r = self.refs[k]
            if isinstance(r, tuple) and len(r) == 2 and isinstance(r[0], str):
                msg = r[1]
                vec = self.vectors(list(msg.name), [msg.position, msg.velocity], "reference", msg.header.stamp)
                if vec is None:
                    del self.refs[k]
                else:
                    self.refs[k] = (vec[0], vec[1])
        while True:
            ready = sorted(set(self.states) & set(self.refs))
            if not ready:
                return
            k = ready[0]
            if self.next_step is not None and k < self.next_step:
                self.states.pop(k)
                self.refs.pop(k)
                continue
            (q, v), (qr, vr) = self.states.pop(k), self.refs.pop(k)
            for d in (self.states, self.refs):
                for old in [s for s in d if s < k]:
                    del d[old]
            s = self.evaluator.update(k, q - qr, v - vr)
            self.next_step = k + 1
            self.publish(s)

    def publish(self, s) -> None:
        if self.lay is None:
            self.lay = cdr_layout.pstil_state(self.names)
        ns = s.step * period_ns(self.rate_hz)
        sec, nsec = cdr_layout.stamp_parts(ns)
        data = self.lay.pack(sec, nsec, s.step, s.position_feature.tolist(), s.velocity_feature.tolist(),
                             s.error_range.tolist(), s.chi_p.tolist(), s.chi_v.tolist(), s.rho.tolist(),
                             float(s.rho_max), int(s.level))
        if self._ls is not None:
            self._ls.pstil[s.step] = s
        if self.gate_open:
            self.pub.publish_cdr(data, ns)
        else:
            self.held.append((data, ns))
            del self.held[:-LOOP_DEPTH]  # bounded while nobody listens

    # ------------------------------------------------------------------ the managed loop (loop_manager)
    def loop_ready(self) -> bool:
        return self.gate_open

    def loop_update(self, ls) -> None:
        """PSTIL k+1 from state k and reference k."""
        self._ls = ls
        if self.names is None:
            self.names = list(ls.names)
            self.evaluator = PstilEvaluator(len(self.names), self.settings)
        k = ls.step
        r = ls.refs.get(k)
        if r is None or (self.next_step is not None and k < self.next_step):
            return
        st = ls.state
        s = self.evaluator.update(k, st.position - r.q, st.velocity - r.qd)
        self.next_step = k + 1
        self.publish(s)


NODE_CLASS = PstilEvaluatorNode


def main(args: list[str] | None = None) -> int:
    return run_node(PstilEvaluatorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
