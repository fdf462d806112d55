"""Multi-rate scheduling with exact event times.

Each block declares its period as an exact rational number of seconds (a
:class:`fractions.Fraction`, an int, or a decimal string such as ``"0.001"``). The
schedule's base tick is the greatest common divisor of the periods and its hyperperiod
their least common multiple; the k-th event of a block with period ``P`` happens at exactly
``k * P`` — computed from integers, never by accumulating floats, so a 1 kHz loop under a
100 Hz loop stays aligned after any number of steps. Rates that are not rational in Hz
(the insect runner's 559.02 Hz = 10 kHz / sqrt(20) / 4) are scheduled on their own tick:
``MultiRate({"control": 1, "pwm": 10}, base_s=...)`` counts in whole ticks.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from fractions import Fraction

from myodrive.errors import ParameterError


def _period(value: Fraction | int | str) -> Fraction:
    if isinstance(value, float):
        raise ParameterError(
            f"period {value!r}: give a Fraction, an int or a decimal string, not a float"
        )
    try:
        period = Fraction(value)
    except (ValueError, ZeroDivisionError, TypeError) as exc:
        raise ParameterError(f"period {value!r} is not a rational number ({exc})") from exc
    if period <= 0:
        raise ParameterError(f"period must be > 0, got {period}")
    return period


@dataclass(frozen=True)
class MultiRate:
    """Blocks and their periods; ``base_s`` scales integer periods to seconds (optional).

    Parameters
    ----------
    periods
        Block name -> period, in seconds, or in ticks of ``base_s`` when given.
    base_s
        Duration of one unit of ``periods`` [s] (a float is allowed here: only the
        printing of times uses it; the schedule itself is exact in units).
    """

    periods: Mapping[str, Fraction | int | str]
    base_s: float | None = None

    def __post_init__(self) -> None:
        if not self.periods:
            raise ParameterError("a schedule needs at least one block")
        object.__setattr__(self, "periods", {k: _period(v) for k, v in self.periods.items()})

    def _values(self) -> dict[str, Fraction]:
        return {k: Fraction(v) for k, v in self.periods.items()}

    @property
    def tick(self) -> Fraction:
        """Greatest common divisor of the periods: the base tick (in period units)."""
        values = list(self._values().values())
        numerator = math.gcd(*(int((v * _lcm_den(values)).numerator) for v in values))
        return Fraction(numerator, _lcm_den(values))

    @property
    def hyperperiod(self) -> Fraction:
        """Least common multiple of the periods: the pattern repeats after it."""
        values = list(self._values().values())
        den = _lcm_den(values)
        return Fraction(math.lcm(*(int(v * den) for v in values)), den)

    def ratio(self, name: str) -> int:
        """Base ticks per period of block ``name`` (an exact integer)."""
        if name not in self.periods:
            raise ParameterError(f"no block {name!r}; blocks are {sorted(self.periods)}")
        return int(self._values()[name] / self.tick)

    def due(self, k: int) -> list[str]:
        """Blocks that run at base tick k, in declaration order."""
        return [name for name in self.periods if k % self.ratio(name) == 0]

    def time(self, k: int) -> Fraction:
        """Exact time of base tick k (period units)."""
        return k * self.tick

    def time_s(self, k: int) -> float:
        """Time of base tick k [s] (``base_s`` applied when given)."""
        return float(self.time(k)) * (self.base_s if self.base_s is not None else 1.0)

    def events(self, until: Fraction | int | str) -> Iterator[tuple[Fraction, list[str]]]:
        """(exact time, blocks due) for every base tick with time < ``until``."""
        stop = _period(until)
        k = 0
        while self.time(k) < stop:
            yield self.time(k), self.due(k)
            k += 1


def _lcm_den(values: list[Fraction]) -> int:
    return math.lcm(*(v.denominator for v in values))
