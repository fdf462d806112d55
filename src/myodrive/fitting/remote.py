"""The plant in another process: a server that evaluates an objective's points for clients
over TCP (one JSON object per line, each authenticated with a shared token), and a client
that is that objective (:class:`~myodrive.fitting.objective.Objective`) on this side, so a
robot's real-time computer can stand in for the simulation.

Each request carries an id. The server keeps the answers to the last requests of each
client, so a client that lost its connection resends the same id after reconnecting and
gets the stored answer: no evaluation is lost or counted twice. Errors reach the client as
:class:`RemotePlantError` with the cause named: no answer within the timeout, the peer
closed the connection, the plant refused the request. The server bounds what a peer can
make it hold (line length, batch size, connections, idle time, stored answers) and serves
long batches in chunks, in turn with other clients' requests.

The server is :mod:`myodrive.fitting.remote_server`, the client
:mod:`myodrive.fitting.remote_client`, the wire format and its authentication
:mod:`myodrive.fitting.remote_protocol`.
"""

from myodrive.fitting.remote_client import RemotePlant
from myodrive.fitting.remote_protocol import PROTOCOL, TOKEN_ENV, RemotePlantError, load_token
from myodrive.fitting.remote_server import PlantServer, ServerLimits

__all__ = [
    "PROTOCOL",
    "TOKEN_ENV",
    "PlantServer",
    "RemotePlant",
    "RemotePlantError",
    "ServerLimits",
    "load_token",
]
