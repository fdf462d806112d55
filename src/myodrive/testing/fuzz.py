"""Fuzzing the readers: mutants of a seed file read in worker processes with a time limit.

Each case is a deterministic mutant (:mod:`myodrive.testing.mutations`) of one format's
seed file, read by :func:`myodrive.io.read`. An outcome is one of

- ``loaded``: the reader returned recordings;
- ``myodrive_error``: it raised a :class:`~myodrive.errors.MyodriveError` (or
  ``FileNotFoundError``, never expected here);
- ``other``: any other exception, with its type and where it was raised;
- ``crash``: the reading process died (a signal, such as SIGSEGV in a native library);
- ``hang``: no answer within the time limit (the process is killed).

Workers are forked processes, each with a bounded address space so that a huge allocation
raises MemoryError instead of exhausting the machine; a crashed or hung worker is
replaced and the remaining cases go on.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import random
import resource
import tempfile
import time
import traceback
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from pathlib import Path

from myodrive import io
from myodrive.errors import MyodriveError
from myodrive.testing.mutations import mutate, mutate_xlsx

TEXT_FORMATS = ("csv", "myo", "uci")
WORKER_MEMORY_BYTES = 3 * 1024**3


@dataclass(frozen=True)
class Seed:
    """A format's seed: the file's bytes and the name a mutant is written under."""

    format: str
    file_name: str
    data: bytes


@dataclass(frozen=True)
class Outcome:
    """Result of one case: ``kind`` (see the module doc), the mutation, a detail."""

    format: str
    case: int
    mutation: str
    kind: str
    detail: str = ""


def mutant(seed: Seed, case: int, salt: int = 0) -> tuple[str, bytes]:
    """Case number ``case`` of ``seed``: (mutation name, bytes); deterministic."""
    rng = random.Random(f"{seed.format}:{salt}:{case}")
    if seed.format == "xlsx":
        return mutate_xlsx(seed.data, rng)
    return mutate(seed.data, rng, text=seed.format in TEXT_FORMATS)


def read_case(seed: Seed, case: int, folder: Path, salt: int = 0) -> Outcome:
    """Write case ``case`` to ``folder`` and read it; the outcome (never raises)."""
    name, data = mutant(seed, case, salt)
    path = folder / seed.file_name
    path.write_bytes(data)
    try:
        io.read(path)
    except (MyodriveError, FileNotFoundError) as exc:
        return Outcome(seed.format, case, name, "myodrive_error", type(exc).__name__)
    except Exception as exc:
        frame = traceback.extract_tb(exc.__traceback__)[-1]
        where = f"{Path(frame.filename).name}:{frame.lineno}"
        text = " ".join(str(exc).split())[:100]
        return Outcome(seed.format, case, name, "other", f"{type(exc).__name__} @ {where}: {text}")
    finally:
        path.unlink(missing_ok=True)
    return Outcome(seed.format, case, name, "loaded")


def _worker(seeds: dict[str, Seed], connection: Connection, salt: int) -> None:
    resource.setrlimit(resource.RLIMIT_AS, (WORKER_MEMORY_BYTES, WORKER_MEMORY_BYTES))
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 1)
    os.dup2(null, 2)
    with tempfile.TemporaryDirectory(prefix="myodrive-fuzz-") as folder:
        while True:
            job = connection.recv()
            if job is None:
                return
            fmt, case = job
            connection.send(read_case(seeds[fmt], case, Path(folder), salt))


@dataclass
class _Slot:
    process: multiprocessing.process.BaseProcess
    connection: Connection
    job: tuple[str, int] | None = None
    started: float = 0.0


def run_cases(
    seeds: dict[str, Seed],
    jobs: Sequence[tuple[str, int]],
    *,
    workers: int = 2,
    timeout_s: float = 10.0,
    salt: int = 0,
) -> list[Outcome]:
    """Run ``jobs`` (format, case number) in ``workers`` processes; one outcome each."""
    context = multiprocessing.get_context("fork")
    pending = list(reversed(jobs))
    outcomes: list[Outcome] = []

    def start() -> _Slot:
        parent, child = context.Pipe()
        process = context.Process(target=_worker, args=(seeds, child, salt), daemon=True)
        process.start()
        child.close()
        return _Slot(process, parent)

    def feed(slot: _Slot) -> None:
        slot.job = pending.pop() if pending else None
        slot.started = time.monotonic()
        slot.connection.send(slot.job)

    def lost(slot: _Slot, kind: str, detail: str) -> _Slot:
        assert slot.job is not None
        fmt, case = slot.job
        outcomes.append(Outcome(fmt, case, mutant(seeds[fmt], case, salt)[0], kind, detail))
        slot.connection.close()
        fresh = start()
        feed(fresh)
        return fresh

    slots = [start() for _ in range(max(1, min(workers, len(jobs))))]
    for slot in slots:
        feed(slot)
    while any(slot.job is not None for slot in slots):
        busy = {slot.connection: i for i, slot in enumerate(slots) if slot.job is not None}
        for ready in wait(list(busy), timeout=0.2):
            i = busy[ready]  # type: ignore[index]
            slot = slots[i]
            try:
                outcomes.append(slot.connection.recv())
            except EOFError:
                slot.process.join(5)
                code = slot.process.exitcode
                signal_text = f"signal {-code}" if code is not None and code < 0 else f"exit {code}"
                slots[i] = lost(slot, "crash", signal_text)
                continue
            feed(slot)
        now = time.monotonic()
        for i, slot in enumerate(slots):
            if slot.job is not None and now - slot.started > timeout_s:
                slot.process.kill()
                slot.process.join(5)
                slots[i] = lost(slot, "hang", f"no answer in {timeout_s:g} s")
    for slot in slots:
        with contextlib.suppress(OSError):
            slot.connection.send(None)
        slot.process.join(5)
    return outcomes


def counts(outcomes: Sequence[Outcome]) -> dict[str, Counter[str]]:
    """Per format, the number of outcomes of each kind."""
    table: dict[str, Counter[str]] = {}
    for outcome in outcomes:
        table.setdefault(outcome.format, Counter())[outcome.kind] += 1
    return table
