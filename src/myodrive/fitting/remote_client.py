"""The client of a plant server: the objective the server serves, as an
:class:`~myodrive.fitting.objective.Objective`. The wire format is in
:mod:`myodrive.fitting.remote_protocol`."""

from __future__ import annotations

import json
import secrets
import socket
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from myodrive.errors import ParameterError
from myodrive.fitting.objective import Objective, Result, check_points, check_seeds
from myodrive.fitting.remote_protocol import (
    AUTH,
    NONCE_BYTES,
    PROTOCOL,
    RemotePlantError,
    frame,
    sign,
    unframe,
    verify,
)
from myodrive.recording import FloatArray


class RemotePlant:
    """The objective a plant server serves (an :class:`~myodrive.fitting.objective.Objective`:
    its names, bounds, start point and identity as the server's hello told them).

    Parameters
    ----------
    host, port
        Where the server listens.
    timeout_s
        Longest wait for a connection or an answer [s].
    retries
        Reconnections tried when the connection drops (the request is resent with its id).
    token
        The server's shared secret (:func:`~myodrive.fitting.remote_protocol.load_token`);
        with one, a server that does not authenticate is refused.
    """

    def __init__(
        self,
        host: str,
        port: int,
        timeout_s: float = 30.0,
        retries: int = 3,
        *,
        token: bytes | None = None,
    ) -> None:
        self.host, self.port = host, int(port)
        self.timeout_s = float(timeout_s)
        self.retries = int(retries)
        self.token = token
        self.client = f"{socket.gethostname()}-{secrets.token_hex(8)}"
        self._next_id = 0
        self._sock: socket.socket | None = None
        self._file: Any = None
        self._server_nonce = self._client_nonce = b""
        self._seq = 0
        hello = self._call(None)
        try:
            self._identity = dict(hello["objective"])
            self.names = tuple(str(name) for name in hello["names"])
            self.lower, self.upper, self.start = (
                np.array(hello[part], dtype=np.float64) for part in ("lower", "upper", "start")
            )
            self.error_name = str(hello["error_name"])
            self.extra_names = tuple(str(name) for name in hello["extra_names"])
            self.max_batch = int(hello["max_batch"])
            self.max_trajectory_batch = int(hello["max_trajectory_batch"])
        except (KeyError, TypeError, ValueError) as exc:
            raise RemotePlantError(f"{self._where} sent a malformed hello ({exc})") from exc

    def describe(self) -> dict[str, Any]:
        """The served objective's identity."""
        return dict(self._identity)

    def check_serves(self, objective: Objective) -> None:
        """Refuse a server whose objective is not ``objective`` (another identity, other
        parameters, bounds, start point, error or extras)."""
        ours = {**objective.describe(), "parameters": list(objective.names)}
        theirs = {**self.describe(), "parameters": list(self.names)}
        differences = [
            f"{key} {theirs.get(key)!r} there, {ours.get(key)!r} here"
            for key in sorted(set(ours) | set(theirs))
            if theirs.get(key) != ours.get(key)
        ]
        same_box = all(
            np.array_equal(getattr(self, part), getattr(objective, part))
            for part in ("lower", "upper", "start")
        )
        if not same_box:
            differences.append("other bounds or start point")
        if (self.error_name, self.extra_names) != (objective.error_name, objective.extra_names):
            differences.append(f"measures {self.error_name}, {list(self.extra_names)} there")
        if differences:
            raise ParameterError(
                f"{self._where} serves another objective than this run's: " + "; ".join(differences)
            )

    @property
    def _where(self) -> str:
        return f"the plant at {self.host}:{self.port}"

    def _connect(self) -> dict[str, Any]:
        """Connect, read the greeting, say hello; returns the hello reply."""
        try:
            self._sock = socket.create_connection((self.host, self.port), timeout=self.timeout_s)
        except OSError as exc:
            raise RemotePlantError(f"cannot reach {self._where} ({exc})") from exc
        self._sock.settimeout(self.timeout_s)
        self._file = self._sock.makefile("rwb")
        greeting = self._read_json(self._file.readline())
        if "error" in greeting:
            raise RemotePlantError(f"{self._where} refused the connection: {greeting['error']}")
        if greeting.get("protocol") != PROTOCOL:
            raise RemotePlantError(f"{self._where} does not speak {PROTOCOL}")
        if greeting.get("auth") != (AUTH if self.token is not None else "none"):
            needs = "requires a token" if self.token is None else "does not authenticate"
            raise RemotePlantError(
                f"{self._where} {needs} (--token-file or $MYODRIVE_PLANT_TOKEN on both sides)"
            )
        self._server_nonce, self._client_nonce = bytes.fromhex(greeting["nonce"]), b""
        self._seq = 0
        nonce = secrets.token_bytes(NONCE_BYTES)
        hello = {"op": "hello", "client": self.client, "nonce": nonce.hex()}
        reply: dict[str, Any] = self._exchange(hello, nonce)
        return reply

    def _read_json(self, line: bytes) -> dict[str, Any]:
        if not line:
            raise ConnectionResetError("the plant closed the connection")
        try:
            value = json.loads(line)
        except ValueError as exc:
            raise RemotePlantError(f"{self._where} sent a malformed line") from exc
        if not isinstance(value, dict):
            raise RemotePlantError(f"{self._where} sent a malformed line")
        return value

    def _exchange(self, request: dict[str, Any], client_nonce: bytes | None = None) -> Any:
        """Send one signed request, return its verified reply."""
        self._seq += 1
        payload = json.dumps(request).encode()
        mac = sign(
            self.token, "request", self._server_nonce, self._client_nonce, self._seq, payload
        )
        self._file.write(frame(mac, payload))
        self._file.flush()
        line = self._file.readline()
        if client_nonce is not None:
            self._client_nonce = client_nonce
        if not line:
            raise ConnectionResetError("the plant closed the connection")
        got, body = unframe(line.rstrip(b"\n"))
        reply = self._read_json(body)
        expected = sign(
            self.token, "reply", self._server_nonce, self._client_nonce, self._seq, body
        )
        if self.token is not None and not verify(expected, got):
            raise RemotePlantError(
                f"{self._where} answered with a wrong MAC (is the token the same on both "
                f"sides?){': ' + str(reply['error']) if 'error' in reply else ''}"
            )
        if "error" in reply:
            raise RemotePlantError(f"{self._where} refused: {reply['error']}")
        return reply

    def close(self) -> None:
        """Close the connection."""
        if self._sock is not None:
            self._sock.close()
        self._sock = None

    def _call(self, request: dict[str, Any] | None) -> dict[str, Any]:
        """The reply to ``request`` (None: the hello), reconnecting when the link drops."""
        last: Exception | None = None
        for _ in range(self.retries + 1):
            try:
                if request is None:
                    return self._connect()
                if self._sock is None:
                    self._connect()
                reply: dict[str, Any] = self._exchange(request)
                return reply
            except TimeoutError as exc:
                self.close()
                raise RemotePlantError(
                    f"{self._where} did not answer within {self.timeout_s} s"
                ) from exc
            except RemotePlantError:
                self.close()
                raise
            except (ConnectionError, OSError) as exc:
                last = exc
                self.close()
        raise RemotePlantError(f"lost {self._where}: {last}")

    def evaluate(
        self, points: FloatArray, /, *, seeds: ArrayLike, trajectories: bool = False
    ) -> Result:
        """Errors, extras (and, on request, trajectories) of ``points`` (n, d) with
        ``seeds`` (n,), evaluated remotely in requests of at most the server's batch size."""
        batch = check_points(self, points)
        seed_list = [int(s) for s in check_seeds(seeds, batch.shape[0])]
        step = self.max_trajectory_batch if trajectories else self.max_batch
        replies = []
        for start in range(0, batch.shape[0], step):
            self._next_id += 1
            replies.append(
                self._call(
                    {
                        "op": "evaluate",
                        "id": self._next_id,
                        "vectors": batch[start : start + step].tolist(),
                        "trajectories": trajectories,
                        "seeds": seed_list[start : start + step],
                    }
                )
            )

        def joined(part: str, name: str | None = None) -> FloatArray:
            return np.concatenate(
                [np.asarray(r[part] if name is None else r[part][name], float) for r in replies]
            )

        return Result(
            errors=joined("errors"),
            extras={name: joined("extras", name) for name in self.extra_names},
            trajectories={
                name: joined("trajectories", name) for name in replies[0]["trajectories"]
            },
        )
