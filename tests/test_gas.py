"""The gas in the hole (damper-model.md section 11): the porous piston's flight in
closed form against an independent integration, the energy balance, the gas off as
the dry bed of before bit for bit, and through the FMU the ratio of c with gas to c
without against an independent event-driven implementation of the same model."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from damper_fmu.component import DamperParameters, make_core, particle_mass
from damper_fmu.component.bed import BedState, advance
from damper_fmu.component.gas import diffusion_ratio, drag, ergun
from damper_fmu.component.model import headspace

REFERENCE = Path(__file__).parent / "data" / "bed_dry_reference.json"


def test_without_the_gas_the_bed_is_todays_bit_for_bit():
    """gas_drag = 0 against the bed of commit 4c9ff36, before the gas existed: the
    same force, energy and damping outputs to the last bit."""
    reference = json.loads(REFERENCE.read_text())["cases"]
    for name, case in reference.items():
        core = make_core(DamperParameters(gas_drag=0, **case["parameters"]), 11.7)
        h = 1e-4
        got = []
        for k in range(4000):
            t = k * h
            v = 1.2 * math.sin(2 * math.pi * 11.7 * t) + 0.3 * math.sin(2 * math.pi * 74.0 * t)
            o = core.step(t, h, v, 11.7)
            if k % 20 == 0:
                got.append([repr(o.force), repr(o.energy), repr(o.damping)])
        assert got == case["rows"], f"{name}: the dry bed changed"


def _linear_bed():
    """The default hole and powder with the Ergun inertial term off (ρ_g = 0): a
    linear drag, B = A H a / m [1/s]."""
    p = DamperParameters(bed_model=1, gas_density=0.0)
    gas = drag(p)
    assert gas.quadratic == 0.0 and gas.linear > 0.0, gas
    return p, gas.linear / particle_mass(p)


def test_the_linear_drag_flight_matches_its_closed_form_at_the_next_event():
    """A bed launched upward from the bottom meets the lid where the closed form
    s(τ) = r∞ τ + (r₀ − r∞)(1 − e^{−Bτ})/B, r∞ = −g_e/B, says: written out here
    and solved by brentq to 4 ulps of τ. With e_b = 0 the impact's loss is m r_in²/2:
    the velocity at the event agrees to round-off times the event's tolerance
    (|dr/dτ| δτ), and a step that ends before the event has the closed form's s, r."""
    p, B = _linear_bed()
    m, H = particle_mass(p), headspace(p)
    a = -25.0                                   # the wall accelerates down: g_e < 0
    g_e = p.gravity + a
    r0 = 0.4
    r_inf = -g_e / B

    def s_of(tau):
        return r_inf * tau + (r0 - r_inf) * -math.expm1(-B * tau) / B

    def r_of(tau):
        return r_inf + (r0 - r_inf) * math.exp(-B * tau)

    tau_star = brentq(lambda t: s_of(t) - H, 0.0, 1.0, xtol=1e-18, rtol=4 * np.finfo(float).eps)
    state = BedState("flight", 0.0, r0, 0.0)          # the wall at rest: u = r
    early = advance(state, 0.5 * tau_star, 0.0, a, p)
    np.testing.assert_allclose([early.end.s, early.end.u - a * 0.5 * tau_star],
                               [s_of(0.5 * tau_star), r_of(0.5 * tau_star)], rtol=1e-13,
                               atol=1e-17, err_msg="before the event: s and r")
    assert early.impacts == 0 and early.loss == 0.0, early.impacts
    step = advance(state, 2.0 * tau_star, 0.0, a, p)
    assert step.impacts == 1 and step.end.s == H and step.end.mode == "lid", \
        (step.impacts, step.end.s, step.end.mode)
    r_in = math.sqrt(2.0 * step.loss / m)
    slope = abs(-g_e - B * r_of(tau_star))
    tol = 16 * np.finfo(float).eps * (abs(r_of(tau_star)) + slope * tau_star)
    assert abs(r_in - r_of(tau_star)) <= tol, (r_in, r_of(tau_star), tol)


def _energy(state, m, g):
    return 0.5 * m * state.u ** 2 + m * g * (state.x + state.s)


@pytest.mark.parametrize("diameter,restitution", [(3e-4, 0.0), (1e-4, 0.0), (3e-4, 0.4)])
def test_the_energy_balance_closes_to_round_off(diameter, restitution):
    """Over 8 periods of a driven bed with the full Ergun drag: the bed's energy
    change = the wall's work (contacts, impulses, the gas's reaction) − the impacts'
    losses − the gas's dissipation, to a few ulps of the largest term."""
    p = DamperParameters(bed_model=1, particle_diameter=diameter, bed_restitution=restitution)
    m, g, f = particle_mass(p), p.gravity, 11.64
    w, h = 2 * math.pi * f, 1.0 / (11.64 * 400)
    core = make_core(p, f)
    e0 = _energy(core.bed, m, g)
    for k in range(8 * 400):
        core.step(k * h, h, 1.5 * math.sin(w * k * h), f)
    change = _energy(core.bed, m, g) - e0
    budget = core.work - core.outputs.energy
    scale = max(abs(core.work), core.outputs.energy)
    assert abs(change - budget) <= 1e-12 * scale, (change, budget, scale)
    assert 0.0 < core.gas_energy < core.outputs.energy, (core.gas_energy, core.outputs.energy)


def test_a_small_rebound_in_the_gas_ends_at_rest_on_the_bottom():
    """From the bottom at 1e-3 ... 1e-9 m/s up, pressed down by g_e = g + 13.7 m/s²:
    the rebounds (e_b = 0.45) die out within the step and the bed rests at s = 0.
    The stretch up to the turn moves the bed by ~ r²/(2 g_e), down to 1e-20 m, below
    its displacement's round-off: it must still end inside the hole, not below the
    bottom (from where it would fall on through the gas at its terminal velocity)."""
    p = DamperParameters(bed_model=1, bed_restitution=0.45)
    H = headspace(p)
    for r0 in np.geomspace(1e-3, 1e-9, 400):
        step = advance(BedState("flight", 0.0, float(r0), 0.0), 3.4e-4, 0.0, 13.7, p)
        assert 0.0 <= step.end.s <= H and step.end.mode == "bottom", \
            f"from {r0:.3g} m/s: s = {step.end.s!r} m, {step.end.mode}"


@pytest.mark.parametrize("gamma", [1.5, 8.0])
def test_a_bouncing_bed_in_the_gas_stays_inside_its_hole(gamma):
    """e_b = 0.45: the rebounds on a pressed bed shrink geometrically to speeds where
    a stretch's displacement is all round-off; at every step's end 0 ≤ s ≤ H, and
    the bed rests, or flies, within the hole (a bed that slipped through the bottom
    would fall on at its terminal velocity: |r| ~ g / (a A H / m))."""
    p = DamperParameters(bed_model=1, bed_restitution=0.45)
    f, n = 11.7, 128
    H, w, h = headspace(p), 2 * math.pi * f, 1.0 / (11.7 * 128)
    core = make_core(p, f)
    worst = 0.0
    for k in range(20 * n):
        v = gamma * p.gravity / w * math.sin(w * k * h)
        core.step(k * h, h, v, f)
        s = core.bed.s
        assert 0.0 <= s <= H, f"step {k}: s = {s!r} m outside [0, {H}]"
        worst = max(worst, abs(core.bed.u - v))
    # the relative speed is bounded by the wall's swing plus a fall through H
    bound = 2 * gamma * p.gravity / w + math.sqrt(2 * p.gravity * H) * (1 + gamma)
    assert worst <= bound, f"|r| reached {worst:.3g} m/s, above {bound:.3g}"


def test_the_gas_dissipates_the_integral_of_its_power():
    """One flight with the inertial term, against solve_ivp of the same equation with
    the dissipated power A H (a r² + b |r|³) as a third state (rtol 1e-12): the
    bed's gas dissipation agrees to the integration's tolerance."""
    p = DamperParameters(bed_model=1, particle_diameter=1e-4, lid=0)
    m = particle_mass(p)
    gas = drag(p)
    a, r0, tau = -18.0, 0.05, 0.01
    g_e = p.gravity + a

    def rhs(_, y):
        r = y[1]
        force = (gas.linear + gas.quadratic * abs(r)) * r
        return [r, -g_e - force / m, force * r]

    sol = solve_ivp(rhs, (0.0, tau), [0.0, r0, 0.0], rtol=1e-12, atol=1e-15)
    step = advance(BedState("flight", 0.0, r0, 0.0), tau, 0.0, a, p)
    np.testing.assert_allclose(step.gas, sol.y[2, -1], rtol=1e-8,
                               err_msg="the gas's dissipation against its integral")
    np.testing.assert_allclose(step.end.s, sol.y[0, -1], rtol=1e-9, err_msg="s")


def _independent_c(p: DamperParameters, V: float, f: float, periods: int = 30,
                   warmup: int = 12) -> float:
    """c = 2 P / V² of the spec's bed with the porous piston, by solve_ivp and its
    events, the wall's motion the exact sine v_w = V sin ωt (e_b = 0: an impact
    ends in rest where the effective gravity presses the bed, else the bed flies on
    from rest). Written apart from the FMU's closed forms: the dissipation (impacts
    and gas) is accumulated from t = 0 and read at the window's two ends."""
    m, g, H = particle_mass(p), p.gravity, headspace(p)
    gas = drag(p)
    w, T = 2 * math.pi * f, 1.0 / f

    def g_eff(t):
        return g + V * w * math.cos(w * t)

    def flight(t, y):                     # s, r, the gas's dissipation so far
        k = (gas.linear + gas.quadratic * abs(y[1])) / m
        return [y[1], -g_eff(t) - k * y[1], m * k * y[1] * y[1]]

    def hit_bottom(t, y):
        return y[0]

    def hit_lid(t, y):
        return y[0] - H

    hit_bottom.terminal = hit_lid.terminal = True
    hit_bottom.direction, hit_lid.direction = -1, 1
    marks = [warmup * T, (warmup + periods) * T]
    read = {}
    t, s, gas_total, impacts = 0.0, 0.0, 0.0, 0.0
    resting = 1.0                          # +1 on the bottom, -1 on the lid, 0 in flight
    while t < marks[1]:
        if resting:
            # rest until the effective gravity no longer presses the bed: its next zero
            phase = math.acos(max(-1.0, min(1.0, -g / (V * w))))
            zeros = sorted(z for k in range(int(t / T) - 1, int(t / T) + 3)
                           for z in ((phase + 2 * math.pi * k) / w,
                                     (2 * math.pi * (k + 1) - phase) / w)
                           if z > t and resting * g_eff(z + 1e-9 * T) < 0)
            leave = zeros[0] if zeros and V * w > g else math.inf
            for mark in marks:
                if t <= mark < min(leave, marks[1] + T) and mark not in read:
                    read[mark] = impacts + gas_total
            if leave == math.inf:
                break
            t, resting = leave, 0.0
        sol = solve_ivp(flight, (t, marks[1] + T), [s, 0.0, gas_total],
                        events=[hit_bottom, hit_lid], rtol=1e-11, atol=1e-13,
                        max_step=T / 50, dense_output=True)
        stop = sol.t[-1]
        for mark in marks:
            if t <= mark <= stop and mark not in read:
                read[mark] = impacts + float(sol.sol(mark)[2])
        if sol.status != 1:
            break
        bottom = bool(sol.t_events[0].size)
        y = sol.y_events[0 if bottom else 1][0]
        t, s, gas_total = stop, (0.0 if bottom else H), float(y[2])
        impacts += 0.5 * m * y[1] * y[1]
        pressed = g_eff(t) >= 0 if bottom else g_eff(t) <= 0
        resting = (1.0 if bottom else -1.0) if pressed else 0.0
    power = (read[marks[1]] - read[marks[0]]) / (periods * T)
    return 2.0 * power / (V * V)


def _fmu_c(fmu_path, params: dict, V: float, f: float, steps: int = 2000,
           periods: int = 30, warmup: int = 12) -> float:
    """c = 2 P / V² from the FMU's energy output over ``periods`` after ``warmup``."""
    from damper_fmu.importer.fmi import ExtractedFmu, FmuInstance

    w, h = 2 * math.pi * f, 1.0 / (f * steps)
    with ExtractedFmu(fmu_path) as x, FmuInstance(x, "gas") as inst:
        inst.initialize(frequency=f, **params)
        e0 = None
        for k in range((warmup + periods) * steps):
            if k == warmup * steps:
                e0 = inst.get("energy")[0]
            inst.set(velocity=V * math.sin(w * k * h), frequency=f)
            inst.step(k * h, h)
        e1 = inst.get("energy")[0]
    return 2.0 * (e1 - e0) / (periods / f) / (V * V)


@pytest.mark.slow
@pytest.mark.parametrize("diameter", [3e-4, 1e-4])
def test_through_the_fmu_the_gas_changes_c_as_the_spec_model_does(fmu_path, diameter):
    """The default rig's hole and powder at packing 0.40, bed_model 1: the ratio of c
    with gas to c without at 11.64 Hz 0.2 m/s (Γ 1.5), 11.64 Hz 3.5 m/s (Γ 26) and
    75 Hz 0.1 m/s, the FMU (2000 steps a period) against the independent
    implementation above. They differ by the FMU's stepping alone: its wall
    acceleration is held over each step, from the last two velocity inputs, an
    O(1/N) = 5e-4 departure from the sine's; 2e-3 allows four of it (measured: 0.05 %
    at most, ratios 0.775, 1.012, 2.60 for 0.3 mm, 0.228, 1.100, 11.1 for 0.1 mm)."""
    base = dict(bed_model=1, packing_ratio=0.4, particle_diameter=diameter)
    for f, V in ((11.64, 0.2), (11.64, 3.5), (75.0, 0.1)):
        fmu = _fmu_c(fmu_path, dict(base, gas_drag=1), V, f) / \
            _fmu_c(fmu_path, dict(base, gas_drag=0), V, f)
        p = DamperParameters(**base)
        ref = _independent_c(replace(p, gas_drag=1), V, f) / \
            _independent_c(replace(p, gas_drag=0), V, f)
        assert abs(fmu / ref - 1) < 2e-3, \
            f"d {diameter}, {f} Hz, {V} m/s: ratio {fmu:.4f} FMU, {ref:.4f} independent"


def test_a_slow_pressure_diffusion_is_warned_once():
    """0.1 mm powder at 412 Hz: τ f = 0.2 > 0.1, the porous piston's quasi-static
    reading is doubtful there; one warning. The 0.3 mm powder at 12 Hz: none."""
    fine = DamperParameters(bed_model=1, particle_diameter=1e-4)
    assert diffusion_ratio(fine, 412.0) > 0.1 > diffusion_ratio(DamperParameters(), 12.0)
    core = make_core(fine, 412.0)
    warned = []
    for k in range(200):
        core.step(k * 1e-5, 1e-5, 0.05 * math.sin(2 * math.pi * 412 * k * 1e-5), 412.0)
        warned += core.pop_warnings()
    assert len(warned) == 1 and "diffuses" in warned[0], warned


def test_ergun_coefficients_are_the_spec_formulas():
    """a = 150 μ (1−ε)²/(ε³ d²), b = 1.75 ρ_g (1−ε)/(ε³ d), with ε = 1 − φ_b: for the
    rig's tungsten (φ_b 0.6, d 0.3 mm, air) the drag at 1 m/s is about twice the
    bed's weight (the issue's estimate)."""
    p = DamperParameters()
    a, b = ergun(p)
    eps, d = 0.4, 3e-4
    np.testing.assert_allclose([a, b], [150 * 1.81e-5 * 0.36 / (eps ** 3 * d * d),
                                        1.75 * 1.204 * 0.6 / (eps ** 3 * d)], rtol=1e-15,
                               err_msg="Ergun's a and b")
    weight = particle_mass(p) * p.gravity
    assert 1.8 < -drag(p).force(1.0) / weight < 2.8, -drag(p).force(1.0) / weight
