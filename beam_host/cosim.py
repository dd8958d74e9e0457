"""Co-simulation master: the FE beam and one damper per hole.

Per communication step [t_n, t_n+1], t_n = t0 + n h:

1. the velocity of each hole, p_j . v(t_n), goes to its damper (with the
   frequency);
2. every damper steps over [t_n, t_n+1] and returns its bottom and wall
   forces and damping coefficients;
3. the beam advances one Newmark step with the dampers acting on it:
   ``explicit`` holds the forces over the step (zero-order hold, first order,
   conditionally stable); ``implicit`` puts the coefficients into the
   damping matrix for the step, so the force is -c p_j . v(t_n+1) inside the
   Newmark update (first order in the lag of c, stable for c >= 0);
   ``monolithic`` (the reference, in-process dampers only) evaluates the
   dampers at the new state and iterates each step to convergence.

The bottom and wall shares (eq 22) are applied each at its own boundary of
the hole; in this 1-D beam both boundaries are the hole's centre, so the
split result equals the unsplit one to round-off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .beam import BeamModel, build_beam, structural_damping
from .case import Case
from .newmark import Newmark, steady_state_symbols

__all__ = ["Structure", "assemble", "CouplingUnstable", "Master", "Segment"]

COUPLINGS = ("implicit", "explicit", "monolithic")


class CouplingUnstable(RuntimeError):
    """The explicit coupling diverged."""


@dataclass
class Structure:
    """The host model of one configuration.

    Attributes
    ----------
    beam : BeamModel
        Mass and stiffness (with holes, point masses and, when loaded, the
        powder's mass).
    C0 : ndarray
        Structural (Rayleigh) damping.
    holes : ndarray (n, m)
        Attachment vectors at the hole centres, one column per hole.
    points : ndarray (n, 6)
        Attachment vectors at P1..P6.
    """

    case: Case
    configuration: str
    beam: BeamModel
    C0: np.ndarray
    holes: np.ndarray
    points: np.ndarray

    def force_vector(self, point: int) -> np.ndarray:
        """Unit point force at measurement point P<point> (1-based)."""
        return self.points[:, point - 1].copy()

    def energy(self, u, v) -> float:
        """Kinetic + strain energy [J]."""
        return 0.5 * float(v @ self.beam.M @ v) + 0.5 * float(u @ self.beam.K @ u)


def assemble(case: Case, configuration: str, particle_masses=None) -> Structure:
    """Assemble the beam for ``configuration`` ("bare", "empty" or "loaded")."""
    empty = build_beam(case, "empty")
    beam = build_beam(case, configuration, particle_masses)
    C0 = structural_damping(case, empty)
    holes = np.column_stack([beam.attachment(h.position) for h in case.holes]) \
        if case.holes else np.zeros((beam.ndof, 0))
    points = np.column_stack([beam.attachment(x) for x in case.measurement_positions()])
    return Structure(case, configuration, beam, C0, holes, points)


@dataclass
class Segment:
    """What one call of :meth:`Master.advance` recorded; time first.

    ``time`` has n+1 entries (t0 ... t0 + n h); ``acceleration`` and
    ``displacement`` are (n+1, 6) at P1..P6, ``hole_velocity`` (n+1, holes).
    """

    time: np.ndarray
    acceleration: np.ndarray
    displacement: np.ndarray
    hole_velocity: np.ndarray


class Master:
    """Steps the beam and its dampers together; keeps the state between calls.

    Parameters
    ----------
    structure : Structure
    bank : damper bank or None
        None runs the beam without dampers (empty beam).
    coupling : {"implicit", "explicit", "monolithic"}
    split : bool
        Apply the bottom and wall shares separately (True) or their sum.
    """

    def __init__(self, structure: Structure, bank=None, coupling: str = "implicit",
                 split: bool = True, rho_inf: float | None = None):
        if coupling not in COUPLINGS:
            raise ValueError(f"coupling {coupling!r}: one of {', '.join(COUPLINGS)}")
        if coupling == "monolithic" and bank is not None and not hasattr(bank, "trial"):
            raise ValueError("the monolithic reference needs the inprocess backend")
        self.s = structure
        self.bank = bank
        self.coupling = coupling
        self.split = split
        self.rho_inf = structure.case.rho_inf if rho_inf is None else rho_inf
        n = structure.beam.ndof
        self.u = np.zeros(n)
        self.v = np.zeros(n)
        self.a = np.zeros(n)
        self.t = 0.0
        self.structural_dissipation = 0.0
        self.external_work = 0.0
        #: keep the structural dissipation and the external work (two matrix-
        #: vector products per step); when False they become NaN
        self.track_energy = True
        self._nm = None                        # integrator of the current step size
        H = structure.holes
        self._P = np.hstack([H, H]) if split else H

    def set_state(self, u, v=None, t: float = 0.0, force=None) -> None:
        """Start from displacement u, velocity v at time t (acceleration from M a = F - C v - K u)."""
        self.u = np.array(u, dtype=float)
        self.v = np.zeros_like(self.u) if v is None else np.array(v, dtype=float)
        F = np.zeros_like(self.u) if force is None else force
        rhs = F - self.s.C0 @ self.v - self.s.beam.K @ self.u
        self.a = scipy.linalg.solve(self.s.beam.M, rhs, assume_a="sym")
        self.t = t

    def _integrator(self, h: float) -> Newmark:
        if self._nm is None or self._nm.h != h:
            P = self._P if self.bank is not None and self.coupling != "explicit" else None
            self._nm = Newmark(self.s.beam.M, self.s.C0, self.s.beam.K, h, P, self.rho_inf)
        return self._nm

    def _coefficients(self, out) -> np.ndarray:
        return np.concatenate([out[:, 2], out[:, 3]]) if self.split else out[:, 2] + out[:, 3]

    def _damper_force(self, out) -> np.ndarray:
        H = self.s.holes
        if self.split:
            return H @ out[:, 0] + H @ out[:, 1]
        return H @ (out[:, 0] + out[:, 1])

    def advance(self, n: int, h: float, load=None, amplitude: float = 0.0,
                frequency: float = 10.0, damper_frequency: float | None = None,
                record: bool = True, phase_origin: float = 0.0) -> Segment | None:
        """Advance n steps of h from the current time t0: t_k = t0 + k h.

        Parameters
        ----------
        load : ndarray (ndof,), optional
            Spatial load vector; the load is
            ``amplitude sin(2 pi frequency (t - phase_origin)) load``.
        frequency : float
            Drive frequency [Hz].
        damper_frequency : float, optional
            The dampers' ``frequency`` input (default: ``frequency``).
        """
        nm = self._integrator(h)
        s, bank = self.s, self.bank
        H = s.holes
        t0 = self.t
        w = 2.0 * math.pi * frequency
        f_in = frequency if damper_frequency is None else damper_frequency
        zero = np.zeros(s.beam.ndof)
        u, v, a = self.u, self.v, self.a
        C0 = s.C0
        if record:
            times = t0 + h * np.arange(n + 1)
            acc = np.empty((n + 1, s.points.shape[1]))
            disp = np.empty_like(acc)
            hv = np.empty((n + 1, H.shape[1]))
            acc[0], disp[0], hv[0] = s.points.T @ a, s.points.T @ u, H.T @ v
        F_prev = zero if load is None else amplitude * math.sin(w * (t0 - phase_origin)) * load
        # passive dampers: the beam never holds more than it had plus the work put in
        budget = s.energy(u, v)
        damper_work = 0.0           # work of the dampers on the beam over the check window
        check = self.coupling == "explicit" and bank is not None
        track = self.track_energy
        if not track:
            self.structural_dissipation = self.external_work = math.nan
        for k in range(n):
            t = t0 + k * h
            t_next = t0 + (k + 1) * h
            F = zero if load is None else amplitude * math.sin(w * (t_next - phase_origin)) * load
            if bank is None:
                u1, v1, a1 = nm.step(u, v, a, F, F_prev=F_prev)
            else:
                out = bank.step(t, h, H.T @ v, f_in) if self.coupling != "monolithic" \
                    else None
                if self.coupling == "explicit":
                    fd = self._damper_force(out)       # held over the step
                    u1, v1, a1 = nm.step(u, v, a, F + fd, F_prev=F_prev + fd)
                    damper_work += float((u1 - u) @ fd)
                elif self.coupling == "implicit":
                    u1, v1, a1 = nm.step(u, v, a, F, self._coefficients(out), F_prev)
                else:
                    u1, v1, a1 = self._monolithic_step(nm, u, v, a, F, F_prev, t, h, f_in)
            if track:
                vm = 0.5 * (v + v1)
                self.structural_dissipation += h * float(vm @ C0 @ vm)
            if track or check:
                work = float((u1 - u) @ (0.5 * (F + F_prev)))
                self.external_work += work
                budget += abs(work)
            F_prev = F
            u, v, a = u1, v1, a1
            if record:
                acc[k + 1], disp[k + 1], hv[k + 1] = s.points.T @ a, s.points.T @ u, H.T @ v
            if check and (k % 20 == 19 or k == n - 1):
                # passive dampers can only take energy out: growth beyond the budget,
                # or net positive damper work over a window, is the ZOH's instability
                energy = s.energy(u, v)
                if not (math.isfinite(energy) and energy <= 1.5 * budget + 1e-15) \
                        or damper_work > 1e-9 * budget:
                    raise CouplingUnstable(
                        f"explicit coupling is unstable at t = {t_next:.6g} s with step "
                        f"h = {h:g} s (the dampers fed energy into the beam); "
                        "use --coupling implicit or a smaller --step")
                damper_work = 0.0
        self.u, self.v, self.a = u, v, a
        self.t = t0 + n * h
        if record:
            return Segment(times, acc, disp, hv)
        return None

    def set_harmonic(self, X, s_v: complex, s_a: complex, t: float = 0.0) -> None:
        """Set the state of the harmonic motion u_n = Re(X z^n) at its phase origin t.

        ``s_v`` and ``s_a`` are the velocity and acceleration symbols of the
        motion (:func:`beam_host.newmark.steady_state_symbols`).
        """
        X = np.asarray(X, dtype=complex)
        self.u, self.v, self.a = X.real.copy(), (s_v * X).real, (s_a * X).real
        self.t = t

    def periodic_state(self, n: int, h: float, load, amplitude: float, frequency: float) -> None:
        """Jump to the periodic steady state under the drive, dampers absent.

        The drive ``amplitude sin(2 pi frequency (t - t0)) load`` has its phase
        origin at the current time t0. For the linear beam the steady state
        of the time stepping with n steps of h per period is harmonic and
        solves one complex linear system
        (:func:`beam_host.newmark.steady_state_symbols`): the state that an
        endless dwell converges to, for this very discretisation.
        """
        if self.bank is not None:
            raise ValueError("periodic_state is for the beam without dampers")
        beam = self.s.beam
        k_m, s_v, s_a = steady_state_symbols(2.0 * math.pi * frequency, h, self.rho_inf)
        X = scipy.linalg.solve(beam.K + k_m * beam.M + s_v * self.s.C0,
                               -1j * amplitude * np.asarray(load, dtype=float))
        self.set_harmonic(X, s_v, s_a, self.t)

    def _monolithic_step(self, nm, u, v, a, F, F_prev, t, h, f_in):
        H = self.s.holes
        out = self.bank.trial(t, h, H.T @ v, f_in)
        c = self._coefficients(out)
        for _ in range(100):
            u1, v1, a1 = nm.step(u, v, a, F, c, F_prev)
            out = self.bank.trial(t, h, H.T @ v1, f_in)
            c_new = self._coefficients(out)
            done = np.max(np.abs(c_new - c)) <= 1e-14 * max(np.max(np.abs(c_new)), 1e-300)
            c = c_new
            if done:
                break
        u1, v1, a1 = nm.step(u, v, a, F, c, F_prev)
        self.bank.step(t, h, H.T @ v1, f_in)
        return u1, v1, a1
