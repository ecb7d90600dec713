"""A session's nodes end with their runner (no rclpy).

The runner (``rehab up``) starts each node process with its own pid in
``REHAB_PARENT_PID``. Such a process asks the kernel for a signal when its
parent dies (Linux ``prctl(PR_SET_PDEATHSIG)``): a SIGKILLed runner, which
can neither stop its nodes nor wait for the recorder, still has every node
stop as on SIGTERM, in the safe state (the plant's hold, recorded), the bag
drained and closed. A process whose runner died before it got that far
stops at once. Without the variable (a node started by hand) nothing changes.
"""
from __future__ import annotations

import ctypes
import os
import signal

PARENT_PID_ENV = "REHAB_PARENT_PID"
PARENT_DIED_SIGNAL = signal.SIGTERM
_PR_SET_PDEATHSIG = 1


def expected_parent() -> int | None:
    """The runner's pid this process was started with, or None."""
    value = os.environ.get(PARENT_PID_ENV, "").strip()
    return int(value) if value.isdigit() else None


def parent_gone() -> bool:
    """Was this process started by a runner that is no longer its parent?"""
    want = expected_parent()
    return want is not None and os.getppid() != want


def die_with_parent() -> bool:
    """Have PARENT_DIED_SIGNAL sent to this process when the runner dies
    (and now, if it died already). False where there is no runner or the
    kernel offers no such signal."""
    if expected_parent() is None:
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(_PR_SET_PDEATHSIG, int(PARENT_DIED_SIGNAL), 0, 0, 0) != 0:
            return False
    except (OSError, AttributeError):   # not Linux
        return False
    if parent_gone():                    # it died before the request was in place
        os.kill(os.getpid(), PARENT_DIED_SIGNAL)
    return True
