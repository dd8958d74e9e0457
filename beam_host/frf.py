"""The FRF command's computation and files, for both methods.

``cosim``: stepped sine in the time domain through the co-simulation master;
``hb``: harmonic balance in the frequency domain (``harmonic``). Both give
the inertance magnitude at P1..P6 of the empty and the loaded beam and the
eq 23/24 metrics of every resonance in the sweep.

The stepped sine's default dwell, ``seeded``, starts every frequency on its
predicted steady state (one serial harmonic-balance pass on the time
stepping, which follows the damped branch up the sweep), so its frequencies
are independent: the sweep is cut into contiguous pieces of about equal
cost that run where ``jobs`` says, and the result is the serial one, digit
for digit. ``continue`` is the rig's protocol (each frequency continues from
the last one's state); its sweeps run in one piece each.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from damper_fmu.results import write_csv, write_json

from .beam import build_beam, natural_frequencies
from .case import POINT_NAMES as POINTS, Case, CaseError
from .cosim import assemble
from .experiments import DWELLS, SteppedSine, min_steps, resonance_peaks, stepped_sine, \
    steady_state_seeds
from .harmonic import DampingCurve, harmonic_balance
from .newmark import period_steps

__all__ = ["FrfResult", "compute_frf", "write_frf", "sweep_frequencies", "METHODS", "DWELLS"]

METHODS = ("cosim", "hb")

#: Rough cost of one step [s]: with four dampers, and of the beam alone
#: (only the cut of a sweep into pieces of equal cost depends on them).
_STEP_COST = {True: 130e-6, False: 40e-6}


def sweep_frequencies(fmin: float, fmax: float, df: float) -> np.ndarray:
    """fmin, fmin + df, ... <= fmax [Hz]."""
    for name, value in (("--fmin", fmin), ("--fmax", fmax), ("--df", df)):
        if not (math.isfinite(value) and value > 0):
            raise CaseError(name, value, "> 0 [Hz]")
    if fmax < fmin:
        raise CaseError("--fmax", fmax, f">= --fmin = {fmin}")
    n = int(math.floor((fmax - fmin) / df + 1e-9)) + 1
    return fmin + df * np.arange(n)


@dataclass
class FrfResult:
    method: str
    case: Case
    frequency: np.ndarray
    empty: np.ndarray            # |H| (k, 6)
    loaded: np.ndarray
    particle_mass: float
    peaks: list
    notes: dict = field(default_factory=dict)


def _cost(case: Case, freqs, loaded: bool) -> np.ndarray:
    """Rough wall time [s] of each frequency of a seeded stepped sine."""
    periods = 4 if loaded else 2            # priming, the check, two measured / two measured
    fewest = min_steps(loaded)
    return np.array([periods * period_steps(f, case.step, fewest)[0] for f in freqs],
                    dtype=float) * _STEP_COST[loaded]


def _pieces(cost: np.ndarray, count: int) -> list:
    """``count`` (or fewer) contiguous slices of about equal total ``cost``."""
    edges = np.searchsorted(np.cumsum(cost), cost.sum() * np.arange(1, count) / count)
    bounds = sorted({0, len(cost), *(int(e) + 1 for e in edges if e < len(cost) - 1)})
    return [slice(a, b) for a, b in zip(bounds[:-1], bounds[1:])]


def _sweep_piece(case: Case, loaded: bool, freqs, seeds, dwell: str, fmu_path):
    """One independent piece of a stepped sine (a job)."""
    return stepped_sine(case, loaded, freqs, fmu_path=fmu_path, dwell=dwell, seeds=seeds)


def _join(parts: list) -> SteppedSine:
    cat = np.concatenate
    return SteppedSine(cat([p.frequency for p in parts]), cat([p.H for p in parts]),
                       cat([p.hole_velocity for p in parts]), cat([p.periods for p in parts]),
                       parts[0].particle_masses,
                       [f for p in parts for f in p.unsettled],
                       [f for p in parts for f in p.seed_rejected])


def stepped_sine_frf(case: Case, freqs, fmu_path=None, dwell: str = "seeded", jobs=None,
                     progress=None) -> tuple:
    """(empty, loaded) stepped sines over ``freqs``, the pieces run by ``jobs``.

    With ``dwell="seeded"`` the seeds come from one serial pass here and
    each sweep is cut into pieces (about three per worker) of equal cost;
    with ``"continue"`` each sweep is one job. ``progress`` advances by one
    per frequency and configuration as pieces finish.
    """
    from .parallel import Jobs

    if dwell not in DWELLS:
        raise CaseError("--dwell", dwell, f"one of {', '.join(DWELLS)}")
    runner = jobs or Jobs()
    fmu = runner.fmu(fmu_path) if case.backend == "fmu" else fmu_path
    work, sizes, layout = [], [], []
    if dwell == "seeded":
        cost = {loaded: _cost(case, freqs, loaded) for loaded in (False, True)}
        total = cost[False].sum() + cost[True].sum()
        parallel = runner.scheduler is not None or runner.workers > 1
        count = 24 if runner.scheduler is not None else 3 * runner.workers
        for loaded in (False, True):
            seeds = steady_state_seeds(case, loaded, freqs, fmu_path=fmu)
            n = max(1, round(count * cost[loaded].sum() / total)) if parallel else 1
            for piece in _pieces(cost[loaded], n):
                work.append((case, loaded, freqs[piece], seeds.take(piece), dwell, fmu))
                sizes.append(piece.stop - piece.start)
                layout.append(loaded)
    else:
        for loaded in (False, True):
            work.append((case, loaded, freqs, None, dwell, fmu))
            sizes.append(len(freqs))
            layout.append(loaded)
    results = runner.map(_sweep_piece, work, progress, sizes=sizes)
    empty = _join([r for r, l in zip(results, layout) if not l])
    loaded = _join([r for r, l in zip(results, layout) if l])
    return empty, loaded


def compute_frf(case: Case, freqs, method: str, fmu_path=None, progress=None, jobs=None,
                dwell: str = "seeded") -> FrfResult:
    """Empty and loaded inertance at P1..P6 over ``freqs`` by ``method``.

    ``jobs`` (:class:`beam_host.parallel.Jobs`) runs the stepped sine's
    pieces; ``dwell`` is the stepped sine's (:func:`stepped_sine`).
    """
    if method not in METHODS:
        raise CaseError("--method", method, f"one of {', '.join(METHODS)}")
    freqs = np.asarray(freqs, dtype=float)
    notes = {}
    if method == "cosim":
        empty, loaded = stepped_sine_frf(case, freqs, fmu_path, dwell, jobs, progress)
        masses = loaded.particle_masses
        H_e, H_l = empty.H, loaded.H
        notes["dwell"] = dwell
        notes["unsettled_loaded"] = loaded.unsettled
        notes["seed_rejected_loaded"] = loaded.seed_rejected
        notes["periods_loaded"] = int(loaded.periods.sum())
        if loaded.unsettled:
            print(f"warning: {len(loaded.unsettled)} frequencies did not settle within the "
                  "dwell limit (listed in summary.json)", file=sys.stderr)
    else:
        params = [case.damper_parameters(i) for i in range(len(case.holes))]
        with DampingCurve(case.backend, params, fmu_path) as curve:
            masses = curve.particle_masses.copy()
            H_e = harmonic_balance(assemble(case, "empty"), freqs, case.excite_point,
                                   case.force_amplitude, progress=progress).H
            res = harmonic_balance(assemble(case, "loaded", masses), freqs, case.excite_point,
                                   case.force_amplitude, curve, progress=progress)
        H_l = res.H
        notes["unconverged"] = res.unconverged
        notes["max_iterations"] = int(res.iterations.max()) if len(res.iterations) else 0
        if res.unconverged:
            print(f"warning: harmonic balance did not converge at {len(res.unconverged)} "
                  f"frequencies (first: {res.unconverged[0]:g} Hz; listed in summary.json)",
                  file=sys.stderr)
    f_empty = natural_frequencies(build_beam(case, "empty"), 12)[0]
    f_loaded = natural_frequencies(build_beam(case, "loaded", masses), 12)[0]
    mag_e, mag_l = np.abs(H_e), np.abs(H_l)
    peaks = resonance_peaks(freqs, mag_e, mag_l, f_empty, f_loaded, float(masses.sum()))
    return FrfResult(method, case, freqs, mag_e, mag_l, float(masses.sum()), peaks, notes)


def describe(case: Case) -> str:
    return (f"{case.particle_set}, packing {case.packing_ratio:g}, {len(case.holes)} holes, "
            f"excited at P{case.excite_point}, {case.backend}")


def write_frf(out: Path, result: FrfResult) -> list:
    """frf.csv, frf.png, summary.json in ``out``; returns their paths."""
    from .plots import frf_figure

    header = ["frequency"] + [f"empty_{p}" for p in POINTS] + [f"loaded_{p}" for p in POINTS]
    paths = [write_csv(out / "frf.csv", header,
                       np.column_stack([result.frequency, result.empty, result.loaded]))]
    how = "harmonic balance" if result.method == "hb" else "stepped sine (co-simulation)"
    paths.append(frf_figure(out / "frf.png", result.frequency, result.empty, result.loaded,
                            f"Inertance by {how}: {describe(result.case)}"))
    summary = {"method": result.method, "particle_mass": result.particle_mass,
               "excite": result.case.excite_point, "peaks": result.peaks,
               "case": describe(result.case)}
    summary.update(result.notes)
    paths.append(write_json(out / "summary.json", summary))
    return paths
