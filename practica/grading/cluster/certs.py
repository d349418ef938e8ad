"""The course's certificates: a CA made for one course, and a certificate and key per role.

``practica cluster init DIR`` (:func:`init_course`) writes::

    DIR/README.txt                          which folder goes to which machine
    DIR/scheduler/ca.pem scheduler.pem scheduler-key.pem   -> the scheduler's machine
    DIR/worker/ca.pem    worker.pem    worker-key.pem      -> every worker machine
    DIR/client/ca.pem    client.pem    client-key.pem      -> stays with the grader (you)

Each role's folder holds all that role needs and nothing else, so the one copied to a worker
machine carries no other role's key. The CA's private key is never written: it signs the three
certificates in memory and is dropped, so nobody (not even whoever holds ``DIR``) can sign a
fourth one; a new machine gets a copy of ``worker/``, and a course that lost a key makes a new CA
with ``init`` and hands out the new folders.

Keys are ECDSA P-256 (fast TLS 1.3 handshakes), written mode 0600 in 0700 folders; every
certificate, the CA's too, expires after ``days`` (default :data:`DEFAULT_DAYS`, one course year).
:func:`role_files` checks all that again before a key is used: a key others can read, a
certificate that has expired or that the folder's CA did not sign is refused with the fix.
"""

from __future__ import annotations

import datetime as dt
import os
import secrets
import ssl
import stat
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROLES = ("scheduler", "worker", "client")
#: how long the CA and the certificates are valid: a course year
DEFAULT_DAYS = 365
#: the certificates are usable a little before ``init`` ran: clocks of the course's machines differ
CLOCK_SKEW = dt.timedelta(minutes=10)
#: a certificate that expires sooner than this is used, with a warning
RENEW_WARNING = dt.timedelta(days=14)
README = """\
A practica course cluster (practica cluster init, {created}; valid until {expires}).

  scheduler/  copy to the scheduler's machine:   practica cluster scheduler scheduler/ [--port 8786]
  worker/     copy to every worker machine:       practica cluster worker tls://SCHEDULER:8786 worker/
  client/     keep on the grader's machine:       practica grade ... --dask tls://SCHEDULER:8786 --cluster {dir}

Copy a folder with its modes (scp -rp, rsync -a): a *-key.pem others can read is refused.
Anyone who holds any of the three keys is a member of the cluster and can run code on its
workers: keep each folder only where it is needed, readable only by the user that runs it.
The CA's private key was not kept: no fourth certificate can be signed. To replace a lost or
leaked key, or after {expires}, run practica cluster init again and hand out the new folders.
"""


class ClusterError(ValueError):
    """The course cluster cannot be set up or used as asked; the message says how to fix it."""


@dataclass(frozen=True)
class RoleFiles:
    """One role's folder: the course CA, the role's certificate and its private key."""

    role: str
    folder: Path
    ca: Path
    cert: Path
    key: Path
    expires: dt.datetime


def _crypto() -> Any:
    try:
        from cryptography import x509
        from cryptography.hazmat.primitives import hashes, serialization
        from cryptography.hazmat.primitives.asymmetric import ec
    except ImportError:
        raise ClusterError("a course cluster needs the cluster extra: pip install 'practica[cluster]'") from None
    return x509, hashes, serialization, ec


def _name(common_name: str) -> Any:
    x509, *_ = _crypto()
    from cryptography.x509.oid import NameOID

    return x509.Name([x509.NameAttribute(NameOID.ORGANIZATION_NAME, "practica course cluster"),
                      x509.NameAttribute(NameOID.COMMON_NAME, common_name)])


def _write_private(path: Path, data: bytes) -> None:
    """Create ``path`` mode 0600 from the start (never a moment readable by others)."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "wb") as f:
        f.write(data)
    os.chmod(path, 0o600)  # whatever the umask did


def init_course(folder: str | Path, *, days: int = DEFAULT_DAYS, course: str | None = None,
                now: dt.datetime | None = None) -> dict[str, RoleFiles]:
    """Make a course CA and the scheduler's, the workers' and the client's certificates and keys
    in ``folder`` (new, or empty), valid from ``now`` (default: now) for ``days``. Returns each
    role's files."""
    x509, hashes, serialization, ec = _crypto()
    from cryptography.x509.oid import ExtendedKeyUsageOID

    if days < 1:
        raise ClusterError(f"--days {days}: a certificate must be valid for at least a day")
    root = Path(folder)
    if root.exists() and (not root.is_dir() or any(root.iterdir())):
        raise ClusterError(f"{root}: already exists and is not an empty folder; a course's keys are never "
                           "overwritten: remove it or give another folder")
    course = course or f"course-{secrets.token_hex(4)}"
    now = (now or dt.datetime.now(dt.timezone.utc)).replace(microsecond=0)
    start, end = now - CLOCK_SKEW, now + dt.timedelta(days=days)
    ca_key = ec.generate_private_key(ec.SECP256R1())
    ca_name = _name(f"practica CA {course}")
    ca_ski = x509.SubjectKeyIdentifier.from_public_key(ca_key.public_key())
    ca_cert = (x509.CertificateBuilder().subject_name(ca_name).issuer_name(ca_name)
               .public_key(ca_key.public_key()).serial_number(x509.random_serial_number())
               .not_valid_before(start).not_valid_after(end)
               .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
               .add_extension(x509.KeyUsage(digital_signature=False, content_commitment=False,
                                            key_encipherment=False, data_encipherment=False, key_agreement=False,
                                            key_cert_sign=True, crl_sign=True, encipher_only=False,
                                            decipher_only=False), critical=True)
               .add_extension(ca_ski, critical=False)
               .sign(ca_key, hashes.SHA256()))
    ca_pem = ca_cert.public_bytes(serialization.Encoding.PEM)
    root.mkdir(mode=0o700, parents=True, exist_ok=True)
    os.chmod(root, 0o700)
    out = {}
    for role in ROLES:
        key = ec.generate_private_key(ec.SECP256R1())
        cert = (x509.CertificateBuilder().subject_name(_name(f"practica {role} {course}")).issuer_name(ca_name)
                .public_key(key.public_key()).serial_number(x509.random_serial_number())
                .not_valid_before(start).not_valid_after(end)
                .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
                .add_extension(x509.KeyUsage(digital_signature=True, content_commitment=False,
                                             key_encipherment=False, data_encipherment=False, key_agreement=False,
                                             key_cert_sign=False, crl_sign=False, encipher_only=False,
                                             decipher_only=False), critical=True)
                # Dask's peers are servers and clients both (a worker listens and connects)
                .add_extension(x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH,
                                                      ExtendedKeyUsageOID.CLIENT_AUTH]), critical=False)
                .add_extension(x509.SubjectKeyIdentifier.from_public_key(key.public_key()), critical=False)
                .add_extension(x509.AuthorityKeyIdentifier.from_issuer_subject_key_identifier(ca_ski),
                               critical=False)
                .sign(ca_key, hashes.SHA256()))
        d = root / role
        d.mkdir(mode=0o700)
        os.chmod(d, 0o700)
        (d / "ca.pem").write_bytes(ca_pem)
        (d / f"{role}.pem").write_bytes(cert.public_bytes(serialization.Encoding.PEM))
        _write_private(d / f"{role}-key.pem", key.private_bytes(serialization.Encoding.PEM,
                                                                serialization.PrivateFormat.PKCS8,
                                                                serialization.NoEncryption()))
        out[role] = RoleFiles(role, d, d / "ca.pem", d / f"{role}.pem", d / f"{role}-key.pem", end)
    del ca_key  # never written: nothing can sign another certificate for this course
    (root / "README.txt").write_text(README.format(created=now.date().isoformat(), expires=end.date().isoformat(),
                                                   dir=root / "client"), encoding="utf-8")
    return out


def role_folder(folder: str | Path, role: str) -> Path:
    """``DIR/ROLE/`` of a course folder, or ``DIR`` itself when it is a copy of that role's folder."""
    if role not in ROLES:
        raise ValueError(f"unknown role {role!r}; one of {ROLES}")
    root = Path(folder)
    for d in (root / role, root):
        if (d / f"{role}.pem").is_file():
            return d
    if not root.is_dir():
        raise ClusterError(f"{root}: no such folder; make the course's certificates with `practica cluster init "
                           f"{root}`")
    raise ClusterError(f"{root}: no {role} certificate ({role}.pem) in it nor in {root / role}; give the folder "
                       f"`practica cluster init` made, or the copy of its {role}/ folder")


def _check_private(key: Path) -> None:
    if not key.is_file():
        raise ClusterError(f"{key}: missing (the {key.stem.removesuffix('-key')} key of the course cluster)")
    mode = stat.S_IMODE(key.stat().st_mode)
    if mode & 0o077:
        raise ClusterError(f"{key}: a private key that others on this machine can read (mode {mode:04o}); "
                           f"make it private: chmod 600 {key}")


def role_files(folder: str | Path, role: str, *, warn: Any = None) -> RoleFiles:
    """The checked files of ``role`` under ``folder`` (see :func:`role_folder`): the key is private
    (mode 0600 or stricter), the certificate is valid now and signed by the folder's CA. ``warn``
    (a callable) hears about a certificate that expires within :data:`RENEW_WARNING`."""
    x509, *_ = _crypto()
    d = role_folder(folder, role)
    ca, cert, key = d / "ca.pem", d / f"{role}.pem", d / f"{role}-key.pem"
    if not ca.is_file():
        raise ClusterError(f"{ca}: missing (the course CA's certificate, made by `practica cluster init`)")
    _check_private(key)
    try:
        ca_cert = x509.load_pem_x509_certificate(ca.read_bytes())
        own = x509.load_pem_x509_certificate(cert.read_bytes())
    except ValueError as exc:
        raise ClusterError(f"{d}: not a certificate made by `practica cluster init` ({exc})") from None
    try:
        own.verify_directly_issued_by(ca_cert)
    except Exception:  # noqa: BLE001 - ValueError, TypeError or InvalidSignature: all mean "another CA"
        raise ClusterError(f"{cert}: not signed by {ca}: the files come from two different `practica cluster "
                           "init`; copy the role's folder again, whole") from None
    now = dt.datetime.now(dt.timezone.utc)
    for c, path in ((ca_cert, ca), (own, cert)):
        if now > c.not_valid_after_utc:
            raise ClusterError(f"{path}: expired on {c.not_valid_after_utc:%Y-%m-%d}; make the course's new "
                               "certificates with `practica cluster init NEWDIR` and hand out its folders")
        if now < c.not_valid_before_utc:
            raise ClusterError(f"{path}: not valid before {c.not_valid_before_utc:%Y-%m-%d %H:%M} UTC; is this "
                               "machine's clock right?")
    expires = min(ca_cert.not_valid_after_utc, own.not_valid_after_utc)
    if warn is not None and expires - now < RENEW_WARNING:
        warn(f"{cert}: expires on {expires:%Y-%m-%d}; run `practica cluster init NEWDIR` for a new course CA")
    return RoleFiles(role, d, ca, cert, key, expires)


def course_security(folder: str | Path, *roles: str, warn: Any = None) -> Any:
    """Dask's :class:`distributed.security.Security` for ``roles`` (checked by :func:`role_files`):
    mutual TLS 1.3 only, encryption required (a ``tcp://`` address is refused by Dask itself)."""
    try:
        from distributed.security import Security
    except ImportError:
        raise ClusterError("a course cluster needs the cluster extra: pip install 'practica[cluster]'") from None
    files = [role_files(folder, r, warn=warn) for r in roles]
    kw: dict[str, Any] = {"tls_ca_file": str(files[0].ca), "require_encryption": True,
                          "tls_min_version": ssl.TLSVersion.TLSv1_3}
    for f in files:
        kw[f"tls_{f.role}_cert"] = str(f.cert)
        kw[f"tls_{f.role}_key"] = str(f.key)
    return Security(**kw)


__all__ = ["DEFAULT_DAYS", "ROLES", "ClusterError", "RoleFiles", "course_security", "init_course", "role_files",
           "role_folder"]
