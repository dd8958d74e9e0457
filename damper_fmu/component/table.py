"""A describing-function table: the tabulated damper (``bed_model = 2``,
damper-model.md sections 10 and 10.1). Standard library only (it runs inside the
FMU).

The table is a CSV file with one row per (frequency, velocity amplitude) point
and the columns ``frequency`` [Hz], ``velocity_amplitude`` [m/s], ``damping``
c [N·s/m] and ``added_mass`` m_eff [kg]. The other columns of ``python -m
damper_fmu dem``'s table (``gamma``, ``energy_per_cycle``, ``std_error``,
``coarse_error``, ``bed_rests``) may be present or blank, as in a table
measured on a shaker. Each frequency has its own amplitudes: the rows need not
form a grid.

**Interpolation** at a query (V, f), with Γ = V ω / g: at each of the two table
frequencies f_i around f, η = c / (m_p ω_i) and m_eff / m_p are interpolated
linearly in log Γ among that frequency's own rows, at the query's Γ (its
velocity there is V f / f_i); the two are then interpolated linearly in log f.
Outside a frequency's Γ range, or outside the table's frequencies, the edge
value is held and the query is reported as outside. (m_p is one number for a
table, so η and c/ω, m_eff/m_p and m_eff, interpolate alike: the table needs
neither m_p nor g.)

**A table is one hole's.** ``python -m damper_fmu dem`` writes a ``# setup:``
header with the damper parameters it was made for; :func:`setup_mismatch` names
the first of the hole's, powder's, packing's and gas's that differ from
another hole's. A setup line that does not parse is an error, never a skipped
check.

**A table is whole or refused.** A command that writes a table as it goes marks
it with ``# partial: K of N points`` until it finishes (interfaces.md, round 5);
:func:`parse_table` refuses such a table, naming how many points it holds.
"""

from __future__ import annotations

import bisect
import csv
import io
import json
import math

__all__ = ["TableError", "DescribingTable", "parse_table", "read_table", "REQUIRED",
           "SETUP_KEYS", "setup_mismatch", "wall_acceleration"]

#: The columns a table must have.
REQUIRED = ("frequency", "velocity_amplitude", "damping", "added_mass")
#: The parameters a table's describing function depends on: the hole, the powder,
#: its packing and the gas (not the paper model's coefficients).
SETUP_KEYS = ("hole_diameter", "hole_depth", "lid", "particle_density", "particle_diameter",
              "restitution", "particle_friction", "wall_friction", "packing_ratio",
              "packing_definition", "bulk_packing", "gravity", "gas_drag", "particle_modulus")
#: ... and with the gas on, also these.
GAS_KEYS = ("gas_viscosity", "gas_density")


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


def _weights(grid, x) -> tuple:
    """(i, weight of grid[i + 1], outside) for x on an increasing grid (edges held)."""
    if len(grid) == 1:
        return 0, 0.0, x != grid[0]
    if x <= grid[0]:
        return 0, 0.0, x < grid[0]
    if x >= grid[-1]:
        return len(grid) - 2, 1.0, x > grid[-1]
    i = bisect.bisect_right(grid, x) - 1
    return i, (x - grid[i]) / (grid[i + 1] - grid[i]), False


class _Frequency:
    """One table frequency's rows: log V, c and m_eff, by increasing V (at one
    frequency, log V and log Γ differ by a constant, and c and η by a factor), and
    the gas's share of the dissipation where the table has it."""

    __slots__ = ("frequency", "w", "log_v", "damping", "added_mass", "amplitudes", "gas",
                 "std_errors", "coarse_errors", "modulus_errors", "steady")

    def __init__(self, frequency, amplitudes, damping, added_mass, gas=None, std_errors=None,
                 coarse_errors=None, modulus_errors=None, steady=None):
        order = sorted(range(len(amplitudes)), key=lambda k: amplitudes[k])
        self.frequency = frequency
        self.w = 2.0 * math.pi * frequency
        self.amplitudes = tuple(amplitudes[k] for k in order)
        self.log_v = tuple(math.log(v) for v in self.amplitudes)
        self.damping = tuple(damping[k] for k in order)
        self.added_mass = tuple(added_mass[k] for k in order)
        self.gas = None if gas is None else tuple(gas[k] for k in order)
        self.std_errors = None if std_errors is None else tuple(std_errors[k] for k in order)
        self.coarse_errors = None if coarse_errors is None else \
            tuple(coarse_errors[k] for k in order)
        self.modulus_errors = None if modulus_errors is None else \
            tuple(modulus_errors[k] for k in order)
        self.steady = None if steady is None else tuple(steady[k] for k in order)

    def share(self, values, amplitude: float):
        """A column's value at ``amplitude``, linear in log V between the rows.

        Parameters
        ----------
        values : sequence of float
            One value per row (any unit).
        amplitude : float
            V at this frequency [m/s].
        """
        j, t, _ = _weights(self.log_v, math.log(amplitude)) if amplitude > 0.0 \
            else (0, 0.0, True)
        return values[j] if t == 0.0 else (1.0 - t) * values[j] + t * values[j + 1]

    def at(self, amplitude: float) -> tuple:
        """(c, m_eff, outside) at velocity amplitude ``amplitude`` here (the rows'
        values themselves at their amplitudes).

        Parameters
        ----------
        amplitude : float
            V at this frequency [m/s].
        """
        if amplitude > 0.0:
            j, t, outside = _weights(self.log_v, math.log(amplitude))
        else:
            j, t, outside = 0, 0.0, True
        if t == 0.0:
            return self.damping[j], self.added_mass[j], outside
        k = j + 1
        return ((1.0 - t) * self.damping[j] + t * self.damping[k],
                (1.0 - t) * self.added_mass[j] + t * self.added_mass[k], outside)


class DescribingTable:
    """c(V, f) and m_eff(V, f) from a table's rows (the module's interpolation).

    Parameters
    ----------
    rows : dict
        frequency [Hz] -> (amplitudes [m/s], damping [N·s/m], added_mass [kg]
        [, gas share [1] or None [, std_error [N·s/m] or None [, coarse_error
        [N·s/m] or None [, modulus_error [N·s/m] or None [, steady (1/0) or
        None]]]]]), sequences of one length.
    source : str
        Where the table came from (for messages).
    setup : dict, optional
        The ``# setup:`` header (its ``parameters``), if the table has one.
    """

    def __init__(self, rows: dict, source: str = "table", setup: dict | None = None):
        self._rows = [_Frequency(f, *rows[f]) for f in sorted(rows)]
        self.frequencies = tuple(r.frequency for r in self._rows)
        self._log_f = tuple(math.log(f) for f in self.frequencies)
        self.source = source
        self.setup = setup

    def gas_share(self, amplitude: float, frequency: float) -> float | None:
        """The gas's share of the dissipation at (V, f), linear in log Γ at the nearest
        table frequency (None if the table has no ``gas_share`` column).

        Parameters
        ----------
        amplitude, frequency : float
            V [m/s] and f [Hz].
        """
        row = self._nearest(frequency)
        if row.gas is None:
            return None
        return row.share(row.gas, amplitude * frequency / row.frequency)

    def _nearest(self, frequency: float) -> _Frequency:
        return min(self._rows, key=lambda r: abs(math.log(r.frequency / frequency)))

    def _relative(self, amplitude: float, frequency: float, columns: tuple) -> float | None:
        """The sum of ``columns`` (per-row sequences, None if a row lacks one) over c
        at (V, f), linear in log Γ at the nearest table frequency; None where one
        is missing there or c is 0."""
        row = self._nearest(frequency)
        parts = [getattr(row, name) for name in columns]
        if any(p is None for p in parts):
            return None
        v = amplitude * frequency / row.frequency
        c = row.share(row.damping, v)
        total = row.share([sum(x) for x in zip(*parts)], v)
        return total / c if c > 0.0 else None

    def relative_error(self, amplitude: float, frequency: float) -> float | None:
        """The table's total error (``std_error`` + ``coarse_error`` +
        ``modulus_error``) over c at (V, f), linear in log Γ at the nearest table
        frequency; None where one of them is unknown there (a single grain size, a
        modulus not converged, or a table without the column) or c is 0.

        Parameters
        ----------
        amplitude, frequency : float
            V [m/s] and f [Hz].
        """
        return self._relative(amplitude, frequency,
                              ("std_errors", "coarse_errors", "modulus_errors"))

    def error_parts(self, amplitude: float, frequency: float) -> dict:
        """{"statistical", "grain size", "modulus": error over c, or None where
        unknown} at (V, f), as :meth:`relative_error` (the verdict's reasons).

        Parameters
        ----------
        amplitude, frequency : float
            V [m/s] and f [Hz].
        """
        names = (("statistical", "std_errors"), ("grain size", "coarse_errors"),
                 ("modulus", "modulus_errors"))
        return {label: self._relative(amplitude, frequency, (column,))
                for label, column in names}

    def steady_at(self, amplitude: float, frequency: float) -> bool | None:
        """Whether the rows bracketing V at the nearest table frequency were all
        steady (None if the table has no ``steady`` column).

        Parameters
        ----------
        amplitude, frequency : float
            V [m/s] and f [Hz].
        """
        row = self._nearest(frequency)
        if row.steady is None:
            return None
        v = amplitude * frequency / row.frequency
        j, t, _ = _weights(row.log_v, math.log(v)) if v > 0.0 else (0, 0.0, True)
        return bool(row.steady[j]) and (t == 0.0 or bool(row.steady[j + 1]))

    def statistical_error(self, amplitude: float, frequency: float) -> float | None:
        """The table's ``std_error`` over c at (V, f), as :meth:`relative_error`; None
        where a row there has none (a single dwell, or no such column) or c is 0.

        Parameters
        ----------
        amplitude, frequency : float
            V [m/s] and f [Hz].
        """
        return self._relative(amplitude, frequency, ("std_errors",))

    def amplitudes(self, frequency: float) -> tuple:
        """The velocity amplitudes [m/s] of one table frequency's rows.

        Parameters
        ----------
        frequency : float
            One of the table's frequencies [Hz].
        """
        return self._rows[self.frequencies.index(frequency)].amplitudes

    def lookup(self, amplitude: float, frequency: float) -> tuple:
        """(c [N·s/m], m_eff [kg], outside) at V = ``amplitude`` [m/s] and f =
        ``frequency`` [Hz]; ``outside`` when the query lies outside the table (the
        frequencies, or the bracketing frequencies' Γ ranges): edge values held."""
        i, t, outside = _weights(self._log_f, math.log(frequency))
        w = 2.0 * math.pi * frequency
        parts = []
        for row, weight in ((self._rows[i], 1.0 - t), (self._rows[min(i + 1, len(self._rows) - 1)], t)):
            if weight > 0.0:
                c, m, out = row.at(amplitude * frequency / row.frequency)
                parts.append((weight, row, c, m))
                outside = outside or out
        if len(parts) == 1 and parts[0][1].frequency == frequency:
            return parts[0][2], parts[0][3], outside         # a table frequency: its rows
        # η = c / (m_p ω) and m_eff / m_p, linear in log f (held beyond the edges)
        eta = sum(weight * c / row.w for weight, row, c, _ in parts)
        return eta * w, sum(weight * m for weight, _, _, m in parts), outside

    def describe(self) -> str:
        """The table's range in words (for messages)."""
        def gammas(r):
            w = 2.0 * math.pi * r.frequency
            return f"{r.amplitudes[0] * w / 9.81:.3g}..{r.amplitudes[-1] * w / 9.81:.3g}"
        return (f"f {self.frequencies[0]:g}..{self.frequencies[-1]:g} Hz; Γ "
                + ", ".join(f"{gammas(r)} at {r.frequency:g} Hz" for r in self._rows))


def _header(lines, source: str) -> tuple:
    """(the ``# setup:`` header's object or None, the ``# partial:`` line's text or
    None) from a table's leading comment lines. A setup line that is not a JSON object
    whose ``parameters`` (if any) is an object is a TableError: a check skipped
    silently would let another hole's table through."""
    setup, partial = None, None
    for line in lines:
        text = line.strip().lstrip("\ufeff")
        if not text.startswith("#"):
            break
        if text.startswith("# setup:"):
            body = text[len("# setup:"):].strip()
            try:
                setup = json.loads(body)
            except ValueError as err:
                raise TableError(f"{source}: its '# setup:' line is not valid JSON ({err}); "
                                 "it says which hole and powder the table is for: repair it "
                                 "or remake the table") from None
            if not isinstance(setup, dict) or not isinstance(setup.get("parameters", {}),
                                                             dict):
                raise TableError(f"{source}: its '# setup:' line is not an object with "
                                 "'parameters' an object of the damper's parameters: repair "
                                 "it or remake the table")
        elif text.startswith("# partial:"):
            partial = text[len("# partial:"):].strip()
    return setup, partial


def parse_table(text: str, source: str = "table") -> DescribingTable:
    """The table in CSV ``text`` (raises TableError naming the row and column)."""
    if text.startswith("\ufeff"):
        text = text[1:]                      # a UTF-8 byte-order mark (a spreadsheet's)
    setup, partial = _header(text.splitlines(), source)
    if partial is not None:
        raise TableError(f"{source}: a partial table ({partial}): the command that writes "
                         "it has not finished; rerun it with the same --out to complete it")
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
    share = header.index("gas_share") if "gas_share" in header else None
    stat = header.index("std_error") if "std_error" in header else None
    coarse = header.index("coarse_error") if "coarse_error" in header else None
    modulus = header.index("modulus_error") if "modulus_error" in header else None
    steady = header.index("steady") if "steady" in header else None
    optional_columns = ((share, "gas_share"), (stat, "std_error"), (coarse, "coarse_error"),
                        (modulus, "modulus_error"), (steady, "steady"))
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
        optional = []
        for index, name in optional_columns:
            cell = r[index].strip() if index is not None else ""
            optional.append(_cell(source, n, name, cell, False) if cell else None)
        points[(f, v)] = (c, m, n, optional)
    if not points:
        raise TableError(f"{source}: no data rows")
    by_f = {}
    for (f, v), (c, m, _, optional) in points.items():
        columns = by_f.setdefault(f, tuple([] for _ in range(3 + len(optional))))
        for column, value in zip(columns, (v, c, m, *optional)):
            column.append(value)

    def whole(column):              # an optional column counts where every row has it
        return None if any(x is None for x in column) else column

    rows = {f: (a, cs, ms, *(whole(x) for x in rest)) for f, (a, cs, ms, *rest) in by_f.items()}
    return DescribingTable(rows, source, setup)


def read_table(path) -> DescribingTable:
    """:func:`parse_table` of a file (an unreadable file is a TableError)."""
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            text = fh.read()
    except OSError as err:
        raise TableError(f"table_file = {str(path)!r}: cannot be read "
                         f"({err.strerror})") from None
    except UnicodeDecodeError as err:
        raise TableError(f"table_file = {str(path)!r}: not a UTF-8 text file (byte "
                         f"{err.start}); a table is a CSV file") from None
    return parse_table(text, str(path))


def _same(a, b) -> bool:
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=0.0)
    return a == b


def setup_mismatch(table: DescribingTable, params) -> tuple | None:
    """(name, the table's value, the hole's value) of the first parameter of
    SETUP_KEYS (and GAS_KEYS, with the gas on) in which ``params`` (a
    DamperParameters) differs from the table's setup header; None if none does or
    the table has no header."""
    made_for = (table.setup or {}).get("parameters")
    if not made_for:
        return None
    keys = SETUP_KEYS + (GAS_KEYS if made_for.get("gas_drag", 0) else ())
    for name in keys:
        if name in made_for and not _same(made_for[name], getattr(params, name)):
            return name, made_for[name], getattr(params, name)
    return None


def wall_acceleration(velocity: float, history: list) -> float:
    """The wall's acceleration at the current input from the last ones: the
    derivative at t_n of the quadratic through the last three velocity inputs
    (second-order backward differences, any step sizes), of the line through the
    last two after one step, 0 at the first.

    ``history``: [(v_{n-1}, h_{n-1}), (v_{n-2}, h_{n-2})], newest first, h_k the
    step that started at t_k. A force −m a over [t_n, t_n+h] then does no net work
    against a sine sampled at t_n to O((ωh)³) per cycle (a backward difference
    v_n − v_{n−1} lags by h/2 and dissipates about π/N m ω at N steps a period).

    Parameters
    ----------
    velocity, history : float, list
        The current input [m/s]; the last ones, (time [s], velocity [m/s]).
    """
    if not history:
        return 0.0
    v1, h1 = history[0]
    if len(history) == 1:
        return (velocity - v1) / h1
    v2, h2 = history[1]
    return (velocity * (2.0 * h1 + h2) / (h1 * (h1 + h2)) - v1 * (h1 + h2) / (h1 * h2)
            + v2 * h1 / (h2 * (h1 + h2)))
