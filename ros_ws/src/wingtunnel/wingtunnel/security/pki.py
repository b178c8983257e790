"""Keys, certificates and S/MIME signatures for DDS Security (the ``cryptography`` library; no crypto here).

DDS Security 1.1 section 9.3.1 asks for ECDSA keys on prime256v1 (SECP256R1) and X.509 certificates; the
governance and permissions documents are S/MIME signed (detached, text) by the permissions CA, as SROS2 does.
"""

from __future__ import annotations

import datetime
import os
from pathlib import Path

from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.hazmat.primitives.serialization import pkcs7
from cryptography.x509.oid import NameOID

__all__ = ["load_cert", "load_key", "new_certificate", "smime_sign", "write_cert", "write_key"]

Key = ec.EllipticCurvePrivateKey


def new_certificate(common_name: str, *, ca: bool, issuer: tuple[x509.Certificate, Key] | None = None,
                    valid_days: float = 3650.0, not_before: datetime.datetime | None = None
                    ) -> tuple[x509.Certificate, Key]:
    """A new prime256v1 key and its certificate ``CN=common_name``: self-signed (``issuer`` None, a CA) or
    signed by ``issuer`` = (CA certificate, CA key). Valid from a day before ``not_before`` (default now) for
    ``valid_days``."""
    key = ec.generate_private_key(ec.SECP256R1())
    subject = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, common_name)])
    start = not_before or datetime.datetime.now(datetime.UTC)
    issuer_name, signing_key = (subject, key) if issuer is None else (issuer[0].subject, issuer[1])
    cert = (
        x509.CertificateBuilder()
        .subject_name(subject)
        .issuer_name(issuer_name)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(start - datetime.timedelta(days=1))
        .not_valid_after(start + datetime.timedelta(days=valid_days))
        .add_extension(x509.BasicConstraints(ca=ca, path_length=1 if ca else None), critical=ca)
        .sign(signing_key, hashes.SHA256())
    )
    return cert, key


def smime_sign(cert: x509.Certificate, key: Key, content: bytes) -> bytes:
    """``content`` S/MIME signed by ``cert``/``key`` (SHA-256, detached, text): a ``.p7s`` document."""
    return (
        pkcs7.PKCS7SignatureBuilder()
        .set_data(content)
        .add_signer(cert, key, hashes.SHA256())
        .sign(serialization.Encoding.SMIME, [pkcs7.PKCS7Options.Text, pkcs7.PKCS7Options.DetachedSignature])
    )


def write_key(key: Key, path: Path) -> None:
    """PEM (PKCS#8, unencrypted, as SROS2) written readable by the owner only."""
    data = key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                             serialization.NoEncryption())
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "wb") as f:
        f.write(data)


def write_cert(cert: x509.Certificate, path: Path) -> None:
    path.write_bytes(cert.public_bytes(serialization.Encoding.PEM))


def load_cert(path: Path) -> x509.Certificate:
    return x509.load_pem_x509_certificate(path.read_bytes())


def load_key(path: Path) -> Key:
    key = serialization.load_pem_private_key(path.read_bytes(), None)
    if not isinstance(key, ec.EllipticCurvePrivateKey):
        raise ValueError(f"{path}: not an EC private key")
    return key
