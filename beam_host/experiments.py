"""The paper's experiments on the host: free vibration and stepped-sine FRFs.

Results are plain arrays with time (or frequency) first.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.signal

from .beam import build_beam, natural_frequencies
from .case import Case
from .cosim import Master, assemble
from .dampers import open_bank
from .newmark import period_steps

__all__ = ["FreeVibration", "free_vibration", "decay_fit", "SteppedSine", "stepped_sine",
           "Seeds", "steady_state_seeds", "DWELLS", "min_steps",
           "direct_frf", "resonance_peaks", "particle_masses", "TIP_DEFLECTION"]

#: Free vibration starts from the static deflection giving this at the tip [m].
TIP_DEFLECTION = 0.005


def particle_masses(case: Case, backend: str, fmu_path=None) -> np.ndarray:
    """m_p of every hole as the damper reports it (``particle_mass``)."""
    params = [case.damper_parameters(i) for i in range(len(case.holes))]
    with open_bank(backend, params, 10.0, fmu_path) as bank:
        return bank.particle_masses.copy()


def loaded_first_frequency(case: Case, masses) -> float:
    freqs, _ = natural_frequencies(build_beam(case, "loaded", masses), 1)
    return float(freqs[0])


@dataclass
class FreeVibration:
    """Release from a static tip deflection.

    ``time`` (n+1,), ``acceleration`` (n+1, 6) at P1..P6 [m/s2]; energies [J].
    """

    time: np.ndarray
    acceleration: np.ndarray
    displacement: np.ndarray
    initial_energy: float
    final_energy: float
    structural_dissipation: float
    damper_energy: np.ndarray
    particle_masses: np.ndarray


def free_vibration(case: Case, loaded: bool, duration: float = 2.0, step: float | None = None,
                   backend: str | None = None, coupling: str | None = None, fmu_path=None,
                   damper_frequency: float | None = None) -> FreeVibration:
    """Free vibration of the empty or loaded beam.

    The beam is released at rest from the static deflection under a tip
    load that gives :data:`TIP_DEFLECTION` at the tip. The dampers'
    ``frequency`` input is the loaded beam's first natural frequency unless
    given.
    """
    h = step or case.step
    n = int(round(duration / h))
    backend = backend or case.backend
    coupling = coupling or case.coupling
    bank = None
    try:
        if loaded:
            params = [case.damper_parameters(i) for i in range(len(case.holes))]
            bank = open_bank(backend, params, 10.0, fmu_path)
            masses = bank.particle_masses.copy()
            if damper_frequency is None:
                damper_frequency = loaded_first_frequency(case, masses)
            structure = assemble(case, "loaded", masses)
        else:
            masses = np.zeros(len(case.holes))
            structure = assemble(case, "empty")
        tip = structure.force_vector(6)
        u0 = scipy.linalg.solve(structure.beam.K, tip, assume_a="sym")
        u0 *= TIP_DEFLECTION / float(structure.points[:, 5] @ u0)
        master = Master(structure, bank, coupling)
        master.set_state(u0)
        e0 = structure.energy(master.u, master.v)
        seg = master.advance(n, h, frequency=damper_frequency or 10.0)
        energies = bank.energies() if bank is not None else np.zeros(0)
        return FreeVibration(seg.time, seg.acceleration, seg.displacement, e0,
                             structure.energy(master.u, master.v),
                             master.structural_dissipation, energies, masses)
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
    time = np.asarray(time)
    signal = np.asarray(signal)
    start = int(0.1 * len(time))
    time, signal = time[start:], signal[start:]
    dt = time[1] - time[0]
    sos = scipy.signal.butter(4, [0.6 * f_guess, 1.5 * f_guess], btype="bandpass",
                              fs=1.0 / dt, output="sos")
    x = scipy.signal.sosfiltfilt(sos, signal)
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


# ---------------------------------------------------------------------------
# Stepped sine
# ---------------------------------------------------------------------------

@dataclass
class SteppedSine:
    """Inertance FRF at P1..P6: ``frequency`` (k,), ``H`` (k, 6) complex [(m/s2)/N].

    ``hole_velocity`` (k, holes): complex velocity amplitude of each hole [m/s];
    ``particle_masses`` (holes,): m_p as the dampers report it (zeros when empty);
    ``periods`` (k,): periods co-simulated at each frequency (priming and
    measurement included); ``unsettled``: frequencies that did not settle within
    the dwell limit; ``seed_rejected``: frequencies whose predicted steady state
    the co-simulation did not reproduce (``dwell="seeded"``; they dwelt on).
    """

    frequency: np.ndarray
    H: np.ndarray
    hole_velocity: np.ndarray
    periods: np.ndarray
    particle_masses: np.ndarray
    unsettled: list = field(default_factory=list)
    seed_rejected: list = field(default_factory=list)


@dataclass
class Seeds:
    """Predicted periodic steady states of a stepped sine, one per frequency.

    The motion at frequency k is u_n = Re(X[k] z^n) (phase origin at the
    drive's start, sine drive), v_n = Re(s_v[k] X[k] z^n),
    a_n = Re(s_a[k] X[k] z^n); ``damping`` (k, holes) the dampers' c_eq there
    [N.s/m]; ``unconverged`` the frequencies where the fixed point did not
    converge (their seeds are still tried).
    """

    frequency: np.ndarray
    X: np.ndarray
    s_v: np.ndarray
    s_a: np.ndarray
    damping: np.ndarray
    unconverged: list = field(default_factory=list)

    def take(self, index) -> "Seeds":
        """The seeds of the frequencies ``index`` (a slice or indices)."""
        f = self.frequency[index]
        kept = set(np.atleast_1d(f).tolist())
        return Seeds(f, self.X[index], self.s_v[index], self.s_a[index], self.damping[index],
                     [u for u in self.unconverged if u in kept])


DWELLS = ("seeded", "continue")


def min_steps(loaded: bool, given: int | None = None) -> int:
    """Fewest steps per period of a stepped sine: ``given``, else 512 on the
    lightly damped empty beam and 128 on the loaded one."""
    if given is not None:
        return int(given)
    return 128 if loaded else 512


def steady_state_seeds(case: Case, loaded: bool, frequencies, backend: str | None = None,
                       fmu_path=None, excite: int | None = None,
                       min_steps_per_period: int | None = None) -> Seeds:
    """The stepped sine's periodic steady states, by harmonic balance on its time stepping.

    The beam is solved with the symbols of the generalized-alpha scheme at
    each frequency's step (:class:`beam_host.harmonic.Discretized`), so the
    prediction is the state that the co-simulation, dwelling forever, would
    reach: in envelope mode the damper's V over one whole period of the
    periodic motion is exactly |s_v p_j . X|, hence its c is constant. With
    powder, c_j = c_eq(V_j, f) is iterated to a fixed point from a damper
    bank in instantaneous mode, following the damped branch from one
    frequency to the next as the sweep goes up.
    """
    from .harmonic import DampingCurve, Discretized, harmonic_balance

    backend = backend or case.backend
    excite = excite or case.excite_point
    freqs = np.asarray(frequencies, dtype=float)
    disc = Discretized(case.step, min_steps(loaded, min_steps_per_period), case.rho_inf)
    if loaded:
        params = [case.damper_parameters(i) for i in range(len(case.holes))]
        with DampingCurve(backend, params, fmu_path) as curve:
            structure = assemble(case, "loaded", curve.particle_masses)
            res = harmonic_balance(structure, freqs, excite, case.force_amplitude, curve,
                                   discretization=disc, keep_state=True)
    else:
        res = harmonic_balance(assemble(case, "empty"), freqs, excite, case.force_amplitude,
                               discretization=disc, keep_state=True)
    sym = np.array([disc(f) for f in freqs]).reshape(len(freqs), 3)
    # harmonic_balance drives with F0 cos; the stepped sine with F0 sin = Re(-i F0 z^n)
    return Seeds(freqs, -1j * res.X, sym[:, 1], sym[:, 2], res.damping, res.unconverged)


def _period_amplitudes(seg, f: float, origin: float, values=None) -> np.ndarray:
    """Single-frequency DFT of one period of samples (the first sample excluded)."""
    t = seg.time[1:]
    a = (seg.acceleration if values is None else values)[1:]
    phasor = np.exp(-2j * math.pi * f * (t - origin))
    return 2.0 / len(t) * (phasor @ a)


def _prime(bank, hole_amplitudes, f: float, n: int, h: float) -> None:
    """Step the dampers over one period of the predicted hole velocities,
    from t = 0: their envelope then holds exactly that period."""
    w = 2.0 * math.pi * f
    phase = np.exp(1j * w * h * np.arange(n))
    velocities = (phase[:, None] * hole_amplitudes[None, :]).real
    for k in range(n):
        bank.step(k * h, h, velocities[k], f)


def stepped_sine(case: Case, loaded: bool, frequencies, backend: str | None = None,
                 coupling: str | None = None, fmu_path=None, excite: int | None = None,
                 tol: float = 1e-3, min_periods: int = 3, max_periods: int = 2000,
                 measure_periods: int = 2, min_steps_per_period: int | None = None,
                 progress=None, dwell: str = "continue",
                 seeds: Seeds | None = None) -> SteppedSine:
    """Stepped-sine forced response at P1..P6.

    At each frequency the drive F0 sin(2 pi f (t - t_f)) acts at P<excite>,
    t_f the time the frequency starts (the force stays continuous); the step
    is h = T/N with N = max(ceil(T / case.step), min_steps_per_period), so
    that periods are whole numbers of steps; the default minimum is 512 for
    the lightly damped empty beam (Newmark's phase error near its
    antiresonances) and 128 for the loaded one. The amplitudes are measured
    by a single-frequency DFT over ``measure_periods`` whole periods once the
    response has settled; how it gets there is ``dwell``:

    ``"continue"`` (the rig's protocol): each frequency continues from the
    state the previous one left. The loaded beam dwells, period by period,
    until the complex amplitude at every point changes by less than ``tol``
    (relative to the largest) between consecutive periods; frequencies that
    do not settle within ``max_periods`` are listed in ``unsettled``. The
    empty beam is linear: its dwell is replaced by the periodic steady state
    it converges to (:meth:`Master.periodic_state`).

    ``"seeded"``: each frequency is a run of its own from t = 0, started on
    its predicted steady state (``seeds``, computed by
    :func:`steady_state_seeds` when not given). With powder the dampers are
    reset and stepped over one period of the predicted hole velocities, so
    that their envelope holds that period; the beam is then set on the
    predicted state and co-simulated one period. If that period's
    amplitudes equal the prediction within ``tol`` the state is periodic
    and is measured; otherwise the frequency is listed in ``seed_rejected``
    and dwells on as above. No frequency depends on another, so a sweep can
    be split into pieces that give the same digits.
    """
    if dwell not in DWELLS:
        raise ValueError(f"dwell {dwell!r}: one of {', '.join(DWELLS)}")
    backend = backend or case.backend
    coupling = coupling or case.coupling
    excite = excite or case.excite_point
    freqs = np.asarray(frequencies, dtype=float)
    fewest = min_steps(loaded, min_steps_per_period)
    if dwell == "seeded" and seeds is None:
        seeds = steady_state_seeds(case, loaded, freqs, backend, fmu_path, excite, fewest)
    if seeds is not None and not np.array_equal(seeds.frequency, freqs):
        raise ValueError("the seeds are for other frequencies than the sweep's")
    H = np.zeros((len(freqs), 6), dtype=complex)
    V = np.zeros((len(freqs), len(case.holes)), dtype=complex)
    periods = np.zeros(len(freqs), dtype=int)
    unsettled, rejected = [], []
    bank = None
    masses = np.zeros(len(case.holes))
    try:
        if loaded:
            params = [case.damper_parameters(i) for i in range(len(case.holes))]
            bank = open_bank(backend, params, float(freqs[0]), fmu_path)
            masses = bank.particle_masses.copy()
            structure = assemble(case, "loaded", masses)
        else:
            structure = assemble(case, "empty")
        master = Master(structure, bank, coupling)
        master.track_energy = False          # no energy balance is reported here
        load = structure.force_vector(excite)
        F0 = case.force_amplitude
        for i, f in enumerate(freqs):
            N, h = period_steps(f, case.step, fewest)
            count = 0
            predicted = None
            if dwell == "seeded":
                origin = 0.0
                X, s_v, s_a = seeds.X[i], seeds.s_v[i], seeds.s_a[i]
                if bank is None:
                    master.set_harmonic(X, s_v, s_a, 0.0)
                else:
                    bank.reset(float(f), 0.0)
                    _prime(bank, s_v * (structure.holes.T @ X), f, N, h)
                    count = 1
                    master.set_harmonic(X, s_v, s_a, N * h)
                    predicted = s_a * (structure.points.T @ X)
            else:
                origin = master.t
                if bank is None:
                    master.periodic_state(N, h, load, F0, f)
            if bank is not None:
                # seeded: the first period is compared with the prediction;
                # after that (and always for "continue") period with period
                previous, settled = predicted, False
                while count < max_periods:
                    seg = master.advance(N, h, load, F0, f, phase_origin=origin)
                    count += 1
                    amp = _period_amplitudes(seg, f, origin)
                    seed_check = predicted is not None and previous is predicted
                    if previous is not None and (count >= min_periods or seed_check):
                        change = np.max(np.abs(amp - previous)) \
                            / max(np.max(np.abs(amp)), 1e-300)
                        if change < tol:
                            settled = True
                            break
                        if seed_check:
                            rejected.append(float(f))
                    previous = amp
                if not settled:
                    unsettled.append(float(f))
            total = np.zeros(6, dtype=complex)
            for _ in range(measure_periods):
                seg = master.advance(N, h, load, F0, f, phase_origin=origin)
                total += _period_amplitudes(seg, f, origin)
                V[i] += _period_amplitudes(seg, f, origin, seg.hole_velocity) / measure_periods
            H[i] = total / measure_periods / F0
            periods[i] = count + measure_periods
            if progress is not None:
                progress.update(1)
    finally:
        if bank is not None:
            bank.close()
    return SteppedSine(freqs, H, V, periods, masses, unsettled, rejected)


def direct_frf(structure, frequencies, excite: int, extra_damping=None) -> np.ndarray:
    """Inertance -w^2 p_i^T (K - w^2 M + i w C)^-1 p_excite [(m/s2)/N], (k, 6)."""
    K, M, C = structure.beam.K, structure.beam.M, structure.C0
    if extra_damping is not None:
        C = C + extra_damping
    p = structure.force_vector(excite)
    out = np.empty((len(frequencies), structure.points.shape[1]), dtype=complex)
    for i, f in enumerate(frequencies):
        w = 2 * math.pi * f
        x = scipy.linalg.solve(K - w * w * M + 1j * w * C, p)
        out[i] = -w * w * (structure.points.T @ x)
    return out


def resonance_peaks(frequency, mag_empty, mag_loaded, f_empty, f_loaded,
                    total_mass: float) -> list:
    """Eqs 23, 24 for every resonance inside the sweep and every point.

    The peak of mode k is the largest magnitude within the band around its
    natural frequency (half-way to the neighbours'), for the empty beam
    (f_empty) and the loaded one (f_loaded) separately.
    """
    frequency = np.asarray(frequency)
    rows = []

    def band(fn, k):
        lo = 0.5 * (fn[k - 1] + fn[k]) if k > 0 else 0.0
        hi = 0.5 * (fn[k] + fn[k + 1]) if k + 1 < len(fn) else np.inf
        return (frequency >= lo) & (frequency < hi)

    for k in range(len(f_empty)):
        if not (frequency[0] <= f_empty[k] <= frequency[-1]):
            continue
        be, bl = band(f_empty, k), band(f_loaded, k)
        if not be.any() or not bl.any():
            continue
        for point in range(mag_empty.shape[1]):
            ie = np.flatnonzero(be)[np.argmax(mag_empty[be, point])]
            il = np.flatnonzero(bl)[np.argmax(mag_loaded[bl, point])]
            a_f, a_p = float(mag_empty[ie, point]), float(mag_loaded[il, point])
            rows.append(dict(mode=k + 1, point=point + 1,
                             frequency_empty=float(frequency[ie]),
                             frequency_loaded=float(frequency[il]), a_f=a_f, a_p=a_p,
                             delta_a=a_f - a_p,
                             delta_a_per_mass=(a_f - a_p) / total_mass if total_mass > 0
                             else None))
    return rows
