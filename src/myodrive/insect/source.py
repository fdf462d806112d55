"""The animal's recordings from a user's files: levator and depressor EMG chosen by label,
the joint angle from the same file or another one, units read and converted.

Rules, in order:

- **Files.** One file holding both signals (an HDF5 with an EMG and an angle recording, or
  any file :func:`myodrive.io.read` knows with both at one rate), or an EMG file plus an
  angle file (e.g. two CSVs with ``time_s,<labels>`` headers, each at its own rate).
- **Channels by label, never by position.** The levator and depressor are the channels
  whose labels match ``levator`` and ``depressor`` by the rule of :mod:`myodrive.io.labels`
  (``"Lev"``, ``"levator [mV]"``, ``"trochanteral depressor"``, ``"Ds"``, ...), or the labels
  given. The angle is the channel matching ``CTr`` (``"angle"``, ``"joint angle"``,
  ``"CTr [deg]"``), or the one channel in degrees or radians.
- **Units** come from the channel's unit, else from the label (``"lev [mV]"``,
  ``"lev_uV"``): EMG in V, mV or uV is converted to mV, the angle in deg or rad to deg;
  a channel without a unit, or in a unit of another quantity, is refused.
- The angle is resampled to the animal's video rate (250 Hz) when recorded at another
  rate; the EMG must be fast enough for [rutter-insect]'s 224/279.5 Hz low-pass after slowing
  by sqrt(20) (at least 2.5 kHz).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np

from myodrive.datasets.cockroach import VIDEO_RATE_HZ
from myodrive.errors import FileFormatError, ParameterError
from myodrive.insect.data import EMG_STOP_HZ, SLOW_BY
from myodrive.io import read
from myodrive.io.label_text import split_unit
from myodrive.io.labels import (
    AmbiguousLabelError,
    LabelMatcher,
    MissingChannelError,
    matcher,
)
from myodrive.preprocess import Resample
from myodrive.recording import Recording
from myodrive.units import convert, parse_unit, quantity

ANGLE_RATE_HZ = VIDEO_RATE_HZ  # the animal's video rate the preprocessing expects
MIN_EMG_RATE_HZ = 2.0 * EMG_STOP_HZ * SLOW_BY  # the low-pass's stop edge, before slowing

Aliases = Mapping[str, Iterable[str]] | str | Path | None


def _unit_of(rec: Recording, label: str) -> str | None:
    written = rec.unit(label).strip()
    return parse_unit(written) if written else split_unit(label)[1]


def _find(
    recordings: list[Recording], wanted: str, given: str | None, labels: LabelMatcher, source: str
) -> tuple[Recording, str]:
    """The (recording, label) of the one channel matching ``wanted`` (or named ``given``)."""
    hits = []
    for rec in recordings:
        for label in rec.labels:
            if given is not None:
                if label.strip() == given.strip() or split_unit(label)[0] == given.strip():
                    hits.append((rec, label))
            elif labels.match(label, [wanted]).canonical is not None:
                hits.append((rec, label))
    every = [label for rec in recordings for label in rec.labels]
    option = f"--{wanted}" if wanted != "CTr" else "--angle-label"
    if not hits:
        what = f"no channel labelled {given!r}" if given else f"no channel for the {wanted}"
        close = labels.closest(given or wanted, every)
        hint = f"; closest: {close}" if close else ""
        raise MissingChannelError(
            f"{source}: {what}; the file has {every}{hint}. Name it with {option} LABEL"
        )
    if len(hits) > 1:
        raise AmbiguousLabelError(
            f"{source}: {[label for _, label in hits]} all match the {wanted}; name one "
            f"with {option} LABEL"
        )
    return hits[0]


def _channel(rec: Recording, label: str, target: str, name: str, source: str) -> Recording:
    unit = _unit_of(rec, label)
    want = quantity(target)
    if unit is None or quantity(unit) != want:
        seen = rec.unit(label) or "none"
        raise FileFormatError(
            source,
            f"channel {label!r} ({name}) has unit {seen!r}: write its unit as {want} "
            f"(e.g. '{split_unit(label)[0]} [{target}]'); V, mV, uV or deg, rad are converted",
        )
    data = convert(rec.channel(label), unit, target)
    return Recording(data, rec.fs, (name,), (target,), t0=rec.t0, name=name)


def _angle(
    recordings: list[Recording], labels: LabelMatcher, source: str, given: str | None
) -> tuple[Recording, str]:
    try:
        return _find(recordings, "CTr", given, labels, source)
    except MissingChannelError:
        if given is not None:
            raise
        in_degrees = [
            (rec, label)
            for rec in recordings
            for label in rec.labels
            if quantity(_unit_of(rec, label) or "") == "angle"
        ]
        if len(in_degrees) != 1:
            raise
        return in_degrees[0]


def load_animal(
    emg_file: str | Path,
    angle_file: str | Path | None = None,
    *,
    levator: str | None = None,
    depressor: str | None = None,
    angle_label: str | None = None,
    aliases: Aliases = None,
) -> tuple[Recording, Recording]:
    """The animal's EMG (levator, depressor [mV]) and CTr angle [deg, 250 Hz] from files.

    Parameters
    ----------
    emg_file
        A file holding the EMG (and the angle, when ``angle_file`` is None).
    angle_file
        A file holding the angle, at its own rate.
    levator, depressor, angle_label
        The channels' labels as written in the files; by default found by the matching rule.
    aliases
        Extra label aliases (mapping or TOML file) for the matching rule.

    Raises
    ------
    MissingChannelError, AmbiguousLabelError
        A channel is absent or several match (the message says which option names it).
    FileFormatError
        A channel without a unit or in the wrong quantity; the two EMG channels at
        different rates or starts.
    ParameterError
        EMG sampled too slowly for [rutter-insect]'s preprocessing.
    """
    labels = matcher(aliases)
    source = str(emg_file)
    recordings = read(emg_file)
    lev_rec, lev_label = _find(recordings, "levator", levator, labels, source)
    dep_rec, dep_label = _find(recordings, "depressor", depressor, labels, source)
    if lev_rec is not dep_rec and (lev_rec.fs != dep_rec.fs or lev_rec.t0 != dep_rec.t0):
        raise FileFormatError(source, "the levator and depressor are at different rates")
    lev = _channel(lev_rec, lev_label, "mV", "levator", source)
    dep = _channel(dep_rec, dep_label, "mV", "depressor", source)
    if lev.n_samples != dep.n_samples:
        raise FileFormatError(source, "the levator and depressor differ in length")
    if lev.fs < MIN_EMG_RATE_HZ:
        raise ParameterError(
            f"{source}: EMG at {lev.fs:g} Hz; [rutter-insect]'s preprocessing (slowed by sqrt(20), "
            f"low-passed 224/279.5 Hz) needs at least {MIN_EMG_RATE_HZ:.0f} Hz"
        )
    emg = Recording(
        np.vstack([lev.data, dep.data]),
        lev.fs,
        ("levator", "depressor"),
        ("mV", "mV"),
        t0=lev.t0,
        name="emg",
        metadata={"source": source, "channels": {"levator": lev_label, "depressor": dep_label}},
    )
    angle_source = source if angle_file is None else str(angle_file)
    angle_recs = recordings if angle_file is None else read(angle_file)
    rec, label = _angle(angle_recs, labels, angle_source, angle_label)
    angle = _channel(rec, label, "deg", "CTr", angle_source)
    metadata = {"source": angle_source, "channel": label, "recorded_rate_hz": angle.fs}
    if angle.fs != ANGLE_RATE_HZ:
        angle = Resample(fs_hz=ANGLE_RATE_HZ).offline(angle)
    return emg, angle.replace(name="angle", metadata=metadata)
