"""The remote plant over loopback: same numbers as local, timeouts, a dead peer, and no
evaluation lost or counted twice across a reconnect."""

import json
import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from myodrive.fitting.remote import (
    TOKEN_ENV,
    PlantServer,
    RemotePlant,
    RemotePlantError,
    load_token,
)
from myodrive.insect.data import default_data
from myodrive.insect.fit import FitSettings, run_fit
from myodrive.insect.plant import SimulatedRobot


@pytest.fixture(scope="module")
def plant():
    return SimulatedRobot(default_data(), reference="quarter")


@pytest.fixture
def server(plant):
    srv = PlantServer(plant, "127.0.0.1", 0)
    thread = threading.Thread(target=srv.serve_forever, daemon=True)
    thread.start()
    yield srv
    srv.shutdown()
    srv.server_close()


def test_remote_equals_local(plant, server):
    client = RemotePlant(*server.address, timeout_s=30)
    vectors = np.vstack([plant.space.initial, plant.space.initial * 0.8])
    seeds = np.array([11, 12], dtype=np.uint64)
    remote = client.evaluate(vectors, seeds=seeds)
    local = plant.evaluate(vectors, seeds=seeds)
    np.testing.assert_array_equal(remote.errors, local.errors)
    traces = client.evaluate(vectors[:1], seeds=seeds[:1], trajectories=True).trajectories
    np.testing.assert_array_equal(traces["angle_deg"], local_traces(plant, vectors[:1], seeds[:1]))
    assert server.evaluations == 3


def local_traces(plant, vectors, seeds):
    return plant.evaluate(vectors, seeds=seeds, trajectories=True).trajectories["angle_deg"]


def test_no_evaluation_lost_or_counted_twice_across_a_reconnect(plant, server, monkeypatch):
    from myodrive.fitting import remote_server

    answer, dropped = remote_server._Handler._answer, []

    def answer_then_lose_the_connection(handler, line):
        payload = answer(handler, line)
        if b'"evaluate"' in line and not dropped:  # computed and stored, then the line dies
            dropped.append(True)
            handler.sock.shutdown(socket.SHUT_RDWR)
        return payload

    monkeypatch.setattr(remote_server._Handler, "_answer", answer_then_lose_the_connection)
    client = RemotePlant(*server.address, timeout_s=30)
    result = client.evaluate(plant.space.initial, seeds=[5])
    assert dropped
    assert server.evaluations == 1  # the resent request got the stored answer
    assert result.errors[0] == plant.evaluate(plant.space.initial, seeds=[5]).errors[0]
    client.evaluate(plant.space.initial, seeds=[6])
    assert server.evaluations == 2


def test_timeout_and_dead_peer_give_clear_errors():
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(1)
    port = listener.getsockname()[1]
    accepted = []
    threading.Thread(target=lambda: accepted.append(listener.accept()), daemon=True).start()
    started = time.time()
    with pytest.raises(RemotePlantError, match=r"did not answer within 0\.3 s"):
        RemotePlant("127.0.0.1", port, timeout_s=0.3)  # connects, but nobody answers
    assert time.time() - started < 5
    listener.close()
    with pytest.raises(RemotePlantError, match="cannot reach the plant"):
        RemotePlant("127.0.0.1", port, timeout_s=0.3, retries=0)


def free_port():
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def test_the_plant_process_dies_mid_run(plant):
    port = free_port()
    process = subprocess.Popen(
        [sys.executable, "-m", "myodrive", "serve", "--port", str(port)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.time() + 60
        while True:
            try:
                client = RemotePlant("127.0.0.1", port, timeout_s=30, retries=1)
                break
            except RemotePlantError:
                if time.time() > deadline:
                    raise
                time.sleep(0.1)
        assert client.evaluate(plant.space.initial, seeds=[3]).errors[0] > 0
        process.send_signal(signal.SIGKILL)
        process.wait()
        with pytest.raises(RemotePlantError, match=r"lost the plant|cannot reach the plant"):
            client.evaluate(plant.space.initial, seeds=[4])
    finally:
        process.kill()


def test_fit_over_the_remote_plant_matches_a_local_fit(server, tmp_path):
    settings = FitSettings(reference="quarter", optimizer="cma", budget=16, seed=2)
    local = run_fit(tmp_path / "local", settings)
    remote = run_fit(tmp_path / "remote", settings, remote=server.address)
    assert remote["plant"].startswith("remote")
    for key in ("error_best", "params_best", "evaluations"):
        assert remote[key] == local[key], key
    wrong = FitSettings(reference="full", optimizer="cma", budget=4)
    with pytest.raises(Exception, match="reference 'quarter' there, 'full' here"):
        run_fit(tmp_path / "wrong", wrong, remote=server.address)


def test_fit_command_line_with_remote(server, tmp_path, capsys):
    from myodrive.cli.main import run

    host, port = server.address
    with pytest.raises(SystemExit) as done:
        run(
            [
                "fit",
                "--remote",
                f"{host}:{port}",
                "--optimizer",
                "tpe",
                "--budget",
                "16",
                "--out",
                str(tmp_path / "cli"),
                "--json",
            ]
        )
    assert done.value.code == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["plant"] == f"remote {host}:{port}" and summary["optimizer"] == "tpe"
    for bad, needle in (
        (["--remote", "nowhere"], "HOST:PORT"),
        (["--optimizer", "annealing"], "unknown optimizer"),
    ):
        with pytest.raises(SystemExit) as failed:
            run(["fit", "--out", str(tmp_path / "bad"), *bad])
        assert failed.value.code == 2 and needle in capsys.readouterr().err


def test_fit_command_line_with_a_token(plant, tmp_path, capsys, monkeypatch):
    from myodrive.cli.main import run

    token_file = tmp_path / "token"
    token_file.write_text("correct horse battery staple\n")
    srv = PlantServer(plant, "127.0.0.1", 0, token=load_token(token_file))
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    host, port = srv.address
    fit = ["fit", "--remote", f"{host}:{port}", "--optimizer", "random", "--budget", "4"]
    try:
        with pytest.raises(SystemExit) as done:
            run([*fit, "--token-file", str(token_file), "--out", str(tmp_path / "a"), "--json"])
        assert done.value.code == 0
        assert json.loads(capsys.readouterr().out)["evaluations"] == 16
        for token, needle in (
            ("a different token, as long", "wrong MAC"),
            (None, "requires a token"),
        ):
            if token is None:
                monkeypatch.delenv(TOKEN_ENV, raising=False)
            else:
                monkeypatch.setenv(TOKEN_ENV, token)
            with pytest.raises(SystemExit) as refused:
                run([*fit, "--out", str(tmp_path / needle)])
            assert refused.value.code == 2 and needle in capsys.readouterr().err
    finally:
        srv.shutdown()
        srv.server_close()
