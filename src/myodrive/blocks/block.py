"""A block: named parameters, state, inputs and outputs, a compiled tick and its period."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from fractions import Fraction
from typing import Any

from myodrive.blocks.record import Spec, record_dtype
from myodrive.errors import ParameterError

PARTS = ("x", "u", "p", "y")  # state, inputs, parameters, outputs


@dataclass(frozen=True)
class Block:
    """One part of a control system.

    ``tick(t, x, u, p, y)`` is a numba-compiled function run once per ``period_s``: ``t``
    the event's time [s], ``x`` the state (read and written), ``u`` the inputs (read),
    ``p`` the parameters (read), ``y`` the outputs (written). ``period_s`` is exact (a
    Fraction or a decimal string, :class:`myodrive.schedule.MultiRate`). ``side`` says where
    the block runs on hardware: ``"controller"`` (the control computer's code, which runs
    the same on live signals) or ``"plant"`` (the simulated world, replaced by the device).
    """

    name: str
    tick: Any
    period_s: Fraction | str
    params: Spec
    state: Spec
    inputs: Spec
    outputs: Spec
    side: str = "controller"
    summary: str = ""
    specs: dict[str, Spec] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not self.name.isidentifier():
            raise ParameterError(f"block name {self.name!r} is not an identifier")
        if self.side not in ("controller", "plant"):
            raise ParameterError(f"block {self.name}: side must be controller or plant")
        specs = dict(zip(PARTS, (self.state, self.inputs, self.params, self.outputs), strict=True))
        object.__setattr__(self, "specs", specs)
        for spec in specs.values():
            record_dtype(spec)  # names checked once, here

    def renamed(self, name: str, period_s: Fraction | str | None = None) -> Block:
        """The same block under another name (and period)."""
        return replace(self, name=name, period_s=self.period_s if period_s is None else period_s)
