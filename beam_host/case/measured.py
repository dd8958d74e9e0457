"""A measured FRF for ``calibrate``: |A/F| per measurement point at each force
level, read and checked from a CSV (``force,frequency,<point>...``) or from UFF
58 FRF records (accelerance, mobility or receptance, ASCII or binary;
host-and-cosim.md sections 6 and 11).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from beam_host.errors import DataFileError, read_csv
from beam_host.files import UffError, accelerance, force_level, is_uff, read_58

__all__ = ["Level", "Measurement", "MeasurementError", "read_measurement"]


class MeasurementError(DataFileError):
    """A bad measurement file: names the file, the row and the column."""


@dataclass
class Level:
    """One force level: its rows' file row numbers, frequencies (ascending) and |H|
    per point (NaN where a row left the point empty)."""

    force: float
    rows: np.ndarray
    frequency: np.ndarray
    magnitude: dict


@dataclass
class Measurement:
    path: Path
    points: tuple
    levels: list

    @property
    def count(self) -> int:
        """Measured values (rows x points given)."""
        return sum(int(np.sum(np.isfinite(m))) for lv in self.levels
                   for m in lv.magnitude.values())


def _number(path, row: int, column: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise MeasurementError(path, row, column, f"{text!r} is not a number") from None
    if not (math.isfinite(value) and value > 0):
        raise MeasurementError(path, row, column, f"{text!r}: must be a number > 0")
    return value


def _dir_name(direction: int) -> str:
    return ("+" if direction > 0 else "-") + "XYZ"[abs(direction) - 1] \
        if 1 <= abs(direction) <= 3 else f"direction {direction}"


def _read_uff_measurement(path: Path, point_names, nodes: dict, excitation) -> Measurement:
    """UFF 58 FRF records: each its response node and direction a measurement point
    (``nodes``: (node, |direction|) -> name), excited at ``excitation`` (node,
    direction) if given, with its force level; |A/F| per point per level."""
    try:
        records = read_58(path)
    except UffError as err:
        raise MeasurementError(path, None, None, str(err).split(": ", 1)[-1]) from None
    frfs = [(k, r) for k, r in enumerate(records, start=1) if r.get("func_type") == 4]
    if not frfs:
        raise MeasurementError(path, None, None, f"no UFF 58 FRF record (function type 4) "
                               f"among its {len(records)} dataset-58 records")
    known = ", ".join(f"{n} = node {k[0]} {_dir_name(k[1])}" for k, n in nodes.items())
    by_level = {}
    for k, r in frfs:
        where = f"{path}, record {k}"
        node, direction = int(r.get("rsp_node", 0)), int(r.get("rsp_dir", 0))
        name = nodes.get((node, abs(direction)))
        if name is None:
            raise MeasurementError(path, None, None, f"record {k}: the response node {node} "
                                   f"{_dir_name(direction)} is no measurement point of the "
                                   f"case ({known})")
        if excitation is not None:
            ref = (int(r.get("ref_node", 0)), abs(int(r.get("ref_dir", 0))))
            if ref != (excitation[0], abs(excitation[1])):
                raise MeasurementError(path, None, None, f"record {k}: excited at node {ref[0]} "
                                       f"{_dir_name(ref[1])}; the case excites node "
                                       f"{excitation[0]} {_dir_name(excitation[1])}")
        try:
            f, h = accelerance(r, where)
            force = force_level(r, where)
        except UffError as err:
            why = str(err).split(": ", 1)[-1]
            raise MeasurementError(path, None, None, f"record {k}: {why}") from None
        level = by_level.setdefault(force, {})
        if name in level:
            raise MeasurementError(path, None, None, f"record {k}: a second record of {name} "
                                   f"at force {force!r} N (the first is record "
                                   f"{level[name][0]})")
        level[name] = (k, f, np.abs(h))
    points = tuple(n for n in point_names if any(n in lv for lv in by_level.values()))
    levels = []
    for force, level in sorted(by_level.items()):
        freqs = np.unique(np.concatenate([f for _, f, _ in level.values()]))
        if freqs.size < 3:
            first = min(k for k, _, _ in level.values())
            raise MeasurementError(path, None, None, f"record {first}: force {force!r} N has "
                                   f"{freqs.size} frequencies; at least 3 are needed")
        if freqs[0] <= 0:
            raise MeasurementError(path, None, "frequency", "a frequency of 0 Hz: every "
                                   "frequency must be > 0")
        mags = {}
        for name in points:
            m = np.full(freqs.size, np.nan)
            if name in level:
                _, f, a = level[name]
                m[np.searchsorted(freqs, f)] = a
            mags[name] = m
        first = min(k for k, _, _ in level.values())          # the level's first record
        levels.append(Level(force, np.full(freqs.size, first), freqs, mags))
    return Measurement(path, points, levels)


def read_measurement(path, point_names, nodes: dict | None = None,
                     excitation: tuple | None = None) -> Measurement:
    """Read and check a measured FRF (module docstring); rows are numbered as in the
    file (the header is row 1), a UFF file's by record.

    Parameters
    ----------
    path : path
        The CSV file: force [N], frequency [Hz], |H| [(m/s²)/N] per point; or a
        UFF file (``.uff``, ``.unv``) of dataset-58 FRFs (accelerance, mobility or
        receptance, ASCII or binary, in their labels' units), each with its force
        level as its z-axis value (data type 13) or ``force = X N`` in an ID line.
    point_names : sequence of str
        The case's measurement points (the allowed columns).
    nodes : dict, optional
        A UFF file's responses: (node, direction 1..3) -> point name
        (:meth:`beam_host.case.Case.uff_node`); default node k +Z for point k.
    excitation : tuple, optional
        (node, direction) of the case's excitation: a UFF record excited elsewhere
        is refused.

    Raises
    ------
    MeasurementError
        Missing or unknown columns, non-numeric or non-positive values, fewer
        than three frequencies for a force level, the same frequency twice.
    """
    path = Path(path)
    if is_uff(path):
        if nodes is None:
            nodes = {(k, 3): name for k, name in enumerate(point_names, start=1)}
        return _read_uff_measurement(path, point_names, nodes, excitation)

    def check_header(header: list) -> None:
        if not header:
            raise MeasurementError(path, 1, None, "empty file: expected a header row")
        for needed in ("force", "frequency"):
            if needed not in header:
                raise MeasurementError(path, 1, needed, "missing column")
        unknown = [h for h in header if h not in ("force", "frequency") + tuple(point_names)]
        if unknown:
            raise MeasurementError(path, 1, unknown[0], f"unknown column; allowed: force, "
                                   f"frequency, {', '.join(point_names)}")
        if not any(h in point_names for h in header):
            raise MeasurementError(path, 1, None, f"no measurement point column (one or "
                                   f"more of {', '.join(point_names)})")

    header, rows = read_csv(path, check_header, MeasurementError)
    points = tuple(h for h in header if h in point_names)
    records = {}
    for i, raw in rows:
        cells = dict(zip(header, raw))
        force = _number(path, i, "force", cells["force"])
        freq = _number(path, i, "frequency", cells["frequency"])
        values = {p: (_number(path, i, p, cells[p]) if cells[p] else math.nan) for p in points}
        if all(math.isnan(v) for v in values.values()):
            raise MeasurementError(path, i, points[0], "no magnitude in this row")
        records.setdefault(force, []).append((i, freq, values))
    levels = []
    for force, recs in sorted(records.items()):
        recs.sort(key=lambda r: r[1])
        freqs = [r[1] for r in recs]
        if len(set(freqs)) < len(freqs):       # the later row of the pair (stable sort)
            dup = next(b for a, b in zip(recs, recs[1:]) if a[1] == b[1])
            raise MeasurementError(path, dup[0], "frequency", f"{dup[1]!r} Hz appears twice "
                                   f"for force {force!r} N")
        if len(recs) < 3:
            raise MeasurementError(path, recs[-1][0], "frequency", f"force {force!r} N has "
                                   f"{len(recs)} frequencies; at least 3 are needed")
        levels.append(Level(force, np.array([r[0] for r in recs]), np.array(freqs),
                            {p: np.array([r[2][p] for r in recs]) for p in points}))
    return Measurement(path, points, levels)
