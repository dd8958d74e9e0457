"""The pure damper model against hand arithmetic and the spec's worked values."""

import math

import numpy as np
import pytest

from damper_fmu.component.model import DamperParameters, ParameterError, PARAMETER_INFO, coefficients, \
    evaluate, janssen_coefficient, janssen_exponent, particle_mass, radial_distribution, \
    split_ratio, static_forces

# Spec section 8 (default parameters, f = 12 Hz); printed to 6 significant digits.
RTOL_PRINTED = 5e-6

SPEC_COEFFICIENTS = {
    0: (0.779947, 0.0890391, 0.0101647, 9.9957, 14.6244, 21.3964),
    1: (1.55989, 0.356156, 0.0203295, 13.0454, 24.9096, 11.8909),
}
SPEC_DAMPING = {  # V: {set: (c_c, c_f, c_eq)}
    0.001: {0: (0.0247528, 0.0100103, 0.0347631), 1: (0.0496837, 0.0130703, 0.062754)},
    0.01: {0: (0.0788749, 0.101398, 0.180273), 1: (0.159531, 0.132933, 0.292464)},
    0.1: {0: (0.255223, 1.12442, 1.37964), 1: (0.528255, 1.54175, 2.07)},
}


def test_radial_distribution_at_a_rational_packing():
    """eq 2 at alpha_p = 0.4: 1/0.6 + 1.5 * 0.4/0.36 + 0.5 * 0.16/0.216 = 100/27."""
    assert radial_distribution(0.4) == pytest.approx(100 / 27, rel=4e-16), "g_p(0.4)"


@pytest.mark.parametrize("cset", [0, 1])
def test_the_damping_is_the_two_series_in_the_amplitude(cset):
    """eqs 5, 10, 14 as polynomials in V: the collision part's coefficients of V^1/2,
    V, V^3/2 and the friction part's of V, V^2, V^3, recovered from the model's
    own output at three amplitudes (a 3 x 3 solve, no formula retyped), are the
    coefficient table's (which the spec's worked values check)."""
    p = DamperParameters(coefficient_set=cset, amplitude_mode=1)
    f = 12.0
    c1, c2, c3, c11, c21, c31 = coefficients(p, f)[:6]
    V = [1e-3, 4e-3, 9e-3]                  # inside the series' validity, unclamped
    rs = [evaluate(p, v, f) for v in V]
    eps = np.finfo(float).eps
    for part, basis, want in (("collision", lambda v: [v ** 0.5, v, -v ** 1.5], (c1, c2, c3)),
                              ("friction", lambda v: [v, v ** 2, -v ** 3], (c11, c21, c31))):
        M = np.array([basis(v) for v in V])
        got = np.linalg.solve(M, [getattr(r, part) for r in rs])
        # round-off: cond(M) eps, relative to the largest term; a small term's
        # coefficient is that much less certain
        terms = np.abs(np.array(want) * M[-1])
        tol = np.linalg.cond(M) * eps * terms.max() / terms
        for k, (g, w) in enumerate(zip(got, want)):
            assert abs(g / w - 1) <= tol[k], f"{part} coefficient {k + 1}: {g} vs {w} " \
                f"(tolerance {tol[k]:.1e})"
    for r in rs:
        # the split by the spec's worked epsilon (0.380777, section 8)
        assert r.lateral / r.bottom == pytest.approx(0.380777, rel=RTOL_PRINTED), "eq 20"


def test_spec_worked_values():
    """Spec section 8: m_p, J, x, epsilon, static forces."""
    p = DamperParameters()
    checks = {
        "m_p [kg]": (particle_mass(p), 6.40885e-3),
        "J": (janssen_coefficient(p.particle_friction), 0.712652),
        "x": (janssen_exponent(p), 0.684146),
        "epsilon": (split_ratio(janssen_exponent(p)), 0.380777),
        "f_b [N]": (static_forces(p)[0], 45.5329e-3),
        "f_w [N]": (static_forces(p)[1], 17.3379e-3),
    }
    for name, (got, spec) in checks.items():
        assert got == pytest.approx(spec, rel=RTOL_PRINTED), f"{name}: {got} vs spec {spec}"


@pytest.mark.parametrize("cset", [0, 1])
def test_spec_coefficient_table(cset):
    got = coefficients(DamperParameters(coefficient_set=cset), 12.0)[:6]
    for name, g, spec in zip(("c1", "c2", "c3", "c11", "c21", "c31"), got,
                             SPEC_COEFFICIENTS[cset]):
        assert g == pytest.approx(spec, rel=RTOL_PRINTED), f"set {cset} {name}: {g} vs {spec}"


@pytest.mark.parametrize("V", sorted(SPEC_DAMPING))
@pytest.mark.parametrize("cset", [0, 1])
def test_spec_damping_table(V, cset):
    r = evaluate(DamperParameters(coefficient_set=cset), V, 12.0)
    for name, g, spec in zip(("c_c", "c_f", "c_eq"), (r.collision, r.friction, r.total),
                             SPEC_DAMPING[V][cset]):
        assert g == pytest.approx(spec, rel=RTOL_PRINTED), f"set {cset} V={V} {name}"


def test_consistent_set_differs_exactly_as_specified():
    """Set 1 vs 0: (1+e)/(1-e) on K1, factor 2 on K2's collisional term, 1/4 on c3, c31."""
    p0, p1 = DamperParameters(), DamperParameters(coefficient_set=1)
    c0, c1 = coefficients(p0, 12.0), coefficients(p1, 12.0)
    assert c1.alpha / c0.alpha == pytest.approx(1.6 / 0.4, rel=1e-14), "K1 factor (1+e)/(1-e)"
    gp = radial_distribution(0.4)
    k2_ratio = (0.4 + 2 * 1.6 * 0.16 * gp) / (0.4 + 1.6 * 0.16 * gp)
    assert c1.alpha1 / c0.alpha1 == pytest.approx(k2_ratio, rel=1e-14), "K2 factor 2"
    assert c1.c3 / c1.c2 == pytest.approx(c1.alpha ** 0.5 / 4 / 12 ** 0.5, rel=1e-14), \
        "set 1: c3 carries cbar, not 4 cbar"


def test_erratum_e1_units_scale_with_sqrt_frequency():
    """E1: c11 grows as f^(+1/2) (c11 V in N.s/m), c31 falls as f^(-1/2)."""
    p = DamperParameters()
    a, b = coefficients(p, 10.0), coefficients(p, 40.0)
    assert b.c11 / a.c11 == pytest.approx(2.0, rel=1e-14), "c11 ~ f^(1/2)"
    assert b.c31 / a.c31 == pytest.approx(0.5, rel=1e-14), "c31 ~ f^(-1/2)"
    assert b.c21 == pytest.approx(a.c21, rel=1e-14), "c21 independent of f"


def test_clamping_at_large_amplitude():
    """E4: at large V alpha/f the truncated series would go negative; it is clamped."""
    p = DamperParameters()
    r = evaluate(p, 50.0, 12.0)
    assert r.friction_clamped and r.friction == 0.0, f"friction not clamped: {r}"
    assert r.total >= 0.0 and not r.in_validity, f"{r}"


def test_split_ratio_limits():
    """epsilon -> x/2 for shallow holes, x - 1 for deep ones, continuous at 1e-3."""
    for x in (1e-9, 1e-6, 1e-4):
        assert split_ratio(x) == pytest.approx(x / 2, rel=x), f"x={x}"
    assert split_ratio(0.0) == 0.0, "mu_w = 0 gives no wall share"
    for x in (30.0, 60.0):
        assert split_ratio(x) == pytest.approx(x - 1, rel=1e-12), f"x={x}"
    below, above = split_ratio(1e-3 * (1 - 1e-12)), split_ratio(1e-3 * (1 + 1e-12))
    assert above == pytest.approx(below, rel=1e-11), "series and closed form meet at 1e-3"


def test_static_forces_sum_to_weight_and_shallow_limit():
    p = DamperParameters()
    f_b, f_w = static_forces(p)
    weight = particle_mass(p) * p.gravity
    assert f_b + f_w == pytest.approx(weight, rel=1e-15), "f_b + f_w = W (E2)"
    shallow = DamperParameters(wall_friction=0.0)
    assert static_forces(shallow) == (pytest.approx(weight, rel=1e-15), 0.0), \
        "no wall friction: the bottom carries all"
    # ratio of the static forces is the split ratio (E3)
    assert f_w / f_b == pytest.approx(split_ratio(janssen_exponent(p)), rel=1e-12)


BAD_VALUES = {
    "packing_ratio": [0.0, 1.0, -0.1, float("nan")],
    "particle_density": [0.0, -1.0, float("inf")],
    "particle_diameter": [0.0, 0.01, 0.02],
    "restitution": [-0.01, 1.01],
    "particle_friction": [-0.1],
    "wall_friction": [-0.1],
    "strain_rate_invariant": [0.0, -5.0],
    "hole_diameter": [0.0, -0.01, 2e-4],   # 2e-4 is below particle_diameter
    "hole_depth": [0.0, -1.0],
    "gas_density": [-1.0],
    "gravity": [0.0, -9.81],
    "coefficient_set": [2, -1, 0.5],
    "amplitude_mode": [3],
    "frequency_source": [-1],
    "damping_scale": [0.0, -1.0, 100.5],
    "packing_definition": [2, 1.0],
    "bulk_packing": [0.29, 0.75],
    "bed_model": [-1, 3],
    "bed_restitution": [-0.1, 1.0],
    "lid": [2],
    "table_file": [3, None],
}


@pytest.mark.parametrize("name,value", [(n, v) for n, vs in BAD_VALUES.items() for v in vs])
def test_parameters_reject_out_of_range(name, value):
    with pytest.raises(ParameterError) as info:
        DamperParameters(**{name: value})
    err = info.value
    blamed = "particle_diameter" if name == "hole_diameter" and value > 0 else name
    assert err.name == blamed, f"blamed {err.name} for {name}={value}"
    assert blamed in str(err) and repr(err.value) in str(err), str(err)
    assert PARAMETER_INFO[blamed].allowed.split()[0] in str(err), str(err)


def test_parameters_are_frozen_and_warn():
    p = DamperParameters(packing_ratio=0.8)
    with pytest.raises(AttributeError):
        p.packing_ratio = 0.5
    assert any("random close packing" in w for w in p.warnings()), p.warnings()
    assert DamperParameters().warnings() == [], "defaults are not doubtful"


@pytest.mark.parametrize("side,valid", [(-1, True), (+1, False)])
def test_validity_boundary_of_the_friction_series(side, valid):
    """in_validity switches exactly at x_f = 1 (spec section 6). At x = 1 the series
    are c11 V (1 + x - x^2) > 0 (set 0), so nothing is clamped there."""
    p = DamperParameters()
    f = 12.0
    c = coefficients(p, f)
    V = (1.0 + side * 1e-9) / math.sqrt(c.alpha1 / f)          # x_f = 1 -/+ 1e-9
    r = evaluate(p, V, f)
    assert r.series_x_friction == pytest.approx(1.0 + side * 1e-9, rel=1e-12), r
    assert r.series_x_collision < 1.0 and not r.collision_clamped and not r.friction_clamped, r
    assert r.in_validity is valid, f"x_f = {r.series_x_friction!r}: in_validity {r.in_validity}"


@pytest.mark.parametrize("side,valid", [(-1, True), (+1, False)])
def test_validity_boundary_of_the_collision_series(side, valid):
    """in_validity switches exactly at x_c = 1; a huge I_2D makes x_f negligible."""
    p = DamperParameters(strain_rate_invariant=1e14)
    f = 12.0
    c = coefficients(p, f)
    V = (1.0 + side * 1e-9) ** 2 * f / c.alpha                  # x_c = sqrt(alpha V / f)
    r = evaluate(p, V, f)
    assert r.series_x_collision == pytest.approx(1.0 + side * 1e-9, rel=1e-12), r
    assert r.series_x_friction < 1.0 and not r.collision_clamped and not r.friction_clamped, r
    assert r.in_validity is valid, f"x_c = {r.series_x_collision!r}: in_validity {r.in_validity}"
