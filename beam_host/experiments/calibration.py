"""``python -m beam_host calibrate``: fit damper knobs to a measured FRF.

The measurement is a CSV with a header row: ``force`` [N] (the excitation
amplitude of that measurement), ``frequency`` [Hz], and one or more of the
structure's measurement points holding |H| [(m/s2)/N]; rows of several force
levels may share the file. The excitation point is the case's.

The fit is least squares on log10|H| over every given point and row. The
forward model is harmonic balance of the loaded structure through the damper
FMU (or in process) at each row's force level, the frequencies of a level
swept upward (the damped branch, as a rig's sweep). The knobs
(:data:`KNOBS`) are fitted in log scale within their allowed ranges (e_b,
which may be 0, linearly). Each fitted value comes with its relative
standard deviation from the Jacobian at the optimum,
s^2 (J^T J)^-1 with s^2 = sum r^2 / (n - p), and the residual: a residual
far above the measurement noise says the model cannot represent the data
(model-form error).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.optimize

from beam_host.case import Case
from beam_host.errors import DataFileError, InputError, read_csv
from beam_host.files import UffError, accelerance, force_level, read_58
from beam_host.runtime import own
from beam_host.solvers.harmonic import DampingCurve, harmonic_balance
from beam_host.structures.structure import assemble

__all__ = ["KNOBS", "DEFAULT_FIT", "TABLE_FIT", "default_fit", "Measurement", "MeasurementError", "read_measurement",
           "Calibration", "calibrate", "forward"]


@dataclass(frozen=True)
class Knob:
    """A fittable parameter: where it lives in the case, its range, its scale."""

    name: str
    lower: float
    upper: float
    grid: tuple
    log: bool = True
    #: finite-difference step of the Jacobian, relative to max(1, |x|) in the search scale
    diff_step: float = 1e-4

    def get(self, case: Case) -> float:
        if self.name == "zeta":
            return case.zeta
        return float(getattr(case.damper, self.name))

    def set(self, case: Case, value: float) -> Case:
        if self.name == "zeta":
            return case.with_options(zeta=value)
        return case.with_options(**{self.name: value})

    def to_x(self, value: float) -> float:
        return math.log(value) if self.log else value

    def from_x(self, x: float) -> float:
        return math.exp(x) if self.log else x


def _decades(first: int, last: int, per_decade: int = 1) -> tuple:
    return tuple(10.0 ** (k / per_decade) for k in range(first * per_decade,
                                                          last * per_decade + 1))


#: The knobs ``--fit`` takes; ranges inside the allowed ones (I_2D > 0, 0 < kappa <= 100,
#: 0 <= zeta < 1, 0 <= e_b < 1), finite for a log-scale search; ``grid`` the values
#: of the coarse search for starting points (the plausible range).
KNOBS = {
    "strain_rate_invariant": Knob("strain_rate_invariant", 1e-6, 1e12, _decades(0, 8)),
    "damping_scale": Knob("damping_scale", 1e-4, 100.0, _decades(-2, 1, 2)),
    "zeta": Knob("zeta", 1e-6, 0.5, _decades(-4, -1)),
    # the bed's describing function is a simulation of the bouncing bed, rough on
    # scales below a few 0.01 in e_b (impact sequences change; chaotic at large
    # Gamma): a coarse step
    "bed_restitution": Knob("bed_restitution", 0.0, 0.99, tuple(np.arange(10) / 10), log=False,
                            diff_step=0.05),
}
#: Frequencies per force level in the coarse search (every k-th measured one).
COARSE_FREQUENCIES = 12
#: Local searches: from the best local minima of the coarse search.
GRID_STARTS = 3
#: Steps per period of the bed's describing functions in the fit (bed_model = 1): the
#: misfit must be smooth on the scale of the Jacobian's steps (+-0.4 % rough in e_b,
#: against +-1.5 % at harmonic balance's default 128).
BED_STEPS = 512
DEFAULT_FIT = ("strain_rate_invariant", "damping_scale")
#: The knobs fitted by default with a describing-function table (bed_model 2).
TABLE_FIT = ("damping_scale",)


def default_fit(case) -> tuple:
    """The knobs :func:`calibrate` fits when none are named: κ on a table
    (bed_model 2), else the paper model's I_2D and κ."""
    return TABLE_FIT if case.bed_model == 2 else DEFAULT_FIT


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
            raise MeasurementError(path, k, None, f"the response node {node} "
                                   f"{_dir_name(direction)} is no measurement point of the "
                                   f"case ({known})")
        if excitation is not None:
            ref = (int(r.get("ref_node", 0)), abs(int(r.get("ref_dir", 0))))
            if ref != (excitation[0], abs(excitation[1])):
                raise MeasurementError(path, k, None, f"excited at node {ref[0]} "
                                       f"{_dir_name(ref[1])}; the case excites node "
                                       f"{excitation[0]} {_dir_name(excitation[1])}")
        try:
            f, h = accelerance(r, where)
            force = force_level(r, where)
        except UffError as err:
            raise MeasurementError(path, k, None, str(err).split(": ", 1)[-1]) from None
        level = by_level.setdefault(force, {})
        if name in level:
            raise MeasurementError(path, k, None, f"a second record of {name} at force "
                                   f"{force!r} N (the first is record {level[name][0]})")
        level[name] = (k, f, np.abs(h))
    points = tuple(n for n in point_names if any(n in lv for lv in by_level.values()))
    levels = []
    for force, level in sorted(by_level.items()):
        freqs = np.unique(np.concatenate([f for _, f, _ in level.values()]))
        if freqs.size < 3:
            raise MeasurementError(path, min(k for k, _, _ in level.values()), "frequency",
                                   f"force {force!r} N has {freqs.size} frequencies; at "
                                   "least 3 are needed")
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
    if path.suffix.lower() in (".uff", ".unv"):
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


def forward(case: Case, measurement: Measurement, curve: DampingCurve) -> list:
    """|H| of the model at every measured row and point: a list (per level) of
    {point: array}. ``curve`` must hold the case's damper parameters."""
    loaded = assemble(case, "loaded", curve.rigid_masses)
    index = {name: i for i, name in enumerate(loaded.point_names)}
    out = []
    for lv in measurement.levels:
        res = harmonic_balance(loaded, lv.frequency, case.excite_point, lv.force, curve)
        out.append({p: np.abs(res.H[:, index[p]]) for p in measurement.points})
    return out


@dataclass
class Calibration:
    """What a fit gave. ``fitted``: name -> (value, relative standard deviation);
    ``residual_rms`` of log10|H|; ``case`` the calibrated case; ``model`` the
    fitted |H| at every measured row (as :func:`forward`); ``searches`` every local
    search: its start, its end and its residual rms."""

    fitted: dict
    residual_rms: float
    converged: bool
    evaluations: int
    seconds: float
    case: Case
    measurement: Measurement
    model: list
    message: str = ""
    searches: list = field(default_factory=list)
    #: the damper FMU the fit ran (None: the built one)
    fmu_path: object = None
    #: the fitted model on a fine grid over each level's measured bands: per level a
    #: list of (grid [Hz], {point: |H| [(m/s²)/N]}) per band (what the figure draws)
    curves: list = field(default_factory=list)


def _residuals(case, measurement, curve, knobs, x) -> tuple:
    trial = case
    for knob, xi in zip(knobs, x):
        trial = knob.set(trial, knob.from_x(float(xi)))
    curve.reconfigure(trial.dampers)
    model = forward(trial, measurement, curve)
    r = []
    for lv, mod in zip(measurement.levels, model):
        for p in measurement.points:
            keep = np.isfinite(lv.magnitude[p])
            r.append(np.log10(mod[p][keep]) - np.log10(lv.magnitude[p][keep]))
    return np.concatenate(r), trial, model


def _subsample(measurement: Measurement, count: int) -> Measurement:
    """Every k-th frequency of each level, at most about ``count`` of them."""
    levels = []
    for lv in measurement.levels:
        cut = slice(0, None, max(1, math.ceil(len(lv.frequency) / count)))
        levels.append(Level(lv.force, lv.rows[cut], lv.frequency[cut],
                            {p: m[cut] for p, m in lv.magnitude.items()}))
    return Measurement(measurement.path, measurement.points, levels)


def _coarse_starts(cost, knobs, limit: int) -> list:
    """Starting points for the local searches, best first, at most ``limit``; x in
    the search scale.

    The knobs other than damping_scale run over their coarse grids
    (:attr:`Knob.grid`); at each grid point damping_scale, the overall level of
    the powder's damping, is fitted alone (bounded scalar search of ``cost``), so
    the narrow valley along which I_2D and kappa trade is followed rather than
    sampled. The starts are the grid points lower than all their neighbours.
    """
    import scipy.ndimage

    scale = [i for i, k in enumerate(knobs) if k.name == "damping_scale"]
    shaped = [i for i, k in enumerate(knobs) if k.name != "damping_scale"]
    axes = [np.array([knobs[i].to_x(v) for v in knobs[i].grid]) for i in shaped]
    shape = tuple(len(ax) for ax in axes) or (1,)
    values, points = np.full(shape, math.inf), np.empty(shape + (len(knobs),))
    for idx in np.ndindex(shape):
        x = np.empty(len(knobs))
        x[shaped] = [ax[i] for ax, i in zip(axes, idx)]
        if scale:
            kappa = knobs[scale[0]]
            best = scipy.optimize.minimize_scalar(
                lambda xs: cost(np.where(np.arange(len(x)) == scale[0], xs, x)),
                bounds=(kappa.to_x(kappa.grid[0]), kappa.to_x(kappa.grid[-1])),
                method="bounded", options={"xatol": 0.02})
            x[scale[0]] = best.x
        c = cost(x)
        values[idx], points[idx] = (c if math.isfinite(c) else math.inf), x
    lowest = scipy.ndimage.minimum_filter(values, size=3, mode="nearest")
    minima = sorted((values[idx], idx) for idx in np.ndindex(shape)
                    if values[idx] == lowest[idx] and math.isfinite(values[idx]))
    return [points[idx] for _, idx in minima[:limit]]


def check_fit_names(fit) -> None:
    """``fit`` is a non-empty list of distinct names of :data:`KNOBS` (else an
    InputError naming ``fit``)."""
    unknown = [n for n in fit if n not in KNOBS]
    if unknown or not fit or len(set(fit)) < len(fit):
        raise InputError("fit", ",".join(fit), f"a comma list of distinct names out of "
                         f"{', '.join(KNOBS)}")


def check_calibration(case: Case, measurement: Measurement, fit) -> list:
    """The knobs of ``fit`` if ``case`` and ``measurement`` can fit them, else an
    :class:`InputError` naming ``fit`` or ``measurement`` (the CLI's --fit and
    --measured); :func:`calibrate` calls it first."""
    check_fit_names(fit)
    if "bed_restitution" in fit and case.bed_model != 1:
        raise InputError("fit", "bed_restitution", "only with bed_model = 1")
    if "strain_rate_invariant" in fit and case.bed_model == 2:
        raise InputError("fit", ",".join(fit), "with bed_model = 2 (a table) the knobs are "
                         "damping_scale (kappa on the table) and zeta; "
                         "strain_rate_invariant is the paper model's")
    if measurement.count <= len(fit):
        raise InputError("measurement", str(measurement.path),
                         f"{measurement.count} values for {len(fit)} knobs: too few")
    return [KNOBS[n] for n in fit]


def _uncertainty(knobs, x, r, J) -> dict:
    """name -> (value, relative standard deviation) from s^2 (J^T J)^-1."""
    s2 = float(r @ r) / max(len(r) - len(knobs), 1)
    try:
        sd = np.sqrt(np.maximum(np.diag(s2 * np.linalg.inv(J.T @ J)), 0.0))
    except np.linalg.LinAlgError:
        sd = np.full(len(knobs), np.inf)
    fitted = {}
    for k, xi, si in zip(knobs, x, sd):
        value = k.from_x(float(xi))
        # log scale: the std of ln(value) is the relative std; linear: std / value
        fitted[k.name] = (value, float(si) if k.log else
                          (float(si) / value if value else math.inf))
    return fitted


def calibrate(case: Case, measurement: Measurement, fit=None, runtime=None,
              progress=None) -> Calibration:
    """Fit the knobs ``fit`` (names of :data:`KNOBS`) to ``measurement``.

    The misfit has long valleys and more than one minimum (I_2D and kappa trade
    against each other), so local least squares runs from the best local minima
    of a coarse grid over the knobs' plausible ranges (evaluated on a subsample
    of the frequencies; from the case's values only if the grid gives none); the
    lowest result wins and the others are kept in :attr:`Calibration.searches`.

    Parameters
    ----------
    case : Case
        The case whose knobs are fitted (its other values stay).
    measurement : Measurement
        What :func:`read_measurement` read.
    fit : sequence of str, optional
        The knobs: strain_rate_invariant [-], damping_scale [-], zeta [-],
        bed_restitution [-] (default :func:`default_fit`: damping_scale on a
        table, else strain_rate_invariant and damping_scale).
    runtime : Runtime, optional
        The dampers opened once, the FMU (default: a runtime for this call).
    progress : tqdm-like, optional
        Advanced by one per model evaluation.
    """
    fit = default_fit(case) if fit is None else fit
    knobs = check_calibration(case, measurement, fit)
    start = time.perf_counter()
    lo = np.array([k.to_x(k.lower) for k in knobs])
    hi = np.array([k.to_x(k.upper) for k in knobs])
    inside = lambda x: np.clip(x, lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo))  # noqa: E731
    x_case = inside([k.to_x(k.get(case)) if (not k.log or k.get(case) > 0) else lo[i]
                     for i, k in enumerate(knobs)])
    calls = [0]
    coarse = _subsample(measurement, COARSE_FREQUENCIES)
    with own(runtime) as opened, \
            DampingCurve(opened.shared(case), case.dampers, bed_steps=BED_STEPS) as curve:
        def fun(x, data=measurement):
            calls[0] += 1
            if progress is not None:
                progress.update(1)
            return _residuals(case, data, curve, knobs, x)[0]

        starts = [inside(x) for x in _coarse_starts(
            lambda x: float(np.mean(fun(x, coarse) ** 2)), knobs, GRID_STARTS)] or [x_case]
        searches = []
        for x0 in starts:
            if any(np.allclose(x0, s[0]) for s in searches):
                continue
            # central differences where a knob's step is coarse (the bed's e_b)
            res = scipy.optimize.least_squares(
                fun, x0, bounds=(lo, hi), x_scale="jac", method="trf",
                jac="3-point" if any(k.diff_step > 1e-3 for k in knobs) else "2-point",
                diff_step=[k.diff_step for k in knobs])
            searches.append((x0, res))
        best = min((s[1] for s in searches), key=lambda res: res.cost)
        r, fitted_case, model = _residuals(case, measurement, curve, knobs, best.x)
        curves = _curves(fitted_case, measurement, curve)    # the curve is at the fit now
    rms = lambda v: float(np.sqrt(np.mean(v * v)))  # noqa: E731
    named = lambda x: {k.name: k.from_x(float(xi)) for k, xi in zip(knobs, x)}  # noqa: E731
    return Calibration(_uncertainty(knobs, best.x, r, best.jac), rms(r), bool(best.status > 0),
                       calls[0] + 1, time.perf_counter() - start, fitted_case, measurement,
                       model, best.message,
                       searches=[{"start": named(x0), "end": named(res.x),
                                  "residual_rms": rms(res.fun)} for x0, res in searches],
                       fmu_path=opened.fmu_path if case.backend == "fmu" else None,
                       curves=curves)


def _bands(freqs: np.ndarray) -> list:
    """The measured frequencies in bands: split where a gap is over 10 times the
    median spacing (a measurement around separate modes)."""
    if len(freqs) < 3:
        return [freqs]
    gaps = np.diff(freqs)
    cuts = np.nonzero(gaps > 10 * np.median(gaps))[0] + 1
    return np.split(freqs, cuts)


def _curves(case: Case, measurement: Measurement, curve, points: int = 120) -> list:
    """The fitted model (``case``, ``curve`` configured for it) on a fine grid over
    each level's measured bands: per level a list of (grid, {point: |H|}) per band,
    each band swept upward from its start."""
    out = []
    loaded = assemble(case, "loaded", curve.rigid_masses)
    index = {name: i for i, name in enumerate(loaded.point_names)}
    for lv in measurement.levels:
        bands = []
        for band in _bands(lv.frequency):
            grid = np.linspace(band[0], band[-1], points)
            res = harmonic_balance(loaded, grid, case.excite_point, lv.force, curve)
            bands.append((grid, {p: np.abs(res.H[:, index[p]]) for p in measurement.points}))
        out.append(bands)
    return out
