"""Free vibration: release from a static deflection, decay fit, the ``free`` command.

The structure is released at rest from the static deflection under a force
at the excitation point (the beam's tip P6 by default) that gives
:data:`TIP_DEFLECTION` there; accelerations at the measurement points are
recorded, without powder (empty) and with it (loaded). f1 and the damping
ratio come from the decay of the envelope at the excitation point
(:func:`decay_point`):
one exponential fitted over the record, an average where the powder's
damping depends on amplitude; :func:`damping_vs_amplitude` gives it cycle by
cycle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.linalg
import scipy.signal

from damper_fmu.results import write_csv, write_json

from .case import Case
from .cosim import Master
from .dampers import hole_parameters, open_bank
from .structure import assemble

__all__ = ["TIP_DEFLECTION", "FreeVibration", "free_vibration", "decay_fit",
           "damping_vs_amplitude",
           "loaded_first_frequency", "compute_free", "write_free"]

#: Free vibration starts from the static deflection giving this at the excitation point [m].
TIP_DEFLECTION = 0.005


@dataclass
class FreeVibration:
    """Release from a static tip deflection; time first.

    ``time`` (n+1,), ``acceleration`` and ``displacement`` (n+1, points) at
    the measurement points [m/s2, m]; energies [J]; ``particle_masses``
    (holes,) [kg], zeros when empty.
    """

    time: np.ndarray
    acceleration: np.ndarray
    displacement: np.ndarray
    initial_energy: float
    final_energy: float
    structural_dissipation: float
    damper_energy: np.ndarray
    particle_masses: np.ndarray
    point_names: tuple


def loaded_first_frequency(case: Case, masses) -> float:
    """The first natural frequency [Hz] of the beam carrying ``masses`` at its holes
    (the powder's: a bed at rest moves with the beam)."""
    return float(assemble(case, "loaded", masses).natural_frequencies(1)[0][0])


def free_vibration(case: Case, configuration: str, duration: float = 2.0,
                   step: float | None = None, backend: str | None = None,
                   coupling: str | None = None, fmu_path=None,
                   damper_frequency: float | None = None) -> FreeVibration:
    """Free vibration of the "empty" or "loaded" beam for ``duration`` [s].

    The dampers' ``frequency`` input is the loaded beam's first natural
    frequency unless given.
    """
    h = step or case.step
    n = int(round(duration / h))
    bank = None
    try:
        if configuration == "loaded":
            bank = open_bank(backend or case.backend, hole_parameters(case), 10.0, fmu_path)
            masses, rigid = bank.particle_masses.copy(), bank.rigid_masses.copy()
            if damper_frequency is None:      # the powder rides the beam at small amplitude
                damper_frequency = loaded_first_frequency(case, masses)
        else:
            masses = rigid = np.zeros(len(case.holes))
        structure = assemble(case, configuration, rigid)
        load = structure.force_vector(case.excite_point)
        u0 = scipy.linalg.solve(structure.K, load, assume_a="sym")
        u0 *= TIP_DEFLECTION / float(load @ u0)
        master = Master(structure, bank, coupling or case.coupling, rho_inf=case.rho_inf)
        master.set_state(u0)
        e0 = structure.energy(master.u, master.v)
        seg = master.advance(n, h, frequency=damper_frequency or 10.0)
        energies = bank.energies() if bank is not None else np.zeros(0)
        return FreeVibration(seg.time, seg.acceleration, seg.displacement, e0,
                             structure.energy(master.u, master.v),
                             master.structural_dissipation, energies, masses,
                             structure.point_names)
    finally:
        if bank is not None:
            bank.close()


def decay_fit(time, signal, f_guess: float) -> tuple:
    """(f1 [Hz], zeta) of the first mode from a decaying signal.

    The first 10 % of the record (the release transient of the stiff modes)
    is dropped; the rest is band-passed around ``f_guess`` (0.6-1.5 f_guess,
    zero phase), its Hilbert envelope fitted by a straight line in log scale
    over the middle 80 % (the filter's edges dropped), and the damped
    frequency taken from the zero crossings there; zeta = sigma / omega_n.
    """
    time, x = _first_mode(time, signal, f_guess)
    dt = time[1] - time[0]
    n = len(x)
    lo, hi = int(0.1 * n), int(0.9 * n)
    env = np.abs(scipy.signal.hilbert(x))
    seg_t, seg_env = time[lo:hi], env[lo:hi]
    keep = seg_env > 1e-12 * seg_env.max()
    slope, _ = np.polyfit(seg_t[keep], np.log(seg_env[keep]), 1)
    sigma = -slope
    s = x[lo:hi]
    idx = np.nonzero((s[:-1] < 0) & (s[1:] >= 0))[0]
    if len(idx) < 2:
        raise ValueError(f"fewer than two oscillations near {f_guess:.4g} Hz in the record")
    crossings = seg_t[idx] - s[idx] * dt / (s[idx + 1] - s[idx])
    f_d = (len(crossings) - 1) / (crossings[-1] - crossings[0])
    w_d = 2 * math.pi * f_d
    w_n = math.hypot(w_d, sigma)
    return w_n / (2 * math.pi), sigma / w_n


def _first_mode(time, signal, f_guess: float) -> tuple:
    """(time, band-passed signal) of the first mode: the first 10 % of the record
    (the stiff modes' release transient) dropped, 0.6-1.5 f_guess, zero phase."""
    time = np.asarray(time)
    signal = np.asarray(signal)
    start = int(0.1 * len(time))
    time, signal = time[start:], signal[start:]
    sos = scipy.signal.butter(4, [0.6 * f_guess, 1.5 * f_guess], btype="bandpass",
                              fs=1.0 / (time[1] - time[0]), output="sos")
    return time, scipy.signal.sosfiltfilt(sos, signal)


#: Stop-band attenuation of the first-mode filter of :func:`damping_vs_amplitude` [dB].
MODE_FILTER_DB = 100.0


def damping_vs_amplitude(time, signal, f1: float, f2: float | None = None,
                         floor: float = 1e-6) -> np.ndarray:
    """Damping ratio against amplitude, cycle by cycle: (cycles, 2) of [A, zeta],
    largest A first.

    The first mode (natural frequency ``f1``, the next one ``f2``, default
    3 f1) is isolated by a linear-phase FIR low-pass (Kaiser window,
    :data:`MODE_FILTER_DB` of stop-band attenuation from f1 + 0.7 (f2 - f1), pass
    band to f1 + 0.3 (f2 - f1)) kept where it is fully inside the record: a
    linear time-invariant filter maps a damped oscillation exp((-sigma + i
    omega) t) onto itself times a constant, so unlike a recursive filter it
    leaves no transient and no bias in the decay. Its positive peaks (one a
    cycle, each refined by a parabola through the three samples around it) give
    each cycle's logarithmic decrement delta = ln(A_k / A_k+1) and zeta =
    delta / sqrt(4 pi^2 + delta^2), exact for a viscously damped oscillator. A
    is the cycle's mean amplitude sqrt(A_k A_k+1) in the signal's unit; peaks
    below ``floor`` times the largest are dropped.
    """
    time = np.asarray(time, dtype=float)
    signal = np.asarray(signal, dtype=float)
    f2 = 3.0 * f1 if f2 is None else f2
    nyquist = 0.5 / (time[1] - time[0])
    taps, beta = scipy.signal.kaiserord(MODE_FILTER_DB, 0.4 * (f2 - f1) / nyquist)
    taps |= 1                                     # odd: a whole-sample delay
    if taps >= len(signal) or f1 + 0.5 * (f2 - f1) >= nyquist:
        return np.zeros((0, 2))
    fir = scipy.signal.firwin(taps, f1 + 0.5 * (f2 - f1), window=("kaiser", beta),
                              fs=2 * nyquist)
    x = scipy.signal.fftconvolve(signal, fir, mode="valid")
    k = np.nonzero((x[1:-1] > x[:-2]) & (x[1:-1] >= x[2:]) & (x[1:-1] > 0))[0] + 1
    if len(k) < 2:
        return np.zeros((0, 2))
    y0, y1, y2 = x[k - 1], x[k], x[k + 1]
    bend = np.minimum(y0 - 2 * y1 + y2, -1e-300)
    peaks = y1 - 0.125 * (y0 - y2) ** 2 / bend
    peaks = peaks[peaks > floor * peaks.max()]
    if len(peaks) < 2:
        return np.zeros((0, 2))
    delta = np.log(peaks[:-1] / peaks[1:])
    zeta = delta / np.sqrt(4 * math.pi ** 2 + delta ** 2)
    return np.column_stack([np.sqrt(peaks[:-1] * peaks[1:]), zeta])


def decay_point(case: Case) -> int:
    """The 0-based measurement point whose decay gives f1 and zeta: the excitation
    point if it is one (P6 for the beam's default), else the last point."""
    if case.excite_name in case.point_names:
        return case.point_names.index(case.excite_name)
    return len(case.point_names) - 1


def compute_free(case: Case, duration: float, fmu_path=None) -> tuple:
    """Free vibration, empty and loaded: (empty, loaded, summary); writes nothing."""
    empty = free_vibration(case, "empty", duration)
    loaded = free_vibration(case, "loaded", duration, fmu_path=fmu_path)
    f_empty = float(assemble(case, "empty").natural_frequencies(1)[0][0])
    f_loaded = loaded_first_frequency(case, loaded.particle_masses)
    k = decay_point(case)
    f1e, ze = decay_fit(empty.time, empty.acceleration[:, k], f_empty)
    f1l, zl = decay_fit(loaded.time, loaded.acceleration[:, k], f_loaded)
    f2_empty = float(assemble(case, "empty").natural_frequencies(2)[0][1])
    f2_loaded = float(assemble(case, "loaded", loaded.particle_masses)
                      .natural_frequencies(2)[0][1])
    curves = {"empty": damping_vs_amplitude(empty.time, empty.acceleration[:, k], f_empty,
                                            f2_empty),
              "loaded": damping_vs_amplitude(loaded.time, loaded.acceleration[:, k], f_loaded,
                                             f2_loaded)}
    summary = {
        "f1_empty": f1e, "f1_loaded": f1l, "zeta_empty": ze, "zeta_loaded": zl,
        "zeta_vs_amplitude": {name: c.tolist() for name, c in curves.items()},
        "decay_point": case.point_names[k],
        "f1_modes_empty": f_empty, "f1_modes_loaded": f_loaded,
        "particle_mass": float(np.sum(loaded.particle_masses)),
        "energy": {"initial": loaded.initial_energy, "final": loaded.final_energy,
                   "structural_dissipation": loaded.structural_dissipation,
                   "damper_dissipation": float(np.sum(loaded.damper_energy))},
        "case": case.describe(),
    }
    return empty, loaded, summary


def write_free(out: Path, case: Case, empty: FreeVibration, loaded: FreeVibration,
               summary: dict) -> list:
    """The files of ``free``: free.csv, free_empty.csv, free.png, decay.png,
    summary.json."""
    from .plots import decay_figure, free_vibration_figure

    out = Path(out)
    header = ["time", *loaded.point_names]
    paths = [write_csv(out / "free_empty.csv", header,
                       np.column_stack([empty.time, empty.acceleration])),
             write_csv(out / "free.csv", header,
                       np.column_stack([loaded.time, loaded.acceleration]))]
    paths.append(free_vibration_figure(
        out / "free.png", empty, loaded,
        f"Free vibration from {1000 * TIP_DEFLECTION:g} mm tip deflection ({case.describe()})"))
    paths.append(decay_figure(out / "decay.png", summary))
    paths.append(write_json(out / "summary.json", summary))
    return paths
