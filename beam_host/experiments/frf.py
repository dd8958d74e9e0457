"""The FRF command's computation, for both methods (its files: :mod:`beam_host.reports.frf_report`).

``cosim``: stepped sine in the time domain through the co-simulation master;
``hb``: harmonic balance in the frequency domain (``harmonic``). Both give
the inertance at the measurement points (P1..P6 on the beam) of the empty
and the loaded structure and the eq 23/24 metrics of every resonance in the
sweep.

The stepped sine's default dwell, ``seeded``, starts every frequency on its
predicted steady state (one serial harmonic-balance pass on the time
stepping, which follows the damped branch up the sweep), so its frequencies
are independent: the sweep is cut into contiguous pieces of about equal
cost that run where the runtime says, and the result is the serial one, digit
for digit. ``continue`` is the rig's protocol (each frequency continues from
the last one's state); its sweeps run in one piece each.
"""

from __future__ import annotations

import bisect
import math
import warnings
from dataclasses import dataclass, field, replace

import numpy as np

from damper_fmu.component import acceleration_ratio
from damper_fmu.importer.describing import gas_share, inertia_ratio

from beam_host.case import Case
from beam_host.errors import InputError
from beam_host.solvers.harmonic import Discretized, harmonic_balance
from beam_host.solvers.integrator import period_steps
from beam_host.solvers.peaks import refined_peaks, resonance_peaks
from beam_host.runtime import own
from beam_host.experiments.stepped import DWELLS, Protocol, Seeds, SteppedSine, min_steps, stepped_sine, \
    steady_state_seeds
from beam_host.structures.structure import assemble

__all__ = ["FrfResult", "PeakDiagnostic", "compute_frf", "check_frf", "sweep_frequencies",
           "frf_columns", "METHODS", "DWELLS"]

METHODS = ("cosim", "hb")

#: Rough cost of one step [s]: with four dampers, and of the beam alone
#: (only the cut of a sweep into pieces of equal cost depends on them).
_STEP_COST = {"loaded": 130e-6, "empty": 40e-6}


def sweep_frequencies(fmin: float, fmax: float, df: float) -> np.ndarray:
    """fmin, fmin + df, ... <= fmax [Hz].

    Parameters
    ----------
    fmin, fmax : float
        The first and the last frequency [Hz], 0 < fmin <= fmax.
    df : float
        The step [Hz], > 0.

    Raises
    ------
    ValueError
        Naming ``fmin``, ``fmax`` or ``df`` if one is not > 0 or fmax < fmin.
    """
    for name, value in (("fmin", fmin), ("fmax", fmax), ("df", df)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{name} = {value!r}: must be > 0 [Hz]")
    if fmax < fmin:
        raise ValueError(f"fmax = {fmax!r}: must be >= fmin = {fmin!r}")
    n = int(math.floor((fmax - fmin) / df + 1e-9)) + 1
    return fmin + df * np.arange(n)


def frf_columns(point_names) -> list:
    """frf.csv's header: frequency, empty_<point>..., loaded_<point>..."""
    return ["frequency"] + [f"empty_{p}" for p in point_names] \
        + [f"loaded_{p}" for p in point_names]


@dataclass(frozen=True)
class PeakDiagnostic:
    """At one loaded peak, the hole that moves most (spec section 9).

    Attributes
    ----------
    mode, point : int
        The peak's mode and measurement point, 1-based [-].
    frequency : float
        The loaded peak's frequency [Hz].
    hole : int
        The hole that moves most there, 1-based [-].
    velocity_amplitude : float
        Its velocity amplitude V [m/s].
    gamma : float
        Γ = V ω / g [-]: below 1 a real bed rests on the bottom.
    eta_bed : float
        η_bed = c / (m_p ω) [-] (at most 0.5 for a dashpot on a free mass).
    gas_share : float or None
        The gas's share of the hole's dissipation there [-] (0 for the paper's
        model, None for a table without one).
    """

    mode: int
    point: int
    frequency: float
    hole: int
    velocity_amplitude: float
    gamma: float
    eta_bed: float
    gas_share: float | None = None

    def row(self) -> dict:
        """As summary.json's ``peak_diagnostics`` hold it."""
        return dict(mode=self.mode, point=self.point, frequency=self.frequency,
                    hole=self.hole, velocity_amplitude=self.velocity_amplitude,
                    gamma=self.gamma, eta_bed=self.eta_bed, gas_share=self.gas_share)


@dataclass
class FrfResult:
    """Empty and loaded inertance at the measurement points over ``frequency`` (k,).

    ``H_empty``, ``H_loaded`` (k, points) complex [(m/s2)/N];
    ``total_particle_mass`` the powder of all holes [kg] (summary.json's
    ``particle_mass``); ``peaks`` the eq 23/24 :class:`Peak` list;
    ``diagnostics`` a :class:`PeakDiagnostic` per refined peak; ``notes`` what
    the method reports besides (unconverged or rejected frequencies, ...).
    """

    method: str
    case: Case
    frequency: np.ndarray
    H_empty: np.ndarray
    H_loaded: np.ndarray
    total_particle_mass: float
    peaks: list
    point_names: tuple
    notes: dict = field(default_factory=dict)
    diagnostics: tuple = ()

    def diagnostic(self, mode: int, point: int) -> PeakDiagnostic:
        """The :class:`PeakDiagnostic` of one peak (KeyError if it has none)."""
        for d in self.diagnostics:
            if (d.mode, d.point) == (mode, point):
                return d
        raise KeyError((mode, point))


def _cost(case: Case, freqs, configuration: str) -> np.ndarray:
    """Rough wall time [s] of each frequency of a seeded stepped sine."""
    periods = 6 if configuration == "loaded" else 2   # prime, check, 2 measured, 2 stability
    fewest = min_steps(configuration)
    return np.array([periods * period_steps(f, case.step, fewest)[0] for f in freqs],
                    dtype=float) * _STEP_COST[configuration]


def _pieces(cost: np.ndarray, count: int) -> list:
    """``count`` (or fewer) contiguous slices of about equal total ``cost``."""
    edges = np.searchsorted(np.cumsum(cost), cost.sum() * np.arange(1, count) / count)
    bounds = sorted({0, len(cost), *(int(e) + 1 for e in edges if e < len(cost) - 1)})
    return [slice(a, b) for a, b in zip(bounds[:-1], bounds[1:])]


def _sweep_piece(runtime, case: Case, configuration: str, freqs, seeds, dwell: str):
    """One independent piece of a stepped sine (a job, on the runtime it runs on)."""
    return stepped_sine(case, configuration, freqs, Protocol(dwell), seeds=seeds,
                        runtime=runtime)


def _join(parts: list) -> SteppedSine:
    cat = np.concatenate
    return SteppedSine(cat([p.frequency for p in parts]), cat([p.H for p in parts]),
                       cat([p.hole_velocity for p in parts]), cat([p.periods for p in parts]),
                       parts[0].particle_masses,
                       [f for p in parts for f in p.unsettled],
                       [f for p in parts for f in p.seed_rejected],
                       [f for p in parts for f in p.seed_unstable])


def stepped_sine_frf(case: Case, freqs, dwell: str = "seeded", runtime=None,
                     progress=None) -> tuple:
    """(empty, loaded) stepped sines over ``freqs``, the pieces run by ``runtime``.

    With ``dwell="seeded"`` the seeds come from one serial pass here and each
    sweep is cut into pieces (about three per worker) of equal cost; with
    ``"continue"`` each sweep is one job. ``progress`` advances by one per
    frequency and configuration as pieces finish. The runtime's map runs the
    pieces here on its own dampers, or in its workers on theirs.
    """
    if dwell not in DWELLS:
        raise ValueError(f"dwell = {dwell!r}: one of {', '.join(DWELLS)}")
    configurations = ("empty", "loaded")
    with own(runtime) as r:
        work, sizes, layout = [], [], []
        if dwell == "seeded":
            cost = {c: _cost(case, freqs, c) for c in configurations}
            total = sum(x.sum() for x in cost.values())
            count = 24 if r.scheduler is not None else 3 * r.workers
            for c in configurations:
                seeds = steady_state_seeds(case, c, freqs, runtime=r)
                n = max(1, round(count * cost[c].sum() / total)) if r.parallel else 1
                for piece in _pieces(cost[c], n):
                    work.append((case, c, freqs[piece], seeds.take(piece), dwell))
                    sizes.append(piece.stop - piece.start)
                    layout.append(c)
        else:
            for c in configurations:
                work.append((case, c, freqs, None, dwell))
                sizes.append(len(freqs))
                layout.append(c)
        results = r.map(_sweep_piece, work, progress, sizes=sizes)
    return tuple(_join([res for res, c in zip(results, layout) if c == want])
                 for want in configurations)


def _harmonic_frf(case: Case, freqs, runtime, progress) -> tuple:
    """(H_empty, H_loaded, loaded hole velocities, masses, notes) by harmonic balance."""
    curve = runtime.damping_curve(case)
    masses = curve.particle_masses.copy()
    H_e = harmonic_balance(assemble(case, "empty"), freqs, case.excite_point,
                           case.force_amplitude, progress=progress).H
    res = harmonic_balance(assemble(case, "loaded", curve.rigid_masses), freqs,
                           case.excite_point, case.force_amplitude, curve, progress=progress)
    notes = {"unconverged": res.unconverged,
             "max_iterations": int(res.iterations.max()) if len(res.iterations) else 0}
    if res.unconverged:
        warnings.warn(f"harmonic balance did not converge at {len(res.unconverged)} "
                      f"frequencies (first: {res.unconverged[0]:g} Hz; listed in summary.json)")
    return H_e, res.H, res.hole_velocity, masses, notes


class _ResponseAt:
    """f, i -> |H| at every point at f by harmonic balance. With dampers the fixed
    point starts from the solution at the nearest frequency solved so far (the
    grid's, then the search's own, which close in on the peak: a start from
    the grid point alone is far from a sharp peak's solution on a coarse grid);
    ``unconverged`` lists where it did not converge."""

    def __init__(self, structure, case: Case, curve=None, grid=None, grid_velocity=None,
                 discretization=None):
        self.structure, self.case, self.curve = structure, case, curve
        self.discretization = discretization
        # the frequencies solved so far, ascending, and their hole velocity amplitudes
        self.solved, self.speeds = [], []
        if grid_velocity is not None:
            for g, v in sorted(zip(np.asarray(grid, dtype=float).tolist(),
                                   np.abs(grid_velocity)), key=lambda gv: gv[0]):
                self.solved.append(g)
                self.speeds.append(v)
        self.unconverged = []

    def _nearest(self, f: float):
        """The hole speeds at the solved frequency nearest to f (None: none yet)."""
        k = bisect.bisect_left(self.solved, f)
        near = [j for j in (k - 1, k) if 0 <= j < len(self.solved)]
        if not near:
            return None
        return self.speeds[min(near, key=lambda j: abs(self.solved[j] - f))]

    def __call__(self, f: float, i: int) -> np.ndarray:
        r = harmonic_balance(self.structure, [f], self.case.excite_point,
                             self.case.force_amplitude, self.curve, initial=self._nearest(f),
                             discretization=self.discretization)
        if self.curve is not None:
            k = bisect.bisect_left(self.solved, f)
            self.solved.insert(k, float(f))
            self.speeds.insert(k, np.abs(r.hole_velocity[0]))
        self.unconverged += r.unconverged
        return np.abs(r.H[0])


def _measured_at(case: Case, freqs, grid_velocity, nearest, dwell: str, runtime) -> dict:
    """The loaded stepped sine at ``freqs`` (each seeded from the grid's nearest
    solution, or continued as on the rig): f -> |H| at every point."""
    if not freqs:
        return {}
    if dwell == "seeded":
        disc = Discretized(case.step, min_steps("loaded"), case.rho_inf)
        parts = []
        curve = runtime.damping_curve(case, disc)
        loaded = assemble(case, "loaded", curve.rigid_masses)
        for f, i in zip(freqs, nearest):
            r = harmonic_balance(loaded, [f], case.excite_point, case.force_amplitude,
                                 curve, initial=np.abs(grid_velocity[i]),
                                 discretization=disc, keep_state=True)
            k_m, s_v, s_a = disc(f)
            parts.append((-1j * r.X[0], s_v, s_a, r.damping[0], r.unconverged))
        seeds = Seeds(np.array(freqs), np.array([p[0] for p in parts]),
                      np.array([p[1] for p in parts]), np.array([p[2] for p in parts]),
                      np.array([p[3] for p in parts]), [u for p in parts for u in p[4]])
        run = stepped_sine(case, "loaded", freqs, Protocol("seeded"), seeds=seeds,
                           runtime=runtime)
    else:
        run = stepped_sine(case, "loaded", freqs, Protocol("continue"), runtime=runtime)
    return dict(zip(freqs, np.abs(run.H)))


def _refine(case: Case, method: str, freqs, H_e, H_l, V_l, masses, dwell, runtime) -> tuple:
    """(eq 23/24 rows with each peak refined between grid points, the peaks'
    diagnostics, the refinement's unconverged frequencies) (docstring of
    :func:`compute_frf`)."""
    empty = assemble(case, "empty")
    f_e = empty.natural_frequencies(12)[0]
    f_l = assemble(case, "loaded", masses).natural_frequencies(12)[0]   # powder riding
    mag_e, mag_l, total = np.abs(H_e), np.abs(H_l), float(masses.sum())
    disc = {c: Discretized(case.step, min_steps(c), case.rho_inf) for c in ("empty", "loaded")} \
        if method == "cosim" else {"empty": None, "loaded": None}
    curve = runtime.damping_curve(case, disc["loaded"])
    loaded = assemble(case, "loaded", curve.rigid_masses)
    loaded_at = _ResponseAt(loaded, case, curve, freqs, V_l, disc["loaded"])
    rows = refined_peaks(freqs, mag_e, mag_l, f_e, f_l, total,
                         _ResponseAt(empty, case, discretization=disc["empty"]), loaded_at,
                         case.point_names)
    if loaded_at.unconverged:
        warnings.warn(f"harmonic balance did not converge at {len(loaded_at.unconverged)} "
                      "frequencies of the peaks' refinement (listed in summary.json)")
    if method == "cosim":
        # the stepped sine's loaded peaks: searched on its own prediction, measured by
        # co-simulating the refined frequencies
        extra = sorted({r.frequency_loaded for r in rows} - set(freqs.tolist()))
        nearest = [int(np.argmin(np.abs(freqs - f))) for f in extra]
        measured = _measured_at(case, extra, V_l, nearest, dwell, runtime)
        for n, r in enumerate(rows):
            f = r.frequency_loaded
            if f in measured:
                grid_i = int(np.argmin(np.abs(freqs - f)))
                a_p = float(measured[f][r.point - 1])
                if a_p < mag_l[grid_i, r.point - 1]:    # the grid point is the maximum
                    f, a_p = float(freqs[grid_i]), float(mag_l[grid_i, r.point - 1])
                rows[n] = replace(r, frequency_loaded=f, a_p=a_p)
    return rows, _peak_diagnostics(case, rows, freqs, V_l, disc["loaded"], runtime), \
        sorted(loaded_at.unconverged)


def _peak_diagnostics(case: Case, rows, freqs, V_l, discretization, runtime) -> list:
    """At every reported loaded peak: the hole that moves most, its velocity
    amplitude V, Gamma = V w / g and eta_bed = c / (m_p w) (spec section 9)."""
    speeds = {}
    curve = runtime.damping_curve(case, discretization)
    loaded = assemble(case, "loaded", curve.rigid_masses)
    for f in sorted({r.frequency_loaded for r in rows}):
        i = int(np.argmin(np.abs(freqs - f)))
        res = harmonic_balance(loaded, [f], case.excite_point, case.force_amplitude, curve,
                               initial=np.abs(V_l[i]), discretization=discretization)
        speeds[f] = np.abs(res.hole_velocity[0])
    out = []
    for r in rows:
        f = r.frequency_loaded
        j = int(np.argmax(speeds[f]))
        p = case.dampers[j]
        V = float(speeds[f][j])
        out.append(PeakDiagnostic(r.mode, r.point, f, j + 1, V,
                                  acceleration_ratio(V, f, p.gravity), inertia_ratio(p, V, f),
                                  gas_share(p, V, f)))
    return out


def compute_frf(case: Case, freqs, method: str, runtime=None, dwell: str | None = None,
                refine: bool = True, progress=None) -> FrfResult:
    """Empty and loaded inertance at the measurement points over ``freqs`` by ``method``.

    ``dwell`` is the stepped sine's (:func:`beam_host.experiments.stepped.stepped_sine`);
    its pieces run where ``runtime`` says.

    With ``refine`` (the default) every peak of eqs 23-24 is the FRF's true
    maximum between grid points, as in :mod:`beam_host.experiments.studies` (a
    zeta = 0.003 mode is 0.07 Hz wide; a 1 Hz grid misses its top): a
    bounded search between the grid neighbours of each mode's grid maximum,
    on the continuous response for ``hb``; for ``cosim`` on the stepped
    sine's discrete steady state (exact for the empty beam), the loaded
    heights then measured by co-simulating the refined frequencies with the
    same dwell. Without ``refine`` the peaks are the grid's.

    Parameters
    ----------
    case : Case
        The structure, holes, powder, excitation (point, force [N]), numerics and
        the dampers' backend.
    freqs : array (k,)
        The sweep's frequencies [Hz] (:func:`sweep_frequencies`).
    method : str
        "hb" (harmonic balance) or "cosim" (stepped sine in the time domain).
    runtime : Runtime, optional
        The dampers opened once, the FMU, where the stepped sine's pieces run
        (:class:`beam_host.runtime.Runtime`; default: one of its own, serial).
    dwell : str, optional
        The stepped sine's start at each frequency: "seeded" (default) or
        "continue"; refused with ``method="hb"``.
    refine : bool
        Refine every peak between grid points (above).
    progress : tqdm-like, optional
        Advanced by one per frequency and configuration.
    """
    with own(runtime) as r:
        check_frf(method, dwell, r)
        return _compute_frf(case, np.asarray(freqs, dtype=float), method, progress, dwell or
                            "seeded", refine, r)


def check_frf(method: str, dwell: str | None = None, runtime=None) -> None:
    """Refuse what :func:`compute_frf` cannot do, naming the parameter: an unknown
    ``method`` or ``dwell``, and a dwell or a parallel runtime with harmonic balance
    (one process, no dwell)."""
    if method not in METHODS:
        raise InputError("method", method, f"one of {', '.join(METHODS)}")
    if dwell is not None and dwell not in DWELLS:
        raise InputError("dwell", dwell, f"one of {', '.join(DWELLS)}")
    if method == "hb":
        if dwell is not None:
            raise InputError("dwell", dwell, "only with --method cosim")
        if runtime is not None and runtime.scheduler is not None:
            raise InputError("scheduler", runtime.scheduler, "only with --method cosim")
        if runtime is not None and runtime.workers > 1:
            raise InputError("workers", runtime.workers, "only with --method cosim")


def _compute_frf(case: Case, freqs, method: str, progress, dwell: str, refine: bool,
                 runtime) -> FrfResult:
    if method == "cosim":
        empty, loaded = stepped_sine_frf(case, freqs, dwell, runtime, progress)
        masses, H_e, H_l, V_l = loaded.particle_masses, empty.H, loaded.H, loaded.hole_velocity
        notes = {"dwell": dwell, "unsettled_loaded": loaded.unsettled,
                 "seed_rejected_loaded": loaded.seed_rejected,
                 "seed_unstable_loaded": loaded.seed_unstable,
                 "periods_loaded": int(loaded.periods.sum())}
        if loaded.unsettled:
            warnings.warn(f"{len(loaded.unsettled)} frequencies did not settle within the "
                          "dwell limit (listed in summary.json)")
    else:
        H_e, H_l, V_l, masses, notes = _harmonic_frf(case, freqs, runtime, progress)
    empty = assemble(case, "empty")
    diagnostics = ()
    if refine and len(freqs) > 1:
        peaks, diagnostics, notes["refine_unconverged"] = _refine(
            case, method, freqs, H_e, H_l, V_l, masses, dwell, runtime)
    else:
        peaks = resonance_peaks(freqs, np.abs(H_e), np.abs(H_l),
                                empty.natural_frequencies(12)[0],
                                assemble(case, "loaded", masses).natural_frequencies(12)[0],
                                float(masses.sum()), case.point_names)
    notes["peaks_refined"] = bool(refine and len(freqs) > 1)
    return FrfResult(method, case, freqs, H_e, H_l, float(masses.sum()), peaks,
                     empty.point_names, notes, tuple(diagnostics))
