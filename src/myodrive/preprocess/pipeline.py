"""A pipeline: a list of steps applied in order, offline or causally, written in TOML.

Example ``emg.toml``::

    [[steps]]
    kind = "offset"

    [[steps]]
    kind = "bandpass"
    low_hz = 20.0
    high_hz = 450.0
    order = 4

    [[steps]]
    kind = "envelope"
    cutoff_hz = 2.0
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Annotated, Literal

import tomli_w
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from myodrive.errors import ParameterError
from myodrive.preprocess.amplitude import MovingWindow, Normalise, OffsetRemoval, Rectify
from myodrive.preprocess.base import Streamer
from myodrive.preprocess.cycles import TrimCycles
from myodrive.preprocess.filters import Bandpass, Envelope, Highpass, Lowpass, LowpassSpec, Notch
from myodrive.preprocess.rates import Resample, TimeScale
from myodrive.preprocess.spikes import SpikeGate
from myodrive.recording import FloatArray, Recording

AnyStep = Annotated[
    OffsetRemoval
    | Bandpass
    | Highpass
    | Lowpass
    | LowpassSpec
    | Notch
    | Rectify
    | Envelope
    | MovingWindow
    | Normalise
    | Resample
    | TimeScale
    | TrimCycles
    | SpikeGate,
    Field(discriminator="kind"),
]
Mode = Literal["offline", "causal"]


class ChainStreamer(Streamer):
    """Streamers in series; each one's output rate feeds the next."""

    def __init__(self, parts: list[Streamer], fs: float, n_channels: int) -> None:
        super().__init__(fs, n_channels, parts[-1].fs_out if parts else fs)
        self.parts = parts

    def _process(self, block: FloatArray) -> FloatArray:
        for part in self.parts:
            block = part.process(block)
        return block


class Pipeline(BaseModel):
    """Steps applied in order; ``mode="offline"`` (zero-phase) or ``"causal"``."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    steps: list[AnyStep] = Field(default_factory=list)

    def apply(self, rec: Recording, mode: Mode = "offline") -> Recording:
        """Run every step on ``rec`` in the given mode."""
        if mode not in ("offline", "causal"):
            raise ParameterError(f"mode must be 'offline' or 'causal', got {mode!r}")
        for step in self.steps:
            rec = step.offline(rec) if mode == "offline" else step.causal(rec)
        return rec

    def streamer(self, fs: float, n_channels: int) -> ChainStreamer:
        """A stateful streamer for input at ``fs`` [Hz] with ``n_channels`` channels."""
        parts: list[Streamer] = []
        rate = fs
        for step in self.steps:
            part = step.streamer(rate, n_channels)
            parts.append(part)
            rate = part.fs_out
        return ChainStreamer(parts, fs, n_channels)

    @classmethod
    def from_toml(cls, source: str | Path) -> Pipeline:
        """Read a pipeline from a TOML file (a Path) or TOML text (a str with a newline)."""
        text = source.read_text(encoding="utf-8") if isinstance(source, Path) else source
        where = str(source) if isinstance(source, Path) else "pipeline"
        try:
            raw = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ParameterError(f"{where}: not valid TOML ({exc})") from exc
        try:
            return cls.model_validate(raw)
        except ValidationError as exc:
            problems = "; ".join(
                f"{'.'.join(str(p) for p in err['loc'])}: {err['msg']}" for err in exc.errors()
            )
            raise ParameterError(f"{where}: {problems}") from exc

    def to_toml(self) -> str:
        """The pipeline as TOML text (unset optional fields omitted)."""
        return tomli_w.dumps(self.model_dump(exclude_none=True))
