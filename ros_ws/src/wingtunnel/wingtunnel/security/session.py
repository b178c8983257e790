"""A secure session's processes: which enclave each runs in, the ROS 2 security environment, the preflight.

``session --secure KEYSTORE`` (``security.keystore``) runs every process in its enclave ``/wingtunnel/<name>``
with ``ROS_SECURITY_ENABLE=true``, ``ROS_SECURITY_STRATEGY=Enforce``, ``ROS_SECURITY_KEYSTORE`` and
``ROS_SECURITY_ENCLAVE_OVERRIDE`` - the variables rcl reads. Before anything starts, every enclave the session
needs is checked (:func:`~wingtunnel.security.check.check_enclave`): a bad file is a one-line error naming it.
On rclpy that is all. A dds process also needs a Cyclone with the DDS Security plugins, which the PyPI
``cyclonedds`` wheel does not ship: ``./dev.sh setup --secure`` builds the ``cyclonedds`` 0.10.2 binding
against Debian's ``libddsc`` (which has them) into ``.venv/secure-site``. A secure dds process runs with that
directory first on ``PYTHONPATH`` and ``CYCLONEDDS_URI`` pointing at its own configuration: the session's
loopback settings plus a ``<Security>`` section with its enclave's files (docs/security.md).
"""

from __future__ import annotations

import dataclasses
import os
import sys
from pathlib import Path

from wingtunnel.errors import ConfigError
from wingtunnel.security.policy import ENCLAVES
from wingtunnel.transport.cyclone_config import CycloneConfig, write_config

__all__ = ["ENCLAVE_OF", "SECURE_SITE_ENV", "enclave_env", "preflight", "secure_binding", "session_domain"]

SECURE_SITE_ENV = "WINGTUNNEL_SECURE_SITE"
"""Where the security-capable binding is (default ``<venv>/secure-site``: ``./dev.sh setup --secure``)."""

ENCLAVE_OF: dict[str, str] = {e.rsplit("/", 1)[1]: e for e in ENCLAVES}
"""Process (plant_sim, controller, stopper, recorder, live; operator: ``wingtunnel stopper``) -> its enclave
(from the policy's)."""


def secure_binding() -> Path | None:
    """The directory with the security-capable ``cyclonedds`` binding, or ``None`` when it is not set up."""
    site = Path(os.environ.get(SECURE_SITE_ENV) or Path(sys.prefix) / "secure-site")
    return site if any((site / "cyclonedds").glob("_clayer*.so")) else None


SECURE_PLUGINS_ENV = "WINGTUNNEL_DDS_SECURITY_PLUGINS"
"""Directory of the secure binding's DDS Security plugins (default: Debian's ``libddsc0debian``)."""


def secure_plugins() -> Path | None:
    """The directory of the DDS Security plugins of the secure binding's Cyclone (Debian's libddsc), or
    ``None`` when not found (then Cyclone looks them up by name)."""
    if os.environ.get(SECURE_PLUGINS_ENV):
        return Path(os.environ[SECURE_PLUGINS_ENV])
    for root in ("/usr/lib", "/lib"):
        for hit in sorted(Path(root).glob("*/libddsc0debian/libdds_security_auth.so")):
            return hit.parent
    return None


def enclave_env(keystore: Path, process: str, backend: str = "rclpy", workdir: Path | None = None,
                pythonpath: str = "", config: CycloneConfig | None = None) -> dict[str, str]:
    """The environment variables that put ``process`` in its enclave of ``keystore``, enforced.

    For a ``dds`` process also ``CYCLONEDDS_URI`` (its configuration, written to ``workdir``: ``config``,
    default the loopback one, with the enclave's ``<Security>``) and ``PYTHONPATH`` (the secure binding
    first, then ``pythonpath``)."""
    env = {"ROS_SECURITY_ENABLE": "true", "ROS_SECURITY_STRATEGY": "Enforce",
           "ROS_SECURITY_KEYSTORE": str(keystore), "ROS_SECURITY_ENCLAVE_OVERRIDE": ENCLAVE_OF[process]}
    if backend == "dds":
        from wingtunnel.security.keystore import enclave_dir

        site = secure_binding()
        if site is None:
            raise ConfigError("security: no secure binding for the dds backend (./dev.sh setup --secure)")
        plugins = secure_plugins()
        conf = dataclasses.replace(config or CycloneConfig(),
                                   security_dir=str(enclave_dir(keystore, ENCLAVE_OF[process])),
                                   security_plugins=None if plugins is None else str(plugins))
        path = write_config(conf, None if workdir is None else workdir / f"{process}.cyclonedds.xml")
        env["CYCLONEDDS_URI"] = "file://" + str(path.resolve())
        env["PYTHONPATH"] = os.pathsep.join(p for p in (str(site), pythonpath) if p)
    return env


def preflight(keystore: str, backends: dict[str, str], processes: list[str], configured: int | None = None,
              default: int = 0) -> tuple[Path, int]:
    """Check a secure session before it starts; returns the keystore's absolute path and the session's
    domain (:func:`session_domain` of ``configured`` and ``default``).

    ``backends``: ``{config key: backend}`` of the session and of its nodes; each must be rclpy, or dds with
    its secure binding. ``processes``: the session's processes (keys of :data:`ENCLAVE_OF`); each enclave is
    verified once."""
    for key, backend in backends.items():
        if backend == "dds" and secure_binding() is None:
            raise ConfigError(
                f"session.{key}: dds cannot run a secure session (security.keystore) until its secure "
                "binding is set up (PyPI's cyclonedds has no DDS Security plugins): ./dev.sh setup --secure, "
                "or --backend rclpy with ROS 2 Jazzy")
        if backend not in ("dds", "rclpy"):
            raise ConfigError(f"session.{key}: {backend!r} cannot run a secure session (security.keystore)")
    ks = Path(keystore).expanduser().resolve()
    if not ks.is_dir():
        raise ConfigError(f"session.security.keystore: {ks} is not a directory (make one: wingtunnel "
                          "security create-keystore)")
    return ks, session_domain(ks, processes, configured, default)


def session_domain(keystore: Path, processes: list[str], configured: int | None, default: int) -> int:
    """The domain a secure session runs in: ``configured`` (``dds.domain_id``) when set, which every
    process's enclave must grant (else a one-line error naming the file); else ``default`` (the session's
    free domain) when they all grant it; else the lowest id they all grant. A keystore made by
    ``ros2 security`` grants only the ``ROS_DOMAIN_ID`` it was made with (0 unless set)."""
    from wingtunnel.security.check import verify_enclave

    # verify_enclave is check_enclave's whole check (files, dates, signatures, key, documents), once each
    if configured is not None:
        for p in processes:
            verify_enclave(keystore, ENCLAVE_OF[p], domain_id=configured)
        return configured
    shared: set[int] | None = None
    for p in processes:
        ids = verify_enclave(keystore, ENCLAVE_OF[p])[1]
        shared = ids if shared is None else shared & ids
    if not shared:
        raise ConfigError(f"session.security.keystore: {keystore}: the enclaves of {', '.join(processes)} "
                          "grant no domain id in common (wingtunnel security check; ros2 security grants "
                          "the ROS_DOMAIN_ID each was made with)")
    return default if default in shared else min(shared)
