from fractions import Fraction

import pytest

from myodrive.errors import ParameterError
from myodrive.schedule import MultiRate


def test_exoskeleton_loops_stay_aligned_exactly():
    schedule = MultiRate({"low_level": "0.001", "high_level": "0.01"})
    assert schedule.tick == Fraction(1, 1000) and schedule.hyperperiod == Fraction(1, 100)
    events = list(schedule.events(1))
    assert len(events) == 1000
    high = [t for t, due in events if "high_level" in due]
    assert len(high) == 100 and all(t == Fraction(k, 100) for k, t in enumerate(high))
    # no drift after a million steps: the k-th event is exactly k periods
    assert schedule.time(10**6) == 1000 and schedule.due(10**6) == ["low_level", "high_level"]
    drifting = 0.0
    for _ in range(10**6):
        drifting += 0.001
    assert drifting != 1000.0  # what accumulating floats would have given


def test_periods_that_do_not_divide_each_other():
    schedule = MultiRate({"a": Fraction(3, 1000), "b": Fraction(2, 1000)})
    assert schedule.tick == Fraction(1, 1000) and schedule.hyperperiod == Fraction(6, 1000)
    assert [schedule.due(k) for k in range(7)] == [
        ["a", "b"],
        [],
        ["b"],
        ["a"],
        ["b"],
        [],
        ["a", "b"],
    ]


def test_insect_rates_in_ticks():
    schedule = MultiRate({"control": 1, "pwm": 10}, base_s=1 / 559.0169943749474)
    assert schedule.ratio("pwm") == 10 and schedule.due(20) == ["control", "pwm"]
    assert schedule.time_s(559) == pytest.approx(0.99997, abs=1e-4)


@pytest.mark.parametrize("bad", [0, -1, "x", 0.001])
def test_bad_periods(bad):
    with pytest.raises(ParameterError):
        MultiRate({"a": bad})
