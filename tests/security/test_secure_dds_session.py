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
from pathlib import Path

import pytest
from secure_outsiders import operator_calls, run_with_outsiders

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
    env = {k: v for k, v in os.environ.items() if not k.startswith(("ROS_SECURITY", "CYCLONEDDS_URI"))}
    summary, intruder = run_with_outsiders("dds", ks, secure, domain_id, tmp_path, env,
                                           [sys.executable, str(INTRUDER), str(domain_id), "4"])
    probe = json.loads(intruder.stdout.strip().splitlines()[-1])
    assert probe["sent"] > 0  # (a secure session's real-time processes can starve it: 55 in 4 s seen in CI)
    if secure:
        assert summary["security"] == {"keystore": str(ks.resolve()), "strategy": "Enforce", "backend": "dds"}
        # the intruder's writer matched no session reader (only the other outsider, the sniffer)
        assert probe["matched"] <= 1
    else:
        assert probe["matched"] >= 2  # the plant and the sniffer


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


def _stopper_account(out: str, err: str) -> str:
    """The session's stopper events and warnings, for a failure message."""
    try:
        summary = json.loads(out)
        stopper = summary["nodes"]["stopper"]
        text = f"\nstopper events: {stopper.get('events')}\ncause: {summary.get('stopper_cause')}"
    except (ValueError, KeyError, TypeError):
        text = f"\nsession stdout: {out[-1500:]}"
    return text + f"\nsession stderr: {err[-1500:]}"


def test_only_the_operator_enclave_deploys_a_secure_sessions_stopper(tmp_path: Path, domain_id: int) -> None:
    """``wingtunnel stopper deploy --secure KEYSTORE`` reaches a secure session's stopper from the operator
    enclave and deploys it; the same call without ``--secure`` (no enclave) does not even find the service
    (:func:`secure_outsiders.operator_calls`: the calls cannot race the session's end)."""
    ks = create_session_keystore(tmp_path / "keystore")
    env = {k: v for k, v in os.environ.items() if not k.startswith(("ROS_SECURITY", "CYCLONEDDS_URI"))}
    ok, outsider, rc, out, err = operator_calls("dds", ks, domain_id, tmp_path, env)
    # on a refusal, what the session's stopper had done before the call (seen once in 9 fresh-clone runs:
    # "state triggered", a trigger of its own before the operator's deploy)
    assert ok.returncode == 0 and json.loads(ok.stdout)["success"], (
        ok.stdout + ok.stderr + _stopper_account(out, err))
    assert outsider.returncode == 2, outsider.stdout + outsider.stderr
    assert "no /stopper/deploy service" in outsider.stderr and "Traceback" not in outsider.stderr
    assert rc == 130, err[-2000:]
    summary = json.loads(out)
    assert summary["security"]["backend"] == "dds"
    assert summary["stopper_cause"] == "manual"
    deploys = [e for e in summary["nodes"]["stopper"]["events"] if e["kind"] == "deploy"]
    assert [e["cause"] for e in deploys] == ["manual"]  # the operator's
