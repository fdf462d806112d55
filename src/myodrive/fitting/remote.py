"""The plant in another process: a server that evaluates parameter sets for clients over a
local TCP socket (one JSON object per line), and a client with the :class:`Plant`
interface, so a robot's real-time computer can stand in for the simulation.

Each request carries an id. The server keeps the answers to the last requests of each
client, so a client that lost its connection resends the same id after reconnecting and
gets the stored answer: no evaluation is lost or counted twice. Errors reach the client as
:class:`RemotePlantError` with the cause named: no answer within the timeout, the peer
closed the connection, the plant refused the request.
"""

from __future__ import annotations

import json
import socket
import socketserver
import threading
from collections import OrderedDict
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from myodrive.errors import MyodriveError
from myodrive.insect.plant import Evaluation, SimulatedRobot
from myodrive.insect.transform import ParameterSpace
from myodrive.recording import FloatArray

PROTOCOL = "myodrive-plant/1"
KEEP_ANSWERS = 64


class RemotePlantError(MyodriveError):
    """The remote plant did not answer, went away, or refused a request."""


class PlantServer(socketserver.ThreadingTCPServer):
    """Serve ``plant`` on ``host:port`` (port 0 picks a free one; see :attr:`address`)."""

    daemon_threads = True
    allow_reuse_address = True

    def __init__(self, plant: SimulatedRobot, host: str = "127.0.0.1", port: int = 0) -> None:
        self.plant = plant
        self.evaluations = 0
        self.answers: OrderedDict[str, dict[str, Any]] = OrderedDict()
        self.lock = threading.Lock()
        self.drop_after_next_answer = False  # for tests: lose the connection once
        super().__init__((host, port), _Handler)

    @property
    def address(self) -> tuple[str, int]:
        """(host, port) the server listens on."""
        host, port = self.server_address[:2]
        return str(host), int(port)

    def answer(self, request: dict[str, Any]) -> dict[str, Any]:
        """The reply to one request (stored answers are replayed, not re-evaluated)."""
        op = request.get("op")
        if op == "hello":
            space = self.plant.space
            return {
                "protocol": PROTOCOL,
                "kind": space.kind,
                "names": list(space.names),
                "reference": self.plant.reference_name,
            }
        if op != "evaluate":
            return {"error": f"unknown op {op!r}"}
        key = f"{request.get('client')}:{request.get('id')}"
        with self.lock:
            if key in self.answers:
                return self.answers[key]
            try:
                result = self.plant.evaluate(
                    np.asarray(request["vectors"], dtype=float),
                    trajectories=bool(request.get("trajectories")),
                    seeds=np.asarray(request["seeds"], dtype=np.uint64),
                )
            except (MyodriveError, KeyError, ValueError) as exc:
                return {"error": str(exc)}
            self.evaluations += len(result.errors)
            reply = {
                "id": request.get("id"),
                "errors": result.errors.tolist(),
                "rms_deg": result.rms_deg.tolist(),
                "n_samples": result.n_samples,
                "trajectories": {k: v.tolist() for k, v in result.trajectories.items()},
            }
            self.answers[key] = reply
            while len(self.answers) > KEEP_ANSWERS:
                self.answers.popitem(last=False)
            return reply


class _Handler(socketserver.StreamRequestHandler):
    def handle(self) -> None:
        server: PlantServer = self.server  # type: ignore[assignment]
        for line in self.rfile:
            try:
                request = json.loads(line)
            except json.JSONDecodeError:
                reply: dict[str, Any] = {
                    "error": "malformed request (not one JSON object per line)"
                }
            else:
                reply = server.answer(request)
            if server.drop_after_next_answer and request.get("op") == "evaluate":
                server.drop_after_next_answer = False
                return  # the answer is stored, but this connection dies before it is sent
            self.wfile.write((json.dumps(reply) + "\n").encode())
            self.wfile.flush()


class RemotePlant:
    """Client with the :class:`~myodrive.insect.plant.Plant` interface.

    Parameters
    ----------
    host, port
        Where the server listens.
    timeout_s
        Longest wait for a connection or an answer [s].
    retries
        Reconnections tried when the connection drops (the request is resent with its id).
    """

    def __init__(self, host: str, port: int, timeout_s: float = 30.0, retries: int = 3) -> None:
        self.host, self.port = host, int(port)
        self.timeout_s = float(timeout_s)
        self.retries = int(retries)
        self.client = f"{socket.gethostname()}-{id(self):x}"
        self._next_id = 0
        self._sock: socket.socket | None = None
        self._file: Any = None
        hello = self._call({"op": "hello"})
        if hello.get("protocol") != PROTOCOL:
            raise RemotePlantError(f"{host}:{port} does not speak {PROTOCOL}")
        self.space = ParameterSpace.of(hello["kind"])
        self.reference_name = str(hello["reference"])

    def _connect(self) -> None:
        try:
            self._sock = socket.create_connection((self.host, self.port), timeout=self.timeout_s)
        except OSError as exc:
            raise RemotePlantError(
                f"cannot reach the plant at {self.host}:{self.port} ({exc})"
            ) from exc
        self._sock.settimeout(self.timeout_s)
        self._file = self._sock.makefile("rwb")

    def close(self) -> None:
        """Close the connection."""
        if self._sock is not None:
            self._sock.close()
        self._sock = None

    def _call(self, request: dict[str, Any]) -> dict[str, Any]:
        last: Exception | None = None
        for _ in range(self.retries + 1):
            try:
                if self._sock is None:
                    self._connect()
                self._file.write((json.dumps(request) + "\n").encode())
                self._file.flush()
                line = self._file.readline()
                if not line:
                    raise ConnectionResetError("the plant closed the connection")
                reply: dict[str, Any] = json.loads(line)
                if "error" in reply:
                    raise RemotePlantError(
                        f"the plant at {self.host}:{self.port} refused: {reply['error']}"
                    )
                return reply
            except TimeoutError as exc:
                self.close()
                raise RemotePlantError(
                    f"the plant at {self.host}:{self.port} did not answer within {self.timeout_s} s"
                ) from exc
            except (ConnectionError, OSError) as exc:
                last = exc
                self.close()
        raise RemotePlantError(f"lost the plant at {self.host}:{self.port}: {last}")

    def evaluate(
        self, vectors: FloatArray, *, trajectories: bool = False, seeds: ArrayLike | None = None
    ) -> Evaluation:
        """Errors (and, on request, trajectories) of a batch, evaluated remotely."""
        batch = self.space.check(vectors)
        if seeds is None:
            raise RemotePlantError("a remote evaluation needs explicit noise seeds")
        self._next_id += 1
        reply = self._call(
            {
                "op": "evaluate",
                "client": self.client,
                "id": self._next_id,
                "vectors": batch.tolist(),
                "trajectories": trajectories,
                "seeds": [int(s) for s in np.asarray(seeds).reshape(-1)],
            }
        )
        traces = {k: np.asarray(v) for k, v in reply.get("trajectories", {}).items()}
        return Evaluation(
            errors=np.asarray(reply["errors"]),
            rms_deg=np.asarray(reply["rms_deg"]),
            n_samples=int(reply["n_samples"]),
            trajectories=traces,
        )
