"""``practica cluster init`` and the refusals that need no running cluster: the course folder's
layout, modes and expiry; a key others can read, an expired or mixed-up certificate refused with
the fix; ``practica grade --dask`` refusing an open cluster, a ``tls://`` address without
``--cluster`` and the flags that do not fit, before it writes anything.

The real scheduler and workers (TLS refusals, a batch over TLS, the course secret) are in
tests/test_cluster.py.
"""

from __future__ import annotations

import datetime as dt
import os
import shutil
import stat
from pathlib import Path

import pytest

pytest.importorskip("cryptography")
pytest.importorskip("distributed")

from cryptography import x509  # noqa: E402

from practica.cli import main as cli  # noqa: E402
from practica.grading.cluster import (  # noqa: E402
    ClusterError,
    course_security,
    dask_connection,
    init_course,
    role_files,
)
from practica.grading.cluster.policy import is_loopback, split_address  # noqa: E402

from .conftest import REPO_ROOT as ROOT


@pytest.fixture(scope="module")
def course(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("course") / "course"
    assert cli(["cluster", "init", str(d), "--days", "200"]) == 0
    return d


def _mode(p: Path) -> int:
    return stat.S_IMODE(p.stat().st_mode)


def test_init_writes_one_folder_per_role_with_private_keys_and_no_ca_key(course, capsys):
    assert sorted(p.name for p in course.iterdir()) == ["README.txt", "client", "scheduler", "worker"]
    assert _mode(course) == 0o700
    for role in ("scheduler", "worker", "client"):
        d = course / role
        # a role's folder is what that machine needs and nothing else: no other role's key, no CA key
        assert sorted(p.name for p in d.iterdir()) == sorted(["ca.pem", f"{role}.pem", f"{role}-key.pem"])
        assert _mode(d) == 0o700 and _mode(d / f"{role}-key.pem") == 0o600
        assert (d / "ca.pem").read_bytes() == (course / "worker" / "ca.pem").read_bytes()
        cert = x509.load_pem_x509_certificate((d / f"{role}.pem").read_bytes())
        ca = x509.load_pem_x509_certificate((d / "ca.pem").read_bytes())
        cert.verify_directly_issued_by(ca)
        for c in (cert, ca):
            days = (c.not_valid_after_utc - dt.datetime.now(dt.timezone.utc)).days
            assert 198 <= days <= 200  # --days 200
        assert ca.extensions.get_extension_for_class(x509.BasicConstraints).value.ca
        assert not cert.extensions.get_extension_for_class(x509.BasicConstraints).value.ca
        assert role in cert.subject.rfc4514_string()
    pems = [p.read_text() for p in course.rglob("*.pem")]
    assert sum("PRIVATE KEY" in t for t in pems) == 3  # the three role keys: the CA's was never written
    assert "worker/" in (course / "README.txt").read_text()


def test_init_never_overwrites_a_course(course, capsys):
    before = (course / "client" / "client-key.pem").read_bytes()
    assert cli(["cluster", "init", str(course)]) == 2
    assert "never overwritten" in capsys.readouterr().err
    assert (course / "client" / "client-key.pem").read_bytes() == before


def test_each_role_loads_from_the_course_folder_or_from_a_copy_of_its_own_folder(course, tmp_path):
    assert role_files(course, "worker").folder == course / "worker"
    copy = tmp_path / "worker"
    shutil.copytree(course / "worker", copy)  # copies modes, as scp -rp does
    files = role_files(copy, "worker")
    assert files.key == copy / "worker-key.pem"
    sec = course_security(copy, "worker")
    assert sec.require_encryption and sec.tls_worker_cert == str(copy / "worker.pem")
    with pytest.raises(ClusterError, match=r"no client certificate \(client.pem\)"):
        role_files(copy, "client")  # a worker machine's folder has no grader's key


@pytest.mark.parametrize("mode", [0o640, 0o604, 0o644])
def test_a_key_others_can_read_is_refused_with_the_fix(course, tmp_path, capsys, mode):
    copy = tmp_path / "c"
    shutil.copytree(course, copy)
    key = copy / "worker" / "worker-key.pem"
    os.chmod(key, mode)
    with pytest.raises(ClusterError) as err:
        role_files(copy, "worker")
    assert str(key) in str(err.value) and f"chmod 600 {key}" in str(err.value)
    # the commands stop on it before they listen or connect (nothing listens on port 1)
    assert cli(["cluster", "worker", "tls://127.0.0.1:1", str(copy)]) == 2
    assert f"chmod 600 {key}" in capsys.readouterr().err
    os.chmod(copy / "client" / "client-key.pem", mode)
    book = tmp_path / "g.csv"
    assert cli(["grade", str(ROOT / "assignments"), "--gradebook", str(book), "--dask", "tls://127.0.0.1:1",
                "--cluster", str(copy), "-q"]) == 2
    assert f"chmod 600 {copy / 'client' / 'client-key.pem'}" in capsys.readouterr().err
    assert not book.exists()


def test_a_certificate_from_another_course_or_expired_is_refused(course, tmp_path):
    other = tmp_path / "other"
    init_course(other)
    mixed = tmp_path / "mixed"
    shutil.copytree(course / "worker", mixed)
    shutil.copy(other / "worker" / "ca.pem", mixed / "ca.pem")
    with pytest.raises(ClusterError, match="not signed by .*two different `practica cluster init`"):
        role_files(mixed, "worker")
    old = tmp_path / "old"
    init_course(old, days=30, now=dt.datetime.now(dt.timezone.utc) - dt.timedelta(days=31))
    with pytest.raises(ClusterError, match=r"expired on .*practica cluster init"):
        role_files(old, "scheduler")
    soon = tmp_path / "soon"
    init_course(soon, days=3)
    heard: list[str] = []
    role_files(soon, "client", warn=heard.append)
    assert len(heard) == 1 and "expires on" in heard[0]


def test_loopback_and_addresses():
    assert is_loopback("127.0.0.1") and is_loopback("127.0.0.2") and is_loopback("::1")
    assert is_loopback("localhost")
    assert not is_loopback("192.0.2.7") and not is_loopback("0.0.0.0") and not is_loopback("")
    assert not is_loopback("no-such-host.invalid")
    assert split_address("tls://10.0.0.5:8786") == ("tls", "10.0.0.5", 8786)
    assert split_address("10.0.0.5:8786") == ("tcp", "10.0.0.5", 8786)
    assert split_address("tcp://[::1]:8786") == ("tcp", "::1", 8786)


def test_an_open_cluster_is_allowed_on_loopback_or_with_insecure_cluster_only(course):
    assert dask_connection("tcp://127.0.0.1:8786").insecure == ""
    assert dask_connection("tcp://192.0.2.7:8786", insecure=True).insecure == "tcp://192.0.2.7:8786"
    with pytest.raises(ClusterError, match="practica cluster init"):
        dask_connection("tcp://192.0.2.7:8786")
    with pytest.raises(ClusterError, match="practica cluster init"):
        dask_connection("192.0.2.7:8786")  # Dask's default protocol is tcp
    with pytest.raises(ClusterError, match="practica cluster init"):
        dask_connection("ws://192.0.2.7:8786")
    conn = dask_connection("tls://192.0.2.7:8786", course)
    assert conn.security.require_encryption and conn.security.tls_client_key.endswith("client-key.pem")


@pytest.mark.parametrize(("flags", "expected"), [
    (["--dask", "tcp://192.0.2.7:8786"], "practica cluster init"),
    (["--dask", "tls://192.0.2.7:8786"], "practica cluster init"),
    (["--dask", "tcp://192.0.2.7:8786", "--cluster", "COURSE"], "is for a tls:// course cluster"),
    (["--dask", "tls://192.0.2.7:8786", "--cluster", "COURSE", "--insecure-cluster"], "drop --insecure-cluster"),
    (["--cluster", "COURSE"], "--cluster goes with --dask"),
    (["--insecure-cluster"], "--insecure-cluster goes with --dask"),
])
def test_practica_grade_refuses_before_it_writes_anything(course, tmp_path, capsys, flags, expected):
    book = tmp_path / "grades.csv"
    flags = [str(course) if f == "COURSE" else f for f in flags]
    assert cli(["grade", str(ROOT / "assignments"), "--gradebook", str(book), "-q", *flags]) == 2
    err = capsys.readouterr().err
    assert expected in err and "Traceback" not in err
    assert not book.exists() and not (tmp_path / "grades_reports").exists()


def test_cluster_flags_need_a_gradebook(course, capsys):
    assert cli(["grade", str(ROOT / "assignments"), "--cluster", str(course), "-q"]) == 2
    assert "--gradebook" in capsys.readouterr().err
