"""The main job: build the default data, evaluate the hand-chosen start point, run a short
bounded search, and write the paper's figures and a summary.

The search here is :func:`placeholder_search`, a bounded random search around the start
point — a placeholder for the paper's extended SMD and the other optimisers, which belong
to the fitting module. It evaluates its candidates in batches through the batch kernel.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from myodrive.errors import ParameterError
from myodrive.insect import figures
from myodrive.insect.data import InsectData, default_data
from myodrive.insect.plant import SimulatedRobot
from myodrive.insect.transform import TransformKind
from myodrive.recording import FloatArray

DATASET = "cockroach-ctr"


@dataclass
class SearchResult:
    """Every evaluated vector and its error, in evaluation order."""

    vectors: list[FloatArray] = field(default_factory=list)
    errors: list[float] = field(default_factory=list)

    @property
    def best_index(self) -> int:
        """Index of the lowest error."""
        return int(np.argmin(self.errors))


def placeholder_search(
    plant: SimulatedRobot,
    start: FloatArray,
    budget: int = 480,
    batch: int = 48,
    seed: int = 0,
    progress: Callable[[int, int], None] | None = None,
) -> SearchResult:
    """Bounded random search (a placeholder for the real optimisers).

    Each batch samples ``batch`` points around the best point so far: every parameter is
    multiplied by exp(N(0, s^2)) (leak rates are perturbed additively), ``s`` shrinking
    from 0.5 to 0.1 over the budget, and clipped to the bounds. ``start`` is evaluated first.
    """
    if budget < 1 or batch < 1:
        raise ParameterError("budget and batch must be >= 1")
    rng = np.random.default_rng(seed)
    space = plant.space
    result = SearchResult()
    first = plant.evaluate(start)
    result.vectors.append(np.asarray(start, dtype=float))
    result.errors.append(float(first.errors[0]))
    multiplicative = np.array([p.unit != "1" for p in space.parameters])
    while len(result.errors) < budget:
        n = min(batch, budget - len(result.errors))
        fraction = len(result.errors) / budget
        scale = 0.5 - 0.4 * fraction
        best = result.vectors[result.best_index]
        steps = rng.normal(0.0, scale, size=(n, space.dimension))
        candidates = np.where(multiplicative, best * np.exp(steps), best + 0.4 * steps)
        candidates = np.clip(candidates, space.lower, space.upper)
        evaluation = plant.evaluate(candidates)
        result.vectors.extend(candidates)
        result.errors.extend(float(e) for e in evaluation.errors)
        if progress is not None:
            progress(len(result.errors), budget)
    return result


def summarise(
    plant: SimulatedRobot, result: SearchResult, seed: int, seconds: float, full_share: float
) -> dict[str, Any]:
    """The ``summary.json`` content."""
    best = result.vectors[result.best_index]
    error_best = result.errors[result.best_index]
    reference = plant.reference
    return {
        "dataset": DATASET,
        "reference": plant.reference_name,
        "transform": plant.space.kind,
        "optimizer": "placeholder random search",
        "evaluations": len(result.errors),
        "error_initial": result.errors[0],
        "error_best": error_best,
        "rms_deg_initial": float(np.sqrt(result.errors[0] / reference.size)),
        "rms_deg_best": float(np.sqrt(error_best / reference.size)),
        "reference_range_deg": float(np.ptp(reference)),
        "params_initial": plant.space.as_dict(result.vectors[0]),
        "params_best": plant.space.as_dict(best),
        "share_full_duty_periods_best": full_share,
        "noise": plant.noise,
        "seed": seed,
        "wall_time_s": seconds,
    }


def write_figures(
    data: InsectData,
    plant: SimulatedRobot,
    vectors: dict[str, FloatArray],
    out: Path,
    result: SearchResult | None = None,
) -> float:
    """Figures for the given named vectors (the last one is shown in Fig. 4 and 7);
    returns the share of full-duty PWM periods of the last one."""
    evaluation = plant.evaluate(
        np.vstack(list(vectors.values())), trajectories=True, seeds=np.arange(1, len(vectors) + 1)
    )
    last = len(vectors) - 1
    figures.figure_transform(data, evaluation, plant.reference, out / "transform.png", index=last)
    figures.figure_duty(data, evaluation, plant.reference, out / "duty_vs_emg.png", index=last)
    traces = {
        f"robot, {name} (rms {evaluation.rms_deg[i]:.1f} deg)": evaluation.trajectories[
            "angle_measured_deg"
        ][i]
        for i, name in enumerate(vectors)
    }
    figures.figure_angles(
        data,
        plant.reference,
        traces,
        out / "angles.png",
        f"animal vs robot, {plant.reference_name} reference",
    )
    if result is not None:
        figures.figure_search(
            result.errors,
            out / "search.png",
            title=f"placeholder search, {plant.reference_name} reference",
        )
    return figures.full_duty_share(data, evaluation, index=last)


def run_demo(
    out: Path,
    reference: str = "quarter",
    kind: TransformKind = "standard",
    seed: int = 0,
    budget: int = 480,
    noise: bool = True,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """The main job; writes figures and ``summary.json`` into ``out`` and returns the summary."""
    started = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    data = default_data()
    plant = SimulatedRobot(data, reference=reference, kind=kind, noise=noise, seed=seed)
    result = placeholder_search(
        plant, plant.space.initial, budget=budget, seed=seed, progress=progress
    )
    share = write_figures(
        data,
        plant,
        {"first": result.vectors[0], "best": result.vectors[result.best_index]},
        out,
        result,
    )
    summary = summarise(plant, result, seed, time.perf_counter() - started, share)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary


def run_simulate(
    out: Path, vector: FloatArray, reference: str, kind: TransformKind, noise: bool, seed: int = 0
) -> dict[str, Any]:
    """Evaluate one parameter set; figures and ``summary.json`` into ``out``."""
    started = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    data = default_data()
    plant = SimulatedRobot(data, reference=reference, kind=kind, noise=noise, seed=seed)
    result = SearchResult()
    evaluation = plant.evaluate(vector, seeds=[seed])
    result.vectors.append(plant.space.check(vector)[0])
    result.errors.append(float(evaluation.errors[0]))
    share = write_figures(data, plant, {"given": result.vectors[0]}, out)
    summary = summarise(plant, result, seed, time.perf_counter() - started, share)
    summary["optimizer"] = "none (one evaluation)"
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary
