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

import numpy as np
import scipy.linalg

from damper_fmu.component import particle_mass

from beam_host.case import Case
from beam_host.solvers.cosim import Master
from beam_host.errors import InputError
from beam_host.runtime import own
from beam_host.structures.structure import assemble

__all__ = ["TIP_DEFLECTION", "FreeVibration", "free_vibration", "decay_fit",
           "damping_vs_amplitude", "min_duration", "check_duration", "MIN_DECAY_CYCLES",
           "first_two_frequencies",
           "loaded_first_frequency", "compute_free", "FreeResult"]

#: Free vibration starts from the static deflection giving this at the excitation point [m].
TIP_DEFLECTION = 0.005


@dataclass
class FreeVibration:
    """Release from a static tip deflection; time first.

    ``time`` (n+1,), ``acceleration`` and ``displacement`` (n+1, points) at
    the measurement points [m/s2, m]; energies (``initial_energy``,
    ``final_energy``, ``structural_dissipation`` [J]); ``particle_masses``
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


@dataclass(frozen=True)
class FreeResult:
    """Free vibration, empty and loaded, and what the decays give (:func:`compute_free`).

    Attributes
    ----------
    empty, loaded : FreeVibration
        The two records.
    f1_empty, f1_loaded : float
        The first mode's frequency from one exponential fitted to the decay [Hz].
    zeta_empty, zeta_loaded : float
        Its damping ratio, the same fit's [-] (with powder an average).
    zeta_vs_amplitude : dict
        "empty", "loaded" -> array (cycles, 2) of [A [m/s²], ζ [-]] per cycle,
        largest A first (:func:`damping_vs_amplitude`).
    decay_point : str
        The point whose acceleration is read.
    f1_modes_empty, f1_modes_loaded : float
        The first natural frequencies of the structure [Hz] (the powder riding).
    particle_mass : float
        The powder of every hole [kg].
    case : str
        The case's one-line description.
    """

    empty: FreeVibration
    loaded: FreeVibration
    f1_empty: float
    f1_loaded: float
    zeta_empty: float
    zeta_loaded: float
    zeta_vs_amplitude: dict
    decay_point: str
    f1_modes_empty: float
    f1_modes_loaded: float
    particle_mass: float
    case: str

    @property
    def energy(self) -> dict:
        """The loaded record's energies [J]: initial, final, structural and damper
        dissipation."""
        lv = self.loaded
        return {"initial": lv.initial_energy, "final": lv.final_energy,
                "structural_dissipation": lv.structural_dissipation,
                "damper_dissipation": float(np.sum(lv.damper_energy))}

    def summary(self) -> dict:
        """summary.json of ``free`` (interfaces contract)."""
        return {"f1_empty": self.f1_empty, "f1_loaded": self.f1_loaded,
                "zeta_empty": self.zeta_empty, "zeta_loaded": self.zeta_loaded,
                "zeta_vs_amplitude": {k: np.asarray(c).tolist()
                                      for k, c in self.zeta_vs_amplitude.items()},
                "decay_point": self.decay_point, "f1_modes_empty": self.f1_modes_empty,
                "f1_modes_loaded": self.f1_modes_loaded,
                "particle_mass": self.particle_mass, "energy": self.energy,
                "case": self.case}


def loaded_first_frequency(case: Case, masses) -> float:
    """The first natural frequency [Hz] of the beam carrying ``masses`` at its holes
    (the powder's: a bed at rest moves with the beam)."""
    return float(assemble(case, "loaded", masses).natural_frequencies(1)[0][0])


def free_vibration(case: Case, configuration: str, duration: float = 2.0,
                   step: float | None = None, coupling: str | None = None,
                   damper_frequency: float | None = None, runtime=None) -> FreeVibration:
    """Free vibration of the "empty" or "loaded" beam for ``duration`` [s].

    The dampers' ``frequency`` input is the loaded beam's first natural
    frequency unless given.

    Parameters
    ----------
    case : Case
        The structure, holes, powder and numerics.
    configuration : str
        "empty" or "loaded".
    duration : float
        Simulated time [s].
    step : float, optional
        Time step [s] (default: the case's).
    coupling : str, optional
        Override the case's.
    damper_frequency : float, optional
        The dampers' frequency input [Hz] (default: the loaded first mode's).
    runtime : Runtime, optional
        The dampers opened once (:class:`beam_host.runtime.Runtime`; default: one
        for this call). The backend is the case's.
    """
    h = step or case.step
    n = int(round(duration / h))
    bank = None
    loaded = configuration == "loaded"
    with own(runtime) as r:
        if loaded:
            bank = r.bank(case, 10.0, owner="free vibration")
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


def decay_fit(time, signal, f1: float, f2: float | None = None) -> tuple:
    """(f1 [Hz], zeta) of the first mode from a decaying signal: one exponential.

    Parameters
    ----------
    time : array (n,)
        Sample times [s], evenly spaced.
    signal : array (n,)
        The decaying record (any unit, e.g. acceleration [m/s2]).
    f1 : float
        The first mode's natural frequency [Hz] (a guess within ~20 %).
    f2 : float, optional
        The **next mode's** natural frequency [Hz] (not a band edge; default
        3 f1): the first mode is isolated below it.

    The first mode is isolated as in :func:`damping_vs_amplitude` (a
    linear-phase FIR filter, which leaves no transient and no bias in a
    decay); ln of its positive peaks is fitted by a straight line against the
    peaks' times, slope -sigma, and the damped frequency is the mean peak
    spacing; zeta = sigma / omega_n. For a viscously damped mode this is exact
    up to the filter's stop-band leakage; where the damping depends on the
    amplitude it is an average over the record.

    Raises
    ------
    ValueError
        If the filtered record holds fewer than :data:`MIN_DECAY_CYCLES` cycles
        (see :func:`min_duration`).
    """
    t, peaks = _mode_peaks(np.asarray(time, dtype=float), np.asarray(signal, dtype=float),
                           f1, 3.0 * f1 if f2 is None else f2)
    if len(peaks) < MIN_DECAY_CYCLES + 1:
        raise ValueError(f"{max(len(peaks) - 1, 0)} cycles near {f1:.4g} Hz in the record "
                         f"after the mode filter; at least {MIN_DECAY_CYCLES} are needed")
    slope, _ = np.polyfit(t, np.log(peaks), 1)
    sigma = -slope
    w_d = 2 * math.pi * (len(t) - 1) / (t[-1] - t[0])
    w_n = math.hypot(w_d, sigma)
    return w_n / (2 * math.pi), sigma / w_n


#: Stop-band attenuation of the first-mode filter of :func:`damping_vs_amplitude` [dB].
MODE_FILTER_DB = 100.0
#: The fewest whole cycles of the first mode a decay fit accepts.
MIN_DECAY_CYCLES = 8


def _mode_filter(dt: float, f1: float, f2: float):
    """The FIR low-pass that keeps mode 1 (f1) and stops the next one (f2), or None
    if ``dt`` cannot resolve it."""
    import scipy.signal      # here: a command line that does not run it stays light

    nyquist = 0.5 / dt
    if not (0 < f1 < f2) or f1 + 0.5 * (f2 - f1) >= nyquist:
        return None
    taps, beta = scipy.signal.kaiserord(MODE_FILTER_DB, 0.4 * (f2 - f1) / nyquist)
    taps |= 1                                     # odd: a whole-sample delay
    return scipy.signal.firwin(taps, f1 + 0.5 * (f2 - f1), window=("kaiser", beta),
                               fs=2 * nyquist)


def _mode_peaks(time, signal, f1: float, f2: float, floor: float = 1e-6) -> tuple:
    """(times [s], values) of the positive peaks of the first mode, isolated by
    :func:`_mode_filter` where it lies fully inside the record, each refined by
    a parabola through the three samples around it; peaks below ``floor``
    times the largest are dropped."""
    dt = time[1] - time[0]
    fir = _mode_filter(dt, f1, f2)
    if fir is None or len(fir) >= len(signal):
        return np.zeros(0), np.zeros(0)
    import scipy.signal

    x = scipy.signal.fftconvolve(signal, fir, mode="valid")
    k = np.nonzero((x[1:-1] > x[:-2]) & (x[1:-1] >= x[2:]) & (x[1:-1] > 0))[0] + 1
    if len(k) == 0:
        return np.zeros(0), np.zeros(0)
    y0, y1, y2 = x[k - 1], x[k], x[k + 1]
    bend = np.minimum(y0 - 2 * y1 + y2, -1e-300)
    peaks = y1 - 0.125 * (y0 - y2) ** 2 / bend
    offset = 0.5 * (y0 - y2) / bend                 # the parabola's vertex [samples]
    times = time[0] + (k + offset + (len(fir) - 1) / 2) * dt
    keep = peaks > floor * peaks.max()
    return times[keep], peaks[keep]


def damping_vs_amplitude(time, signal, f1: float, f2: float | None = None,
                         floor: float = 1e-6) -> np.ndarray:
    """Damping ratio against amplitude, cycle by cycle: (cycles, 2) of [A, zeta],
    largest A first.

    Parameters
    ----------
    time : array (n,)
        Sample times [s], evenly spaced.
    signal : array (n,)
        The decaying record; A comes out in its unit (e.g. [m/s2]).
    f1 : float
        The first mode's natural frequency [Hz].
    f2 : float, optional
        The **next mode's** natural frequency [Hz], not a band edge (default
        3 f1); must exceed f1.
    floor : float
        Peaks below this fraction of the largest are dropped [-].

    The first mode is isolated by a linear-phase FIR low-pass (Kaiser window,
    :data:`MODE_FILTER_DB` of stop-band attenuation from f1 + 0.7 (f2 - f1), pass
    band to f1 + 0.3 (f2 - f1)) kept where it is fully inside the record: a
    linear time-invariant filter maps a damped oscillation exp((-sigma + i
    omega) t) onto itself times a constant, so unlike a recursive filter it
    leaves no transient and no bias in the decay. Its positive peaks (one a
    cycle, each refined by a parabola through the three samples around it) give
    each cycle's logarithmic decrement delta = ln(A_k / A_k+1) and zeta =
    delta / sqrt(4 pi^2 + delta^2), exact for a viscously damped oscillator. A
    is the cycle's mean amplitude sqrt(A_k A_k+1). A record shorter than the
    filter (see :func:`min_duration`) gives no rows.

    Raises
    ------
    ValueError
        If ``f2`` is not above ``f1`` (f2 is the next mode, not a band edge).
    """
    time = np.asarray(time, dtype=float)
    signal = np.asarray(signal, dtype=float)
    f2 = 3.0 * f1 if f2 is None else f2
    if not f2 > f1 > 0:
        raise ValueError(f"f2 = {f2!r}: the next mode's natural frequency [Hz], above "
                         f"f1 = {f1!r} > 0")
    _, peaks = _mode_peaks(time, signal, f1, f2, floor)
    if len(peaks) < 2:
        return np.zeros((0, 2))
    delta = np.log(peaks[:-1] / peaks[1:])
    zeta = delta / np.sqrt(4 * math.pi ** 2 + delta ** 2)
    return np.column_stack([np.sqrt(peaks[:-1] * peaks[1:]), zeta])


def first_two_frequencies(case: Case, masses=None) -> dict:
    """configuration -> (f1, f2) [Hz]: the first two natural frequencies of the
    "empty" and the "loaded" structure (the powder riding, as a resting bed
    does); the particle masses [kg] by the damper model unless given."""
    if masses is None:
        masses = np.array([particle_mass(p) for p in case.dampers])
    out = {}
    for config, m in (("empty", None), ("loaded", masses)):
        fn = (assemble(case, config, m) if m is not None else assemble(case, config)) \
            .natural_frequencies(2)[0]
        out[config] = (float(fn[0]), float(fn[1]))
    return out


def min_duration(case: Case, step: float | None = None) -> float:
    """The shortest free-vibration record [s] whose decay fit is sound: the first
    mode's filter (:func:`damping_vs_amplitude`) plus :data:`MIN_DECAY_CYCLES`
    cycles of the first mode, for the empty and the loaded structure.

    Parameters
    ----------
    case : Case
        The structure and powder.
    step : float, optional
        The time step [s] (default: the case's).
    """
    h = step or case.step
    need = 0.0
    for f1, f2 in first_two_frequencies(case).values():
        fir = _mode_filter(h, f1, f2)
        if fir is None:
            raise InputError("step", h, f"< {0.5 / (f1 + 0.5 * (f2 - f1)):.3g} s to resolve "
                             f"the first mode ({f1:.4g} Hz) in a free vibration")
        need = max(need, (len(fir) + 2) * h + (MIN_DECAY_CYCLES + 1) / f1)
    return need


def decay_point(case: Case) -> int:
    """The 0-based measurement point whose decay gives f1 and zeta: the excitation
    point if it is one (P6 for the beam's default), else the last point."""
    if case.excite_name in case.point_names:
        return case.point_names.index(case.excite_name)
    return len(case.point_names) - 1


def check_duration(case: Case, duration: float) -> None:
    """Raise :class:`InputError` naming ``duration`` if it is shorter than
    :func:`min_duration` (a decay fit on a shorter record is unsound: 0.3 s of
    the beam gives zeta0 50 times too large).

    Parameters
    ----------
    case : Case
        The structure and powder (their first two modes).
    duration : float
        The record's length [s].
    """
    if not (math.isfinite(duration) and duration > 0):
        raise InputError("duration", duration, "> 0 [s]")
    need = min_duration(case)
    if duration < need:
        raise InputError("duration", duration, f">= {math.ceil(need * 100) / 100:g} s: the "
                         f"first mode's filter and {MIN_DECAY_CYCLES} of its cycles")


def compute_free(case: Case, duration: float, runtime=None) -> FreeResult:
    """Free vibration, empty and loaded, and its decays (:class:`FreeResult`);
    writes nothing.

    Parameters
    ----------
    case : Case
        The structure, its holes and powder.
    duration : float
        Simulated time [s], at least :func:`min_duration` (checked first).
    runtime : Runtime, optional
        The dampers opened once (default: one for this call).
    """
    check_duration(case, duration)
    empty = free_vibration(case, "empty", duration)
    loaded = free_vibration(case, "loaded", duration, runtime=runtime)
    freqs = first_two_frequencies(case, loaded.particle_masses)
    (f_empty, f2_empty), (f_loaded, f2_loaded) = freqs["empty"], freqs["loaded"]
    k = decay_point(case)
    f1e, ze = decay_fit(empty.time, empty.acceleration[:, k], f_empty, f2_empty)
    f1l, zl = decay_fit(loaded.time, loaded.acceleration[:, k], f_loaded, f2_loaded)
    curves = {"empty": damping_vs_amplitude(empty.time, empty.acceleration[:, k], f_empty,
                                            f2_empty),
              "loaded": damping_vs_amplitude(loaded.time, loaded.acceleration[:, k], f_loaded,
                                             f2_loaded)}
    return FreeResult(empty, loaded, f1e, f1l, ze, zl, curves, case.point_names[k],
                      f_empty, f_loaded, float(np.sum(loaded.particle_masses)),
                      case.describe())
