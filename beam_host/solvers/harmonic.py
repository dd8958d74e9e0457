"""Harmonic balance: the FRF in the frequency domain with amplitude-dependent dampers.

At each frequency f (w = 2 pi f) the beam's complex amplitude X solves

    (K - w^2 M + i w (C0 + sum_j c_j p_j p_j^T)) X = F0 p_exc,

with c_j = c_eq(V_j, f) and V_j = w |p_j . X| the velocity amplitude of hole
j, iterated to a fixed point. With A = K - w^2 M + i w C0 factorised once,
X(c) = y - Z (I + i w D P^T Z)^-1 i w D P^T y (Woodbury, D = diag(c),
y = A^-1 F, Z = A^-1 P), so each iteration costs an m x m solve and one
damper evaluation per hole.

c_eq(V, f) comes from the dampers in ``amplitude_mode = 1`` (instantaneous,
memoryless): the damper FMU through fmpy, or the in-process model.

With ``discretization`` the same fixed point is solved for the time-stepped
beam instead: K - w^2 M + i w C becomes K + k_m M + s_v C with the symbols
of the generalized-alpha scheme (:func:`beam_host.solvers.integrator.steady_state_symbols`),
which is the periodic steady state that the stepped sine dwells towards.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from damper_fmu.closing import Closing

from beam_host.dampers import open_bank
from beam_host.solvers.integrator import period_steps, steady_state_symbols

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
    from beam_host.solvers.integrator import alpha_parameters

    _, h = period_steps(f, discretization.step, discretization.min_steps)
    af = alpha_parameters(discretization.rho_inf)[1]
    wh = 2 * math.pi * f * h
    return h, (1.0 - af) * complex(math.cos(wh), math.sin(wh)) + af


#: The beds' describing-function nodes, D / (m w) by (restitution, lid, gravity,
#: steps, k_gamma, k_eta), shared by every bed of the process.
_NODES: dict = {}
_CANONICAL_HEADSPACE = 1e-3


class BedImpedance:
    """z(V, f) = -D(V, f) of one bouncing bed, D its describing function
    (:func:`damper_fmu.bed.describing_function`): the hole's force phasor is
    -z times its velocity phasor, as a dashpot's is -c times it.

    In the wall's frame the bed's motion depends only on Gamma = V w / g and
    on the headspace in units of g / w^2, eta_H = H w^2 / g (besides e_b, the
    lid and the steps per period): D / (m w) is one function of
    (Gamma, eta_H) for every frequency and every hole. It is computed once per
    process (for a canonical hole, so every bed gets the same digits) per node of a
    log grid (factor 1.1 in Gamma, 1.2 in eta_H) as the sweep needs it (128
    steps per period unless ``steps`` says otherwise, 6 periods to settle, the
    first harmonic over 8: within about 2 % of a describing function with 4
    times the steps and periods, where the bed's motion is regular; the error
    falls about as 1/steps and is rough in the parameters, e.g. +-1.5 % from one
    e_b to the next 0.01 at 128 steps, +-0.3 % at 1024), and interpolated
    bilinearly in
    (log Gamma, log eta_H). Below Gamma = 1 the bed
    rests and D is the rigid body's, exactly. With ``discretization`` (the
    stepped sine's, for its seeds) the rigid value is the stepping's own at
    that frequency's step, and D is divided by the weight
    (1 - alpha_f) e^{i w h} + alpha_f that a force held over a step gets in
    the generalized-alpha balance.
    """

    GAMMA_GROWTH, HEADSPACE_GROWTH = 1.1, 1.2
    STEPS, WARMUP, PERIODS = 128, 6, 8      # the describing function's simulation

    def __init__(self, params, discretization=None, steps: int | None = None):
        from damper_fmu.model import headspace, particle_mass

        self.params, self.discretization = params, discretization
        self.steps = int(steps or self.STEPS)
        self.mass = particle_mass(params)
        self.headspace = headspace(params) if params.lid == 1 else math.inf

    def _discrete(self, f: float) -> tuple:
        return held_force(self.discretization, f)

    def _node(self, kg: int, ke) -> complex:
        """D / (m w) at Gamma = 1.1^kg, eta_H = 1.2^ke (ke None: no lid)."""
        key = (self.params.bed_restitution, self.params.lid, self.params.gravity, self.steps,
               kg, ke)
        node = _NODES.get(key)
        if node is None:
            node = _NODES[key] = self._compute_node(kg, ke)
        return node

    def _compute_node(self, kg: int, ke) -> complex:
        """D / (m w) of a canonical bed (headspace 1 mm, fill 1/2): every bed with the
        same restitution, lid and gravity shares the node, bit for bit, whichever
        hole asked for it first."""
        from dataclasses import replace

        from damper_fmu.bed import describing_function, rigid_describing_function
        from damper_fmu.model import particle_mass

        p = replace(self.params, packing_definition=1, packing_ratio=0.5,
                    hole_depth=2 * _CANONICAL_HEADSPACE)
        g, mass = p.gravity, particle_mass(p)
        # a frequency at which the headspace is eta_H g / w^2 (any, without a lid)
        w = 2 * math.pi if ke is None else \
            math.sqrt(self.HEADSPACE_GROWTH ** ke * g / _CANONICAL_HEADSPACE)
        f = w / (2 * math.pi)
        if kg == 0:
            d = rigid_describing_function(mass, f)
        else:
            d = describing_function(p, self.GAMMA_GROWTH ** kg * g / w, f, self.steps,
                                    self.WARMUP, self.PERIODS)
        return d / (mass * w)

    def _interpolated(self, gamma: float, w: float) -> complex:
        x = math.log(gamma) / math.log(self.GAMMA_GROWTH)
        kg = int(math.floor(x))
        if self.headspace == math.inf:
            return (kg + 1 - x) * self._node(kg, None) + (x - kg) * self._node(kg + 1, None)
        y = math.log(self.headspace * w * w / self.params.gravity) \
            / math.log(self.HEADSPACE_GROWTH)
        ke = int(math.floor(y))
        total = 0j
        for dg, wg in ((0, kg + 1 - x), (1, x - kg)):
            for de, we in ((0, ke + 1 - y), (1, y - ke)):
                total += wg * we * self._node(kg + dg, ke + de)
        return total

    def __call__(self, amplitude: float, f: float) -> complex:
        from damper_fmu.bed import rigid_describing_function

        h, weight = self._discrete(f)
        w = 2.0 * math.pi * f
        gamma = amplitude * w / self.params.gravity
        if gamma <= 1.0 or self.mass == 0.0 or self.headspace <= 0.0:
            d = rigid_describing_function(self.mass, f, h)
        else:
            d = self._interpolated(gamma, w) * self.mass * w
            if h is not None:       # the stepping's own inertia, as at rest
                d += rigid_describing_function(self.mass, f, h) \
                    - rigid_describing_function(self.mass, f)
        return -d / weight


class TableImpedance:
    """z(V, f) = kappa c(V, f) + i w m_eff(V, f) of a tabulated damper (bed_model 2,
    :mod:`damper_fmu.table`): the hole's force phasor is -z times its velocity
    phasor. With ``discretization`` (the stepped sine's seeds) the inertial part
    is the FMU's own backward difference of the velocity inputs, m (1 - e^{-i w h})
    / h, and z is divided by the weight of a force held over a step, as a
    bed's is."""

    def __init__(self, params, discretization=None):
        from damper_fmu.table import read_table

        self.table = read_table(params.table_file)
        self.scale = params.damping_scale
        self.discretization = discretization

    def __call__(self, amplitude: float, f: float) -> complex:
        c, m, _ = self.table.lookup(amplitude, f)
        w = 2.0 * math.pi * f
        h, weight = held_force(self.discretization, f)
        inertia = 1j * w * m if h is None else m * (1.0 - complex(math.cos(w * h),
                                                                  -math.sin(w * h))) / h
        return (self.scale * c + inertia) / weight


class DampingCurve(Closing):
    """The impedance z_j(V_j, f) of every hole: the force phasor is -z_j v_j.

    A dashpot hole (bed_model 0) gives c_eq(V, f) from a damper bank in
    instantaneous mode: each call is one ``doStep`` of every instance with
    ``velocity = V_j`` and ``frequency = f`` (memoryless in this mode), the
    result ``damping_bottom + damping_lateral``. A bouncing bed gives
    :class:`BedImpedance` (complex; ``bed_steps`` steps per period in its
    describing functions). The result is real when every hole is a dashpot.
    With ``rig`` (:class:`beam_host.rig.Rig`) the bank is the rig's, claimed
    back whenever another use has re-initialised it.
    """

    def __init__(self, backend: str, parameter_sets: list, fmu_path=None,
                 discretization=None, bed_steps: int | None = None, rig=None):
        self.discretization, self.bed_steps = discretization, bed_steps
        self._rig, self._sets = rig, self._instantaneous(parameter_sets)
        self.bank = open_bank(backend, self._sets, 10.0, fmu_path) if rig is None else \
            rig.bank(self._sets, 10.0, owner=self)
        self._configure(parameter_sets)

    @staticmethod
    def _instantaneous(parameter_sets) -> list:
        return [dict(p, amplitude_mode=1, frequency_source=0) for p in parameter_sets]

    def reconfigure(self, parameter_sets: list) -> None:
        """New parameters for the same holes (the bank's instances re-initialised)."""
        self._sets = self._instantaneous(parameter_sets)
        if self._rig is None:
            self.bank.reconfigure(self._sets, 10.0)
        else:
            self._rig.bank(self._sets, 10.0, owner=self)
        self._configure(parameter_sets)

    def _configure(self, parameter_sets: list) -> None:
        from damper_fmu.model import DamperParameters

        discretization = self.discretization
        self.particle_masses = self.bank.particle_masses.copy()
        self.rigid_masses = self.bank.rigid_masses.copy()
        shared = {}
        self._beds = {}
        for j, p in enumerate(parameter_sets):
            model = int(p.get("bed_model", DamperParameters.bed_model))
            if model in (1, 2):
                key = tuple(sorted(p.items()))
                if key not in shared:
                    shared[key] = BedImpedance(DamperParameters(**p), discretization,
                                               self.bed_steps) if model == 1 else \
                        TableImpedance(DamperParameters(**p), discretization)
                self._beds[j] = shared[key]
        self.complex = bool(self._beds)
        self._t = 0.0

    def __call__(self, amplitudes, frequency: float) -> np.ndarray:
        h = 1e-3
        if self._rig is not None and self._rig.owner is not self:   # the rig's bank was
            self._rig.bank(self._sets, 10.0, owner=self)           # lent out meanwhile
            self._t = 0.0
        out = self.bank.step(self._t, h, amplitudes, frequency)
        self._t += h
        c = out[:, 2] + out[:, 3]
        if not self._beds:
            return c
        z = c.astype(complex)
        for j, bed in self._beds.items():
            z[j] = bed(float(amplitudes[j]), frequency)
        return z

    def close(self) -> None:
        """Close the bank, unless it is a rig's (the rig closes it)."""
        if self._rig is None:
            self.bank.close()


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
