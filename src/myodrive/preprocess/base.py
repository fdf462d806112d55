"""The contract every preprocessing step keeps.

A step is a validated, immutable settings object (pydantic) with two forms:

- :meth:`Step.offline` maps a whole :class:`~myodrive.recording.Recording` to a new one,
  zero-phase where that makes sense (for fitting and analysis);
- :meth:`Step.streamer` returns a :class:`Streamer`, a causal filter with explicit state
  that takes chunks of any size, one tick at a time if need be (for real-time control).

:meth:`Step.causal` runs the streamer once over a whole recording: the reference that the
chunked streaming result must equal.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, ValidationError

from myodrive.errors import LengthMismatchError, NonFiniteDataError, ParameterError
from myodrive.recording import FloatArray, Recording


class Streamer(ABC):
    """Causal, stateful processing of chunks shaped ``(n_channels, n)``.

    Attributes
    ----------
    fs_in, fs_out
        Input and output sampling rates [Hz].
    n_channels
        Number of channels every chunk must have.
    """

    def __init__(self, fs_in: float, n_channels: int, fs_out: float | None = None) -> None:
        self.fs_in = float(fs_in)
        self.fs_out = float(fs_in if fs_out is None else fs_out)
        self.n_channels = int(n_channels)

    def process(self, chunk: FloatArray) -> FloatArray:
        """Process the next chunk [channel units]; returns the samples now available."""
        block = np.asarray(chunk, dtype=np.float64)
        if block.ndim == 1 and self.n_channels == 1:
            block = block[np.newaxis, :]
        if block.ndim != 2 or block.shape[0] != self.n_channels:
            raise LengthMismatchError(
                f"chunk of shape {block.shape}: expected ({self.n_channels}, n)"
            )
        if not np.isfinite(block).all():
            raise NonFiniteDataError("a streamed chunk holds NaN or inf")
        if block.shape[1] == 0:
            return np.empty((self.n_channels, 0))
        return self._process(block)

    @abstractmethod
    def _process(self, block: FloatArray) -> FloatArray:
        """Process a validated, non-empty chunk."""


class Step(BaseModel, ABC):
    """Base of every preprocessing step: validated settings, offline and streaming forms."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    def __init__(self, **settings: Any) -> None:
        """Validate the settings; a value out of bounds raises :class:`ParameterError`."""
        try:
            super().__init__(**settings)
        except ValidationError as exc:
            problems = "; ".join(
                f"{'.'.join(str(p) for p in err['loc'])}: {err['msg']}" for err in exc.errors()
            )
            raise ParameterError(f"{type(self).__name__}: {problems}") from exc

    def offline(self, rec: Recording) -> Recording:
        """Whole-recording form (zero-phase where it makes sense)."""
        require_complete(rec, type(self).__name__)
        return self._offline(rec)

    @abstractmethod
    def _offline(self, rec: Recording) -> Recording:
        """Offline form on a recording without missing samples."""

    @abstractmethod
    def streamer(self, fs: float, n_channels: int) -> Streamer:
        """Causal form with explicit state for input at ``fs`` [Hz]."""

    def causal(self, rec: Recording) -> Recording:
        """The streaming form run once over the whole recording."""
        require_complete(rec, type(self).__name__)
        stream = self.streamer(rec.fs, rec.n_channels)
        return rec.with_data(stream.process(rec.data), fs=stream.fs_out)


def require_complete(rec: Recording, what: str) -> None:
    """Refuse a recording with missing (NaN) samples: filters would spread them."""
    missing = sum(rec.nan_counts)
    if missing:
        raise NonFiniteDataError(
            f"{what} on {rec.name!r}: {missing} missing samples; trim or fill them first"
        )


class StatelessStreamer(Streamer):
    """A streamer whose output sample depends on the input sample alone."""

    def __init__(self, fs: float, n_channels: int, function: object) -> None:
        super().__init__(fs, n_channels)
        self._function = function

    def _process(self, block: FloatArray) -> FloatArray:
        return np.asarray(self._function(block), dtype=np.float64)  # type: ignore[operator]
