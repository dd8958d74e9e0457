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

A bouncing bed (``bed_model = 1``), and a table (``bed_model = 2``, whose force
has the inertial part -m_eff a_w), is *force-coupled* in every scheme: while
it rests its force is inertial, -m_p a_w, not a dashpot's -c v, so no
damping coefficient can carry it; its step force enters the step as a load
held over it (its damping outputs are diagnostics). Held explicitly this
inertial force is stable while the bed's mass is below the structure's
effective mass at the hole (as for the rig: 6.4 g on elements of 41 g); the
monolithic reference iterates it with the wall's velocity linear over the
step.

The bottom and wall shares (eq 22) are applied each at its own boundary of
the hole (``split``); in the 1-D beam both boundaries are the hole's centre,
so the split result equals the unsplit one to round-off.
"""

from __future__ import annotations

import math

import numpy as np

from beam_host.case import COUPLINGS
from beam_host.dampers.bank import TrialBank

__all__ = ["COUPLINGS", "CouplingError", "CouplingUnstable", "HoleLoads", "Undamped",
           "Explicit", "Implicit", "Monolithic", "PassivityMonitor", "make_coupling"]


#: What a divergence message suggests: for dashpots held explicitly, and for beds.
DASHPOT_HINT = "use --coupling implicit or a smaller --step"
BED_HINT = ("a bouncing bed's force is inertial and held over the step, which diverges when a "
            "bed outweighs the structure's moving mass at its hole, whatever the step; use "
            "lighter beds (smaller holes or packing) or bed_model = 0")


class CouplingError(RuntimeError):
    """A coupling step that cannot be completed (the monolithic reference did not converge)."""


class CouplingUnstable(CouplingError):
    """The explicit coupling diverged (detected by the passivity monitor)."""


class HoleLoads:
    """Where the dampers' bottom and wall outputs act: each share at its own
    column of ``P`` (split) or their sum at the hole (unsplit). Holes marked
    ``force_coupled`` contribute no coefficient, only their force."""

    def __init__(self, holes: np.ndarray, split: bool, force_coupled=None):
        self.holes = holes
        self.split = split
        self.P = np.hstack([holes, holes]) if split else holes
        mask = np.zeros(holes.shape[1], dtype=bool) if force_coupled is None \
            else np.asarray(force_coupled, dtype=bool)
        self.beds = mask if mask.any() else None      # None: every hole is a dashpot
        self.dashpot = (~mask).astype(float)

    def coefficients(self, out) -> np.ndarray:
        """Damping coefficients per column of P [N.s/m] (0 for force-coupled holes)."""
        c = np.concatenate([out[:, 2], out[:, 3]]) if self.split else out[:, 2] + out[:, 3]
        if self.beds is not None:
            c = c * (np.concatenate([self.dashpot, self.dashpot]) if self.split
                     else self.dashpot)
        return c

    def force(self, out) -> np.ndarray:
        """The dampers' nodal force vector [N]."""
        H = self.holes
        if self.split:
            return H @ out[:, 0] + H @ out[:, 1]
        return H @ (out[:, 0] + out[:, 1])

    def bed_force(self, out) -> np.ndarray | None:
        """The force-coupled holes' nodal force vector [N] (None without any)."""
        if self.beds is None:
            return None
        return self.holes @ ((out[:, 0] + out[:, 1]) * self.beds)

    def dashpot_force(self, out) -> np.ndarray:
        """The dashpots' nodal force vector [N] (the passive part of :meth:`force`)."""
        if self.beds is None:
            return self.force(out)
        return self.holes @ ((out[:, 0] + out[:, 1]) * self.dashpot)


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

    @property
    def hint(self) -> str:
        return DASHPOT_HINT if self.loads.beds is None else BED_HINT

    def __init__(self, bank, loads: HoleLoads):
        self.bank, self.loads = bank, loads

    def step(self, integ, u, v, a, F, F_prev, t, h, f_in):
        out = self.bank.step(t, h, self.loads.holes.T @ v, f_in)
        fd = self.loads.force(out)
        u1, v1, a1 = integ.step(u, v, a, F + fd, F_prev=F_prev + fd)
        # passive (dashpot) forces only: a bed's inertial force does work both ways
        return u1, v1, a1, fd if self.loads.beds is None else self.loads.dashpot_force(out)


class Implicit:
    """The damping coefficients of step n act on v(t_n+1) inside the step; a
    force-coupled hole's force is held over it."""

    hint = BED_HINT

    def __init__(self, bank, loads: HoleLoads):
        self.bank, self.loads = bank, loads
        self.implicit_columns = loads.P
        self.monitored = loads.beds is not None    # the held bed forces are explicit

    def step(self, integ, u, v, a, F, F_prev, t, h, f_in):
        out = self.bank.step(t, h, self.loads.holes.T @ v, f_in)
        fb = self.loads.bed_force(out)
        if fb is None:
            return (*integ.step(u, v, a, F, self.loads.coefficients(out), F_prev), None)
        u1, v1, a1 = integ.step(u, v, a, F + fb, self.loads.coefficients(out), F_prev + fb)
        return u1, v1, a1, np.zeros_like(fb)


class Monolithic:
    """The reference: dampers evaluated at the new state, iterated to convergence.

    The fixed point c = c(v(t_n+1; c)) (and a bed's force, with the wall's
    velocity linear from v(t_n) to v(t_n+1)) is iterated until the largest
    change of a coefficient is below ``RTOL`` of the largest coefficient, and
    of a bed force below its round-off: the force is -m (u(t+h) - u(t)) / h, a
    difference of velocities over h, and an impact's time is a root of a
    quadratic, whose round-off near a grazing (double) root is sqrt(eps)
    relative; the tolerance is the larger of sqrt(eps) and 100 eps / (w h).
    Then the step is taken with it and the dampers' state is committed with
    the converged velocity.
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

    def _evaluate(self, t, h, v, v1, f_in) -> tuple:
        H = self.loads.holes
        starts = None if self.loads.beds is None else H.T @ v
        out = self.bank.trial(t, h, H.T @ v1, f_in, starts)
        return self.loads.coefficients(out), self.loads.bed_force(out)

    @staticmethod
    def _changed(new, old) -> float:
        """The change relative to the larger of new's largest entry and a floor."""
        if new is None:
            return 0.0
        return np.max(np.abs(new - old)) / max(np.max(np.abs(new)), 1e-300)

    def step(self, integ, u, v, a, F, F_prev, t, h, f_in):
        c, fb = self._evaluate(t, h, v, v, f_in)
        zero = np.zeros_like(F)
        eps = np.finfo(float).eps
        force_tol = max(math.sqrt(eps), 100.0 * eps / min(2.0 * math.pi * f_in * h, 1.0))
        for _ in range(self.MAX_ITERATIONS):
            held = zero if fb is None else fb
            u1, v1, a1 = integ.step(u, v, a, F + held, c, F_prev + held)
            c_new, fb_new = self._evaluate(t, h, v, v1, f_in)
            change = max(self._changed(c_new, c) / self.RTOL,
                         self._changed(fb_new, fb) / force_tol)
            c, fb = c_new, fb_new
            if change <= 1.0:
                break
        else:
            raise CouplingError(
                f"monolithic reference: the damper outputs did not converge in "
                f"{self.MAX_ITERATIONS} iterations at t = {t:.6g} s (last change "
                f"{change:.3g} times the tolerance); use a smaller step")
        held = zero if fb is None else fb
        u1, v1, a1 = integ.step(u, v, a, F + held, c, F_prev + held)
        H = self.loads.holes
        self.bank.step(t, h, H.T @ v1, f_in, None if self.loads.beds is None else H.T @ v)
        return u1, v1, a1, None


def make_coupling(name: str, bank, split: bool, holes: np.ndarray):
    """The coupling object for ``name`` ("implicit", "explicit", "monolithic")."""
    if name not in COUPLINGS:
        raise ValueError(f"coupling {name!r}: one of {', '.join(COUPLINGS)}")
    if bank is None:
        return Undamped()
    loads = HoleLoads(holes, split, getattr(bank, "force_coupled", None))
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
    def __init__(self, initial_energy: float, hint: str = None):
        self.budget = initial_energy
        self.damper_work = 0.0
        self.hint = hint or DASHPOT_HINT

    def add_work(self, external: float, damper: float) -> None:
        """One step's ``external`` work and the dampers' work on the structure,
        ``damper`` [J]."""
        self.budget += abs(external)
        self.damper_work += damper

    def check(self, k: int, last: int, energy, t_next: float, h: float) -> None:
        """At the end of a window (or the run), the two conditions; ``energy()``
        is the structure's current energy [J], ``t_next`` the window's end and
        ``h`` the step [s]."""
        if not (k % self.WINDOW == self.WINDOW - 1 or k == last):
            return
        e = energy()
        if not (math.isfinite(e) and e <= self.GROWTH * self.budget + 1e-15) \
                or self.damper_work > self.WORK_TOLERANCE * self.budget:
            raise CouplingUnstable(
                f"the coupling is unstable at t = {t_next:.6g} s with step "
                f"h = {h:g} s (the dampers fed energy into the beam); {self.hint}")
        self.damper_work = 0.0
