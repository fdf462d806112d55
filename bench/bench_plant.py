"""Speed of the simulated Robot V value function (diagnostic + 2 x 13.5 s of data).

Measures, in one run on this machine:
- one evaluation through the batch kernel on one thread (median of repeats);
- batch throughput, parameter sets per second, on every core numba uses (median of
  repeats, and the range);
- the streaming runner (one compiled tick per Python call) on the same evaluation, the
  baseline measured in the same run, and its real-time factor (559 Hz ticks);
against the 48 s one evaluation took on the paper's robot.

Run: ``python bench/bench_plant.py [--batch 256] [--repeats 30] [--batch-repeats 9]
[--transform pulse] [--substeps 10] [--json out.json]``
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

from myodrive.insect.data import default_data
from myodrive.insect.plant import SimulatedRobot
from myodrive.insect.robot import RobotParams
from myodrive.insect.stream import RobotStream

PAPER_EVALUATION_S = 48.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=256)
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--batch-repeats", type=int, default=9)
    parser.add_argument("--transform", default="standard")
    parser.add_argument("--substeps", type=int, default=None, help="physics steps per tick")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    data = default_data()
    robot = RobotParams() if args.substeps is None else RobotParams(substeps=args.substeps)
    plant = SimulatedRobot(data, kind=args.transform, seed=1, robot=robot)
    start = plant.space.initial
    rng = np.random.default_rng(0)
    batch = np.clip(
        start * np.exp(rng.normal(0, 0.5, (args.batch, plant.space.dimension))),
        plant.space.lower,
        plant.space.upper,
    )
    plant.evaluate(batch[:9])  # compile (or load the cached compile)
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    single = []
    for _ in range(args.repeats):
        t = time.perf_counter()
        plant.evaluate(start)
        single.append(time.perf_counter() - t)
    numba.set_num_threads(threads)
    batches = []
    for _ in range(args.batch_repeats):
        t = time.perf_counter()
        plant.evaluate(batch)
        batches.append(time.perf_counter() - t)
    batch_s = float(np.median(batches))
    RobotStream(plant, start, seed=1).step(0.0, 0.0)  # compile the streaming entry point
    stream = RobotStream(plant, start, seed=1)
    t = time.perf_counter()
    stream.run_evaluation()
    stream_s = time.perf_counter() - t
    median = float(np.median(single))
    ticks = plant.n_ticks
    result = {
        "date": date.today().isoformat(),
        "machine": f"{platform.processor() or platform.machine()}, {threads} numba threads, "
        f"Python {platform.python_version()}, numba {numba.__version__}",
        "transform": args.transform,
        "ticks_per_evaluation": ticks,
        "substeps_per_tick": plant.robot.substeps,
        "single_evaluation_median_ms": 1e3 * median,
        "single_evaluation_p90_ms": 1e3 * float(np.percentile(single, 90)),
        "speedup_vs_paper_robot": PAPER_EVALUATION_S / median,
        "batch_size": args.batch,
        "batch_sets_per_s": args.batch / batch_s,
        "batch_sets_per_s_range": [args.batch / max(batches), args.batch / min(batches)],
        "stream_evaluation_s": stream_s,
        "stream_realtime_factor": (ticks / data.control_rate_hz) / stream_s,
        "batch_speedup_vs_stream": stream_s / (batch_s / args.batch),
    }
    print(json.dumps(result, indent=2))
    if args.json:
        args.json.write_text(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
