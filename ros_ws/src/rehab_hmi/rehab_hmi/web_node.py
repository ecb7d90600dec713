"""web: the therapist's screen, served by the stack (its own process).
(Over 400 lines: the one ROS bridge of the screen, its subscriptions
(WebBridge), the calls the pages make (RosBackend) and the process that
serves them; the page logic is plain Python in rehab_hmi.web.)

Serves the pages and the live channel of rehab_hmi.web.app and bridges them
to the graph: it subscribes best effort, keep last, to the loop's topics
(joint states with the applied torques, the reference, the thigh and calf
wrenches, the PSTIL state, the mode, the safety state) and writes each into
the live state, which the page gets decimated to ~30 Hz; it calls the hmi's
/rehab/hmi/start_exercise, pause, stop and reset services and, for the
emergency stop, the hmi's and the plant's own /rehab/emergency_stop at once
(so it stops the robot even without the hmi); it writes each exercise's
results (/rehab/hmi/results) to the database.

Alone (``ros2 run rehab_hmi web``) it joins the graph of its ROS domain;
``rehab session web`` also gives it a launcher that brings up the
akdogan2011 node set for the chosen patient (rehab_tools), and the bag
plots for the results pages.
"""
from __future__ import annotations

import asyncio
import json
import math
import sys
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol

import rclpy
from geometry_msgs.msg import WrenchStamped
from rclpy.exceptions import InvalidHandle
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from rehab_contracts.codes import METHOD_NAMES, PSTIL_LEVELS
from rehab_contracts.params import Param, declare_parameters
from rehab_contracts.qos import LATCHED_QOS, NEWEST_QOS, SAFETY_QOS
from rehab_contracts.topics import (
    ESTOP_SERVICE,
    FORCE_SENSORS,
    HMI_ESTOP_SERVICE,
    HMI_PAUSE_SERVICE,
    HMI_RESET_SERVICE,
    HMI_STOP_SERVICE,
    JOINT_STATES,
    MODE,
    PSTIL,
    REFERENCE,
    RESET_SERVICE,
    RESULTS,
    SAFETY,
    START_SERVICE,
    WRENCH_PREFIX,
)
from rehab_hmi.core.database import Database, default_db_path
from rehab_hmi.core.exercise_plan import ExerciseSpec
from rehab_hmi.core.profile import Profile
from rehab_hmi.core.rules import load_rules
from rehab_hmi.hmi_messages import RESULTS_QOS, start_request
from rehab_hmi.web.live import DISPLAY_HZ, LiveState
from rehab_hmi.web.records import record_results
from rehab_hmi.web.security import SecurityError, check_stored_hash, is_loopback, require_password_for
from rehab_msgs.msg import ControlMode, PstilState, Reference, SafetyStatus
from rehab_msgs.srv import StartExercise, StopReset

SERVICE_TIMEOUT_S = 3.0
#: what the executable prints once it serves, followed by its address
URL_LINE = "[web] the therapist's screen: "
#: once the plant confirmed a stop, how long its answer waits for the hmi's (the hmi's call goes on after) [s]
HMI_ESTOP_GRACE_S = 0.2
P = Param
PARAMETERS: list[Param] = [
    P("host", "127.0.0.1", "address to bind; beyond loopback needs password_file"),
    P("port", 8080, "TCP port; 0 = any free one (printed)", 0, 65535),
    P("db", "", "patients' database (SQLite); empty = REHAB_DB or the default path"),
    P("rules_file", "", "rule file (YAML); empty = the shipped rules/akdogan2011.yaml"),
    P("password_file", "", "file with the hashed password (python -m rehab_hmi.web.security); empty = no login "
      "(loopback only)"),
    P("session_ttl_s", 900.0, "a login expires after this long without a request [s]", 10.0, 86400.0),
    P("display_hz", DISPLAY_HZ, "live channel's frame rate [Hz]", 1.0, 100.0),
    P("tls_cert", "", "TLS certificate (PEM): serve https (with tls_key); recommended beyond loopback"),
    P("tls_key", "", "TLS private key (PEM)"),
    P("vendor_dir", "", "uPlot's dist directory (npm); empty = node_modules/uplot/dist above this package"),
    P("allowed_hosts", "", "host names the Host header may carry besides the loopback names and the bound address "
      "(comma-separated; a name beyond these is refused: DNS rebinding)"),
    P("login_backoff_s", 1.0, "a wrong password is answered after this delay, doubled per failure of the client [s]",
      0.0, 60.0),
]


class Launcher(Protocol):
    """Brings up the graph for a patient (rehab_tools: `rehab session web`)."""

    def ensure(self, prof: Profile, spec: ExerciseSpec) -> str: ...    # the bag; RuntimeError(reason)

    def state(self) -> dict[str, Any]: ...

    def series(self, session: dict[str, Any]) -> dict[str, Any] | None: ...

    def close(self) -> None: ...


def find_vendor_dir(given: str = "") -> Path | None:
    if given:
        return Path(given)
    for d in Path(__file__).resolve().parents:
        cand = d / "node_modules" / "uplot" / "dist"
        if cand.is_dir():
            return cand
    return None


def find_node_modules() -> Path | None:
    """node_modules above this package holding the 3D view's three.js and urdf-loader (npm), or None."""
    for d in Path(__file__).resolve().parents:
        cand = d / "node_modules"
        if (cand / "three" / "build").is_dir() and (cand / "urdf-loader" / "src").is_dir():
            return cand
    return None


class WebBridge(Node):
    """The ROS side of the screen: subscriptions into the live state, service clients, results."""

    def __init__(self, **kwargs) -> None:
        super().__init__("web", **kwargs)
        self.p = declare_parameters(self, PARAMETERS)
        self.live = LiveState()
        self.on_results = None          # callable(dict), set by the backend
        sub = self.create_subscription
        # The loop's 1 kHz topics: readers on a node no executor spins, so a message costs this process
        # nothing until a frame takes the newest one (LiveState.add_source).
        self.sampler = Node("web_sampler", context=self.context)
        self.loop_topic(JointState, JOINT_STATES, self.joints_values)
        self.loop_topic(Reference, REFERENCE, self.reference_values)
        for s in FORCE_SENSORS:
            self.loop_topic(WrenchStamped, WRENCH_PREFIX + s, lambda m, s=s: self.wrench_values(s, m))
        self.loop_topic(PstilState, PSTIL, self.pstil_values)
        sub(ControlMode, MODE, self.on_mode, LATCHED_QOS)
        sub(SafetyStatus, SAFETY, self.on_safety, SAFETY_QOS)
        sub(String, RESULTS, self.on_results_msg, RESULTS_QOS)
        self.robot_description: str | None = None      # the 3D view's URDF (latched by the plant)
        from rehab_contracts.topics import ROBOT_DESCRIPTION  # here, not above: the import block is shared
        sub(String, ROBOT_DESCRIPTION, self.on_robot_description, LATCHED_QOS)
        self.clients_by_name = {name: self.create_client(srv, name) for srv, name in (
            (StartExercise, START_SERVICE), (StopReset, HMI_ESTOP_SERVICE), (StopReset, HMI_RESET_SERVICE),
            (StopReset, HMI_PAUSE_SERVICE), (StopReset, HMI_STOP_SERVICE), (StopReset, ESTOP_SERVICE),
            (StopReset, RESET_SERVICE))}

    def loop_topic(self, msg_type: type, topic: str, values: Callable[[Any], dict[str, Any]]) -> None:
        """A 1 kHz topic, pulled: its newest message is taken (and deserialized) only when the page reads."""
        sub = self.sampler.create_subscription(msg_type, topic, lambda _m: None, NEWEST_QOS)

        def newest() -> dict[str, Any] | None:
            msg = None
            try:
                with sub.handle:
                    while (taken := sub.handle.take_message(sub.msg_type, sub.raw)) is not None:
                        msg = taken[0]
            except InvalidHandle:       # destroyed at shutdown
                return None
            return values(msg) if msg is not None else None

        self.live.add_source(newest)

    def destroy_node(self) -> None:
        self.sampler.destroy_node()
        super().destroy_node()

    # the loop's messages -> the live state's values
    @staticmethod
    def joints_values(m: JointState) -> dict[str, Any]:
        # the torques too: a state's effort is what the motors applied (no /rehab/command reader, so the
        # composed loop publishes one topic less on DDS for the screen)
        return {"t": m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, "joints": list(m.name),
                "q_deg": [math.degrees(x) for x in m.position], "tau": list(m.effort)}

    @staticmethod
    def reference_values(m: Reference) -> dict[str, Any]:
        ex, _, phase = m.plan_id.partition(":")
        return {"qd_deg": [math.degrees(x) for x in m.position], "method": METHOD_NAMES.get(m.method, str(m.method)),
                "exercise": ex, "phase": phase, "repetition": int(m.repetition)}

    @staticmethod
    def wrench_values(sensor: str, m: WrenchStamped) -> dict[str, Any]:
        f = m.wrench.force
        return {f"f_{sensor}": math.sqrt(f.x * f.x + f.y * f.y + f.z * f.z)}

    @staticmethod
    def pstil_values(m: PstilState) -> dict[str, Any]:
        return {"rho": float(m.rho_max), "pstil_level": PSTIL_LEVELS.get(m.level, str(m.level))}

    def on_mode(self, m: ControlMode) -> None:
        self.live.update(law=m.law, mode_exercise=m.exercise)

    def on_safety(self, m: SafetyStatus) -> None:
        who = "hmi" if m.source == "hmi" else "plant"
        self.live.update(**{f"{who}_state": m.state_name, f"{who}_reason": m.reason, f"{who}_source": m.source})

    def on_robot_description(self, m: String) -> None:
        self.robot_description = m.data or None

    def on_results_msg(self, m: String) -> None:
        try:
            res = json.loads(m.data)
        except ValueError:
            self.get_logger().warning("unreadable results message")
            return
        if self.on_results is not None:
            self.on_results(res)


class RosBackend:
    """rehab_hmi.web.app's backend on the graph: the bridge's clients from asyncio, and the database rows."""

    def __init__(self, node: WebBridge, db_path: str, launcher: Launcher | None = None) -> None:
        self.node, self.db_path, self.launcher = node, db_path, launcher
        self.live = node.live
        self.current: int | None = None      # the database session of the running exercise
        self.t_start: float | None = None    # its first simulated time
        self.lock = threading.Lock()
        self.pending: set[asyncio.Future] = set()     # the hmi's stops still on their way
        node.on_results = self.results

    def graph(self) -> dict[str, Any]:
        if self.launcher is not None:
            return self.launcher.state()
        ready = self.node.clients_by_name[START_SERVICE].service_is_ready()
        return {"running": ready, "patient": None, "note": "" if ready else "no hmi in this ROS domain"}

    async def call(self, name: str, request, timeout_s: float = SERVICE_TIMEOUT_S):
        """A service call from the event loop; None when nobody answers in time."""
        client = self.node.clients_by_name[name]
        loop = asyncio.get_running_loop()
        t_end = loop.time() + timeout_s
        while not client.service_is_ready():
            if loop.time() > t_end:
                return None
            await asyncio.sleep(0.05)
        done: asyncio.Future = loop.create_future()
        fut = client.call_async(request)
        fut.add_done_callback(lambda f: loop.call_soon_threadsafe(
            lambda: done.done() or done.set_result(f.result())))
        try:
            return await asyncio.wait_for(done, max(0.1, t_end - loop.time()))
        except TimeoutError:
            return None

    async def start(self, prof: Profile, spec: ExerciseSpec, user: str) -> tuple[bool, str]:
        bag = ""
        if self.launcher is not None:
            try:
                bag = await asyncio.get_running_loop().run_in_executor(None, self.launcher.ensure, prof, spec)
            except RuntimeError as exc:
                return False, str(exc)
        r = spec.request
        req = start_request(prof, r)
        res = None
        for _ in range(20):     # the hmi answers "no robot description yet" while the graph comes up
            res = await self.call(START_SERVICE, req, timeout_s=30.0)
            if res is None or res.accepted or "robot description" not in res.reason:
                break
            await asyncio.sleep(0.5)
        if res is None:
            return False, "the hmi does not answer (/rehab/hmi/start_exercise)"
        with Database(self.db_path) as db:
            sid = db.start_session(prof.patient_id, r.exercise, r.movement, spec.parameters(), bag)
            if not res.accepted:
                db.finish_session(sid, "refused", res.reason)
                return False, res.reason
        with self.lock:
            self.current, self.t_start = sid, self.live.get("t", 0.0)
        self.node.get_logger().info(f"session {sid}: {r.exercise} on {r.movement} for {prof.patient_id} by {user}")
        return True, f"session {sid}"

    def results(self, res: dict[str, Any]) -> None:
        with self.lock:
            sid, self.current = self.current, None
        if sid is None:
            return
        t0, t1 = self.t_start, self.live.get("t")
        if t0 is not None and t1 is not None:   # the exercise's stretch of the graph's bag (results pages)
            res.setdefault("metrics", {})["bag_window_s"] = [float(t0), float(t1)]
        with Database(self.db_path) as db:
            outcome = record_results(db, sid, res)
        self.node.get_logger().info(f"session {sid}: {outcome}")

    async def command(self, what: str, requester: str) -> tuple[bool, str]:
        """`what` for `requester` ("therapist:<user>", or "unidentified:<client> (<why>)" for a stop the screen
        could not authenticate); for the e-stop, ok means the plant itself confirmed it."""
        req = StopReset.Request(requester=requester, reason=f"{what} from the screen")
        if what == "estop":     # the plant's own stop too: it works without the hmi, and never waits for it
            hmi_call = asyncio.ensure_future(self.call(HMI_ESTOP_SERVICE, req))
            self.pending.add(hmi_call)
            hmi_call.add_done_callback(self.pending.discard)
            plant = await self.call(ESTOP_SERVICE, req)
            await asyncio.wait({hmi_call}, timeout=HMI_ESTOP_GRACE_S)
            hmi = hmi_call.result() if hmi_call.done() else None
            hmi_text = f"hmi: {hmi.message}" if hmi else "the hmi has not answered (yet)"
            if plant is None or not plant.success:
                return False, (f"the plant did not confirm the stop ({plant.message if plant else 'no answer'}; "
                               f"{hmi_text})")
            return True, f"plant: {plant.message}; {hmi_text}"
        if what == "reset":
            plant = await self.call(RESET_SERVICE, req)
            hmi = await self.call(HMI_RESET_SERVICE, req)
            if plant is None:
                return False, "the plant does not answer /rehab/reset"
            return True, f"plant: {plant.message}" + (f"; hmi: {hmi.message}" if hmi else "")
        name = {"pause": HMI_PAUSE_SERVICE, "stop": HMI_STOP_SERVICE}[what]
        r = await self.call(name, req)
        if r is None:
            return False, f"the hmi does not answer {name}"
        return bool(r.success), r.message

    def series(self, session: dict[str, Any]) -> dict[str, Any] | None:
        return self.launcher.series(session) if self.launcher is not None else None

    def robot_description(self) -> str | None:
        return self.node.robot_description


def quote_host_argument(args: list[str] | None) -> list[str] | None:
    """`-p host:=::1` as a YAML string: rcl reads a parameter override as YAML, and an IPv6 address (``::``,
    ``::1``, ``fe80::1``) is no YAML scalar, so unquoted it fails before the node exists."""
    if args is None:
        return None
    out = list(args)
    for i, a in enumerate(out):
        if i and out[i - 1] in ("-p", "--param") and a.startswith("host:="):
            value = a[len("host:="):]
            if ":" in value and not value.startswith(("'", '"')):
                out[i] = f"host:='{value}'"
    return out


def serve(args: list[str] | None = None, launcher: Launcher | None = None, ready=None) -> int:
    """Run the screen until Ctrl-C/SIGTERM: rclpy spins in a thread, aiohttp in this one. `ready(url)` is
    called with the address once the server listens (default: print it)."""
    from aiohttp import web

    from rehab_hmi.web.app import Config, make_app

    try:
        rclpy.init(args=quote_host_argument(args))
    except RuntimeError as exc:      # rcl's own message: a parameter override it cannot read
        print(f"web: refused to start: {str(exc).split(', at ')[0]}", file=sys.stderr)
        return 2
    node = WebBridge()
    p = node.p
    try:
        pw = Path(p["password_file"]).read_text().strip() if p["password_file"] else None
        if pw is not None:
            check_stored_hash(pw)
        require_password_for(p["host"], pw)
        tls = None
        if p["tls_cert"] or p["tls_key"]:
            import ssl

            if not (p["tls_cert"] and p["tls_key"]):
                raise SecurityError("TLS needs both tls_cert and tls_key")
            tls = ssl.create_default_context(ssl.Purpose.CLIENT_AUTH)
            tls.load_cert_chain(p["tls_cert"], p["tls_key"])
    except (OSError, SecurityError) as exc:
        print(f"web: refused to start: {exc}", file=sys.stderr)
        node.destroy_node()
        rclpy.shutdown()
        return 2
    db_path = p["db"] or str(default_db_path())
    Database(db_path).close()     # create/migrate it now, not on the first page
    cfg = Config(db_path=db_path, rules=load_rules(p["rules_file"] or None), password_hash=pw,
                 session_ttl_s=float(p["session_ttl_s"]), display_hz=float(p["display_hz"]),
                 vendor_dir=find_vendor_dir(p["vendor_dir"]), host=p["host"], modules_dir=find_node_modules(),
                 allowed_hosts=tuple(h for h in p["allowed_hosts"].split(",") if h.strip()),
                 login_backoff_s=float(p["login_backoff_s"]))
    if tls is None and not is_loopback(p["host"]):
        node.get_logger().warning(f"serving {p['host']} without TLS: the password and the session cookie cross the "
                                  "network in clear (set tls_cert and tls_key)")
    if cfg.vendor_dir is None:
        node.get_logger().warning("uPlot not found (scripts/bootstrap runs npm ci): the pages will have no plots")
    if cfg.modules_dir is None:
        node.get_logger().warning("three.js / urdf-loader not found (scripts/bootstrap runs npm ci): no 3D view")
    backend = RosBackend(node, db_path, launcher)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spin = threading.Thread(target=executor.spin, name="rclpy", daemon=True)
    spin.start()

    async def main_loop() -> None:
        runner = web.AppRunner(make_app(backend, cfg), handle_signals=True, access_log=None)
        await runner.setup()
        site = web.TCPSite(runner, p["host"], int(p["port"]), ssl_context=tls)
        await site.start()
        port = site._server.sockets[0].getsockname()[1]   # noqa: SLF001 - the bound port when port is 0
        host = p["host"] if ":" not in p["host"] else f"[{p['host']}]"
        url = f"{'https' if tls else 'http'}://{host}:{port}/"
        (ready or (lambda u: print(f"{URL_LINE}{u}", flush=True)))(url)
        try:
            await asyncio.Event().wait()
        finally:
            await runner.cleanup()

    try:
        asyncio.run(main_loop())
    except (KeyboardInterrupt, web.GracefulExit):
        pass
    finally:
        if launcher is not None:
            launcher.close()
        executor.shutdown(timeout_sec=1.0)
        spin.join(timeout=2.0)
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


def main(args: list[str] | None = None) -> int:
    return serve(args if args is not None else sys.argv)


if __name__ == "__main__":
    raise SystemExit(main())
