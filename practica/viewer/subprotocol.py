"""Both names of Foxglove's WebSocket protocol on one port: ``foxglove.sdk.v1`` and ``foxglove.websocket.v1``.

Foxglove renamed its WebSocket protocol: ``foxglove-sdk`` (and ``foxglove_bridge`` 3.x on Jazzy)
accepts only the new subprotocol name ``foxglove.sdk.v1``; the frames are the same as those of
``foxglove.websocket.v1``, the name older viewers (Foxglove Studio, Lichtblick, roslibjs-foxglove)
still offer, and which they are refused with a bare "400 Bad Request". A student should not have
to know which viewer speaks which name, so the bridge listens through this small front: it reads
each client's opening handshake, offers the SDK ``foxglove.sdk.v1`` where the client asked for
``foxglove.websocket.v1`` only, names the client's choice back in the server's answer (the
``Sec-WebSocket-Accept`` digest depends on the key alone, so the handshake stays valid), and from
then on copies bytes both ways untouched. A client that offers ``foxglove.sdk.v1`` goes through
unchanged.
"""

from __future__ import annotations

import logging
import socket
import threading

log = logging.getLogger("practica.viewer")

NEW_NAME = b"foxglove.sdk.v1"
OLD_NAME = b"foxglove.websocket.v1"
#: an opening handshake larger than this is not a WebSocket client's (browsers send < 2 kB)
MAX_HEADER = 16 * 1024
CHUNK = 64 * 1024


def _header_end(buf: bytes) -> int:
    i = buf.find(b"\r\n\r\n")
    return -1 if i < 0 else i + 4


def _read_header(sock: socket.socket, first: bytes = b"") -> tuple[bytes, bytes]:
    """(the HTTP header block, whatever arrived after it) from ``sock``; ValueError if too large."""
    buf = first
    while _header_end(buf) < 0:
        if len(buf) > MAX_HEADER:
            raise ValueError("handshake larger than 16 kB")
        data = sock.recv(4096)
        if not data:
            raise ConnectionError("closed during the handshake")
        buf += data
    end = _header_end(buf)
    return buf[:end], buf[end:]


def _protocols(header: bytes) -> list[bytes]:
    out: list[bytes] = []
    for line in header.split(b"\r\n")[1:]:
        name, _, value = line.partition(b":")
        if name.strip().lower() == b"sec-websocket-protocol":
            out += [p.strip() for p in value.split(b",") if p.strip()]
    return out


def _set_protocol(header: bytes, value: bytes) -> bytes:
    """``header`` with every ``Sec-WebSocket-Protocol`` line replaced by one that says ``value``."""
    lines = header.split(b"\r\n")
    kept = [lines[0]] + [ln for ln in lines[1:] if ln.partition(b":")[0].strip().lower() != b"sec-websocket-protocol"]
    blank = kept.index(b"") if b"" in kept else len(kept)
    kept.insert(blank, b"Sec-WebSocket-Protocol: " + value)
    return b"\r\n".join(kept)


def client_header_for_sdk(header: bytes) -> tuple[bytes, bool]:
    """The client's handshake as the SDK accepts it, and whether the answer must be renamed back."""
    offered = _protocols(header)
    if NEW_NAME in offered or OLD_NAME not in offered:
        return header, False
    return _set_protocol(header, NEW_NAME), True


def server_header_for_client(header: bytes) -> bytes:
    """The SDK's answer with the subprotocol named as the (older) client asked for it."""
    if NEW_NAME in _protocols(header):
        return _set_protocol(header, OLD_NAME)
    return header


class SubprotocolFront:
    """Listen on ``host:port`` and hand every connection to the SDK's server on ``upstream_port``.

    :raises OSError: when ``host:port`` cannot be bound (the port is taken).
    """

    def __init__(self, host: str, port: int, upstream_port: int, *, upstream_host: str = "127.0.0.1"):
        self.upstream = (upstream_host, upstream_port)
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        self._listener = socket.create_server((host, port), family=family)
        self.port = self._listener.getsockname()[1]
        self._stopped = threading.Event()
        self._sockets: set[socket.socket] = set()
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._accept, name="foxglove-front", daemon=True)
        self._thread.start()

    def _track(self, *socks: socket.socket) -> None:
        with self._lock:
            self._sockets.update(socks)

    def _accept(self) -> None:
        while not self._stopped.is_set():
            try:
                client, _addr = self._listener.accept()
            except OSError:
                return
            threading.Thread(target=self._serve, args=(client,), name="foxglove-front-conn", daemon=True).start()

    def _serve(self, client: socket.socket) -> None:
        upstream = None
        try:
            client.settimeout(10.0)
            header, rest = _read_header(client)
            header, rename = client_header_for_sdk(header)
            upstream = socket.create_connection(self.upstream, timeout=10.0)
            self._track(client, upstream)
            upstream.sendall(header + rest)
            answer, after = _read_header(upstream)
            if rename:
                answer = server_header_for_client(answer)
            client.sendall(answer + after)
            client.settimeout(None)
            upstream.settimeout(None)
        except (OSError, ValueError, ConnectionError) as exc:
            log.debug("foxglove: a connection ended during its handshake (%s)", exc)
            for s in (client, upstream):
                if s is not None:
                    s.close()
            return
        threading.Thread(target=self._pipe, args=(upstream, client), name="foxglove-front-down",
                         daemon=True).start()
        self._pipe(client, upstream)

    def _pipe(self, src: socket.socket, dst: socket.socket) -> None:
        try:
            while True:
                data = src.recv(CHUNK)
                if not data:
                    break
                dst.sendall(data)
        except OSError:
            pass
        finally:  # one side ended: end the other too, so the SDK sees the client go
            for s in (src, dst):
                try:
                    s.shutdown(socket.SHUT_RDWR)
                except OSError:
                    pass
                s.close()
            with self._lock:
                self._sockets.discard(src)
                self._sockets.discard(dst)

    def stop(self) -> None:
        """Stop listening and end every connection (idempotent)."""
        self._stopped.set()
        try:
            self._listener.close()
        except OSError:
            pass
        with self._lock:
            socks = list(self._sockets)
            self._sockets.clear()
        for s in socks:
            try:
                s.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            s.close()


__all__ = ["NEW_NAME", "OLD_NAME", "SubprotocolFront", "client_header_for_sdk", "server_header_for_client"]
