"""The contract between the co-simulation master and the dampers of all holes.

A bank steps every hole's damper over [t, t+h] with the hole velocities at t
and returns, per hole, the outputs :data:`STEP_OUTPUTS` (bottom and wall
forces [N], bottom and wall damping coefficients [N.s/m]). Two backends
implement it: :class:`beam_host.dampers.inprocess.InProcessBank` (the damper model
called directly) and :class:`beam_host.dampers.fmu_backend.FmuBank` (the FMU through
fmpy); for the same inputs they give the same numbers.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["DamperError", "STEP_OUTPUTS", "DamperBank", "TrialBank"]

#: Outputs read every communication step, in this order.
STEP_OUTPUTS = ("force_bottom", "force_lateral", "damping_bottom", "damping_lateral")


class DamperError(RuntimeError):
    """A damper rejected its parameters or a step; the message says which and why."""


@runtime_checkable
class DamperBank(Protocol):
    """The dampers of all holes, whatever the backend.

    Attributes
    ----------
    particle_masses : ndarray (holes,)
        Each hole's powder mass [kg], as the damper reports it (``particle_mass``).
    rigid_masses : ndarray (holes,)
        The mass the structure carries rigidly at each hole (``rigid_mass``):
        the powder with the paper's model, 0 with the bouncing bed.
    force_coupled : ndarray (holes,) of bool
        Holes whose damper is coupled by its force only (the bouncing bed: its
        damping outputs are diagnostics).
    """

    particle_masses: np.ndarray
    rigid_masses: np.ndarray
    force_coupled: np.ndarray

    def reset(self, frequency: float) -> None:
        """Every damper back to its initial state, the ``frequency`` input at ``frequency``."""

    def step(self, t: float, h: float, velocities, frequency: float) -> np.ndarray:
        """Step every damper over [t, t+h]; (holes, len(STEP_OUTPUTS)) outputs."""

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
        ``velocities`` over the step (the monolithic reference)."""
