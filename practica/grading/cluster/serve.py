"""Run the course cluster's scheduler and workers: Dask's own, with the course's mutual TLS.

:func:`serve_scheduler` and :func:`serve_workers` are what ``practica cluster scheduler`` and
``practica cluster worker`` run until Ctrl-C or SIGTERM. Both speak only ``tls://`` with
``require_encryption`` (:func:`practica.grading.cluster.certs.course_security`), and both keep
Dask's HTTP servers (the dashboard, /info pages with call stacks and logs, Prometheus metrics)
on 127.0.0.1 with a health check as the only page: an HTTP port on the network would show the
class's tasks to whoever asks, and needs no certificate.

Before its workers join, :func:`probe` opens one TLS connection to the scheduler, so a wrong
folder (another course's CA, a scheduler that refuses this certificate) is one clear line at
once, not Dask retrying in its log until a timeout.
"""

from __future__ import annotations

import asyncio
import signal
import socket
import ssl
import time
from collections.abc import Callable
from typing import Any

from .certs import ClusterError
from .policy import split_address

DEFAULT_PORT = 8786
#: Dask's HTTP routes kept: a health check only (the others show tasks, logs and call stacks)
HTTP_ROUTES = ["distributed.http.health"]
#: Dask's HTTP servers listen here only (random port): never on the network
HTTP_ADDRESS = "127.0.0.1:0"


def _config() -> dict[str, Any]:
    return {"distributed.scheduler.http.routes": HTTP_ROUTES, "distributed.worker.http.routes": HTTP_ROUTES}


def probe(address: str, security: Any, role: str, *, timeout: float = 30.0) -> None:
    """Open one mutual-TLS connection to the scheduler at ``address`` as ``role`` and wait for its
    first bytes (a Dask server speaks first once it accepted the peer). Retries while nothing
    listens, for ``timeout`` s; raises :class:`ClusterError` on a certificate either side refuses."""
    scheme, host, port = split_address(address)
    if scheme != "tls" or not host or port is None:
        raise ClusterError(f"{address}: give the scheduler as tls://HOST:PORT (practica cluster scheduler prints it)")
    ctx: ssl.SSLContext = security.get_connection_args(role)["ssl_context"]
    deadline = time.monotonic() + timeout
    while True:
        try:
            with socket.create_connection((host, port), timeout=10) as raw, ctx.wrap_socket(raw) as tls:
                tls.settimeout(10)
                if not tls.recv(1):
                    raise ConnectionResetError("the scheduler closed the connection")
            return
        except ssl.SSLCertVerificationError as exc:
            raise ClusterError(f"{address}: its certificate is not signed by this course's CA ({exc.verify_message}): "
                               f"another course's scheduler, or a {role} folder from another `practica cluster init`"
                               ) from None
        except ssl.SSLError as exc:
            raise ClusterError(f"{address}: the scheduler refused this {role}'s certificate ({exc.reason or exc}): "
                               f"the {role} folder is from another course than the scheduler's (another "
                               "`practica cluster init`)") from None
        except OSError as exc:
            if time.monotonic() >= deadline:
                raise ClusterError(f"{address}: no scheduler answers there after {timeout:.0f} s ({exc}); is "
                                   "`practica cluster scheduler` running, and is its port open to this machine?"
                                   ) from None
            time.sleep(0.5)


async def _until_stopped(*awaitables: Any) -> None:
    """Wait for SIGINT/SIGTERM or for any of ``awaitables`` (a server that finished)."""
    loop = asyncio.get_running_loop()
    stop = asyncio.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    waiters = [asyncio.ensure_future(stop.wait()), *(asyncio.ensure_future(a) for a in awaitables)]
    try:
        await asyncio.wait(waiters, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for w in waiters:
            w.cancel()
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.remove_signal_handler(sig)


def serve_scheduler(security: Any, *, host: str | None = None, port: int = DEFAULT_PORT,
                    ready: Callable[[str], None] = print) -> None:
    """Run a Dask scheduler on ``tls://HOST:PORT`` (``host`` None: every interface) until stopped;
    ``ready`` gets its address once it listens."""
    import dask
    from distributed import Scheduler

    async def main() -> None:
        with dask.config.set(_config()):
            async with Scheduler(security=security, host=host, port=port, protocol="tls", dashboard=False,
                                 dashboard_address=HTTP_ADDRESS) as scheduler:
                ready(scheduler.address)
                await _until_stopped(scheduler.finished())

    asyncio.run(main())


def serve_workers(address: str, security: Any, *, nworkers: int = 1, host: str | None = None,
                  ready: Callable[[list[str]], None] = print) -> None:
    """Run ``nworkers`` Dask workers (one thread each: a grading task keeps a core busy), each under
    its own nanny, joined to the scheduler at ``address`` until stopped; ``ready`` gets their
    addresses once they registered."""
    import dask
    from distributed import Nanny

    async def main() -> None:
        with dask.config.set(_config()):
            nannies = [Nanny(address, security=security, nthreads=1, host=host, protocol="tls",
                             dashboard_address=HTTP_ADDRESS, name=f"{socket.gethostname()}-{i}")
                       for i in range(nworkers)]
            try:
                await asyncio.gather(*nannies)
                ready([n.worker_address for n in nannies])
                await _until_stopped(*(n.finished() for n in nannies))
            finally:
                await asyncio.gather(*(n.close(timeout=20) for n in nannies), return_exceptions=True)

    asyncio.run(main())


__all__ = ["DEFAULT_PORT", "probe", "serve_scheduler", "serve_workers"]
