"""Two "hosts" on one machine: two Linux network namespaces joined by a veth pair (for multi-host tests).

Usage (a pytest fixture or any ``with`` block)::

    from wingtunnel.transport.netns import netns_unavailable_reason, veth_pair

    reason = netns_unavailable_reason()
    if reason: pytest.skip(reason)
    with veth_pair() as link:
        env_a = link.env("a", domain_id=57)        # CYCLONEDDS_URI bound to the veth end, peer = other end
        proc = subprocess.Popen(link.exec_argv("a", [sys.executable, "-m", "wingtunnel.transport.runner",
                                                     "plant_sim", ...]), env=env_a)
        ...

Addresses are 10.x.y.1/24 and 10.x.y.2/24 and exist only inside the two namespaces created here (nothing is
configured in the root namespace). Both namespaces (and with them the veth pair) are deleted when the block
exits, also on an exception; :func:`cleanup_stale` removes leftovers of killed runs (names ``wt<pid>a/b``).
"""

from __future__ import annotations

import os
import shutil
import subprocess
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Literal

from wingtunnel.transport.cyclone_config import CycloneConfig, dds_environment

__all__ = ["VethLink", "cleanup_stale", "netns_unavailable_reason", "veth_pair"]

Side = Literal["a", "b"]


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["ip", *args], check=check, capture_output=True, text=True, timeout=20)


def netns_unavailable_reason() -> str | None:
    """Why namespaces cannot be used here (``None`` when they can): not root, no ``ip``, no permission."""
    if shutil.which("ip") is None:
        return "iproute2 'ip' not found"
    if hasattr(os, "geteuid") and os.geteuid() != 0:
        return "network namespaces need root"
    probe = f"wtprobe{os.getpid()}"
    res = _ip("netns", "add", probe, check=False)
    if res.returncode != 0:
        return f"cannot create a network namespace: {res.stderr.strip()}"
    _ip("netns", "del", probe, check=False)
    return None


@dataclass(frozen=True)
class VethLink:
    """Namespaces ``ns_a``/``ns_b``, veth ends ``if_a``/``if_b``, addresses ``addr_a``/``addr_b``."""

    ns_a: str
    ns_b: str
    if_a: str
    if_b: str
    addr_a: str
    addr_b: str

    def ns(self, side: Side) -> str:
        return self.ns_a if side == "a" else self.ns_b

    def exec_argv(self, side: Side, argv: Sequence[str]) -> list[str]:
        """``argv`` run inside the namespace of ``side`` (``ip netns exec``)."""
        return ["ip", "netns", "exec", self.ns(side), *argv]

    def cyclone_config(self, side: Side) -> CycloneConfig:
        """Cyclone bound to this side's veth end, multicast off; peers: this end, then the other end.

        With multicast off, a participant finds another only through a peer address: processes on the
        same host find each other through that host's own address. Without it, two secure processes in one
        namespace (controller and stopper) never matched, while each matched the other host (seen: the
        stopper heard no command in a whole run)."""
        if side == "a":
            return CycloneConfig(interfaces=(self.if_a,), peers=(self.addr_a, self.addr_b))
        return CycloneConfig(interfaces=(self.if_b,), peers=(self.addr_b, self.addr_a))

    def runner_args(self, side: Side) -> list[str]:
        """``--interface``/``--peer`` options of :mod:`wingtunnel.transport.runner` for ``side``."""
        cfg = self.cyclone_config(side)
        return ["--interface", cfg.interfaces[0], *(a for p in cfg.peers for a in ("--peer", p))]

    def env(self, side: Side, domain_id: int, base: Mapping[str, str] | None = None) -> dict[str, str]:
        """Environment for a process on ``side`` (``CYCLONEDDS_URI`` file, ``ROS_DOMAIN_ID``)."""
        return dds_environment(self.cyclone_config(side), domain_id, base=base)


def cleanup_stale() -> None:
    """Delete namespaces left by killed runs of this module (``wt<pid>a``/``b`` whose pid is gone)."""
    res = _ip("netns", "list", check=False)
    for line in res.stdout.splitlines():
        name = line.split()[0] if line.split() else ""
        if name.startswith("wt") and name[-1:] in ("a", "b") and name[2:-1].isdigit():
            pid = int(name[2:-1])
            if not os.path.exists(f"/proc/{pid}"):
                _ip("netns", "del", name, check=False)


@contextmanager
def veth_pair(subnet: str | None = None) -> Iterator[VethLink]:
    """Create the two namespaces and the veth pair; delete them afterwards, also on failure.

    Parameters
    ----------
    subnet
        First three octets (``"10.213.7"``); default derived from the pid, always inside 10.0.0.0/8.
    """
    pid = os.getpid()
    tag = f"wt{pid}"
    if subnet is None:
        subnet = f"10.{200 + pid % 50}.{(pid // 50) % 250 + 1}"
    link = VethLink(ns_a=tag + "a", ns_b=tag + "b", if_a=f"v{pid}a"[-15:], if_b=f"v{pid}b"[-15:],
                    addr_a=f"{subnet}.1", addr_b=f"{subnet}.2")
    cleanup_stale()
    created: list[str] = []
    try:
        for ns in (link.ns_a, link.ns_b):
            _ip("netns", "add", ns)
            created.append(ns)
        # create the pair directly inside namespace a, then move one end to b (never in the root namespace)
        _ip("-n", link.ns_a, "link", "add", link.if_a, "type", "veth", "peer", "name", link.if_b)
        _ip("-n", link.ns_a, "link", "set", link.if_b, "netns", link.ns_b)
        for ns, iface, addr in ((link.ns_a, link.if_a, link.addr_a), (link.ns_b, link.if_b, link.addr_b)):
            _ip("-n", ns, "addr", "add", f"{addr}/24", "dev", iface)
            _ip("-n", ns, "link", "set", iface, "up")
            _ip("-n", ns, "link", "set", "lo", "up")
        yield link
    finally:
        for ns in reversed(created):
            _ip("netns", "del", ns, check=False)
