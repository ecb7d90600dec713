"""Helpers of the playback and analysis tests: the launch-free harness (from
tests/nodes/conftest.py), DDS domains for multi-process tests that no running
graph uses, and a hand-built session bag with known errors, torques, forces,
segments and safety events. (A module of its own, in the package
``playback``, so that it never shadows another test directory's ``conftest``
module: tests/nodes imports ``from conftest import ...``.)"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "bags" / "sample"


# ---------------------------------------------------------------------------
# launch-free node tests (as tests/nodes/conftest.py)
# ---------------------------------------------------------------------------
from ros_harness import Harness, params  # noqa: E402,F401 - re-exported for this directory's tests


# ---------------------------------------------------------------------------
# multi-process tests
# ---------------------------------------------------------------------------
def _udp_ports() -> set[int]:
    """Local UDP ports bound on this machine (Linux /proc/net/udp*)."""
    ports: set[int] = set()
    for name in ("/proc/net/udp", "/proc/net/udp6"):
        try:
            with open(name) as f:
                next(f)
                for line in f:
                    ports.add(int(line.split()[1].rsplit(":", 1)[1], 16))
        except (OSError, StopIteration, ValueError, IndexError):
            continue
    return ports


def domain_in_use(d: int, ports: set[int] | None = None) -> bool:
    """Whether a DDS participant of domain ``d`` runs on this machine (RTPS ports 7400 + 250 d + ...)."""
    ports = _udp_ports() if ports is None else ports
    base = 7400 + 250 * d
    return any(base <= p < base + 250 for p in ports)


def domain(offset: int) -> int:
    """A DDS domain for one multi-process test: not this process's own, not the graph tests',
    and none that a graph on this machine (a session, another test run) is using now."""
    taken = {os.environ.get("ROS_DOMAIN_ID", "")} | {str(1 + (os.getpid() + o) % 100) for o in (0, 1, 50, 70)}
    ports = _udp_ports()
    d = 1 + (os.getpid() + offset) % 100
    for _ in range(101):
        if str(d) not in taken and not domain_in_use(d, ports):
            return d
        d = 1 + d % 100
    return 1 + (os.getpid() + offset) % 100


def env_for(domain_id: int) -> dict[str, str]:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), PYTHONUNBUFFERED="1")
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    src = [str(ROOT / "ros_ws" / "src" / p) for p in ("rehab_contracts", "rehab_control", "rehab_hw_sim", "rehab_hmi", "rehab_bag", "rehab_analysis", "rehab_tools")]
    env["PYTHONPATH"] = os.pathsep.join(src + [env.get("PYTHONPATH", "")])
    return env


def executable(name: str) -> Path:
    from rehab_tools.nodeset import NodeSpec

    return NodeSpec(name, "rehab_bag", name).executable_path()


def stop(proc: subprocess.Popen, timeout: float = 20.0) -> None:
    """SIGINT, wait, then kill: always called in a finally."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)


def rehab(*args: str, env: dict[str, str], timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "rehab_tools.cli", *args], capture_output=True, text=True,
                          timeout=timeout, env=env, cwd=ROOT)


# ---------------------------------------------------------------------------
# the hand-built session
# ---------------------------------------------------------------------------
N = 2000
T0_NS = 2_000_000_000
DT_NS = 1_000_000
NAMES = ["hip", "knee"]
k = np.arange(N)
QD = np.column_stack([k / 4096.0, -k / 8192.0])
E = np.column_stack([np.where(k < 1000, 1 / 128, -1 / 64), np.full(N, 1 / 256)])
Q = QD + E
QDOT = np.tile([0.5, -0.25], (N, 1))
TAU = np.column_stack([np.where(k < 1500, 10.0, 20.0), np.full(N, -5.0)])
TAU_P = np.tile([3.0, -1.0], (N, 1))
EPISODE = (k >= 600) & (k < 800)
SAFE_HOLD_K, RESET_K = 1200, 1300


def write_known_session(path: Path, *, storage: str = "mcap", log_offset_ns: int = 0,
                        topics: set[str] | None = None) -> None:
    """The hand-built session (see the module constants); ``log_offset_ns`` shifts the log times
    away from the stamps (as ``ros2 bag record`` logs receive times); ``topics`` keeps only those."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    from rehab_bag.typestore import rehab_typestore

    ts = rehab_typestore()
    T = ts.types

    def header(ns: int):
        return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9,
                                                                                nanosec=ns % 10**9), frame_id="")

    from rehab_contracts import topics as tp

    types = {
        **{t: tp.TYPES[t] for t in (tp.JOINT_STATES, tp.REFERENCE, tp.COMMAND, tp.PATIENT_EFFORT, tp.INTERACTION)},
        tp.PEDAL_WRENCH: tp.WRENCH_TYPE,
        **{t: tp.TYPES[t] for t in (tp.PSTIL, tp.MODE, tp.SAFETY, tp.DIAGNOSTICS, tp.ROBOT_DESCRIPTION, tp.CLOCK)},
    }
    if topics is not None:
        types = {t: v for t, v in types.items() if t in topics}
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    v3 = T["geometry_msgs/msg/Vector3"]
    z0 = np.zeros(0)
    with Writer(path, version=9, storage_plugin=plugin) as w:
        conns = {t: w.add_connection(t, ty, typestore=ts) for t, ty in types.items()}

        def put(topic: str, ns: int, msg) -> None:
            if topic in conns:
                w.write(conns[topic], ns + log_offset_ns, ts.serialize_cdr(msg, types[topic]))

        put("/robot_description", T0_NS, T["std_msgs/msg/String"](data="<robot name='known'/>"))
        for kk, (ex, law) in ((0, ("passive", "pd")), (1000, ("active_assistive", "impedance"))):
            ns = T0_NS + kk * DT_NS
            put("/rehab/mode", ns, T["rehab_msgs/msg/ControlMode"](
                header=header(ns), exercise=ex, law=law, joint_names=NAMES, kp=z0, ki=z0, kv=z0,
                impedance_mass=z0, impedance_damping=z0, impedance_stiffness=z0, wrench_topic="", interaction=1,
                parameter_names=[], parameter_values=z0))
        for i in range(N):
            ns = T0_NS + i * DT_NS
            h = header(ns)
            put("/clock", ns, T["rosgraph_msgs/msg/Clock"](clock=h.stamp))
            put("/joint_states", ns, T["sensor_msgs/msg/JointState"](
                header=h, name=NAMES, position=Q[i].copy(), velocity=QDOT[i].copy(), effort=TAU[i].copy()))
            put("/rehab/reference", ns, T["rehab_msgs/msg/Reference"](
                header=h, step=i, name=NAMES[::-1], position=QD[i, ::-1].copy(), velocity=np.zeros(2),
                acceleration=np.zeros(2), method=0 if i < 1000 else 1, plan_id="known", repetition=i // 500))
            put("/rehab/command", ns, T["rehab_msgs/msg/EffortCommand"](
                header=h, step=i, name=NAMES, effort=TAU[i].copy(), law="pd" if i < 1000 else "impedance",
                    commander="controller", claim=1))
            put("/rehab/patient/effort", ns, T["sensor_msgs/msg/JointState"](
                header=h, name=NAMES, position=z0, velocity=z0, effort=TAU_P[i].copy()))
            put("/rehab/interaction", ns, T["rehab_msgs/msg/InteractionState"](
                header=h, step=i, name=NAMES, voluntary_torque=np.array([2.5, -1.0]),
                robot_torque=TAU[i] - TAU_P[i], voluntary_force=v3(x=3.0, y=0.0, z=4.0), static_force=120.0,
                measured_force=100.0 + i % 10, mode=1 if i < 500 else 2))
            f = (60.0, 0.0, 80.0) if i >= 1500 else (0.0, 0.0, 50.0)
            put("/rehab/wrench/pedal", ns, T["geometry_msgs/msg/WrenchStamped"](
                header=h, wrench=T["geometry_msgs/msg/Wrench"](force=v3(x=f[0], y=f[1], z=f[2]),
                                                              torque=v3(x=0.0, y=0.0, z=0.0))))
            put("/rehab/pstil", ns, T["rehab_msgs/msg/PstilState"](
                header=h, step=i, name=NAMES, position_feature=np.zeros(2), velocity_feature=np.zeros(2),
                error_range=np.zeros(2), chi_p=np.zeros(2), chi_v=np.zeros(2), rho=np.zeros(2),
                rho_max=0.9 if EPISODE[i] else 0.1, level=2 if EPISODE[i] else 0))
            if i % 100 == 0:
                state = 1 if SAFE_HOLD_K <= i < RESET_K else 0
                put("/rehab/safety", ns, T["rehab_msgs/msg/SafetyStatus"](
                    header=h, source="plant", state=state, state_name=["OK", "SAFE_HOLD"][state], stop_category=0,
                    reason="watchdog" if state else "", latched=bool(state), step=i,
                    deadline_misses=(i * 7) // (N - 100), lockstep_timeouts=0, rejected_commands=0,
                    late_periods=0, rejected_invalid=0, rejected_wrong_step=0, rejected_foreign=0, commander_faults=0,
                    commander="controller",
                    saturations=3 if i >= 1000 else 0, saturated_joints=["hip"] if i >= 1000 else []))
        # the plant's report of its disturbance episodes (plant time: from stamp 0)
        kv = T["diagnostic_msgs/msg/KeyValue"]
        put("/diagnostics", T0_NS, T["diagnostic_msgs/msg/DiagnosticArray"](
            header=header(T0_NS), status=[T["diagnostic_msgs/msg/DiagnosticStatus"](
                level=0, name="plant: disturbance episodes", message="1 episode(s)", hardware_id="",
                values=[kv(key="episodes", value="1"), kv(key="episode0.kind", value="tremor"),
                        kv(key="episode0.start_s", value="2.3"), kv(key="episode0.duration_s", value="0.2"),
                        kv(key="episode0.size_nm", value="1.5")])]))
        for i, (lvl, name) in ((10, (2, "plant: watchdog")), (20, (1, "controller: rejected reference")),
                               (30, (1, "controller: rejected reference"))):
            ns = T0_NS + i * DT_NS
            put("/diagnostics", ns, T["diagnostic_msgs/msg/DiagnosticArray"](
                header=header(ns), status=[T["diagnostic_msgs/msg/DiagnosticStatus"](
                    level=lvl, name=name, message="m", hardware_id="", values=[])]))
