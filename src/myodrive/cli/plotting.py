"""Figures of recordings: channels stacked on a shared time axis, units on the axes."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from myodrive.figure import subplots
from myodrive.recording import Recording


def plot_recordings(recordings: Sequence[Recording], out: Path, title: str = "") -> Path:
    """Stack every channel of ``recordings`` (time [s] shared) and save to ``out``.

    The format follows the extension of ``out`` (PNG, PDF, SVG, ...).
    """
    rows = [(rec, i) for rec in recordings for i in range(rec.n_channels)]
    fig, axes = subplots(
        len(rows), 1, sharex=True, figsize=(10, 1.6 + 1.3 * len(rows)), squeeze=False
    )
    for axis, (rec, i) in zip(axes[:, 0], rows, strict=True):
        axis.plot(rec.times(), rec.data[i], linewidth=0.6)
        unit = rec.units[i] or "1"
        axis.set_ylabel(f"{rec.labels[i]}\n[{unit}]", rotation=0, ha="right", va="center")
        axis.text(
            0.995,
            0.92,
            f"{rec.name} @ {rec.fs:g} Hz",
            transform=axis.transAxes,
            ha="right",
            va="top",
            fontsize=7,
            color="0.4",
        )
        axis.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time [s]")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    return out
