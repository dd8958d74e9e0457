"""The bouncing bed (bed_model = 1) against closed forms.

The bed is one rigid body of mass m in its hole, under gravity. Within a step
the wall has the constant acceleration of the last two velocity inputs and
starts from the current one; flight relative to the wall is a parabola. The
force on the structure is -m (u(t+h) - u(t)) / h, the dissipation the sum of
the impact losses m (1 - e^2) r^2 / 2. Where a closed form is the dry bed's (the
free-flight parabola, the weight no longer carried) the gas is off (gas_drag = 0);
the flight through the gas is tests/test_gas.py's.
"""

import math

import numpy as np
import pytest

from damper_fmu.component.bed import advance, describing_function, rigid_describing_function
from damper_fmu.component.dynamics import BedCore
from damper_fmu.component.model import ETA_PLASTIC_IMPACT, DamperParameters, headspace, particle_mass

G = 9.81
EPS = np.finfo(float).eps


def drive(core, velocities, h, f=12.0):
    """Step ``core`` with the wall velocity inputs; outputs of every step."""
    return [core.step(k * h, h, float(v), f) for k, v in enumerate(velocities)]


def sine_wall(gamma: float, f: float, steps_per_period: int, periods: int):
    w = 2 * math.pi * f
    h = 1.0 / (f * steps_per_period)
    t = h * np.arange(steps_per_period * periods)
    return gamma * G / w * np.sin(w * t), h


def test_a_bed_on_a_still_wall_gives_no_force_and_no_loss():
    core = BedCore(DamperParameters(bed_model=1), 12.0)
    outs = drive(core, np.zeros(500), 1e-3)
    assert all(o.force == 0.0 for o in outs), "a resting bed on a still wall pushes"
    assert outs[-1].energy == 0.0 and outs[-1].eta_bed == 0.0, outs[-1]
    assert core.bed.mode == "bottom" and core.bed.s == 0.0, "it left the bottom"


@pytest.mark.parametrize("gamma", [0.3, 0.9, 0.999])
def test_below_gamma_1_the_bed_rides_the_wall_and_dissipates_nothing(gamma):
    """F_n = -m (2 v_n - 3 v_n-1 + v_n-2) / h exactly (the step's end velocity
    extrapolated from the last two inputs, at the start the input's): the rigid
    body's force -m a_w, to (w h)^2 of the continuous one."""
    p = DamperParameters(bed_model=1)
    m, f, n = particle_mass(p), 12.0, 200
    v, h = sine_wall(gamma, f, n, 10)
    outs = drive(BedCore(p, f), v, h, f)
    assert outs[-1].energy == 0.0, f"Gamma {gamma}: dissipated {outs[-1].energy} J"
    force = np.array([o.force for o in outs])
    discrete = -m * (2 * v[2:] - 3 * v[1:-1] + v[:-2]) / h
    scale = m * gamma * G
    np.testing.assert_allclose(force[2:], discrete, rtol=0, atol=100 * EPS * scale / (
        2 * math.pi * f * h), err_msg="the discrete rigid-body force")
    continuous = -m * (v[3:] - v[2:-1]) / h            # -m times the step's mean acceleration
    wh = 2 * math.pi * f * h
    assert np.max(np.abs(force[2:-1] - continuous)) <= 1.01 * wh ** 2 * scale, \
        "the force is not -m a_w to second order"


def test_the_rigid_describing_function_is_the_stepping_s_own():
    """A bed at rest: the DFT of its step forces over whole periods is
    -m (1 - z^-1)(2 - z^-1)/h times the velocity phasor (z = e^{i w h}). A step's
    force is its average over the step: placed at the step's middle
    (times e^{-i w h / 2}) it tends to -i w m, the rigid body's, at second order."""
    p = DamperParameters(bed_model=1)
    m, f, n = particle_mass(p), 30.0, 64
    v, h = sine_wall(0.5, f, n, 6)
    outs = drive(BedCore(p, f), v, h, f)
    w = 2 * math.pi * f
    t = h * np.arange(len(v))
    force = np.array([o.force for o in outs])
    last = slice(len(v) - 4 * n, len(v))
    phasor = 2 / (4 * n) * force[last] @ np.exp(-1j * w * t[last])
    d = phasor / (-1j * 0.5 * G / w)
    closed = rigid_describing_function(m, f, h)
    assert abs(d / closed - 1) < 1e-12, f"{d} vs the closed form {closed}"
    errors = [abs(rigid_describing_function(m, f, 1 / (f * k)) * np.exp(-1j * w / (2 * f * k))
                  / (-1j * w * m) - 1) for k in (64, 128, 256, 512)]
    slope = np.polyfit(np.log([64, 128, 256, 512]), np.log(errors), 1)[0]
    assert slope == pytest.approx(-2.0, abs=0.05), f"order {-slope:.3f} ({errors})"


def test_a_single_flight_and_impact_follow_the_parabola():
    """The wall accelerates at -2 g from t = 0, then moves at constant velocity
    from T1. The bed (no lid, e_b = 0) leaves the bottom, falls freely,
    u(t) = u_0 - g (t - t_0), and lands where the parabola meets the wall; the
    impact loses m r^2 / 2. The wall seen by the bed is the stepping's: in step
    n a constant acceleration (v_n - v_n-1)/h from the input v_n."""
    p = DamperParameters(bed_model=1, lid=0, gas_drag=0)
    m, h = particle_mass(p), 1e-3
    n1 = 20                                    # the wall stops accelerating at T1 = n1 h
    v = np.array([-2 * G * h * min(k, n1) for k in range(200)])
    core = BedCore(p, 10.0)
    outs = drive(core, v, h)
    # the bed's velocity at step ends, from the forces (momentum): u_k+1 = u_k - h F_k / m
    u = np.concatenate([[0.0], -np.cumsum([o.force for o in outs]) * h / m])
    # the stepping's wall: step 0 at rest (no history), steps 1..n1 at -2 g, after that the
    # input corrects the velocity (+2 g h) at the start of step n1 + 1, then constant
    vw = np.array([-2 * G * h * min(k, n1) for k in range(201)], dtype=float)
    # lift-off at t0 = h (the first step with a = -2 g < -g), with the wall's velocity
    t0, u0 = h, vw[1]
    flight = np.arange(2, n1 + 2)          # step ends inside the flight
    np.testing.assert_allclose(u[flight], u0 - G * (flight * h - t0), rtol=0,
                               atol=1e3 * EPS * G * h * n1, err_msg="the free-flight parabola")
    # landing: bed z(t) = z0 + u0 (t - t0) - g (t - t0)^2 / 2; wall x(t) piecewise
    x1 = sum(vw[k] * h + 0.5 * (-2 * G if 1 <= k <= n1 else 0.0) * h * h for k in range(n1 + 1))
    ta = (n1 + 1) * h
    za = u0 * (ta - t0) - 0.5 * G * (ta - t0) ** 2
    ua = u0 - G * (ta - t0)
    vc = vw[n1]                                     # the wall's constant velocity after
    # s(tau) = (za - x1) + (ua - vc) tau - g tau^2 / 2 = 0
    s0, r0 = za - x1, ua - vc
    tau = (r0 + math.sqrt(r0 * r0 + 2 * G * s0)) / G
    t_land, r_land = ta + tau, r0 - G * tau
    k_land = int(t_land // h)
    assert outs[k_land - 1].energy == 0.0 < outs[k_land].energy, "landed in another step"
    loss = 0.5 * m * r_land ** 2
    assert outs[-1].energy == pytest.approx(loss, rel=1e-11), \
        f"impact loss {outs[-1].energy} vs m r^2/2 = {loss} (r = {r_land} m/s)"
    assert core.bed.mode == "bottom" and u[-1] == pytest.approx(vc, abs=1e-12), \
        "after a plastic impact the bed rides the wall"


@pytest.mark.parametrize("restitution,lid", [(0.0, 1), (0.6, 1), (0.3, 0)])
@pytest.mark.parametrize("gamma", [1.5, 4.0, 12.0])
def test_the_wall_s_work_is_the_bed_s_energy_plus_the_impact_losses(gamma, restitution, lid):
    """Work of the wall's contact forces and impulses on the bed = change of the
    bed's kinetic + potential energy + the sum of the impact losses, to round-off
    (the bounce tails of e_b > 0 summed in closed form included)."""
    p = DamperParameters(bed_model=1, bed_restitution=restitution, lid=lid)
    m = particle_mass(p)
    v, h = sine_wall(gamma, 12.0, 150, 12)
    core = BedCore(p, 12.0)
    outs = drive(core, v, h)
    gained = core.bed.energy(m, G)            # from rest at the bottom, x = 0
    scale = 0.5 * m * (gamma * G / (2 * math.pi * 12.0)) ** 2 * len(v)
    assert outs[-1].energy > 0, "no impact: the test proves nothing"
    assert core.work == pytest.approx(gained + outs[-1].energy, abs=1e3 * EPS * scale), \
        f"work {core.work} vs energy {gained} + losses {outs[-1].energy}"
    powers = np.array([o.power for o in outs])
    assert math.fsum(powers * h) == pytest.approx(outs[-1].energy, rel=1e-12), \
        "dissipated energy = power integrated"


def steady_loss(gamma: float, n: int, f: float = 12.0) -> float:
    """Impact loss per period [J] after 10 periods, averaged over 10."""
    p = DamperParameters(bed_model=1)
    v, h = sine_wall(gamma, f, n, 20)
    outs = drive(BedCore(p, f), v, h, f)
    return (outs[-1].energy - outs[10 * n - 1].energy) / 10


@pytest.mark.slow
@pytest.mark.parametrize("gamma", [2.0, 3.0])
def test_the_dissipation_converges_at_second_order_in_h(gamma):
    """Impacts fall between grid points at phases that change with h, so single
    errors scatter; the fit over a factor 32 in h shows the order."""
    ref = steady_loss(gamma, 16384)
    ns = np.array([64, 128, 256, 512, 1024, 2048])
    errors = [abs(steady_loss(gamma, int(n)) - ref) for n in ns]
    slope = np.polyfit(np.log(1.0 / ns), np.log(errors), 1)[0]
    assert slope == pytest.approx(2.0, abs=0.35), f"order {slope:.3f}: errors {errors}"
    assert errors[-1] < errors[0] / 20, errors


def test_a_plastic_bed_never_exceeds_the_plastic_impact_bound():
    """e_b = 0: eta_bed = -Re D / (m w) <= 4/pi (striking the wall twice a cycle at
    twice the wall's velocity amplitude), for every Gamma, headspace and lid."""
    worst = 0.0
    f = 12.0
    w = 2 * math.pi * f
    for lid in (1, 0):
        for packing in (0.05, 0.3, 0.55):
            p = DamperParameters(bed_model=1, packing_ratio=packing, lid=lid)
            m = particle_mass(p)
            for gamma in np.geomspace(1.05, 40.0, 12):
                d = describing_function(p, gamma * G / w, f, 128, 8, 8)
                eta = -d.real / (m * w)
                assert eta >= -1e-12, f"negative dissipation {eta}"
                worst = max(worst, eta)
    assert worst <= ETA_PLASTIC_IMPACT, f"eta_bed {worst} above 4/pi"
    assert worst > 0.3, f"the grid never came near the bound ({worst}): it proves little"


def test_without_headspace_the_bed_is_locked_and_warns_once():
    p = DamperParameters(bed_model=1, packing_ratio=0.6, bulk_packing=0.6)
    assert headspace(p) == 0.0
    core = BedCore(p, 12.0)
    v, h = sine_wall(6.0, 12.0, 100, 3)
    outs = drive(core, v, h)
    assert outs[-1].energy == 0.0, "a locked bed dissipated"
    warnings = core.pop_warnings()
    assert len(warnings) == 1 and "locked" in warnings[0], warnings
    m = particle_mass(p)
    np.testing.assert_allclose([o.force for o in outs[2:]],
                               -m * (2 * v[2:] - 3 * v[1:-1] + v[:-2]) / h,
                               atol=1e-9 * m * 6 * G, err_msg="a locked bed is rigid")


def test_advance_is_pure_and_the_monolithic_interval_mode_is_linear_wall():
    """advance() leaves its input state alone; with a start velocity the core
    moves the wall linearly to the given end velocity over the step."""
    p = DamperParameters(bed_model=1, gas_drag=0)
    core = BedCore(p, 12.0)
    before = (core.bed.mode, core.bed.s, core.bed.u)
    trial = core.trial(0.0, 1e-3, -0.5, 12.0, start_velocity=0.0)
    assert (core.bed.mode, core.bed.s, core.bed.u) == before, "trial changed the state"
    # a = (-0.5 - 0) / 1e-3 < -g: the bed leaves at t = 0 and falls freely
    assert trial.force == pytest.approx(particle_mass(p) * G, rel=1e-12), \
        "in free flight the force is the weight no longer carried, +m g"
    step = advance(core.bed, 1e-3, 0.0, -500.0, p)
    assert step.end is not core.bed and step.impacts == 0
