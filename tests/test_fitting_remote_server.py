"""The plant server's defences: a token keeps strangers out, captured requests do not
replay, every malformed request gets an error and the server goes on, lines, idle time,
connections and stored answers are bounded, no client can poison another's answers, and a
small request is not held behind a big one."""

import json
import logging
import os
import socket
import threading
import time
import tracemalloc
from contextlib import contextmanager

import numpy as np
import pytest

from myodrive.fitting.remote import (
    TOKEN_ENV,
    PlantServer,
    RemotePlant,
    RemotePlantError,
    ServerLimits,
    load_token,
)
from myodrive.fitting.remote_protocol import frame, sign, unframe
from myodrive.insect.data import default_data
from myodrive.insect.plant import SimulatedRobot

TOKEN = b"correct horse battery staple"


@pytest.fixture(scope="module")
def plant():
    robot = SimulatedRobot(default_data(), reference="quarter")
    robot.evaluate(robot.space.initial, seeds=[0], trajectories=True)  # compiled before timing
    robot.evaluate(robot.space.initial, seeds=[0])
    return robot


@contextmanager
def serving(plant, token=TOKEN, host="127.0.0.1", **limits):
    server = PlantServer(plant, host, 0, token=token, limits=ServerLimits(**limits))
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        yield server
    finally:
        server.shutdown()
        server.server_close()


class Raw:
    """A hand-driven connection that signs its frames with ``token`` (or sends ``mac``)."""

    def __init__(self, server, token=TOKEN, timeout=60.0):
        self.sock = socket.create_connection(("127.0.0.1", server.address[1]), timeout=timeout)
        self.file = self.sock.makefile("rb")
        self.greeting = json.loads(self.file.readline())
        self.token, self.seq, self.client_nonce = token, 0, b""
        self.nonce = bytes.fromhex(self.greeting.get("nonce", ""))

    def line(self, payload, mac=None):
        self.seq += 1
        if mac is None:
            mac = sign(self.token, "request", self.nonce, self.client_nonce, self.seq, payload)
        return frame(mac, payload)

    def request(self, payload, mac=None):
        self.sock.sendall(self.line(payload, mac))
        return self.reply()

    def reply(self):
        line = self.file.readline()
        return json.loads(unframe(line.rstrip(b"\n"))[1]) if line else None

    def hello(self, client="tester"):
        nonce = os.urandom(16)
        reply = self.request(
            json.dumps({"op": "hello", "client": client, "nonce": nonce.hex()}).encode()
        )
        self.client_nonce = nonce
        return reply

    def evaluate(self, ident, vectors, seeds, **extra):
        request = {"op": "evaluate", "id": ident, "vectors": np.asarray(vectors).tolist()}
        return self.request(json.dumps({**request, "seeds": seeds, **extra}).encode())

    def close(self):
        self.file.close()
        self.sock.close()

    def closed(self):
        try:
            return self.file.readline() == b""
        except ConnectionResetError:
            return True


def test_a_token_keeps_strangers_out(plant):
    start = plant.space.initial[None]
    with serving(plant) as server:
        for token, mac in ((None, None), (b"not the token at all", None), (TOKEN, "0" * 64)):
            raw = Raw(server, token=token)
            assert raw.greeting["auth"] == "hmac-sha256"
            sent = json.dumps({"op": "hello", "client": "x", "nonce": "00" * 16}).encode()
            assert "not authenticated" in raw.request(sent, mac)["error"]
            assert raw.closed()
        bare = Raw(server)
        bare.sock.sendall(b'{"op": "hello"}\n')  # the unsigned format of old
        assert "not authenticated" in bare.reply()["error"]
        assert bare.closed()
        with pytest.raises(RemotePlantError, match="requires a token"):
            RemotePlant(*server.address, timeout_s=10)
        with pytest.raises(RemotePlantError, match="wrong MAC"):
            RemotePlant(*server.address, timeout_s=10, token=b"not the token at all")
        assert server.evaluations == 0
        client = RemotePlant(*server.address, timeout_s=10, token=TOKEN)
        got = client.evaluate(start, seeds=[4]).errors
        np.testing.assert_array_equal(got, plant.evaluate(start, seeds=[4]).errors)
        assert server.evaluations == 1
    with (
        serving(plant, token=None) as open_server,
        pytest.raises(RemotePlantError, match="does not authenticate"),
    ):
        RemotePlant(*open_server.address, timeout_s=10, token=TOKEN)


def test_a_captured_request_cannot_be_replayed(plant):
    with serving(plant) as server:
        first = Raw(server)
        first.hello()
        payload = json.dumps(
            {"op": "evaluate", "id": 1, "vectors": [plant.space.initial.tolist()], "seeds": [1]}
        ).encode()
        captured = first.line(payload)
        first.sock.sendall(captured)
        assert "errors" in first.reply()
        first.sock.sendall(captured)  # the same frame again on its own connection
        assert "not authenticated" in first.reply()["error"]
        other = Raw(server)
        other.hello()
        other.sock.sendall(captured)  # ... and on another one
        assert "not authenticated" in other.reply()["error"]
        assert other.closed()
        assert server.evaluations == 1


def test_serving_beyond_loopback_needs_a_token(plant, tmp_path, capsys, caplog, monkeypatch):
    from myodrive.cli.main import run

    with pytest.raises(RemotePlantError, match="without a token"):
        PlantServer(plant, "0.0.0.0", 0)
    monkeypatch.delenv(TOKEN_ENV, raising=False)
    with pytest.raises(SystemExit) as refused:
        run(["serve", "--host", "0.0.0.0", "--port", "0"])
    assert refused.value.code == 2 and "without a token" in capsys.readouterr().err
    short = tmp_path / "short"
    short.write_text("secret\n")
    with pytest.raises(SystemExit) as weak:
        run(["serve", "--token-file", str(short)])
    assert weak.value.code == 2 and "at least 16" in capsys.readouterr().err
    monkeypatch.setenv(TOKEN_ENV, TOKEN.decode() + "\n")
    assert load_token() == TOKEN
    with caplog.at_level(logging.WARNING), serving(plant, token=None):
        assert "without a token" in caplog.text
    with serving(plant, host="0.0.0.0") as server:
        client = RemotePlant("127.0.0.1", server.address[1], timeout_s=10, token=load_token())
        assert client.describe() == plant.describe()


@pytest.fixture(scope="module")
def shared(plant):
    with serving(plant, max_batch=32, max_trajectory_batch=2) as server:
        yield server


def good(plant):
    return {"id": 1, "vectors": [plant.space.initial.tolist()], "seeds": [1]}


def malformed(plant):
    """(name, payload) of requests the server must refuse with an error, after hello."""
    x = plant.space.initial.tolist()
    low = (plant.space.lower - 1).tolist()

    def evaluate(**change):
        return json.dumps({"op": "evaluate", **good(plant), **change}).encode()

    return [
        ("array", b"[1, 2]"),
        ("string", b'"evaluate"'),
        ("no op", b"{}"),
        ("unknown op", b'{"op": "reboot"}'),
        ("not utf-8", b'{"op": "\xff\xfe"}'),
        ("not json", b"{op: evaluate"),
        ("deep nesting", b"[" * 200_000),
        ("huge integer", b'{"op": "evaluate", "id": ' + b"9" * 5000 + b"}"),
        ("hello twice", b'{"op": "hello", "client": "a", "nonce": "' + b"0" * 32 + b'"}'),
        ("seed -1", evaluate(seeds=[-1])),
        ("seed 2^64", evaluate(seeds=[2**64])),
        ("seed 2^70", evaluate(seeds=[2**70])),
        ("seed float", evaluate(seeds=[1.5])),
        ("seed string", evaluate(seeds=["1"])),
        ("seed bool", evaluate(seeds=[True])),
        ("seeds too few", evaluate(seeds=[])),
        ("seeds missing", json.dumps({"op": "evaluate", "id": 1, "vectors": [x]}).encode()),
        ("id -1", evaluate(id=-1)),
        ("id 2^63", evaluate(id=2**63)),
        ("id string", evaluate(id="1")),
        ("NaN", evaluate().replace(str(x[0]).encode(), b"NaN", 1)),
        ("inf", evaluate().replace(str(x[0]).encode(), b"1e400", 1)),
        ("integer overflow", evaluate(vectors=[[10**400, *x[1:]]])),
        ("out of bounds", evaluate(vectors=[low])),
        ("short vector", evaluate(vectors=[x[:-1]])),
        ("flat vector", evaluate(vectors=x)),
        ("no vectors", evaluate(vectors=[])),
        ("vectors string", evaluate(vectors="x")),
        ("entry string", evaluate(vectors=[["1", *x[1:]]])),
        ("entry bool", evaluate(vectors=[[True, *x[1:]]])),
        ("batch too big", evaluate(vectors=[x] * 33, seeds=list(range(33)))),
        ("trajectories too big", evaluate(vectors=[x] * 3, seeds=[1, 2, 3], trajectories=True)),
        ("trajectories string", evaluate(trajectories="yes")),
        ("unknown field", evaluate(priority=1)),
    ]


@pytest.mark.parametrize("case", range(34))
def test_every_malformed_request_gets_an_error_and_the_server_goes_on(plant, shared, case):
    cases = malformed(plant)
    assert len(cases) == 34
    name, payload = cases[case]
    raw = Raw(shared)
    raw.hello(client=f"case {case}")
    before = shared.evaluations
    assert "error" in raw.request(payload), name
    reply = raw.evaluate(7, [plant.space.initial], [case])  # same connection, next request
    assert reply["errors"][0] == plant.evaluate(plant.space.initial, seeds=[case]).errors[0]
    assert shared.evaluations == before + 1
    raw.close()


def test_requests_out_of_order_get_errors(plant, shared):
    raw = Raw(shared)
    assert "hello before" in raw.evaluate(1, [plant.space.initial], [1])["error"]
    for hello in ({"op": "hello", "client": "a"}, {"op": "hello", "client": "", "nonce": "0"}):
        assert "error" in raw.request(json.dumps(hello).encode())
    assert "protocol" in raw.hello()


def test_an_oversize_line_is_refused_unread(plant):
    with serving(plant, max_line_bytes=2**20) as server:
        raw = Raw(server)
        raw.hello()
        replies = []

        def read():
            try:
                replies.append(raw.reply())
            except OSError:
                replies.append(None)

        reader = threading.Thread(target=read, daemon=True)
        reader.start()
        tracemalloc.start()
        sent, block = 0, b"1" * 2**20
        try:
            while sent < 50 * 2**20:
                raw.sock.sendall(block)
                sent += len(block)
        except OSError:
            pass
        reader.join(10)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        assert sent < 50 * 2**20  # the server stopped reading long before the end
        assert peak < 8 * 2**20, peak
        assert replies in ([None], []) or "longer than" in replies[0]["error"]
        fresh = Raw(server)
        fresh.hello()
        assert "errors" in fresh.evaluate(1, [plant.space.initial], [1])


def test_an_idle_or_half_sent_connection_is_dropped(plant):
    with serving(plant, read_timeout_s=0.5) as server:
        idle, half, drip = Raw(server), Raw(server), Raw(server)
        half.hello()
        half.sock.sendall(b'- {"op": "evaluate", "id"')
        started = time.monotonic()
        while time.monotonic() - started < 3:
            try:
                drip.sock.sendall(b" ")  # a byte now and then never completes a line
            except OSError:
                break
            time.sleep(0.05)
        assert time.monotonic() - started < 3
        for raw in (idle, half, drip):
            assert raw.closed()
        client = RemotePlant(*server.address, timeout_s=10, token=TOKEN)
        time.sleep(0.8)  # dropped while idle: the client reconnects by itself
        assert client.evaluate(plant.space.initial, seeds=[1]).errors[0] > 0
    with serving(plant, read_timeout_s=30, hello_timeout_s=0.3) as server:
        stranger = Raw(server)
        client = RemotePlant(*server.address, timeout_s=10, token=TOKEN)
        started = time.monotonic()
        assert stranger.closed()  # no hello: the slot is freed soon
        assert time.monotonic() - started < 3
        time.sleep(0.5)  # said hello: the longer timeout holds
        assert client.evaluate(plant.space.initial, seeds=[1]).errors[0] > 0
        assert server.evaluations == 1


def test_connections_are_capped(plant):
    with serving(plant, max_connections=2) as server:
        first, _second = Raw(server), Raw(server)
        assert "too many connections" in Raw(server).greeting["error"]
        first.close()
        deadline = time.monotonic() + 5
        while "error" in (latest := Raw(server)).greeting and time.monotonic() < deadline:
            time.sleep(0.05)
        assert "protocol" in latest.hello()


def test_no_client_can_poison_another_clients_answers(plant):
    start, low = plant.space.initial[None], plant.space.lower[None]
    with serving(plant) as server:
        victim = RemotePlant(*server.address, timeout_s=10, token=TOKEN)
        assert RemotePlant(*server.address, token=TOKEN).client != victim.client
        attacker = Raw(server)
        attacker.hello(client=victim.client)
        assert "errors" in attacker.evaluate(victim._next_id + 1, low, [99])
        with pytest.raises(RemotePlantError, match="another request"):  # never its answer
            victim.evaluate(start, seeds=[5])
        got = victim.evaluate(start, seeds=[5]).errors[0]  # the next id is the victim's own
        assert got == plant.evaluate(start, seeds=[5]).errors[0]
        raw = Raw(server)
        raw.hello()
        stored = raw.evaluate(7, start, [1])
        assert "another request" in raw.evaluate(7, start, [2])["error"]
        count = server.evaluations
        assert raw.evaluate(7, start, [1]) == stored  # the same request: the stored answer
        assert server.evaluations == count


def test_stored_answers_are_bounded_in_bytes(plant):
    start = plant.space.initial
    with serving(plant, cache_bytes=5 * 2**20, max_trajectory_batch=1) as server:
        raw = Raw(server)
        raw.hello()
        tracemalloc.start()
        before, _ = tracemalloc.get_traced_memory()
        for i in range(6):  # 2.8 MB of JSON each
            assert "angle_deg" in raw.evaluate(i, [start], [i], trajectories=True)["trajectories"]
            assert server.cached_bytes <= 5 * 2**20
        held, _ = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        assert held - before < 10 * 2**20, held - before
        count = server.evaluations
        raw.evaluate(5, [start], [5], trajectories=True)  # the newest is kept...
        assert server.evaluations == count
        raw.evaluate(0, [start], [0], trajectories=True)  # ... the oldest was evicted
        assert server.evaluations == count + 1


def test_a_small_request_is_not_held_behind_a_big_one(plant):
    rng = np.random.default_rng(0)
    space = plant.space
    big = space.lower + (space.upper - space.lower) * rng.random((3000, space.dimension))
    with serving(plant) as server:
        one = RemotePlant(*server.address, timeout_s=120, token=TOKEN)
        two = RemotePlant(*server.address, timeout_s=120, token=TOKEN)
        done = {}

        def run_big():
            one.evaluate(big, seeds=np.arange(3000))
            done["big"] = time.monotonic()

        counted = plant.evaluations
        worker = threading.Thread(target=run_big)
        began = time.monotonic()
        worker.start()
        while plant.evaluations == counted:  # the big batch has started
            time.sleep(0.001)
        asked = time.monotonic()
        two.evaluate(space.initial, seeds=[1])
        done["small"] = time.monotonic()
        worker.join()
        assert done["small"] < done["big"]
        assert done["small"] - asked < (done["big"] - began) / 3
        assert server.evaluations == 3001
