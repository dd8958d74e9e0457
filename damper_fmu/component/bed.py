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

from .model import DamperParameters, headspace, particle_mass

__all__ = ["BOTTOM", "LID", "FLIGHT", "BedState", "BedStep", "advance", "describing_function",
           "rigid_describing_function"]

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
        """Kinetic and potential energy of the bed, m u^2 / 2 + m g (x + s) [J]."""
        return 0.5 * mass * self.u * self.u + mass * gravity * (self.x + self.s)


class BedStep:
    """What one step gave: ``loss`` (impact losses) and ``work`` (of the wall's
    forces and impulses on the bed) [J], ``impacts`` (count), ``end`` the state."""

    __slots__ = ("loss", "work", "impacts", "end")

    def __init__(self, loss, work, impacts, end):
        self.loss, self.work, self.impacts, self.end = loss, work, impacts, end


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


def advance(state: BedState, h: float, v0: float, a: float, p: DamperParameters) -> BedStep:
    """The bed over one step of length h with the wall starting at velocity v0 and
    accelerating at a; ``state`` is the bed at the step's start (before the wall's
    velocity correction). Returns the step's losses, the wall's work and the end
    state (a new object)."""
    m, g, e = particle_mass(p), p.gravity, p.bed_restitution
    H = headspace(p) if p.lid == 1 else _NEVER
    g_e = g + a
    st = state.copy()
    loss = work = 0.0
    impacts = 0
    if st.mode != FLIGHT:                   # in contact: follow the wall's input
        work += m * (v0 - st.u) * 0.5 * (st.u + v0)
        st.u = v0
    r = st.u - v0
    t = 0.0
    for _ in range(_MAX_EVENTS):
        rem = h - t
        vw = v0 + a * t
        if st.mode == BOTTOM and g_e >= 0.0 or st.mode == LID and g_e <= 0.0 or H <= 0.0:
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
        loss += 0.5 * m * (1.0 - e * e) * r_in * r_in
        work += m * (1.0 + e) * (-r_in) * vw
        w = e * abs(r_in)                   # rebound speed
        pressed = g_e > 0.0 if bottom else g_e < 0.0
        if w == 0.0:
            r = 0.0
            st.mode = BOTTOM if bottom else LID
            continue
        if pressed and w * w / (2.0 * abs(g_e)) < H:    # the rebounds cannot cross
            tail = 2.0 * w / (abs(g_e) * (1.0 - e))
            if tail <= h - t:               # the geometric tail of bounces, summed
                loss += 0.5 * m * w * w
                sign = 1.0 if bottom else -1.0
                impulse = m * (1.0 + e) * w * sign
                work += impulse * (vw / (1.0 - e) + a * (2.0 * w / (abs(g_e) * (1.0 - e)))
                                   * (1.0 / (1.0 - e) - e / (1.0 - e * e)))
                t += tail
                r = 0.0
                st.mode = BOTTOM if bottom else LID
                continue
        r = w if bottom else -w
        st.mode = FLIGHT
    else:
        raise RuntimeError(f"bed: more than {_MAX_EVENTS} events in one step of {h!r} s")
    st.x += v0 * h + 0.5 * a * h * h
    st.u = v0 + a * h + r
    return BedStep(loss, work, impacts, st)


def rigid_describing_function(mass: float, frequency: float, h: float | None = None,
                              rho_inf: float | None = None) -> complex:
    """D = F/v of a bed that never leaves the bottom (Gamma < 1): -i w m for the
    continuous motion, or with ``h`` the exact discrete one of the stepping,
    -m (1 - z^-1)(2 - z^-1) / h with z = exp(i w h) (the force of step n against
    the velocity input at t_n)."""
    w = 2.0 * math.pi * frequency
    if h is None:
        return -1j * w * mass
    zi = cmath.exp(-1j * w * h)
    return -mass * (1.0 - zi) * (2.0 - zi) / h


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
    state = BedState(u=0.0)
    previous = 0.0
    total = 0j
    shift = 0.5 * h if centered else 0.0
    for k in range((warmup + periods) * n):
        v = amplitude * math.sin(w * k * h)
        step = advance(state, h, v, (v - previous) / h if k else 0.0, p)
        force = -m * (step.end.u - state.u) / h
        if k >= warmup * n:
            total += force * cmath.exp(-1j * w * (k * h + shift))
        state, previous = step.end, v
    return (2.0 / (periods * n)) * total / (-1j * amplitude)
