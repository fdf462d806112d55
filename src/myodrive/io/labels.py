"""One rule for matching channel labels and sheet names written by other labs and tools.

Every loader, and every command that picks a channel by muscle, uses :class:`LabelMatcher`.
A written label is compared with the canonical names in four stages, the first that
succeeds wins:

1. **normalised**: case, accents, punctuation and whitespace folded (``"Flexo-Extensión"``
   -> ``"flexo extension"``), unit marks removed (``"RF [mV]"``, ``"RF_mV"``), and noise
   words dropped: signal kinds (``EMG``, ``sEMG``), side markers (``left``, ``R``, ``der``,
   ``izq``, ...), ``channel``/``ch``/``canal`` with its number, and ``m.``/``musculus``;
2. **alias**: the normalised label equals one of the canonical name's aliases (English,
   Spanish, Portuguese and Latin names, SENIAM names, common abbreviations; user aliases
   from a TOML file or a mapping extend the table);
3. **abbreviation**: the label's words are, in order, prefixes (3 letters or more) of one
   alias's words (``"Rect. Fem."``, ``"Semitend"``);
4. **near miss**: a small edit distance (Damerau-Levenshtein: 1 for 4-7 letters, 2 from 8)
   to exactly one canonical name's aliases; matched with a :class:`LabelWarning` that
   names both. Labels of 3 letters or fewer (``VM``/``VL``) are matched this way only
   against an explicit short list of candidates (a workbook's trials), at one edit.

A label that matches nothing is kept as written, with a :class:`LabelWarning`; two labels
that match the same canonical name are an error (:class:`AmbiguousLabelError`). Matches
are reported so a loader can record them (``metadata["label_matches"]``).

User aliases (TOML)::

    [aliases]
    RF = ["rec fem d", "quadriceps 1"]
    levator = ["muscle 180"]
"""

from __future__ import annotations

import difflib
import re
import tomllib
import unicodedata
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from myodrive.errors import ChannelError, FileFormatError, ParameterError
from myodrive.io.label_aliases import DEFAULT_ALIASES, NOISE_WORDS
from myodrive.recording import Recording
from myodrive.units import parse_unit


class LabelWarning(UserWarning):
    """A label was matched only approximately, or not at all and kept as written."""


class AmbiguousLabelError(ChannelError):
    """Two written labels match the same canonical name, or one label two names."""


class MissingChannelError(ChannelError):
    """A command needs a channel (muscle, angle, force) that the recording does not hold."""


_CHANNEL_NUMBER = re.compile(r"^(ch|chan|channel|canal|kanal)\d*$")
_UNIT_BRACKET = re.compile(r"\s*[\[(]\s*([^\])]*)\s*[\])]\s*$")

How = Literal["exact", "normalised", "alias", "abbreviation", "near", "none"]


@dataclass(frozen=True)
class LabelMatch:
    """How one written label was matched.

    Attributes
    ----------
    written
        The label as the file wrote it.
    canonical
        The canonical name, or None when nothing matched.
    how
        The stage of the rule that matched (``"none"`` when kept as written).
    via
        The alias that matched (for ``"abbreviation"`` and ``"near"``).
    """

    written: str
    canonical: str | None
    how: How
    via: str = ""

    @property
    def label(self) -> str:
        """The label to use: the canonical name, or the written label when unmatched."""
        return self.canonical if self.canonical is not None else self.written.strip()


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
    bracket = _UNIT_BRACKET.search(text)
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


def normalise(label: str) -> str:
    """The comparison form of a label: folded, unit mark and noise words removed."""
    name, _ = split_unit(label)
    words = [w for w in fold(name).split() if w not in NOISE_WORDS and not _CHANNEL_NUMBER.match(w)]
    # A bare channel number left after "Channel 3" (or "3 - RF") is noise too, unless it is
    # all there is (Myo electrodes "EMG1".."EMG8" fold to "emg1").
    kept = [w for w in words if not w.isdigit()]
    return " ".join(kept or words)


def _distance(a: str, b: str) -> int:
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


def _allowed_edits(text: str, short_ok: bool = False) -> int:
    letters = len(text.replace(" ", ""))
    if letters <= 3:
        return 1 if short_ok and letters >= 2 else 0
    return 1 if letters < 8 else 2


def _is_abbreviation(words: Sequence[str], alias_words: Sequence[str]) -> bool:
    return (
        len(words) == len(alias_words)
        and any(len(w) >= 3 for w in words)
        and all(
            a.startswith(w) and (len(w) >= 3 or w == a)
            for w, a in zip(words, alias_words, strict=True)
        )
        and list(words) != list(alias_words)
    )


class LabelMatcher:
    """Matches written labels to canonical names by the module's rule.

    Parameters
    ----------
    aliases
        Canonical name -> aliases; :data:`DEFAULT_ALIASES` by default. Use
        :meth:`extended` to add aliases to the defaults.

    Raises
    ------
    ParameterError
        An empty canonical name, or one alias given to two canonical names.
    """

    def __init__(self, aliases: Mapping[str, Iterable[str]] | None = None) -> None:
        source = DEFAULT_ALIASES if aliases is None else aliases
        self.aliases: dict[str, tuple[str, ...]] = {}
        self._forms: dict[str, set[str]] = {}
        self._owner: dict[str, str] = {}
        for canonical, names in source.items():
            if not str(canonical).strip():
                raise ParameterError("an alias table has an empty canonical name")
            self.aliases[canonical] = tuple(names)
            self._forms[canonical] = {normalise(n) for n in (canonical, *names)} - {""}
            for form in self._forms[canonical]:
                if self._owner.setdefault(form, canonical) != canonical:
                    raise ParameterError(
                        f"alias {form!r} given for both {self._owner[form]!r} and {canonical!r}"
                    )

    def extended(self, extra: Mapping[str, Iterable[str]] | str | Path | None) -> LabelMatcher:
        """A matcher with ``extra`` aliases added: a mapping, or a TOML file with an
        ``[aliases]`` table of ``canonical = ["alias", ...]``."""
        if extra is None:
            return self
        mapping = load_aliases(extra) if isinstance(extra, str | Path) else extra
        merged = {k: tuple(v) for k, v in self.aliases.items()}
        for canonical, names in mapping.items():
            if isinstance(names, str):
                names = [names]
            merged[canonical] = (*merged.get(canonical, ()), *(str(n) for n in names))
        return LabelMatcher(merged)

    @property
    def canonical_names(self) -> tuple[str, ...]:
        """Every canonical name the matcher knows."""
        return tuple(self.aliases)

    def match(self, written: str, among: Iterable[str] | None = None) -> LabelMatch:
        """Match one label; ``among`` restricts the canonical names considered."""
        allowed = set(self.aliases) if among is None else set(among)
        unknown = allowed - set(self.aliases)
        if unknown:
            raise ParameterError(f"no alias table for {sorted(unknown)}")
        if written.strip() in allowed:
            return LabelMatch(written, written.strip(), "exact")
        forms, owners = self._forms, self._owner
        key = normalise(written)
        if not key:
            return LabelMatch(written, None, "none")
        owner = owners.get(key)
        if owner in allowed:
            assert owner is not None
            how: How = "normalised" if key == normalise(owner) else "alias"
            return LabelMatch(written, owner, how, key)
        words = key.split()
        hits = {
            (c, form) for c in allowed for form in forms[c] if _is_abbreviation(words, form.split())
        }
        if len({c for c, _ in hits}) == 1:
            canonical, form = sorted(hits)[0]
            return LabelMatch(written, canonical, "abbreviation", form)
        short_ok = among is not None  # a short label may be near one of a few candidates
        budget = _allowed_edits(key, short_ok)
        if budget and not hits:
            scored = [
                (_distance(key, form), c, form)
                for c in allowed
                for form in forms[c]
                if _allowed_edits(form, short_ok)
            ]
            near = [s for s in scored if s[0] <= budget]
            if near:
                best = min(s[0] for s in near)
                closest = {(c, form) for d, c, form in near if d == best}
                if len({c for c, _ in closest}) == 1:
                    canonical, form = sorted(closest)[0]
                    return LabelMatch(written, canonical, "near", form)
        return LabelMatch(written, None, "none")

    def match_all(
        self,
        written: Sequence[str],
        among: Iterable[str] | None = None,
        *,
        source: str = "",
        warn: bool = True,
    ) -> list[LabelMatch]:
        """Match every label of one file; warn for near misses and unmatched labels.

        Raises
        ------
        AmbiguousLabelError
            Two labels match the same canonical name.
        """
        allowed = None if among is None else list(among)
        matches = [self.match(label, allowed) for label in written]
        seen: dict[str, str] = {}
        for m in matches:
            if m.canonical is None:
                continue
            if m.canonical in seen:
                raise AmbiguousLabelError(
                    f"{source}: {seen[m.canonical]!r} and {m.written!r} both match "
                    f"{m.canonical!r}; rename one, or give aliases that tell them apart"
                )
            seen[m.canonical] = m.written
        prefix = f"{source}: " if source else ""
        for m in matches:
            if not warn:
                break
            if m.how == "near":
                warnings.warn(
                    f"{prefix}label {m.written!r} read as {m.canonical!r} (near {m.via!r})",
                    LabelWarning,
                    stacklevel=3,
                )
            elif m.how == "none":
                names = allowed if allowed is not None else self.canonical_names
                warnings.warn(
                    f"{prefix}label {m.written!r} matches none of {list(names)}; kept as "
                    "written (add an alias to map it)",
                    LabelWarning,
                    stacklevel=3,
                )
        return matches

    def closest(self, written: str, candidates: Iterable[str], n: int = 3) -> list[str]:
        """The candidates nearest to ``written`` (for error messages)."""
        pool = list(candidates)
        folded = {normalise(c) or fold(c): c for c in pool}
        near = difflib.get_close_matches(normalise(written) or fold(written), folded, n, 0.4)
        return [folded[k] for k in near]

    def find(self, labels: Sequence[str], canonical: str, *, source: str = "") -> int:
        """Position of the channel that matches ``canonical`` among ``labels``.

        Raises
        ------
        MissingChannelError
            No label matches; the message lists the labels and the closest ones.
        AmbiguousLabelError
            More than one label matches.
        """
        hits = [i for i, lab in enumerate(labels) if self.match(lab, [canonical]).canonical]
        if len(hits) == 1:
            return hits[0]
        prefix = f"{source}: " if source else ""
        if not hits:
            close = self.closest(canonical, labels)
            hint = f"; closest: {close}" if close else ""
            raise MissingChannelError(
                f"{prefix}no channel for {canonical!r}; the file has {list(labels)}{hint}. "
                "Name the channel explicitly or add an alias"
            )
        raise AmbiguousLabelError(
            f"{prefix}{[labels[i] for i in hits]} all match {canonical!r}; name one explicitly"
        )


def load_aliases(path: str | Path) -> dict[str, list[str]]:
    """The ``[aliases]`` table of a TOML file: canonical name -> list of aliases.

    Raises
    ------
    FileFormatError
        Not TOML, no ``[aliases]`` table, or values that are not strings or string lists.
    """
    file = Path(path)
    try:
        document = tomllib.loads(file.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise FileFormatError(file, f"not a TOML alias file ({exc})") from exc
    table = document.get("aliases")
    if not isinstance(table, dict) or not table:
        raise FileFormatError(file, "needs an [aliases] table of canonical = ['alias', ...]")
    result: dict[str, list[str]] = {}
    for canonical, names in table.items():
        values = [names] if isinstance(names, str) else names
        if not isinstance(values, list) or not all(isinstance(v, str) for v in values):
            raise FileFormatError(file, f"aliases of {canonical!r} must be strings")
        result[str(canonical)] = list(values)
    return result


DEFAULT_MATCHER = LabelMatcher()


def matcher(aliases: Mapping[str, Iterable[str]] | str | Path | None = None) -> LabelMatcher:
    """The default matcher, extended by ``aliases`` (a mapping or a TOML file) if given."""
    return DEFAULT_MATCHER.extended(aliases)


def canonical_labels(
    recording: Recording,
    among: Iterable[str] | None = None,
    aliases: Mapping[str, Iterable[str]] | str | Path | None = None,
) -> Recording:
    """``recording`` with each label replaced by its canonical name where the rule finds
    one (``"Vastus Lateralis [uV]"`` -> ``"VL"``); unmatched labels are kept, with a
    warning. The labels as written go to ``metadata["written_labels"]``.

    Raises
    ------
    AmbiguousLabelError
        Two labels match the same canonical name.
    """
    found = matcher(aliases).match_all(list(recording.labels), among, source=recording.name)
    labels = tuple(m.label for m in found)
    if labels == recording.labels:
        return recording
    metadata = {**recording.metadata, "written_labels": list(recording.labels)}
    return recording.replace(labels=labels, metadata=metadata)
