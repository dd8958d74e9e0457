"""The contract between the host and the dampers of all holes, and one bank shared by
every computation of a command.

A bank steps every hole's damper over [t, t+h] with the hole velocities at t
and returns, per hole, the outputs :data:`STEP_OUTPUTS` (bottom and wall
forces [N], bottom and wall damping coefficients [N.s/m]). It also offers what
harmonic balance needs, the holes' impedances z(V, f) (:meth:`DamperBank.impedances`):
a dashpot's c_eq from one step in instantaneous mode, a bed's or a table's from
its describing function (:mod:`damper_fmu.importer.describing`). Two backends implement
it: :class:`beam_host.dampers.inprocess.InProcessBank` (the damper's cores called
directly) and :class:`beam_host.dampers.fmu_backend.FmuBank` (the FMU through
fmpy); for the same inputs they give the same numbers.

:class:`SharedBank` keeps one bank of a backend open for a whole command and
re-initialises it with the parameters each use needs.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from damper_fmu.tools.closing import Closing
from damper_fmu.importer.describing import describer

__all__ = ["DamperError", "STEP_OUTPUTS", "DamperBank", "TrialBank", "Describers",
           "Impedances", "SharedBank"]

#: Outputs read every communication step, in this order.
STEP_OUTPUTS = ("force_bottom", "force_lateral", "damping_bottom", "damping_lateral")


class DamperError(RuntimeError):
    """A damper rejected its parameters or a step; the message says which and why."""


@runtime_checkable
class DamperBank(Protocol):
    """The dampers of all holes, whatever the backend.

    Attributes
    ----------
    params : tuple of DamperParameters
        Each hole's parameters.
    particle_masses : ndarray (holes,)
        Each hole's powder mass [kg], as the damper reports it (``particle_mass``).
    rigid_masses : ndarray (holes,)
        The mass the structure carries rigidly at each hole (``rigid_mass``):
        the powder with the paper's model, 0 with the bouncing bed and a table.
    force_coupled : ndarray (holes,) of bool
        Holes whose damper is coupled by its force only (the bouncing bed and a
        table: their damping outputs are diagnostics).
    """

    params: tuple
    particle_masses: np.ndarray
    rigid_masses: np.ndarray
    force_coupled: np.ndarray

    def reset(self, frequency: float) -> None:
        """Every damper back to its initial state, the ``frequency`` input at ``frequency``.

        Parameters
        ----------
        frequency : float
            The frequency input [Hz].
        """

    def reconfigure(self, params: tuple, frequency: float) -> None:
        """New parameters for every damper (the same holes), from their initial state.

        Parameters
        ----------
        params : tuple
            One DamperParameters per hole.
        frequency : float
            The frequency input [Hz].
        """

    def step(self, t: float, h: float, velocities, frequency: float) -> np.ndarray:
        """Step every damper over [t, t+h]; (holes, len(STEP_OUTPUTS)) outputs.

        Parameters
        ----------
        t, h : float
            The step's start and length [s].
        velocities : sequence of float
            The holes' velocities [m/s].
        frequency : float
            The frequency input [Hz].
        """

    def impedances(self, amplitudes, frequency: float, step: float | None = None,
                   bed_steps: int | None = None) -> np.ndarray:
        """z_j(V_j, f) of every hole [N.s/m]: the hole's force phasor is -z_j times its
        velocity phasor. Real c_eq for dashpots (the bank's dampers in instantaneous
        mode), complex -D for beds and tables; ``step`` [s] gives their rigid part the
        stepping's own inertia at that step; ``bed_steps`` the beds' steps per period.

        Parameters
        ----------
        amplitudes : sequence of float
            The holes' velocity amplitudes V_j [m/s].
        frequency : float
            f [Hz].
        step : float, optional
            The stepping's step [s].
        bed_steps : int, optional
            Steps per period of a bed's describing function [-].
        """

    def energies(self) -> np.ndarray:
        """Energy dissipated by each damper since its start [J]."""

    def close(self) -> None:
        """Release the dampers (idempotent)."""


@runtime_checkable
class TrialBank(DamperBank, Protocol):
    """A bank that can also evaluate a step without committing it (the monolithic
    reference iterates on it)."""

    def trial(self, t: float, h: float, velocities, frequency: float,
              start_velocities=None) -> np.ndarray:
        """The outputs :meth:`step` would give, no state changed; with
        ``start_velocities`` a bed's wall moves linearly from them to
        ``velocities`` over the step (the monolithic reference).

        Parameters
        ----------
        t, h : float
            The step's start and length [s].
        velocities : sequence of float
            The holes' velocities at t + h [m/s].
        frequency : float
            The frequency input [Hz].
        start_velocities : sequence of float, optional
            At t [m/s].
        """


class Describers:
    """The describing functions of a bank's holes, one per distinct parameter set and
    bed resolution (a bed's nodes are costly), and the impedances both banks offer."""

    def __init__(self, params: tuple):
        self.params = tuple(params)
        self._made = {}
        self.complex = any(p.bed_model in (1, 2) for p in self.params)

    def of(self, j: int, bed_steps: int | None):
        key = (self.params[j], bed_steps)
        if key not in self._made:
            self._made[key] = describer(self.params[j], bed_steps)
        return self._made[key]

    def impedances(self, dashpots, amplitudes, frequency: float, step, bed_steps) -> np.ndarray:
        """z of every hole: ``dashpots`` (the damping outputs of one instantaneous
        step, real) where the hole is a dashpot, -D of its describing function else.

        Parameters
        ----------
        dashpots : sequence of float
            The damping outputs [N·s/m].
        amplitudes : sequence of float
            V_j [m/s].
        frequency : float
            f [Hz].
        step : float or None
            The stepping's step [s].
        bed_steps : int or None
            Steps per period [-].
        """
        if not self.complex:
            return np.asarray(dashpots, dtype=float)
        z = np.asarray(dashpots, dtype=float).astype(complex)
        for j, p in enumerate(self.params):
            if p.bed_model in (1, 2):
                z[j] = -self.of(j, bed_steps)(float(amplitudes[j]), frequency, step)
        return z


class Impedances:
    """What both banks share of the describing-function protocol: the dashpots' c_eq
    from one instantaneous step (its own running time), the beds' and tables' -D from
    the bank's :class:`Describers`."""

    _instant = 0.0

    def _describe(self, params: tuple) -> None:
        """New parameters: their describers (kept across resets)."""
        self._describers = Describers(params)

    def impedances(self, amplitudes, frequency: float, step: float | None = None,
                   bed_steps: int | None = None) -> np.ndarray:
        out = self.step(self._instant, 1e-3, amplitudes, frequency)
        self._instant += 1e-3
        return self._describers.impedances(out[:, 2] + out[:, 3], amplitudes, frequency,
                                           step, bed_steps)


class SharedBank(Closing):
    """One backend's bank of damper instances, opened once and re-initialised (fmi2Reset,
    then the new parameters: a run that starts at t = 0) for each use.

    Parameters
    ----------
    opener : callable
        (params, frequency) -> a new bank.
    """

    def __init__(self, opener):
        self._open = opener
        self._bank, self._params = None, None
        self.owner = None

    def lease(self, params: tuple, frequency: float, owner=None) -> DamperBank:
        """The bank with ``params`` (one DamperParameters per hole), every damper at its
        initial state with the ``frequency`` input at ``frequency`` [Hz]. The same
        instances each time (new ones only for another number of holes); ``owner``
        records who configured them last. Do not close it: this object does."""
        params = tuple(params)
        if self._bank is not None and len(params) != len(self._params):
            self._bank.close()
            self._bank = None
        if self._bank is None:
            self._bank = self._open(params, frequency)
        elif params != self._params:
            self._bank.reconfigure(params, frequency)
        else:
            self._bank.reset(frequency)
        self._params, self.owner = params, owner
        return self._bank

    def close(self) -> None:
        if self._bank is not None:
            self._bank.close()
            self._bank = None
