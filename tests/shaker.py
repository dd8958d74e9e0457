"""A synthetic shaker test made by the project's own damper model, independent of
the reduction in :mod:`damper_fmu.shaker.measured`.

The damper core (``bed_model = 1``, the bouncing bed, as the FMU steps it) is
driven by the wall velocity v = V sin(ωt), 256 steps a period, from rest; its
step force F_k (the powder's mean force on the wall over step k) is sampled at
the step's middle. The shaker's force on a container of mass ``container`` is
then Newton's m_c a = F_shaker + F_powder, so F_shaker = m_c a − F_k, with the
exact wall acceleration a = V ω cos(ωt) at the same instant; a Gaussian noise
``noise_db`` below the force's RMS is added to the force and the acceleration.
What the reduction must recover is the model's own: c from the energy the core
dissipates over the recorded cycles (E_cycle = π c V²/ω), m_eff from the bed's
describing function (:func:`damper_fmu.component.bed.describing_function`).
"""

from __future__ import annotations

import math

import numpy as np

from damper_fmu.component.bed import describing_function
from damper_fmu.component.dynamics import make_core
from damper_fmu.component.model import DamperParameters

#: Steps a period, periods before the record, periods recorded.
STEPS, SETTLE, PERIODS = 256, 6, 24


def dwell(p: DamperParameters, frequency: float, amplitude: float, container: float,
          noise_db: float = 60.0, seed: int = 0, powder: bool = True) -> tuple:
    """(t [s], force [N], acceleration [m/s²], c_energy [N·s/m]) of one dwell at
    ``frequency`` [Hz] and velocity amplitude ``amplitude`` [m/s]; ``powder=False``
    is the empty container. The first SETTLE periods are in the record (a
    settling time for the reduction to skip)."""
    w = 2.0 * math.pi * frequency
    h = 1.0 / (frequency * STEPS)
    n = (SETTLE + PERIODS) * STEPS
    force_powder = np.zeros(n)
    energy = []
    if powder:
        core = make_core(p, frequency)
        for k in range(n):
            core.step(k * h, h, amplitude * math.sin(w * k * h), frequency)
            force_powder[k] = core.outputs.force
            if k + 1 in (SETTLE * STEPS, n):
                energy.append(core.outputs.energy)
    t = (np.arange(n) + 0.5) * h
    a = amplitude * w * np.cos(w * t)
    force = container * a - force_powder
    rng = np.random.default_rng(seed)
    scale = 10.0 ** (-noise_db / 20.0)
    force = force + rng.normal(0.0, scale * np.sqrt(np.mean(force ** 2)), n)
    a = a + rng.normal(0.0, scale * np.sqrt(np.mean(a ** 2)), n)
    c = (energy[1] - energy[0]) / PERIODS * w / (math.pi * amplitude ** 2) if powder else 0.0
    return t, force, a, c


def added_mass(p: DamperParameters, frequency: float, amplitude: float) -> float:
    """m_eff = −Im D / ω of the bed's describing function [kg]."""
    return -describing_function(p, amplitude, frequency).imag / (2.0 * math.pi * frequency)


def write_csv(path, t, force, a, frequency: float | None = None) -> None:
    lines = [f"# frequency: {frequency!r}"] if frequency is not None else []
    lines.append("time,force,acceleration")
    lines += [f"{x!r},{y!r},{z!r}" for x, y, z in zip(np.asarray(t, float).tolist(),
                                                      np.asarray(force, float).tolist(),
                                                      np.asarray(a, float).tolist())]
    path.write_text("\n".join(lines) + "\n")
