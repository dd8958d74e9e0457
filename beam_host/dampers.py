"""The dampers of all holes behind one interface, whatever the backend.

A bank steps every hole's damper over [t, t+h] with the hole velocities at t
and returns, per hole, (force_bottom, force_lateral, damping_bottom,
damping_lateral); ``reset`` puts every damper back to its initial state.
``inprocess`` calls :class:`damper_fmu.DamperCore` directly; ``fmu`` drives
the built FMU through fmpy (``fmu_backend``).
For the same inputs both give the same numbers.
"""

from __future__ import annotations

import numpy as np

from damper_fmu.dynamics import DamperCore, StepRejected
from damper_fmu.model import DamperParameters, ParameterError

__all__ = ["DamperError", "STEP_OUTPUTS", "InProcessBank", "open_bank"]

#: Outputs read every communication step, in this order.
STEP_OUTPUTS = ("force_bottom", "force_lateral", "damping_bottom", "damping_lateral")


class DamperError(RuntimeError):
    """A damper rejected its parameters or a step; the message says which and why."""


class InProcessBank:
    """One :class:`DamperCore` per hole."""

    def __init__(self, parameter_sets: list, frequency: float):
        try:
            self._params = [DamperParameters(**p) for p in parameter_sets]
        except ParameterError as err:
            raise DamperError(str(err)) from None
        self.reset(frequency)
        self.particle_masses = np.array([c.particle_mass for c in self.cores])

    def reset(self, frequency: float, start: float = 0.0) -> None:
        """Every damper back to its initial state (``start`` [s] is not needed)."""
        self.cores = [DamperCore(p, frequency) for p in self._params]

    @staticmethod
    def _row(o) -> tuple:
        return o.force_bottom, o.force_lateral, o.damping_bottom, o.damping_lateral

    def step(self, t: float, h: float, velocities, frequency: float) -> np.ndarray:
        rows = []
        for j, core in enumerate(self.cores):
            try:
                rows.append(self._row(core.step(t, h, float(velocities[j]), frequency)))
            except StepRejected as err:
                raise DamperError(f"hole {j + 1}: {err}") from None
        return np.array(rows).reshape(len(self.cores), len(STEP_OUTPUTS))

    def trial(self, t: float, h: float, velocities, frequency: float) -> np.ndarray:
        """Like :meth:`step` without changing any state (monolithic iterations)."""
        return np.array([self._row(core.trial(t, h, float(velocities[j]), frequency))
                         for j, core in enumerate(self.cores)]
                        ).reshape(len(self.cores), len(STEP_OUTPUTS))

    def energies(self) -> np.ndarray:
        return np.array([c.outputs.energy for c in self.cores])

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def open_bank(backend: str, parameter_sets: list, frequency: float, fmu_path=None):
    """A damper bank for ``backend`` ("fmu" or "inprocess"); close it after use."""
    if backend == "inprocess":
        return InProcessBank(parameter_sets, frequency)
    if backend == "fmu":
        from .fmu_backend import FmuBank
        from damper_fmu.fmu_file import ensure_fmu

        return FmuBank(ensure_fmu(fmu_path), parameter_sets, frequency)
    raise ValueError(f"backend {backend!r}: one of fmu, inprocess")
