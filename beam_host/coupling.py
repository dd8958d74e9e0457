"""How the dampers' outputs enter the structure's time step: one class per scheme.

Per communication step [t_n, t_n+1] every scheme hands the hole velocities
p_j . v(t_n) to the dampers and advances the structure one
generalized-alpha step with the dampers acting on it:

- :class:`Explicit`: the forces are held over the step (zero-order hold);
  first order, conditionally stable, watched by a :class:`PassivityMonitor`.
- :class:`Implicit`: the damping coefficients join the damping matrix for
  the step, so the force is -c p_j . v(t_n+1) inside the update; first
  order (the coefficients lag by one step), stable for c >= 0.
- :class:`Monolithic`: the reference. The dampers (in-process, without
  committing) are evaluated at the step's new state and the step is
  iterated until the coefficients stop changing; it raises
  :class:`CouplingError` if they do not.
- :class:`Undamped`: no dampers (the empty beam).

The bottom and wall shares (eq 22) are applied each at its own boundary of
the hole (``split``); in the 1-D beam both boundaries are the hole's centre,
so the split result equals the unsplit one to round-off.
"""

from __future__ import annotations

import math

import numpy as np

from .bank import TrialBank

__all__ = ["COUPLINGS", "CouplingError", "CouplingUnstable", "HoleLoads", "Undamped",
           "Explicit", "Implicit", "Monolithic", "PassivityMonitor", "make_coupling"]

COUPLINGS = ("implicit", "explicit", "monolithic")


class CouplingError(RuntimeError):
    """A coupling step that cannot be completed (the monolithic reference did not converge)."""


class CouplingUnstable(CouplingError):
    """The explicit coupling diverged (detected by the passivity monitor)."""


class HoleLoads:
    """Where the dampers' bottom and wall outputs act: each share at its own
    column of ``P`` (split) or their sum at the hole (unsplit)."""

    def __init__(self, holes: np.ndarray, split: bool):
        self.holes = holes
        self.split = split
        self.P = np.hstack([holes, holes]) if split else holes

    def coefficients(self, out) -> np.ndarray:
        """Damping coefficients per column of P [N.s/m]."""
        return np.concatenate([out[:, 2], out[:, 3]]) if self.split else out[:, 2] + out[:, 3]

    def force(self, out) -> np.ndarray:
        """The dampers' nodal force vector [N]."""
        H = self.holes
        if self.split:
            return H @ out[:, 0] + H @ out[:, 1]
        return H @ (out[:, 0] + out[:, 1])


class Undamped:
    """No dampers: the structure alone."""

    implicit_columns = None
    monitored = False

    def step(self, integ, u, v, a, F, F_prev, t, h, f_in):
        return (*integ.step(u, v, a, F, F_prev=F_prev), None)


class Explicit:
    """Zero-order hold of the damper forces over the step."""

    implicit_columns = None
    monitored = True

    def __init__(self, bank, loads: HoleLoads):
        self.bank, self.loads = bank, loads

    def step(self, integ, u, v, a, F, F_prev, t, h, f_in):
        fd = self.loads.force(self.bank.step(t, h, self.loads.holes.T @ v, f_in))
        return (*integ.step(u, v, a, F + fd, F_prev=F_prev + fd), fd)


class Implicit:
    """The damping coefficients of step n act on v(t_n+1) inside the step."""

    monitored = False

    def __init__(self, bank, loads: HoleLoads):
        self.bank, self.loads = bank, loads
        self.implicit_columns = loads.P

    def step(self, integ, u, v, a, F, F_prev, t, h, f_in):
        out = self.bank.step(t, h, self.loads.holes.T @ v, f_in)
        return (*integ.step(u, v, a, F, self.loads.coefficients(out), F_prev), None)


class Monolithic:
    """The reference: dampers evaluated at the new state, iterated to convergence.

    The fixed point c = c(v(t_n+1; c)) is iterated until the largest change
    of a coefficient is below ``RTOL`` of the largest coefficient (a few
    units of round-off); then the step is taken with it and the dampers'
    state is committed with the converged velocity.
    """

    monitored = False
    RTOL = 1e-14
    MAX_ITERATIONS = 100

    def __init__(self, bank, loads: HoleLoads):
        if not isinstance(bank, TrialBank):
            raise ValueError("the monolithic reference needs the inprocess backend "
                             "(a bank with trial())")
        self.bank, self.loads = bank, loads
        self.implicit_columns = loads.P

    def step(self, integ, u, v, a, F, F_prev, t, h, f_in):
        bank, loads = self.bank, self.loads
        H = loads.holes
        c = loads.coefficients(bank.trial(t, h, H.T @ v, f_in))
        for _ in range(self.MAX_ITERATIONS):
            u1, v1, a1 = integ.step(u, v, a, F, c, F_prev)
            c_new = loads.coefficients(bank.trial(t, h, H.T @ v1, f_in))
            change = np.max(np.abs(c_new - c))
            c = c_new
            if change <= self.RTOL * max(np.max(np.abs(c_new)), 1e-300):
                break
        else:
            raise CouplingError(
                f"monolithic reference: the damping coefficients did not converge in "
                f"{self.MAX_ITERATIONS} iterations at t = {t:.6g} s (last change "
                f"{change:.3g} N.s/m); use a smaller step")
        u1, v1, a1 = integ.step(u, v, a, F, c, F_prev)
        bank.step(t, h, H.T @ v1, f_in)
        return u1, v1, a1, None


def make_coupling(name: str, bank, split: bool, holes: np.ndarray):
    """The coupling object for ``name`` ("implicit", "explicit", "monolithic")."""
    if name not in COUPLINGS:
        raise ValueError(f"coupling {name!r}: one of {', '.join(COUPLINGS)}")
    if bank is None:
        return Undamped()
    loads = HoleLoads(holes, split)
    return {"implicit": Implicit, "explicit": Explicit, "monolithic": Monolithic}[name](
        bank, loads)


class PassivityMonitor:
    """Stops an explicitly coupled run whose dampers feed energy into the structure.

    Passive dampers can only take energy out. Every :data:`WINDOW` steps (and
    at the last step) two necessary conditions of passivity are checked:

    1. the structure's energy stays below :data:`GROWTH` times its budget,
       the energy it started with plus the absolute external work put in
       since (the factor leaves room for the bounded exchange of kinetic and
       strain energy within a step);
    2. the dampers' net work on the structure over the window stays below
       :data:`WORK_TOLERANCE` times the budget (round-off).

    What it guarantees: a zero-order-hold instability, which grows
    exponentially and makes the held forces do positive work, ends the run
    within one window of either condition failing, with
    :class:`CouplingUnstable`. What it does not: a run at the edge of
    stability can stay bounded and still be wrong; it is a check, not a
    proof of stability.
    """

    WINDOW = 20
    GROWTH = 1.5
    WORK_TOLERANCE = 1e-9

    def __init__(self, initial_energy: float):
        self.budget = initial_energy
        self.damper_work = 0.0

    def add_work(self, external: float, damper: float) -> None:
        """One step's external work and the dampers' work on the structure [J]."""
        self.budget += abs(external)
        self.damper_work += damper

    def check(self, k: int, last: int, energy, t_next: float, h: float) -> None:
        """At the end of a window (or the run), the two conditions; ``energy()``
        is the structure's current energy."""
        if not (k % self.WINDOW == self.WINDOW - 1 or k == last):
            return
        e = energy()
        if not (math.isfinite(e) and e <= self.GROWTH * self.budget + 1e-15) \
                or self.damper_work > self.WORK_TOLERANCE * self.budget:
            raise CouplingUnstable(
                f"explicit coupling is unstable at t = {t_next:.6g} s with step "
                f"h = {h:g} s (the dampers fed energy into the beam); "
                "use --coupling implicit or a smaller --step")
        self.damper_work = 0.0
