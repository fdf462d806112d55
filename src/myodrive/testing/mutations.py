"""Deterministic mutations of a seed file, for fuzzing the readers.

:func:`mutate` draws one mutation with a :class:`random.Random` and returns its name and
the mutated bytes; the same seed bytes and the same generator state give the same mutant.
Text mutations work on lines and cells (truncation, inserted, deleted, repeated or
swapped lines, NaN/inf/empty/garbage cells, wrong delimiters, a byte-order mark, CR/CRLF
line ends); binary mutations on bytes (truncation, flips, runs of 0x00/0xFF, extreme
integers in the header, random garbage). :func:`mutate_xlsx` mutates an xlsx workbook at
the zip level or, more usefully, in its sheet XML (cell values and types, rows, sheets).
"""

from __future__ import annotations

import io
import random
import re
import struct
import zipfile
from collections.abc import Callable

Mutation = Callable[[bytes, random.Random], bytes]

_CELLS = (
    "nan",
    "NaN",
    "inf",
    "-inf",
    "",
    " ",
    "1e309",
    "0x10",
    "--1",
    "1,5",
    "\x00",
    "é",
    "1e-400",
)
_DELIMITERS = (";", "\t", " ", ",,", "|")


def _truncate(data: bytes, rng: random.Random) -> bytes:
    return data[: rng.randrange(len(data))] if data else data


def _flip(data: bytes, rng: random.Random) -> bytes:
    out = bytearray(data)
    for _ in range(rng.choice((1, 1, 2, 4, 16))):
        if out:
            out[rng.randrange(len(out))] ^= 1 << rng.randrange(8)
    return bytes(out)


def _run(data: bytes, rng: random.Random) -> bytes:
    if not data:
        return data
    start = rng.randrange(len(data))
    length = rng.choice((1, 2, 4, 8, 64, 512))
    fill = rng.choice((b"\x00", b"\xff", b"\x7f"))
    return data[:start] + fill * length + data[start + length :]


def _header_integer(data: bytes, rng: random.Random) -> bytes:
    """An extreme 1-, 2-, 4- or 8-byte integer written into the first 2 KiB."""
    if len(data) < 16:
        return _flip(data, rng)
    width, code = rng.choice(((1, "<B"), (2, "<H"), (2, "<h"), (4, "<I"), (4, "<i"), (8, "<Q")))
    limit = 1 << (8 * width)
    value = rng.choice((0, 1, limit // 2 - 1, limit - 1, rng.randrange(limit)))
    if code.endswith(("h", "i")) and value >= limit // 2:
        value -= limit
    at = rng.randrange(min(len(data), 2048) - width)
    return data[:at] + struct.pack(code, value) + data[at + width :]


def _ascii_field(data: bytes, rng: random.Random) -> bytes:
    """A run of printable digits, signs or spaces written into the first 2 KiB."""
    if len(data) < 16:
        return _flip(data, rng)
    text = rng.choice((b"-1", b"0", b"99999999", b"1e308", b"nan", b"   ", b"-0.5", b"12x"))
    at = rng.randrange(min(len(data), 2048) - len(text))
    return data[:at] + text + data[at + len(text) :]


def _garbage(data: bytes, rng: random.Random) -> bytes:
    return rng.randbytes(rng.choice((1, 16, 512, 4096, max(1, len(data)))))


def _lines(data: bytes) -> list[bytes]:
    return re.split(rb"(?<=\n)", data) if data else [b""]


def _line_edit(data: bytes, rng: random.Random) -> bytes:
    lines = _lines(data)
    k = rng.randrange(len(lines))
    action = rng.choice(("delete", "insert", "duplicate", "swap", "blank"))
    if action == "delete":
        del lines[k]
    elif action == "insert":
        lines.insert(k, rng.choice((b"\n", b"# x = 1\n", b"1,2,3\n", b"abc\n", lines[k][::-1])))
    elif action == "duplicate":
        lines.insert(k, lines[k])
    elif action == "swap" and len(lines) > 1:
        j = rng.randrange(len(lines))
        lines[k], lines[j] = lines[j], lines[k]
    else:
        lines[k] = b"\n"
    return b"".join(lines)


def _cell(data: bytes, rng: random.Random) -> bytes:
    lines = _lines(data)
    k = rng.randrange(len(lines))
    separator = b"\t" if b"\t" in lines[k] else b","
    cells = lines[k].rstrip(b"\r\n").split(separator)
    ending = lines[k][len(lines[k].rstrip(b"\r\n")) :]
    cells[rng.randrange(len(cells))] = rng.choice(_CELLS).encode("utf-8")
    lines[k] = separator.join(cells) + ending
    return b"".join(lines)


def _delimiter(data: bytes, rng: random.Random) -> bytes:
    new = rng.choice(_DELIMITERS).encode()
    old = b"\t" if data.count(b"\t") > data.count(b",") else b","
    if rng.random() < 0.5:
        return data.replace(old, new)
    lines = _lines(data)
    k = rng.randrange(len(lines))
    lines[k] = lines[k].replace(old, new)
    return b"".join(lines)


def _bom(data: bytes, rng: random.Random) -> bytes:
    return rng.choice((b"\xef\xbb\xbf", b"\xff\xfe", b"\xfe\xff")) + data


def _line_ends(data: bytes, rng: random.Random) -> bytes:
    plain = data.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
    return plain.replace(b"\n", rng.choice((b"\r\n", b"\r", b"\n\n", b"\n\r")))


TEXT_MUTATIONS: dict[str, Mutation] = {
    "truncate": _truncate,
    "flip": _flip,
    "line": _line_edit,
    "cell": _cell,
    "delimiter": _delimiter,
    "bom": _bom,
    "line_ends": _line_ends,
    "garbage": _garbage,
}
BINARY_MUTATIONS: dict[str, Mutation] = {
    "truncate": _truncate,
    "flip": _flip,
    "run": _run,
    "header_integer": _header_integer,
    "ascii_field": _ascii_field,
    "garbage": _garbage,
}


def mutate(data: bytes, rng: random.Random, text: bool) -> tuple[str, bytes]:
    """One random mutation of ``data`` (text or binary operators); (name, mutant)."""
    table = TEXT_MUTATIONS if text else BINARY_MUTATIONS
    name = rng.choice(sorted(table))
    mutant = table[name](data, rng)
    if rng.random() < 0.2:
        second = rng.choice(sorted(table))
        name, mutant = f"{name}+{second}", table[second](mutant, rng)
    return name, mutant


_XML_VALUE = re.compile(rb"<v>([^<]*)</v>")
_XML_EDITS = (
    (b"<v>", b"<v>nan"),
    (b"<v>", b"<v>x"),
    (b"<v>", b"<v>1e999"),
    (b't="n"', b't="s"'),
    (b"<c ", b'<c t="s" '),
    (b"<c ", b'<c t="b" '),
    (b"<row ", b'<row r="0" '),
    (b'r="A', b'r="ZZZ'),
    (b"</sheetData>", b""),
)


def _xml_mutation(xml: bytes, rng: random.Random) -> tuple[str, bytes]:
    action = rng.choice(("value", "edit", "delete_row", "truncate", "empty"))
    if action == "value":
        values = list(_XML_VALUE.finditer(xml))
        if values:
            hit = rng.choice(values)
            new = rng.choice((b"", b"nan", b"inf", b"-1e308", b"abc", b"99999999", b"1.5.2"))
            return "xml_value", xml[: hit.start(1)] + new + xml[hit.end(1) :]
    if action == "edit":
        old, new = rng.choice(_XML_EDITS)
        count = xml.count(old)
        if count:
            nth = rng.randrange(count)
            at = -1
            for _ in range(nth + 1):
                at = xml.index(old, at + 1)
            return "xml_edit", xml[:at] + new + xml[at + len(old) :]
    if action == "delete_row":
        rows = list(re.finditer(rb"<row[ >].*?</row>", xml, flags=re.S))
        if rows:
            hit = rng.choice(rows)
            return "xml_delete_row", xml[: hit.start()] + xml[hit.end() :]
    if action == "empty":
        return "xml_empty", b""
    return "xml_truncate", xml[: rng.randrange(max(1, len(xml)))]


def mutate_xlsx(data: bytes, rng: random.Random) -> tuple[str, bytes]:
    """One mutation of an xlsx workbook: a zip-level byte mutation (a quarter of the
    cases) or an edit of one member's XML (sheets most often), re-zipped."""
    if rng.random() < 0.25:
        name, mutant = mutate(data, rng, text=False)
        return f"zip_{name}", mutant
    with zipfile.ZipFile(io.BytesIO(data)) as source:
        members = {info.filename: source.read(info) for info in source.infolist()}
    sheets = sorted(m for m in members if m.startswith("xl/worksheets/"))
    others = sorted(m for m in members if m.endswith(".xml") and m not in sheets)
    if rng.random() < 0.1:
        target = rng.choice(sorted(members))
        del members[target]
        name = f"zip_drop:{target}"
    else:
        target = rng.choice(sheets if sheets and rng.random() < 0.8 else others or sheets)
        kind, members[target] = _xml_mutation(members[target], rng)
        name = f"{kind}:{target}"
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as target_zip:
        for member, content in members.items():
            target_zip.writestr(member, content)
    return name, out.getvalue()
