"""``check_enclave``: is an enclave of a keystore usable now? One line naming the file when not.

What a secure participant checks when it starts (DDS Security authentication and access control plugins),
checked before any process starts, so that a session refuses with the file to fix instead of a DDS error
mid-start: every file present; the CA and enclave certificates valid today; the enclave certificate signed
by the identity CA and matching its key; ``governance.p7s`` and ``permissions.p7s`` S/MIME signatures valid
for the permissions CA (``openssl smime -verify``: OpenSSL, as the DDS plugins use); the permissions grant
naming the certificate's subject.
"""

from __future__ import annotations

import datetime
import shutil
import subprocess
from pathlib import Path

from cryptography.exceptions import InvalidSignature
from cryptography.hazmat.primitives.asymmetric import ec

from wingtunnel.errors import ConfigError
from wingtunnel.security import pki
from wingtunnel.security.keystore import enclave_dir

__all__ = ["check_enclave"]

_FILES = ("identity_ca.cert.pem", "permissions_ca.cert.pem", "governance.p7s", "cert.pem", "key.pem",
          "permissions.p7s")


def _valid_now(path: Path, now: datetime.datetime) -> None:
    cert = pki.load_cert(path)
    if now < cert.not_valid_before_utc:
        raise ConfigError(
            f"{path}: certificate not valid before {cert.not_valid_before_utc:%Y-%m-%d %H:%M} UTC")
    if now > cert.not_valid_after_utc:
        raise ConfigError(f"{path}: certificate expired on {cert.not_valid_after_utc:%Y-%m-%d %H:%M} UTC")


def _smime_content(path: Path, ca: Path) -> bytes:
    openssl = shutil.which("openssl")
    if openssl is None:
        raise ConfigError(f"{path}: cannot verify its signature: the openssl command is not installed")
    r = subprocess.run([openssl, "smime", "-verify", "-text", "-in", str(path), "-CAfile", str(ca)],
                       capture_output=True, timeout=30)
    if r.returncode != 0:
        why = (r.stderr.decode(errors="replace").strip().splitlines() or ["verification failed"])[-1]
        raise ConfigError(f"{path}: S/MIME signature does not verify against {ca.name} ({why[:120]})")
    return r.stdout


def check_enclave(keystore: Path | str, enclave: str, now: datetime.datetime | None = None) -> Path:
    """Raise a one-line :class:`~wingtunnel.errors.ConfigError` naming the first file that would make a
    secure participant of ``enclave`` fail to start; return the enclave directory when all is well."""
    d = enclave_dir(keystore, enclave)
    now = now or datetime.datetime.now(datetime.UTC)
    for name in _FILES:
        if not (d / name).is_file():
            raise ConfigError(f"{d / name}: missing (make it: wingtunnel security create-enclave)")
    for name in ("identity_ca.cert.pem", "permissions_ca.cert.pem", "cert.pem"):
        _valid_now(d / name, now)
    cert = pki.load_cert(d / "cert.pem")
    ca = pki.load_cert(d / "identity_ca.cert.pem")
    ca_key = ca.public_key()
    try:
        if not isinstance(ca_key, ec.EllipticCurvePublicKey) or cert.signature_hash_algorithm is None:
            raise InvalidSignature
        ca_key.verify(cert.signature, cert.tbs_certificate_bytes, ec.ECDSA(cert.signature_hash_algorithm))
    except InvalidSignature:
        raise ConfigError(f"{d / 'cert.pem'}: not signed by {d / 'identity_ca.cert.pem'}") from None
    if pki.load_key(d / "key.pem").public_key() != cert.public_key():
        raise ConfigError(f"{d / 'key.pem'}: does not belong to {d / 'cert.pem'}")
    perm_ca = d / "permissions_ca.cert.pem"
    _smime_content(d / "governance.p7s", perm_ca)
    perms = _smime_content(d / "permissions.p7s", perm_ca).decode(errors="replace")
    subject = cert.subject.rfc4514_string()
    if f"<subject_name>{subject}</subject_name>" not in perms:
        raise ConfigError(f"{d / 'permissions.p7s'}: grants no permissions to {subject} (the certificate's "
                          "subject)")
    return d
