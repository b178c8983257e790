"""Test helper: start ``wingtunnel session ... --foxglove 0`` as a process and read its live view's URL."""

from __future__ import annotations

import queue
import re
import subprocess
import threading
import time
from collections.abc import Sequence

import pytest

URL = re.compile(r"foxglove: open (ws://127\.0\.0\.1:\d+)")


class LiveSession:
    """The session process, its stderr lines as they come (``err``) and the live view's ``url``."""

    def __init__(self, cmd: Sequence[str], timeout_s: float = 240.0) -> None:
        self.proc = subprocess.Popen(list(cmd), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.err: list[str] = []
        self._lines: queue.Queue[str] = queue.Queue()
        threading.Thread(target=self._read_stderr, daemon=True).start()
        self.url = self._wait_for_url(timeout_s)

    def _read_stderr(self) -> None:
        assert self.proc.stderr is not None
        for ln in self.proc.stderr:
            self.err.append(ln)
            self._lines.put(ln)

    def _wait_for_url(self, timeout_s: float) -> str:
        t_end = time.monotonic() + timeout_s
        while True:
            try:
                ln = self._lines.get(timeout=max(0.1, t_end - time.monotonic()))
            except queue.Empty:
                self.kill()
                pytest.fail(f"no foxglove url on stderr: {self.stderr_tail()}")
            m = URL.search(ln)
            if m:
                return m.group(1)
            if self.proc.poll() is not None and self._lines.empty():
                pytest.fail(f"session ended without a live server: {self.stderr_tail()}")

    def stderr_tail(self, n: int = 800) -> str:
        return "".join(self.err)[-n:]

    def communicate(self, timeout_s: float = 300.0) -> str:
        """Wait for the session's end; its stdout."""
        out, _ = self.proc.communicate(timeout=timeout_s)
        return out

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
