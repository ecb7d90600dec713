"""The drives' YAML (``hardware_config``): one entry per joint, parsed into
checked settings with one clear message per mistake (no CAN I/O here).

    bus: virtual                 # python-can "interface[:channel]"; --can overrides it
    master_node_id: 127          # the master's heartbeat id (consumed by every drive)
    heartbeat:
      master_period_ms: 10       # the master's heartbeat producer
      drive_period_ms: 10        # each drive's producer, 0x1017
      drive_timeout_ms: 100      # each drive's consumer of the master, 0x1016
      master_timeout_ms: 100     # the master's consumer of each drive
    sdo_timeout_s: 0.5
    tpdo_timeout_s: 0.0          # 0 = one period (realtime); lockstep runs give more
    drives:
      - joint: hip               # the URDF joint this drive moves
        node_id: 1
        eds: cia402_servo.eds    # a file shipped in rehab_hw_canopen/eds, or a path
        encoder_counts_per_rev: 4096
        gear_ratio: 32
        rated_torque_mnm: 2000   # checked against 0x6076; omit to take the drive's
        direction: 1
        offset_counts: 0
        torque_limit_nm: 60      # default: the URDF's effort limit
        velocity_unit: increments_per_s
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rehab_hw_canopen.units import VELOCITY_UNITS, AxisScaling

EDS_DIR = Path(__file__).resolve().parent / "eds"
CONFIG_DIR = Path(__file__).resolve().parent / "config"
DEFAULT_MASTER_NODE_ID = 127

_DRIVE_KEYS = {"joint", "node_id", "eds", "encoder_counts_per_rev", "gear_ratio", "rated_torque_mnm",
               "torque_constant_nm_per_a", "rated_current_a", "direction", "offset_counts", "torque_limit_nm",
               "velocity_unit", "lead_m"}
_TOP_KEYS = {"bus", "master_node_id", "heartbeat", "sdo_timeout_s", "tpdo_timeout_s", "drives", "bitrate",
             "enable_timeout_s"}
_HEARTBEAT_KEYS = {"master_period_ms", "drive_period_ms", "drive_timeout_ms", "master_timeout_ms"}


class ConfigError(ValueError):
    """A mistake in the drives' YAML (the message names the key)."""


@dataclass(frozen=True)
class DriveConfig:
    joint: str
    node_id: int
    eds: Path
    encoder_counts_per_rev: int
    gear_ratio: float = 1.0
    rated_torque_mnm: float | None = None      # None: read 0x6076 from the drive
    direction: int = 1
    offset_counts: int = 0
    torque_limit_nm: float | None = None       # None: the URDF's effort limit
    velocity_unit: str = "increments_per_s"
    lead_m: float = 0.0                        # > 0: a prismatic joint (metres per output turn)

    @property
    def prismatic(self) -> bool:
        return self.lead_m > 0

    def scaling(self, rated_torque_mnm: float) -> AxisScaling:
        """This drive's joint <-> drive units, with the motor's rated torque (0x6076) [mN m]."""
        return AxisScaling(self.encoder_counts_per_rev, self.gear_ratio, rated_torque_mnm / 1000.0, self.direction,
                           self.offset_counts, self.prismatic, self.lead_m, self.velocity_unit)


@dataclass(frozen=True)
class HeartbeatConfig:
    master_period_ms: int = 10
    drive_period_ms: int = 10
    drive_timeout_ms: int = 100
    master_timeout_ms: int = 100


@dataclass(frozen=True)
class CanopenConfig:
    bus: str = "virtual"
    bitrate: int = 1_000_000
    master_node_id: int = DEFAULT_MASTER_NODE_ID
    heartbeat: HeartbeatConfig = field(default_factory=HeartbeatConfig)
    sdo_timeout_s: float = 0.5
    tpdo_timeout_s: float = 0.0
    enable_timeout_s: float = 2.0
    drives: tuple[DriveConfig, ...] = ()

    def drive_for(self, joint: str) -> DriveConfig:
        return next(d for d in self.drives if d.joint == joint)


def resolve_eds(name: str) -> Path:
    """A shipped EDS by file name, or a path."""
    p = Path(name)
    if not p.is_absolute() and (EDS_DIR / p).is_file():
        return EDS_DIR / p
    if p.is_file():
        return p
    shipped = ", ".join(sorted(f.name for f in EDS_DIR.glob("*.eds")))
    raise ConfigError(f"eds {name!r}: no such file (shipped: {shipped})")


def _number(entry: Mapping[str, Any], key: str, where: str, default: Any = None, *, integer: bool = False,
            positive: bool = False) -> Any:
    value = entry.get(key, default)
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{where}: {key} must be a number, got {value!r}")
    if integer and value != int(value):
        raise ConfigError(f"{where}: {key} must be an integer, got {value!r}")
    if not math.isfinite(value) or (positive and value <= 0):
        raise ConfigError(f"{where}: {key} must be {'> 0' if positive else 'finite'}, got {value!r}")
    return int(value) if integer else float(value)


def _drive(entry: Any, k: int) -> DriveConfig:
    where = f"drives[{k}]"
    if not isinstance(entry, Mapping):
        raise ConfigError(f"{where}: expected a mapping, got {entry!r}")
    unknown = set(entry) - _DRIVE_KEYS
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {sorted(unknown)} (known: {sorted(_DRIVE_KEYS)})")
    for key in ("joint", "node_id", "encoder_counts_per_rev"):
        if key not in entry:
            raise ConfigError(f"{where}: {key} is required")
    where = f"drives[{k}] ({entry['joint']})"
    node_id = _number(entry, "node_id", where, integer=True)
    if not 1 <= node_id <= 127:
        raise ConfigError(f"{where}: node_id must be 1..127, got {node_id}")
    rated = _number(entry, "rated_torque_mnm", where, positive=True)
    kt = _number(entry, "torque_constant_nm_per_a", where, positive=True)
    current = _number(entry, "rated_current_a", where, positive=True)
    if (kt is None) != (current is None):
        raise ConfigError(f"{where}: torque_constant_nm_per_a and rated_current_a go together")
    if kt is not None:
        from_kt = kt * current * 1000.0
        if rated is not None and abs(rated - from_kt) > 1e-6 * rated:
            raise ConfigError(f"{where}: rated_torque_mnm {rated} disagrees with torque_constant_nm_per_a × "
                              f"rated_current_a = {from_kt:g} mN m")
        rated = from_kt
    direction = _number(entry, "direction", where, 1, integer=True)
    if direction not in (1, -1):
        raise ConfigError(f"{where}: direction must be 1 or -1, got {direction}")
    unit = str(entry.get("velocity_unit", "increments_per_s"))
    if unit not in VELOCITY_UNITS:
        raise ConfigError(f"{where}: velocity_unit must be one of {list(VELOCITY_UNITS)}, got {unit!r}")
    return DriveConfig(
        joint=str(entry["joint"]), node_id=node_id, eds=resolve_eds(str(entry.get("eds", "cia402_servo.eds"))),
        encoder_counts_per_rev=_number(entry, "encoder_counts_per_rev", where, integer=True, positive=True),
        gear_ratio=_number(entry, "gear_ratio", where, 1.0, positive=True), rated_torque_mnm=rated,
        direction=direction, offset_counts=_number(entry, "offset_counts", where, 0, integer=True),
        torque_limit_nm=_number(entry, "torque_limit_nm", where, positive=True), velocity_unit=unit,
        lead_m=_number(entry, "lead_m", where, 0.0) or 0.0)


def parse_config(data: Mapping[str, Any], joint_names: list[str] | tuple[str, ...]) -> CanopenConfig:
    """Check `data` (the parsed YAML) against the robot's joints."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"expected a mapping, got {type(data).__name__}")
    unknown = set(data) - _TOP_KEYS
    if unknown:
        raise ConfigError(f"unknown key(s) {sorted(unknown)} (known: {sorted(_TOP_KEYS)})")
    raw = data.get("drives")
    if not isinstance(raw, list) or not raw:
        raise ConfigError("drives: a list with one entry per joint is required")
    drives = [_drive(e, k) for k, e in enumerate(raw)]
    by_joint = {d.joint: d for d in drives}
    if len(by_joint) != len(drives):
        raise ConfigError("drives: a joint appears twice")
    ids = [d.node_id for d in drives]
    if len(set(ids)) != len(ids):
        raise ConfigError(f"drives: node ids must be unique, got {ids}")
    missing = [j for j in joint_names if j not in by_joint]
    extra = [j for j in by_joint if j not in joint_names]
    if missing or extra:
        raise ConfigError(f"drives: the robot's joints are {list(joint_names)}; "
                          + (f"no drive for {missing}" if missing else "")
                          + ("; " if missing and extra else "")
                          + (f"no such joint {extra}" if extra else ""))
    hb_raw = data.get("heartbeat", {}) or {}
    if not isinstance(hb_raw, Mapping) or set(hb_raw) - _HEARTBEAT_KEYS:
        raise ConfigError(f"heartbeat: a mapping of {sorted(_HEARTBEAT_KEYS)}")
    hb = HeartbeatConfig(**{k: _number(hb_raw, k, "heartbeat", integer=True, positive=True) for k in hb_raw})
    if hb.drive_timeout_ms <= hb.master_period_ms or hb.master_timeout_ms <= hb.drive_period_ms:
        raise ConfigError("heartbeat: each consumer's timeout must be longer than its producer's period")
    master = _number(data, "master_node_id", "master_node_id", DEFAULT_MASTER_NODE_ID, integer=True)
    if not 1 <= master <= 127 or master in ids:
        raise ConfigError(f"master_node_id must be 1..127 and no drive's id, got {master}")
    ordered = tuple(by_joint[j] for j in joint_names)
    return CanopenConfig(
        bus=str(data.get("bus", "virtual")),
        bitrate=_number(data, "bitrate", "bitrate", 1_000_000, integer=True, positive=True),
        master_node_id=master, heartbeat=hb,
        sdo_timeout_s=_number(data, "sdo_timeout_s", "sdo_timeout_s", 0.5, positive=True),
        tpdo_timeout_s=_number(data, "tpdo_timeout_s", "tpdo_timeout_s", 0.0) or 0.0,
        enable_timeout_s=_number(data, "enable_timeout_s", "enable_timeout_s", 2.0, positive=True),
        drives=ordered)
