"""CSV tables with ``name[unit]`` headers: the toolkit's own table convention.

Format:

- comma-separated, ``.`` decimal point, UTF-8 (Latin-1 accepted for units
  such as ``°/s``); cells may be quoted;
- the first row is the header, one ``name[unit]`` cell per column, for
  example ``time[s],steering_wheel_angle[deg],speed[km/h],yaw_rate[deg/s]``;
  ``name`` is a catalog name, or a source name that ``--map`` maps; a cell
  without ``[unit]`` takes its unit from the map entry;
- one column is ``time`` (``s`` or ``ms``), strictly increasing, parsed as an
  exact decimal and stored to the nearest ns;
- every row has as many cells as the header.

Empty cells: an empty cell means "this channel was not sampled at this
instant" (multi-rate logs write one row per time stamp of any channel). The
time cell is never empty, and every row has at least one sampled channel.
``NaN``, ``inf`` and any other text that is not a number are errors.
"""

from __future__ import annotations

import csv as _csv
import io
import re
from pathlib import Path

import numpy as np

from replay.importers.common import (ChannelMap, RawTable, check_time_order, decode_text, one_line,
                                     parse_time_ns, read_bytes, resolve_name)
from trackreplay import catalog, units
from trackreplay.errors import InputError

_HEADER = re.compile(r"\s*([^\[\]]*?)\s*(?:\[([^\[\]]*)\])?\s*\Z")


def parse_header_cell(cell: str) -> tuple[str, str | None]:
    """``"yaw_rate[deg/s]"`` -> ``("yaw_rate", "deg/s")``; ``"yaw_rate"`` -> ``("yaw_rate", None)``."""
    m = _HEADER.match(cell)
    if not m or not m.group(1):
        raise ValueError(f"header cell {cell!r} is not name[unit]")
    return m.group(1), m.group(2)


def read_csv(path: str | Path, chmap: ChannelMap | None = None) -> RawTable:
    """Read a CSV file into a :class:`RawTable` (names and units as in the file)."""
    path = Path(path)
    text = decode_text(read_bytes(path))
    reader = _csv.reader(io.StringIO(text, newline=""), strict=True)
    rows, lines = [], []
    try:
        for row in reader:
            rows.append(row)
            lines.append(reader.line_num)
    except _csv.Error as exc:
        raise InputError(path, f"not a readable CSV: {one_line(exc)}", where=f"line {reader.line_num}") from None
    while rows and not rows[-1]:  # trailing blank lines are not rows
        rows.pop()
        lines.pop()
    if not rows:   # a byte-order mark or blank lines only: the file had bytes, but no text
        raise InputError(path, "no header row: the file holds no text", where="line 1")
    header, cells = rows[0], rows[1:]
    names, file_units = _header(path, header)
    time_col = _time_column(path, header, names, chmap)
    width = len(header)
    for row, line in zip(cells, lines[1:]):
        if len(row) != width:
            raise InputError(path, f"row has {len(row)} cells, the header has {width}", where=f"line {line}")
    if not cells:
        raise InputError(path, "no data rows after the header", where="line 2")

    def row_place(i: int) -> str:
        return f"line {lines[i + 1]}"

    time_ns = _times(path, [r[time_col] for r in cells], header[time_col], _time_unit(path, header, time_col,
                                                                                        names, file_units, chmap),
                     row_place)
    check_time_order(path, time_ns, row_place)
    value_cols = [j for j in range(width) if j != time_col]
    values = np.empty((len(cells), len(value_cols)))
    for k, j in enumerate(value_cols):
        place = f"column '{header[j]}'"
        values[:, k] = _column(path, [r[j] for r in cells], place, row_place)
    return RawTable(path=path, names=[names[j] for j in value_cols], units=[file_units[j] for j in value_cols],
                    time_ns=time_ns, values=values, places=[f"column '{header[j]}'" for j in value_cols],
                    row_place=row_place, time_source=names[time_col])


def _header(path: Path, header: list[str]) -> tuple[list[str], list[str | None]]:
    names, file_units, seen = [], [], {}
    for j, cell in enumerate(header):
        where = f"line 1, column {j + 1}"
        try:
            name, unit = parse_header_cell(cell)
        except ValueError as exc:
            raise InputError(path, str(exc), where=where) from None
        if name in seen:
            raise InputError(path, f"duplicate column {name!r} (also column {seen[name] + 1})", where=where)
        seen[name] = j
        names.append(name)
        file_units.append(unit)
    return names, file_units


def _time_column(path: Path, header, names, chmap) -> int:
    found = [j for j, n in enumerate(names) if resolve_name(n, chmap) == catalog.TIME]
    if not found:
        raise InputError(path, "no time column: the header needs 'time[s]' (or a --map entry mapping a column "
                               "to 'time')", where="line 1")
    if len(found) > 1:
        raise InputError(path, f"two time columns: '{header[found[0]]}' and '{header[found[1]]}'", where="line 1")
    return found[0]


def _time_unit(path, header, j, names, file_units, chmap) -> float:
    unit = file_units[j]
    if unit is None and chmap is not None and names[j] in chmap.entries:
        unit = chmap.entries[names[j]].unit
    if unit is None:
        raise InputError(path, "the time column has no unit: write time[s] or time[ms]", where=f"column '{header[j]}'")
    try:
        return units.factor(unit, "s")
    except (KeyError, ValueError) as exc:
        raise InputError(path, exc.args[0], where=f"column '{header[j]}'") from None


def _times(path, cells, header_cell, to_s, row_place) -> np.ndarray:
    out = np.empty(len(cells), dtype=np.int64)
    for i, cell in enumerate(cells):
        if not cell.strip():
            raise InputError(path, "empty time cell", where=f"{row_place(i)}, column '{header_cell}'")
        try:
            out[i] = parse_time_ns(cell, to_s)
        except ValueError as exc:
            raise InputError(path, f"time cell {exc}", where=f"{row_place(i)}, column '{header_cell}'") from None
    return out


def _column(path, cells: list[str], place: str, row_place) -> np.ndarray:
    """Cells -> float64 with NaN for empty cells; text that is not a number is an error."""
    strings = np.array([c.strip() for c in cells], dtype=str)
    empty = strings == ""
    out = np.full(len(cells), np.nan)
    try:
        out[~empty] = strings[~empty].astype(np.float64)
    except ValueError:
        for i, c in enumerate(strings):
            if c:
                try:
                    float(c)
                except ValueError:
                    raise InputError(path, f"not a number: {cells[i]!r}", where=f"{row_place(i)}, {place}") from None
        raise  # pragma: no cover - numpy rejected what float() accepts
    literal = np.flatnonzero(~empty & ~np.isfinite(out))
    if literal.size:
        i = int(literal[0])
        raise InputError(path, f"value {cells[i]!r} is not finite (leave the cell empty for 'not sampled')",
                         where=f"{row_place(i)}, {place}")
    return out
