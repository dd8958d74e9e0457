"""Co-simulation master: the structure and one damper per hole, step by step.

Per communication step [t_n, t_n+1], t_n = t0 + n h:

1. the velocity of each hole, p_j . v(t_n), goes to its damper (with the
   frequency);
2. every damper steps over [t_n, t_n+1] and returns its bottom and wall
   forces and damping coefficients;
3. the structure advances one generalized-alpha step with the dampers
   acting on it, as the coupling scheme says (``beam_host.solvers.coupling``).

:class:`Master` keeps the state between calls; :class:`Recorder` keeps
what a call records; :class:`EnergyAccount` the structural dissipation and
the external work.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from beam_host.solvers.coupling import COUPLINGS, CouplingError, CouplingUnstable, PassivityMonitor, \
    make_coupling
from beam_host.solvers.integrator import GeneralizedAlpha
from beam_host.structures.structure import Structure

__all__ = ["Master", "Segment", "Recorder", "EnergyAccount", "COUPLINGS", "CouplingError",
           "CouplingUnstable"]


@dataclass
class Segment:
    """What one call of :meth:`Master.advance` recorded; time first.

    ``time`` has n+1 entries (t0 ... t0 + n h); ``acceleration`` and
    ``displacement`` are (n+1, points) at the measurement points,
    ``hole_velocity`` (n+1, holes).
    """

    time: np.ndarray
    acceleration: np.ndarray
    displacement: np.ndarray
    hole_velocity: np.ndarray


class Recorder:
    """Accelerations and displacements at the points, velocities at the holes."""

    def __init__(self, structure: Structure, n: int, t0: float, h: float):
        self.points, self.holes = structure.points, structure.holes
        self.time = t0 + h * np.arange(n + 1)
        self.acc = np.empty((n + 1, self.points.shape[1]))
        self.disp = np.empty_like(self.acc)
        self.hv = np.empty((n + 1, self.holes.shape[1]))

    def record(self, k: int, u, v, a) -> None:
        self.acc[k], self.disp[k], self.hv[k] = self.points.T @ a, self.points.T @ u, \
            self.holes.T @ v

    def segment(self) -> Segment:
        return Segment(self.time, self.acc, self.disp, self.hv)


class EnergyAccount:
    """Structural dissipation h sum vm.C0.vm (vm the step's mean velocity) and the
    external work sum (u_n+1 - u_n).(F_n+1 + F_n)/2 [J]; NaN when not tracked."""

    def __init__(self):
        self.structural_dissipation = 0.0
        self.external_work = 0.0

    def stop(self) -> None:
        self.structural_dissipation = self.external_work = math.nan

    def add_dissipation(self, C0, v, v1, h: float) -> None:
        vm = 0.5 * (v + v1)
        self.structural_dissipation += h * float(vm @ C0 @ vm)


class Master:
    """Steps the structure and its dampers together; keeps the state between calls.

    Parameters
    ----------
    structure : Structure
    bank : beam_host.dampers.bank.DamperBank or None
        None runs the structure without dampers (empty beam).
    coupling : {"implicit", "explicit", "monolithic"}
    split : bool
        Apply the bottom and wall shares separately (True) or their sum.
    rho_inf : float
        The integrator's high-frequency spectral radius (1 is Newmark's
        average acceleration).

    Attributes
    ----------
    track_energy : bool
        Keep the :class:`EnergyAccount` (two matrix-vector products per
        step); when False its values become NaN.
    """

    def __init__(self, structure: Structure, bank=None, coupling: str = "implicit",
                 split: bool = True, rho_inf: float = 0.9):
        self.s = structure
        self.bank = bank
        self.coupling = make_coupling(coupling, bank, split, structure.holes)
        self.rho_inf = rho_inf
        n = structure.ndof
        self.u, self.v, self.a = np.zeros(n), np.zeros(n), np.zeros(n)
        self.t = 0.0
        self.energy = EnergyAccount()
        self.track_energy = True
        self._integ = None                     # integrator of the current step size

    @property
    def structural_dissipation(self) -> float:
        return self.energy.structural_dissipation

    @property
    def external_work(self) -> float:
        return self.energy.external_work

    def set_state(self, u, v=None, t: float = 0.0, force=None) -> None:
        """Start from displacement u, velocity v at time t (acceleration from
        M a = F - C0 v - K u).

        Parameters
        ----------
        t : float
            The time of the state [s].
        """
        self.u = np.array(u, dtype=float)
        self.v = np.zeros_like(self.u) if v is None else np.array(v, dtype=float)
        F = np.zeros_like(self.u) if force is None else force
        rhs = F - self.s.C0 @ self.v - self.s.K @ self.u
        self.a = scipy.linalg.solve(self.s.M, rhs, assume_a="sym")
        self.t = t

    def set_harmonic(self, X, s_v: complex, s_a: complex, t: float = 0.0) -> None:
        """Set the state of the harmonic motion u_n = Re(X z^n) at its phase origin t.

        ``s_v`` and ``s_a`` are the velocity and acceleration symbols of the
        motion (:func:`beam_host.solvers.integrator.steady_state_symbols`).

        Parameters
        ----------
        t : float
            The phase origin [s].
        """
        X = np.asarray(X, dtype=complex)
        self.u, self.v, self.a = X.real.copy(), (s_v * X).real, (s_a * X).real
        self.t = t

    def _integrator(self, h: float) -> GeneralizedAlpha:
        if self._integ is None or self._integ.h != h:
            self._integ = GeneralizedAlpha(self.s.M, self.s.C0, self.s.K, h,
                                           self.coupling.implicit_columns, self.rho_inf)
        return self._integ

    def advance(self, n: int, h: float, load=None, amplitude: float = 0.0,
                frequency: float = 10.0, damper_frequency: float | None = None,
                record: bool = True, phase_origin: float = 0.0,
                waveform=None) -> Segment | None:
        """Advance n steps of h from the current time t0: t_k = t0 + k h.

        Parameters
        ----------
        load : ndarray (ndof,), optional
            Spatial load vector; the load is
            ``amplitude sin(2 pi frequency (t - phase_origin)) load``, or with
            ``waveform`` ``waveform[k] load`` at t_k.
        waveform : array (n+1,), optional
            The load's time history at t_0 ... t_n [N per unit of ``load``] (a random
            excitation), instead of the sine.
        h, phase_origin : float
            The step and the sine's zero [s].
        amplitude : float
            The load's amplitude [N].
        frequency, damper_frequency : float
            The drive's frequency and the dampers' ``frequency`` input (default:
            ``frequency``) [Hz].

        Raises
        ------
        CouplingUnstable
            If the explicit coupling feeds energy into the structure.
        CouplingError
            If a monolithic step does not converge.
        """
        integ, s, coupling = self._integrator(h), self.s, self.coupling
        t0, w = self.t, 2.0 * math.pi * frequency
        f_in = frequency if damper_frequency is None else damper_frequency
        zero = np.zeros(s.ndof)

        if waveform is not None and len(waveform) != n + 1:
            raise ValueError(f"waveform: {len(waveform)} samples, not n + 1 = {n + 1}")
        samples = None if waveform is None else np.asarray(waveform, dtype=float)

        def force(t):
            if load is None:
                return zero
            if samples is not None:                 # t = t0 + k h
                return samples[int(round((t - t0) / h))] * load
            return amplitude * math.sin(w * (t - phase_origin)) * load

        u, v, a = self.u, self.v, self.a
        recorder = Recorder(s, n, t0, h) if record else None
        if record:
            recorder.record(0, u, v, a)
        monitor = PassivityMonitor(s.energy(u, v), coupling.hint) if coupling.monitored \
            else None
        track, account = self.track_energy, self.energy
        if not track:
            account.stop()
        F_prev = force(t0)
        for k in range(n):
            t, t_next = t0 + k * h, t0 + (k + 1) * h
            F = force(t_next)
            u1, v1, a1, fd = coupling.step(integ, u, v, a, F, F_prev, t, h, f_in)
            if track:
                account.add_dissipation(s.C0, v, v1, h)
            if track or monitor is not None:
                work = float((u1 - u) @ (0.5 * (F + F_prev)))
                account.external_work += work
                if monitor is not None:
                    monitor.add_work(work, float((u1 - u) @ fd))
            F_prev = F
            u, v, a = u1, v1, a1
            if record:
                recorder.record(k + 1, u, v, a)
            if monitor is not None:
                monitor.check(k, n - 1, lambda: s.energy(u, v), t_next, h)
        self.u, self.v, self.a = u, v, a
        self.t = t0 + n * h
        return recorder.segment() if record else None
