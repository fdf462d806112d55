"""Wire format of the remote plant, ``myodrive-plant/3``: framing, authentication, limits
and the validation of every request. The plant serves one objective
(:class:`~myodrive.fitting.objective.Objective`).

Connection
    The server opens with an unsigned greeting line
    ``{"protocol": "myodrive-plant/3", "nonce": <32 hex digits>, "auth": "hmac-sha256"}``
    (``"auth": "none"`` when it runs without a token, on loopback only). A server at its
    connection cap sends ``{"error": ...}`` instead and closes. A connection that sends no
    hello within the server's hello timeout, or no complete line within its read timeout,
    is closed without a word (the client reconnects).
Frames
    Every later line, in both directions, is ``<mac> <json>\\n``: the MAC in hex (or ``-``
    without a token), one space, one JSON object in UTF-8. The request MAC is
    ``HMAC-SHA256(token, "request" 0 server_nonce 0 client_nonce 0 seq 0 json)``, the reply
    MAC the same with ``"reply"``; nonces are the raw bytes, ``seq`` the decimal count of
    requests on this connection (1, 2, ...; a reply carries its request's), the client
    nonce the one its hello sent (empty in the hello request itself). A frame therefore
    verifies on one connection, at one place in it, only: a captured request cannot be
    replayed. A wrong or missing MAC is answered with an error and the connection closed.
    The protocol authenticates; it does not encrypt.
Requests
    ``{"op": "hello", "client": <name>, "nonce": <32 hex digits>}`` first, answered with
    the objective's identity (``objective``: its ``describe()``), parameter ``names``,
    ``lower`` and ``upper`` bounds, ``start`` point, ``error_name`` and ``extra_names``
    (the measures an evaluation returns), and the server's limits; then
    ``{"op": "evaluate", "id": <int>, "vectors": [[...], ...], "seeds": [<int>, ...],
    "trajectories": <bool>}``, answered with ``errors`` (the objective's unit),
    ``extras`` (name -> one value per vector) and ``trajectories`` (name -> one list per
    vector, or none). Ids are integers in [0, 2^63), seeds (unsigned 64-bit) in
    [0, 2^64). The server stores answers per client and id with a digest of the request:
    a client that resends an id after reconnecting gets the stored answer, an id resent
    with another request is an error. Any request that breaks these rules gets
    ``{"error": ...}`` and the connection stays open, except for authentication failures
    and lines longer than the server's limit.

The shared secret (the token) comes from a file or from :data:`TOKEN_ENV`.
"""

from __future__ import annotations

import hashlib
import hmac
import ipaddress
import json
import math
import os
import socket
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from myodrive.errors import FileFormatError, MyodriveError, ParameterError
from myodrive.fitting.objective import Objective, check_points
from myodrive.recording import FloatArray

PROTOCOL = "myodrive-plant/3"
AUTH = "hmac-sha256"
TOKEN_ENV = "MYODRIVE_PLANT_TOKEN"
MIN_TOKEN_CHARS = 16
NONCE_BYTES = 16
NO_MAC = "-"
ID_LIMIT = 2**63  # ids lie in [0, ID_LIMIT)
SEED_LIMIT = 2**64  # seeds lie in [0, SEED_LIMIT): evaluation seeds are uint64
MAX_CLIENT_CHARS = 128
_READ_CHUNK = 65536


class RemotePlantError(MyodriveError):
    """The remote plant did not answer, went away, or refused a request."""


class ProtocolError(RemotePlantError):
    """A request the server answers with an error; the connection stays open."""


class FatalProtocolError(ProtocolError):
    """A request the server answers with an error before closing the connection."""


def load_token(path: Path | str | None = None) -> bytes | None:
    """The shared secret from ``path``, else from ``$MYODRIVE_PLANT_TOKEN``, else None.

    Surrounding whitespace is dropped; a token shorter than 16 characters is refused."""
    if path is not None:
        try:
            text = Path(path).read_bytes().strip()
        except OSError as exc:
            raise FileFormatError(path, f"cannot read the token file ({exc.strerror})") from exc
        where = str(path)
    else:
        value = os.environ.get(TOKEN_ENV)
        if value is None:
            return None
        text, where = value.strip().encode(), f"${TOKEN_ENV}"
    if len(text) < MIN_TOKEN_CHARS:
        raise ParameterError(
            f"the token in {where} has {len(text)} characters; use at least {MIN_TOKEN_CHARS}"
        )
    return text


def is_loopback(host: str) -> bool:
    """Whether ``host`` names this machine only (127.0.0.0/8, ::1, ``localhost``)."""
    if host.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def sign(
    token: bytes | None,
    direction: str,
    server_nonce: bytes,
    client_nonce: bytes,
    seq: int,
    payload: bytes,
) -> str:
    """The MAC of one frame (hex), or ``-`` without a token."""
    if token is None:
        return NO_MAC
    message = b"\0".join((direction.encode(), server_nonce, client_nonce, str(seq).encode()))
    return hmac.new(token, message + b"\0" + payload, hashlib.sha256).hexdigest()


def frame(mac: str, payload: bytes) -> bytes:
    """One line on the wire."""
    return mac.encode() + b" " + payload + b"\n"


def unframe(line: bytes) -> tuple[str, bytes]:
    """(mac, payload) of a line (without its newline); refuses anything else."""
    mac, sep, payload = line.partition(b" ")
    if not sep or not (mac == NO_MAC.encode() or (len(mac) == 64 and _is_hex(mac))):
        raise ProtocolError("malformed frame: expected a MAC, one space and a JSON object")
    return mac.decode(), payload


def _is_hex(text: bytes) -> bool:
    return all(c in b"0123456789abcdef" for c in text)


def verify(expected: str, got: str) -> bool:
    """Constant-time comparison of two MACs."""
    return hmac.compare_digest(expected.encode(), got.encode())


class LineTooLongError(ProtocolError):
    """A line exceeded the reader's limit (its rest was not read)."""


class LineReader:
    """Lines from a socket, read in chunks of 64 KiB, each at most ``max_bytes`` long and
    complete within ``timeout_s`` seconds of the wait for it starting (so a peer that sends
    half a line, or a byte now and then, is dropped)."""

    def __init__(self, sock: socket.socket, max_bytes: int, timeout_s: float) -> None:
        self.sock, self.max_bytes, self.timeout_s = sock, int(max_bytes), float(timeout_s)
        self._buffer = bytearray()

    def readline(self) -> bytes | None:
        """The next line without its newline; None when the peer closed between lines.

        Raises TimeoutError, ConnectionError, or :class:`LineTooLongError`."""
        deadline = time.monotonic() + self.timeout_s
        while True:
            end = self._buffer.find(b"\n")
            if 0 <= end <= self.max_bytes:
                line = bytes(self._buffer[:end])
                del self._buffer[: end + 1]
                return line
            if len(self._buffer) > self.max_bytes:
                raise LineTooLongError(f"request line longer than {self.max_bytes} bytes")
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise TimeoutError(f"no complete line within {self.timeout_s} s")
            self.sock.settimeout(remaining)
            chunk = self.sock.recv(_READ_CHUNK)
            if not chunk:
                if self._buffer:
                    raise ConnectionError("the peer closed the connection mid-line")
                return None
            self._buffer += chunk


def _reject_constant(name: str) -> None:
    raise ProtocolError(f"{name} is not a number JSON allows")


def parse_object(payload: bytes) -> dict[str, Any]:
    """The JSON object in ``payload`` (UTF-8, no NaN or Infinity)."""
    try:
        text = payload.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ProtocolError(f"request is not UTF-8 ({exc.reason} at byte {exc.start})") from exc
    try:
        value = json.loads(text, parse_constant=_reject_constant)
    except RecursionError as exc:
        raise ProtocolError("request nested too deeply") from exc
    except ValueError as exc:  # JSONDecodeError, or an integer of too many digits
        raise ProtocolError(f"request is not JSON ({exc})") from exc
    if not isinstance(value, dict):
        raise ProtocolError(f"request must be a JSON object, got {type(value).__name__}")
    return value


@dataclass(frozen=True)
class Hello:
    """Opening request: the client's name and its nonce (raw bytes)."""

    client: str
    nonce: bytes


@dataclass(frozen=True)
class Evaluate:
    """A batch to evaluate: vectors (B, d) within the bounds, B seeds in [0, 2^64)."""

    id: int
    vectors: FloatArray
    seeds: np.ndarray
    trajectories: bool

    @property
    def digest(self) -> str:
        """SHA-256 of what the request asks (vectors, seeds, trajectories)."""
        h = hashlib.sha256(self.vectors.tobytes())
        h.update(self.seeds.tobytes())
        h.update(b"\1" if self.trajectories else b"\0")
        return h.hexdigest()


def _fields(request: dict[str, Any], required: set[str], optional: set[str]) -> None:
    missing = sorted(required - request.keys())
    unknown = sorted(request.keys() - required - optional)
    if missing or unknown:
        raise ProtocolError(f"{request['op']} request: fields missing {missing}, unknown {unknown}")


def _integer(value: Any, what: str, limit: int) -> int:
    if not isinstance(value, int) or isinstance(value, bool) or not 0 <= value < limit:
        bound = f"2^{limit.bit_length() - 1}"
        raise ProtocolError(f"{what} must be an integer in [0, {bound}), got {value!r:.40}")
    return value


def parse_hello(request: dict[str, Any]) -> Hello:
    """Validate a hello request."""
    _fields(request, {"op", "client", "nonce"}, set())
    client, nonce = request["client"], request["nonce"]
    if not isinstance(client, str) or not 0 < len(client) <= MAX_CLIENT_CHARS:
        raise ProtocolError(f"client must be a name of 1 to {MAX_CLIENT_CHARS} characters")
    if not client.isprintable():
        raise ProtocolError("client name holds unprintable characters")
    if not isinstance(nonce, str) or len(nonce) != 2 * NONCE_BYTES or not _is_hex(nonce.encode()):
        raise ProtocolError(f"nonce must be {2 * NONCE_BYTES} lowercase hex digits")
    return Hello(client, bytes.fromhex(nonce))


def parse_evaluate(
    request: dict[str, Any], objective: Objective, max_batch: int, max_trajectory_batch: int
) -> Evaluate:
    """Validate an evaluate request against the objective's parameters and bounds and the
    server's limits."""
    _fields(request, {"op", "id", "vectors", "seeds"}, {"trajectories"})
    ident = _integer(request["id"], "id", ID_LIMIT)
    rows, seeds = request["vectors"], request["seeds"]
    trajectories = request.get("trajectories", False)
    if not isinstance(trajectories, bool):
        raise ProtocolError("trajectories must be true or false")
    if not isinstance(rows, list) or not rows:
        raise ProtocolError("vectors must be a non-empty list of parameter vectors")
    limit = max_trajectory_batch if trajectories else max_batch
    if len(rows) > limit:
        kind = "with trajectories " if trajectories else ""
        raise ProtocolError(f"{len(rows)} vectors in one request {kind}(at most {limit})")
    values = []
    dimension = len(objective.names)
    for row in rows:
        if not isinstance(row, list) or len(row) != dimension:
            raise ProtocolError(
                f"each vector must be a list of {dimension} numbers {list(objective.names)}"
            )
        for v in row:
            if not isinstance(v, int | float) or isinstance(v, bool):
                raise ProtocolError(f"vector entry {v!r:.40} is not a number")
            if (isinstance(v, int) and abs(v) > 1e300) or not math.isfinite(v):
                raise ProtocolError(f"vector entry {v!r:.40} is not a finite number")
            values.append(float(v))
    batch = np.array(values).reshape(len(rows), dimension)
    try:
        batch = check_points(objective, batch)
    except ParameterError as exc:
        raise ProtocolError(str(exc)) from exc
    if not isinstance(seeds, list) or len(seeds) != len(rows):
        raise ProtocolError(f"seeds must be a list of {len(rows)} integers, one per vector")
    seed_array = np.array([_integer(s, "a seed", SEED_LIMIT) for s in seeds], dtype=np.uint64)
    return Evaluate(ident, batch, seed_array, trajectories)
