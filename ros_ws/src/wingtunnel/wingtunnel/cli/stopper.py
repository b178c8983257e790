"""``wingtunnel stopper deploy|reset``: call the stopper node's services of a running dds session.

The same as ``ros2 service call /stopper/deploy std_srvs/srv/Trigger`` for users without ROS 2: a short-lived
dds node (loopback Cyclone, as the session's) in the session's domain (``wingtunnel session`` prints it;
``dds.domain_id`` in a session file fixes it) calls ``/stopper/deploy`` (manual deploy) or ``/stopper/reset``
(reset of a latched deploy, refused while a trigger condition holds) and prints the reply.

Against a secure session (``session --secure KEYSTORE``), ``--secure KEYSTORE`` makes the call from the
keystore's ``/wingtunnel/operator`` enclave, the only one whose permissions may call the stopper's services
(the call then runs in a child process with the secure dds binding, as a secure session's processes do).
Without it a secure session's stopper is not even discovered (exit 2).

Exit status: 0 when the stopper accepted, 1 when it refused (the reply says why), 2 when no stopper answered.
"""

from __future__ import annotations

import argparse
import json
import time

HELP = "call the stopper of a running dds session: manual deploy, or reset a latched deploy"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("action", choices=["deploy", "reset"], help="/stopper/deploy or /stopper/reset")
    p.add_argument(
        "--domain-id", type=int, default=None, help="the session's ROS_DOMAIN_ID (default: environment)"
    )
    p.add_argument("--timeout-s", type=float, default=5.0, help="wait this long for the stopper (default 5)")
    p.add_argument("--json", action="store_true", help="print the reply as one JSON object")
    p.add_argument("--secure", metavar="KEYSTORE", default=None,
                   help="a secure session's stopper: call it from KEYSTORE's /wingtunnel/operator enclave")


def _run_in_operator_enclave(args: argparse.Namespace) -> int:
    """This same command, without ``--secure``, in a child process in the operator enclave (DDS Security
    needs the secure binding first on the path before ``cyclonedds`` is imported: not this process's)."""
    import os
    import subprocess
    import sys
    import tempfile
    from pathlib import Path

    from wingtunnel.errors import ConfigError
    from wingtunnel.security.check import check_enclave
    from wingtunnel.security.session import enclave_env

    ks = Path(args.secure).expanduser().resolve()
    if not ks.is_dir():
        raise ConfigError(f"--secure: {ks} is not a directory (the session's keystore)")
    check_enclave(ks, "/wingtunnel/operator", domain_id=args.domain_id, domain_option="--domain-id")
    with tempfile.TemporaryDirectory(prefix="wingtunnel-operator-") as tmp:
        path = os.environ.get("PYTHONPATH", "")
        env = {**os.environ, **enclave_env(ks, "operator", "dds", Path(tmp), path)}
        cmd = [sys.executable, "-m", "wingtunnel", "stopper", args.action, "--timeout-s", str(args.timeout_s),
               *(["--domain-id", str(args.domain_id)] if args.domain_id is not None else []),
               *(["--json"] if args.json else [])]
        return subprocess.run(cmd, env=env).returncode


def run(args: argparse.Namespace) -> int:
    from wingtunnel.errors import ConfigError
    from wingtunnel.msgs.typestore import msg_class
    from wingtunnel.transport.dds import DdsBackend

    if not args.timeout_s > 0:
        raise ConfigError(f"--timeout-s: expected a number > 0, got {args.timeout_s}")
    if args.domain_id is not None and not 0 <= args.domain_id <= 232:
        raise ConfigError(f"--domain-id: expected an integer >= 0 and <= 232, got {args.domain_id}")
    if args.secure:
        return _run_in_operator_enclave(args)
    be = DdsBackend(domain_id=args.domain_id)
    try:
        node = be.create_node("wingtunnel_operator")
        cli = node.create_client("std_srvs/srv/Trigger", f"/stopper/{args.action}")
        end = time.monotonic() + args.timeout_s
        while not cli.service_is_ready() and time.monotonic() < end:
            be.spin_for(0.02)
        if not cli.service_is_ready():
            raise ConfigError(
                f"stopper: no /stopper/{args.action} service in domain {be.domain_id} within "
                f"{args.timeout_s:g} s (is a session running? its domain id is printed at start; a secure "
                "session's stopper answers only --secure KEYSTORE)"
            )
        replies: list[object] = []
        cli.call_async(msg_class("std_srvs/srv/Trigger_Request")(structure_needs_at_least_one_member=0),
                       replies.append)
        while not replies and time.monotonic() < end + args.timeout_s:
            be.spin_for(0.02)
        if not replies:
            raise ConfigError(f"stopper: /stopper/{args.action} did not answer within {args.timeout_s:g} s")
        reply = replies[0]
        ok, message = bool(reply.success), str(reply.message)  # type: ignore[attr-defined]
    finally:
        be.shutdown()
    if args.json:
        print(json.dumps({"action": args.action, "success": ok, "message": message}))
    else:
        print(f"stopper {args.action}: {'accepted' if ok else 'refused'}: {message}")
    return 0 if ok else 1
