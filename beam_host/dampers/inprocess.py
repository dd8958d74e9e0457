"""The ``inprocess`` damper backend: one core of the damper component per hole.

The same code the FMU runs, called directly: the yardstick that shows the
FMU layer adds no error, and the only backend with :meth:`InProcessBank.trial`
(for the monolithic reference).
"""

from __future__ import annotations

import numpy as np

from damper_fmu.tools.closing import Closing
from damper_fmu.component import ParameterError, StepRejected, make_core

from beam_host.dampers.bank import STEP_OUTPUTS, DamperError, Impedances

__all__ = ["InProcessBank"]


def _row(o) -> tuple:
    return o.force_bottom, o.force_lateral, o.damping_bottom, o.damping_lateral


class InProcessBank(Impedances, Closing):
    """The dampers of all holes as the damper component's cores (implements
    :class:`beam_host.dampers.bank.TrialBank`).

    Parameters
    ----------
    params : tuple of DamperParameters
        Each hole's parameters.
    frequency : float
        Initial value of the ``frequency`` input [Hz].
    """

    def __init__(self, params: tuple, frequency: float):
        self.reconfigure(params, frequency)

    def reset(self, frequency: float) -> None:
        """Every damper back to its initial state.

        Parameters
        ----------
        frequency : float
            The frequency input [Hz].
        """
        try:
            self.cores = [make_core(p, frequency) for p in self.params]
        except (ParameterError, ValueError) as err:       # a table made for another hole
            raise DamperError(str(err)) from None
        self.particle_masses = np.array([c.particle_mass for c in self.cores])
        self.rigid_masses = np.array([c.rigid_mass for c in self.cores])
        self.force_coupled = np.array([p.bed_model in (1, 2) for p in self.params], dtype=bool)
        self._instant = 0.0

    def reconfigure(self, params: tuple, frequency: float) -> None:
        """New parameters for every damper (the same holes), from their initial state.

        Parameters
        ----------
        params : tuple
            One DamperParameters per hole.
        frequency : float
            The frequency input [Hz].
        """
        self.params = tuple(params)
        self._describe(self.params)
        self.reset(frequency)

    def _outputs(self, t, h, velocities, frequency, commit: bool, starts=None) -> np.ndarray:
        rows = []
        for j, core in enumerate(self.cores):
            run = core.step if commit else core.trial
            start = None if starts is None else float(starts[j])
            try:
                rows.append(_row(run(t, h, float(velocities[j]), frequency, start)))
            except StepRejected as err:
                raise DamperError(f"hole {j + 1}: {err}") from None
        return np.array(rows).reshape(len(self.cores), len(STEP_OUTPUTS))

    def step(self, t: float, h: float, velocities, frequency: float,
             start_velocities=None) -> np.ndarray:
        return self._outputs(t, h, velocities, frequency, True, start_velocities)

    def trial(self, t: float, h: float, velocities, frequency: float,
              start_velocities=None) -> np.ndarray:
        """Like :meth:`step` without changing any state (monolithic iterations).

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
        return self._outputs(t, h, velocities, frequency, False, start_velocities)

    def energies(self) -> np.ndarray:
        return np.array([c.outputs.energy for c in self.cores])

    def close(self) -> None:
        pass
