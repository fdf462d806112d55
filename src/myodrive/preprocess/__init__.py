"""EMG preprocessing, each step specified in Hz with an offline (zero-phase where it makes
sense) and a causal streaming form with explicit state.

Steps: :class:`OffsetRemoval`, :class:`Bandpass`, :class:`Highpass`, :class:`Lowpass`,
:class:`LowpassSpec`, :class:`Notch`, :class:`Rectify`, :class:`Envelope`,
:class:`MovingWindow`, :class:`Normalise`, :class:`Resample`, :class:`TimeScale`,
:class:`TrimCycles`, :class:`SpikeGate`; a :class:`Pipeline` chains them and reads TOML.
"""

from myodrive.preprocess.amplitude import (
    MovingWindow,
    Normalise,
    OffsetRemoval,
    Rectify,
    reference_values,
)
from myodrive.preprocess.base import Step, Streamer
from myodrive.preprocess.cycles import CycleWindow, TrimCycles, cycle_starts, cycle_window
from myodrive.preprocess.design import (
    butter_sos,
    lowpass_from_edges,
    notch_sos,
    sos_gain_db,
    zero_phase_cutoff,
)
from myodrive.preprocess.filters import (
    Bandpass,
    Envelope,
    Highpass,
    Lowpass,
    LowpassSpec,
    Notch,
    SosStreamer,
)
from myodrive.preprocess.pipeline import ChainStreamer, Pipeline
from myodrive.preprocess.rates import PolyphaseStreamer, Resample, TimeScale, rational_ratio
from myodrive.preprocess.spikes import SpikeDetector, SpikeGate, Spikes, detect_spikes

__all__ = [
    "Bandpass",
    "ChainStreamer",
    "CycleWindow",
    "Envelope",
    "Highpass",
    "Lowpass",
    "LowpassSpec",
    "MovingWindow",
    "Normalise",
    "Notch",
    "OffsetRemoval",
    "Pipeline",
    "PolyphaseStreamer",
    "Rectify",
    "Resample",
    "SosStreamer",
    "SpikeDetector",
    "SpikeGate",
    "Spikes",
    "Step",
    "Streamer",
    "TimeScale",
    "TrimCycles",
    "butter_sos",
    "cycle_starts",
    "cycle_window",
    "detect_spikes",
    "lowpass_from_edges",
    "notch_sos",
    "rational_ratio",
    "reference_values",
    "sos_gain_db",
    "zero_phase_cutoff",
]
