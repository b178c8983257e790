"""Real-time process settings where the OS permits them (Linux): SCHED_FIFO priority and locked memory.

As ros2_control does for its loop: a real-time scheduling priority keeps the node's loop (and the DDS
threads it starts afterwards, which inherit the policy) ahead of ordinary processes on a busy machine, and
``mlockall`` keeps its pages resident. Both are best effort: without the privilege (``EPERM``) the node runs
as an ordinary process and says so in its diagnostics (``realtime``: ``fifo:<prio>`` or ``none``).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os

__all__ = ["bridge_priority", "lock_current_memory", "make_realtime", "minimal_timer_slack",
           "recorder_priority"]

_MCL_CURRENT = 1
_PR_SET_TIMERSLACK = 29


def make_realtime(priority: int, pid: int = 0, lock_memory: bool = False) -> str:
    """Give process ``pid`` (0: this one) SCHED_FIFO ``priority`` (1..99; 0: nothing); return what was set."""
    if priority <= 0 or not hasattr(os, "sched_setscheduler"):
        return "none"
    try:
        os.sched_setscheduler(pid, os.SCHED_FIFO, os.sched_param(int(min(priority, 99))))
    except (PermissionError, OSError):
        return "none"
    if lock_memory and pid == 0:
        lock_current_memory()
    return f"fifo:{int(priority)}"


def recorder_priority(node_priority: int) -> int:
    """A session's recorder: real-time when the nodes are, 5 below them (at least 1)."""
    return 0 if node_priority <= 0 else max(1, node_priority - 5)


def bridge_priority(node_priority: int) -> int:
    """A session's Foxglove bridge: real-time when the nodes are, below the recorder (at least 1). Both
    must take every sample; an ordinary process beside SCHED_FIFO nodes is starved when they are busy."""
    return 0 if node_priority <= 0 else max(1, node_priority - 10)


def lock_current_memory() -> bool:
    """``mlockall(MCL_CURRENT)``: keep the pages mapped now resident (call after set-up; no MCL_FUTURE, so
    later mappings — and the process's peak RSS — are not forced in)."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        return bool(libc.mlockall(_MCL_CURRENT) == 0)
    except OSError:  # pragma: no cover - no libc
        return False


def minimal_timer_slack() -> bool:
    """``prctl(PR_SET_TIMERSLACK, 1)``: timed waits of this thread (and of the threads it starts afterwards,
    e.g. DDS's) end within 1 ns of their timeout instead of the kernel's default 50 µs slack. A SCHED_FIFO
    thread has no slack anyway; an ordinary process (no real-time privilege) gains up to 50 µs of latency
    per wait: an rcl wait with a zero timeout took 65 µs of wall time, 15 µs with the slack at 1 ns."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        return bool(libc.prctl(_PR_SET_TIMERSLACK, 1, 0, 0, 0) == 0)
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        return False
