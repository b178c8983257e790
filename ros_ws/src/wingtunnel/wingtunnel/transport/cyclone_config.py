"""Cyclone DDS configuration (``CYCLONEDDS_URI`` XML) for wingtunnel sessions.

The default is loopback only, so that a session works on a machine without a network and never sends
anything off the host: interface ``lo``, multicast off, participant index ``auto`` and the single unicast
peer 127.0.0.1. For the two-host (network namespace) test, the same builder binds Cyclone to a named
interface (e.g. a veth end) with the other host's address as peer.

ROS 2 tools (rmw_cyclonedds_cpp) read the same file through ``CYCLONEDDS_URI``; :func:`dds_environment`
gives the environment for a child process or a ROS tool (plus ``ROS_DOMAIN_ID`` and, for loopback,
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from xml.sax.saxutils import quoteattr

__all__ = ["SECURITY_FILES", "CycloneConfig", "dds_environment", "default_domain_id", "loopback_config",
           "security_xml", "write_config"]


@dataclass(frozen=True)
class CycloneConfig:
    """What goes into the Cyclone XML.

    Attributes
    ----------
    interfaces
        Network interface names to bind to (``("lo",)`` by default).
    peers
        Unicast discovery peers (``("127.0.0.1",)`` by default).
    allow_multicast
        Multicast discovery/data; off by default.
    max_auto_participant_index
        Highest participant index probed with ``ParticipantIndex auto`` and unicast peers; every process
        (our nodes and each ROS tool) takes one index, so leave room for tools.
    extra_xml
        Raw XML inserted inside ``<Domain>`` (tuning, tracing).
    security_dir
        An SROS2 enclave directory (``KEYSTORE/enclaves/wingtunnel/<name>``): adds DDS Security with its
        identity, permissions and governance (:func:`security_xml`); needs a Cyclone built with security.
    security_plugins
        Directory of the DDS Security plugin libraries (``libdds_security_auth.so`` ...) that belong to the
        process's Cyclone; ``None``: found by name on the library path. Named in full so that a
        ``LD_LIBRARY_PATH`` with another Cyclone's plugins first (a sourced ROS 2) cannot load those into
        this Cyclone (a crash: two Cyclones in one process).
    """

    interfaces: tuple[str, ...] = ("lo",)
    peers: tuple[str, ...] = ("127.0.0.1",)
    allow_multicast: bool = False
    max_auto_participant_index: int = 32
    extra_xml: str = ""
    environment: Mapping[str, str] = field(default_factory=dict)
    security_dir: str | None = None
    security_plugins: str | None = None

    @property
    def loopback_only(self) -> bool:
        return self.interfaces == ("lo",) and all(p.startswith("127.") for p in self.peers)

    def xml(self) -> str:
        """The configuration document (``Domain Id="any"``: the domain id comes from the participant)."""
        ifaces = "".join(f"<NetworkInterface name={quoteattr(i)}/>" for i in self.interfaces)
        peers = "".join(f"<Peer address={quoteattr(p)}/>" for p in self.peers)
        return (
            '<?xml version="1.0" encoding="UTF-8"?>\n'
            '<CycloneDDS xmlns="https://cdds.io/config">'
            '<Domain Id="any">'
            f"<General><Interfaces>{ifaces}</Interfaces>"
            f"<AllowMulticast>{'true' if self.allow_multicast else 'false'}</AllowMulticast></General>"
            "<Discovery><ParticipantIndex>auto</ParticipantIndex>"
            f"<MaxAutoParticipantIndex>{int(self.max_auto_participant_index)}</MaxAutoParticipantIndex>"
            f"<Peers>{peers}</Peers></Discovery>"
            f"{security_xml(self.security_dir, self.security_plugins) if self.security_dir else ''}"
            f"{self.extra_xml}"
            "</Domain></CycloneDDS>\n"
        )


SECURITY_FILES = ("identity_ca.cert.pem", "cert.pem", "key.pem", "permissions_ca.cert.pem", "governance.p7s",
                  "permissions.p7s")
"""What an enclave directory must hold for :func:`security_xml` (the files rmw_cyclonedds reads)."""


def security_xml(enclave_dir: str | Path, plugin_dir: str | Path | None = None) -> str:
    """Cyclone's ``<Security>`` section for one SROS2 enclave directory: the built-in authentication,
    access control and cryptography plugins with that enclave's files (as rmw_cyclonedds_cpp configures
    them from ``ROS_SECURITY_*``); the plugins from ``plugin_dir`` when given, else by name."""
    d = Path(enclave_dir).resolve()
    where = "" if plugin_dir is None else str(Path(plugin_dir).resolve()) + "/lib"

    def uri(name: str) -> str:
        return "file:" + str(d / name)

    def lib(kind: str, short: str) -> str:
        name = f"dds_security_{short}" if not where else f"{where}dds_security_{short}.so"
        return (f'<Library path={quoteattr(name)} initFunction="init_{kind}" '
                f'finalizeFunction="finalize_{kind}"/>')

    return (
        "<Security>"
        f"<Authentication>{lib('authentication', 'auth')}"
        f"<IdentityCA>{uri('identity_ca.cert.pem')}</IdentityCA>"
        f"<IdentityCertificate>{uri('cert.pem')}</IdentityCertificate>"
        f"<PrivateKey>{uri('key.pem')}</PrivateKey></Authentication>"
        f"<AccessControl>{lib('access_control', 'ac')}"
        f"<PermissionsCA>{uri('permissions_ca.cert.pem')}</PermissionsCA>"
        f"<Governance>{uri('governance.p7s')}</Governance>"
        f"<Permissions>{uri('permissions.p7s')}</Permissions></AccessControl>"
        f"<Cryptographic>{lib('crypto', 'crypto')}</Cryptographic>"
        "</Security>"
    )


def loopback_config() -> CycloneConfig:
    """The default: ``lo``, no multicast, peer 127.0.0.1."""
    return CycloneConfig()


def write_config(config: CycloneConfig, path: str | Path | None = None) -> Path:
    """Write ``config.xml()`` to ``path`` (a fresh temporary file when ``None``) and return the path."""
    if path is None:
        fd, name = tempfile.mkstemp(prefix="wingtunnel-cyclone-", suffix=".xml")
        os.close(fd)
        path = name
    p = Path(path)
    p.write_text(config.xml(), encoding="utf-8")
    return p


def default_domain_id() -> int:
    """``ROS_DOMAIN_ID`` from the environment, else 0."""
    raw = os.environ.get("ROS_DOMAIN_ID", "").strip()
    return int(raw) if raw.isdigit() else 0


def dds_environment(config: CycloneConfig, domain_id: int, path: str | Path | None = None,
                    base: Mapping[str, str] | None = None) -> dict[str, str]:
    """Environment for a child process (our node or a ROS tool) on this configuration.

    Writes the XML to ``path`` (temporary file when ``None``) and sets ``CYCLONEDDS_URI``,
    ``ROS_DOMAIN_ID``, ``RMW_IMPLEMENTATION=rmw_cyclonedds_cpp`` and, for a loopback configuration,
    ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``.
    """
    env = dict(os.environ if base is None else base)
    file = write_config(config, path)
    env["CYCLONEDDS_URI"] = "file://" + str(file.resolve())
    env["ROS_DOMAIN_ID"] = str(int(domain_id))
    env["RMW_IMPLEMENTATION"] = "rmw_cyclonedds_cpp"
    if config.loopback_only:
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    else:
        env.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)
    env.update(config.environment)
    return env


TOOLS_CONFIG_ENV = "WINGTUNNEL_TOOLS_CYCLONEDDS_XML"
"""Where :func:`tools_config` writes the loopback configuration for ROS 2 tools (default: ``~/.cache``)."""


def tools_config() -> Path | None:
    """The sessions' loopback configuration as a file for ROS 2 tools: ``CYCLONEDDS_URI=file://<it>``
    makes ``ros2 topic list`` (and any rclpy or dds process) discover a session's processes, which are all
    on it. Written (again) at ``$WINGTUNNEL_TOOLS_CYCLONEDDS_XML`` or
    ``~/.cache/wingtunnel/cyclonedds-loopback.xml``; ``None`` when that cannot be written."""
    path = Path(os.environ.get(TOOLS_CONFIG_ENV) or Path.home() / ".cache" / "wingtunnel"
                / "cyclonedds-loopback.xml")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        text = loopback_config().xml()
        if not path.is_file() or path.read_text(encoding="utf-8") != text:
            tmp = path.with_suffix(f".{os.getpid()}.tmp")
            tmp.write_text(text, encoding="utf-8")
            tmp.replace(path)  # whole, for a tool reading it meanwhile
    except OSError:
        return None
    return path.resolve()
