"""Mutated files (truncated, flipped, re-delimited, damaged headers and sheet XML) either
load or raise a MyodriveError: never another exception, a crash or a hang."""

from __future__ import annotations

import pytest

from myodrive.testing.fuzz import run_cases
from myodrive.testing.mutations import mutate
from myodrive.testing.seeds import make_seed
from tests.conftest import DATA_DIR, data_path

CASES = {"csv": 100, "h5": 80, "c3d": 80, "edf": 80, "myo": 40, "uci": 60, "xlsx": 40}


def test_mutations_are_deterministic():
    import random

    seed = b"time_s,a [mV]\n0,1\n0.001,2\n"
    first = [mutate(seed, random.Random(f"x:{k}"), text=True) for k in range(50)]
    again = [mutate(seed, random.Random(f"x:{k}"), text=True) for k in range(50)]
    assert first == again
    assert len({data for _, data in first}) > 30


@pytest.mark.parametrize("fmt", sorted(CASES))
def test_readers_survive_mutants(fmt):
    data_path("myo_gestures")
    seeds = {fmt: make_seed(fmt, DATA_DIR)}
    outcomes = run_cases(seeds, [(fmt, k) for k in range(CASES[fmt])], workers=2, timeout_s=20)
    bad = [o for o in outcomes if o.kind not in ("loaded", "myodrive_error")]
    assert len(outcomes) == CASES[fmt]
    assert not bad, bad[:5]
    assert any(o.kind == "myodrive_error" for o in outcomes)


@pytest.mark.parametrize(
    ("fmt", "case", "salt"),
    [
        ("edf", 5201, 0),  # an annotation signal in a file not marked EDF+: IndexError once
        ("edf", 4769, 2),  # the recording field's t0 written "0.0-1": ValueError once
        ("xlsx", 5433, 0),  # a zip "version 14.8": NotImplementedError from zipfile once
        ("csv", 2974, 0),  # a time cell "0E+..." with an exponent past float range
        ("c3d", 4508, 1),  # a text parameter with no dimension: ezc3d crashed (SIGSEGV)
        ("c3d", 5998, 1),  # a number parameter turned into dimensionless text: SIGSEGV
        ("c3d", 5448, 1),  # a parameter name in lower case, not found by ezc3d: SIGSEGV
    ],
)
def test_mutants_once_found_by_the_long_run(tmp_path, fmt, case, salt):
    from myodrive.testing.fuzz import run_cases

    data_path("myo_gestures")
    seeds = {fmt: make_seed(fmt, DATA_DIR)}
    (outcome,) = run_cases(seeds, [(fmt, case)], workers=1, timeout_s=20, salt=salt)
    assert outcome.kind in ("loaded", "myodrive_error"), outcome
