"""The bouncing bed (``bed_model = 1``): the powder as one rigid body in its hole.

Along the hole axis (up, away from the bottom), the wall (the structure at
the hole) moves with velocity v_w; the bed's underside is s above the hole's
bottom, 0 <= s <= H (H the headspace; no upper bound without a lid), and
moves with r = u - v_w relative to the wall (u its absolute velocity).
Gravity g acts along -axis.

Within one step [t_n, t_n + h] the wall's acceleration is constant,
a = (v_n - v_{n-1}) / h_{n-1} (the last two velocity inputs; 0 at the first
step), from the velocity input v_n. Relative to the wall the bed then feels
the constant effective gravity g_e = g + a, so everything is closed form:

- on the bottom (s = 0, r = 0) it rests while g_e >= 0 (contact force
  m g_e >= 0), against the lid (s = H) while g_e <= 0; otherwise it leaves
  with r = 0;
- in flight, s(tau) = s + r tau - g_e tau^2 / 2, a parabola: it meets the
  bottom or the lid at the first root of a quadratic (located exactly);
- an impact turns r into -e_b r and dissipates m (1 - e_b^2) r^2 / 2; an
  impact that leaves no relative velocity ends in rest (if the effective
  gravity holds the bed there). With e_b > 0 on a surface the effective
  gravity presses it against, the bounces shrink geometrically: after an
  impact leaving w, they last 2 w / (|g_e| (1 - e_b)) in all and dissipate
  m w^2 / 2; that tail is summed in closed form;
- a bed in contact at the start of a step follows the wall's velocity input
  (the input corrects the wall's extrapolated velocity by O(h^2)); a bed in
  flight keeps its velocity.

The force on the structure over the step is the bed's contact force and
impulses averaged over the step, less its static weight m g; by momentum it
is exactly F = -m (u(t_n + h) - u(t_n)) / h. A bed resting on a still wall
gives 0; below Gamma = V w / g < 1 the bed never leaves and F = -m a_w. The
dissipated energy is the sum of the impact losses.

Standard library only: this module is shipped inside the FMU.
"""

from __future__ import annotations

import cmath
import math

from .gas import GasDrag, drag, reach, segment
from .model import DamperParameters, headspace, particle_mass

__all__ = ["BOTTOM", "LID", "FLIGHT", "BedState", "BedStep", "advance", "describing_function",
           "rigid_describing_function", "gas_share"]

BOTTOM, LID, FLIGHT = "bottom", "lid", "flight"
_MAX_EVENTS = 100000
_NEVER = math.inf


class BedState:
    """Where the bed is: ``mode`` (BOTTOM, LID, FLIGHT), ``s`` [m] above the bottom,
    ``u`` its absolute velocity [m/s], ``x`` the wall's position [m] (for energies)."""

    __slots__ = ("mode", "s", "u", "x")

    def __init__(self, mode=BOTTOM, s=0.0, u=0.0, x=0.0):
        self.mode, self.s, self.u, self.x = mode, s, u, x

    def copy(self) -> "BedState":
        return BedState(self.mode, self.s, self.u, self.x)

    def energy(self, mass: float, gravity: float) -> float:
        """Kinetic and potential energy of the bed, m u^2 / 2 + m g (x + s) [J].

        Parameters
        ----------
        mass : float
            The bed's mass [kg].
        gravity : float
            g [m/s²].
        """
        return 0.5 * mass * self.u * self.u + mass * gravity * (self.x + self.s)


class BedStep:
    """What one step gave: ``loss`` (impact losses), ``gas`` (the gas's dissipation)
    and ``work`` (of the wall's forces and impulses on the bed, the gas's reaction
    included) [J], ``impacts`` (count), ``end`` the state."""

    __slots__ = ("loss", "work", "impacts", "end", "gas")

    def __init__(self, loss, work, impacts, end, gas=0.0):
        self.loss, self.work, self.impacts, self.end, self.gas = loss, work, impacts, end, gas


def _first_contact(d0: float, d1: float, d2: float, limit: float) -> float:
    """First tau in [0, limit] where the distance d0 + d1 tau + d2 tau^2 (d0 >= 0) to
    a surface closes; inf if it does not."""
    if d0 <= 0.0:
        if d1 < 0.0 or (d1 == 0.0 and d2 < 0.0):
            return 0.0                      # moving into the surface now
        if d2 >= 0.0:
            return _NEVER
        tau = -d1 / d2                      # the return after leaving it
        return tau if 0.0 < tau <= limit else _NEVER
    if d2 == 0.0:
        tau = -d0 / d1 if d1 < 0.0 else _NEVER
    else:
        disc = d1 * d1 - 4.0 * d2 * d0
        if disc < 0.0:
            return _NEVER
        q = -0.5 * (d1 + math.copysign(math.sqrt(disc), d1))
        roots = [x for x in ((q / d2) if d2 != 0.0 else _NEVER, (d0 / q) if q != 0.0 else _NEVER)
                 if x > 0.0]
        tau = min(roots) if roots else _NEVER
    return tau if tau <= limit else _NEVER


def advance(state: BedState, h: float, v0: float, a: float, p: DamperParameters,
            gas: GasDrag | None = None) -> BedStep:
    """The bed over one step of length h with the wall starting at velocity v0 and
    accelerating at a; ``state`` is the bed at the step's start (before the wall's
    velocity correction). Returns the step's losses, the wall's work and the end
    state (a new object). ``gas`` is the porous piston's drag (default
    :func:`damper_fmu.component.gas.drag` of ``p``); without one (``gas_drag = 0``)
    the flight is the parabola of the module's docstring, with one the closed form
    of :class:`damper_fmu.component.gas.Segment`.

    Parameters
    ----------
    h : float
        The step [s].
    v0 : float
        The wall's velocity at the step's start [m/s].
    a : float
        The wall's acceleration over the step [m/s²].
    """
    gas = drag(p) if gas is None else gas
    if gas.linear != 0.0 or gas.quadratic != 0.0:
        return _advance_gas(state, h, v0, a, p, gas)
    m, g, e = particle_mass(p), p.gravity, p.bed_restitution
    H = headspace(p) if p.lid == 1 else _NEVER
    g_e = g + a
    st, work, r = _start(state, m, v0)
    loss = 0.0
    impacts = 0
    t = 0.0
    for _ in range(_MAX_EVENTS):
        rem = h - t
        vw = v0 + a * t
        if _rests(st, g_e, H):
            # rests (or locked without headspace): contact force m g_e over the rest
            work += m * g_e * (vw * rem + 0.5 * a * rem * rem)
            r, t = 0.0, h
            break
        st.mode = FLIGHT
        tau_b = _first_contact(st.s, r, -0.5 * g_e, rem)
        tau_l = _first_contact(H - st.s, -r, 0.5 * g_e, rem) if H < _NEVER else _NEVER
        tau = min(tau_b, tau_l)
        if tau == _NEVER:                   # flies to the end of the step
            st.s += r * rem - 0.5 * g_e * rem * rem
            r -= g_e * rem
            t = h
            break
        t += tau
        r_in = r - g_e * tau
        bottom = tau_b <= tau_l
        st.s = 0.0 if bottom else H
        vw = v0 + a * t
        impacts += 1
        loss, work, t, r = _rebound(st, m, e, g_e, H, h, t, r_in, vw, a, bottom, loss, work)
    else:
        raise RuntimeError(f"bed: more than {_MAX_EVENTS} events in one step of {h!r} s")
    st.x += v0 * h + 0.5 * a * h * h
    st.u = v0 + a * h + r
    return BedStep(loss, work, impacts, st)


def _start(state: BedState, m: float, v0: float) -> tuple:
    """The step's start: (a copy of the bed, the wall's work so far, the relative
    velocity). A bed in contact follows the wall's input v0, the work of that
    correction counted."""
    st = state.copy()
    work = 0.0
    if st.mode != FLIGHT:                   # in contact: follow the wall's input
        work += m * (v0 - st.u) * 0.5 * (st.u + v0)
        st.u = v0
    return st, work, st.u - v0


def _rests(st: BedState, g_e: float, H: float) -> bool:
    """Whether the bed stays where it is for the rest of the step: on the bottom
    pressed by g_e ≥ 0, against the lid by g_e ≤ 0, or locked without headspace."""
    return st.mode == BOTTOM and g_e >= 0.0 or st.mode == LID and g_e <= 0.0 or H <= 0.0


def _rebound(st: BedState, m: float, e: float, g_e: float, H: float, h: float, t: float,
             r_in: float, vw: float, a: float, bottom: bool, loss: float, work: float,
             tail_allowed=None) -> tuple:
    """An impact at relative speed ``r_in`` on the bottom (or the lid) at time t of the
    step, the wall at ``vw``: the step's (loss, work, t, r) so far, with the impact's
    loss m (1 − e²) r_in²/2 and the wall's work through its impulse added, and
    ``st.mode`` set. A rebound the effective gravity presses back, that cannot cross
    the headspace and whose geometric tail of bounces ends within the step, is summed
    in closed form (loss m w²/2, the impulses' work; then it rests), where
    ``tail_allowed(w, tail)`` (default: always) agrees; else the bed flies off at w."""
    loss += 0.5 * m * (1.0 - e * e) * r_in * r_in
    work += m * (1.0 + e) * (-r_in) * vw
    w = e * abs(r_in)                       # rebound speed
    pressed = g_e > 0.0 if bottom else g_e < 0.0
    if w == 0.0:
        st.mode = BOTTOM if bottom else LID
        return loss, work, t, 0.0
    if pressed and w * w / (2.0 * abs(g_e)) < H:        # the rebounds cannot cross
        tail = 2.0 * w / (abs(g_e) * (1.0 - e))
        if tail <= h - t and (tail_allowed is None or tail_allowed(w, tail)):
            loss += 0.5 * m * w * w          # the geometric tail of bounces, summed
            sign = 1.0 if bottom else -1.0
            impulse = m * (1.0 + e) * w * sign
            work += impulse * (vw / (1.0 - e) + a * (2.0 * w / (abs(g_e) * (1.0 - e)))
                               * (1.0 / (1.0 - e) - e / (1.0 - e * e)))
            st.mode = BOTTOM if bottom else LID
            return loss, work, t + tail, 0.0
    st.mode = FLIGHT
    return loss, work, t, (w if bottom else -w)


#: With the gas, a pressed bed's remaining bounces are summed as the dry bed's once
#: the gas's work over them (at most (a' + b' w) w² τ_tail, a' and b' the drag's
#: rates) is below this fraction of the step's energy scale m (v0² + (g_e h)²):
#: the drag they leave out is below the round-off of the step's energies.
_TAIL_DRAG = 1e-15


def _gas_stretch(seg, tau: float, m: float, g_e: float, vw: float, a: float) -> tuple:
    """(r, displacement, gas dissipation, the wall's work through the gas) after τ of a
    stretch that starts with the wall at velocity ``vw``. From the equation of motion,
    the gas's force on the bed is m (dr/dτ + g_e): its impulse is m (Δr + g_e τ) and
    its first moment m (τ r − Δs + g_e τ²/2), which give the wall's work exactly, and
    the energy it dissipates is the drop of m (r²/2 + g_e s) (its power is
    A H (a r² + b |r|³) ≥ 0, so that a drop a few ulps below zero, the difference's
    round-off over a vanishing stretch, is zero)."""
    r1, ds = seg.state(tau)
    r0 = seg.r0
    lost = max(0.0, m * (0.5 * r0 * r0 - 0.5 * r1 * r1 - g_e * ds))
    impulse = m * (r1 - r0 + g_e * tau)
    moment = m * (tau * r1 - ds + 0.5 * g_e * tau * tau)
    return r1, ds, lost, vw * impulse + a * moment


def _advance_gas(state: BedState, h: float, v0: float, a: float, p: DamperParameters,
                 gas: GasDrag) -> BedStep:
    """:func:`advance` with the gas's porous piston in flight: each stretch of one sign
    of the relative velocity in closed form, the bottom or the lid met exactly
    (:func:`damper_fmu.component.gas.reach`), the gas's dissipation and the wall's
    work through it summed with the impacts'."""
    m, g, e = particle_mass(p), p.gravity, p.bed_restitution
    H = headspace(p) if p.lid == 1 else _NEVER
    g_e = g + a
    st, work, r = _start(state, m, v0)
    loss = lost = 0.0
    impacts = 0
    scale = _TAIL_DRAG * m * (v0 * v0 + (g_e * h) ** 2)

    def negligible(w, tail):         # the tail summed as the dry bed's: the drag's
        return (gas.linear + gas.quadratic * w) * w * w * tail < scale   # work is nothing

    t = 0.0
    for _ in range(_MAX_EVENTS):
        rem = h - t
        vw = v0 + a * t
        if _rests(st, g_e, H):
            work += m * g_e * (vw * rem + 0.5 * a * rem * rem)
            r, t = 0.0, h
            break
        st.mode = FLIGHT
        seg = segment(gas, m, g_e, r)
        turn = seg.zero()
        limit = min(rem, turn)
        up = r > 0.0 or (r == 0.0 and g_e < 0.0)
        tau = reach(seg, st.s, H, limit) if up else reach(seg, st.s, 0.0, limit)
        if tau == _NEVER:                   # no surface on this stretch: to its end
            r1, ds, dl, dw = _gas_stretch(seg, limit, m, g_e, vw, a)
            # inside the hole: a stretch that stops short of a surface ends between
            # them, also where the displacement's round-off would say otherwise
            st.s = min(max(st.s + ds, 0.0), H)
            lost, work, t = lost + dl, work + dw, t + limit
            r = 0.0 if limit == turn else r1
            if limit == rem:
                break
            continue
        r_in, _, dl, dw = _gas_stretch(seg, tau, m, g_e, vw, a)
        lost, work, t = lost + dl, work + dw, t + tau
        bottom = not up
        st.s = 0.0 if bottom else H
        vw = v0 + a * t
        impacts += 1
        loss, work, t, r = _rebound(st, m, e, g_e, H, h, t, r_in, vw, a, bottom, loss, work,
                                    negligible)
    else:
        raise RuntimeError(f"bed: more than {_MAX_EVENTS} events in one step of {h!r} s")
    st.x += v0 * h + 0.5 * a * h * h
    st.u = v0 + a * h + r
    return BedStep(loss, work, impacts, st, lost)


def rigid_describing_function(mass: float, frequency: float, h: float | None = None,
                              rho_inf: float | None = None) -> complex:
    """D = F/v of a bed that never leaves the bottom (Gamma < 1): -i w m for the
    continuous motion, or with ``h`` the exact discrete one of the stepping,
    -m (1 - z^-1)(2 - z^-1) / h with z = exp(i w h) (the force of step n against
    the velocity input at t_n).

    Parameters
    ----------
    mass : float
        The bed's mass [kg].
    frequency : float
        f [Hz].
    h : float, optional
        The stepping's step [s].
    rho_inf : float, optional
        Not used: the bed's own stepping has no ρ∞ [-].
    """
    w = 2.0 * math.pi * frequency
    if h is None:
        return -1j * w * mass
    zi = cmath.exp(-1j * w * h)
    return -mass * (1.0 - zi) * (2.0 - zi) / h


def _driven(p: DamperParameters, amplitude: float, frequency: float, n: int, warmup: int,
            periods: int):
    """(step index, step force, BedStep) of every measured step of the bed driven by
    v_w = V sin(ω t) at ``n`` steps per period, after ``warmup`` periods."""
    m, w = particle_mass(p), 2.0 * math.pi * frequency
    h = 1.0 / (frequency * n)
    state = BedState(u=0.0)
    previous = 0.0
    gas = drag(p)
    for k in range((warmup + periods) * n):
        v = amplitude * math.sin(w * k * h)
        step = advance(state, h, v, (v - previous) / h if k else 0.0, p, gas)
        if k >= warmup * n:
            yield k, -m * (step.end.u - state.u) / h, step
        state, previous = step.end, v


def gas_share(p: DamperParameters, amplitude: float, frequency: float,
              steps_per_period: int = 256, warmup: int = 6, periods: int = 8) -> float:
    """The gas's share [1] of the bed's dissipation under v_w = V sin ωt (0 for a bed
    at rest or without the gas), by the same stepping as the FMU.

    Parameters
    ----------
    amplitude, frequency : float
        V [m/s] and f [Hz].
    """
    if amplitude * 2.0 * math.pi * frequency <= p.gravity or p.gas_drag == 0:
        return 0.0
    impacts = gas = 0.0
    for _, _, step in _driven(p, amplitude, frequency, int(steps_per_period), warmup,
                              periods):
        impacts += step.loss
        gas += step.gas
    return gas / (impacts + gas) if impacts + gas > 0.0 else 0.0


def describing_function(p: DamperParameters, amplitude: float, frequency: float,
                        steps_per_period: int = 256, warmup: int = 6, periods: int = 4,
                        centered: bool = True) -> complex:
    """The bed's describing function D = F / v (complex, [N.s/m]) at velocity
    amplitude V [m/s] and frequency f [Hz], by the same stepping as the FMU.

    The wall moves with v_w = V sin(w t), sampled at ``steps_per_period``
    steps per period; after ``warmup`` periods the first harmonic of the
    step forces over ``periods`` periods, F, is divided by the velocity's,
    -i V. -Re D is the dissipative part (an equivalent dashpot), -Im D / w
    the inertial part (a rigid bed: m). With ``centered`` each step force is
    placed at its step's middle (the continuous describing function); else at
    its start, as the co-simulation applies it. Below Gamma = V w / g = 1 the
    bed does not leave the bottom and D is :func:`rigid_describing_function`.
    """
    m, w = particle_mass(p), 2.0 * math.pi * frequency
    n = int(steps_per_period)
    h = 1.0 / (frequency * n)
    if amplitude * w <= p.gravity or m == 0.0 or (p.lid == 1 and headspace(p) <= 0.0):
        return rigid_describing_function(m, frequency, None if centered else h)
    total = 0j
    shift = 0.5 * h if centered else 0.0
    for k, force, _ in _driven(p, amplitude, frequency, n, warmup, periods):
        total += force * cmath.exp(-1j * w * (k * h + shift))
    return (2.0 / (periods * n)) * total / (-1j * amplitude)
