"""Stepped sine in the time domain, as on the paper's rig, and its seeds.

At each frequency f the drive F0 sin(2 pi f (t - t_f)) acts at the
excitation point, t_f the time the frequency starts (the force stays
continuous); the step is h = T/N with N = max(ceil(T / step), fewest), so
that periods are whole numbers of steps. Once the response has settled, the
complex amplitudes at the measurement points are measured by a
single-frequency DFT over whole periods: the inertance H = A / F0.

Closed form behind the seeds: driven by F0 sin(w t_n), generalized-alpha
has the harmonic solution u_n = Re(X z^n), z = exp(i w h), with
(K + k_m M + s_v C) X = -i F0 p (:func:`beam_host.solvers.integrator.steady_state_symbols`).
With dampers in envelope mode the damper's V over a whole period of that
motion is exactly |s_v p_j . X|, so c_j is constant and the same holds with
C + sum c_j p_j p_j^T: harmonic balance on the time stepping predicts the
stepped sine's steady state.

The two dwells of :func:`stepped_sine`. The fewest steps per period are 512
for the lightly damped empty beam (Newmark's phase error near its
antiresonances) and 128 for the loaded one.

- ``"continue"`` (the rig's protocol): each frequency continues from the state
  the previous one left. The loaded beam dwells, period by period, until the
  complex amplitude at every point changes by less than ``tol`` (relative to
  the largest) between consecutive periods, at most ``max_periods``. The
  empty beam is linear: its dwell is replaced by the periodic steady state it
  converges to (:func:`periodic_state`).
- ``"seeded"``: each frequency is a run of its own from t = 0, started on its
  predicted steady state (``seeds``, by :func:`steady_state_seeds` when not
  given). With powder the dampers are reset and stepped over one period of the
  predicted hole velocities (a bouncing bed over :data:`BED_PRIME_PERIODS`),
  so that their envelope holds that period; the beam is then set on the
  predicted state and co-simulated one period. If that period's amplitudes
  equal the prediction within ``tol`` the state is periodic and that period is
  the measurement (with bouncing beds, whose motion can be irregular,
  :data:`BED_MEASURE` more periods are measured); otherwise the frequency is listed in ``seed_rejected`` and dwells on as
  above. A seed is accepted only if its orbit is stable: after the measurement
  a small perturbation must decay (:func:`_perturbation_decays`); if it grows
  the frequency is listed in ``seed_rejected`` and ``seed_unstable``, dwells on
  and is measured again. No frequency depends on another, so a sweep can be
  split into pieces that give the same digits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from beam_host.case import Case
from beam_host.errors import InputError
from beam_host.runtime import own
from beam_host.solvers.cosim import Master
from beam_host.solvers.harmonic import Discretized, harmonic_balance
from beam_host.solvers.integrator import period_steps, steady_state_symbols
from beam_host.structures.structure import assemble

__all__ = ["SteppedSine", "Seeds", "Protocol", "steady_state_seeds", "stepped_sine",
           "periodic_state", "DWELLS", "min_steps"]

DWELLS = ("seeded", "continue")


@dataclass(frozen=True)
class Protocol:
    """How a stepped sine dwells and measures at each frequency, checked once.

    Parameters
    ----------
    dwell : str
        "continue" (the rig's protocol) or "seeded" (module docstring).
    tol : float
        Settling tolerance between periods, relative to the largest amplitude
        [-], 0 < tol < 1 (with bouncing beds at least :data:`BED_TOL`).
    min_periods, max_periods : int
        Periods dwelt at least and at most [-], 1 <= min_periods <= max_periods.
    measure_periods : int
        Whole periods the amplitudes are averaged over after a dwell [-], >= 1
        (with beds at least :data:`BED_MEASURE`); an accepted seed is measured
        on its checked period, periodic within ``tol``.
    min_steps_per_period : int, optional
        The fewest time steps per period [-], >= 8 (default 512 empty, 128 loaded).

    Raises
    ------
    InputError
        Naming the field, its value and what is allowed.
    """

    dwell: str = "continue"
    tol: float = 1e-3
    min_periods: int = 3
    max_periods: int = 2000
    measure_periods: int = 2
    min_steps_per_period: int | None = None

    def __post_init__(self):
        if self.dwell not in DWELLS:
            raise InputError("dwell", self.dwell, f"one of {', '.join(DWELLS)}")
        if isinstance(self.tol, bool) or not isinstance(self.tol, (int, float)) \
                or not 0 < self.tol < 1:
            raise InputError("tol", self.tol, "0 < tol < 1")
        counts = (("min_periods", 1), ("max_periods", max(1, _whole(self.min_periods))),
                  ("measure_periods", 1))
        for name, lowest in counts:
            value = getattr(self, name)
            if _whole(value) is None or value < lowest:
                raise InputError(name, value, f"a whole number >= {lowest}"
                                 + (" (min_periods)" if name == "max_periods" else ""))
        if self.min_steps_per_period is not None and (
                _whole(self.min_steps_per_period) is None or self.min_steps_per_period < 8):
            raise InputError("min_steps_per_period", self.min_steps_per_period,
                             "a whole number >= 8, or None (512 empty, 128 loaded)")


def _whole(value):
    """``value`` if it is an int (not a bool), else None."""
    return value if isinstance(value, int) and not isinstance(value, bool) else None


@dataclass
class SteppedSine:
    """Inertance FRF: ``frequency`` (k,), ``H`` (k, points) complex [(m/s2)/N].

    ``H`` and ``hole_velocity`` (k, holes, [m/s]) are phasors relative to the
    force's, the convention of harmonic balance (u = Re(X e^{i w t}) under
    F0 cos w t);
    ``particle_masses`` (holes,): m_p as the dampers report it (zeros when empty);
    ``periods`` (k,): periods co-simulated at each frequency (priming and
    measurement included); ``unsettled``: frequencies that did not settle within
    the dwell limit; ``seed_rejected``: frequencies whose predicted steady state
    the co-simulation did not reproduce, or that was unstable (``dwell="seeded"``;
    they dwelt on); ``seed_unstable``: those of them whose perturbation grew.
    """

    frequency: np.ndarray
    H: np.ndarray
    hole_velocity: np.ndarray
    periods: np.ndarray
    particle_masses: np.ndarray
    unsettled: list = field(default_factory=list)
    seed_rejected: list = field(default_factory=list)
    seed_unstable: list = field(default_factory=list)


#: Periods over which a bouncing bed is primed before a seeded period is checked
#: (its state is more than an envelope: its transients die within a few impacts).
BED_PRIME_PERIODS = 6
#: The relative perturbation of an accepted seed's state whose decay is checked.
PERTURBATION = 1e-3
#: With bouncing beds the motion can be irregular (impacts at varying phases): the
#: first harmonic fluctuates by 1-3 % from one period to the next (measured near the
#: rig's first mode). The dwell then compares the means of consecutive blocks of
#: BED_BLOCK periods, settled within BED_TOL, and measures over BED_MEASURE periods.
BED_BLOCK, BED_TOL, BED_MEASURE = 8, 1e-2, 16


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


def min_steps(configuration: str, given: int | None = None) -> int:
    """Fewest steps per period of a stepped sine: ``given``, else 512 on the
    lightly damped empty beam and 128 on the loaded one."""
    if given is not None:
        return int(given)
    return 128 if configuration == "loaded" else 512


def periodic_state(structure, h: float, load, amplitude: float, frequency: float,
                   rho_inf: float) -> tuple:
    """(X, s_v, s_a): the periodic steady state of the time stepping of the
    structure without dampers under ``amplitude sin(2 pi frequency t) load``.

    The state an endless dwell converges to, for this very discretisation:
    (K + k_m M + s_v C0) X = -i amplitude load.

    Parameters
    ----------
    h : float
        The step [s].
    amplitude : float
        The load's amplitude [N].
    frequency : float
        f [Hz].
    rho_inf : float
        ρ∞ [-].
    """
    k_m, s_v, s_a = steady_state_symbols(2.0 * math.pi * frequency, h, rho_inf)
    X = scipy.linalg.solve(structure.K + k_m * structure.M + s_v * structure.C0,
                           -1j * amplitude * np.asarray(load, dtype=float))
    return X, s_v, s_a


def steady_state_seeds(case: Case, configuration: str, frequencies,
                       min_steps_per_period: int | None = None, runtime=None) -> Seeds:
    """The stepped sine's periodic steady states, by harmonic balance on its time stepping.

    The structure is solved with the symbols of the generalized-alpha scheme
    at each frequency's step (:class:`beam_host.solvers.harmonic.Discretized`), so
    the prediction is the state that the co-simulation, dwelling forever,
    would reach. With powder, c_j = c_eq(V_j, f) is iterated to a fixed
    point from a damper bank in instantaneous mode, following the damped
    branch from one frequency to the next as the sweep goes up.
    """
    excite = case.excite_point
    freqs = np.asarray(frequencies, dtype=float)
    disc = Discretized(case.step, min_steps(configuration, min_steps_per_period), case.rho_inf)
    if configuration == "loaded":
        with own(runtime) as r:
            curve = r.damping_curve(case, disc)
            structure = assemble(case, "loaded", curve.rigid_masses)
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


def _prime(bank, hole_amplitudes, f: float, n: int, h: float, periods: int = 1) -> None:
    """Step the dampers over ``periods`` periods of the predicted hole velocities,
    from t = 0: a dashpot's envelope then holds exactly that period."""
    w = 2.0 * math.pi * f
    phase = np.exp(1j * w * h * np.arange(n))
    velocities = (phase[:, None] * hole_amplitudes[None, :]).real
    for j in range(periods):
        for k in range(n):
            bank.step((j * n + k) * h, h, velocities[k], f)


@dataclass
class _Sweep:
    """What one stepped sine drives: the master, its load and protocol settings."""

    master: Master
    structure: object
    bank: object
    load: np.ndarray
    F0: float
    tol: float
    min_periods: int
    max_periods: int
    rho_inf: float

    @property
    def beds(self) -> bool:
        beds = getattr(self.bank, "force_coupled", None)
        return beds is not None and bool(np.any(beds))

    @property
    def prime_periods(self) -> int:
        return BED_PRIME_PERIODS if self.beds else 1

    @property
    def block(self) -> int:
        return BED_BLOCK if self.beds else 1


def _start(sw: _Sweep, dwell: str, seeds, i: int, f: float, N: int, h: float) -> tuple:
    """Put the sweep on its start at frequency i: (phase origin, periods so far,
    predicted amplitudes or None)."""
    master, bank = sw.master, sw.bank
    if dwell == "seeded":
        X, s_v, s_a = seeds.X[i], seeds.s_v[i], seeds.s_a[i]
        if bank is None:
            master.set_harmonic(X, s_v, s_a, 0.0)
            return 0.0, 0, None
        bank.reset(float(f))
        primed = sw.prime_periods
        _prime(bank, s_v * (sw.structure.holes.T @ X), f, N, h, primed)
        master.set_harmonic(X, s_v, s_a, primed * N * h)
        return 0.0, primed, s_a * (sw.structure.points.T @ X)
    origin = master.t
    if bank is None:
        master.set_harmonic(*periodic_state(sw.structure, h, sw.load, sw.F0, f, sw.rho_inf),
                            origin)
    return origin, 0, None


def _dwell(sw: _Sweep, f: float, N: int, h: float, origin: float, count: int,
           predicted) -> tuple:
    """Period by period until the amplitudes change by less than ``tol``:
    (periods, settled, seed rejected, the accepted seed's period or None). A
    prediction is compared with the first period; after that (and always
    without one) period with period, or with beds block mean with block mean
    (:data:`BED_BLOCK`)."""
    previous, seed_rejected, history, block = predicted, False, [], sw.block
    while count < sw.max_periods:
        seg = sw.master.advance(N, h, sw.load, sw.F0, f, phase_origin=origin)
        count += 1
        amp = _period_amplitudes(seg, f, origin)
        seed_check = predicted is not None and previous is predicted
        history.append(amp)
        if block > 1 and not seed_check:
            if len(history) < 2 * block or count < sw.min_periods:
                continue
            new, old = np.mean(history[-block:], axis=0), np.mean(history[-2 * block:-block],
                                                                  axis=0)
            if np.max(np.abs(new - old)) / max(np.max(np.abs(new)), 1e-300) < sw.tol:
                return count, True, seed_rejected, None
            continue
        if previous is not None and (count >= sw.min_periods or seed_check):
            change = np.max(np.abs(amp - previous)) / max(np.max(np.abs(amp)), 1e-300)
            if change < sw.tol:
                return count, True, seed_rejected, seg if seed_check else None
            if seed_check:
                seed_rejected = True
                history = []
        previous = amp
    return count, False, seed_rejected, None


def _perturbation_decays(sw: _Sweep, f: float, N: int, h: float, origin: float,
                         orbit: tuple) -> bool:
    """Is the seed's periodic orbit stable? The state is scaled by 1 - PERTURBATION
    and co-simulated two periods; the deviation from the orbit, in the structure's
    energy norm at the period ends, must decrease from the first to the second (a
    damper responds to the last period's motion: the second period carries the
    feedback). For the linear part alone that energy cannot grow."""
    master, s = sw.master, sw.structure
    u0, v0 = orbit

    def deviation():
        du, dv = master.u - u0, master.v - v0
        return 0.5 * float(dv @ s.M @ dv) + 0.5 * float(du @ s.K @ du)

    master.u, master.v, master.a = ((1.0 - PERTURBATION) * x for x in
                                    (master.u, master.v, master.a))
    energies = []
    for _ in range(2):
        master.advance(N, h, sw.load, sw.F0, f, record=False, phase_origin=origin)
        energies.append(deviation())
    return energies[1] < energies[0]


def _measure(sw: _Sweep, f: float, N: int, h: float, origin: float, periods: int) -> tuple:
    """(H, hole velocity amplitudes) averaged over ``periods`` whole periods, both
    relative to the force's phasor -i F0 (the drive is F0 sin = Re(-i F0 e^{i w t})):
    H is the inertance in harmonic balance's convention."""
    segments = [sw.master.advance(N, h, sw.load, sw.F0, f, phase_origin=origin)
                for _ in range(periods)]
    return _phasors(sw, f, origin, segments)


def _phasors(sw: _Sweep, f: float, origin: float, segments) -> tuple:
    """(H, hole velocity amplitudes) of whole recorded periods, averaged (see
    :func:`_measure`)."""
    total = sum(_period_amplitudes(seg, f, origin) for seg in segments) / len(segments)
    V = sum(_period_amplitudes(seg, f, origin, seg.hole_velocity)
            for seg in segments) / len(segments)
    return total / (-1j * sw.F0), V / -1j


def stepped_sine(case: Case, configuration: str, frequencies, protocol: Protocol | None = None,
                 *, seeds: Seeds | None = None, runtime=None,
                 progress=None) -> SteppedSine:
    """Stepped-sine forced response of the "empty" or "loaded" structure, measured
    over ``protocol.measure_periods`` whole periods once it has settled; how it
    gets there is ``protocol.dwell`` (module docstring: "continue", the rig's
    protocol, or "seeded", each frequency on its predicted steady state,
    independent of the others). Unsettled frequencies are listed in
    ``unsettled``, rejected and unstable seeds in ``seed_rejected`` and
    ``seed_unstable``.

    Parameters
    ----------
    case : Case
        The structure, holes, powder, excitation (point, force [N]) and numerics
        (step [s], coupling, backend): change them with ``case.with_options``.
    configuration : str
        "empty" or "loaded".
    frequencies : array (k,)
        Excitation frequencies [Hz].
    protocol : Protocol, optional
        The dwell and its tolerances (default ``Protocol()``: the rig's
        "continue").
    seeds : Seeds, optional
        The predicted steady states for ``dwell="seeded"`` (default: computed).
    runtime : Runtime, optional
        The dampers opened once (:class:`beam_host.runtime.Runtime`; default: one
        for this call).
    progress : tqdm-like, optional
        Advanced by one per frequency.
    """
    protocol = Protocol() if protocol is None else protocol
    if not isinstance(protocol, Protocol):
        raise InputError("protocol", protocol, "a beam_host.Protocol")
    if configuration not in ("empty", "loaded"):
        raise InputError("configuration", configuration, "empty or loaded")
    dwell = protocol.dwell
    freqs = np.asarray(frequencies, dtype=float)
    fewest = min_steps(configuration, protocol.min_steps_per_period)
    loaded = configuration == "loaded"
    with own(runtime) as r:
        if dwell == "seeded" and seeds is None:
            seeds = steady_state_seeds(case, configuration, freqs,
                                       min_steps_per_period=fewest, runtime=r)
        if seeds is not None and not np.array_equal(seeds.frequency, freqs):
            raise ValueError("the seeds are for other frequencies than the sweep's")
        bank = None
        masses = np.zeros(len(case.holes))
        if loaded:
            bank = r.bank(case, float(freqs[0]), owner="stepped sine")
            masses = bank.particle_masses.copy()
        structure = assemble(case, configuration,
                             bank.rigid_masses if bank is not None else masses)
        master = Master(structure, bank, case.coupling, rho_inf=case.rho_inf)
        master.track_energy = False          # no energy balance is reported here
        sw = _Sweep(master, structure, bank, structure.force_vector(case.excite_point),
                    case.force_amplitude, protocol.tol, protocol.min_periods,
                    protocol.max_periods, case.rho_inf)
        measure_periods = protocol.measure_periods
        if sw.beds:
            sw.tol = max(protocol.tol, BED_TOL)
            measure_periods = max(measure_periods, BED_MEASURE)
        return _sweep(sw, freqs, case.step, fewest, dwell, seeds, measure_periods, masses,
                      progress)


def _sweep(sw: _Sweep, freqs, step: float, fewest: int, dwell: str, seeds,
           measure_periods: int, masses, progress) -> SteppedSine:
    H = np.zeros((len(freqs), sw.structure.points.shape[1]), dtype=complex)
    V = np.zeros((len(freqs), sw.structure.holes.shape[1]), dtype=complex)
    periods = np.zeros(len(freqs), dtype=int)
    unsettled, rejected, unstable = [], [], []
    for i, f in enumerate(freqs):
        N, h = period_steps(f, step, fewest)
        origin, count, predicted = _start(sw, dwell, seeds, i, f, N, h)
        checked = None
        if sw.bank is not None:
            count, settled, seed_rejected, checked = _dwell(sw, f, N, h, origin, count,
                                                            predicted)
            if seed_rejected:
                rejected.append(float(f))
            if not settled:
                unsettled.append(float(f))
        if checked is not None and not sw.beds:
            # the accepted seed's period is periodic within tol: it is the measurement
            H[i], V[i] = _phasors(sw, f, origin, [checked])
        else:
            H[i], V[i] = _measure(sw, f, N, h, origin, measure_periods)
            count += measure_periods
        if predicted is not None and not seed_rejected:
            X = seeds.X[i]
            orbit = (X.real.copy(), (seeds.s_v[i] * X).real)
            count += 2
            if not _perturbation_decays(sw, f, N, h, origin, orbit):
                # an unstable orbit: dwell on from where the perturbation leads
                rejected.append(float(f))
                unstable.append(float(f))
                count, settled, _, _ = _dwell(sw, f, N, h, origin, count, None)
                if not settled:
                    unsettled.append(float(f))
                H[i], V[i] = _measure(sw, f, N, h, origin, measure_periods)
                count += measure_periods
        periods[i] = count
        if progress is not None:
            progress.update(1)
    return SteppedSine(freqs, H, V, periods, masses, unsettled, rejected, unstable)
