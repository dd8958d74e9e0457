"""FE beam against closed forms: Euler-Bernoulli frequencies, the static
tip-load deflection, convergence order, mass shifts, Rayleigh damping."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from beam_host.structures.beam import bare_beam, euler_bernoulli_frequencies, natural_frequencies
from beam_host.case import default_case
from beam_host.structures.structure import assemble
from damper_fmu.component.model import DamperParameters, particle_mass

EPS = np.finfo(float).eps


@pytest.fixture(scope="module")
def modes_json(fmu_path):
    done = subprocess.run([sys.executable, "-m", "beam_host", "modes", "--json", "--fmu",
                           str(fmu_path)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def test_bare_beam_first_five_within_the_documented_error(modes_json):
    exact = euler_bernoulli_frequencies(default_case())
    np.testing.assert_allclose(exact, [11.96, 74.95, 209.87, 411.27, 679.86], rtol=5e-4,
                               err_msg="closed form vs the spec's table (printed to 4-5 digits)")
    assert set(modes_json) == {"bare", "empty", "loaded"}
    assert all(len(v) == 5 for v in modes_json.values())
    np.testing.assert_allclose(modes_json["bare"], exact, rtol=1e-3,
                               err_msg="FE bare beam vs Euler-Bernoulli: the spec's 0.1 %")
    # docs/host.md: within 1.1e-5 with 40 elements; consistent mass bounds from above
    errors = np.array(modes_json["bare"]) / exact - 1
    assert np.all(errors > 0) and np.all(errors <= 1.1e-5), \
        f"FE errors {errors} not within the documented (0, 1.1e-5]"


def test_first_frequency_converges_at_fourth_order():
    case = default_case()
    exact = euler_bernoulli_frequencies(case, 1)[0]
    sizes = [2, 3, 4, 6, 8]          # the asymptotic range (1 element is pre-asymptotic)
    errors = [natural_frequencies(bare_beam(case, n), 1)[0][0] / exact - 1 for n in sizes]
    assert all(e > 0 for e in errors), f"consistent mass gives upper bounds: {errors}"
    slope = np.polyfit(np.log(1.0 / np.array(sizes)), np.log(errors), 1)[0]
    assert slope == pytest.approx(4.0, abs=0.2), f"order {slope:.3f}, errors {errors}"


def test_static_tip_load_deflection_is_exact_between_nodes():
    """w(x) = F x^2 (3L - x) / (6 E I) under a tip load F: a cubic, which Hermite
    cubics reproduce exactly, also between nodes. Only round-off remains:
    eps cond(K) relative."""
    case = default_case()
    beam = bare_beam(case)
    E, I, L = case.beam.youngs_modulus, case.beam.second_moment, case.beam.length
    u = np.linalg.solve(beam.K, beam.attachment(L))
    bound = EPS * np.linalg.cond(beam.K)
    for x in (0.0125, 0.1, 0.37, 0.5, 0.92, 0.999, 1.0):   # mostly not nodes (0.025 m apart)
        exact = x * x * (3 * L - x) / (6 * E * I)
        got = beam.attachment(x) @ u
        assert abs(got / exact - 1) <= bound, \
            f"x = {x}: deflection {got} vs {exact} ({got / exact - 1:.3g} > {bound:.3g})"
    assert np.allclose(beam.attachment(0.0), 0.0), "clamped end does not move"
    tip = beam.attachment(1.0)
    assert tip[-2] == 1.0 and np.count_nonzero(tip) == 1, "the tip is the last node's w"
    with pytest.raises(ValueError, match="outside the beam"):
        beam.attachment(1.5)


def test_empty_and_loaded_shift_as_the_masses_say(modes_json):
    """First-order perturbation: df_k/f_k = -1/2 sum dm_j phi_k(x_j)^2 (mass-normalised)."""
    case = default_case()
    bare = bare_beam(case)
    f_bare, phi = natural_frequencies(bare, 5)
    removed = [-case.beam.density * h.volume for h in case.holes]
    added = [particle_mass(DamperParameters(**case.damper_parameters(j)))
             for j in range(len(case.holes))]
    at = np.column_stack([bare.attachment(h.position) for h in case.holes])
    shape2 = (at.T @ phi) ** 2                     # (holes, modes)
    pred_empty = -0.5 * np.array(removed) @ shape2
    pred_loaded = -0.5 * (np.array(removed) + np.array(added)) @ shape2
    got_empty = np.array(modes_json["empty"]) / f_bare - 1
    got_loaded = np.array(modes_json["loaded"]) / f_bare - 1
    assert np.all(got_empty > 0) and np.all(got_loaded < 0), (got_empty, got_loaded)
    # second-order terms: (relative shift)^2 ~ 1e-4 of the frequency
    np.testing.assert_allclose(got_empty, pred_empty, rtol=0.05, atol=2e-4,
                               err_msg="empty: removed aluminium raises the frequencies")
    np.testing.assert_allclose(got_loaded, pred_loaded, rtol=0.05, atol=2e-4,
                               err_msg="loaded: powder mass lowers them")


def test_rayleigh_damping_gives_zeta_at_both_of_its_modes():
    """Phi^T C0 Phi = diag(2 zeta_k w_k) with zeta = zeta0 exactly at the case's two
    modes (1 and 4); round-off from the eigenvectors: eps (w_max / w_k)^2."""
    case = default_case()
    s = assemble(case, "empty")
    f, phi = s.natural_frequencies()
    w = 2 * math.pi * f
    modal = phi.T @ s.C0 @ phi
    zeta = np.diag(modal) / (2 * w)
    for k in case.damping_modes:
        bound = 10 * EPS * (w[-1] / w[k - 1]) ** 2
        assert abs(zeta[k - 1] / case.zeta - 1) <= bound, \
            f"mode {k}: zeta {zeta[k - 1]!r} vs {case.zeta} (bound {bound:.3g})"
    # Rayleigh damping is diagonal in the modes: zeta_k = a/(2 w_k) + b w_k / 2
    off = modal - np.diag(np.diag(modal))
    assert np.max(np.abs(off)) <= 10 * EPS * np.max(np.abs(modal)) * len(w), \
        "C0 is not diagonal in the undamped modes"
    a = 2 * case.zeta * w[0] * w[3] / (w[0] + w[3])
    b = 2 * case.zeta / (w[0] + w[3])
    # each mode's ratio carries the eigen-solve's 10 ε (w_max/w_k)², largest at mode 1
    np.testing.assert_allclose(zeta[:10], a / (2 * w[:10]) + b * w[:10] / 2,
                               rtol=10 * EPS * (w[-1] / w[0]) ** 2,
                               err_msg="zeta_k of a M + b K")
