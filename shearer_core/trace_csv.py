"""Load-trace CSV files as data loggers write them, and fmpy's plain input format.

Accepted (docs/cosimulation.md, "A recorded trace"): UTF-8 with or without a
BOM; LF, CRLF or CR line ends; `,`, `;` or tab separators (detected from the
header); a decimal comma when the separator is not `,`; header names matched
case-insensitively with surrounding spaces and quotes removed; an optional
units row directly under the header, or units in brackets in the header
(`f1 [kN]`): `s`/`ms` for time, `N`/`kN` for loads, converted to s and N;
other column names through a `columns` mapping; blank lines, trailing
separators and extra columns ignored. Everything else is refused with a
ValueError naming the file, line, column and what was expected.

Unit conversion scales the decimal text itself (`1.234` kN is read as
`1234`, `1500` ms as `1.5`), so a trace in kN or ms gives exactly the floats
of the same trace written in N and s.

What a trace means between its samples is `loads.TraceLoads`'s: the
piecewise-linear interpolant (np.interp, fmpy's input interpolation too).
Its time derivative is the slope of the segment ahead of t, the right-hand
one at a knot (the segment starting there), 0 before the first and from the
last sample on where the ends are held; higher orders are 0. That is what
the CuttingLoad FMU answers to fmi2GetRealOutputDerivatives for a trace, and
what `shearer_host.run` passes with an input table.
"""
from __future__ import annotations

import csv
import io
import math
import re
from dataclasses import dataclass
from decimal import Decimal

TIME = "time"
LOAD_COLUMNS = ("f1", "f2", "f3", "f4")
COLUMNS = (TIME,) + LOAD_COLUMNS

# accepted unit -> power of ten to SI (s, N); matched case-insensitively
_UNITS = {TIME: {"s": 0, "ms": -3}, "load": {"n": 0, "kn": 3}}
_EXPECTED_UNIT = {TIME: "s or ms", "load": "N or kN"}
_SEPARATORS = (",", ";", "\t")
_SEPARATOR_NAMES = {",": "','", ";": "';'", "\t": "tab"}
_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")
_BRACKETED = re.compile(r"^(.*?)\s*(\[([^\]]*)\]|\(([^)]*)\))$")   # "f1 [kN]", "time (s)"


@dataclass(frozen=True)
class Trace:
    """A parsed trace: time (s) and loads f1..f4 (N) as lists, with each
    sample's line number in the file (1-based)."""

    source: str
    time: list
    loads: list
    lines: list


def parse_columns(text: str, what: str = "trace_columns") -> dict:
    """`"f1=Fx_left;f2=Fy_left"` -> {"f1": "Fx_left", "f2": "Fy_left"}; `what` names
    the parameter or option in the error message. Empty text: no mapping."""
    mapping = {}
    for entry in (text or "").split(";"):
        if not entry.strip():
            continue
        key, sep, column = entry.partition("=")
        key, column = key.strip(), column.strip()
        if not sep or not key or not column:
            raise ValueError(f"{what} = {text!r}: entry {entry.strip()!r} is not NAME=COLUMN "
                             f"(expected e.g. f1=Fx_left;f2=Fy_left, NAME one of {', '.join(COLUMNS)})")
        mapping[key] = column
    check_columns(mapping, what)
    return mapping


def check_columns(mapping: dict, what: str = "columns") -> None:
    unknown = sorted(set(mapping) - set(COLUMNS))
    if unknown:
        raise ValueError(f"{what}: unknown name(s) {', '.join(unknown)}; "
                         f"expected names among {', '.join(COLUMNS)}")
    for key, column in mapping.items():
        if not isinstance(column, str) or not column.strip():
            raise ValueError(f"{what}: the column for {key} must be a non-empty name, got {column!r}")


def read_trace(path, columns=None) -> Trace:
    """Parse a trace file (see the module docstring). `columns` maps time/f1..f4
    to the file's column names (case-insensitive); unmapped ones use their own name."""
    path = str(path)
    with open(path, "rb") as stream:   # OSError (missing file, ...) passes through as such
        raw = stream.read()
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        line = raw[:error.start].count(b"\n") + 1
        raise ValueError(f"{path}, line {line}: byte 0x{raw[error.start]:02x} is not UTF-8; "
                         "expected UTF-8 text (save the file as UTF-8)") from None
    return parse_trace(text, path, columns)


def parse_trace(text: str, source: str = "trace", columns=None) -> Trace:
    """Parse trace text; `source` names it in messages."""
    wanted = {name: name for name in COLUMNS}
    if columns:
        check_columns(columns)
        wanted.update(columns)
    rows = _rows(text)
    if not rows:
        raise ValueError(f"{source}: empty load trace; expected a header line with "
                         f"{', '.join(COLUMNS)}")
    (header_line, header), body = rows[0], rows[1:]
    names, header_units = zip(*(_split_unit(cell) for cell in header))
    index = _find_columns(source, header_line, header, names, wanted)
    units = [header_units[index[c]] for c in COLUMNS]
    unit_line = header_line
    if body and _is_units_row(body[0][1], index):
        unit_line, units_row = body.pop(0)
        for k, c in enumerate(COLUMNS):
            cell = _unit_cell(_cell(units_row, index[c]))
            if cell and units[k] and cell.lower() != units[k].lower():
                raise ValueError(f"{source}, line {unit_line}, column {_where(c, index, names, wanted)}: "
                                 f"unit {cell!r} contradicts {units[k]!r} in the header; expected one unit")
            units[k] = cell or units[k]
    scales = [_scale(source, unit_line, c, u, index, names, wanted) for c, u in zip(COLUMNS, units)]
    decimal_comma = _separator(text) != ","
    time, loads, lines = [], [], []
    for line, row in body:
        values = [_number(source, line, row, c, scale, decimal_comma, index, names, wanted)
                  for c, scale in zip(COLUMNS, scales)]
        time.append(values[0])
        loads.append(values[1:])
        lines.append(f"line {line}")
    check_samples(time, loads, source, lines, {c: _where(c, index, names, wanted) for c in COLUMNS})
    return Trace(source, time, loads, lines)


def check_samples(time, loads, source, places, columns=None) -> None:
    """Refuse a sample that is not finite, or a time that does not increase.

    time: list of s, loads: list of [f1..f4] in N; places[i] names sample i
    ("line 7", "row 3"); columns[c] names column c in messages (default: c)."""
    columns = columns or {c: c for c in COLUMNS}
    if len(time) < 2:
        raise ValueError(f"{source}: a load trace needs at least two samples, found {len(time)}")
    for i, (t, row) in enumerate(zip(time, loads)):
        for c, value in zip(COLUMNS, (t, *row)):
            if not math.isfinite(value):
                raise ValueError(f"{source}, {places[i]}, column {columns[c]}: {c} = {value!r} "
                                 "is not finite; expected a finite number")
        if i and t <= time[i - 1]:
            kind = "repeats" if t == time[i - 1] else "goes back from"
            raise ValueError(f"{source}, {places[i]}, column {columns[TIME]}: time {t!r} s {kind} "
                             f"{time[i - 1]!r} s ({places[i - 1]}); expected strictly increasing time stamps")


def fmpy_csv(time, loads) -> str:
    """The trace in fmpy's CSV input format: header `time,f1,f2,f3,f4`, one sample a
    line, every value as the shortest text that reads back to the same float."""
    lines = [",".join(COLUMNS)]
    for t, row in zip(time, loads):
        lines.append(",".join(repr(float(x)) for x in (t, *row)))
    return "\n".join(lines) + "\n"


def write_fmpy_csv(path, time, loads) -> None:
    """Write `fmpy_csv(time, loads)` to path (arrays or lists; loads shape (N, 4))."""
    with open(path, "w", newline="") as stream:
        stream.write(fmpy_csv(time, loads))


def normalize(source, target, columns=None) -> Trace:
    """Read any accepted trace file and write it in fmpy's input format."""
    trace = read_trace(source, columns)
    write_fmpy_csv(target, trace.time, trace.loads)
    return trace


# -- parsing details ----------------------------------------------------------------

def _separator(text: str) -> str:
    """The separator that occurs most often in the first non-blank line (',' on ties)."""
    first = next((line for line in text.splitlines() if line.strip()), "")
    counts = {sep: _outside_quotes(first).count(sep) for sep in _SEPARATORS}
    return max(_SEPARATORS, key=lambda sep: (counts[sep], sep == ","))


def _outside_quotes(line: str) -> str:
    return re.sub(r'"[^"]*"', "", line)


def _rows(text: str) -> list:
    """(line number, stripped cells) of every non-blank row; blank rows and rows of
    empty cells (";;;;") are skipped, line numbers kept."""
    reader = csv.reader(io.StringIO(text, newline=""), delimiter=_separator(text),
                        skipinitialspace=True)
    rows = []
    for row in reader:
        cells = [cell.strip() for cell in row]
        if any(cells):
            rows.append((reader.line_num, cells))
    return rows


def _split_unit(cell: str):
    """Header cell -> (name, unit): 'f1 [kN]' -> ('f1', 'kN'); 'f1' -> ('f1', '')."""
    match = _BRACKETED.match(cell)
    if match and match.group(1):
        unit = match.group(3) if match.group(3) is not None else match.group(4)
        return match.group(1).strip(), unit.strip()
    return cell, ""


def _find_columns(source, line, header, names, wanted) -> dict:
    """Column index of time, f1..f4: a header cell matches by its name without the
    bracketed unit, or as a whole, case-insensitively."""
    index = {}
    for c in COLUMNS:
        target = wanted[c].strip().lower()
        hits = [i for i, (cell, name) in enumerate(zip(header, names)) if target in (cell.lower(), name.lower())]
        if not hits:
            mapped = f" (mapped from {c})" if wanted[c] != c else ""
            raise ValueError(f"{source}, line {line}: no column {wanted[c]!r}{mapped} in the header "
                             f"{[n for n in names if n]}; expected columns {', '.join(wanted[k] for k in COLUMNS)} "
                             "(map other names: columns={'time': 'Zeit'}, the FMU's trace_columns or "
                             "--columns 'time=Zeit;f1=Fx_left')")
        if len(hits) > 1:
            raise ValueError(f"{source}, line {line}: column {wanted[c]!r} appears "
                             f"{len(hits)} times (columns {', '.join(str(i + 1) for i in hits)}); "
                             "expected it once")
        index[c] = hits[0]
    return index


def _where(c, index, names, wanted) -> str:
    """How a column is named in messages: its position, its name in the file, the load."""
    name = names[index[c]]
    return f"{index[c] + 1} ({name!r})" if name.lower() == c else f"{index[c] + 1} ({name!r}, {c})"


def _unit_cell(cell: str) -> str:
    """A units-row cell without its brackets: '[kN]', '(kN)' and 'kN' -> 'kN'."""
    match = re.fullmatch(r"\[\s*(.*?)\s*\]|\(\s*(.*?)\s*\)", cell)
    return cell if match is None else (match.group(1) if match.group(1) is not None else match.group(2))


def _cell(row, i) -> str:
    return row[i] if i < len(row) else ""


def _is_units_row(row, index) -> bool:
    """A row directly under the header whose used cells hold no number is a units row."""
    cells = [_cell(row, index[c]) for c in COLUMNS]
    return not any(_NUMBER.fullmatch(cell.replace(",", ".")) for cell in cells)


def _scale(source, line, c, unit, index, names, wanted) -> int:
    kind = TIME if c == TIME else "load"
    if not unit:
        return 0
    power = _UNITS[kind].get(unit.lower())
    if power is None:
        raise ValueError(f"{source}, line {line}, column {_where(c, index, names, wanted)}: "
                         f"unknown unit {unit!r}; expected {_EXPECTED_UNIT[kind]}")
    return power


def _number(source, line, row, c, scale, decimal_comma, index, names, wanted) -> float:
    cell = _cell(row, index[c])
    text = cell.replace(",", ".") if decimal_comma else cell
    unit = "s" if c == TIME else "N"
    if not _NUMBER.fullmatch(text):
        if cell.lower().lstrip("+-") in ("nan", "inf", "infinity"):
            found = f"{cell!r}, not finite"
        else:
            found = "an empty cell" if not cell else repr(cell)
        comma = " (decimal comma allowed)" if decimal_comma else ""
        raise ValueError(f"{source}, line {line}, column {_where(c, index, names, wanted)}: found {found}; "
                         f"expected a finite number{comma}")
    value = float(Decimal(text).scaleb(scale)) if scale else float(text)
    if not math.isfinite(value):
        raise ValueError(f"{source}, line {line}, column {_where(c, index, names, wanted)}: {cell!r} "
                         f"overflows to {value!r} {unit}; expected a finite number")
    return value
