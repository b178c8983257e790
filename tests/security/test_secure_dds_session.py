"""A secure dds session (``session --backend dds --secure KEYSTORE``; issue 15, items 2 and 3 on loopback):
every node, the recorder and the live view are dds processes in their enclaves (DDS Security through the
cyclonedds 0.10.2 binding built against Debian's libddsc, ``./dev.sh setup --secure``).

Real processes. While the session runs, an outside recorder without an enclave (our dds backend on the PyPI
Cyclone, which has no security at all) records the domain and an outside publisher without an enclave sends
``/wing/command``. The session's bag holds every message its processes published (read back with rosbags);
the outside bag holds none of them; the plant rejected no command (the outsider's joint is unknown to it,
so each of its commands that arrived would be rejected). The same run without ``--secure`` is the control
arm: there the outsiders get through. Skipped where the secure binding is not set up."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from bag_counts import bag_counts

from wingtunnel.nodes.realtime import bridge_priority
from wingtunnel.security.keystore import create_session_keystore, enclave_dir
from wingtunnel.security.session import secure_binding

pytestmark = [pytest.mark.dds, pytest.mark.slow,
              pytest.mark.skipif(secure_binding() is None, reason="no secure dds binding (./dev.sh setup "
                                                                  "--secure)")]

INTRUDER = Path(__file__).with_name("dds_intruder.py")


@pytest.mark.parametrize("secure", [True, False], ids=["secure", "open-control"])
def test_secure_dds_session_records_everything_and_outsiders_get_nothing(tmp_path: Path, domain_id: int,
                                                                         secure: bool) -> None:
    ks = create_session_keystore(tmp_path / "keystore")
    session_file = tmp_path / "session.yaml"
    session_file.write_text(f"dds:\n  domain_id: {domain_id}\n", encoding="utf-8")
    bag, outside = tmp_path / "bag", tmp_path / "outside"
    env = {k: v for k, v in os.environ.items() if not k.startswith(("ROS_SECURITY", "CYCLONEDDS_URI"))}
    sess = subprocess.Popen(
        [sys.executable, "-m", "wingtunnel", "session", str(session_file), "--backend", "dds",
         *(["--secure", str(ks)] if secure else []), "--duration-s", "8", "--controller", "off",
         "--airspeed-m-s", "30", "--bag", str(bag), "--json"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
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
            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        intruder = subprocess.run([sys.executable, str(INTRUDER), str(domain_id), "4"],
                                  env=env, capture_output=True, text=True, timeout=60)
        sniffer.communicate(timeout=60)
        out, err = sess.communicate(timeout=120)
    finally:
        sess.kill()
    assert sess.returncode == 0, err[-2000:]
    summary = json.loads(out)
    probe = json.loads(intruder.stdout.strip().splitlines()[-1])
    assert probe["sent"] > 0  # (a secure session's real-time processes can starve it: 55 in 4 s seen in CI)
    plant = summary["nodes"]["plant_sim"]
    published = {row["topic"]: row["published"] for row in summary["topics"]}
    counts, _ = bag_counts(bag)
    assert published["/wing/laser/tip_le"] > 3000
    for topic, n in published.items():
        if n:
            got = counts.get(topic, 0)
            assert (got == n) if secure else (got >= n), (topic, got, n)
    outside_counts, outside_names = bag_counts(outside)
    if secure:
        assert summary["security"] == {"keystore": str(ks.resolve()), "strategy": "Enforce", "backend": "dds"}
        # the intruder's writer matched no session reader (only the other outsider, the sniffer), and the
        # plant took none of its commands
        assert probe["matched"] <= 1
        assert plant["commands_rejected"] == 0  # joint "a" would be rejected: none arrived
        assert plant["commands"] <= published["/wing/command"]  # the controller's (zeros: it is off)
        # the outsider recorded none of the session's data: only the intruder's own commands, if anything
        assert all(n == 0 for t, n in outside_counts.items() if t != "/wing/command"), outside_counts
        assert outside_names <= {"a"}
    else:
        assert "security" not in summary
        assert probe["matched"] >= 2 and plant["commands_rejected"] > 0  # the plant and the sniffer
        # the sniffer recorded the open session: any at all is the test, not a rate
        assert outside_counts.get("/wing/actuators", 0) > 0


PERMISSION_PROBE = r"""
import sys
from wingtunnel.transport.dds import DdsBackend
be = DdsBackend(domain_id=int(sys.argv[1]))   # CYCLONEDDS_URI: the recorder's enclave
node = be.create_node("recorder")
node.create_subscription("sensor_msgs/msg/Range", "/wing/laser/tip_le", lambda m: None)
print("subscribe ok", flush=True)
try:
    node.create_publisher("sensor_msgs/msg/JointState", "/wing/command")
except Exception as exc:
    print("refused:", type(exc).__name__, str(exc).splitlines()[0])
else:
    print("created")
be.shutdown()
"""


def test_an_enrolled_process_cannot_write_what_its_permissions_do_not_grant(tmp_path: Path,
                                                                            domain_id: int) -> None:
    """The recorder's enclave may subscribe to the lasers but not publish ``/wing/command``: Cyclone's access
    control refuses the writer (DDS_RETCODE_NOT_ALLOWED_BY_SECURITY) in a process set up exactly as a secure
    session sets up its recorder (``enclave_env``)."""
    from wingtunnel.security.session import enclave_env

    ks = create_session_keystore(tmp_path / "keystore")
    env = {**os.environ, **enclave_env(ks, "recorder", "dds", tmp_path, os.environ.get("PYTHONPATH", ""))}
    assert str(enclave_dir(ks, "/wingtunnel/recorder").resolve()) in Path(
        env["CYCLONEDDS_URI"].removeprefix("file://")).read_text()
    r = subprocess.run([sys.executable, "-c", PERMISSION_PROBE, str(domain_id)], env=env, capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "subscribe ok" in r.stdout
    assert "refused: DDSException [DDS_RETCODE_NOT_ALLOWED_BY_SECURITY]" in r.stdout, r.stdout


def test_only_the_operator_enclave_deploys_a_secure_sessions_stopper(tmp_path: Path, domain_id: int) -> None:
    """``wingtunnel stopper deploy --secure KEYSTORE`` reaches a secure session's stopper from the operator
    enclave and deploys it; the same call without ``--secure`` (no enclave) does not even find the service.
    The session runs far longer than the calls and is ended by SIGINT once they are done (its summary is
    still printed), so the calls cannot race its end."""
    import signal

    ks = create_session_keystore(tmp_path / "keystore")
    session_file = tmp_path / "session.yaml"
    session_file.write_text(f"dds:\n  domain_id: {domain_id}\n", encoding="utf-8")
    env = {k: v for k, v in os.environ.items() if not k.startswith(("ROS_SECURITY", "CYCLONEDDS_URI"))}
    sess = subprocess.Popen(
        [sys.executable, "-m", "wingtunnel", "session", str(session_file), "--backend", "dds", "--secure",
         str(ks), "--duration-s", "600", "--controller", "off", "--airspeed-m-s", "30", "--json"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)

    def call(*extra: str, timeout_s: float) -> subprocess.CompletedProcess[str]:
        return subprocess.run([sys.executable, "-m", "wingtunnel", "stopper", "deploy", "--domain-id",
                               str(domain_id), "--timeout-s", str(timeout_s), "--json", *extra],
                              env=env, capture_output=True, text=True, timeout=180)

    try:
        ok = call("--secure", str(ks), timeout_s=60)  # waits for the session's stopper to come up
        outsider = call(timeout_s=5)  # the session is up now: the stopper is there, for enrolled callers
        sess.send_signal(signal.SIGINT)
        out, err = sess.communicate(timeout=120)
    finally:
        if sess.poll() is None:
            os.killpg(sess.pid, signal.SIGKILL)
    assert ok.returncode == 0 and json.loads(ok.stdout)["success"], ok.stdout + ok.stderr
    assert outsider.returncode == 2, outsider.stdout + outsider.stderr
    assert "no /stopper/deploy service" in outsider.stderr and "Traceback" not in outsider.stderr
    assert sess.returncode == 130, err[-2000:]
    summary = json.loads(out)
    assert summary["security"]["backend"] == "dds"
    assert summary["stopper_cause"] == "manual"
    deploys = [e for e in summary["nodes"]["stopper"]["events"] if e["kind"] == "deploy"]
    assert [e["cause"] for e in deploys] == ["manual"]  # the operator's
