"""The web executable (rehab_hmi.web_node) as a process of its own, as the
screen's benchmark and tests start it: its command line, and the address it
prints once it serves (:data:`rehab_hmi.web_node.URL_LINE`)."""
from __future__ import annotations

import re
import subprocess
import sys
import time
from pathlib import Path

from rehab_hmi.web_node import URL_LINE

#: the address in the line the executable (or ``rehab session web``) prints once it serves
URL_RE = re.compile(re.escape(URL_LINE) + r"(\S+)")


def web_node_command(*params: str) -> list[str]:
    """``python -m rehab_hmi.web_node`` with each ``name:=value`` of `params` as a ROS parameter."""
    cmd = [sys.executable, "-m", "rehab_hmi.web_node", "--ros-args"]
    for p in params:
        cmd += ["-p", p]
    return cmd


def wait_for_url(log: Path, proc: subprocess.Popen, timeout_s: float = 60.0) -> str:
    """The address `proc` printed into `log` once it serves; "" when it exited first or `timeout_s` passed."""
    t_end = time.monotonic() + timeout_s
    while True:
        exited = proc.poll() is not None
        m = URL_RE.search(log.read_text())
        if m:
            return m.group(1)
        if exited or time.monotonic() >= t_end:
            return ""
        time.sleep(0.1)
