"""Fuzz the readers: mutants of a seed file per format, each read in a worker process.

Counts per format how many mutants loaded, raised a MyodriveError, raised another
exception (a bug: type and where), crashed the reading process, or hung (no answer
within --timeout seconds). Seeds come from the real recordings of the shared data folder
(``$MYODRIVE_DATA``, else ``../shared/data`` beside the project).

Reproduce: ``nice python bench/fuzz_formats.py --cases 10000 --format all``
"""

from __future__ import annotations

import argparse
import os
import time
from collections import Counter
from pathlib import Path

from myodrive.testing.fuzz import Outcome, counts, run_cases
from myodrive.testing.seeds import FORMATS, make_seed

KINDS = ("loaded", "myodrive_error", "other", "crash", "hang")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=10_000, help="mutants per format")
    parser.add_argument("--format", default="all", choices=(*FORMATS, "all"))
    parser.add_argument("--workers", type=int, default=2, help="reading processes")
    parser.add_argument("--timeout", type=float, default=10.0, help="seconds per case")
    parser.add_argument("--salt", type=int, default=0, help="changes every mutant")
    default_data = Path(__file__).resolve().parents[1].parent / "shared" / "data"
    parser.add_argument(
        "--data", type=Path, default=Path(os.environ.get("MYODRIVE_DATA", default_data))
    )
    args = parser.parse_args()
    formats = FORMATS if args.format == "all" else (args.format,)
    seeds = {fmt: make_seed(fmt, args.data) for fmt in formats}
    jobs = [(fmt, case) for fmt in formats for case in range(args.cases)]
    started = time.monotonic()
    outcomes = run_cases(seeds, jobs, workers=args.workers, timeout_s=args.timeout, salt=args.salt)
    elapsed = time.monotonic() - started
    table = counts(outcomes)
    print(f"{len(jobs)} cases in {elapsed:.0f} s ({args.workers} workers)")
    print("| format | " + " | ".join(KINDS) + " |")
    print("|---|" + "---|" * len(KINDS))
    for fmt in formats:
        row = table.get(fmt, Counter())
        print(f"| {fmt} | " + " | ".join(str(row[kind]) for kind in KINDS) + " |")
    _examples([o for o in outcomes if o.kind in ("other", "crash", "hang")])


def _examples(bad: list[Outcome]) -> None:
    """The commonest failures, each with one case that reproduces it."""
    groups: Counter[tuple[str, str, str]] = Counter()
    first: dict[tuple[str, str, str], Outcome] = {}
    for outcome in bad:
        key = (outcome.format, outcome.kind, outcome.detail.split(":")[0])
        groups[key] += 1
        first.setdefault(key, outcome)
    for key, number in groups.most_common(30):
        example = first[key]
        print(
            f"{number:6d} {key[0]} {key[1]} {key[2]}  e.g. case {example.case} "
            f"({example.mutation}): {example.detail}"
        )


if __name__ == "__main__":
    main()
