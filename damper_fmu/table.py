"""A describing-function table: the tabulated damper (``bed_model = 2``,
damper-model.md section 10). Standard library only (it runs inside the FMU).

The table is a CSV file with one row per (frequency, velocity amplitude) point
and the columns ``frequency`` [Hz], ``velocity_amplitude`` [m/s], ``damping``
c [N·s/m] and ``added_mass`` m_eff [kg]. The other columns of
``python -m damper_fmu dem``'s table (``gamma``, ``energy_per_cycle``,
``std_error``, ``bed_rests``) may be present or blank, as in a table measured
on a shaker. The points must form a full grid: every frequency with every
amplitude. c and m_eff are interpolated bilinearly in (log V, f) and clamped
outside the grid.
"""

from __future__ import annotations

import bisect
import csv
import io
import math

__all__ = ["TableError", "DescribingTable", "parse_table", "read_table", "REQUIRED"]

#: The columns a table must have.
REQUIRED = ("frequency", "velocity_amplitude", "damping", "added_mass")


class TableError(ValueError):
    """A malformed table: the message names the file, the row and the column."""


def _cell(source: str, row: int, column: str, text: str, positive: bool) -> float:
    try:
        value = float(text)
    except ValueError:
        raise TableError(f"{source}, row {row}, column {column!r}: {text!r} is not a "
                         "number") from None
    if not math.isfinite(value) or (positive and value <= 0.0):
        raise TableError(f"{source}, row {row}, column {column!r}: {text!r} must be "
                         + ("> 0" if positive else "finite"))
    return value


class DescribingTable:
    """c(V, f) and m_eff(V, f) on a grid, interpolated bilinearly in (log V, f).

    Parameters
    ----------
    frequencies : sequence of float
        The grid's frequencies [Hz], increasing.
    amplitudes : sequence of float
        The grid's velocity amplitudes [m/s], increasing.
    damping, added_mass : sequence of sequence of float
        c [N·s/m] and m_eff [kg], indexed [frequency][amplitude].
    source : str
        Where the table came from (for messages).
    """

    def __init__(self, frequencies, amplitudes, damping, added_mass, source: str = "table"):
        self.frequencies = tuple(frequencies)
        self.amplitudes = tuple(amplitudes)
        self._log_v = tuple(math.log(v) for v in self.amplitudes)
        self.damping = tuple(tuple(r) for r in damping)
        self.added_mass = tuple(tuple(r) for r in added_mass)
        self.source = source

    @staticmethod
    def _weights(grid, x) -> tuple:
        """(i, weight of grid[i + 1], clamped) for x on an increasing grid."""
        if len(grid) == 1:
            return 0, 0.0, x != grid[0]
        if x <= grid[0]:
            return 0, 0.0, x < grid[0]
        if x >= grid[-1]:
            return len(grid) - 2, 1.0, x > grid[-1]
        i = bisect.bisect_right(grid, x) - 1
        return i, (x - grid[i]) / (grid[i + 1] - grid[i]), False

    def lookup(self, amplitude: float, frequency: float) -> tuple:
        """(c [N·s/m], m_eff [kg], clamped) at V = ``amplitude`` [m/s] and f =
        ``frequency`` [Hz]; ``clamped`` when (V, f) lies outside the grid (the
        values are then the nearest edge's)."""
        if amplitude > 0.0:
            j, wv, cv = self._weights(self._log_v, math.log(amplitude))
        else:
            j, wv, cv = 0, 0.0, True
        i, wf, cf = self._weights(self.frequencies, frequency)
        out = []
        for values in (self.damping, self.added_mass):
            def at(a, b):
                return values[min(a, len(values) - 1)][min(b, len(values[0]) - 1)]
            low = (1.0 - wv) * at(i, j) + wv * at(i, j + 1) if wv else at(i, j)
            high = (1.0 - wv) * at(i + 1, j) + wv * at(i + 1, j + 1) if wv else at(i + 1, j)
            out.append((1.0 - wf) * low + wf * high if wf else low)
        return out[0], out[1], cv or cf


def parse_table(text: str, source: str = "table") -> DescribingTable:
    """The table in CSV ``text`` (raises TableError naming the row and column)."""
    reader = csv.reader(io.StringIO(text))
    rows = [(n, r) for n, r in enumerate(reader, start=1)
            if r and any(c.strip() for c in r) and not r[0].lstrip().startswith("#")]
    if not rows:
        raise TableError(f"{source}: empty (no header row)")
    header_row, header = rows[0]
    header = [c.strip() for c in header]
    for name in REQUIRED:
        if name not in header:
            raise TableError(f"{source}, row {header_row}: no column {name!r} (a table has "
                             f"{', '.join(REQUIRED)})")
    col = {name: header.index(name) for name in REQUIRED}
    points = {}
    for n, r in rows[1:]:
        if len(r) != len(header):
            raise TableError(f"{source}, row {n}: {len(r)} fields, the header has "
                             f"{len(header)}")
        f = _cell(source, n, "frequency", r[col["frequency"]].strip(), True)
        v = _cell(source, n, "velocity_amplitude", r[col["velocity_amplitude"]].strip(), True)
        c = _cell(source, n, "damping", r[col["damping"]].strip(), False)
        m = _cell(source, n, "added_mass", r[col["added_mass"]].strip(), False)
        if (f, v) in points:
            raise TableError(f"{source}, row {n}: the point f = {f!r} Hz, V = {v!r} m/s "
                             f"again (first in row {points[(f, v)][2]})")
        points[(f, v)] = (c, m, n)
    if not points:
        raise TableError(f"{source}: no data rows")
    freqs = sorted({f for f, _ in points})
    amps = sorted({v for _, v in points})
    for f in freqs:
        for v in amps:
            if (f, v) not in points:
                raise TableError(f"{source}: no row for f = {f!r} Hz, V = {v!r} m/s (the "
                                 "points must form a grid: every frequency with every "
                                 "velocity_amplitude)")
    return DescribingTable(freqs, amps, [[points[(f, v)][0] for v in amps] for f in freqs],
                           [[points[(f, v)][1] for v in amps] for f in freqs], source)


def read_table(path) -> DescribingTable:
    """:func:`parse_table` of a file (an unreadable file is a TableError)."""
    try:
        with open(path, newline="") as fh:
            text = fh.read()
    except OSError as err:
        raise TableError(f"table_file = {str(path)!r}: cannot be read "
                         f"({err.strerror})") from None
    return parse_table(text, str(path))
