"""DDS isolation of a session: a domain id of its own, loopback sockets.

- :class:`DomainLease` holds an exclusive lock on a domain id for the
  session's lifetime (``<tmp>/rehab-domains/<id>.lock``, flock): two
  sessions on one machine never share a domain. A requested id
  (``rehab up --domain-id``) that another session holds is refused; an
  exported ``ROS_DOMAIN_ID`` is used when free, else a free one is taken.
- :func:`isolated_env` sets a Fast DDS profile (``FASTRTPS_DEFAULT_PROFILES_FILE``,
  the only variable Fast DDS 2.14 reads) whose transports are shared memory
  plus UDP bound to 127.0.0.1, whose discovery and data locators are
  127.0.0.1 (unicast, no multicast group), and whose initial peers cover the
  first 32 participants on 127.0.0.1, so no node opens a socket on 0.0.0.0
  or on the machine's external addresses; the participant lease is short
  (2 s, announced every 0.25 s), so a killed process leaves the graph within
  about two seconds (1 s let a process starved on a loaded machine drop out
  of the graph for a moment; the runner reports a death at once anyway). The
  profile alone decides: ``ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT``
  (rmw_fastrtps' LOCALHOST range adds a participant-wide UDP transport of its
  own, with sockets on 0.0.0.0 and the Ethernet address; OFF finds no peer).
"""
from __future__ import annotations

import fcntl
import hashlib
import os
import tempfile
from pathlib import Path

from rehab_tools.nodeset import NodeSetError

#: domain ids usable with the default port mapping on one host
DOMAIN_IDS = range(1, 102)

FASTDDS_PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<!-- rehab stack: shared memory + UDP on loopback only (unicast); short participant lease -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>rehab_shm</transport_id>
      <type>SHM</type>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>rehab_udp_loopback</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
      <maxInitialPeersRange>32</maxInitialPeersRange>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="rehab_loopback" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>rehab_shm</transport_id>
        <transport_id>rehab_udp_loopback</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <defaultUnicastLocatorList>
        <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
      </defaultUnicastLocatorList>
      <builtin>
        <discovery_config>
          <leaseDuration><sec>2</sec></leaseDuration>
          <leaseAnnouncement><sec>0</sec><nanosec>250000000</nanosec></leaseAnnouncement>
        </discovery_config>
        <metatrafficUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </metatrafficUnicastLocatorList>
        <initialPeersList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </initialPeersList>
      </builtin>
    </rtps>
  </participant>
</profiles>
"""


def _lock_dir() -> Path:
    d = Path(tempfile.gettempdir()) / "rehab-domains"
    d.mkdir(mode=0o1777, exist_ok=True)
    return d


class DomainLease:
    """An exclusive domain id for one session (a context manager)."""

    def __init__(self, domain_id: int | None = None) -> None:
        self.from_env = domain_id is None and bool(os.environ.get("ROS_DOMAIN_ID", "").strip())
        if self.from_env:
            try:
                domain_id = int(os.environ["ROS_DOMAIN_ID"])
            except ValueError as exc:
                raise NodeSetError(f"ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']!r} is not a number") from exc
        if domain_id is not None and domain_id not in DOMAIN_IDS:
            raise NodeSetError(f"domain id {domain_id} is outside {DOMAIN_IDS.start}-{DOMAIN_IDS.stop - 1}")
        self.requested = domain_id
        self.domain_id: int | None = None
        self.note = ""
        self._fd: int | None = None

    def _try(self, d: int) -> bool:
        fd = os.open(_lock_dir() / f"{d}.lock", os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            return False
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self._fd, self.domain_id = fd, d
        return True

    def __enter__(self) -> DomainLease:
        if self.requested is not None:
            if not self._try(self.requested):
                holder = (_lock_dir() / f"{self.requested}.lock").read_text().strip() or "?"
                if self.from_env:
                    # an exported ROS_DOMAIN_ID another session holds is not shared: a free one instead
                    self.note = f"ROS_DOMAIN_ID={self.requested} is held by pid {holder}: using another"
                    return self._any()
                raise NodeSetError(f"ROS domain {self.requested} is in use by another rehab session (pid {holder}); "
                                   "leave out --domain-id to get a free one")
            return self
        return self._any()

    def _any(self) -> DomainLease:
        start = os.getpid() % len(DOMAIN_IDS)
        for i in range(len(DOMAIN_IDS)):
            if self._try(DOMAIN_IDS[(start + i) % len(DOMAIN_IDS)]):
                return self
        raise NodeSetError("no free ROS domain id on this machine (all 101 held by rehab sessions)")

    def __exit__(self, *exc) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def fastdds_profile() -> Path:
    """The loopback profile, written once per user and version to the temp
    directory (its name carries a hash of its text: another checkout of the
    stack on this machine, with another profile, never rewrites it under a
    running session)."""
    digest = hashlib.sha256(FASTDDS_PROFILE.encode()).hexdigest()[:12]
    path = Path(tempfile.gettempdir()) / f"rehab_fastdds_loopback_{os.getuid()}_{digest}.xml"
    if not path.is_file() or path.read_text() != FASTDDS_PROFILE:
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(FASTDDS_PROFILE)
        tmp.replace(path)
    return path


def isolated_env(domain_id: int) -> dict[str, str]:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    # the profile decides (module doc); nothing else may widen it
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SYSTEM_DEFAULT"
    for widening in ("ROS_STATIC_PEERS", "ROS_LOCALHOST_ONLY", "ROS_DISCOVERY_SERVER"):
        env.pop(widening, None)
    env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(fastdds_profile())
    env["PYTHONUNBUFFERED"] = "1"
    return env
