"""Two hosts: the plant in one network namespace, controller and stopper in another, joined by a veth pair
(``wingtunnel.transport.netns``), Cyclone DDS bound to that link (no multicast; unicast peers: the host's own
address and the other's). The closed loop holds, the stopper hears the controller on its host, and the
namespaces (and with them the veth pair) are removed afterwards (on failure too: transport/test_netns.py).

An outsider without an enclave on the controller's host publishes ``/wing/command`` (a joint the plant
rejects) during the run. Open, the plant receives and rejects those commands. Secure (issue 15: every node
in its enclave, DDS Security on the link, the secure dds binding), the plant receives none of them, while the
controller's commands still cross the link.

The processes start as a session starts them (``session_run``): the wall-clock node parameters, and each node
holding its first messages until every subscriber has matched, so the loop runs only after every node's
set-up. The outsider starts first and is up before the nodes start. Started all at once, their set-ups
(imports, the design) kept both CPUs busy for ~2 s while the plant's loop could already run (it started at
the controller's first command). A busy machine is where this VM's host deschedules a vCPU for ~100 ms
(docs/benchmarks.md, nineteenth session), as long as the stopper's controller watchdog: one fresh-clone run
in nine had deployed on ``controller_timeout``."""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import toy
from sessions import toy_session

from wingtunnel.config.session import node_parameters
from wingtunnel.nodes.session_run import (
    expected_subscribers,
    node_command,
    session_env,
    wall_clock_parameters,
)
from wingtunnel.security.keystore import create_session_keystore
from wingtunnel.security.session import enclave_env, secure_binding
from wingtunnel.transport.cyclone_config import dds_environment
from wingtunnel.transport.netns import netns_unavailable_reason, veth_pair

pytestmark = [pytest.mark.netns, pytest.mark.dds, pytest.mark.slow]

HERE = Path(__file__).resolve().parent
INTRUDER = HERE.parent / "security" / "dds_intruder.py"
_REASON = netns_unavailable_reason()


@pytest.mark.skipif(_REASON is not None, reason=str(_REASON))
@pytest.mark.parametrize("secure", [False, True], ids=["open", "secure"])
def test_closed_loop_across_two_namespaces(tmp_path: Path, secure: bool) -> None:
    if secure and secure_binding() is None:
        pytest.skip("no secure dds binding (./dev.sh setup --secure)")
    keystore = create_session_keystore(tmp_path / "keystore") if secure else None
    v = toy.flutter_speed(toy.make_model()) + 1.0
    cfg = toy_session(v, backend="dds", duration_s=4.0)
    params = node_parameters(cfg)
    wall_clock_parameters(cfg, params)
    params["plant_sim"]["wait_for_command_s"] = 60.0
    sensors = [s["name"] for s in cfg["sensors"]]
    for name in ("plant_sim", "controller", "stopper"):
        params[name]["wait_for_subscribers"] = expected_subscribers(
            params, sensors, stopper=True, recorder=False, bridge=False, publisher=name)
    domain = random.Random(time.time_ns()).randint(100, 230)
    procs: list[subprocess.Popen[bytes]] = []
    with veth_pair() as link:
        ns_a, ns_b = link.ns_a, link.ns_b
        base = session_env(domain)
        base["PYTHONPATH"] = os.pathsep.join([str(HERE), base.get("PYTHONPATH", "")])
        configs = {ns_a: link.cyclone_config("a"), ns_b: link.cyclone_config("b")}
        env_a = dds_environment(configs[ns_a], domain, tmp_path / "a.xml", base=base)
        env_b = dds_environment(configs[ns_b], domain, tmp_path / "b.xml", base=base)

        def node_env(name: str, ns: str, env: dict[str, str]) -> dict[str, str]:
            if keystore is None:
                return env
            return {**env, **enclave_env(keystore, name, "dds", tmp_path, env.get("PYTHONPATH", ""),
                                         config=configs[ns])}

        intruder = None
        try:
            intruder = subprocess.Popen(  # a laptop on the controller's network, no enclave; up first
                link.exec_argv("b", [sys.executable, str(INTRUDER), str(domain), "120"]), env=env_b,
                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            assert intruder.stdout is not None
            assert json.loads(intruder.stdout.readline()) == {"ready": True}, intruder.communicate()[1]
            for name, side, env in (
                ("stopper", "b", node_env("stopper", ns_b, env_b)),
                ("controller", "b", node_env("controller", ns_b, env_b)),
                ("plant_sim", "a", node_env("plant_sim", ns_a, env_a)),
            ):
                pf = tmp_path / f"{name}.json"
                pf.write_text(json.dumps(params[name]))
                out = tmp_path / f"{name}.out.json"
                cmd = link.exec_argv(side, node_command(name, "dds", pf, out, realtime_priority=20))  # type: ignore[arg-type]
                procs.append(
                    subprocess.Popen(
                        cmd, env=env, stdout=subprocess.DEVNULL, stderr=(tmp_path / f"{name}.log").open("wb")
                    )
                )
            assert procs[-1].wait(timeout=120) == 0, (tmp_path / "plant_sim.log").read_text()[-2000:]
            intruder.send_signal(signal.SIGINT)  # it sent all through the run; its summary is its last line
            probe = json.loads(intruder.communicate(timeout=60)[0].strip().splitlines()[-1])
        finally:
            if intruder is not None and intruder.poll() is None:
                intruder.kill()
            for p in procs:
                if p.poll() is None:
                    p.send_signal(signal.SIGINT)
            for p in procs:
                try:
                    p.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    p.kill()
    listed = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    assert ns_a not in listed and ns_b not in listed
    plant = json.loads((tmp_path / "plant_sim.out.json").read_text())
    assert plant["finished"] and plant["commands"] > 1000  # commands crossed the link
    assert probe["sent"] > 0
    if secure:  # the outsider matched no session reader and reached no plant
        assert probe["matched"] == 0 and plant["commands_rejected"] == 0, (probe, plant["commands_rejected"])
    else:
        assert probe["matched"] >= 1 and plant["commands_rejected"] > 0, (probe, plant["commands_rejected"])
    # above open-loop flutter, held by the remote LQG. The secure arm had not checked this: one run had the
    # plant at 608 Hz and the tip at 10.8 mm, when the processes started all at once. Started as a session
    # starts them, 6 of 6 secure runs held it at 4.78 mm (nineteenth session)
    assert plant["max_tip_displacement_m"] < 0.01, plant
    assert plant["stopper_command_s"] is None
    stopper = json.loads((tmp_path / "stopper.out.json").read_text())
    assert stopper["readings"] > 1000 and not stopper["deployed"]
    # the stopper, on the controller's host, heard it: its watchdog was armed (a stopper that never matched
    # the controller cannot see it stop)
    assert stopper["commands_received"] > 1000, stopper["commands_received"]

