"""``check_enclave``: is an enclave of a keystore usable now? One line naming the file when not.

What a secure participant checks when it starts (DDS Security authentication and access control plugins),
checked before any process starts, so that a session refuses with the file to fix instead of a DDS error
mid-start: every file present; the CA and enclave certificates valid today; the enclave certificate signed
by the identity CA and matching its key; ``governance.p7s`` and ``permissions.p7s`` S/MIME signatures valid
for the permissions CA (``openssl smime -verify``: OpenSSL, as the DDS plugins use); the permissions grant
naming the certificate's subject; and, for a session's domain, that both documents grant it (SROS2's
``ros2 security`` grants only the ``ROS_DOMAIN_ID`` the keystore or enclave was made with).
"""

from __future__ import annotations

import datetime
import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

from cryptography.exceptions import InvalidSignature
from cryptography.hazmat.primitives.asymmetric import ec

from wingtunnel.errors import ConfigError
from wingtunnel.security import pki
from wingtunnel.security.keystore import enclave_dir

__all__ = ["DOMAIN_IDS", "check_enclave", "granted_domains", "verify_enclave"]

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


DOMAIN_IDS = range(0, 233)
"""The domain ids DDS (and ``ROS_DOMAIN_ID``) allow."""


def _domain_set(rule: ET.Element) -> set[int]:
    """The domain ids a ``<domains>`` list of ``<id>`` and ``<id_range>`` grants (DDS Security 9.4.1.2.2)."""
    out: set[int] = set()
    for domains in rule.findall("domains"):
        for item in domains:
            if item.tag == "id" and (item.text or "").strip().isdigit():
                out.add(int((item.text or "").strip()))
            elif item.tag == "id_range":
                lo = int((item.findtext("min") or "0").strip())
                hi = int((item.findtext("max") or str(DOMAIN_IDS[-1])).strip())
                out.update(range(lo, hi + 1))
    return out & set(DOMAIN_IDS)


def granted_domains(governance: bytes, permissions: bytes, subject: str) -> tuple[set[int], set[int] | None]:
    """Domain ids the governance's rules and the ``subject``'s permission grant (its allow rules) cover;
    ``None`` for the second when no grant names ``subject``."""
    gov = {i for rule in ET.fromstring(governance).iter("domain_rule") for i in _domain_set(rule)}
    perm: set[int] | None = None
    for grant in ET.fromstring(permissions).iter("grant"):
        if (grant.findtext("subject_name") or "").strip() == subject:
            perm = (perm or set()) | {i for rule in grant.findall("allow_rule") for i in _domain_set(rule)}
    return gov, perm


def _ids(ids: set[int]) -> str:
    """``0``, ``0-230``, ``3, 7``: a short text of a set of domain ids."""
    runs: list[list[int]] = []
    for i in sorted(ids):
        if runs and i == runs[-1][1] + 1:
            runs[-1][1] = i
        else:
            runs.append([i, i])
    return ", ".join(str(a) if a == b else f"{a}-{b}" for a, b in runs) or "none"


def check_enclave(keystore: Path | str, enclave: str, now: datetime.datetime | None = None,
                  domain_id: int | None = None, domain_option: str = "dds.domain_id") -> Path:
    """Raise a one-line :class:`~wingtunnel.errors.ConfigError` naming the first file that would make a
    secure participant of ``enclave`` fail to start (in ``domain_id``, when given; ``domain_option`` is what
    the error tells the user to set instead); return the enclave directory when all is well."""
    return verify_enclave(keystore, enclave, now, domain_id, domain_option)[0]


def verify_enclave(keystore: Path | str, enclave: str, now: datetime.datetime | None = None,
                   domain_id: int | None = None, domain_option: str = "dds.domain_id"
                   ) -> tuple[Path, set[int]]:
    """:func:`check_enclave`, and the domain ids both of the enclave's documents grant it."""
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
    gov = _xml_body(_smime_content(d / "governance.p7s", perm_ca))
    perms = _xml_body(_smime_content(d / "permissions.p7s", perm_ca))
    subject = cert.subject.rfc4514_string()
    try:
        gov_ids, perm_ids = granted_domains(gov, perms, subject)
    except (ET.ParseError, ValueError) as exc:
        raise ConfigError(f"{d}: governance.p7s or permissions.p7s is not a DDS Security document ({exc})"
                          ) from None
    if perm_ids is None:
        raise ConfigError(f"{d / 'permissions.p7s'}: grants no permissions to {subject} (the certificate's "
                          "subject)")
    for name, ids in (("governance.p7s", gov_ids), ("permissions.p7s", perm_ids)):
        if domain_id is not None and domain_id not in ids:
            raise ConfigError(
                f"{d / name}: grants domain ids {_ids(ids)}, not the session's {domain_id} (set "
                f"{domain_option} to one it grants, or make the keystore for it: ROS_DOMAIN_ID={domain_id} "
                "ros2 security ...)")
    return d, gov_ids & perm_ids


def _xml_body(smime_text: bytes) -> bytes:
    """The signed document from ``openssl smime -verify -text`` output (its MIME headers, if any, dropped)."""
    start = smime_text.find(b"<")
    return smime_text[start:] if start >= 0 else smime_text
