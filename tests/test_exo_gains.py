"""The knee orthosis's DFC gains as a fitting objective: every parameter acts, the error is
what it says, and a run goes end to end (fit, crash, resume, remote plant, report)."""

import json
import threading

import numpy as np
import pytest

from myodrive.cli.main import run
from myodrive.exo.gains import GainSettings, KneeGains
from myodrive.exo.params import ControlParams
from myodrive.exo.runner import Setup, simulate
from myodrive.fitting.remote import PlantServer

DURATION = 1.5


@pytest.fixture(scope="module")
def knee():
    return KneeGains(duration_s=DURATION)


def test_every_parameter_acts(knee):
    for column, name in enumerate(knee.names):
        points = np.tile(knee.start, (3, 1))
        points[:, column] = [knee.lower[column], knee.start[column], knee.upper[column]]
        errors = knee.evaluate(points, seeds=[7, 7, 7]).errors
        assert errors.max() > 1.5 * errors.min(), (name, errors)


def test_the_error_is_the_mean_squared_torque_tracking_error(knee):
    point, seed = np.array([0.004, 0.03]), 11
    result = knee.evaluate(point, seeds=[seed], trajectories=True)
    control = ControlParams(torque_loop_s=0.004, speed_filter_s=0.03)
    direct = simulate(
        Setup(task="step", support=1.0, method="dfc", control=control, duration_s=1.5, seed=seed)
    )
    tracking = direct["actuator_torque_nm"] - direct["support_torque_nm"]
    assert result.errors[0] == np.mean(tracking**2)
    assert result.extras["rms_tracking_nm"][0] == np.sqrt(np.mean(tracking**2))
    angle = direct["knee_flexion_deg"] - direct["intended_flexion_deg"]
    assert result.extras["rms_angle_error_deg"][0] == np.sqrt(np.mean(angle**2))
    assert result.trajectories["support_torque_nm"].shape == (1, 1500)
    again = knee.evaluate(np.vstack([point, point]), seeds=[seed, seed + 1]).errors
    assert again[0] == result.errors[0] != again[1]  # the seed sets the run's noise
    assert knee.describe() == {
        "objective": "exo-dfc",
        "task": "step",
        "support": 1.0,
        "duration_s": 1.5,
    }


def fit_gains(out, *options):
    with pytest.raises(SystemExit) as done:
        run(
            [
                "fit-gains",
                "--out",
                str(out),
                "--duration",
                str(DURATION),
                "--budget",
                "30",
                "--seed",
                "2",
                "--json",
                *options,
            ]
        )
    assert done.value.code == 0


@pytest.fixture(scope="module")
def whole(tmp_path_factory, knee):
    out = tmp_path_factory.mktemp("gains") / "whole"
    fit_gains(out)
    return out, json.loads((out / "summary.json").read_text())


def test_a_gains_fit_improves_the_tracking(whole, knee):
    out, summary = whole
    assert summary["evaluations"] == 1 + 10 + 30 + 1
    assert summary["optimizer"] == "cma" and summary["objective"] == knee.describe()
    assert summary["error_best"] < 0.5 * summary["error_initial"]
    assert summary["rms_tracking_nm_best"] == pytest.approx(np.sqrt(summary["error_best"]))
    best = np.array([summary["params_best"][name] for name in knee.names])
    assert np.all((knee.lower <= best) & (best <= knee.upper))
    logged = knee.evaluate(best, seeds=[logged_seed(out, summary["best_index"])]).errors[0]
    assert logged == summary["error_best"]  # the log replays exactly
    header = (out / "evaluations.csv").read_text().splitlines()[0]
    assert header == (
        "index,phase,seed,torque_loop_s,speed_filter_s,error_n2m2,rms_tracking_nm,"
        "rms_angle_error_deg,crc32"
    )
    assert GainSettings.load(out / "settings.json") == GainSettings(
        budget=30, seed=2, duration_s=DURATION
    )


def logged_seed(out, index):
    line = (out / "evaluations.csv").read_text().splitlines()[1 + index]
    return int(line.split(",")[2])


def test_a_crashed_gains_fit_resumes_to_the_same_result(whole, tmp_path):
    _, summary = whole
    out = tmp_path / "crashed"
    fit_gains(out)
    log = out / "evaluations.csv"
    lines = log.read_text().splitlines(keepends=True)
    log.write_text("".join(lines[:21]) + lines[21][:30])  # 20 evaluations and a cut line
    (out / "summary.json").unlink()
    fit_gains(out, "--resume")
    resumed = json.loads((out / "summary.json").read_text())
    assert resumed["evaluations_this_run"] == summary["evaluations"] - 20
    for key in ("error_best", "params_best", "best_index", "evaluations", "error_initial"):
        assert resumed[key] == summary[key], key


def test_a_gains_fit_over_the_plant_server_matches(whole, knee, tmp_path, capsys):
    _, summary = whole
    server = PlantServer(knee, "127.0.0.1", 0)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    host, port = server.address
    try:
        fit_gains(tmp_path / "remote", "--remote", f"{host}:{port}")
        remote = json.loads((tmp_path / "remote" / "summary.json").read_text())
        for key in ("error_best", "params_best", "best_index", "rms_angle_error_deg_best"):
            assert remote[key] == summary[key], key
        with pytest.raises(SystemExit) as refused:
            run(["fit-gains", "--out", str(tmp_path / "x"), "--remote", f"{host}:{port}"])
        assert refused.value.code == 2
        assert "duration_s 1.5 there, 2.0 here" in capsys.readouterr().err
    finally:
        server.shutdown()
        server.server_close()


def test_report_of_a_gains_run(whole, capsys):
    out, _ = whole
    for figure in out.glob("*.png"):
        figure.unlink()
    with pytest.raises(SystemExit) as done:
        run(["report", str(out)])
    assert done.value.code == 0
    assert {p.name for p in out.glob("*.png")} == {"search.png", "tracking.png"}
    assert capsys.readouterr().err.count("wrote") == 2
