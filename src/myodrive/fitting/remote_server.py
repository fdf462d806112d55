"""The plant server: one objective (:class:`~myodrive.fitting.objective.Objective`) served
over authenticated connections, with bounded lines, batches, connections and answer cache,
and evaluations in chunks taken in turn so no client waits for another's whole batch. The
wire format is in :mod:`myodrive.fitting.remote_protocol`."""

from __future__ import annotations

import json
import logging
import secrets
import socket
import socketserver
import threading
from collections import OrderedDict, deque
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from typing import Any

import numpy as np

from myodrive.errors import ParameterError
from myodrive.fitting.objective import Objective
from myodrive.fitting.remote_protocol import (
    AUTH,
    PROTOCOL,
    Evaluate,
    FatalProtocolError,
    LineReader,
    ProtocolError,
    RemotePlantError,
    frame,
    is_loopback,
    parse_evaluate,
    parse_hello,
    parse_object,
    sign,
    unframe,
    verify,
)

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ServerLimits:
    """What one server accepts.

    Attributes
    ----------
    max_line_bytes
        Longest request line [bytes]; a longer one closes the connection unread.
    max_batch
        Most vectors in one request (the client splits larger batches).
    max_trajectory_batch
        Most vectors in one request with trajectories (the insect's are about 2.8 MB of
        JSON each).
    read_timeout_s
        Longest wait for a complete request line, or for a reply to be taken [s].
    hello_timeout_s
        Longest wait for the hello of a new connection [s] (at most ``read_timeout_s``), so
        peers without the token hold a connection slot briefly.
    max_connections
        Connections served at once; further ones are refused.
    cache_bytes
        Memory for stored answers [bytes], oldest evicted first.
    chunk_vectors
        Vectors evaluated per turn (for the insect, a multiple of its kernel's 16 lanes).
    """

    max_line_bytes: int = 4 * 2**20
    max_batch: int = 4096
    max_trajectory_batch: int = 4
    read_timeout_s: float = 60.0
    hello_timeout_s: float = 10.0
    max_connections: int = 32
    cache_bytes: int = 64 * 2**20
    chunk_vectors: int = 128

    def check(self) -> None:
        """Refuse limits that cannot work."""
        counts = (self.max_line_bytes, self.max_batch, self.max_trajectory_batch)
        if min(*counts, self.max_connections, self.cache_bytes, self.chunk_vectors) < 1:
            raise ParameterError("server limits must be positive")
        if not min(self.read_timeout_s, self.hello_timeout_s) > 0:
            raise ParameterError("read and hello timeouts must be > 0 s")


class _Turns:
    """A lock granted in the order it was asked for: a long batch that takes it chunk by
    chunk queues behind every request that arrived meanwhile."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._waiting: deque[threading.Event] = deque()
        self._busy = False

    @contextmanager
    def turn(self) -> Iterator[None]:
        mine = threading.Event()
        with self._lock:
            if self._busy:
                self._waiting.append(mine)
            else:
                self._busy = True
                mine.set()
        mine.wait()
        try:
            yield
        finally:
            with self._lock:
                if self._waiting:
                    self._waiting.popleft().set()
                else:
                    self._busy = False


@dataclass
class _Answer:
    digest: str
    payload: bytes


class PlantServer(socketserver.ThreadingTCPServer):
    """Serve ``objective`` on ``host:port`` (port 0 picks a free one; see :attr:`address`).

    ``token`` is the shared secret every request is authenticated with; without one the
    server listens on loopback only (and logs a warning)."""

    daemon_threads = True
    allow_reuse_address = True

    def __init__(
        self,
        objective: Objective,
        host: str = "127.0.0.1",
        port: int = 0,
        *,
        token: bytes | None = None,
        limits: ServerLimits | None = None,
    ) -> None:
        if token is None:
            self.check_host(host)
            log.warning("plant server on %s without a token: any local user may connect", host)
        self.objective = objective
        self.token = token
        self.limits = limits or ServerLimits()
        self.limits.check()
        self.evaluations = 0
        self._answers: OrderedDict[tuple[str, int], _Answer] = OrderedDict()
        self._pending: dict[tuple[str, int], tuple[str, threading.Event]] = {}
        self._cached_bytes = 0
        self._cache_lock = threading.Lock()
        self._turns = _Turns()
        self._connections = 0
        self._connections_lock = threading.Lock()
        super().__init__((host, port), _Handler)

    @staticmethod
    def check_host(host: str) -> None:
        """Refuse to serve ``host`` without a token unless it is loopback."""
        if not is_loopback(host):
            raise RemotePlantError(
                f"serving on {host} without a token would let anyone who reaches it run "
                "evaluations: give a token (--token-file or $MYODRIVE_PLANT_TOKEN) or "
                "listen on 127.0.0.1"
            )

    @property
    def address(self) -> tuple[str, int]:
        """(host, port) the server listens on."""
        host, port = self.server_address[:2]
        return str(host), int(port)

    @property
    def cached_bytes(self) -> int:
        """Memory held by stored answers [bytes] (at most ``limits.cache_bytes``)."""
        return self._cached_bytes

    def process_request(self, request: Any, client_address: Any) -> None:
        """Refuse the connection when :attr:`limits` ``.max_connections`` are open."""
        with self._connections_lock:
            full = self._connections >= self.limits.max_connections
            if not full:
                self._connections += 1
        if not full:
            super().process_request(request, client_address)
            return
        with suppress(OSError):
            request.settimeout(1.0)
            request.sendall(json.dumps({"error": "too many connections"}).encode() + b"\n")
        self.shutdown_request(request)

    def process_request_thread(self, request: Any, client_address: Any) -> None:
        try:
            super().process_request_thread(request, client_address)
        finally:
            with self._connections_lock:
                self._connections -= 1

    def hello_reply(self) -> dict[str, Any]:
        """What a client learns at hello."""
        objective = self.objective
        return {
            "protocol": PROTOCOL,
            "objective": objective.describe(),
            "names": list(objective.names),
            "lower": [float(v) for v in objective.lower],
            "upper": [float(v) for v in objective.upper],
            "start": [float(v) for v in objective.start],
            "error_name": objective.error_name,
            "extra_names": list(objective.extra_names),
            "max_batch": self.limits.max_batch,
            "max_trajectory_batch": self.limits.max_trajectory_batch,
        }

    def answer(self, client: str, request: Evaluate) -> bytes:
        """The reply (JSON bytes) to one evaluation; a stored answer is replayed, and a
        request that is already being evaluated is waited for, not evaluated twice."""
        key = (client, request.id)
        while True:
            with self._cache_lock:
                stored = self._answers.get(key)
                if stored is not None:
                    return self._replay(stored, request)
                pending = self._pending.get(key)
                if pending is None:
                    done = threading.Event()
                    self._pending[key] = (request.digest, done)
                    break
            if pending[0] != request.digest:
                raise ProtocolError(f"id {request.id} is already in use for another request")
            pending[1].wait()
        try:
            payload = self._evaluate(request)
            with self._cache_lock:
                self.evaluations += request.vectors.shape[0]
                self._store(key, _Answer(request.digest, payload))
            return payload
        finally:
            with self._cache_lock:
                del self._pending[key]
            done.set()

    @staticmethod
    def _replay(stored: _Answer, request: Evaluate) -> bytes:
        if stored.digest != request.digest:
            raise ProtocolError(f"id {request.id} was used for another request")
        return stored.payload

    def _store(self, key: tuple[str, int], answer: _Answer) -> None:
        size = len(answer.payload)
        if size > self.limits.cache_bytes:
            return  # larger than the whole cache: not kept
        self._answers[key] = answer
        self._cached_bytes += size
        while self._cached_bytes > self.limits.cache_bytes:
            _, old = self._answers.popitem(last=False)
            self._cached_bytes -= len(old.payload)

    def _evaluate(self, request: Evaluate) -> bytes:
        step = self.limits.chunk_vectors
        parts = []
        for start in range(0, request.vectors.shape[0], step):
            with self._turns.turn():
                parts.append(
                    self.objective.evaluate(
                        request.vectors[start : start + step],
                        trajectories=request.trajectories,
                        seeds=request.seeds[start : start + step],
                    )
                )
        extras = self.objective.extra_names
        reply = {
            "id": request.id,
            "errors": np.concatenate([part.errors for part in parts]).tolist(),
            "extras": {n: np.concatenate([p.extras[n] for p in parts]).tolist() for n in extras},
            "trajectories": {
                name: np.concatenate([p.trajectories[name] for p in parts]).tolist()
                for name in parts[0].trajectories
            },
        }
        return json.dumps(reply).encode()


class _Handler(socketserver.BaseRequestHandler):
    """One connection: greeting, then authenticated requests until the peer leaves, a line
    is too long or too slow, or a MAC is wrong."""

    def setup(self) -> None:
        self.plant_server: PlantServer = self.server  # type: ignore[assignment]
        self.sock: socket.socket = self.request
        self.nonce = secrets.token_bytes(16)
        self.client_nonce = b""
        self.client: str | None = None
        self.seq = 0

    def handle(self) -> None:
        server = self.plant_server
        limits = server.limits
        greeting = {"protocol": PROTOCOL, "nonce": self.nonce.hex()}
        greeting["auth"] = AUTH if server.token is not None else "none"
        hello_s = min(limits.hello_timeout_s, limits.read_timeout_s)
        reader = LineReader(self.sock, limits.max_line_bytes, hello_s)
        try:
            self._send_line(json.dumps(greeting).encode() + b"\n")
            while True:
                line = reader.readline()
                if line is None:
                    return
                self.seq += 1
                if not self._serve(line):
                    return
                if self.client is not None:
                    reader.timeout_s = limits.read_timeout_s
        except ProtocolError as exc:  # a line too long: refused unread
            self.seq += 1
            self._reply({"error": str(exc)})
        except OSError:  # timeout, reset: drop the connection
            return

    def _serve(self, line: bytes) -> bool:
        """Answer one line; False when the connection must close."""
        try:
            payload = self._answer(line)
        except FatalProtocolError as exc:
            self._reply({"error": str(exc)})
            return False
        except ProtocolError as exc:
            self._reply({"error": str(exc)})
            return True
        except Exception:
            log.exception("plant server: request %d of %s failed", self.seq, self.client)
            self._reply({"error": "internal error of the plant server (logged there)"})
            return True
        self._send_frame(payload)
        return True

    def _answer(self, line: bytes) -> bytes:
        """The reply to one line."""
        server = self.plant_server
        try:
            mac, payload = unframe(line)
        except ProtocolError as exc:
            if server.token is None:
                raise
            raise FatalProtocolError(f"request not authenticated ({exc})") from exc
        expected = sign(server.token, "request", self.nonce, self.client_nonce, self.seq, payload)
        if server.token is not None and not verify(expected, mac):
            raise FatalProtocolError("request not authenticated (wrong or missing MAC)")
        request = parse_object(payload)
        op = request.get("op")
        if op == "hello":
            if self.client is not None:
                raise ProtocolError("hello sent twice on one connection")
            hello = parse_hello(request)
            self.client, self.client_nonce = hello.client, hello.nonce
            return json.dumps(server.hello_reply()).encode()
        if op == "evaluate":
            if self.client is None:
                raise ProtocolError("send hello before evaluate")
            limits = server.limits
            evaluate = parse_evaluate(
                request, server.objective, limits.max_batch, limits.max_trajectory_batch
            )
            return server.answer(self.client, evaluate)
        raise ProtocolError(f"unknown op {op!r:.40}; use hello or evaluate")

    def _reply(self, reply: dict[str, Any]) -> None:
        with suppress(OSError):
            self._send_frame(json.dumps(reply).encode())

    def _send_frame(self, payload: bytes) -> None:
        token = self.plant_server.token
        mac = sign(token, "reply", self.nonce, self.client_nonce, self.seq, payload)
        self._send_line(frame(mac, payload))

    def _send_line(self, data: bytes) -> None:
        self.sock.settimeout(self.plant_server.limits.read_timeout_s)
        self.sock.sendall(data)
