"""The insect paper's optimisation run protocol (§II.E), durable and resumable.

1. a diagnostic run at the start point, recorded (trajectories);
2. 10 warm-up evaluations at the start point (no gradient);
3. the optimiser, until its budget (or, for SMD, ``iterations``) is used;
4. the diagnostic again, at the best point;
5. the data files: ``evaluations.csv`` (every evaluation, appended as it finishes),
   ``trajectories.h5`` (data, reference, first and best trajectories), ``summary.json``.

Evaluation i uses noise seed ``SeedSequence([seed, i])``, so a rerun that replays the log
(``resume``) asks the same points, re-evaluates nothing it already has, and ends with the
same result as an uninterrupted run.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from myodrive.errors import FileFormatError, ParameterError
from myodrive.fitting.base import Bounds
from myodrive.fitting.methods import OPTIMIZERS, make_optimizer
from myodrive.fitting.remote import RemotePlant
from myodrive.fitting.runlog import EvaluationLog, LoggedEvaluation
from myodrive.insect.data import InsectData, default_data, prepare
from myodrive.insect.figures import full_duty_share
from myodrive.insect.plant import SimulatedRobot
from myodrive.insect.source import load_animal
from myodrive.recording import FloatArray

BUILTIN = "cockroach-ctr"
WARMUP = 10
PAPER_ITERATIONS = 15
# settings a run may lack (added after runs were first saved; their defaults then apply)
OPTIONAL_SETTINGS = ("angle", "levator", "depressor")


@dataclass(frozen=True)
class FitSettings:
    """Everything that defines a run (saved as ``settings.json`` and checked on resume)."""

    reference: str = "quarter"
    transform: str = "standard"
    optimizer: str = "smd"
    budget: int = 220
    seed: int = 0
    noise: bool = True
    data: str = "cockroach-ctr"
    iterations: int = PAPER_ITERATIONS
    angle: str = ""
    levator: str = ""
    depressor: str = ""

    def check(self) -> None:
        """Refuse settings out of range, with the option named."""
        if self.reference not in ("full", "quarter"):
            raise ParameterError(f"reference must be full or quarter, got {self.reference!r}")
        if self.optimizer not in OPTIMIZERS:
            raise ParameterError(
                f"unknown optimizer {self.optimizer!r}; known: {sorted(OPTIMIZERS)}"
            )
        if self.budget < 1 or self.iterations < 1:
            raise ParameterError("budget and iterations must be >= 1")
        if self.data != BUILTIN and not Path(self.data).is_file():
            raise FileNotFoundError(f"--data {self.data}: neither {BUILTIN} nor a file")
        if self.angle and not Path(self.angle).is_file():
            raise FileNotFoundError(f"--angle {self.angle}: no such file")
        if self.data == BUILTIN and (self.angle or self.levator or self.depressor):
            raise ParameterError("--angle, --levator and --depressor need --data FILE")

    @classmethod
    def load(cls, path: Path) -> FitSettings:
        """The settings a run saved in ``path`` (``settings.json``), every field present and
        of its type, then :meth:`check`-ed.

        Raises
        ------
        FileFormatError
            The file is not valid UTF-8 JSON, not an object, lacks a field (other than
            those of :data:`OPTIONAL_SETTINGS`), has an unknown one, or a field of the wrong
            type.
        """
        try:
            raw = json.loads(path.read_text(encoding="utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise FileFormatError(path, f"not valid JSON ({exc})") from exc
        if not isinstance(raw, dict):
            raise FileFormatError(path, f"settings must be a JSON object, got {type(raw).__name__}")
        kinds = {f.name: type(getattr(cls(), f.name)) for f in fields(cls)}
        raw = {**{name: getattr(cls(), name) for name in OPTIONAL_SETTINGS}, **raw}
        missing = sorted(set(kinds) - set(raw))
        unknown = sorted(set(raw) - set(kinds))
        if missing or unknown:
            raise FileFormatError(path, f"settings missing {missing}, unknown {unknown}")
        for name, kind in kinds.items():
            value = raw[name]
            if type(value) is not kind:  # exact: JSON true is no integer, 3.0 no budget
                raise FileFormatError(
                    path, f"setting {name!r} must be {kind.__name__}, got {value!r}"
                )
        settings = cls(**raw)
        try:
            settings.check()
        except (ParameterError, FileNotFoundError) as exc:
            raise FileFormatError(path, str(exc)) from exc
        return settings


def load_data(settings: FitSettings) -> InsectData:
    """The built-in data, or the user's files (:func:`myodrive.insect.source.load_animal`:
    levator and depressor EMG by label, the angle from the same or another file, units
    converted) run through the paper's preprocessing."""
    if settings.data == BUILTIN:
        return default_data()
    emg, angle = load_animal(
        settings.data,
        settings.angle or None,
        levator=settings.levator or None,
        depressor=settings.depressor or None,
    )
    return prepare(emg, angle)


def step_maxima_differences(
    reference: FloatArray, robot: FloatArray, steps: int = 7
) -> list[float]:
    """|max(animal) - max(robot)| [deg] in each of ``steps`` equal parts of the scored
    playing (one step cycle each): how well the angle maxima are matched (the seed, §IV)."""
    parts = np.array_split(np.arange(reference.size), steps)
    return [float(abs(reference[i].max() - robot[i].max())) for i in parts]


def evaluation_seed(seed: int, index: int) -> int:
    """Noise seed of evaluation ``index`` of a run seeded ``seed``."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1, np.uint64)[0])


class _Runner:
    def __init__(
        self,
        out: Path,
        settings: FitSettings,
        data: InsectData,
        progress: Callable[[int, float], None] | None,
        remote: tuple[str, int] | None = None,
        token: bytes | None = None,
    ) -> None:
        self.settings = settings
        self.local = SimulatedRobot(
            data,
            reference=settings.reference,
            kind=settings.transform,  # type: ignore[arg-type]
            noise=settings.noise,
            seed=settings.seed,
        )
        self.plant: SimulatedRobot | RemotePlant = self.local
        if remote is not None:
            self.plant = RemotePlant(*remote, token=token)
            kind, reference = self.plant.space.kind, self.plant.reference_name
            if kind != settings.transform or reference != settings.reference:
                raise ParameterError(
                    f"the plant at {remote[0]}:{remote[1]} runs the {kind} transform on the "
                    f"{reference} reference; the run asks for {settings.transform} on "
                    f"{settings.reference}"
                )
        self.log = EvaluationLog(out / "evaluations.csv", self.plant.space.names)
        self.done = {row.index: row for row in self.log.read()}
        self.rows: list[LoggedEvaluation] = [self.done[i] for i in sorted(self.done)]
        self.progress = progress
        self.next_index = 0
        self.fresh = 0

    def evaluate(self, points: FloatArray, phase: str) -> FloatArray:
        """Errors of ``points`` as evaluations next_index...; logged ones are replayed."""
        batch = np.atleast_2d(points)
        indices = list(range(self.next_index, self.next_index + batch.shape[0]))
        self.next_index += batch.shape[0]
        errors = np.empty(batch.shape[0])
        todo = []
        for k, index in enumerate(indices):
            logged = self.done.get(index)
            if logged is not None:
                if (
                    not np.allclose(logged.params, batch[k], rtol=1e-12, atol=0)
                    or logged.phase != phase
                ):
                    raise FileFormatError(
                        self.log.path,
                        f"evaluation {index} in the log differs "
                        "from the replay: the run's settings or code changed",
                    )
                errors[k] = logged.error
            else:
                todo.append(k)
        if todo:
            seeds = np.array(
                [evaluation_seed(self.settings.seed, indices[k]) for k in todo], dtype=np.uint64
            )
            result = self.plant.evaluate(batch[todo], seeds=seeds)
            new = []
            for j, k in enumerate(todo):
                errors[k] = result.errors[j]
                row = LoggedEvaluation(
                    indices[k],
                    phase,
                    int(seeds[j]),
                    batch[k],
                    float(result.errors[j]),
                    float(result.rms_deg[j]),
                )
                new.append(row)
                self.done[row.index] = row
            self.log.append(new)
            self.rows.extend(new)
            self.fresh += len(new)
        if self.progress is not None:
            self.progress(self.next_index, min(r.error for r in self.rows))
        return errors


def run_fit(
    out: Path,
    settings: FitSettings,
    *,
    resume: bool = False,
    progress: Callable[[int, float], None] | None = None,
    remote: tuple[str, int] | None = None,
    token: bytes | None = None,
) -> dict[str, Any]:
    """Run (or, with ``resume``, continue) the protocol in folder ``out``; returns the summary.
    With ``remote`` = (host, port) every evaluation goes to a plant server there
    (:mod:`myodrive.fitting.remote`), authenticated with ``token`` when the server has one."""
    settings.check()
    out.mkdir(parents=True, exist_ok=True)
    saved = out / "settings.json"
    if resume:
        if not saved.exists():
            raise FileNotFoundError(f"{saved}: nothing to resume (no settings.json)")
        settings = FitSettings.load(saved)
    elif (out / "evaluations.csv").exists():
        raise FileFormatError(out, "holds a run already: pass --resume, or choose another --out")
    saved.write_text(json.dumps(asdict(settings), indent=2))
    started = time.perf_counter()
    data = load_data(settings)
    runner = _Runner(out, settings, data, progress, remote, token)
    space = runner.plant.space
    start = space.initial
    diag_seed = evaluation_seed(settings.seed, 0)
    runner.evaluate(start, "diagnostic")
    for _ in range(WARMUP):
        runner.evaluate(start, "warmup")
    options = {"max_iterations": settings.iterations} if settings.optimizer == "smd" else {}
    optimizer = make_optimizer(
        settings.optimizer,
        Bounds(space.lower, space.upper),
        start,
        settings.budget,
        settings.seed,
        **options,
    )
    while not optimizer.done:
        points = optimizer.ask()
        optimizer.tell(points, runner.evaluate(points, "search"))
    search_rows = [r for r in runner.rows if r.phase == "search"]
    best = min(search_rows + [r for r in runner.rows if r.phase == "warmup"], key=lambda r: r.error)
    final = runner.evaluate(best.params, "final")
    first_index = 0
    traces = runner.plant.evaluate(
        np.vstack([start, best.params]),
        trajectories=True,
        seeds=np.array([diag_seed, evaluation_seed(settings.seed, best.index)], dtype=np.uint64),
    )
    _write_trajectories(
        out / "trajectories.h5", data, runner.local, traces.trajectories, [first_index, best.index]
    )
    scored = traces.trajectories["angle_measured_deg"][1][-data.emg.n_samples :: 10]
    maxima = step_maxima_differences(runner.local.reference, scored)
    summary = {
        "optimizer": settings.optimizer,
        "transform": settings.transform,
        "reference": settings.reference,
        "dataset": settings.data,
        "evaluations": len(runner.rows),
        "evaluations_this_run": runner.fresh,
        "error_initial": runner.rows[0].error,
        "error_best": best.error,
        "error_final_diagnostic": float(final[0]),
        "rms_deg_initial": runner.rows[0].rms_deg,
        "rms_deg_best": best.rms_deg,
        "reference_range_deg": float(np.ptp(runner.local.reference)),
        "plant": f"remote {remote[0]}:{remote[1]}" if remote else "simulated",
        "best_index": best.index,
        "params_best": space.as_dict(best.params),
        "params_initial": space.as_dict(start),
        "restarts_at": [WARMUP + 1 + r for r in optimizer.restarts],
        "share_full_duty_periods_best": full_duty_share(data, traces, index=1),
        "step_maxima_diff_deg_best": maxima,
        "maxima_matched_within_3deg": int(sum(m <= 3.0 for m in maxima)),
        "seed": settings.seed,
        "noise": settings.noise,
        "wall_time_s": time.perf_counter() - started,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary


def _write_trajectories(
    path: Path,
    data: InsectData,
    plant: SimulatedRobot,
    traces: dict[str, FloatArray],
    indices: list[int],
) -> None:
    with h5py.File(path, "w") as handle:
        handle.attrs["control_rate_hz"] = data.control_rate_hz
        handle.attrs["reference"] = plant.reference_name
        handle.create_dataset("emg_mV", data=data.emg.data)
        handle.create_dataset("reference_deg", data=plant.reference)
        for name, row in (("first", 0), ("best", 1)):
            group = handle.create_group(name)
            group.attrs["evaluation"] = indices[row]
            for field, values in traces.items():
                group.create_dataset(field, data=values[row], compression="gzip")
