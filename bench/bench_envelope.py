"""Streaming envelope throughput and memory against scipy's raw ``sosfilt``.

16 channels x 1 h at 2 kHz are generated chunk by chunk (never held whole), and each
chunk goes through (a) myodrive's streaming :class:`~myodrive.preprocess.Envelope`
(validation, rectification, 2nd-order Butterworth at 2 Hz with carried state) and
(b) ``scipy.signal.sosfilt`` with the same filter and carried ``zi`` and nothing else,
alternating which runs first. Throughput is samples (channels x time) per second of
processing time only; peak memory is traced (tracemalloc) in separate runs over 1 h and
over 6 min of data, to show it is set by the chunk, not by the recording's length.

Run: ``python bench/bench_envelope.py [--hours 1] [--chunk-s 1] [--json out.json]``
"""

from __future__ import annotations

import argparse
import json
import platform
import time
import tracemalloc
from datetime import date
from pathlib import Path

import numpy as np
import scipy
from scipy import signal

from myodrive.preprocess import Envelope, butter_sos

FS = 2000.0
N_CHANNELS = 16


def chunks(hours: float, chunk_s: float, seed: int = 7):
    """Chunks of synthetic EMG, (16, chunk) each, generated on the fly."""
    rng = np.random.default_rng(seed)
    size = round(chunk_s * FS)
    remaining = round(hours * 3600 * FS)
    while remaining > 0:
        n = min(size, remaining)
        yield 0.1 * rng.standard_normal((N_CHANNELS, n))
        remaining -= n


def throughput(hours: float, chunk_s: float) -> dict[str, float]:
    streamer = Envelope(cutoff_hz=2.0, order=2).streamer(FS, N_CHANNELS)
    sos = butter_sos(2, 2.0, FS, "low")
    zi = np.zeros((sos.shape[0], N_CHANNELS, 2))
    ours = baseline = 0.0
    total = 0
    checksum = 0.0
    for index, chunk in enumerate(chunks(hours, chunk_s)):
        order = ("ours", "scipy") if index % 2 == 0 else ("scipy", "ours")
        for which in order:
            start = time.perf_counter()
            if which == "ours":
                out = streamer.process(chunk)
                ours += time.perf_counter() - start
                checksum += float(out[0, -1])
            else:
                _, zi = signal.sosfilt(sos, chunk, axis=-1, zi=zi)
                baseline += time.perf_counter() - start
        total += chunk.size
    return {
        "samples": total,
        "ours_s": ours,
        "scipy_s": baseline,
        "ours_msamples_per_s": total / ours / 1e6,
        "scipy_msamples_per_s": total / baseline / 1e6,
        "ratio": baseline / ours,
        "checksum": checksum,
    }


def peak_memory_mib(hours: float, chunk_s: float) -> float:
    streamer = Envelope(cutoff_hz=2.0, order=2).streamer(FS, N_CHANNELS)
    generator = chunks(hours, chunk_s)
    tracemalloc.start()
    for chunk in generator:
        streamer.process(chunk)
        del chunk
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak / 2**20


def machine() -> str:
    model = platform.processor() or platform.machine()
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        for line in cpuinfo.read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    versions = f"numpy {np.__version__}; scipy {scipy.__version__}"
    return f"{model}; Python {platform.python_version()}; {versions}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hours", type=float, default=1.0)
    parser.add_argument("--chunk-s", type=float, default=1.0)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    speed = throughput(args.hours, args.chunk_s)
    memory_long = peak_memory_mib(args.hours, args.chunk_s)
    memory_short = peak_memory_mib(args.hours / 10, args.chunk_s)
    data_mib = N_CHANNELS * args.hours * 3600 * FS * 8 / 2**20
    result = {
        "date": date.today().isoformat(),
        "machine": machine(),
        "hours": args.hours,
        "chunk_s": args.chunk_s,
        **speed,
        "peak_mib_full": memory_long,
        "peak_mib_tenth": memory_short,
        "recording_mib": data_mib,
        "chunk_mib": N_CHANNELS * args.chunk_s * FS * 8 / 2**20,
    }
    print(json.dumps(result, indent=2))
    print(
        f"\nthroughput: myodrive {speed['ours_msamples_per_s']:.1f} MS/s, scipy sosfilt "
        f"{speed['scipy_msamples_per_s']:.1f} MS/s, ratio {speed['ratio']:.2f} (goal >= 0.8)\n"
        f"peak traced memory: {memory_long:.2f} MiB over {args.hours} h, {memory_short:.2f} MiB "
        f"over {args.hours / 10} h (the whole recording would be {data_mib:.0f} MiB)"
    )
    if args.json:
        args.json.write_text(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
