"""The ``fmu`` damper backend: one instance of the damper FMU per hole, through fmpy.

Built on :class:`damper_fmu.importer.fmi.FmuInstance` (variables by name, the FMI
lifecycle, always freed); the per-step path is its :meth:`fast_io`, one
fmi2SetReal, fmi2DoStep and fmi2GetReal per instance on arrays built once. The
parameters cross into the FMU here, as its variables.
"""

from __future__ import annotations

from dataclasses import asdict

import numpy as np

from damper_fmu.tools.closing import Closing
from damper_fmu.importer.fmi import ExtractedFmu, FmuError, FmuInstance

from beam_host.dampers.bank import STEP_OUTPUTS, DamperError, Impedances

__all__ = ["FmuBank"]

#: Variables the bank needs besides the parameters.
_NEEDED = ("velocity", "frequency", "particle_mass", "rigid_mass", "energy") + STEP_OUTPUTS


class FmuBank(Impedances, Closing):
    """The dampers of all holes as instances of one FMU (implements
    :class:`beam_host.dampers.bank.DamperBank`).

    Parameters
    ----------
    fmu : Path or ExtractedFmu
        The ParticleDamper FMU, or one unzipped already (then left open on
        :meth:`close`: its owner removes it).
    params : tuple of DamperParameters
        Each hole's parameters.
    frequency : float
        Initial value of the ``frequency`` input [Hz].
    """

    def __init__(self, fmu, params: tuple, frequency: float):
        self._instances, self._io, self._log = [], [], []
        self.params = tuple(params)
        self._fmu, self._owns_fmu = None, not isinstance(fmu, ExtractedFmu)
        try:
            self._fmu = ExtractedFmu(fmu) if self._owns_fmu else fmu
            missing = [n for n in _NEEDED if n not in self._fmu.variables]
            if missing:
                raise DamperError(f"{fmu}: the FMU has no variable {', '.join(missing)}")
            for j in range(len(self.params)):
                inst = FmuInstance(self._fmu, f"hole{j + 1}", self._log)
                self._instances.append(inst)
                self._io.append(inst.fast_io(("velocity", "frequency"), STEP_OUTPUTS))
            self._configured(frequency, fresh=True)
        except FmuError as err:
            self.close()
            raise DamperError(str(err)) from None
        except BaseException:
            self.close()
            raise

    def reset(self, frequency: float, fresh: bool = False) -> None:
        """fmi2Reset every instance (unless ``fresh``) and initialise it again
        with the same parameters, for a run that starts at t = 0.

        Parameters
        ----------
        frequency : float
            The frequency input [Hz].
        """
        for inst, p in zip(self._instances, self.params):
            if not fresh:
                inst.reset()
            try:
                inst.initialize(0.0, frequency=float(frequency), **asdict(p))
            except FmuError as err:
                raise DamperError(str(err)) from None
        self._instant = 0.0

    def reconfigure(self, params: tuple, frequency: float) -> None:
        """New parameters for every instance (the same holes): fmi2Reset and
        initialise again with them.

        Parameters
        ----------
        params : tuple
            One DamperParameters per hole.
        frequency : float
            The frequency input [Hz].
        """
        if len(params) != len(self._instances):
            raise ValueError(f"{len(params)} parameter sets for {len(self._instances)} "
                             "instances")
        self.params = tuple(params)
        self._configured(frequency)

    def _configured(self, frequency: float, fresh: bool = False) -> None:
        self.reset(frequency, fresh)
        self._describe(self.params)
        self.particle_masses = np.array([i.get("particle_mass")[0] for i in self._instances])
        self.rigid_masses = np.array([i.get("rigid_mass")[0] for i in self._instances])
        self.force_coupled = np.array([p.bed_model in (1, 2) for p in self.params], dtype=bool)

    def step(self, t: float, h: float, velocities, frequency: float) -> np.ndarray:
        """One doStep of every instance: set velocity and frequency, step, read.

        Parameters
        ----------
        t, h : float
            The step's start and length [s].
        velocities : sequence of float
            The holes' velocities [m/s].
        frequency : float
            The frequency input [Hz].
        """
        out = np.empty((len(self._instances), len(STEP_OUTPUTS)))
        values = [0.0, float(frequency)]
        for j, io in enumerate(self._io):
            values[0] = velocities[j]
            try:
                out[j] = io(values, t, h)
            except FmuError as err:
                raise DamperError(str(err)) from None
        return out

    def energies(self) -> np.ndarray:
        return np.array([i.get("energy")[0] for i in self._instances])

    def close(self) -> None:
        """Terminate and free every instance, remove the extracted FMU. Idempotent."""
        for inst in self._instances:
            inst.close()
        self._instances, self._io = [], []
        if self._fmu is not None and self._owns_fmu:
            self._fmu.close()
        self._fmu = None
