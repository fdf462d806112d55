"""Calibration speed: 3 muscles from 60 s of envelopes at 1 kHz (the paper's table method),
beside the plain least-squares fit over all samples measured in the same run.

Run: ``python bench/bench_calibration.py [--repeats 5]``
"""

from __future__ import annotations

import argparse
import json
import time
from datetime import date

import numpy as np
from scipy import signal

from myodrive.myo.calibration import Myoprocessor
from myodrive.myo.force import emg_to_force
from myodrive.myo.geometry import DEFAULT_MUSCLES, moment_arm

MUSCLES = ("RF", "VL", "ST")


def subject(fs: float = 1000.0, seconds: float = 60.0, seed: int = 0):
    rng = np.random.default_rng(seed)
    n = round(fs * seconds)
    rows = []
    for _ in MUSCLES:
        levels, holds = rng.uniform(0, 1, 40), rng.integers(1000, 3000, 40)
        a = np.repeat(levels, holds)[:n]
        sos = signal.butter(2, 1.0, fs=fs, output="sos")
        rows.append(
            np.clip(signal.sosfiltfilt(sos, np.pad(a, (0, n - a.size), mode="edge")), 0, None)
        )
    s = np.vstack(rows)
    angle = np.radians(60.0)
    forces = emg_to_force(
        s,
        s.max(axis=1)[:, None],
        np.array([-2.0, 1.5, -1.2])[:, None],
        np.array([2500.0, 3500.0, 1800.0])[:, None],
    )
    arms = np.array([moment_arm(DEFAULT_MUSCLES[m], angle) for m in MUSCLES])[:, None]
    return s, angle, (arms * forces).sum(axis=0) + rng.standard_normal(n)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    s, angle, torque = subject()
    timings = {}
    for name, tables in (("tables", True), ("plain_all_samples", False)):
        runs = []
        for _ in range(args.repeats):
            start = time.perf_counter()
            Myoprocessor(list(MUSCLES), use_tables=tables).fit(s, angle, torque)
            runs.append(time.perf_counter() - start)
        timings[name] = float(np.median(runs))
    print(
        json.dumps(
            {"date": date.today().isoformat(), "samples": int(torque.size), "median_s": timings},
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
