"""Process lifetime of a session: its node, recorder and bridge processes never outlive the session process.

- :func:`die_with_parent` (called first thing by every child process of a session: the node runner,
  ``bag record``, the Foxglove bridge): the kernel sends the child ``SIGTERM`` when the session process dies,
  however it dies (``prctl(PR_SET_PDEATHSIG)``; SIGKILL included). The children treat SIGTERM as a clean stop
  (summary written, bag closed). A parent that died before the call is caught by comparing ``getppid()``
  with the pid the session wrote into the environment (:data:`PARENT_ENV`).
- :func:`signals_as_interrupt` (the session process): SIGTERM and SIGHUP raise ``KeyboardInterrupt`` like
  Ctrl-C, so a script, systemd or a CI runner that stops a session gets what Ctrl-C gives: every node stopped,
  the bag closed, the summary printed.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import os
import signal
import threading
from collections.abc import Iterator
from typing import Any

__all__ = ["PARENT_ENV", "die_with_parent", "signals_as_interrupt", "signals_handled"]

PARENT_ENV = "WINGTUNNEL_PARENT_PID"
"""Environment variable with the pid of the session process (set by ``session_run.session_env``)."""

_PR_SET_PDEATHSIG = 1


def die_with_parent(sig: int = signal.SIGTERM) -> bool:
    """Ask for ``sig`` when the parent process dies, if a session started this process (:data:`PARENT_ENV`).

    Returns whether the request was made (Linux only; a process not started by a session is left alone).
    """
    parent = os.environ.get(PARENT_ENV)
    if not parent:
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        if libc.prctl(_PR_SET_PDEATHSIG, int(sig), 0, 0, 0) != 0:
            return False
    except (OSError, AttributeError):  # pragma: no cover - no libc / not Linux
        return False
    try:
        if os.getppid() != int(parent):  # the session died before the request: stop now
            os.kill(os.getpid(), sig)
    except ValueError:
        pass
    return True


@contextlib.contextmanager
def signals_handled(signals: tuple[int, ...], handler: Any) -> Iterator[None]:
    """Within the block, ``signals`` go to ``handler`` (a function, or ``signal.SIG_IGN``); the previous
    handlers are restored after it. Only the main thread can set handlers: elsewhere nothing changes."""
    previous: dict[int, Any] = {}
    if threading.current_thread() is threading.main_thread():
        for s in signals:
            try:
                previous[s] = signal.signal(s, handler)
            except (ValueError, OSError):  # pragma: no cover
                pass
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


def _interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt(signal.Signals(signum).name)


def signals_as_interrupt(
    signals: tuple[int, ...] = (signal.SIGTERM, signal.SIGHUP),
) -> contextlib.AbstractContextManager[None]:
    """Within the block, ``signals`` raise ``KeyboardInterrupt`` in the main thread (as SIGINT does)."""
    return signals_handled(signals, _interrupt)
