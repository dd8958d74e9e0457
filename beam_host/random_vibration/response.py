"""Random vibration: the RMS response to a stationary Gaussian excitation given by
its one-sided PSD (host-and-cosim.md section 10).

For a linear structure the answer is a closed form: the response PSD at a point
is |H(f)|² S(f), its RMS σ = √∫ |H|² S df. The powder makes the structure
nonlinear, so the two methods here differ only in how the dampers are treated:

- ``"linearized"`` (statistical linearisation, seconds): each hole's damper is
  replaced by the dashpot and mass c_j + iω m_j that minimise the mean-square
  error of its force for the hole's Gaussian velocity of RMS σ_j. For a narrow
  band response of mean frequency f̄_j the velocity's amplitude A is
  Rayleigh-distributed, and that minimum is the power-weighted mean of the
  sine describing function z(A, f̄),

      z_j = E[A² z(A, f̄_j)] / E[A²] = ∫₀^∞ u e^(−u) z(σ_j √(2u), f̄_j) du,

  (Gauss–Laguerre, :data:`RAYLEIGH_NODES` nodes). The linear response on a
  frequency grid gives new σ_j and f̄_j = σ_a,j / (2π σ_j); the map is iterated
  (geometric under-relaxation) to a fixed point. The empty structure is
  linear: exact to the grid, whose spacing is half the lightest mode's
  half-bandwidth ζ_n f_n (the trapezoidal rule on a resonance is then accurate
  to about e^(−4π)).
- ``"time"`` (the reference for every damper model): each seed is one
  realisation, a random-phase multisine x(t) = Σ_k √(2 S(f_k) Δf)
  cos(2π f_k t + φ_k) on the grid f_k = k Δf with Δf = 1/T, T = ``duration``
  (one period of the multisine; its mean square is Σ S Δf exactly), run by the
  host's co-simulation (the case's coupling, the FMUs or in process) over a
  transient of six time constants of the lightest mode, then over T. The RMS
  is that of the recorded acceleration over T (exact for the linear empty
  structure in its periodic steady state, up to the time stepping's error),
  within the input's band from the period's exact line spectrum (Parseval), as
  the linearized method's; the whole signal's RMS, which adds the harmonics a
  bed's impacts put above the band, beside it; the PSDs for the figure by Welch (Hann window, 16 segments of T/8 with
  50 % overlap: resolution 8/T). Seeds run in parallel as the runtime's jobs.

The dampers' ``frequency`` input in the time domain is the empty structure's
mean response frequency at the first hole (√(∫f² S_v / ∫ S_v), the
zero-crossing rate of its velocity). The paper's model (``bed_model`` 0) reads
its velocity amplitude and frequency from estimators that assume a sine: under
a broadband motion they track the envelope and the zero-crossing rate, and the
result is indicative only (a warning says so).

``input = "base"`` (the built-in beam): the clamp's acceleration PSD
[(m/s²)²/Hz]; the structure is solved relative to the clamp (load −M r a_b, r
the rigid translation), the dampers see the holes' absolute velocity and the
response is the absolute acceleration. Linearized only.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.special

from beam_host.errors import InputError
from beam_host.random_vibration.psd import Psd
from beam_host.runtime import own
from beam_host.solvers.cosim import Master
from beam_host.structures.structure import assemble

__all__ = ["RANDOM_METHODS", "RANDOM_INPUTS", "RAYLEIGH_NODES", "RandomResult", "compute_random",
           "linear_response", "analysis_grid"]

RANDOM_METHODS = ("time", "linearized")
RANDOM_INPUTS = ("force", "base")
#: Gauss–Laguerre nodes of the Rayleigh average.
RAYLEIGH_NODES = 10
#: The time domain's transient before the measured period, in time constants
#: 1/(ζ ω) of the lightest mode in the band.
TRANSIENT_TIME_CONSTANTS = 6.0
#: Welch's segments: T/8 long, half overlapping.
WELCH_DIVISIONS = 8
#: The most steps of one realisation's measured period (memory: the response at
#: every point is kept, 8 bytes a sample).
MAX_SAMPLES = 4_000_000
#: The time domain's realisations when none are asked for.
DEFAULT_SEEDS = 4
#: Fewer steps a period than this at the band's top: a warning.
STEPS_PER_PERIOD = 20
#: The linear response's frequencies per batch (bounds the memory to a few MB).
CHUNK = 1024


@dataclass(frozen=True)
class RandomResult:
    """The random response, frequency first.

    Attributes
    ----------
    frequency : ndarray (k,)
        The response PSDs' frequencies [Hz].
    psd_empty, psd_loaded : ndarray (k, points)
        The acceleration PSDs [(m/s²)²/Hz] (absolute with a base input).
    rms_empty, rms_loaded : ndarray (points,)
        The RMS within the input's band [m/s²] (time: the root of the seeds' mean
        square).
    rms_loaded_seeds : ndarray (seeds, points)
        Each seed's loaded RMS [m/s²] (linearized: one row).
    hole_rms : ndarray (holes,)
        The loaded holes' velocity RMS [m/s] (linearized: the fixed point's).
    point_names : tuple of str
    method, input : str
    band : tuple
        The PSD's (lowest, highest) frequency [Hz].
    seeds : int
    iterations : int or None
        Linearized: the fixed point's iterations.
    duration, step : float or None
        Time: the measured period T and the step [s].
    resolution : float
        The PSDs' frequency resolution [Hz].
    source : str
        The input PSD's.
    broadband_empty, broadband_loaded : ndarray (points,) or None
        Time: the RMS of the whole recorded signal [m/s²], the band's and above it
        (a bed's impacts put harmonics of the band's motion above the band); the
        ``rms_*`` fields hold the band's only, as the linearized method does.
    """

    frequency: np.ndarray
    psd_empty: np.ndarray
    psd_loaded: np.ndarray
    rms_empty: np.ndarray
    rms_loaded: np.ndarray
    rms_loaded_seeds: np.ndarray
    hole_rms: np.ndarray
    point_names: tuple
    method: str
    input: str
    band: tuple
    seeds: int
    iterations: int | None
    duration: float | None
    step: float | None
    resolution: float
    source: str
    broadband_empty: np.ndarray | None = None
    broadband_loaded: np.ndarray | None = None

    @property
    def reduction_percent(self) -> np.ndarray:
        """100 (1 − σ_loaded/σ_empty) per point."""
        return 100.0 * (1.0 - self.rms_loaded / self.rms_empty)

    @property
    def reduction_db(self) -> np.ndarray:
        """20 log10(σ_empty/σ_loaded) per point."""
        return 20.0 * np.log10(self.rms_empty / self.rms_loaded)

    @property
    def seed_spread(self) -> np.ndarray | None:
        """The loaded RMS's relative standard deviation over the seeds (None: one)."""
        if len(self.rms_loaded_seeds) < 2:
            return None
        s = self.rms_loaded_seeds
        return s.std(axis=0, ddof=1) / s.mean(axis=0)


def _modes(structure):
    """(ω_n [rad/s], Φ mass-normalised (ndof, n), modal damping Φᵀ C0 Φ)."""
    w2, phi = scipy.linalg.eigh(structure.K, structure.M)
    return np.sqrt(np.maximum(w2, 0.0)), phi, phi.T @ structure.C0 @ phi


def _decay_rates(structure, band: tuple) -> np.ndarray:
    """ζ_n ω_n [1/s] of the modes within a factor 2 of ``band`` [Hz] (half the modal
    damping c_n = 2 ζ_n ω_n): each one's half-bandwidth ζ f is this over 2π."""
    w, _, C = _modes(structure)
    f = w / (2 * math.pi)
    near = (f > band[0] / 2) & (f < 2 * band[1])
    return np.diag(C)[near] / 2


def analysis_grid(structure, band: tuple, max_points: int = 400_000) -> np.ndarray:
    """The linearized method's uniform grid over ``band`` [Hz]: spacing half the
    smallest ζ_n f_n of the modes within a factor 2 of the band (every point of a
    resonance's half-power width resolved; at most ``max_points``)."""
    widths = 2.0 * _decay_rates(structure, band) / (4 * math.pi)    # ζ f = c / (4π)
    width = widths.min() if widths.size else (band[1] - band[0]) / 1000
    df = max(width / 2, (band[1] - band[0]) / max_points)
    n = int(math.ceil((band[1] - band[0]) / df)) + 1
    return np.linspace(band[0], band[1], n)


def _rigid_translation(case, structure) -> np.ndarray:
    """r: the structure's displacement when the clamp moves by 1 m along the
    excitation's axis (the built-in beam: every transverse DOF 1, rotations 0)."""
    if case.imported:
        raise InputError("--input", "base", "force for an imported structure (its clamp is "
                         "not in the model); base only for the built-in beam")
    r = np.zeros(structure.ndof)
    r[0::2] = 1.0
    return r


class _Linear:
    """The structure's linear response on a grid, in modal coordinates, with the
    holes' impedances z_j (the force phasor on hole j is −z_j v_j)."""

    def __init__(self, case, structure, freqs, input_: str):
        self.f = np.asarray(freqs, dtype=float)
        self.w = 2 * math.pi * self.f
        w, phi, C = _modes(structure)
        diagonal = np.abs(C - np.diag(np.diag(C))).max() <= 1e3 * np.finfo(float).eps \
            * max(np.abs(C).max(), 1e-300)
        self._C = np.diag(np.diag(C)) if diagonal else C
        self._diag = diagonal
        self._w2 = w * w
        self.Psi = phi.T @ structure.holes                # (n, m)
        self.R = phi.T @ structure.points                 # (n, p)
        if input_ == "base":
            r = _rigid_translation(case, structure)
            self.load = -(phi.T @ (structure.M @ r))      # per unit base acceleration
            self.hole_base = structure.holes.T @ r        # (m,)
            self.point_base = structure.points.T @ r      # (p,)
        else:
            self.load = phi.T @ structure.force_vector(case.excite_point)
            self.hole_base = np.zeros(structure.holes.shape[1])
            self.point_base = np.zeros(structure.points.shape[1])

    def _solve(self, w, rhs):
        """D(ω)⁻¹ rhs at the frequencies ``w`` [rad/s]; rhs (k, n, c)."""
        iw = 1j * w
        if self._diag:
            d = self._w2[None, :] - (w ** 2)[:, None] + iw[:, None] * np.diag(self._C)
            return rhs / d[:, :, None]
        out = np.empty_like(rhs)
        for i in range(len(w)):
            D = np.diag(self._w2) - w[i] ** 2 * np.eye(len(self._w2)) + iw[i] * self._C
            out[i] = np.linalg.solve(D, rhs[i])
        return out

    def response(self, z) -> tuple:
        """(acceleration per unit input (k, p), hole velocity per unit input (k, m))
        with impedances ``z`` (k, m) complex; :data:`CHUNK` frequencies at a time."""
        parts = [self._response(self.w[k:k + CHUNK], z[k:k + CHUNK])
                 for k in range(0, len(self.w), CHUNK)]
        return np.concatenate([a for a, _ in parts]), np.concatenate([v for _, v in parts])

    def _response(self, w, z) -> tuple:
        """The Woodbury form of D X = load − Ψ z (iω Ψᵀ X + base velocity): the
        structure's solves once, then an m × m system per frequency."""
        iw = 1j * w
        k, m = len(w), self.Psi.shape[1]
        vb = self.hole_base[None, :] / iw[:, None]                  # the base's velocity
        rhs = np.broadcast_to(self.load, (k, len(self.load))).astype(complex)
        rhs = rhs - (self.Psi[None, :, :] * (z * vb)[:, None, :]).sum(axis=2)
        Y = self._solve(w, np.concatenate(
            [rhs[:, :, None], np.broadcast_to(self.Psi, (k,) + self.Psi.shape)], axis=2))
        y, Z = Y[:, :, 0], Y[:, :, 1:]
        Pty = np.einsum("nm,kn->km", self.Psi, y)
        PtZ = np.einsum("nm,knj->kmj", self.Psi, Z)
        d = iw[:, None] * z                                         # (k, m)
        A = np.eye(m)[None] + d[:, :, None] * PtZ
        q = np.linalg.solve(A, (d * Pty)[:, :, None])[:, :, 0] if m else np.zeros((k, 0))
        X = y - np.einsum("knj,kj->kn", Z, q)
        acc = -(w ** 2)[:, None] * np.einsum("np,kn->kp", self.R, X) + self.point_base
        vel = iw[:, None] * np.einsum("nm,kn->km", self.Psi, X) + vb
        return acc, vel


def linear_response(case, configuration: str, psd: Psd, input_: str = "force", z=None,
                    masses=None, freqs=None) -> tuple:
    """(grid [Hz], acceleration PSDs (k, points), hole velocity PSDs (k, holes)) of
    the linear ``configuration`` with fixed impedances ``z`` (holes,) or none."""
    structure = assemble(case, configuration, masses) if masses is not None \
        else assemble(case, configuration)
    grid = analysis_grid(structure, psd.band) if freqs is None else freqs
    lin = _Linear(case, structure, grid, input_)
    zz = np.zeros((len(grid), structure.holes.shape[1]), dtype=complex) if z is None \
        else np.broadcast_to(np.asarray(z, dtype=complex), (len(grid), len(z)))
    acc, vel = lin.response(zz)
    s = psd(grid)
    return grid, np.abs(acc) ** 2 * s[:, None], np.abs(vel) ** 2 * s[:, None]


def _rms(grid, psd_columns) -> np.ndarray:
    return np.sqrt(np.trapezoid(psd_columns, grid, axis=0))


def _mean_frequency(grid, psd_columns) -> np.ndarray:
    """√(∫ f² S / ∫ S) per column [Hz]."""
    return np.sqrt(np.trapezoid(grid[:, None] ** 2 * psd_columns, grid, axis=0)
                   / np.maximum(np.trapezoid(psd_columns, grid, axis=0), 1e-300))


def _warn_paper_model(case) -> None:
    if any(p.bed_model == 0 for p in case.dampers):
        warnings.warn("the paper's model (bed_model 0) reads a sine's amplitude and frequency "
                      "from its estimators: under a broadband motion they follow the envelope "
                      "and the zero-crossing rate, so its random response is indicative only; "
                      "the bouncing bed (1) or a table (2) hold for any motion")


def _linearized(case, psd: Psd, input_: str, r, tol: float = 1e-4,
                max_iterations: int = 200) -> RandomResult:
    _warn_paper_model(case)
    curve = r.damping_curve(case)
    empty = assemble(case, "empty")
    loaded = assemble(case, "loaded", curve.rigid_masses)
    grid = analysis_grid(empty, psd.band)
    s = psd(grid)
    acc_e, _ = _Linear(case, empty, grid, input_).response(
        np.zeros((len(grid), empty.holes.shape[1]), dtype=complex))
    psd_e = np.abs(acc_e) ** 2 * s[:, None]
    lin = _Linear(case, loaded, grid, input_)
    m = loaded.holes.shape[1]
    u, weights = scipy.special.roots_genlaguerre(RAYLEIGH_NODES, 1.0)
    weights = weights / weights.sum()                   # ∫ u e^-u du = 1
    acc, vel = lin.response(np.zeros((len(grid), m), dtype=complex))
    sv = np.abs(vel) ** 2 * s[:, None]
    sigma, fbar = _rms(grid, sv), _mean_frequency(grid, sv)
    iterations, change = 0, math.inf
    while iterations < max_iterations:
        iterations += 1
        z_new = np.zeros(m, dtype=complex)
        for j in range(m):                  # hole j at its own mean frequency
            for uq, wq in zip(u, weights):
                z_new[j] += wq * curve(sigma * math.sqrt(2.0 * uq), float(fbar[j]))[j]
        # c + i ω m_eff at every grid frequency, from z at the mean frequency
        c, meff = z_new.real, z_new.imag / (2 * math.pi * fbar)
        zz = c[None, :] + 1j * lin.w[:, None] * meff[None, :]
        acc, vel = lin.response(zz)
        sv = np.abs(vel) ** 2 * s[:, None]
        new_sigma, fbar = _rms(grid, sv), _mean_frequency(grid, sv)
        change = np.max(np.abs(new_sigma / sigma - 1.0))
        sigma = np.sqrt(sigma * new_sigma)            # geometric under-relaxation
        if change < tol:
            break
    else:
        warnings.warn(f"the statistical linearisation did not settle in {max_iterations} "
                      f"iterations (last change {change:.2g})")
    psd_l = np.abs(acc) ** 2 * s[:, None]
    rms_l = _rms(grid, psd_l)
    return RandomResult(grid, psd_e, psd_l, _rms(grid, psd_e), rms_l, rms_l[None, :],
                        sigma, tuple(case.point_names), "linearized", input_, psd.band, 1,
                        iterations, None, None, float(grid[1] - grid[0]), psd.source)


def multisine(psd: Psd, samples: int, step: float, seed: int) -> np.ndarray:
    """One period (``samples`` values at t_k = k ``step`` [s]) of the random-phase
    multisine of ``psd`` on the grid k/(samples·step): mean square Σ S Δf."""
    rng = np.random.default_rng(seed)
    df = 1.0 / (samples * step)
    k = np.arange(samples // 2 + 1)
    amplitude = np.sqrt(2.0 * psd(k * df) * df)
    amplitude[0] = 0.0
    if samples % 2 == 0:
        amplitude[-1] = 0.0                      # no line at Nyquist
    spectrum = 0.5 * samples * amplitude * np.exp(2j * math.pi * rng.random(len(k)))
    return np.fft.irfft(spectrum, samples)


def _realisation(runtime, case, configuration: str, psd: Psd, seed: int, step: float,
                 transient: int, samples: int, damper_frequency: float) -> tuple:
    """One seed's run of ``configuration``: (the band's RMS (points,), Welch's f and
    PSDs, the whole signal's RMS)."""
    import scipy.signal          # here: the command line does not load it to parse

    period = multisine(psd, samples, step, seed)
    bank = None
    if configuration == "loaded":
        bank = runtime.bank(case, damper_frequency, owner="random")
        structure = assemble(case, "loaded", bank.rigid_masses)
    else:
        structure = assemble(case, "empty")
    master = Master(structure, bank, case.coupling, rho_inf=case.rho_inf)
    master.track_energy = False
    load = structure.force_vector(case.excite_point)
    k = np.arange(transient + 1)
    master.advance(transient, step, load=load, waveform=period[k % samples],
                   frequency=damper_frequency, record=False)
    k = transient + np.arange(samples + 1)
    seg = master.advance(samples, step, load=load, waveform=period[k % samples],
                         frequency=damper_frequency)
    acc = seg.acceleration[1:]                  # one whole period of the multisine
    lines = np.fft.rfft(acc, axis=0) / samples  # its exact line spectrum (Parseval)
    power = 2.0 * np.abs(lines) ** 2
    power[0] /= 2.0
    if samples % 2 == 0:
        power[-1] /= 2.0
    f_lines = np.fft.rfftfreq(samples, step)
    band = (f_lines >= psd.band[0]) & (f_lines <= psd.band[1])
    rms = np.sqrt(power[band].sum(axis=0))
    broadband = np.sqrt(np.mean(acc ** 2, axis=0))
    nperseg = samples // WELCH_DIVISIONS
    f, p = scipy.signal.welch(acc, fs=1.0 / step, window="hann", nperseg=nperseg,
                              noverlap=nperseg // 2, axis=0, detrend=False)
    return rms, f, p, broadband


def _time(case, psd: Psd, seeds: int, duration: float | None, r) -> RandomResult:
    zw = _decay_rates(assemble(case, "empty"), psd.band)        # ζ ω
    lightest = zw.min() if zw.size else 2 * math.pi * psd.band[0]
    h = float(case.step)
    psd.check_step(h, STEPS_PER_PERIOD)
    given = duration is not None
    if duration is None:                       # Δf = half the lightest half-bandwidth ζ f
        duration = 1.0 / (lightest / (2 * math.pi) / 2)
    samples = int(round(duration / h))
    if samples > MAX_SAMPLES:
        raise InputError("--duration", duration if given else f"{duration:.4g} (its default, "
                         f"from the lightest mode's damping)", f"at most {MAX_SAMPLES * h:g} "
                         f"s ({MAX_SAMPLES:.0e} steps of {h:g} s) for --method time")
    if samples < 16 * WELCH_DIVISIONS:
        raise InputError("--duration", duration, f">= {16 * WELCH_DIVISIONS * h:g} s "
                         f"({16 * WELCH_DIVISIONS} steps of {h:g} s)")
    if 1.0 / (samples * h) > psd.band[1] - psd.band[0]:
        raise InputError("--duration", duration, f">= {1.0 / (psd.band[1] - psd.band[0]):g} s "
                         "(one line of the multisine inside the band)")
    transient = int(math.ceil(TRANSIENT_TIME_CONSTANTS / lightest / h))
    _warn_paper_model(case)                  # the inputs are good: the work starts
    grid, _, sv = linear_response(case, "empty", psd)
    damper_frequency = float(_mean_frequency(grid, sv)[0]) if sv.shape[1] else 10.0
    jobs = [(case, c, psd, 1000 + s, h, transient, samples, damper_frequency)
            for c in ("empty", "loaded") for s in range(seeds)]
    with r.bar(total=len(jobs), desc="random", unit="run") as bar:
        runs = r.map(_realisation, jobs, bar)
    empty_runs, loaded_runs = runs[:seeds], runs[seeds:]
    freq = empty_runs[0][1]
    band = (freq >= psd.band[0]) & (freq <= psd.band[1])

    def mean(rs, i):
        return np.sqrt(np.mean([x[i] ** 2 for x in rs], axis=0))

    psd_e = np.mean([x[2] for x in empty_runs], axis=0)[band]
    psd_l = np.mean([x[2] for x in loaded_runs], axis=0)[band]
    return RandomResult(freq[band], psd_e, psd_l, mean(empty_runs, 0), mean(loaded_runs, 0),
                        np.array([x[0] for x in loaded_runs]), np.full(len(case.holes), np.nan),
                        tuple(case.point_names), "time", "force", psd.band, seeds, None,
                        samples * h, h, float(freq[1] - freq[0]), psd.source,
                        mean(empty_runs, 3), mean(loaded_runs, 3))


def compute_random(case, psd: Psd, method: str = "linearized", input_: str = "force",
                   seeds: int | None = None, duration: float | None = None,
                   runtime=None) -> RandomResult:
    """The RMS response of ``case``, empty and loaded, to ``psd``.

    Parameters
    ----------
    case : Case
        Any structure the host takes (built-in or imported), its excitation point.
    psd : Psd
        The one-sided input PSD: the force at the excitation point [N²/Hz], or with
        ``input_ = "base"`` the clamp's acceleration [(m/s²)²/Hz].
    method : str
        "linearized" or "time" (module docstring).
    input_ : str
        "force" or "base" (the built-in beam, linearized).
    seeds : int, optional
        Time: the realisations (each run empty and loaded; default 4).
        ``seeds`` and ``duration`` given to the linearized method: a warning
        that it ignores them.
    duration : float, optional
        Time: the measured period T [s] (default: 1/Δf with Δf half the lightest
        mode's ζ f).
    runtime : Runtime, optional
        The dampers and the jobs (seeds in parallel over its workers or cluster).
    """
    if method not in RANDOM_METHODS:
        raise InputError("--method", method, f"one of {', '.join(RANDOM_METHODS)}")
    if input_ not in RANDOM_INPUTS:
        raise InputError("--input", input_, f"one of {', '.join(RANDOM_INPUTS)}")
    if input_ == "base" and case.imported:
        raise InputError("--input", "base", "force for an imported structure (its clamp is "
                         "not in the model); base only for the built-in beam")
    if input_ == "base" and method == "time":
        raise InputError("--input", "base", "with --method linearized (the time domain takes "
                         "a force PSD)")
    wanted = "acceleration" if input_ == "base" else "force"
    if psd.quantity is not None and psd.quantity != wanted:
        article = "an" if psd.quantity[0] in "aeiou" else "a"
        fix = ("--input base (the clamp's acceleration)" if wanted == "force"
               else "a force PSD in N²/Hz")
        raise InputError("--psd", psd.source, f"{article} {psd.quantity} PSD, while --input "
                         f"{input_} takes a {wanted} PSD: {fix}")
    if seeds is not None and not (isinstance(seeds, int) and seeds >= 1):
        raise InputError("--seeds", seeds, "an integer >= 1")
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise InputError("--duration", duration, "> 0 [s]")
    if method == "linearized":
        ignored = [flag for flag, value in (("--duration", duration), ("--seeds", seeds))
                   if value is not None]
        if ignored:
            warnings.warn(f"{' and '.join(ignored)} apply to --method time only; the "
                          "linearized method has no realisations and ignores "
                          + ("them" if len(ignored) > 1 else "it"))
    with own(runtime) as r:
        if method == "linearized":
            return _linearized(case, psd, input_, r)
        return _time(case, psd, DEFAULT_SEEDS if seeds is None else seeds, duration, r)
