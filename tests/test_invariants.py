"""Physics invariants over thousands of random states."""

import math

import pytest
from hypothesis import given, settings, strategies as st

from damper_fmu.component.dynamics import DamperCore
from damper_fmu.component.model import DamperParameters, janssen_exponent, split_ratio


def log_uniform(lo, hi):
    return st.floats(math.log10(lo), math.log10(hi)).map(lambda e: 10.0 ** e)


@st.composite
def parameters(draw):
    hole_d = draw(log_uniform(1e-3, 0.1))
    return DamperParameters(
        packing_ratio=draw(st.floats(1e-3, 0.999)),
        particle_density=draw(log_uniform(10.0, 3e4)),
        particle_diameter=hole_d * draw(st.floats(1e-3, 0.999)),
        restitution=draw(st.floats(0.0, 1.0)),
        particle_friction=draw(st.floats(0.0, 5.0)),
        wall_friction=draw(st.floats(0.0, 5.0)),
        strain_rate_invariant=draw(log_uniform(1e-3, 1e6)),
        hole_diameter=hole_d,
        hole_depth=draw(log_uniform(1e-4, 1.0)),
        gas_density=draw(st.floats(0.0, 10.0)),
        gravity=draw(log_uniform(0.1, 100.0)),
        coefficient_set=draw(st.integers(0, 1)),
        amplitude_mode=draw(st.integers(0, 1)),
        frequency_source=draw(st.integers(0, 1)),
    )


EPS = 2.0 ** -52

velocities = st.one_of(st.just(0.0), st.floats(-100.0, 100.0),
                       log_uniform(1e-9, 10.0).map(lambda x: -x))
steps = st.lists(st.tuples(velocities, log_uniform(0.01, 1e4), log_uniform(1e-6, 1e-1)),
                 min_size=1, max_size=12)


@pytest.mark.slow
@settings(max_examples=1500, deadline=None)
@given(parameters(), steps)
def test_outputs_dissipate_split_and_stay_finite(p, seq):
    core = DamperCore(p, seq[0][1])
    t, powers = 0.0, []
    for v, f, h in seq:
        out = core.step(t, h, v, f)
        values = out._asdict()
        bad = {k: x for k, x in values.items() if not math.isfinite(x)}
        assert not bad, f"non-finite outputs {bad} for v={v}, f={f}, {p}"
        assert out.power >= 0.0, f"power {out.power} < 0"
        assert out.force * v <= 0.0, f"force {out.force} pushes along v = {v}"
        # the force is the total dashpot's, -c_eq v (c_eq from eq 14, not from the
        # parts): the parts' round-off, 2 eps of |c_eq v|
        assert math.isclose(out.force, -out.damping * v, rel_tol=4 * EPS, abs_tol=1e-300), \
            f"force {out.force} vs -c_eq v = {-out.damping * v}"
        # and the wall's share over the bottom's is Janssen's epsilon (eq 20)
        assert math.isclose(out.damping_lateral,
                            split_ratio(janssen_exponent(p)) * out.damping_bottom,
                            rel_tol=8 * EPS, abs_tol=1e-300), "Janssen split"
        assert math.isclose(out.damping_bottom + out.damping_lateral, out.damping,
                            rel_tol=1e-14, abs_tol=1e-300), "damping split"
        assert math.isclose(out.damping_collision + out.damping_friction, out.damping,
                            rel_tol=1e-15, abs_tol=1e-300), "eq 14"
        assert out.damping_bottom >= 0.0 and out.damping_lateral >= 0.0
        assert out.in_validity in (0.0, 1.0)
        powers.append(out.power * h)
        t += h
    assert math.isclose(core.outputs.energy, math.fsum(powers), rel_tol=1e-12,
                        abs_tol=1e-300), "energy = sum of power*h"


@settings(max_examples=500, deadline=None)
@given(parameters())
def test_epsilon_limits(p):
    x = janssen_exponent(p)
    eps = split_ratio(x)
    assert math.isfinite(eps) and eps >= 0.0
    # shallow: eps -> x/2 -> 0; deep: eps -> x - 1 (error e^-x (x) / (1 - e^-x))
    if x < 1e-2:
        assert math.isclose(eps, x / 2, rel_tol=x), f"x={x}: eps={eps}"
    if x > 40.0:
        assert math.isclose(eps, x - 1.0, rel_tol=1e-15), f"x={x}: eps={eps}"


@settings(max_examples=300, deadline=None)
@given(st.floats(1e-4, 0.2), st.floats(1e-3, 0.5))
def test_epsilon_goes_to_zero_for_shallow_holes(mu_w, depth_factor):
    """Shrinking the depth with everything else fixed drives epsilon to 0 like x/2."""
    previous = None
    for k in range(6):
        p = DamperParameters(wall_friction=mu_w, hole_depth=0.012 * depth_factor * 10.0 ** -k)
        eps = split_ratio(janssen_exponent(p))
        if previous is not None:
            assert eps < previous, "epsilon must fall as the hole gets shallower"
        previous = eps
    assert previous < 1e-5 * 0.2 * 0.012 / 0.01 * 4, previous
