"""One rule for matching channel labels and sheet names written by other labs and tools.

Every loader, and every command that picks a channel by muscle, uses :class:`LabelMatcher`.
A written label is compared with the canonical names in stages, the first that succeeds
wins:

1. **normalised**: case, accents, punctuation and whitespace folded (``"Flexo-Extensión"``
   -> ``"flexo extension"``), unit marks removed (``"RF [mV]"``, ``"RF_mV"``), and noise
   words dropped: signal kinds (``EMG``, ``sEMG``), side markers (``left``, ``R``, ``der``,
   ``izq``, ...), ``channel``/``ch``/``sensor`` with its number, ``m.``/``musculus``;
2. **alias**: the normalised label equals one of the canonical name's aliases (English,
   Latin and SENIAM names, Spanish and Portuguese, common abbreviations; user aliases
   from a TOML file or a mapping extend the table). Aliases with a number are compared
   with the number (``"quadriceps 1"`` is not ``"quadriceps 2"``); otherwise a bare number
   is noise (``"RF 2"`` is RF);
3. **abbreviation**: the label's words are, in order, prefixes (3 letters or more) of one
   name's aliases (``"Rect. Fem."``, ``"Semitend"``); prefixes of two names match neither;
4. **near miss**: a small edit distance (Damerau-Levenshtein: 1 for 5-7 letters, 2 from 8)
   whose nearest aliases all belong to one name; matched with a :class:`LabelWarning`
   naming both spellings. Labels of 2-4 letters (``VM``/``VL``) are near-matched only
   against an explicit list of several candidates (a workbook's trials), at one edit; a
   label that is another known muscle's name (``VI``, ``GM``, ``SM``) never is;
5. a label whose bracketed text is no unit is tried by that text (``"Sensor 3 (VL)"``).

A unit written in the label must fit the name's quantity (``"Fx [N]"`` is a force, never
the knee angle ``FX``). The insect paper's names (levator, depressor, CTr) are matched only
when a caller asks for them. A label that matches nothing is kept as written, with a
:class:`LabelWarning`; of two labels that match one name the better match keeps it and the
other is kept as written, with a warning. Matches are reported so a loader can record them
(``metadata["label_matches"]``).

User aliases (TOML)::

    [aliases]
    RF = ["rec fem d", "quadriceps 1"]
    levator = ["muscle 180"]
"""

from __future__ import annotations

import difflib
import tomllib
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from myodrive.errors import ChannelError, FileFormatError, ParameterError
from myodrive.io.label_aliases import DEFAULT_ALIASES, QUANTITY, SCOPED
from myodrive.io.label_text import bracketed, edit_distance, fold, normalise, split_unit
from myodrive.recording import Recording
from myodrive.units import quantity


class LabelWarning(UserWarning):
    """A label was matched only approximately, or not at all and kept as written."""


class AmbiguousLabelError(ChannelError):
    """Several channels match the one a command needs, and none is named explicitly."""


class MissingChannelError(ChannelError):
    """A command needs a channel (muscle, angle, force) that the recording does not hold."""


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
        The normalised alias that matched (``"conflict"`` for a label that lost its name
        to a better match).
    """

    written: str
    canonical: str | None
    how: How
    via: str = ""

    @property
    def label(self) -> str:
        """The label to use: the canonical name, or the written label when unmatched."""
        return self.canonical if self.canonical is not None else self.written.strip()


def _allowed_edits(text: str, short_ok: bool = False) -> int:
    """Edits a near miss may differ by: 1 for 5-7 letters, 2 from 8; labels of 2-4
    letters only when ``short_ok`` (a short list of candidates), at one edit."""
    letters = len(text.replace(" ", ""))
    if letters <= 4:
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


_RANK = {"exact": 0, "normalised": 1, "alias": 2, "abbreviation": 3, "near": 4, "none": 5}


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
        An empty canonical name, an alias that is only noise (``"EMG"``), or one alias
        given to two canonical names.
    """

    def __init__(self, aliases: Mapping[str, Iterable[str]] | None = None) -> None:
        source = DEFAULT_ALIASES if aliases is None else aliases
        self.aliases: dict[str, tuple[str, ...]] = {}
        self._exact: dict[str, str] = {}  # alias as written (digits kept) -> canonical
        self._loose: dict[str, str] = {}  # alias without digits (only digit-free ones)
        self._forms: dict[str, set[str]] = {}  # canonical -> digit-free forms
        for canonical, names in source.items():
            if not str(canonical).strip():
                raise ParameterError("an alias table has an empty canonical name")
            self.aliases[canonical] = tuple(names)
            self._forms[canonical] = set()
            for name in (canonical, *names):
                form = normalise(name, keep_digits=True)
                if not form:
                    raise ParameterError(f"alias {name!r} of {canonical!r} is only noise words")
                self._own(self._exact, form, canonical)
                if not any(ch.isdigit() for ch in form):
                    self._own(self._loose, form, canonical)
                    self._forms[canonical].add(form)

    @staticmethod
    def _own(table: dict[str, str], form: str, canonical: str) -> None:
        if table.setdefault(form, canonical) != canonical:
            raise ParameterError(f"alias {form!r} given for both {table[form]!r} and {canonical!r}")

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
        """Match one label; ``among`` restricts the canonical names considered (by
        default every name but the insect paper's, :data:`SCOPED`)."""
        if among is None:
            allowed = set(self.aliases) - SCOPED
        else:
            allowed = set(among)
            unknown = allowed - set(self.aliases)
            if unknown:
                raise ParameterError(f"no alias table for {sorted(unknown)}")
        unit = split_unit(written)[1]
        measured = quantity(unit) if unit else None
        if measured is not None:  # "Fx [N]" is a force, never the knee angle FX
            allowed = {c for c in allowed if QUANTITY.get(c, "voltage") == measured}
        found = self._match(written, allowed, short_ok=among is not None and len(allowed) > 1)
        inner = bracketed(written)
        if found.canonical is None and inner is not None:
            again = self._match(inner, allowed, short_ok=False)
            if again.canonical is not None:
                return LabelMatch(written, again.canonical, again.how, again.via)
        return found

    def _match(self, written: str, allowed: set[str], short_ok: bool) -> LabelMatch:
        if written.strip() in allowed:
            return LabelMatch(written, written.strip(), "exact")
        key = normalise(written)
        for form, table in ((normalise(written, keep_digits=True), self._exact),
                            (key, self._loose)):  # fmt: skip
            owner = table.get(form)
            if owner in allowed:
                assert owner is not None
                how: How = "normalised" if form == normalise(owner) else "alias"
                return LabelMatch(written, owner, how, form)
        if not key or key in self._exact or key in self._loose:
            return LabelMatch(written, None, "none")  # nothing, or another muscle's name
        words = key.split()
        hits = {
            (c, form)
            for c in allowed
            for form in self._forms[c]
            if _is_abbreviation(words, form.split())
        }
        if hits:
            if len({c for c, _ in hits}) == 1:
                canonical, form = sorted(hits)[0]
                return LabelMatch(written, canonical, "abbreviation", form)
            return LabelMatch(written, None, "none")
        budget = _allowed_edits(key, short_ok)
        near = [
            (distance, c, form)
            for c in allowed
            for form in self._forms[c]
            if _allowed_edits(form, short_ok) and (distance := edit_distance(key, form)) <= budget
        ]
        if near:
            best = min(d for d, _, _ in near)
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

        Two labels that match one canonical name never stop a file: the better match
        (exact, then normalised, alias, abbreviation, near; the first on a tie) keeps the
        name, the other is kept as written, with a :class:`LabelWarning` naming both.
        """
        allowed = None if among is None else list(among)
        matches = [self.match(label, allowed) for label in written]
        prefix = f"{source}: " if source else ""
        best: dict[str, int] = {}
        for index, m in enumerate(matches):
            if m.canonical is None:
                continue
            other = best.get(m.canonical)
            if other is None or _RANK[m.how] < _RANK[matches[other].how]:
                best[m.canonical] = index
        for index, m in enumerate(matches):
            if m.canonical is not None and best[m.canonical] != index:
                kept = matches[best[m.canonical]]
                warnings.warn(
                    f"{prefix}labels {kept.written!r} and {m.written!r} both match "
                    f"{m.canonical!r}; {m.written!r} is kept as written",
                    LabelWarning,
                    stacklevel=2,
                )
                matches[index] = LabelMatch(m.written, None, "none", "conflict")
            elif warn and m.how == "near":
                warnings.warn(
                    f"{prefix}label {m.written!r} read as {m.canonical!r} (near {m.via!r})",
                    LabelWarning,
                    stacklevel=2,
                )
            elif warn and m.how == "none":
                what = "none of the known names" if allowed is None else f"none of {allowed}"
                warnings.warn(
                    f"{prefix}label {m.written!r} matches {what}; kept as written (add an "
                    "alias to map it)",
                    LabelWarning,
                    stacklevel=2,
                )
        return matches

    def closest(self, written: str, candidates: Iterable[str], n: int = 3) -> list[str]:
        """The candidates nearest to ``written`` (for error messages)."""
        pool = list(candidates)
        folded = {normalise(c) or fold(c): c for c in pool}
        near = difflib.get_close_matches(normalise(written) or fold(written), folded, n, 0.4)
        return [folded[k] for k in near]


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
    one among ``among`` (``"Vastus Lateralis [uV]"`` -> ``"VL"``); unmatched labels, and
    the loser of two labels matching one name, are kept as written, with a warning. The
    labels as written go to ``metadata["written_labels"]``.
    """
    found = matcher(aliases).match_all(list(recording.labels), among, source=recording.name)
    labels = tuple(m.label for m in found)
    if labels == recording.labels or len(set(labels)) != len(labels):
        return recording  # unchanged, or a label kept as written equals another's new name
    metadata = {**recording.metadata, "written_labels": list(recording.labels)}
    return recording.replace(labels=labels, metadata=metadata)
