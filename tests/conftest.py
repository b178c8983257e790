"""Suite-wide set-up.

Tests that interrupt a child process (a session, a bag writer) with SIGINT need the child to take SIGINT as
Ctrl-C. A child inherits an *ignored* SIGINT (a test runner started in the background by a non-interactive
shell has it ignored, and Python then keeps it ignored), but not a handler: with a handler installed here,
every child starts with the default disposition and Python turns SIGINT into KeyboardInterrupt, as in a
terminal. (Seen in a fresh-clone CI run started with ``nohup ... &``: three SIGINT tests hung.)
"""

from __future__ import annotations

import signal

if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

import pytest

from wingtunnel.transport import rclpy_available

#: The backends a session-level test runs on with real node processes on a wall clock: dds everywhere, rclpy
#: where it imports (a sourced ROS 2 Jazzy), skipped with the reason elsewhere (CI).
WALL_CLOCK_BACKENDS = (
    pytest.param("dds", marks=pytest.mark.dds),
    pytest.param("rclpy", marks=(pytest.mark.rclpy, pytest.mark.dds, pytest.mark.skipif(
        not rclpy_available(), reason="rclpy does not import (no ROS 2 Jazzy sourced)"))),
)


@pytest.fixture(params=WALL_CLOCK_BACKENDS)
def wall_backend(request: pytest.FixtureRequest) -> str:
    """The node processes' backend of a session-level test: ``dds``, and ``rclpy`` where it imports."""
    return str(request.param)
