"""The loop manager of a composed process, as ros2_control's controller
manager runs a control loop: one thread, one period after the other,

    read (the plant's hardware component: state k, broadcast)
    → interpolator update (reference k, k+1)
    → PSTIL evaluator update (PSTIL k+1 from state k and reference k)
    → controller update (command k)
    → safety → write (the plant: the command through its safety layer, one step)

on typed state (:class:`LoopState`: the hardware's pre-allocated state
interfaces, the reference samples, the command as an array) — the order
the in-process batch runner (``rehab_tools.inprocess``) calls the same cores
in. No message is built or parsed between the loop's nodes; each node stays
a node (its parameters, services, mode topic, diagnostics) and, run alone
(``ros2 run``: the distributed graph), the same node moves the same numbers
as messages. A lockstep session records the same bag either way (tested
byte for byte).

A node takes part by its class's ``loop_role`` (:mod:`~rehab_contracts.loop_roles`) and
``loop_*`` methods (see :class:`rehab_contracts.rehab_node.RehabNode`). The
manager is made by the container when it holds the whole loop (a plant, a
controller and an interpolator; an evaluator when the set has one).

Topics come from :class:`Broadcaster` s (joint_state_broadcaster's model):
a loop topic's message is CDR packed from a fixed layout
(:mod:`rehab_contracts.cdr_layout`), handed to the in-process observers
(the recorder: a queue to its writer thread) and published on DDS for
readers outside the process at the loop rate or the topic's own rate; a
DDS publish that does not fit in what is left of a realtime period is
skipped and counted (``/diagnostics``: ``loop manager`` report).

The process's nodes on sim time take their time from the loop: the
manager removes their TimeSources' ``/clock`` subscriptions and, when the
plant publishes ``/clock``, hands the executor one task that sets every
node's clock (:meth:`LoopManager.set_time`) — not one DDS delivery and
callback per node (five in the default set, at 100 Hz). ``/clock`` still
goes to readers outside the process.

Everything else — services (e-stop, reset, claim), parameters, latched
topics, timers — is served by the executor in a thread of its own; each of
its callbacks runs under the manager's lock, so it sees the loop between two
periods and waits at most one period. An exception in any callback (the
executor's or a node's loop update) is contained: the component is named,
the plant enters its safe hold (``on_peer_fault``), the loop goes on.
"""
from __future__ import annotations

import os
import sys
import threading
import time
import traceback
from collections import defaultdict
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from rosgraph_msgs.msg import Clock

from rehab_contracts.broadcaster import Broadcaster, PeriodCost
from rehab_contracts.loop_roles import CONTROLLER, HARDWARE, INTERPOLATOR, ROLES, UPDATED
from rehab_contracts.params import Param

#: the roles a composed process needs for its loop to be managed
REQUIRED = frozenset({HARDWARE, INTERPOLATOR, CONTROLLER})

#: every loop node's broadcaster rate (joint_state_broadcaster's publish_rate)
PUBLISH_RATE = Param("publish_rate_hz", 0.0, "managed loop: the rate DDS readers outside the process get this "
                     "node's loop topics at [Hz]; 0 = every period (the recorder always gets every message)",
                     0.0, 10000.0)

_ACTIVE: LoopManager | None = None


def active_manager() -> LoopManager | None:
    """The manager of the container constructing nodes right now, or None."""
    return _ACTIVE


@dataclass
class LoopState:
    """What the period's components exchange (filled in place each period)."""

    step: int = 0
    stamp_ns: int = 0
    state: Any = None                       # the plant's HardwareState of this step
    names: list[str] = field(default_factory=list)
    wrench: dict[str, Any] = field(default_factory=dict)      # wrench topic -> force (3,) of this step
    refs: dict[int, Any] = field(default_factory=dict)        # step -> reference sample (q, qd, qdd, method)
    pstil: dict[int, Any] = field(default_factory=dict)       # step -> PSTIL (evaluator -> interpolator)
    command: Any = None                     # the controller's answer: (commander, claim, step, names, tau) or None
    late_ns: int | None = None              # realtime: how late this period started


def _node_name(node: Any) -> str:
    try:
        return str(node.get_name())
    except Exception:  # noqa: BLE001 - a node still in rclpy's own __init__ (its parameter services) has none yet
        return type(node).__name__


@dataclass
class IdleWork:
    """Work the loop's thread does between periods (:meth:`LoopManager.on_idle`)."""

    work: Callable[[], object]
    node: Any = None            # whose work it is (named when it fails)
    budget_s: float = 0.0       # realtime: runs only when this much of the period is left


class ManagedSubscription:
    """A loop subscription in a managed process: its messages come typed
    through the loop (or, for the low-rate topics, as local deliveries); its
    DDS subscription goes once the process is known to publish the topic
    (or stays, with its own callback, for foreign traffic)."""

    def __init__(self, manager: LoopManager, node: Any, sub: Any, topic: str,
                 dds_callback: Callable[[Any], None] | None) -> None:
        self.manager, self.node, self.dds, self.topic = manager, node, sub, topic
        self.dds_callback = dds_callback

    def get_publisher_count(self) -> int:
        dds = self.dds.get_publisher_count() if self.dds is not None else 0
        return len(self.manager.broadcasters[self.topic]) + dds

    @property
    def topic_name(self) -> str:
        return self.topic


class LoopManager:
    """The composed process's loop (module doc)."""

    #: how often the loop's counters go to /diagnostics [s of wall time]
    REPORT_S = 1.0
    #: the idle work runs at least every this many periods, with or without time left
    IDLE_AT_LEAST = 50
    #: an executor callback holding the loop's lock longer than this is counted as a long hold [ns]
    LONG_HOLD_NS = 500_000
    #: how many stalls (periods skipped) the report describes one by one
    STALLS_KEPT = 8
    #: the nodes' clocks are set at most this often (wall time) [s]
    CLOCK_TASK_S = 0.05

    def __init__(self) -> None:
        self.nodes: dict[str, Any] = {}                 # role -> node
        self.observers: dict[str, list[Callable[[bytes], None]]] = defaultdict(list)
        self.local: dict[str, list[Callable[[Any], None]]] = defaultdict(list)
        self.consumers: dict[str, int] = defaultdict(int)
        self.broadcasters: dict[str, list[Broadcaster]] = defaultdict(list)
        self.subscriptions: list[tuple[ManagedSubscription, Callable, bool]] = []
        self.kept_dds: dict[str, int] = {}
        self.outbox: list[tuple[Broadcaster, bytes]] = []
        self.lock = threading.RLock()
        self.ls = LoopState()
        self.failed: dict[str, str] = {}                # role -> why it no longer takes part
        self.faults: list[str] = []                     # every contained exception, named
        self.periods = 0
        self.dds_skipped = 0
        self.dds_published = 0
        self.ticker: Any = None
        self._executor_thread: threading.Thread | None = None
        self._executor_running = False
        self._reported = 0.0
        self.finalized = False
        self.cost = PeriodCost()              # what a period's work takes (read → write, the broadcasts)
        self._waiting = 0                     # executor callbacks waiting for the loop's lock
        self._served = threading.Event()
        self.idle: list[IdleWork] = []        # the loop thread's work between periods (the bag's pipe, /tf)
        self.time_sources: list[Any] = []     # the in-process nodes' rclpy TimeSources the loop sets (set_time)
        self._executor: Any = None
        #: executor callbacks under the loop's lock: name -> (count, longest ns, count longer than LONG_HOLD_NS)
        self.holds: dict[str, list[int]] = {}
        self._last_hold: tuple[str, int, int] | None = None   # (name, end ns monotonic, duration ns)
        self.stalls: list[str] = []           # the first STALLS_KEPT skipped-period stalls, each explained
        self._time_msg: Any = None            # the newest time not yet set (one task at a time)
        self._time_task_at = 0.0              # when the last clock task was handed over (monotonic)
        self._time_task = False               # one is handed over and has not run yet

    # ------------------------------------------------------------ building
    def __enter__(self) -> LoopManager:
        global _ACTIVE
        _ACTIVE = self
        return self

    def __exit__(self, *exc: Any) -> None:
        global _ACTIVE
        _ACTIVE = None

    def on_idle(self, work: Callable[[], object], node: Any = None, budget_s: float = 0.0) -> None:
        """`work` runs in the loop's thread after each period's publishes,
        while the period has time left (in lockstep: every period), so that
        no thread of its own competes with the loop for the interpreter and
        what an observer does at a low rate (a transform) is not done inside
        a period. `budget_s`: what the work may take; realtime, it runs only
        when that much is left before the next period (work without a budget,
        the bag's pipe, also at least every IDLE_AT_LEAST periods). An
        exception in it is contained like a callback's (the node named, the
        plant in its safe hold) and the work is dropped."""
        self.idle.append(IdleWork(work, node, float(budget_s)))

    def run_idle(self, left_s: float | None = None, force: bool = False) -> None:
        """The idle work; `left_s`: the time left in the period (None: no
        limit); `force`: the work without a budget runs anyway."""
        for w in list(self.idle):
            if left_s is not None and left_s <= w.budget_s and not (force and w.budget_s == 0.0):
                continue
            try:
                w.work()
            except Exception as exc:  # noqa: BLE001 - a node's bug must not kill the loop's process
                self.idle.remove(w)
                with self.lock:
                    self.contain(w.node or "idle work", f"idle work {getattr(w.work, '__name__', 'work')}", exc)

    def register(self, role: str, node: Any) -> None:
        if role in self.nodes:
            raise ValueError(f"two nodes with the loop role '{role}' in one process: "
                             f"'{self.nodes[role].get_name()}' and '{node.get_name()}'")
        self.nodes[role] = node

    def subscription(self, node: Any, sub: Any, topic: str, callback: Callable[[Any], None],
                     dds_callback: Callable[[Any], None] | None, observer: bool) -> ManagedSubscription:
        s = ManagedSubscription(self, node, sub, topic, dds_callback)
        self.subscriptions.append((s, callback, observer))
        if self.finalized:            # made later (the recorder's discovered topics): routed now
            self._route(s, callback, observer)
        return s

    def finalize(self, nodes: Sequence[Any] = ()) -> list[str]:
        """After every node exists: route each loop subscription. A topic a
        broadcaster of this process publishes reaches its in-process readers
        through the loop (typed), as a local delivery (message topics) or,
        for an observer, as CDR; their DDS subscriptions go (or keep a
        foreign-traffic callback). `nodes` on sim time get their time from
        the loop (:meth:`set_time`). Returns the topics routed in-process."""
        self.finalized = True
        self.take_clocks(nodes)
        return sorted({s.topic for s, callback, observer in self.subscriptions
                       if self._route(s, callback, observer)})

    def _route(self, s: ManagedSubscription, callback: Callable, observer: bool) -> bool:
        if not self.broadcasters[s.topic] or s.dds is None:
            return False
        if observer:
            self.observers[s.topic].append(callback)
        elif getattr(s.node, "loop_role", None) in ROLES:
            self.consumers[s.topic] += 1       # typed through the loop, or (message topics) delivered:
            self.local[s.topic].append(callback)   # Broadcaster.publish calls these, publish_cdr never
        else:
            return False                       # a node outside the loop reads DDS as usual
        if s.dds_callback is not None:
            s.dds.callback = s.dds_callback    # foreign publishers only (e.g. a second commander)
            self.kept_dds[s.topic] = self.kept_dds.get(s.topic, 0) + 1
        else:
            s.node.destroy_subscription(s.dds)
            s.dds = None
        return True

    # ------------------------------------------------------------ callbacks (executor thread)
    def take_clocks(self, nodes: Sequence[Any]) -> None:
        """Each node's rclpy TimeSource that follows ``/clock`` (use_sim_time)
        gives up its subscription: the loop sets its clocks instead."""
        for node in nodes:
            source = getattr(node, "_time_source", None)       # rclpy's Node keeps it there
            sub = getattr(source, "_clock_sub", None)
            if sub is None:
                continue
            node.destroy_subscription(sub)
            source._clock_sub = None   # noqa: SLF001 - rclpy makes it again if use_sim_time is set anew
            self.time_sources.append(source)

    def set_time(self, ns: int) -> None:
        """The loop's time (the plant's ``/clock``) to the process's nodes:
        one executor task sets every clock (their timers and stamps live in
        the executor's thread); a time not yet set is replaced, never queued."""
        if not self.time_sources or self._executor is None:
            return
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(ns, 1_000_000_000)
        self._time_msg = msg                  # the newest replaces one not yet set
        now = time.monotonic()
        # at most CLOCK_TASK_S apart in wall time (and the last one when the loop ends): with a task
        # every 10 periods of a lockstep loop at 4x real time, a reset request waited for the
        # executor until the session ended (tests/graph/test_faults.py, long e-stop, 2 runs of 2)
        if not self._time_task and now - self._time_task_at >= self.CLOCK_TASK_S:
            self._time_task, self._time_task_at = True, now
            self._executor.create_task(self._set_clocks)

    def _set_clocks(self) -> None:
        msg, self._time_msg = self._time_msg, None
        self._time_task = False
        if msg is not None:
            for source in self.time_sources:
                source.clock_callback(msg)

    def guard(self, node: Any, callback: Callable, service: bool = False) -> Callable:
        """`callback` under the loop's lock, its exceptions contained."""
        def guarded(*args: Any, **kwargs: Any) -> Any:
            self._waiting += 1          # the loop lets it in between two periods (a lock is not fair)
            try:
                with self.lock:
                    t0 = time.monotonic_ns()
                    try:
                        return callback(*args, **kwargs)
                    except Exception as exc:  # noqa: BLE001 - a node's bug must not kill the loop's process
                        self.contain(node, getattr(callback, "__name__", "callback"), exc)
                        return args[1] if service and len(args) >= 2 else None
                    finally:
                        self._held(name, t0)
            finally:
                self._waiting -= 1
                self._served.set()
        name = f"{_node_name(node)}.{getattr(callback, '__name__', 'callback')}"
        guarded.__name__ = getattr(callback, "__name__", "guarded")
        return guarded

    def _held(self, name: str, t0: int) -> None:
        """An executor callback held the loop's lock from `t0`: counted per callback."""
        end = time.monotonic_ns()
        d = end - t0
        h = self.holds.get(name)
        if h is None:
            h = self.holds[name] = [0, 0, 0]
        h[0] += 1
        if d > h[1]:
            h[1] = d
        if d > self.LONG_HOLD_NS:
            h[2] += 1
        self._last_hold = (name, end, d)

    def note_stall(self, step: int, late_ns: int, skipped: int, since_ns: int) -> None:
        """Periods were skipped: what held the loop, as far as the process can tell (the last
        executor callback under its lock, if it ended after `since_ns`, the previous period's end)."""
        if len(self.stalls) >= self.STALLS_KEPT:
            return
        hold = self._last_hold
        by = (f"executor callback {hold[0]} held the lock {hold[2] / 1e6:.2f} ms"
              if hold is not None and hold[1] >= since_ns else "no executor callback held the lock")
        self.stalls.append(f"step {step}: {skipped} period(s) skipped, {late_ns / 1e6:.2f} ms late; {by}")

    def contain(self, node: Any, what: str, exc: BaseException) -> None:
        """A component failed: name it, put the plant in its safe state."""
        name = node.get_name() if hasattr(node, "get_name") else str(node)
        reason = f"node '{name}' failed in {what}: {type(exc).__name__}: {exc}"
        self.faults.append(reason)
        print(f"loop manager: {reason}\n{traceback.format_exc()}", file=sys.stderr, flush=True)
        role = getattr(node, "loop_role", None)
        if role in UPDATED and what.startswith("loop_"):
            self.failed[role] = reason            # it no longer takes part in the periods
        for n in self.nodes.values():
            try:
                n.on_peer_fault(reason)
            except Exception as err:  # noqa: BLE001
                print(f"loop manager: on_peer_fault of '{n.get_name()}' failed: {err!r}", file=sys.stderr)
        diag = getattr(node, "diag", None)
        if diag is not None:
            try:
                from rehab_contracts.diagnostics import ERROR

                diag.report(ERROR, "component failed", reason)
            except Exception:  # noqa: BLE001, S110 - the report is best effort; the plant's is what counts
                pass

    # ------------------------------------------------------------ the executor's thread
    def start_executor(self, executor: Any) -> None:
        self._executor_running = True
        self._executor = executor

        def spin() -> None:
            while self._executor_running:
                try:
                    executor.spin_once(timeout_sec=0.02)
                except Exception as exc:  # noqa: BLE001 - a callback outside guard (rclpy's own)
                    with self.lock:
                        self.contain(self.nodes.get(HARDWARE), "executor", exc)

        self._executor_thread = threading.Thread(target=spin, name="executor", daemon=True)
        self._executor_thread.start()

    #: SCHED_FIFO priority of the executor's thread in realtime (below the loop's, rehab_contracts.realtime)
    EXECUTOR_PRIORITY = 10

    def executor_priority(self) -> str:
        """Realtime: the executor's thread runs its callbacks under the loop's
        lock (and the interpreter's): if the OS preempts it there for another
        process, the loop waits behind it (priority inversion). SCHED_FIFO,
        below the loop's priority, keeps it running while it holds them; it
        sleeps when it has nothing to do. Returns what was done, for the log."""
        t = self._executor_thread
        if t is None or t.native_id is None:
            return "executor thread: not started"
        try:
            os.sched_setscheduler(t.native_id, os.SCHED_FIFO, os.sched_param(self.EXECUTOR_PRIORITY))
        except (OSError, AttributeError):
            return "executor thread: default scheduling (no permission for SCHED_FIFO)"
        return f"executor thread SCHED_FIFO {self.EXECUTOR_PRIORITY}"

    def stop_executor(self) -> None:
        self._executor_running = False
        if self._executor_thread is not None:
            self._executor_thread.join(timeout=5.0)

    # ------------------------------------------------------------ the loop
    def chain(self) -> list[tuple[str, Any]]:
        return [(r, self.nodes[r]) for r in UPDATED if r in self.nodes and r not in self.failed]

    def ready(self) -> bool:
        """A period can run: the plant started, and every component is ready
        (or the plant steps on its own: safe hold without a commander)."""
        hw = self.nodes[HARDWARE]
        if not hw.loop_started():
            return False
        return hw.loop_free_running() or all(n.loop_ready() for _, n in self.chain())

    def period(self) -> None:
        """One period, in the loop's order, every call contained."""
        hw = self.nodes[HARDWARE]
        ls = self.ls
        ls.command = None
        try:
            hw.loop_read(ls)
        except Exception as exc:  # noqa: BLE001
            self.contain(hw, "loop_read", exc)
            hw.loop_abort(self.faults[-1])
            return
        for _role, node in self.chain():
            if not node.loop_ready():
                continue
            try:
                node.loop_update(ls)
            except Exception as exc:  # noqa: BLE001
                self.contain(node, "loop_update", exc)
        try:
            hw.loop_write(ls)
        except Exception as exc:  # noqa: BLE001
            self.contain(hw, "loop_write", exc)
            hw.loop_abort(self.faults[-1])
        self.periods += 1

    def flush(self, remaining_s: Callable[[], float] | None = None, margin_s: float = 0.0) -> None:
        """The period's DDS publishes, each only while the period has time
        for it (else skipped and counted)."""
        out, self.outbox = self.outbox, []
        for i, (b, data) in enumerate(out):
            if remaining_s is not None and remaining_s() < margin_s:
                n = len(out) - i
                self.dds_skipped += n
                for bb, _ in out[i:]:
                    bb.skipped += 1
                return
            b.dds.publish(data)
            b.published += 1
            self.dds_published += 1

    def run(self, running: Callable[[], bool], realtime_period_ns: int | None) -> None:
        """Periods until `running()` is False or the plant is done."""
        from rehab_contracts.realtime import Ticker, prepare_process

        hw = self.nodes[HARDWARE]
        if realtime_period_ns is not None:
            notes = prepare_process()
            sys.setswitchinterval(0.0002)   # the executor's thread gets the GIL within a fraction of a period
            notes.append(self.executor_priority())
            hw.get_logger().info(f"managed realtime loop at {1e9 / realtime_period_ns:g} Hz: {', '.join(notes)}")
        ticker: Ticker | None = None
        free_t0 = None
        free_steps = 0
        margin_s = 0.0002
        skipped = 0
        period_end = time.monotonic_ns()
        idle_at = 0
        while running() and not hw.loop_done():
            with self.lock:
                ok = self.ready()
            if not ok:
                self.run_idle()   # no period yet (or none ready): the bag still goes out
                time.sleep(0.0005)
                continue
            timed = ticker                    # None: lockstep, or realtime period 0 (no deadline yet)
            if realtime_period_ns is not None and ticker is None:
                # Period 0 first, then the clock: it carries the session's first calls (layouts built,
                # lazy imports, Pinocchio's and numpy's first calls: 3.7 ms here, then 0.2-0.7 ms), which
                # would otherwise skip the periods after it. The ticker starts once it is done.
                ticker = self.ticker = Ticker(realtime_period_ns)
                self.ls.late_ns = 0
            elif ticker is not None:
                before = ticker.skipped
                self.ls.late_ns = ticker.wait()
                if ticker.skipped > before:
                    self.note_stall(self.ls.step + 1,
                                    self.ls.late_ns + (ticker.skipped - before) * ticker.period_ns,
                                    ticker.skipped - before, period_end)
            elif hw.loop_free_running():
                # lockstep without a commander: the hold torque at the wall clock's pace
                now = time.monotonic()
                if free_t0 is None:
                    free_t0, free_steps = now, 0
                due = int((now - free_t0) * hw.rate_hz)
                if free_steps >= due:
                    time.sleep(0.0005)
                    continue
                free_steps += 1
            t0 = time.perf_counter_ns()
            with self.lock:
                self.period()
            self.flush(timed.remaining_s if timed is not None else None, margin_s)
            if self.idle:
                # while the period has time left; at least every IDLE_AT_LEAST periods (an overrun loop's bag)
                left = None if timed is None else timed.remaining_s() - margin_s
                force = self.periods - idle_at >= self.IDLE_AT_LEAST
                if left is None or left > 0 or force:
                    idle_at = self.periods
                    self.run_idle(left, force)
            self.cost.add(time.perf_counter_ns() - t0)
            if ticker is not None and timed is None:
                ticker.start()                # period 1 is due one period from now
            period_end = time.monotonic_ns()
            if self._waiting:
                self.let_in(ticker)
            now = time.monotonic()
            stalled = ticker is not None and ticker.skipped > skipped
            if stalled or now - self._reported >= self.REPORT_S:
                skipped = ticker.skipped if ticker is not None else 0
                self._reported = now
                with self.lock:
                    self.report()
        if self._time_msg is not None and not self._time_task and self._executor is not None:
            self._time_task = True
            self._executor.create_task(self._set_clocks)      # the loop's last time, whenever it came
        with self.lock:
            self.report(final=True)

    def let_in(self, ticker: Any) -> None:
        """An executor callback waits for the lock: give it the time between
        two periods (a lock is not fair: released and taken again at once by
        the loop, a lockstep loop would starve the e-stop). At most the rest
        of a realtime period, or 5 ms in lockstep."""
        limit = 0.005 if ticker is None else max(0.0, ticker.remaining_s() - ticker.spin_s)
        self._served.clear()
        if self._waiting:
            self._served.wait(limit)

    def report(self, final: bool = False) -> None:
        """The loop's counters on /diagnostics (the plant's diagnostics)."""
        hw = self.nodes[HARDWARE]
        t = self.ticker
        values: dict[str, Any] = {"periods": self.periods, "dds_published": self.dds_published,
                                  "dds_skipped": self.dds_skipped, "faults": len(self.faults),
                                  **self.cost.summary()}
        if t is not None:
            values.update(late=t.late, skipped=t.skipped, worst_late_us=f"{t.worst_late_ns / 1e3:.0f}")
        for topic, bs in sorted(self.broadcasters.items()):
            skipped = sum(b.skipped for b in bs)
            if skipped:
                values[f"skipped.{topic}"] = skipped
        longest = sorted(self.holds.items(), key=lambda kv: -kv[1][1])[:3]
        if longest:
            values["longest_holds"] = "; ".join(f"{name} {h[1] / 1e6:.2f} ms ({h[0]} calls, {h[2]} over "
                                                f"{self.LONG_HOLD_NS / 1e6:g} ms)" for name, h in longest)
        if self.stalls:
            values["stalls"] = " | ".join(self.stalls)
        hw.loop_report(values, final)
