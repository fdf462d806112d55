"""The text side of :mod:`myodrive.io.labels`: folding a label to its comparison form,
the unit written into it, the name in its brackets, and the edit distance of near misses.
"""

from __future__ import annotations

import re
import unicodedata

from myodrive.io.label_aliases import NOISE_WORDS
from myodrive.units import parse_unit

_CHANNEL_NUMBER = re.compile(r"^(ch|chan|channel|canal|kanal|sensor|emg|semg)\d*$")
_BRACKET = re.compile(r"\s*[\[(]\s*([^\])]*?)\s*[\])]\s*$")


def fold(text: str) -> str:
    """Case, accents, punctuation and whitespace folded: ``"Flexo-Extensión"`` ->
    ``"flexo extension"``."""
    decomposed = unicodedata.normalize("NFKD", text)
    plain = "".join(c for c in decomposed if not unicodedata.combining(c))
    plain = plain.casefold().replace("µ", "u").replace("μ", "u")
    return " ".join(re.sub(r"[^0-9a-z]+", " ", plain).split())


def split_unit(label: str) -> tuple[str, str | None]:
    """A label and the unit written into it: ``"RF [mV]"``, ``"RF (mV)"``, ``"RF_mV"`` and
    ``"RF mV"`` -> ``("RF", "mV")``; a label without a recognised unit -> ``(label, None)``
    (``"VM (R)"`` keeps its side marker)."""
    text = label.strip()
    bracket = _BRACKET.search(text)
    if bracket and bracket.start() > 0:
        unit = parse_unit(bracket.group(1))
        if unit is not None:
            return text[: bracket.start()].strip(), unit
    head, sep, tail = text.replace("_", " ").rpartition(" ")
    if sep and head.strip():
        unit = parse_unit(tail)
        if unit is not None and unit != "N":  # a bare "N" is more often a side or a name
            return text[: len(head)].strip(), unit
    return text, None


def normalise(label: str, keep_digits: bool = False) -> str:
    """The comparison form of a label: folded, unit mark and noise words removed, and
    (unless ``keep_digits``) bare numbers such as a channel number (``"Channel 3 - RF"``,
    ``"RF 2"``) dropped, unless a number is all there is."""
    name, _ = split_unit(label)
    words = [w for w in fold(name).split() if w not in NOISE_WORDS and not _CHANNEL_NUMBER.match(w)]
    if keep_digits:
        return " ".join(words)
    kept = [w for w in words if not w.isdigit()]
    return " ".join(kept or words)


def bracketed(label: str) -> str | None:
    """The text in a label's last brackets when it is no unit (``"Sensor 3 (VL)"``)."""
    found = _BRACKET.search(label)
    if found is None or not found.group(1) or parse_unit(found.group(1)) is not None:
        return None
    return found.group(1)


def edit_distance(a: str, b: str) -> int:
    """Optimal string alignment distance (edits, with adjacent transpositions)."""
    previous2: list[int] = []
    previous = list(range(len(b) + 1))
    for i, ca in enumerate(a, start=1):
        current = [i] + [0] * len(b)
        for j, cb in enumerate(b, start=1):
            cost = 0 if ca == cb else 1
            current[j] = min(previous[j] + 1, current[j - 1] + 1, previous[j - 1] + cost)
            if i > 1 and j > 1 and ca == b[j - 2] and a[i - 2] == cb:
                current[j] = min(current[j], previous2[j - 2] + 1)
        previous2, previous = previous, current
    return previous[-1]
