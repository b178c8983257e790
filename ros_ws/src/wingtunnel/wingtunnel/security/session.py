"""A secure session's processes: which enclave each runs in, the ROS 2 security environment, the preflight.

``session --secure KEYSTORE`` (``security.keystore``) runs every process in its enclave ``/wingtunnel/<name>``
with ``ROS_SECURITY_ENABLE=true``, ``ROS_SECURITY_STRATEGY=Enforce``, ``ROS_SECURITY_KEYSTORE`` and
``ROS_SECURITY_ENCLAVE_OVERRIDE`` - the variables rcl reads. Before anything starts, every enclave the session
needs is checked (:func:`~wingtunnel.security.check.check_enclave`): a bad file is a one-line error naming it.
Only the rclpy backend can run secure here: the PyPI ``cyclonedds`` wheel of the dds backend ships no
DDS Security plugins (docs/security.md).
"""

from __future__ import annotations

from pathlib import Path

from wingtunnel.errors import ConfigError
from wingtunnel.security.policy import ENCLAVES

__all__ = ["ENCLAVE_OF", "enclave_env", "preflight"]

ENCLAVE_OF: dict[str, str] = {e.rsplit("/", 1)[1]: e for e in ENCLAVES if e != "/wingtunnel/operator"}
"""Session process (plant_sim, controller, stopper, recorder, live) -> its enclave (from the policy's)."""


def enclave_env(keystore: Path, process: str) -> dict[str, str]:
    """The environment variables that put ``process`` in its enclave of ``keystore``, enforced."""
    return {"ROS_SECURITY_ENABLE": "true", "ROS_SECURITY_STRATEGY": "Enforce",
            "ROS_SECURITY_KEYSTORE": str(keystore), "ROS_SECURITY_ENCLAVE_OVERRIDE": ENCLAVE_OF[process]}


def preflight(keystore: str, backends: dict[str, str], processes: list[str]) -> Path:
    """Check a secure session before it starts; returns the keystore's absolute path.

    ``backends``: ``{config key: backend}`` of the session and of its nodes; each must be rclpy.
    ``processes``: the session's processes (keys of :data:`ENCLAVE_OF`)."""
    from wingtunnel.security.check import check_enclave

    for key, backend in backends.items():
        if backend != "rclpy":
            raise ConfigError(
                f"session.{key}: {backend!r} cannot run a secure session (security.keystore): the dds "
                "backend's PyPI cyclonedds has no DDS Security plugins; use --backend rclpy with ROS 2 Jazzy")
    ks = Path(keystore).expanduser().resolve()
    if not ks.is_dir():
        raise ConfigError(f"session.security.keystore: {ks} is not a directory (make one: wingtunnel "
                          "security create-keystore)")
    for p in processes:
        check_enclave(ks, ENCLAVE_OF[p])
    return ks
