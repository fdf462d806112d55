"""Speed of the 1 kHz orthosis loop (wearer's EMG, envelope, myoprocessor, controller:
Direct Force Control or the 100 Hz body model with its 1 kHz position loop, safety layer,
orthosis and knee physics at 5 kHz).

Measures, in one run on this machine, the streaming runner (one compiled tick per Python
call, as a real-time controller would run) and, as the in-run baseline, the batch runner
(the whole run in one compiled call), each as a real-time factor (simulated seconds per
wall-clock second; median of repeats).

Run: ``python bench/bench_exo.py [--method dfc|dhbm] [--seconds 3.5] [--repeats 7]
[--json out.json]``
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from datetime import date
from pathlib import Path

import numba
import numpy as np

from myodrive.exo.runner import Setup, Stream, simulate


def _stream(setup: Setup) -> float:
    stream = Stream(setup)
    start = time.perf_counter()
    for _ in range(setup.n_ticks):
        stream.step()
    return time.perf_counter() - start


def _batch(setup: Setup) -> float:
    start = time.perf_counter()
    simulate(setup)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.5)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--method", default="dfc", choices=["dfc", "dhbm"])
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    setup = Setup(task="step", support=1.0, method=args.method, duration_s=args.seconds)
    _batch(setup), _stream(Setup(task="step", duration_s=0.01))  # compile or load the cache
    stream_s = float(np.median([_stream(setup) for _ in range(args.repeats)]))
    batch_s = float(np.median([_batch(setup) for _ in range(args.repeats)]))
    result = {
        "date": date.today().isoformat(),
        "machine": f"{platform.processor() or platform.machine()}, Python "
        f"{platform.python_version()}, numba {numba.__version__}",
        "method": args.method,
        "simulated_s": args.seconds,
        "ticks": setup.n_ticks,
        "stream_realtime_factor": args.seconds / stream_s,
        "stream_us_per_tick": 1e6 * stream_s / setup.n_ticks,
        "batch_realtime_factor": args.seconds / batch_s,
        "batch_us_per_tick": 1e6 * batch_s / setup.n_ticks,
    }
    print(json.dumps(result, indent=2))
    if args.json:
        args.json.write_text(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
