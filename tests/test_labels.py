"""The label-matching rule: normalisation, aliases, abbreviations, near misses, user
aliases, and the errors a command gives when a channel is missing."""

import warnings

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from myodrive.errors import FileFormatError, MyodriveError, ParameterError
from myodrive.io.label_text import fold, normalise, split_unit
from myodrive.io.labels import (
    DEFAULT_ALIASES,
    LabelWarning,
    load_aliases,
    matcher,
)
from myodrive.units import convert, parse_unit

CASES = {
    # written -> (canonical, stage)
    "RF": ("RF", "exact"),
    "rf": ("RF", "normalised"),
    "EMG RF": ("RF", "normalised"),
    "RF_EMG_R": ("RF", "normalised"),
    "Channel 3 - RF": ("RF", "normalised"),
    "Recto Femoral": ("RF", "alias"),
    "RECTO FEMORAL DERECHO": ("RF", "alias"),
    "M. rectus femoris (left)": ("RF", "alias"),
    "Flexo-Extensión": ("FX", "alias"),
    "Knee angle [deg]": ("FX", "alias"),
    "Vastus Lateralis": ("VL", "alias"),
    "EMG_LG": ("GL", "alias"),
    "Rect. Fem.": ("RF", "alias"),
    "Semitend.": ("ST", "abbreviation"),
    "Tibialis Ant": ("TA", "abbreviation"),
    "Biceps Femorsi": ("BF", "near"),
    "Vasto Medail": ("VM", "near"),
    "semitendinoso_": ("ST", "alias"),
}


@pytest.mark.parametrize(("written", "expected"), CASES.items())
def test_rule_stages(written, expected):
    found = matcher().match(written)
    assert (found.canonical, found.how) == expected


def test_fold_and_units():
    assert fold("  Flexo-Extensión ") == "flexo extension"
    assert split_unit("RF [mV]") == ("RF", "mV")
    assert split_unit("RF (uV)") == ("RF", "uV")
    assert split_unit("knee_deg") == ("knee", "deg")
    assert split_unit("VM (R)") == ("VM (R)", None)  # a side marker is not a unit
    assert parse_unit("µV") == "uV" and parse_unit("Degrees") == "deg"
    np.testing.assert_allclose(convert(np.array([1.0, 2.0]), "mV", "uV"), [1000.0, 2000.0])
    np.testing.assert_allclose(convert(np.array([180.0]), "deg", "rad"), [np.pi])
    with pytest.raises(ParameterError, match="cannot convert"):
        convert(np.ones(2), "mV", "deg")
    with pytest.raises(ParameterError, match="unknown unit"):
        convert(np.ones(2), "furlong", "mV")


def test_short_labels_are_never_near_matched_against_every_name():
    # VM and VL are one edit apart: a two-letter typo must not pick one of them
    assert matcher().match("VX").canonical is None
    # ... but among a short explicit list of candidates it is matched, with one edit
    assert matcher().match("VK", ["force", "VL", "BF", "TA", "GL"]).canonical == "VL"


def test_ties_are_not_matched():
    # "gastrocnemius" alone abbreviates both the lateral and the medial head
    assert matcher().match("Gastrocnemius").canonical is None


def test_unmatched_label_is_kept_with_a_warning_and_a_conflict_keeps_the_better_match():
    with pytest.warns(LabelWarning, match="'Sensor 7' matches none"):
        found = matcher().match_all(["RF", "Sensor 7"])
    assert [m.label for m in found] == ["RF", "Sensor 7"]
    with pytest.warns(LabelWarning, match="read as 'BF'"):
        matcher().match_all(["Biceps Femorsi"])
    with pytest.warns(LabelWarning, match="both match 'RF'; 'Rect Femoris' is kept as written"):
        found = matcher().match_all(["Rect Femoris", "Recto Femoral"])
    assert [m.label for m in found] == ["Rect Femoris", "RF"]  # alias beats abbreviation


def test_labels_that_must_not_be_read_as_a_neighbour():
    """Other muscles, other quantities and other joints are never taken for ours."""
    wrong = {
        "Semimembranosus": "SM", "Biceps femoris caput breve": "BFS", "BFSH": "BFS",
        "Vastus intermedius": "VI", "Fx [N]": None, "Ankle": "ANKLE", "DF": None,
        "Semi": None, "Glut Max": "GMAX", "EMG 1": None, "Angle": None,
    }  # fmt: skip
    for label, expected in wrong.items():
        assert matcher().match(label).canonical == expected, label
    trials = ["force", "VL", "BF", "TA", "GL"]
    for label in ("EMG_RF", "EMG_VM", "EMG_GM", "EMG_MG", "EMG_VI", "EMG_TP"):
        assert matcher().match(label, trials).canonical is None, label
    assert matcher().match("Leg", ["levator"]).canonical is None
    assert matcher().match("Ankle", ["CTr"]).canonical is None
    assert matcher().match("Sensor 3 (VL)").canonical == "VL"
    assert matcher().match("EMG3 VM").canonical == "VM"
    assert matcher().match("dep").canonical is None  # the insect names only when asked for
    assert matcher().match("dep", ["levator", "depressor"]).canonical == "depressor"


def test_user_aliases_from_a_mapping_and_a_toml_file(tmp_path):
    assert matcher().match("quadriceps 1").canonical is None
    assert matcher({"RF": ["quadriceps 1"]}).match("Quadriceps-1").canonical == "RF"
    toml = tmp_path / "aliases.toml"
    toml.write_text('[aliases]\nlevator = ["muscle 180", "M180"]\nnew_muscle = "nm x"\n')
    custom = matcher(toml)
    assert custom.match("Muscle 180", ["levator", "depressor"]).canonical == "levator"
    assert custom.match("NM-X").canonical == "new_muscle"
    assert load_aliases(toml)["new_muscle"] == ["nm x"]
    toml.write_text("aliases = 3\n")
    with pytest.raises(FileFormatError, match=r"\[aliases\] table"):
        matcher(toml)
    toml.write_text("[aliases\n")
    with pytest.raises(FileFormatError, match="not a TOML"):
        matcher(toml)
    with pytest.raises(ParameterError, match="given for both"):
        matcher({"VM": ["rf"]})
    numbered = matcher({"RF": ["quadriceps 1"], "VL": ["quadriceps 2"]})
    assert numbered.match("Quadriceps-2").canonical == "VL"
    assert numbered.match("Quadriceps 7").canonical is None
    assert matcher().match("RF 2").canonical == "RF"  # a bare number is noise otherwise
    with pytest.raises(ParameterError, match="only noise"):
        matcher({"RF": ["EMG"]})


def test_closest_names_for_error_messages():
    labels = ["Recto Femoral", "Biceps", "Vasto Medial"]
    assert matcher().closest("Recto Femorl", labels)[0] == "Recto Femoral"
    assert matcher().closest("zzz", labels) == []


@given(st.text(max_size=40))
def test_any_text_matches_or_not_without_error(text):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LabelWarning)
        try:
            found = matcher().match_all([text])
        except MyodriveError:
            return
    assert found[0].canonical is None or found[0].canonical in DEFAULT_ALIASES
    assert isinstance(normalise(text), str)


def test_canonical_labels_of_a_recording():
    from myodrive.io.labels import canonical_labels
    from myodrive.recording import Recording

    rec = Recording(np.zeros((3, 5)), 1000.0, ("Vastus Lateralis", "EMG BF", "Sensor"))
    with pytest.warns(LabelWarning, match="'Sensor' matches none"):
        renamed = canonical_labels(rec)
    assert renamed.labels == ("VL", "BF", "Sensor")
    assert renamed.metadata["written_labels"] == ["Vastus Lateralis", "EMG BF", "Sensor"]
    assert canonical_labels(renamed.select(["VL", "BF"])).labels == ("VL", "BF")
