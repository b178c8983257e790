"""SROS2-layout keystores: ``create_keystore(DIR)`` and ``create_enclave(DIR, /wingtunnel/<name>)``.

The tree is the one ``ros2 security create_keystore`` / ``create_enclave`` make (ROS 2 Jazzy), so a keystore
made here serves rclpy nodes (``ROS_SECURITY_KEYSTORE``, ``ROS_SECURITY_ENCLAVE_OVERRIDE``) and one made by
``ros2 security`` has the files our processes look for::

    DIR/public/ca.cert.pem              one CA (identity and permissions), self-signed
    DIR/public/{identity,permissions}_ca.cert.pem -> ca.cert.pem
    DIR/private/ca.key.pem              the CA key (keep it off the tunnel computers)
    DIR/private/{identity,permissions}_ca.key.pem -> ca.key.pem
    DIR/enclaves/governance.xml, governance.p7s
    DIR/enclaves/wingtunnel/<name>/cert.pem, key.pem       the enclave identity, CN=/wingtunnel/<name>
    DIR/enclaves/wingtunnel/<name>/permissions.xml, .p7s   its grant (:mod:`wingtunnel.security.policy`)
    DIR/enclaves/wingtunnel/<name>/{identity_ca.cert.pem, permissions_ca.cert.pem, governance.p7s} -> ...

``.p7s`` files are S/MIME signed by the permissions CA. Keys are written readable by the owner only.
"""

from __future__ import annotations

import os
from pathlib import Path

from wingtunnel.errors import ConfigError
from wingtunnel.security import pki
from wingtunnel.security.policy import ENCLAVES, enclave_grant, governance_xml, permissions_xml

__all__ = ["CA_COMMON_NAME", "all_enclaves", "create_enclave", "create_keystore", "create_session_keystore",
           "enclave_dir", "is_keystore"]

CA_COMMON_NAME = "wingtunnel keystore CA"
_PUBLIC, _PRIVATE, _ENCLAVES = "public", "private", "enclaves"
_LINKED_CA = ("identity_ca", "permissions_ca")


def is_keystore(path: Path | str) -> bool:
    """The files every enclave needs from the keystore are there."""
    p = Path(path)
    return all((p / f).is_file() for f in (
        f"{_PUBLIC}/identity_ca.cert.pem", f"{_PUBLIC}/permissions_ca.cert.pem",
        f"{_PRIVATE}/identity_ca.key.pem", f"{_PRIVATE}/permissions_ca.key.pem",
        f"{_ENCLAVES}/governance.p7s"))


def _symlink(target: str, link: Path) -> None:
    if link.is_symlink() or link.exists():
        link.unlink()
    os.symlink(target, link)


def create_keystore(path: Path | str, *, valid_days: float = 3650.0) -> Path:
    """Make the keystore at ``path`` (a new or empty directory); returns it. An existing keystore is left as
    it is (``ConfigError``: so that a second call never replaces the CA its enclaves were signed by)."""
    p = Path(path)
    if is_keystore(p):
        raise ConfigError(f"keystore {p}: already exists (enclaves: wingtunnel security create-enclave)")
    if p.exists() and (not p.is_dir() or any(p.iterdir())):
        raise ConfigError(f"keystore {p}: exists and is not an empty directory")
    for sub in (_PUBLIC, _PRIVATE, _ENCLAVES):
        (p / sub).mkdir(parents=True, exist_ok=True)
    os.chmod(p / _PRIVATE, 0o700)
    cert, key = pki.new_certificate(CA_COMMON_NAME, ca=True, valid_days=valid_days)
    pki.write_cert(cert, p / _PUBLIC / "ca.cert.pem")
    pki.write_key(key, p / _PRIVATE / "ca.key.pem")
    for name in _LINKED_CA:
        _symlink("ca.cert.pem", p / _PUBLIC / f"{name}.cert.pem")
        _symlink("ca.key.pem", p / _PRIVATE / f"{name}.key.pem")
    gov = governance_xml()
    (p / _ENCLAVES / "governance.xml").write_bytes(gov)
    (p / _ENCLAVES / "governance.p7s").write_bytes(pki.smime_sign(cert, key, gov))
    return p


def enclave_dir(keystore: Path | str, enclave: str) -> Path:
    """Where the files of ``enclave`` live in ``keystore``."""
    return Path(keystore) / _ENCLAVES / os.path.normpath(enclave.lstrip("/"))


def create_enclave(keystore: Path | str, enclave: str, *, valid_days: float = 3650.0) -> Path:
    """Make (or remake: new key, certificate and permissions) the files of ``enclave`` in ``keystore``;
    returns its directory. ``enclave`` is one of :data:`~wingtunnel.security.policy.ENCLAVES`."""
    ks = Path(keystore)
    if not is_keystore(ks):
        raise ConfigError(f"keystore {ks}: not a keystore (make one: wingtunnel security create-keystore)")
    grant = enclave_grant(enclave)  # a one-line error for an unknown enclave, before anything is written
    ca_cert = pki.load_cert(ks / _PUBLIC / "identity_ca.cert.pem")
    ca_key = pki.load_key(ks / _PRIVATE / "identity_ca.key.pem")
    perm_cert = pki.load_cert(ks / _PUBLIC / "permissions_ca.cert.pem")
    perm_key = pki.load_key(ks / _PRIVATE / "permissions_ca.key.pem")
    d = enclave_dir(ks, enclave)
    d.mkdir(parents=True, exist_ok=True)
    for name in _LINKED_CA:
        _symlink(os.path.relpath(ks / _PUBLIC / f"{name}.cert.pem", d), d / f"{name}.cert.pem")
    _symlink(os.path.relpath(ks / _ENCLAVES / "governance.p7s", d), d / "governance.p7s")
    cert, key = pki.new_certificate(enclave, ca=False, issuer=(ca_cert, ca_key), valid_days=valid_days)
    pki.write_cert(cert, d / "cert.pem")
    pki.write_key(key, d / "key.pem")
    start = cert.not_valid_before_utc.replace(tzinfo=None)
    end = cert.not_valid_after_utc.replace(tzinfo=None)
    perms = permissions_xml(grant, start, end)
    (d / "permissions.xml").write_bytes(perms)
    (d / "permissions.p7s").write_bytes(pki.smime_sign(perm_cert, perm_key, perms))
    return d


def all_enclaves() -> list[str]:
    """Every session enclave (``create-enclave DIR all``)."""
    return list(ENCLAVES)


def create_session_keystore(path: Path | str, *, valid_days: float = 3650.0) -> Path:
    """A new keystore at ``path`` with every session enclave (``create-keystore``, ``create-enclave all``)."""
    ks = create_keystore(path, valid_days=valid_days)
    for enclave in all_enclaves():
        create_enclave(ks, enclave, valid_days=valid_days)
    return ks
