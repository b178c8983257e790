"""Test helpers of the secure-session tests (dds and rclpy): a session with outsiders on its network.

:func:`run_with_outsiders` runs ``wingtunnel session`` (controller off, 30 m/s, 8 s, a bag) with or without
``--secure``; while it runs, an outside recorder without an enclave (our dds backend) records the domain and
an outside publisher (``intruder``: any command line) sends ``/wing/command``. It asserts what holds on every
backend - the session's bag (read back with rosbags) has every message its processes published; secure:
the outside bag has none of the session's data and the plant took no outside command; open (the control
arm): the outsiders got through - and returns the session's summary and the intruder's run, for the
backend's own checks. :func:`operator_calls` calls a secure session's stopper from the operator enclave and
from outside it.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from bag_counts import bag_counts, stamp_gaps

from wingtunnel.nodes.realtime import bridge_priority


def run_with_outsiders(backend: str, keystore: Path, secure: bool, domain_id: int, tmp_path: Path,
                       env: Mapping[str, str], intruder: Sequence[str]
                       ) -> tuple[dict[str, Any], subprocess.CompletedProcess[str]]:
    """The session and its outsiders (module docstring); returns ``(summary, intruder run)``."""
    session_file = tmp_path / "session.yaml"
    session_file.write_text(f"dds:\n  domain_id: {domain_id}\n", encoding="utf-8")
    bag, outside = tmp_path / "bag", tmp_path / "outside"
    sess = subprocess.Popen(
        [sys.executable, "-m", "wingtunnel", "session", str(session_file), "--backend", backend,
         *(["--secure", str(keystore)] if secure else []), "--duration-s", "8", "--controller", "off",
         "--airspeed-m-s", "30", "--bag", str(bag), "--json"],
        env=dict(env), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(4.0)  # the nodes are up and the run has started
        sniffer = subprocess.Popen(
            [sys.executable, "-m", "wingtunnel", "bag", "record", str(outside), "--backend", "dds",
             "--domain-id", str(domain_id), "--duration-s", "8", "--json",
             # to the session's end, even when its nodes were slow to start; and real-time, but below every
             # session process (at the recorder's level it took CPU from the session's own recorder): in CI
             # the open arm's sniffer got 336 of ~500 actuator messages once, none of the plant's another
             # time (at ordinary priority beside the session's real-time processes)
             "--realtime-priority", str(bridge_priority(20))],
            env=dict(env), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        probe = subprocess.run(list(intruder), env=dict(env), capture_output=True, text=True, timeout=60)
        sniffer.communicate(timeout=60)
        out, err = sess.communicate(timeout=120)
    finally:
        sess.kill()
    assert sess.returncode == 0, err[-2000:]
    summary = json.loads(out)
    plant = summary["nodes"]["plant_sim"]
    published = {row["topic"]: row["published"] for row in summary["topics"]}
    # the session's own bag, read back by rosbags: every message its processes published (open: and the
    # intruder's commands too)
    counts, _ = bag_counts(bag)
    assert published["/wing/laser/tip_le"] > 3000
    for topic, n in published.items():
        if n:
            got = counts.get(topic, 0)
            # a loss says where it was: the recorder's socket drops (an overflow mid-run) or none (at the
            # start or the end; one CI run of 5 lost 1 of 8102 tip_le samples, not reproduced in 24 runs)
            if (got != n) if secure else (got < n):
                rec = summary.get("recorder", {})
                where = stamp_gaps(bag, topic) if topic.startswith("/wing/laser/") else {}
                raise AssertionError((topic, got, n, where, {
                    k: rec.get(k) for k in ("socket_drops", "cpu_fraction", "receive_realtime")}))
    outside_counts, outside_names = bag_counts(outside)
    if secure:
        # the intruder's commands (a joint the plant does not know: each would be rejected) never arrived;
        # the plant took only the controller's (zeros: it is off)
        assert plant["commands_rejected"] == 0
        assert plant["commands"] <= published["/wing/command"]
        # the outsider recorded none of the session's data: only the intruder's own commands, if anything
        assert all(n == 0 for t, n in outside_counts.items() if t != "/wing/command"), outside_counts
        assert outside_names <= {"a"}
    else:
        assert "security" not in summary
        assert plant["commands_rejected"] > 0
        # the sniffer recorded the open session (no laser: no --sensors). Any at all is the test, not a rate:
        # an outsider below every session process got 229 of ~800 in 8 s once
        assert outside_counts.get("/wing/actuators", 0) > 0
    return summary, probe


Run = subprocess.CompletedProcess[str]


def operator_calls(backend: str, keystore: Path, domain_id: int, tmp_path: Path, env: Mapping[str, str]
                   ) -> tuple[Run, Run, int, str, str]:
    """A long secure session (controller off, 30 m/s) on ``backend``; ``wingtunnel stopper deploy --secure``
    from the operator enclave, then the same call without ``--secure``; then SIGINT. The session runs far
    longer than the calls and is ended once they are done (its summary is still printed), so the calls cannot
    race its end. Returns ``(operator call, outsider call, session return code, stdout, stderr)``."""
    import os
    import signal

    session_file = tmp_path / "session.yaml"
    session_file.write_text(f"dds:\n  domain_id: {domain_id}\n", encoding="utf-8")
    sess = subprocess.Popen(
        [sys.executable, "-m", "wingtunnel", "session", str(session_file), "--backend", backend, "--secure",
         str(keystore), "--duration-s", "600", "--controller", "off", "--airspeed-m-s", "30", "--json"],
        env=dict(env), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)

    def call(*extra: str, timeout_s: float) -> Run:
        return subprocess.run([sys.executable, "-m", "wingtunnel", "stopper", "deploy", "--domain-id",
                               str(domain_id), "--timeout-s", str(timeout_s), "--json", *extra],
                              env=dict(env), capture_output=True, text=True, timeout=180)

    try:
        ok = call("--secure", str(keystore), timeout_s=60)  # waits for the session's stopper to come up
        outsider = call(timeout_s=5)  # the session is up now: the stopper is there, for enrolled callers
        sess.send_signal(signal.SIGINT)
        out, err = sess.communicate(timeout=120)
    finally:
        if sess.poll() is None:
            os.killpg(sess.pid, signal.SIGKILL)
    return ok, outsider, sess.returncode, out, err
