"""Harmonic balance: the FRF in the frequency domain with amplitude-dependent dampers.

At each frequency f (w = 2 pi f) the beam's complex amplitude X solves

    (K - w^2 M + i w (C0 + sum_j c_j p_j p_j^T)) X = F0 p_exc,

with c_j = c_eq(V_j, f) and V_j = w |p_j . X| the velocity amplitude of hole
j, iterated to a fixed point. With A = K - w^2 M + i w C0 factorised once,
X(c) = y - Z (I + i w D P^T Z)^-1 i w D P^T y (Woodbury, D = diag(c),
y = A^-1 F, Z = A^-1 P), so each iteration costs an m x m solve and one
damper evaluation per hole.

c_eq(V, f) comes from the dampers' bank in ``amplitude_mode = 1`` (instantaneous,
memoryless): the damper FMU through fmpy, or the in-process model; a bouncing
bed's or a table's describing function from the same bank.

With ``discretization`` the same fixed point is solved for the time-stepped
beam instead: K - w^2 M + i w C becomes K + k_m M + s_v C with the symbols
of the generalized-alpha scheme (:func:`beam_host.solvers.integrator.steady_state_symbols`),
which is the periodic steady state that the stepped sine dwells towards.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.linalg

from damper_fmu.tools.closing import Closing

from beam_host.dampers import open_bank
from beam_host.dampers.bank import SharedBank
from beam_host.solvers.integrator import alpha_parameters, period_steps, steady_state_symbols

__all__ = ["HarmonicResult", "harmonic_balance", "DampingCurve", "continuous", "Discretized"]


def continuous(frequency: float) -> tuple:
    """(k_m, s_v, s_a) of the continuous harmonic response: (-w^2, i w, -w^2)."""
    w = 2.0 * math.pi * frequency
    return -w * w, 1j * w, -w * w


class Discretized:
    """(k_m, s_v, s_a) of the stepped sine's time stepping at each frequency.

    Parameters
    ----------
    step : float
        Largest time step [s].
    min_steps : int
        Fewest steps per period (the step is T / N, N whole).
    rho_inf : float
        The integrator's high-frequency spectral radius.
    """

    def __init__(self, step: float, min_steps: int, rho_inf: float):
        self.step, self.min_steps, self.rho_inf = step, min_steps, rho_inf

    def __call__(self, frequency: float) -> tuple:
        _, h = period_steps(frequency, self.step, self.min_steps)
        return steady_state_symbols(2.0 * math.pi * frequency, h, self.rho_inf)


def held_force(discretization, f: float) -> tuple:
    """(step h, weight of a force held over a step) of a stepped sine's
    ``discretization`` at f [Hz], or (None, 1) without one: a force held from t_n
    enters the generalized-alpha balance with the weight (1 - alpha_f) e^{i w h} +
    alpha_f."""
    if discretization is None:
        return None, 1.0
    _, h = period_steps(f, discretization.step, discretization.min_steps)
    af = alpha_parameters(discretization.rho_inf)[1]
    wh = 2 * math.pi * f * h
    return h, (1.0 - af) * complex(math.cos(wh), math.sin(wh)) + af


class DampingCurve(Closing):
    """The impedance z_j(V_j, f) of every hole: the force phasor is -z_j v_j.

    The holes' dampers on a shared bank (:class:`beam_host.dampers.bank.SharedBank`)
    in instantaneous mode (amplitude_mode 1, frequency input: memoryless), whose
    :meth:`~beam_host.dampers.bank.DamperBank.impedances` give c_eq(V, f) of a
    dashpot (real) and -D(V, f) of a bouncing bed or a table (complex;
    ``bed_steps`` steps per period in a bed's describing functions). With
    ``discretization`` (the stepped sine's, for its seeds) the force-coupled holes'
    rigid part is the stepping's own inertia at that frequency's step, and their z
    is divided by the weight (1 - alpha_f) e^{i w h} + alpha_f that a force held
    over a step gets in the generalized-alpha balance. The bank is claimed back
    whenever another use has re-initialised it.

    Parameters
    ----------
    shared : SharedBank
        The bank of the holes' backend.
    params : tuple of DamperParameters
        One per hole.
    discretization : Discretized, optional
    bed_steps : int, optional
    """

    def __init__(self, shared, params: tuple, discretization=None, bed_steps: int | None = None):
        self.discretization, self.bed_steps = discretization, bed_steps
        self._shared, self._owned = shared, None
        self.reconfigure(params)

    @classmethod
    def open(cls, backend: str, params: tuple, fmu=None, discretization=None,
             bed_steps: int | None = None) -> "DampingCurve":
        """A curve on a bank of its own (``backend``: "fmu" or "inprocess"; ``fmu`` the
        damper FMU, default the built one), closed with the curve: for a computation
        without a :class:`beam_host.runtime.Runtime`."""
        shared = SharedBank(lambda ps, f: open_bank(backend, ps, f, fmu))
        try:
            curve = cls(shared, params, discretization, bed_steps)
        except BaseException:
            shared.close()
            raise
        curve._owned = shared
        return curve

    def close(self) -> None:
        """Close the bank, if it is the curve's own (a runtime closes its shared banks)."""
        if self._owned is not None:
            self._owned.close()
            self._owned = None

    def reconfigure(self, params: tuple) -> None:
        """New parameters for the same holes (the bank's instances re-initialised)."""
        self.params = tuple(params)
        self._instant = tuple(replace(p, amplitude_mode=1, frequency_source=0)
                              for p in self.params)
        self.bank = self._shared.lease(self._instant, 10.0, owner=self)
        self.particle_masses = self.bank.particle_masses.copy()
        self.rigid_masses = self.bank.rigid_masses.copy()
        self._forced = [j for j, p in enumerate(self.params) if p.bed_model in (1, 2)]
        self.complex = bool(self._forced)

    def __call__(self, amplitudes, frequency: float) -> np.ndarray:
        if self._shared.owner is not self:          # the bank was lent out meanwhile
            self.bank = self._shared.lease(self._instant, 10.0, owner=self)
        h, weight = held_force(self.discretization, frequency)
        z = self.bank.impedances(amplitudes, frequency, h, self.bed_steps)
        if weight != 1.0:
            for j in self._forced:
                z[j] /= weight
        return z


@dataclass
class HarmonicResult:
    """``frequency`` (k,), ``H`` (k, points) inertance [(m/s2)/N], ``hole_velocity``
    (k, m) complex [m/s], ``damping`` (k, m) the holes' impedances z [N.s/m] (c_eq,
    real, for dashpots; complex for beds), ``iterations`` (k,); ``X`` (k, ndof) the
    complex displacement amplitudes [m] (kept when asked for, else None)."""

    frequency: np.ndarray
    H: np.ndarray
    hole_velocity: np.ndarray
    damping: np.ndarray
    iterations: np.ndarray
    unconverged: list = field(default_factory=list)
    X: np.ndarray | None = None


#: Anderson acceleration's memory: the last this many updates (the holes are few)
ANDERSON_MEMORY = 3


def _fixed_point(curve, f, s_v, PtZ, Pty, amp, tol, max_iterations) -> tuple:
    """c_j = c_eq(V_j, f), V_j = |s_v p_j . X(c)| at one frequency.

    The map c -> G(c) = c_eq(V(c), f) is iterated with Anderson acceleration
    (Walker and Ni's form: the next c combines the last :data:`ANDERSON_MEMORY`
    iterates whose residuals G(c) - c cancel best, in least squares, plus a
    step of the relaxation along the combined residual). A residual that grows
    drops that history and halves the relaxation; one that falls doubles it
    back, up to full steps (the map's slope is near -1 at a heavily damped
    resonance, and a table's describing function has kinks). It stops when the
    relative change max|G(c) - c| / max|G(c)| is below ``tol``, at the same
    fixed point as plain iteration.

    Returns (c, Woodbury weights q, converged, iterations, V).
    """
    m = len(Pty)

    def hole_amplitudes(c):
        d = s_v * c
        q = np.linalg.solve(np.eye(m) + d[:, None] * PtZ, d * Pty)
        return Pty - PtZ @ q, q               # p_j . X and the Woodbury weights

    c = curve(amp, f)
    relax, count, done = 1.0, 0, False
    iterates, residuals, last_change = [], [], np.inf
    while count < max_iterations:
        count += 1
        px, _ = hole_amplitudes(c)
        g = curve(np.abs(s_v * px), f)
        r = g - c
        change = np.max(np.abs(r)) / max(np.max(np.abs(g)), 1e-300)
        if change < tol:
            c, done = c + relax * r, True
            break
        if change > last_change:          # a growing residual: a fresh, shorter start
            iterates, residuals = [], []
            relax = max(relax / 2.0, 1.0 / 64.0)
        else:                             # and back to full steps while it falls
            relax = min(2.0 * relax, 1.0)
        last_change = change
        iterates = (iterates + [c])[-ANDERSON_MEMORY - 1:]
        residuals = (residuals + [r])[-ANDERSON_MEMORY - 1:]
        if len(residuals) < 2:
            c = c + relax * r
            continue
        dX = np.array([b - a for a, b in zip(iterates, iterates[1:])]).T
        dR = np.array([b - a for a, b in zip(residuals, residuals[1:])]).T
        gamma = np.linalg.lstsq(dR, r, rcond=None)[0]
        c = c + relax * r - (dX + relax * dR) @ gamma
    px, q = hole_amplitudes(c)
    return c, q, done, count, np.abs(s_v * px)


def harmonic_balance(structure, frequencies, excite: int, force: float = 1.0,
                     curve: DampingCurve | None = None, tol: float = 1e-10,
                     max_iterations: int = 300, progress=None,
                     initial=None, discretization=None,
                     keep_state: bool = False) -> HarmonicResult:
    """Harmonic-balance FRF at the measurement points.

    The fixed point starts from the previous frequency's hole velocity
    amplitudes (at the first frequency from ``initial``, else from the
    undamped structure's) and is relaxed (halved whenever the change grows or
    the update reverses); a frequency that does not converge within
    ``max_iterations`` is listed in ``unconverged``. Where the series are
    clamped (erratum E4) a second, undamped fixed point can exist near a
    resonance: sweeping upward in small steps follows the branch a stepped
    sine follows.

    Parameters
    ----------
    structure : Structure
        The linear structure (:func:`beam_host.assemble`); the loaded one for dampers.
    frequencies : array (k,)
        Excitation frequencies [Hz], ascending for a continuation sweep.
    excite : int or str
        The excitation point (1-based number on the beam, or a location name).
    force : float
        Force amplitude [N]; H is per newton at any force.
    curve : DampingCurve, optional
        The dampers' describing function; ``None`` gives the linear structure.
    tol : float
        Relative change of c that ends the fixed point [-].
    max_iterations : int
        Fixed-point iterations per frequency [-].
    progress : tqdm-like, optional
        Advanced by one per frequency.
    initial : array (holes,), optional
        Hole velocity amplitudes [m/s] to start the first frequency from.
    discretization : callable, optional
        f [Hz] -> (k_m, s_v, s_a), the time stepping's symbols (e.g.
        :class:`Discretized`) instead of the continuous ones (:func:`continuous`).
    keep_state : bool
        Keep every frequency's complex state X [m].
    """
    symbols = discretization or continuous
    K, M, C0, P = structure.K, structure.M, structure.C0, structure.holes
    m = P.shape[1]
    load = force * structure.force_vector(excite)
    freqs = np.asarray(frequencies, dtype=float)
    H = np.zeros((len(freqs), structure.points.shape[1]), dtype=complex)
    V = np.zeros((len(freqs), m), dtype=complex)
    C = np.zeros((len(freqs), m), dtype=complex if getattr(curve, "complex", False) else float)
    iters = np.zeros(len(freqs), dtype=int)
    states = np.zeros((len(freqs), K.shape[0]), dtype=complex) if keep_state else None
    unconverged = []
    amp = None if initial is None else np.abs(np.asarray(initial, dtype=float))
    for i, f in enumerate(freqs):
        k_m, s_v, s_a = symbols(f)
        lu = scipy.linalg.lu_factor(K + k_m * M + s_v * C0)
        y = scipy.linalg.lu_solve(lu, load)
        if curve is None or m == 0:
            X, c, count = y, np.zeros(m), 0
        else:
            Z = scipy.linalg.lu_solve(lu, P)
            Pty = P.T @ y
            if amp is None:
                amp = np.abs(s_v * Pty)
            c, q, done, count, amp = _fixed_point(curve, f, s_v, P.T @ Z, Pty, amp, tol,
                                                  max_iterations)
            if not done:
                unconverged.append(float(f))
            X = y - Z @ q
        H[i] = s_a * (structure.points.T @ X) / force        # inertance: per newton
        V[i] = s_v * (P.T @ X)
        if keep_state:
            states[i] = X
        C[i] = c
        iters[i] = count
        if progress is not None:
            progress.update(1)
    return HarmonicResult(freqs, H, V, C, iters, unconverged, states)
