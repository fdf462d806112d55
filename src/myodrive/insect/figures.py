"""Figures like the insect paper's: Fig. 4 (the transform's signals), Fig. 5b/6b (animal vs
robot angle, first and best parameters) and Fig. 7 (depressor inlet duty against EMG and
angle); Fig. 5a/6a (error per evaluation) is :func:`myodrive.fitting.report.figure_search`.
Times are robot time [s] from the start of the scored (second) playing."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from myodrive.citations import cite
from myodrive.figure import subplots
from myodrive.fitting.objective import Scored
from myodrive.insect.data import TICKS_PER_SAMPLE, InsectData
from myodrive.recording import FloatArray


def _scored(data: InsectData, trace: FloatArray) -> FloatArray:
    """The part of a per-tick trace that belongs to the scored playing."""
    n = data.emg.n_samples
    return trace[trace.size - n :]


def _tick_time(data: InsectData) -> FloatArray:
    return np.arange(data.emg.n_samples) / data.control_rate_hz


def _sample_time(data: InsectData) -> FloatArray:
    return np.arange(data.angle.n_samples) / data.pwm_rate_hz


def _window(
    data: InsectData, evaluation: Scored, index: int, window_s: tuple[float, float]
) -> tuple[dict[str, FloatArray], FloatArray, np.ndarray, FloatArray, np.ndarray]:
    """Scored-playing traces of one evaluation, tick and sample times [s], and the masks
    selecting ``window_s``."""
    tr = {k: _scored(data, v[index]) for k, v in evaluation.trajectories.items()}
    t = _tick_time(data)
    ts = _sample_time(data)
    keep = (t >= window_s[0]) & (t < window_s[1])
    keep_s = (ts >= window_s[0]) & (ts < window_s[1])
    return tr, t, keep, ts, keep_s


def figure_transform(
    data: InsectData,
    evaluation: Scored,
    reference: FloatArray,
    out: Path,
    window_s: tuple[float, float] = (0.0, 4.0),
    index: int = 0,
) -> Path:
    """Fig. 4: EMG -> input pressure -> inlet duty -> actuator pressure -> joint angle."""
    tr, t, keep, ts, keep_s = _window(data, evaluation, index, window_s)
    fig, axes = subplots(5, 1, sharex=True, figsize=(10, 11))
    for i, muscle in enumerate(("levator", "depressor")):
        axes[0].plot(t[keep], data.emg.data[i, keep], lw=0.6, label=muscle)
        axes[1].plot(t[keep], tr[f"input_pressure_{muscle}_kpa"][keep], lw=0.6, label=muscle)
        axes[2].step(t[keep], tr[f"duty_{muscle}"][keep], lw=0.6, where="post", label=muscle)
        axes[3].plot(t[keep], tr[f"pressure_{muscle}_kpa"][keep], lw=0.9, label=muscle)
    axes[4].plot(ts[keep_s], reference[keep_s], "k", lw=1.2, label="animal (reference)")
    axes[4].plot(t[keep], tr["angle_measured_deg"][keep], lw=0.9, label="robot")
    labels = (
        "EMG [mV]",
        "input pressure [kPa]",
        "inlet duty [1]",
        "actuator\npressure [kPa]",
        "CTr angle [deg]",
    )
    for axis, label in zip(axes, labels, strict=True):
        axis.set_ylabel(label)
        axis.grid(alpha=0.3)
        axis.legend(loc="upper right", fontsize=7)
    axes[-1].set_xlabel("robot time [s] (scored playing)")
    fig.suptitle(f"EMG transformation (like Fig. 4 of {cite('rutter-insect')})")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    return out


def figure_angles(
    data: InsectData, reference: FloatArray, traces: dict[str, FloatArray], out: Path, title: str
) -> Path:
    """Fig. 5b / 6b: animal and robot angle over the scored playing, one line per trace."""
    fig, axis = subplots(figsize=(11, 4))
    axis.plot(_sample_time(data), reference, "k", lw=1.6, label="animal (reference)")
    for name, angle in traces.items():
        axis.plot(_tick_time(data), _scored(data, angle), lw=0.9, label=name)
    axis.set_xlabel("robot time [s] (scored playing)")
    axis.set_ylabel("CTr angle [deg]")
    axis.grid(alpha=0.3)
    axis.legend(fontsize=8)
    axis.set_title(title)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    return out


def figure_duty(
    data: InsectData,
    evaluation: Scored,
    reference: FloatArray,
    out: Path,
    window_s: tuple[float, float] = (4.5, 7.0),
    index: int = 0,
) -> Path:
    """Fig. 7: depressor inlet duty commands against the depressor EMG and the angles."""
    tr, t, keep, ts, keep_s = _window(data, evaluation, index, window_s)
    fig, axes = subplots(3, 1, sharex=True, figsize=(10, 7))
    axes[0].plot(t[keep], data.emg.data[1, keep], lw=0.6, color="C1")
    axes[0].set_ylabel("depressor\nEMG [mV]")
    axes[1].step(t[keep], tr["duty_depressor"][keep], where="post", lw=0.8, color="C3")
    axes[1].set_ylabel("depressor\ninlet duty [1]")
    axes[2].plot(ts[keep_s], reference[keep_s], "k", lw=1.2, label="animal")
    axes[2].plot(t[keep], tr["angle_measured_deg"][keep], lw=0.9, label="robot")
    axes[2].set_ylabel("CTr angle [deg]")
    axes[2].legend(fontsize=8)
    for axis in axes:
        axis.grid(alpha=0.3)
    axes[-1].set_xlabel("robot time [s] (scored playing)")
    fig.suptitle(
        f"Depressor inlet duty against EMG and angle (like Fig. 7 of {cite('rutter-insect')})"
    )
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    return out


def full_duty_share(data: InsectData, evaluation: Scored, index: int = 0) -> float:
    """Share of active PWM periods (any inlet duty > 0) whose duty reached 100 %, both
    muscles, scored playing: near 1 means "essentially one pulse per EMG spike"."""
    shares = []
    for muscle in ("levator", "depressor"):
        duty = _scored(data, evaluation.trajectories[f"duty_{muscle}"][index])
        periods = duty[: duty.size // TICKS_PER_SAMPLE * TICKS_PER_SAMPLE].reshape(
            -1, TICKS_PER_SAMPLE
        )
        active = periods.max(axis=1) > 0
        shares.append((periods[active].max(axis=1) >= 1.0 - 1e-12).sum() / max(active.sum(), 1))
    return float(np.mean(shares))
