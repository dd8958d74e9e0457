"""``python -m beam_host calibrate``: fit damper knobs to a measured FRF.

The measurement (:mod:`beam_host.case.measured`) is a CSV with a
header row: ``force`` [N] (the excitation amplitude of that measurement),
``frequency`` [Hz], and one or more of the structure's measurement points
holding |H| [(m/s2)/N]; rows of several force levels may share the file; or UFF
58 FRFs. The excitation point is the case's.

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

import numpy as np
import scipy.optimize

from beam_host.case import Case
from beam_host.errors import InputError
from beam_host.case.measured import Level, Measurement, MeasurementError, \
    read_measurement
from beam_host.runtime import own
from beam_host.solvers.harmonic import DampingCurve, harmonic_balance
from beam_host.structures.structure import assemble

__all__ = ["KNOBS", "DEFAULT_FIT", "TABLE_FIT", "default_fit", "Measurement", "Level",
           "MeasurementError", "read_measurement", "Calibration", "calibrate", "forward"]


@dataclass(frozen=True)
class Knob:
    """A fittable parameter: where it lives in the case, its range, its scale.

    Attributes
    ----------
    name : str
        The case's field (a damper parameter, or ``zeta``).
    lower, upper : float
        Its range [the parameter's unit: 1/s² for strain_rate_invariant, - else].
    grid : tuple
        The coarse grid's values [same unit].
    log : bool
        Searched in log of the value.
    diff_step : float
        The Jacobian's finite-difference step, relative to max(1, |x|) in the
        search scale [-].
    """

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
        """``case`` with this knob at ``value`` [the parameter's unit]."""
        if self.name == "zeta":
            return case.with_options(zeta=value)
        return case.with_options(**{self.name: value})

    def to_x(self, value: float) -> float:
        """The search's coordinate of ``value`` [the parameter's unit]: its log, or itself."""
        return math.log(value) if self.log else value

    def from_x(self, x: float) -> float:
        """The value at the search's coordinate ``x`` [log of, or the parameter's unit]."""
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
    ``residual_rms`` of log10|H| [-]; ``seconds`` the fit's time [s]; ``case`` the
    calibrated case; ``model`` the fitted |H| at every measured row (as
    :func:`forward`); ``searches`` every local search: its start, its end and its
    residual rms."""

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
