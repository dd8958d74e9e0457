"""The DEM's statistics: a point's error from its cycles, and the extrapolation over
grain sizes (damper-model.md section 10.1).

**One point's cycles.** Each measured cycle gives one value of c. Cycles are
not independent: a bed that period-doubles alternates (lag-1 correlation near
−1), one that relaxes slowly drifts (near +1). So:

- the period P (1 to 4 cycles) is the shortest for which the cycles' phase
  means explain at least half of their variance, significantly (an F test at
  1 %); P = 1 otherwise;
- the error is that of batch means over blocks of P, 2P, 4P, ... cycles (at
  least four blocks), the largest of them: blocks long against the
  correlation give the honest error, and short blocks of correlated cycles
  understate it (Flyvbjerg and Petersen's blocking); each is inflated by the
  AR(1) factor of its block means' remaining lag-1 correlation, and none is
  taken below the AR(1) error of the per-period values (their lag-1
  correlation corrected for its small-sample bias), which a short record's
  blocks cannot resolve;
- a drift is a trend in the block means: a slope of more than three standard
  errors whose change over the window exceeds the error asked. A drifting
  window loses its first half, which is then counted as warm-up.

**Grain sizes.** A coarse grain of diameter d in a hole of diameter D
misrepresents the bed where the walls order it: the wall layer, about d/2
thick, holds a fraction of the grains of order d/D, so the leading error of any
bed property is first order in x = d/D. :func:`extrapolate` fits
c(x) = c₀ + A x^p through the sizes run and reports c₀ at the powder's own x,
with a ``coarse_error`` that is never smaller than the spread of reasonable
extrapolants nor a quarter of the last refinement's change.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["SeriesStats", "detect_period", "batch_error", "series_statistics",
           "Extrapolation", "extrapolate", "ModulusChoice", "choose_modulus",
           "is_real_modulus", "MAX_PERIOD", "MIN_BLOCKS"]

#: The longest period detected [cycles].
MAX_PERIOD = 4
#: Batch means need at least this many blocks.
MIN_BLOCKS = 4


@dataclass(frozen=True)
class SeriesStats:
    """What a point's per-cycle values say.

    mean : float
        Over the window (whole blocks of the period) [the values' unit].
    std_error : float
        Of the mean, by batch means [same unit].
    period : int
        The detected period [cycles].
    block : int
        The batch length that gave ``std_error`` [cycles].
    used : int
        Cycles in the window.
    discarded : int
        Cycles dropped at the start because the values drifted there.
    drift : float
        The trend's change over the window, relative to max(|mean|, floor) [-].
    drifting : bool
        Whether the window itself still drifts.
    lag1 : float
        Lag-1 autocorrelation of the per-cycle values in the window [-].
    """

    mean: float
    std_error: float
    period: int
    block: int
    used: int
    discarded: int
    drift: float
    drifting: bool
    lag1: float


def _f_survival(f: float, d1: int, d2: int) -> float:
    from scipy.stats import f as f_dist

    return float(f_dist.sf(f, d1, d2))


def detect_period(x, max_period: int = MAX_PERIOD, alpha: float = 0.01) -> int:
    """The shortest period L = 2..max_period [cycles] whose phase means explain at
    least half of the variance of ``x`` at significance ``alpha`` [-] (an F test of
    the L phases, at least three values each), else 1."""
    x = np.asarray(x, dtype=float)
    for L in range(2, max_period + 1):
        k = len(x) // L
        if k < 3:
            break
        y = x[len(x) - k * L:].reshape(k, L)
        total = float(((y - y.mean()) ** 2).sum())
        if total <= 0.0:
            return 1
        between = float(k * ((y.mean(axis=0) - y.mean()) ** 2).sum())
        within = total - between
        if between < 0.5 * total:
            continue
        if within <= 0.0:
            return L
        f = (between / (L - 1)) / (within / (k * L - L))
        if _f_survival(f, L - 1, k * L - L) < alpha:
            return L
    return 1


def _lag1(y) -> float:
    y = np.asarray(y, dtype=float) - np.mean(y)
    denominator = float((y * y).sum())
    return float((y[:-1] * y[1:]).sum() / denominator) if denominator > 0 else 0.0


def batch_error(x, period: int = 1) -> tuple:
    """(standard error of the mean, block length): the largest batch-means error
    over blocks of period × 1, 2, 4, ... cycles with at least MIN_BLOCKS blocks,
    each inflated by the AR(1) factor √((1 + ρ)/(1 − ρ)) of its block means'
    lag-1 correlation ρ (clamped to 0..0.9): blocks not yet long against the
    correlation would understate it. With fewer cycles than that, the plain error
    of the per-period means (or of the cycles), which is then all there is."""
    x = np.asarray(x, dtype=float)
    best, block = None, period
    m = 1
    while len(x) // (period * m) >= MIN_BLOCKS:
        b = period * m
        k = len(x) // b
        means = x[len(x) - k * b:].reshape(k, b).mean(axis=1)
        rho = min(max(_lag1(means), 0.0), 0.9)
        error = float(means.std(ddof=1) / math.sqrt(k)) * math.sqrt((1 + rho) / (1 - rho))
        if best is None or error > best:
            best, block = error, b
        m *= 2
    if best is None:
        b = period if len(x) // period >= 2 else 1
        k = len(x) // b
        means = x[len(x) - k * b:].reshape(k, b).mean(axis=1)
        best = float(means.std(ddof=1) / math.sqrt(k)) if k >= 2 else math.inf
        block = b
    # the per-period values' own lag-1 correlation, from all of them and corrected
    # for its small-sample bias (-(1 + 3 rho)/n): a short record's blocks cannot
    # show a correlation as long as themselves
    k = len(x) // period
    if k >= 3:
        means = x[len(x) - k * period:].reshape(k, period).mean(axis=1)
        rho = _lag1(means)
        rho = min(max(rho + (1.0 + 3.0 * rho) / k, 0.0), 0.95)
        whole = float(means.std(ddof=1) / math.sqrt(k)) * math.sqrt((1 + rho) / (1 - rho))
        if whole > best:
            best, block = whole, period
    return best, block


def _trend(values) -> tuple:
    """(slope, its standard error) of a least-squares line through ``values``."""
    y = np.asarray(values, dtype=float)
    k = np.arange(len(y), dtype=float)
    k -= k.mean()
    sxx = float((k * k).sum())
    slope = float((k * (y - y.mean())).sum() / sxx)
    resid = y - y.mean() - slope * k
    dof = len(y) - 2
    s2 = float((resid * resid).sum() / dof) if dof > 0 else math.inf
    return slope, math.sqrt(s2 / sxx)


def _window(x, floor: float, tolerance: float, discarded: int) -> SeriesStats:
    period = detect_period(x)
    n = (len(x) // period) * period
    window = x[len(x) - n:]
    mean = float(window.mean())
    error, block = batch_error(window, period)
    blocks = window.reshape(-1, period).mean(axis=1)
    drift, drifting = 0.0, False
    scale = max(abs(mean), floor)
    if len(blocks) >= MIN_BLOCKS:
        slope, slope_error = _trend(blocks)
        change = abs(slope) * (len(blocks) - 1)
        drift = change / scale if scale > 0 else 0.0
        drifting = abs(slope) > 3.0 * slope_error and drift > tolerance
    lag1 = _lag1(window) if len(window) >= 3 else 0.0
    return SeriesStats(mean, error, period, block, len(window), discarded + len(x) - n,
                       drift, drifting, lag1)


def series_statistics(values, floor: float = 0.0, tolerance: float = 0.02,
                      min_cycles: int = 2 * MIN_BLOCKS) -> SeriesStats:
    """The mean and honest error of per-cycle ``values``, dropping a drifting start.

    Parameters
    ----------
    values : sequence of float
        One value per measured cycle, oldest first.
    floor : float
        The scale below which the values count as zero (drift is relative to
        max(|mean|, floor)) [same unit].
    tolerance : float
        A trend that changes the values by more than this fraction (of that
        scale) over the window, at three standard errors, is a drift [-].
    min_cycles : int
        A drifting window is halved only while the half keeps this many cycles.
    """
    x = np.asarray(values, dtype=float)
    start = 0
    while True:
        stats = _window(x[start:], floor, tolerance, start)
        if not stats.drifting or (len(x) - start) // 2 < min_cycles:
            return stats
        start += (len(x) - start) // 2


@dataclass(frozen=True)
class Extrapolation:
    """A value extrapolated over grain sizes to the powder's own.

    value : float
        At the powder's diameter [the values' unit, N·s/m for c].
    std_error : float
        The statistical error carried to it (the sizes' errors through the
        extrapolation's weights) [same unit].
    coarse_error : float or None
        The extrapolation's own uncertainty; None with a single size (not
        converged) [same unit].
    order : float or None
        The order p [-] fitted on the three finest sizes, None where their
        differences are not resolved above their noise (or fewer sizes).
    extrapolants : dict
        Every reasonable extrapolant, by name.
    """

    value: float
    std_error: float
    coarse_error: float | None
    order: float | None
    extrapolants: dict


def _two_point(x1, c1, x2, c2, x0, p):
    """Through (x1, c1) and (x2, c2) (x2 the finer) as c0 + A x^p, at x0; with the
    weights (w1, w2) of c1, c2."""
    g = (x2 ** p - x0 ** p) / (x1 ** p - x2 ** p)
    return c2 + g * (c2 - c1), (-g, 1.0 + g)


def _fit_order(xs, cs, errors):
    """The order p of c0 + A x^p through three sizes (coarse to fine), if their two
    differences share a sign and each exceeds twice its noise; else None."""
    d1, d2 = cs[0] - cs[1], cs[1] - cs[2]
    n1 = 2.0 * math.hypot(errors[0], errors[1])
    n2 = 2.0 * math.hypot(errors[1], errors[2])
    if d1 * d2 <= 0 or abs(d1) <= n1 or abs(d2) <= n2:
        return None
    ratio = d1 / d2

    def gap(p):
        return (xs[0] ** p - xs[1] ** p) / (xs[1] ** p - xs[2] ** p) - ratio

    lo, hi = 0.25, 4.0
    if gap(lo) * gap(hi) > 0:
        return None
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if gap(lo) * gap(mid) <= 0:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def extrapolate(sizes, values, errors, target: float) -> Extrapolation:
    """Extrapolate ``values`` (one per grain size, with their ``errors``) to the
    size ``target``, in the variable x = d / D (pass d / D).

    Parameters
    ----------
    sizes : sequence of float
        x = d/D of the sizes run, in any order.
    values, errors : sequence of float
        The value and its standard error at each size.
    target : float
        x of the powder itself (smaller than the sizes run) [-].

    Notes
    -----
    One size: the value itself, no coarse error (not converged). Two: the line in
    x through both. Three or more: the order p fitted on the three finest if
    their differences are resolved (then c₀ + A x^p through them), else a
    weighted least-squares line in x through all. ``coarse_error`` is the
    largest of: the spread (max − min) of the extrapolants (the finest value
    itself, the lines in x and x² through the two finest, the weighted line,
    the fitted order's), and a quarter of the last refinement's change.
    """
    order_idx = np.argsort(np.asarray(sizes, dtype=float))[::-1]       # coarse -> fine
    xs = [float(sizes[i]) for i in order_idx]
    cs = [float(values[i]) for i in order_idx]
    es = [float(errors[i]) if errors[i] is not None and math.isfinite(errors[i]) else 0.0
          for i in order_idx]
    if len(xs) == 1:
        return Extrapolation(cs[0], es[0], None, None, {"finest": cs[0]})
    x0 = float(target)
    candidates = {"finest": (cs[-1], {len(cs) - 1: 1.0})}
    for name, p in (("line", 1.0), ("square", 2.0)):
        value, (w1, w2) = _two_point(xs[-2], cs[-2], xs[-1], cs[-1], x0, p)
        candidates[name] = (value, {len(cs) - 2: w1, len(cs) - 1: w2})
    order = None
    if len(xs) >= 3:
        w = np.array([1.0 / e ** 2 if e > 0 else 1.0 for e in es])
        X = np.column_stack([np.ones(len(xs)), np.array(xs)])
        normal = X.T @ (w[:, None] * X)
        gain = np.array([1.0, x0]) @ np.linalg.solve(normal, X.T * w)   # c0 = gain . c
        candidates["weighted line"] = (float(gain @ np.array(cs)),
                                       {i: float(g) for i, g in enumerate(gain)})
        order = _fit_order(xs[-3:], cs[-3:], es[-3:])
        if order is not None:
            value, (w1, w2) = _two_point(xs[-2], cs[-2], xs[-1], cs[-1], x0, order)
            candidates["fitted order"] = (value, {len(cs) - 2: w1, len(cs) - 1: w2})
    chosen = "fitted order" if order is not None else \
        "weighted line" if len(xs) >= 3 else "line"
    value, weights = candidates[chosen]
    std = math.sqrt(sum((wt * es[i]) ** 2 for i, wt in weights.items()))
    spread = max(v for v, _ in candidates.values()) - min(v for v, _ in candidates.values())
    coarse = max(spread, 0.25 * abs(cs[-1] - cs[-2]))
    return Extrapolation(value, std, coarse, order,
                         {name: v for name, (v, _) in candidates.items()})


@dataclass(frozen=True)
class ModulusChoice:
    """The contact modulus a point's finer grain sizes run at (:func:`choose_modulus`).

    index : int
        Of the chosen modulus in the ladder.
    modulus : float
        The chosen modulus [Pa].
    modulus_error : float
        The estimated error of c at that modulus against the real one [same unit as c].
    converged : bool
        Whether some modulus met the criterion short of the stiffest, or the stiffest
        is the real one.
    """

    index: int
    modulus: float
    modulus_error: float
    converged: bool


def is_real_modulus(modulus: float, real: float) -> bool:
    """Whether a contact ``modulus`` [Pa] is the powder's own ``real`` one [Pa] (or
    stiffer), to round-off in the two numbers' decimal forms."""
    return modulus >= real * (1.0 - 1e-9)


def choose_modulus(moduli, values, errors, floor: float, rel_error: float,
                   real: float) -> ModulusChoice:
    """The softest modulus of a ladder whose c agrees with every stiffer one's.

    Parameters
    ----------
    moduli : sequence of float
        The contact moduli run [Pa], ascending.
    values, errors : sequence of float
        c [N·s/m] and its standard error at each (the coarsest grain size's).
    floor : float
        The scale below which c counts as 0 (ETA_FLOOR m_p ω) [N·s/m].
    rel_error : float
        The error asked [-].
    real : float
        The powder's own modulus (``particle_modulus``) [Pa].

    Notes
    -----
    Modulus i agrees with a stiffer j when |c_i − c_j| ≤ rel_error max(|c_j|,
    floor) + √(σ_i² + σ_j²): within the error asked, plus their own noise (a
    difference the statistics cannot resolve is not chased up the ladder). The
    modulus error of the chosen i is its largest difference to a stiffer one; if
    the stiffest run is softer than ``real``, the last step's change is added
    (the stiffest's own distance to the real modulus, unmeasured, is taken as no
    larger than it), and the choice is not converged unless some softer modulus
    met the criterion.
    """
    e = [float(x) for x in moduli]
    c = [float(x) for x in values]
    s = [float(x) for x in errors]
    if any(b <= a for a, b in zip(e, e[1:])):
        raise ValueError(f"moduli = {e}: ascending, each once")
    k = len(e) - 1
    tail = abs(c[k] - c[k - 1]) if k >= 1 and not is_real_modulus(e[k], real) else 0.0
    for i in range(k + 1):
        diffs = [abs(c[i] - c[j]) for j in range(i + 1, k + 1)]
        ok = all(d <= rel_error * max(abs(c[j]), floor) + math.hypot(s[i], s[j])
                 for d, j in zip(diffs, range(i + 1, k + 1)))
        if ok:
            converged = i < k or tail == 0.0
            return ModulusChoice(i, e[i], max(diffs, default=0.0) + tail, converged)
    raise AssertionError("unreachable: the stiffest always agrees with itself")
