"""Resonance peaks and the paper's metrics: Δa = a_f − a_p (eq 23), Δa / m_p (eq 24).

:func:`resonance_peaks` takes the largest magnitude of each mode's band on
a frequency grid; :func:`refine_peak` finds the true maximum of a function
between grid points (a ζ = 0.003 mode is 0.07 Hz wide: a 1 Hz grid misses
its top by a factor of ~3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import scipy.optimize

__all__ = ["Peak", "PEAK_KEYS", "resonance_peaks", "refined_peaks", "refine_peak",
           "refine_maximum", "mode_band", "mode_window", "GridPeak", "BAND"]

#: A peak's keys in summary.json (interfaces contract), in order.
PEAK_KEYS = ("mode", "point", "frequency_empty", "frequency_loaded", "a_f", "a_p", "delta_a",
             "delta_a_per_mass")


@dataclass(frozen=True)
class Peak:
    """One mode's resonance peak at one measurement point, empty and loaded.

    Attributes
    ----------
    mode : int
        The mode, 1-based [-].
    point : int
        The measurement point, 1-based among the case's [-].
    point_name : str
        Its name (``P6`` on the beam, a location name on an imported structure).
    frequency_empty, frequency_loaded : float
        Where the empty and the loaded peak are [Hz].
    a_f, a_p : float
        The empty and the loaded peak's inertance [(m/s²)/N].
    particle_mass : float
        The powder of every hole [kg] (eq 24's m_p).
    """

    mode: int
    point: int
    point_name: str
    frequency_empty: float
    frequency_loaded: float
    a_f: float
    a_p: float
    particle_mass: float

    @property
    def delta_a(self) -> float:
        """Δa = a_f − a_p [(m/s²)/N] (eq 23)."""
        return self.a_f - self.a_p

    @property
    def delta_a_per_mass(self) -> float | None:
        """Δa / m_p [(m/s²)/(N kg)] (eq 24); None without powder."""
        return self.delta_a / self.particle_mass if self.particle_mass > 0 else None

    @property
    def reduction_percent(self) -> float:
        """How much the powder lowers the peak [%]: 100 (1 − a_p / a_f)."""
        return 100.0 * (1.0 - self.a_p / self.a_f)

    @property
    def reduction_db(self) -> float:
        """The same in decibels: 20 log10(a_f / a_p) [dB]."""
        return 20.0 * math.log10(self.a_f / self.a_p)

    def row(self, point_label=None) -> dict:
        """The peak as summary.json and study.csv hold it (:data:`PEAK_KEYS`);
        ``point_label`` replaces the point's number (study.csv names an imported
        structure's point)."""
        out = {key: getattr(self, key) for key in PEAK_KEYS}
        if point_label is not None:
            out["point"] = point_label
        return out


def _name(point_names, point: int) -> str:
    return point_names[point - 1] if point_names is not None else f"P{point}"


#: A mode's peak is searched within this fraction of its natural frequency.
BAND = 0.1


def mode_window(fn, k: int) -> tuple:
    """(lo, hi) [Hz] where mode k's peak is: nearer to its natural frequency than to
    its neighbours', and within +-10 % of it (a heavily damped mode is flat: beyond
    that the largest |H| belongs to no mode)."""
    lo = 0.5 * (fn[k - 1] + fn[k]) if k > 0 else 0.5 * fn[0]
    hi = 0.5 * (fn[k] + fn[k + 1]) if k + 1 < len(fn) else np.inf
    return max(lo, (1 - BAND) * fn[k]), min(hi, (1 + BAND) * fn[k])


def mode_band(frequency, fn, k: int) -> np.ndarray:
    """The grid points inside :func:`mode_window`."""
    lo, hi = mode_window(fn, k)
    return (frequency >= lo) & (frequency <= hi)


class GridPeak(NamedTuple):
    """The grid maxima of one mode at one point: indices into the sweep."""

    mode: int          # 1-based
    point: int         # 1-based
    empty: int
    loaded: int


def grid_peaks(frequency, mag_empty, mag_loaded, f_empty, f_loaded) -> list:
    """:class:`GridPeak` of every resonance inside the sweep and every point.

    The peak of mode k is the largest magnitude within :func:`mode_window`
    of its natural frequency, for the empty beam (f_empty) and the loaded one
    (f_loaded) separately.
    """
    frequency = np.asarray(frequency)
    peaks = []
    for k in range(len(f_empty)):
        if not (frequency[0] <= f_empty[k] <= frequency[-1]):
            continue
        be, bl = mode_band(frequency, f_empty, k), mode_band(frequency, f_loaded, k)
        if not be.any() or not bl.any():
            continue
        for point in range(mag_empty.shape[1]):
            peaks.append(GridPeak(k + 1, point + 1,
                                  int(np.flatnonzero(be)[np.argmax(mag_empty[be, point])]),
                                  int(np.flatnonzero(bl)[np.argmax(mag_loaded[bl, point])])))
    return peaks


def resonance_peaks(frequency, mag_empty, mag_loaded, f_empty, f_loaded,
                    total_mass: float, point_names=None) -> list:
    """:class:`Peak` on the grid (no refinement), for every resonance and point
    (``point_names``: the points' names, default P1, P2, ...)."""
    frequency = np.asarray(frequency)
    return [Peak(g.mode, g.point, _name(point_names, g.point), float(frequency[g.empty]),
                 float(frequency[g.loaded]), float(mag_empty[g.empty, g.point - 1]),
                 float(mag_loaded[g.loaded, g.point - 1]), total_mass)
            for g in grid_peaks(frequency, mag_empty, mag_loaded, f_empty, f_loaded)]


class _Cached:
    """|H| at every point at f, computed once per frequency (``func(f, i)``, i the
    grid point the search started from)."""

    def __init__(self, func):
        self.func, self.values = func, {}

    def __call__(self, f: float, i: int) -> np.ndarray:
        if f not in self.values:
            self.values[f] = np.asarray(self.func(f, i))
        return self.values[f]


def refined_peaks(frequency, mag_empty, mag_loaded, f_empty, f_loaded, total_mass: float,
                  empty_at, loaded_at, point_names=None) -> list:
    """:class:`Peak` (eqs 23, 24) with every peak refined to its maximum between grid
    points.

    ``empty_at(f, i)`` and ``loaded_at(f, i)`` give |H| at every point at
    frequency f (i: the nearest grid point, for a warm start); each is called
    once per frequency. Every peak of :func:`grid_peaks` is searched between
    its grid neighbours (:func:`refine_maximum`).
    """
    frequency = np.asarray(frequency)
    at_e, at_l = _Cached(empty_at), _Cached(loaded_at)
    rows = []
    for g in grid_peaks(frequency, mag_empty, mag_loaded, f_empty, f_loaded):
        j, k = g.point - 1, g.mode - 1
        f_e, a_f = refine_maximum(lambda f, i: at_e(f, i)[j], frequency, mag_empty[:, j],
                                  g.empty, mode_window(f_empty, k))
        f_l, a_p = refine_maximum(lambda f, i: at_l(f, i)[j], frequency, mag_loaded[:, j],
                                  g.loaded, mode_window(f_loaded, k))
        rows.append(Peak(g.mode, g.point, _name(point_names, g.point), f_e, f_l, a_f, a_p,
                         total_mass))
    return rows


def refine_maximum(func, grid, values, i: int, window=(-np.inf, np.inf)) -> tuple:
    """(frequency, value) of the largest ``func(f, i)`` between grid[i-1] and grid[i+1]
    (and inside ``window``), ``values`` the function on the grid and i its grid
    maximum (the grid point itself if the search finds nothing higher). A mode
    damped out has no maximum inside its window: the search then ends at the
    window's edge, as :func:`beam_host.experiments.studies.mode_peaks`' does."""
    lo = max(grid[max(i - 1, 0)], window[0])
    hi = min(grid[min(i + 1, len(grid) - 1)], window[1])
    if hi <= lo:
        return float(grid[i]), float(values[i])
    res = scipy.optimize.minimize_scalar(lambda f: -func(f, i), bounds=(lo, hi),
                                         method="bounded", options={"xatol": 1e-7 * grid[i]})
    if -res.fun >= values[i]:
        return float(res.x), float(-res.fun)
    return float(grid[i]), float(values[i])


def refine_peak(func, grid) -> tuple:
    """(frequency, value) of the largest func(f) near the best point of ``grid``.

    ``func(f, i)`` gets the index of the grid point the search started from.
    """
    vals = np.array([func(f, i) for i, f in enumerate(grid)])
    return refine_maximum(func, grid, vals, int(np.argmax(vals)))
