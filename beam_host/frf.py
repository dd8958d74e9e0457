"""The FRF command's computation and files, for both methods.

``cosim``: stepped sine in the time domain through the co-simulation master;
``hb``: harmonic balance in the frequency domain (``harmonic``). Both give
the inertance magnitude at P1..P6 of the empty and the loaded beam and the
eq 23/24 metrics of every resonance in the sweep.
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
from .experiments import resonance_peaks, stepped_sine
from .harmonic import DampingCurve, harmonic_balance

__all__ = ["FrfResult", "compute_frf", "write_frf", "sweep_frequencies", "METHODS"]

METHODS = ("cosim", "hb")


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


def compute_frf(case: Case, freqs, method: str, fmu_path=None, progress=None) -> FrfResult:
    """Empty and loaded inertance at P1..P6 over ``freqs`` by ``method``."""
    if method not in METHODS:
        raise CaseError("--method", method, f"one of {', '.join(METHODS)}")
    freqs = np.asarray(freqs, dtype=float)
    notes = {}
    if method == "cosim":
        empty = stepped_sine(case, False, freqs, progress=progress)
        loaded = stepped_sine(case, True, freqs, fmu_path=fmu_path, progress=progress)
        masses = loaded.particle_masses
        H_e, H_l = empty.H, loaded.H
        notes["unsettled_loaded"] = loaded.unsettled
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
