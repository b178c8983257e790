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
import time

__all__ = ["RECEIVE_THREADS", "ReceiveThreads", "bridge_priority", "bridge_receive_priority",
           "lock_current_memory", "make_realtime",
           "minimal_timer_slack", "raise_receive_threads", "receive_priority", "recorder_priority",
           "thread_cpu_s", "thread_priorities"]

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


RECEIVE_THREADS = ("recv", "recvUC", "recvMC", "recvMCUC", "dq.user", "tev")
"""Cyclone DDS's threads that carry a sample from the socket into a reader's history and acknowledge it: the
receive thread(s), the user-data delivery queue and the timed-event thread (ACKNACKs, heartbeats)."""


def receive_priority(node_priority: int) -> int:
    """The recorder's DDS receive threads: one above the nodes, so that they keep draining the socket while
    the recorder's own Python, below the nodes, waits (the live bridge's: :func:`bridge_receive_priority`).

    Measured (twelfth session, docs/benchmarks.md): with the recorder's threads all at its priority, two
    busy processes between it and the nodes starved it for 1 s at a time; its socket overflowed (18695
    drops) and thousands of samples were lost, which the publishers' keep-last-10 history cannot repair.
    The receive threads use ~0.07 core, so running them above the nodes costs the nodes little."""
    return 0 if node_priority <= 0 else min(99, node_priority + 1)


def bridge_receive_priority(node_priority: int) -> int:
    """The live bridge's DDS receive threads: at the nodes' own priority, not above it as the recorder's.

    Above everything below the nodes (the bridge's own Python, ordinary processes), so its socket is drained
    while the bridge waits, but they do not preempt a node: a viewer is not the record. Measured (seventeenth
    session, docs/benchmarks.md, 500 Hz with a client on the tip lasers): with the bridge's receive threads
    one above the nodes, beside the recorder's, the plant missed 735 and 931 deadlines in 15 s and the
    latency p99 was 2.2-2.3 ms; at the nodes' priority 58 and 77 misses, 0.97-1.0 ms, the client missing
    no sample in either."""
    return 0 if node_priority <= 0 else min(99, node_priority)


def _task_stats(pid: int | str) -> list[tuple[int, str, list[str]]]:
    """``(tid, thread name, the stat fields after the name)`` of every thread of process ``pid`` (``/proc``;
    empty where it cannot be read). ``fields[k]`` is stat field ``k + 3``."""
    out: list[tuple[int, str, list[str]]] = []
    try:
        tasks = os.listdir(f"/proc/{pid}/task")
    except OSError:
        return out
    for t in tasks:
        try:
            with open(f"/proc/{pid}/task/{t}/stat", encoding="utf-8") as f:
                stat = f.read()
        except OSError:
            continue
        out.append((int(t), stat[stat.index("(") + 1:stat.rindex(")")], stat[stat.rindex(")") + 2:].split()))
    return out


def raise_receive_threads(priority: int, names: tuple[str, ...] = RECEIVE_THREADS) -> set[str]:
    """Give this process's threads named ``names`` (DDS's, started by the backend) SCHED_FIFO ``priority``;
    return the names of those that got it (see :class:`ReceiveThreads`)."""
    done: set[str] = set()
    if priority <= 0 or not hasattr(os, "sched_setscheduler"):
        return done
    for tid, name, _ in _task_stats("self"):
        if name in names:
            try:
                os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(int(min(priority, 99))))
                done.add(name)
            except (PermissionError, OSError):
                continue
    return done


class ReceiveThreads:
    """:func:`raise_receive_threads` until every thread of :data:`RECEIVE_THREADS` that DDS runs got the
    priority: DDS names its threads from inside them, some time after they start (right after the
    participant was created, a recorder's six threads were all still called ``python``), so a process calls
    :meth:`raise_pending` from its loop (cheap once done, and it stops trying after ``give_up_s``)."""

    def __init__(self, priority: int, give_up_s: float = 10.0) -> None:
        self.priority = priority
        self.raised: set[str] = set()
        self._deadline = time.monotonic() + give_up_s
        self.done = priority <= 0 or not hasattr(os, "sched_setscheduler")
        self.raise_pending()

    @property
    def status(self) -> str:
        """``fifo:<prio>`` once the receive thread itself has it, else ``none``."""
        return f"fifo:{self.priority}" if "recv" in self.raised or "recvUC" in self.raised else "none"

    def raise_pending(self) -> None:
        if self.done:
            return
        names = tuple(n for n in RECEIVE_THREADS if n not in self.raised)
        self.raised.update(raise_receive_threads(self.priority, names))
        # one receive thread (the default) or several (recvUC, recvMC): done once the delivery and the
        # timed-event threads have it too
        receiving = "recv" in self.raised or "recvUC" in self.raised
        if (receiving and {"tev", "dq.user"} <= self.raised) or time.monotonic() > self._deadline:
            self.done = True


def thread_priorities(pid: int | str = "self") -> dict[str, tuple[int, int]]:
    """``{thread name: (policy, rt_priority)}`` of process ``pid`` from ``/proc`` (policy 1 = SCHED_FIFO;
    the last thread of a name wins)."""
    # stat fields 41 (policy) and 40 (rt_priority)
    return {name: (int(f[38]), int(f[37])) for _, name, f in _task_stats(pid)}


def thread_cpu_s(pid: int | str = "self") -> dict[int, tuple[str, float]]:
    """``{tid: (thread name, CPU seconds so far)}`` of process ``pid``: user + system time of each thread
    (stat fields 14 and 15), from ``/proc``. The main thread's tid is the pid. What separates a node's own
    Python (its main thread) from the DDS library's threads (``recv``, ``dq.user``, ``tev``, ...)."""
    tick = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
    return {tid: (name, (int(f[11]) + int(f[12])) / tick) for tid, name, f in _task_stats(pid)}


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
