"""``myodrive calibrate`` and ``myodrive predict``: the myoprocessor on recordings."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.console import Console

from myodrive.errors import ParameterError

if TYPE_CHECKING:
    import numpy as np

console = Console(stderr=True)


def _muscle_settings(path: Path | None) -> dict[str, Any]:
    """MUSCLES.toml: ``muscles = ["VL", "BF", "GL"]``, optional ``[fixed.VL] A = ...``,
    ``lever_m``, ``knee_angle_deg`` and ``[trials]`` signs (+1 extension, -1 flexion)."""
    from myodrive.myo import validation

    settings: dict[str, Any] = {
        "muscles": list(validation.KNEE_MUSCLES),
        "fixed": {},
        "lever_m": validation.LEVER_M,
        "knee_angle_deg": 90.0,
        "trials": dict(validation.TRIAL_SIGN),
    }
    if path is not None:
        if not path.is_file():
            raise FileNotFoundError(f"{path}: no such muscles file")
        try:
            settings.update(tomllib.loads(path.read_text()))
        except tomllib.TOMLDecodeError as exc:
            raise ParameterError(f"{path}: not valid TOML ({exc})") from exc
    return settings


def calibrate(
    recording: Annotated[Path, typer.Argument(help="Workbook or file with force + EMG trials.")],
    out: Annotated[Path, typer.Option("--out", help="Calibration file (.json or .toml).")],
    muscles: Annotated[Path | None, typer.Option("--muscles", help="MUSCLES.toml.")] = None,
    trial: Annotated[list[str] | None, typer.Option("--trial", help="Trial(s) to use.")] = None,
) -> None:
    """Calibrate the myoprocessor (tables + bounded least squares) on isometric trials and
    write the calibration, per-trial scores and a figure beside it."""
    import numpy as np

    from myodrive import io
    from myodrive.io.labels import canonical_labels
    from myodrive.myo import validation
    from myodrive.myo.calibration import Myoprocessor

    settings = _muscle_settings(muscles)
    names = tuple(settings["muscles"])
    lever = float(settings["lever_m"])
    signs = {k: float(v) for k, v in settings["trials"].items()}
    wanted = [*names, "force"]
    trials = [
        canonical_labels(t, wanted) for t in io.read(recording) if not trial or t.name in trial
    ]
    if not any(t.name in signs for t in trials):
        raise ParameterError(f"{recording}: none of the trials {list(signs)} found")
    data = validation.prepare_trials(trials, names, lever, signs)
    angle = np.radians(float(settings["knee_angle_deg"]))
    fixed = settings.get("fixed", {})
    model = Myoprocessor(list(names), fixed=fixed)
    model.fit(data.envelopes, angle, data.torque)
    report = validation.validate(trials, names, lever, signs, fixed, float(angle))["tables"]
    predicted = model.predict(data.envelopes, angle)
    scores = {}
    for name in signs:
        inside = data.trial == name
        if inside.any():
            measured = data.torque[inside]
            scores[name] = {
                "r2": validation.r2(measured, predicted[inside]),
                "r2_cv": report[f"r2_cv_within_{name}"],
                "rmse_Nm": validation.rmse(measured, predicted[inside]),
            }
    scores["all"] = {  # the saved model's own scores; the CV refits with the same fixed values
        "r2": validation.r2(data.torque, predicted),
        "r2_cv": report["r2_cv"],
        "rmse_Nm": validation.rmse(data.torque, predicted),
    }
    model.save(
        out,
        {
            "trials": scores,
            "lever_m": lever,
            "knee_angle_deg": float(settings["knee_angle_deg"]),
            "source": str(recording),
        },
    )
    _figure(model, data, predicted, out.with_suffix(".png"))
    console.print(
        f"calibrated {model.muscles} on {model.n_table_entries_} table entries: "
        f"R^2 {scores['all']['r2']:.3f} (blocked CV {report['r2_cv']:.3f}); wrote {out}"
    )


def _figure(model: Any, data: Any, predicted: np.ndarray, path: Path) -> None:
    import numpy as np

    from myodrive.figure import subplots

    fig, axes = subplots(1, 2, figsize=(12, 4))
    x = np.linspace(0, 1, 101)
    for i, name in enumerate(model.muscles):
        force = model.forces(np.outer(np.ones(len(model.muscles)), x * model.s_max_[i]))[i]
        axes[0].plot(x, force, label=f"{name}: A={model.A_[i]:.2f}, f_max={model.f_max_[i]:.0f} N")
    axes[0].set_xlabel("activation s / s_max [1]")
    axes[0].set_ylabel("muscle force [N]")
    axes[0].legend(fontsize=8)
    t = np.arange(data.torque.size) / 100.0
    axes[1].plot(t, data.torque, "k", lw=1, label="measured (load cell)")
    axes[1].plot(t, predicted, lw=1, label="EMG-derived")
    axes[1].set_xlabel("time [s] (trials concatenated)")
    axes[1].set_ylabel("knee torque [N m]")
    axes[1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def predict(
    calibration: Annotated[Path, typer.Argument(help="Calibration file from calibrate.")],
    recording: Annotated[Path, typer.Argument(help="Recording with the calibrated EMG channels.")],
    out: Annotated[
        Path, typer.Option("--out", help="Output file (its extension picks the format).")
    ],
    knee_angle_deg: Annotated[
        float, typer.Option(help="Knee angle if the recording has none.")
    ] = 90.0,
) -> None:
    """Apply a calibration: EMG envelopes -> muscle forces -> knee torque, one recording per
    input recording that holds the calibrated channels (100 Hz)."""
    import numpy as np

    from myodrive import io
    from myodrive.io.labels import MissingChannelError, canonical_labels
    from myodrive.myo.calibration import Myoprocessor
    from myodrive.preprocess import Envelope, OffsetRemoval

    model = Myoprocessor.load(calibration)
    outputs = []
    recordings = [canonical_labels(rec, model.muscles) for rec in io.read(recording)]
    for rec in recordings:
        if not set(model.muscles) <= set(rec.labels):
            continue
        valid = min(
            [*rec.metadata.get("valid_samples", {}).values(), rec.n_samples]
        )  # a recording cut after loading keeps the loader's valid counts
        part = rec.samples(0, int(valid)).select(model.muscles)
        env = Envelope().offline(OffsetRemoval().offline(part))
        step = max(1, round(rec.fs / 100.0))
        torque = model.predict(env.data[:, ::step], np.radians(knee_angle_deg))
        outputs.append(
            rec.replace(
                data=torque,
                fs=rec.fs / step,
                labels=("knee_torque_emg",),
                units=("N m",),
                missing_allowed=False,
                metadata={**rec.metadata, "calibration": str(calibration)},
            )
        )
    if not outputs:
        held = {rec.name: list(rec.labels) for rec in recordings}
        raise MissingChannelError(
            f"{recording}: no recording holds all of the calibrated muscles {model.muscles}; "
            f"the file has {held}. Rename the channels"
        )
    io.write(outputs, out)
    console.print(f"wrote {len(outputs)} torque recording(s) to {out}")
