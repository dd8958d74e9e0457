"""Generalized-alpha (Chung-Hulbert) integration of M a + C v + K u = F.

With rho_inf = 1 it is Newmark's average-acceleration rule (beta = 1/4,
gamma = 1/2): unconditionally stable, second order, no numerical damping.
Its only error on an undamped mode of circular frequency w is a phase
error: one step rotates the mode by exactly Omega h = 2 atan(w h / 2)
instead of w h (:func:`discrete_phase`). With rho_inf < 1 the rule stays
second order but damps the highest modes (spectral radius rho_inf as
w h -> infinity), so that the stiff modes of a fine FE mesh that a release
or a point force excites do not ring at the Nyquist frequency; the low
modes are damped only at O((w h)^3).

Equation at t_n+1-alpha: M a_{n+1-am} + C v_{n+1-af} + K u_{n+1-af} = F_{n+1-af},
x_{n+1-a} = (1-a) x_n+1 + a x_n, with Newmark's update of u, v, a.
The effective matrix is factorised once per step size. Point dampers at
p_j with coefficients c_j that change every step (implicit coupling) add a
low-rank term, handled by the Woodbury identity: nothing is refactorised
per step.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

__all__ = ["GeneralizedAlpha", "discrete_phase", "alpha_parameters", "steady_state_symbols",
           "period_steps"]


def discrete_phase(omega: float, h: float) -> float:
    """Phase [rad] that one average-acceleration step gives an undamped mode.

    Parameters
    ----------
    omega : float
        ω [rad/s].
    h : float
        The step [s].
    """
    return 2.0 * math.atan(omega * h / 2.0)


def alpha_parameters(rho_inf: float) -> tuple:
    """(alpha_m, alpha_f, beta, gamma) of generalized-alpha for rho_inf in [0, 1]."""
    if not 0.0 <= rho_inf <= 1.0:
        raise ValueError(f"rho_inf = {rho_inf!r}: must be in [0, 1]")
    am = (2.0 * rho_inf - 1.0) / (rho_inf + 1.0)
    af = rho_inf / (rho_inf + 1.0)
    gamma = 0.5 - am + af
    beta = 0.25 * (1.0 - am + af) ** 2
    return am, af, beta, gamma


def period_steps(frequency: float, step: float, min_steps: int) -> tuple:
    """(N, h): N = max(ceil(T / step), min_steps) steps of h = T / N per period T = 1/f.

    Parameters
    ----------
    frequency : float
        f [Hz].
    step : float
        The longest step allowed [s].
    min_steps : int
        The fewest steps a period [-].
    """
    T = 1.0 / frequency
    n = max(int(math.ceil(T / step - 1e-9)), int(min_steps))
    return n, T / n


def steady_state_symbols(omega: float, h: float, rho_inf: float) -> tuple:
    """(k_m, s_v, s_a): the periodic steady state of the scheme under a sinusoid.

    Driven by F_n = Re(F z^n), z = exp(i omega h), generalized-alpha has the
    particular solution u_n = Re(U z^n), v_n = Re(s_v U z^n),
    a_n = Re(s_a U z^n), where U solves

        (K + k_m M + s_v C) U = F.

    From Newmark's updates, (z - 1) v = h ((1 - gamma) + gamma z) a and
    (z - 1) u = h v + h^2 ((1/2 - beta) + beta z) a; the balance at
    t_n+1-alpha weighs M by (1 - alpha_m) z + alpha_m and C, K, F by
    (1 - alpha_f) z + alpha_f. As omega h -> 0, s_v -> i omega and
    k_m -> -omega^2 (the continuous harmonic response) with relative errors
    O((omega h)^2); s_a -> -omega^2 exp(-i (gamma - 1/2) omega h): the
    scheme's acceleration is the second-order one at t_n - (gamma - 1/2) h,
    so |s_a| errs at second order and its phase at first (none for
    rho_inf = 1). An endless dwell converges to this state, so it is the
    stepped sine's steady state for this very discretisation.

    Parameters
    ----------
    omega : float
        ω [rad/s].
    h : float
        The step [s].
    rho_inf : float
        ρ∞ [-].
    """
    am, af, beta, gamma = alpha_parameters(rho_inf)
    z = complex(math.cos(omega * h), math.sin(omega * h))
    r = (z - 1.0) / (h * ((1.0 - gamma) + gamma * z))                # a = r v
    s_v = (z - 1.0) / (h + h * h * ((0.5 - beta) + beta * z) * r)    # v = s_v u
    s_a = r * s_v
    k_m = s_a * ((1.0 - am) * z + am) / ((1.0 - af) * z + af)
    return k_m, s_v, s_a


class GeneralizedAlpha:
    """One generalized-alpha step for fixed M, C, K and step h (rho_inf = 1: Newmark's
    average acceleration).

    Parameters
    ----------
    M, C, K : ndarray (n, n)
    h : float
        Time step [s].
    P : ndarray (n, m), optional
        Attachment vectors of point dampers as columns.
    rho_inf : float
        High-frequency spectral radius; 1 is average-acceleration Newmark.
    """

    def __init__(self, M, C, K, h, P=None, rho_inf: float = 1.0):
        self.M, self.C, self.K, self.h = M, C, K, h
        am, af, beta, gamma = alpha_parameters(rho_inf)
        self.am, self.af = am, af
        self.a0 = 1.0 / (beta * h * h)
        self.a1 = gamma / (beta * h)
        self.a2 = 1.0 / (beta * h)
        self.a3 = 1.0 / (2.0 * beta) - 1.0
        self.a4 = gamma / beta - 1.0
        self.a5 = h * (gamma / (2.0 * beta) - 1.0)
        self.gamma = gamma
        self.cd = (1.0 - af) * self.a1          # weight of C in the effective matrix
        self.factor = scipy.linalg.cho_factor(
            (1.0 - am) * self.a0 * M + self.cd * C + (1.0 - af) * K)
        # the step's solve: LAPACK's potrs on the factor, as cho_solve calls it, without
        # cho_solve's checks of its arguments (they cost more than the solve)
        self._potrs = scipy.linalg.get_lapack_funcs("potrs", (self.factor[0],))
        self._gesv = scipy.linalg.get_lapack_funcs("gesv", (self.factor[0],))   # LAPACK's, as
        # numpy.linalg.solve calls it (the same digits), for the m x m Woodbury system
        self.P = P
        if P is not None:
            self.Z = scipy.linalg.cho_solve(self.factor, P)      # K_eff^-1 P
            self.PtZ = P.T @ self.Z

    def initial_acceleration(self, u, v, F):
        """a0 from M a = F - C v - K u."""
        return scipy.linalg.solve(self.M, F - self.C @ v - self.K @ u, assume_a="sym")

    def step(self, u, v, a, F, c=None, F_prev=None):
        """(u, v, a) at t + h.

        Parameters
        ----------
        F : ndarray (n,)
            External forces at t + h (explicitly coupled damper forces
            included, held over the step).
        F_prev : ndarray (n,), optional
            External forces at t (needed when rho_inf < 1; default F).
        c : ndarray (m,), optional
            Damping coefficients [N.s/m] of the point dampers P for this
            step, acting like C (implicitly).
        """
        am, af = self.am, self.af
        ru = self.a1 * u + self.a4 * v + self.a5 * a        # v_n+1 = a1 u_n+1 - ru
        rm = self.a0 * u + self.a2 * v + self.a3 * a        # a_n+1 = a0 u_n+1 - rm
        rc = (1.0 - af) * ru - af * v
        load = F if (af == 0.0 or F_prev is None) else (1.0 - af) * F + af * F_prev
        rhs = load + self.M @ ((1.0 - am) * rm - am * a) + self.C @ rc - af * (self.K @ u)
        if c is not None:
            rhs = rhs + self.P @ (c * (self.P.T @ rc))
        y, info = self._potrs(self.factor[0], rhs, lower=self.factor[1])
        if info != 0:
            raise ValueError(f"potrs: illegal argument {-info}")
        if c is not None:
            # (K_eff + cd P diag(c) P^T)^-1 rhs by Woodbury, valid for c = 0 too
            dc = self.cd * c
            small = np.eye(len(c)) + dc[:, None] * self.PtZ
            _, _, q, info = self._gesv(small, dc * (self.P.T @ y))
            if info > 0:
                raise np.linalg.LinAlgError("singular Woodbury system of the dampers")
            y = y - self.Z @ q
        a_new = self.a0 * y - rm
        v_new = v + self.h * ((1.0 - self.gamma) * a + self.gamma * a_new)
        return y, v_new, a_new
