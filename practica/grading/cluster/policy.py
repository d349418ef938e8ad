"""Which Dask clusters ``practica grade --dask`` talks to: a course cluster, or nothing open.

A plain ``tcp://`` Dask scheduler has no authentication and no encryption: whoever reaches its
port runs code on every worker (and so can change any grade) and reads the hidden scenarios
and the course key that travel inside each task. So :func:`dask_connection` allows:

- ``tls://HOST:PORT`` with ``--cluster DIR``: the course's mutual-TLS cluster (the grader's
  certificate from ``DIR/client/``);
- ``tcp://`` to a loopback address (a cluster on this machine, e.g. Dask's ``LocalCluster``);
- ``tcp://`` elsewhere only with ``--insecure-cluster``, and then every row and report it grades
  says so (:attr:`DaskConnection.insecure`).

Everything else is refused before anything is sent or written, with the fix:
``practica cluster init``.
"""

from __future__ import annotations

import ipaddress
import socket
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .certs import ClusterError, course_security

HOW_TO = ("make a course cluster with mutual TLS: `practica cluster init DIR`, then `practica cluster scheduler "
          "DIR` on one machine and `practica cluster worker tls://HOST:8786 DIR` on the others, and grade with "
          "--dask tls://HOST:8786 --cluster DIR")


@dataclass(frozen=True)
class DaskConnection:
    """How to reach the scheduler: its address, Dask's ``Security`` (None: plain tcp) and, for a
    cluster used with ``--insecure-cluster``, the marker every row and report gets."""

    address: str
    security: Any = None
    insecure: str = ""


def split_address(address: str) -> tuple[str, str, int | None]:
    """``(scheme, host, port)`` of a Dask address (``HOST:PORT`` alone is Dask's ``tcp``)."""
    scheme, sep, rest = address.partition("://")
    if not sep:
        scheme, rest = "tcp", address
    rest = rest.split("/", 1)[0]
    if rest.startswith("["):  # [::1]:8786
        host, _, tail = rest[1:].partition("]")
        port_text = tail.removeprefix(":")
    else:
        host, _, port_text = rest.rpartition(":") if rest.count(":") == 1 else (rest, "", "")
    try:
        port = int(port_text) if port_text else None
    except ValueError:
        raise ClusterError(f"--dask {address}: {port_text!r} is not a port number") from None
    return scheme.lower(), host, port


def is_loopback(host: str) -> bool:
    """True when every address ``host`` names is a loopback one (127.0.0.0/8, ::1): only this
    machine can reach it. A name that does not resolve is not loopback."""
    if not host:
        return False
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        pass
    try:
        infos = socket.getaddrinfo(host, None)
    except (socket.gaierror, UnicodeError):
        return False
    return bool(infos) and all(ipaddress.ip_address(i[4][0].split("%", 1)[0]).is_loopback for i in infos)


def dask_connection(address: str, cluster: str | Path | None = None, *, insecure: bool = False,
                    warn: Any = None) -> DaskConnection:
    """Check ``--dask ADDRESS [--cluster DIR] [--insecure-cluster]`` (see the module's docstring);
    raise :class:`ClusterError` for a cluster practica will not send a class to."""
    scheme, host, _ = split_address(address)
    if scheme == "tls":
        if insecure:
            raise ClusterError(f"--insecure-cluster with --dask {address}: a tls:// course cluster is not an "
                               "insecure one; drop --insecure-cluster")
        if cluster is None:
            raise ClusterError(f"--dask {address}: a tls:// cluster needs the course's certificates: give "
                               "--cluster DIR (the folder `practica cluster init DIR` made, or its client/ "
                               f"folder); to make one, {HOW_TO}")
        return DaskConnection(address, course_security(cluster, "client", warn=warn))
    if scheme != "tcp":
        raise ClusterError(f"--dask {address}: practica grades on tls:// (a course cluster) or tcp:// to this "
                           f"machine only, not {scheme}://; {HOW_TO}")
    if cluster is not None:
        raise ClusterError(f"--cluster {cluster} is for a tls:// course cluster, not --dask {address}: "
                           "`practica cluster scheduler DIR` listens on tls://HOST:8786")
    if insecure:
        return DaskConnection(address, None, insecure=address)
    if not is_loopback(host):
        raise ClusterError(f"--dask {address}: refusing an open cluster: a tcp:// Dask scheduler lets anyone who "
                           "reaches its port run code on its workers (and change any grade) and read the hidden "
                           f"scenarios in the tasks. Instead, {HOW_TO}. (--insecure-cluster grades there "
                           "anyway and marks every row.)")
    return DaskConnection(address)


__all__ = ["HOW_TO", "DaskConnection", "dask_connection", "is_loopback", "split_address"]
