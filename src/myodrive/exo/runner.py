"""Run the orthosis system: the whole run compiled at once (batch), or one 1 kHz tick per
call with explicit state (streaming, as a real controller would); both call the same
compiled tick, so they give the same numbers."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from pydantic import ValidationError

from myodrive.errors import ParameterError
from myodrive.exo import kernel, layout
from myodrive.exo.model import Calibration, initial_state, inputs, muscle_arms, pack
from myodrive.exo.params import ControlParams, OrthosisParams, WearerParams
from myodrive.recording import FloatArray

FAULT_KINDS = {"force-nan": 0, "force-stale": 1, "angle-nan": 2, "angle-stale": 3}
SENSORS = ("force", "angle")
MAX_EVENTS = 8
MAX_DURATION_S = 600.0  # one run; its record is held in memory (10 min = 60 MB)


@dataclass(frozen=True)
class Fault:
    """A sensor fault injected from ``start_s`` for ``duration_s`` [s] (kind: force-nan,
    force-stale, angle-nan, angle-stale); one that could never fire is refused (here: an
    unknown kind, a start not finite or negative, a duration not > 0; by :class:`Setup`:
    a fault on no control tick of the run)."""

    kind: str
    start_s: float
    duration_s: float = float("inf")

    def __post_init__(self) -> None:
        if self.kind not in FAULT_KINDS:
            raise ParameterError(f"unknown fault {self.kind!r}; known: {sorted(FAULT_KINDS)}")
        if not (math.isfinite(self.start_s) and self.start_s >= 0):
            raise ParameterError(
                f"fault {self.kind} at {self.start_s} s: the start must be finite and >= 0"
            )
        if not self.duration_s > 0:
            raise ParameterError(f"fault {self.kind}: duration must be > 0, got {self.duration_s}")


@dataclass
class Setup:
    """Everything a run needs; :meth:`packed` gives the kernel's constants."""

    task: str = "step"
    support: float = 1.0
    method: str = "dfc"
    wearer: WearerParams = field(default_factory=WearerParams)
    orthosis: OrthosisParams = field(default_factory=OrthosisParams)
    control: ControlParams = field(default_factory=ControlParams)
    calibration: Calibration | None = None
    duration_s: float = 3.5
    seed: int = 0
    faults: tuple[Fault, ...] = ()
    controller_emg_mv: FloatArray | None = None  # (3, ticks): EMG the controller reads instead

    def __post_init__(self) -> None:
        if not (np.isfinite(self.duration_s) and 0 < self.duration_s <= MAX_DURATION_S):
            raise ParameterError(
                f"duration must be in (0, {MAX_DURATION_S:g}] s, got {self.duration_s}"
            )
        if self.seed < 0:
            raise ParameterError(f"seed must be >= 0, got {self.seed}")
        try:
            self.control = ControlParams.model_validate(
                {**self.control.model_dump(), "support": float(self.support)}
            )
        except ValidationError as exc:
            raise ParameterError(f"support {self.support}: {exc.errors()[0]['msg']}") from exc
        for fault, flags in zip(self.faults, self._fault_ticks(), strict=True):
            if not flags.any():
                raise ParameterError(
                    f"fault {fault.kind} at {fault.start_s:g} s for {fault.duration_s:g} s "
                    f"never fires: the run's {self.n_ticks} ticks span 0-{self.duration_s:g} s"
                )

    @property
    def n_ticks(self) -> int:
        """Control ticks in the run."""
        return round(self.duration_s * self.control.rate_hz)

    def packed(self) -> FloatArray:
        """The kernel's constants, with the true parameters as the calibration unless one
        is given."""
        calibration = self.calibration or Calibration.true_of(self.wearer)
        return pack(self.task, self.wearer, self.orthosis, self.control, calibration, self.method)

    def emg_override(self) -> FloatArray:
        """(3, ticks) EMG [mV] for the controller, NaN = the wearer's own."""
        if self.controller_emg_mv is None:
            return np.full((3, self.n_ticks), np.nan)
        emg = np.asarray(self.controller_emg_mv, dtype=float)
        if emg.shape != (3, self.n_ticks):
            raise ParameterError(f"controller EMG must be (3, {self.n_ticks}), got {emg.shape}")
        return np.ascontiguousarray(emg)

    def _fault_ticks(self) -> list[np.ndarray]:
        """Per fault, the (ticks,) mask of the control ticks it is on."""
        t = np.arange(self.n_ticks) / self.control.rate_hz
        return [(t >= f.start_s) & (t < f.start_s + f.duration_s) for f in self.faults]

    def fault_flags(self) -> FloatArray:
        """(4, ticks) injected faults."""
        flags = np.zeros((4, self.n_ticks))
        for fault, on in zip(self.faults, self._fault_ticks(), strict=True):
            flags[FAULT_KINDS[fault.kind], on] = 1.0
        return flags


@dataclass(frozen=True)
class Run:
    """A run's recorded fields (name -> (ticks,) array) and the safety events raised."""

    fields: dict[str, FloatArray]
    events: list[dict[str, float | str]]
    method: str = "dfc"

    def __getitem__(self, name: str) -> FloatArray:
        return self.fields[name]


def _events(table: FloatArray, count: int, rate_hz: float) -> list[dict[str, float | str]]:
    return [
        {
            "time_s": float(table[i, 0] / rate_hz),
            "sensor": SENSORS[int(table[i, 1])],
            "kind": "nan" if table[i, 2] == 0 else "stale",
        }
        for i in range(min(count, MAX_EVENTS))
    ]


def simulate(setup: Setup) -> Run:
    """The whole run in one compiled call."""
    p = setup.packed()
    arms = muscle_arms()
    x = initial_state(p, setup.orthosis, arms)
    carrier, noise = inputs(setup.n_ticks, setup.control.rate_hz, setup.seed)
    events = np.zeros((MAX_EVENTS, 3))
    record = kernel.run(
        x, p, arms, carrier, noise, setup.fault_flags(), setup.emg_override(), events
    )
    fields = {name: record[:, i].copy() for i, name in enumerate(layout.FIELDS)}
    events_list = _events(events, int(x[layout.X_EVENTS]), setup.control.rate_hz)
    return Run(fields, events_list, setup.method)


class Stream:
    """One control tick per :meth:`step`, explicit state: the streaming runner."""

    def __init__(self, setup: Setup) -> None:
        self.setup = setup
        self.p = setup.packed()
        self.arms = muscle_arms()
        self.x = initial_state(self.p, setup.orthosis, self.arms)
        self.carrier, self.noise = inputs(setup.n_ticks, setup.control.rate_hz, setup.seed)
        self.flags = setup.fault_flags()
        self.emg_in = setup.emg_override()
        self.event_table = np.zeros((MAX_EVENTS, 3))
        self.k = 0
        self._out = np.zeros(layout.N_FIELDS)

    def step(self) -> FloatArray:
        """Advance one tick; returns its recorded fields (N_FIELDS,)."""
        if self.k >= self.setup.n_ticks:
            raise ParameterError(f"the run has {self.setup.n_ticks} ticks; all are done")
        k = self.k
        kernel.tick(
            self.x,
            self.p,
            self.arms,
            k,
            self.carrier[:, k],
            self.noise[:, k],
            self.flags[:, k],
            self.emg_in[:, k],
            self.event_table,
            self._out,
        )
        self.k += 1
        return self._out.copy()

    @property
    def events(self) -> list[dict[str, float | str]]:
        """Safety events raised so far."""
        return _events(self.event_table, int(self.x[layout.X_EVENTS]), self.setup.control.rate_hz)
