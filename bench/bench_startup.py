"""Start-up time of the command line, measured as whole processes.

Each command runs ``--runs`` times in a fresh interpreter (wall time from spawn to exit,
output discarded), interleaved with the in-run baselines: a bare ``python -c pass`` and
``python -c "import numpy"`` (the floor for any command that reads samples). Reported:
median and range per command.

Run: ``python bench/bench_startup.py [--runs 15] [--file PATH] [--json out.json]``
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from datetime import date
from pathlib import Path


def _small_csv() -> Path:
    """A 1 s, 2-channel myodrive CSV (the ``info FILE`` case without a long parse)."""
    path = Path(tempfile.mkdtemp()) / "small.csv"
    rows = "\n".join(f"{k / 1000},{k % 7 * 0.01},{k % 5 * 0.02}" for k in range(1000))
    path.write_text(f"# fs_hz = 1000.0\ntime_s,RF [mV],BF [mV]\n{rows}\n")
    return path


def _time(command: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--runs", type=int, default=15)
    parser.add_argument("--file", type=Path, help="a recording for 'info FILE' as well")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    python = sys.executable
    cli = [python, "-m", "myodrive"]
    commands = {
        "python -c pass (baseline)": [python, "-c", "pass"],
        "python -c 'import numpy' (baseline)": [python, "-c", "import numpy"],
        "myodrive --help": [*cli, "--help"],
        "myodrive info small.csv": [*cli, "info", str(_small_csv())],
    }
    if args.file is not None:
        commands[f"myodrive info {args.file.name}"] = [*cli, "info", str(args.file)]
    times: dict[str, list[float]] = {name: [] for name in commands}
    for command in commands.values():
        _time(command)  # warm the file cache
    for _ in range(args.runs):
        for name, command in commands.items():
            times[name].append(_time(command))
    rows = {
        name: {
            "median_s": statistics.median(t),
            "min_s": min(t),
            "max_s": max(t),
        }
        for name, t in times.items()
    }
    for name, row in rows.items():
        print(
            f"{name:45s} median {row['median_s']:.3f} s  "
            f"(range {row['min_s']:.3f}-{row['max_s']:.3f})"
        )
    if args.json is not None:
        args.json.write_text(
            json.dumps(
                {
                    "date": date.today().isoformat(),
                    "machine": platform.processor() or platform.machine(),
                    "python": platform.python_version(),
                    "runs": args.runs,
                    "results": rows,
                },
                indent=2,
            )
        )


if __name__ == "__main__":
    main()
