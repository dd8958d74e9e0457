"""The exact modal step: Structure.fmu's model (:class:`ExactModal`, the reduced
structure's state advanced by exp(G h) for forces held over the step) and its
co-simulation loop with the dampers (:func:`exact_loop`): explicit (each damper's
force of this step held over it) or Jacobi (the last step's)."""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from beam_host.structures.modal_step import ModalModel

__all__ = ["ExactModal", "exact_loop"]


class ExactModal:
    """Structure.fmu's model with numpy's products and scipy's exp(G h).

    Parameters
    ----------
    data : dict
        :func:`beam_host.interop.structure_fmu.modal_data` (what the FMU carries).
    masses : sequence of float (holes,)
        The rigid masses at the holes [kg].
    """

    def __init__(self, data: dict, masses):
        self.model = m = ModalModel(data["omega2"], data["damping"], data["holes"],
                                    data["points"], data["excitation"], list(masses))
        self.r = m.r
        self.x = np.zeros(2 * m.r)
        self._vel = np.array(m.holes)
        self._acc = np.array(m.acceleration_rows)
        self._steps = {}

    def transition(self, h: float, omega: float) -> np.ndarray:
        """The first 2r rows of exp(D G D⁻¹ h) (the FMU's, by scipy).

        Parameters
        ----------
        h : float
            The step [s].
        omega : float
            The excitation's ω [rad/s].
        """
        key = (h, omega)
        if key not in self._steps:
            G = np.array(self.model.balanced_generator(omega))
            self._steps[key] = np.ascontiguousarray(scipy.linalg.expm(G * h)[:2 * self.r])
        return self._steps[key]

    def step(self, t: float, h: float, forces, amplitude: float, frequency: float) -> None:
        """From t to t + h with ``forces`` [N] held at the holes and A sin(2πf t).

        Parameters
        ----------
        t, h : float
            The step's start and length [s].
        forces : sequence of float
            The holes' forces [N].
        amplitude : float
            A [N].
        frequency : float
            f [Hz].
        """
        w = 2.0 * math.pi * frequency
        x = np.concatenate([self.x, forces, [0.0, amplitude * math.sin(w * t),
                                             amplitude * math.cos(w * t)]])
        self.x = self.transition(h, w) @ x

    def hole_velocities(self) -> np.ndarray:
        return self._vel @ self.x[self.r:]

    def point_accelerations(self, forces, excitation: float) -> np.ndarray:
        return self._acc @ np.concatenate([self.x, forces, [excitation]])


def exact_loop(model: ExactModal, bank, amplitude: float, frequency: float, n: int, h: float,
               coupling: str) -> tuple:
    """(acceleration, hole velocity, damper force), each (n+1, ·): ``model`` and
    ``bank`` from rest, n steps of h, ``coupling`` "explicit" or "jacobi"
    (module docstring), under ``amplitude`` sin(2π ``frequency`` t) [N].

    Parameters
    ----------
    h : float
        The step [s].
    """
    w = 2.0 * math.pi * frequency
    nh = len(model.model.holes)
    acc = np.empty((n + 1, len(model.model.points)))
    hv, fd = np.empty((n + 1, nh)), np.zeros((n + 1, nh))
    held = np.zeros(nh)
    hv[0], acc[0] = model.hole_velocities(), model.point_accelerations(held, 0.0)
    jacobi = coupling == "jacobi"
    for k in range(n):
        t = k * h
        out = bank.step(t, h, hv[k], frequency)
        force = out[:, 0] + out[:, 1]
        if not jacobi:
            held = force
        model.step(t, h, held, amplitude, frequency)
        acc[k + 1] = model.point_accelerations(held, amplitude * math.sin(w * (t + h)))
        hv[k + 1], fd[k + 1] = model.hole_velocities(), force
        held = force
    return acc, hv, fd
