"""``myodrive exo``: the knee orthosis experiment on the simulated wearer."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from myodrive.errors import ParameterError

console = Console(stderr=True)


def _faults(specs: list[str]) -> tuple:  # type: ignore[type-arg]
    from myodrive.exo.runner import Fault

    faults = []
    for spec in specs:
        kind, _, start = spec.partition("@")
        try:
            faults.append(Fault(kind, float(start)))
        except ValueError as exc:
            raise ParameterError(f"--fault {spec!r}: expected KIND@SECONDS ({exc})") from exc
    return tuple(faults)


def exo(
    out: Annotated[Path, typer.Option("--out", help="Folder for figures and summary.json.")],
    method: Annotated[
        str, typer.Option(help="dfc (Direct Force Control) or dhbm (Dynamic Human Body Model).")
    ] = "dfc",
    support: Annotated[float, typer.Option(help="Support level S_ampl, 0-2.")] = 1.0,
    task: Annotated[str, typer.Option(help="step (climb one step) or extension.")] = "step",
    calibration: Annotated[
        Path | None,
        typer.Option(help="Myoprocessor calibration (JSON/TOML) with RF, VL, ST [mV]."),
    ] = None,
    seed: Annotated[int, typer.Option(help="Seed of EMG and sensor noise.")] = 0,
    duration: Annotated[float, typer.Option(help="Simulated time [s].")] = 3.5,
    fault: Annotated[
        list[str] | None,
        typer.Option(help="Inject a sensor fault KIND@SECONDS (force-nan, force-stale, ...)."),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the summary as JSON.")] = False,
) -> None:
    """The exoskeleton paper's knee orthosis: the task at the given support under Direct
    Force Control or the Dynamic Human Body Model, beside the same task unsupported, on the
    simulated wearer and orthosis; writes summary.json, trajectories.csv and fig5.png."""
    from myodrive.exo.experiment import load_calibration, run_experiment

    if task not in ("step", "extension"):
        raise ParameterError(f"--task must be step or extension, got {task!r}")
    calib = load_calibration(calibration) if calibration is not None else None
    summary = run_experiment(
        out,
        method=method,
        task=task,
        support=support,
        calibration=calib,
        seed=seed,
        duration_s=duration,
        faults=_faults(fault or []),
    )
    if as_json:
        print(json.dumps(summary))
        return
    console.print(
        f"{task}, {method}, support {support:.2f}: peak EMG torque "
        f"{summary['peak_emg_torque_Nm']:.1f} N m (unsupported "
        f"{summary['unsupported']['peak_emg_torque_Nm']:.1f}), peak actuator torque "
        f"{summary['peak_actuator_torque_Nm']:.1f} N m, knee rms error "
        f"{summary['rms_tracking_error_deg']:.2f} deg, {summary['safety_events']} safety event(s)"
    )
    console.print(f"figure and summary.json in {out}")


def dhbm_validate(
    folder: Annotated[Path, typer.Argument(help="The UCI lower-limb data folder.")],
    out: Annotated[Path | None, typer.Option("--out", help="Write the results as JSON.")] = None,
    figures: Annotated[
        Path | None, typer.Option("--figures", help="Folder for a figure per file.")
    ] = None,
) -> int:
    """The Dynamic Human Body Model on the UCI sitting leg-extension trials: calibrate on
    the first half of each file's repetitions, predict the knee angle 20 and 100 ms ahead
    on the rest; RMSE and R^2 against holding the angle and constant-speed extrapolation.

    A file that cannot be read or evaluated is skipped and listed with its reason (also in
    the JSON's "skipped"); the exit code is then 3 (0: every file used, 2: an error)."""
    from rich.table import Table

    from myodrive.exo.realdata import evaluate_folder
    from myodrive.io.folders import EXIT_SKIPPED

    if not folder.is_dir():
        raise FileNotFoundError(f"{folder}: no such folder")
    run = evaluate_folder(folder, figures)
    if not run["files"] and not run["skipped"]:
        raise ParameterError(f"{folder}: no *sen.txt files")
    table = Table(
        "file", "horizon", "DHBM rmse [deg]", "hold", "constant speed", "DHBM R^2 of change"
    )
    for r in run["files"]:
        for horizon in ("20ms", "100ms"):
            h = r[horizon]
            table.add_row(
                r["file"],
                horizon,
                f"{h['dhbm']['rmse_deg']:.2f}",
                f"{h['hold']['rmse_deg']:.2f}",
                f"{h['constant_speed']['rmse_deg']:.2f}",
                f"{h['dhbm']['r2_change']:.2f}",
            )
    Console().print(table)
    if run["duplicates"]:
        console.print(f"same samples as a file above, counted once: {run['duplicates']}")
    for skipped in run["skipped"]:
        console.print(f"skipped {skipped['file']}: {skipped['reason']}")
    console.print(f"{run['files_used']} file(s) used, {run['files_skipped']} skipped")
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(run, indent=2))
        console.print(f"wrote {out}")
    return EXIT_SKIPPED if run["skipped"] else 0
