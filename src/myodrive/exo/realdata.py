"""The Dynamic Human Body Model on real recordings: the sitting leg-extension trials
(``sen``) of the UCI lower-limb data set (RF, BF, VM, ST EMG at 1 kHz, knee angle at 50 Hz).

Per file: the knee angle becomes flexion from the subject's rest posture (assumed hanging
at 90 deg; the goniometers' offsets and signs differ between subjects); the EMG becomes
the controller's causal envelope (offset removed, rectified, 2nd-order Butterworth at
2 Hz), sampled with the angle. The first half of the repetitions calibrates the
myoprocessor on the knee torque inverse dynamics gives for the measured motion (the
paper's table method); on the other half the DHBM predicts the angle 20 ms ([fleischer2006]'s
step) and 100 ms ahead from the current angle and speed and the EMG torque. Baselines in
the same run: holding the angle, and extrapolating it at constant speed.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from scipy.signal import savgol_filter

from myodrive.errors import RecordingError
from myodrive.exo.dhbm import OpenChain, predict_steps
from myodrive.io.folders import run_over_files
from myodrive.io.uci_lower_limb import load_uci_txt
from myodrive.myo.calibration import Myoprocessor
from myodrive.myo.validation import r2, rmse
from myodrive.preprocess import Envelope, OffsetRemoval
from myodrive.recording import FloatArray

MUSCLES = ("RF", "VM", "BF", "ST")
RATE_HZ = 50.0  # the goniometer's native rate; one DHBM step = 20 ms = one sample
HORIZONS = (1, 5)  # samples ahead: [fleischer2006]'s 20 ms, and 100 ms


def flexion_rad(angle_deg: FloatArray, fs: float) -> FloatArray:
    """Knee flexion [rad] from a goniometer reading [deg]: the first 0.5 s (sitting still)
    is the rest posture, taken as hanging (90 deg); extension is the direction of the
    largest excursion from it."""
    rest = float(np.median(angle_deg[: max(1, round(0.5 * fs))]))
    excursion = angle_deg - rest
    sign = np.sign(excursion[np.argmax(np.abs(excursion))]) or 1.0
    return np.asarray(np.radians(90.0 - sign * excursion))


def repetitions(flexion: FloatArray, fs: float) -> list[tuple[int, int]]:
    """(start, stop) samples of each extension: the knee more than 30 % of the largest
    excursion away from rest, for at least 0.3 s."""
    lift = np.pi / 2 - flexion
    active = lift > 0.3 * lift.max()
    edges = np.flatnonzero(np.diff(active.astype(int)))
    starts = [int(e) + 1 for e in edges if not active[e]]
    stops = [int(e) + 1 for e in edges if active[e]]
    if active[0]:
        starts.insert(0, 0)
    if active[-1]:
        stops.append(active.size)
    return [(a, b) for a, b in zip(starts, stops, strict=True) if b - a >= 0.3 * fs]


def evaluate_file(
    path: str | Path, model: OpenChain | None = None, figure: Path | None = None
) -> dict[str, Any]:
    """Calibrate on the first half of the repetitions, predict on the rest; RMSE [deg] and
    R^2 of the angle 20 and 100 ms ahead, and R^2 of its change, for the DHBM and the
    baselines; with ``figure``, a PNG of the held-out half."""
    recordings = {rec.name: rec for rec in load_uci_txt(path)}
    emg, angle = recordings["emg"], recordings["goniometer"]
    step = round(emg.fs / RATE_HZ)
    envelope = Envelope(cutoff_hz=2.0, order=2).causal(
        OffsetRemoval().offline(emg.select(list(MUSCLES)))
    )
    angle_step = round(angle.fs / RATE_HZ)
    theta = flexion_rad(angle.data[0, ::angle_step], RATE_HZ)
    env = envelope.data[:, ::step]
    n = min(theta.size, env.shape[1])
    theta, env = theta[:n], env[:, :n]
    if not (np.isfinite(theta).all() and np.isfinite(env).all()):
        raise RecordingError(f"{path}: NaN in the angle or EMG of a sen trial")
    reps = repetitions(theta, RATE_HZ)
    if len(reps) < 2:
        raise RecordingError(f"{path}: {len(reps)} repetition(s) found; need 2 or more")
    split = (reps[(len(reps) + 1) // 2 - 1][1] + reps[(len(reps) + 1) // 2][0]) // 2
    body = model or OpenChain.of()
    speed = savgol_filter(theta, 9, 3, deriv=1, delta=1 / RATE_HZ)
    accel = savgol_filter(theta, 9, 3, deriv=2, delta=1 / RATE_HZ)
    torque = body.inverse(theta, speed, accel)
    myo = Myoprocessor(list(MUSCLES)).fit(env[:, :split], theta[:split], torque[:split])
    test = slice(split, n)
    emg_torque = myo.predict(env[:, test], theta[test])
    result: dict[str, Any] = {
        "file": Path(path).name,
        "repetitions": len(reps),
        "calibration_repetitions": (len(reps) + 1) // 2,
        "torque_r2_calibration": float(myo.score(env[:, :split], theta[:split], torque[:split])),
        "torque_r2_test": r2(torque[test], emg_torque),
        "samples_sha1": recordings["emg"].metadata.get("samples_sha1"),
    }
    th = np.degrees(theta[test])
    curves = {}
    for ahead in HORIZONS:
        predicted = predict_steps(body, theta[test], emg_torque, RATE_HZ, ahead / RATE_HZ)
        curves[ahead] = np.degrees(predicted)
        target, now = th[1 + ahead :], th[1:-ahead]
        candidates = {
            "dhbm": np.degrees(predicted[1:-ahead]),
            "hold": now,
            "constant_speed": now + ahead * (now - th[: -ahead - 1]),
        }
        key = f"{round(1000 * ahead / RATE_HZ)}ms"
        result[key] = {
            name: {
                "rmse_deg": rmse(target, guess),
                "r2": r2(target, guess),
                "r2_change": r2(target - now, guess - now),
            }
            for name, guess in candidates.items()
        }
    if figure is not None:
        _figure(Path(path).name, th, curves, torque[test], emg_torque, figure)
    return result


def _figure(
    name: str,
    measured: FloatArray,
    predicted: dict[int, FloatArray],
    torque: FloatArray,
    emg_torque: FloatArray,
    path: Path,
) -> None:
    from myodrive.figure import subplots

    t = np.arange(measured.size) / RATE_HZ
    fig, (top, bottom) = subplots(2, 1, figsize=(9, 6), sharex=True)
    top.plot(t, measured, color="black", label="measured")
    ahead = max(predicted)
    shifted = np.full(measured.size, np.nan)
    shifted[ahead:] = predicted[ahead][:-ahead]
    top.plot(t, shifted, color="tab:green", label=f"DHBM, {round(1000 * ahead / RATE_HZ)} ms ahead")
    top.set_ylabel("knee flexion [deg]")
    top.legend(fontsize=8)
    bottom.plot(t, torque, color="black", label="inverse dynamics")
    bottom.plot(t, emg_torque, color="tab:red", label="myoprocessor (EMG)")
    bottom.set_ylabel("knee extension torque [N m]")
    bottom.set_xlabel("time in the held-out half [s]")
    bottom.legend(fontsize=8)
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    fig.suptitle(f"{name}: Dynamic Human Body Model on held-out repetitions")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


def evaluate_folder(folder: str | Path, figures: Path | None = None) -> dict[str, Any]:
    """:func:`evaluate_file` for every ``*sen.txt`` under ``folder``, each recording once
    (the data set holds some under two names), with a figure per file into ``figures``
    if given. A file that cannot be read or evaluated is skipped with its reason; the run
    finishes the rest.

    Returns
    -------
    dict
        ``files`` (one result per recording used), ``duplicates`` (files holding the same
        samples as one already used), ``skipped`` (file, reason, error type),
        ``files_used``, ``files_skipped`` and ``warnings`` (per file).
    """

    def one(path: Path) -> dict[str, Any]:
        figure = None if figures is None else figures / f"dhbm_{path.stem}.png"
        return evaluate_file(path, figure=figure)

    run = run_over_files(sorted(Path(folder).rglob("*sen.txt")), one)
    results, duplicates, seen = [], [], set()
    for path, result in run.results:
        digest = result["samples_sha1"]
        if digest is not None and digest in seen:
            duplicates.append(path.name)
            continue
        seen.add(digest)
        results.append(result)
    return {"files": results, "duplicates": duplicates, **run.summary()}
