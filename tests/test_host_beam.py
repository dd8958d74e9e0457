"""FE beam against Euler-Bernoulli, convergence order, mass shifts (issue 3, criterion 1)."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from beam_host.beam import bare_beam, build_beam, euler_bernoulli_frequencies, \
    natural_frequencies
from beam_host.case import default_case


@pytest.fixture(scope="module")
def modes_json(fmu_path):
    done = subprocess.run([sys.executable, "-m", "beam_host", "modes", "--json", "--fmu",
                           str(fmu_path)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def test_bare_beam_first_five_within_0p1_percent(modes_json):
    exact = euler_bernoulli_frequencies(default_case())
    np.testing.assert_allclose(exact, [11.96, 74.95, 209.87, 411.27, 679.86], rtol=5e-4,
                               err_msg="closed form vs the spec's table")
    assert set(modes_json) == {"bare", "empty", "loaded"}
    assert all(len(v) == 5 for v in modes_json.values())
    np.testing.assert_allclose(modes_json["bare"], exact, rtol=1e-3,
                               err_msg="FE bare beam vs Euler-Bernoulli")


def test_first_frequency_converges_at_fourth_order():
    case = default_case()
    exact = euler_bernoulli_frequencies(case, 1)[0]
    sizes = [2, 3, 4, 6, 8]          # the asymptotic range (1 element is pre-asymptotic)
    errors = [natural_frequencies(bare_beam(case, n), 1)[0][0] / exact - 1 for n in sizes]
    assert all(e > 0 for e in errors), f"consistent mass gives upper bounds: {errors}"
    slope = np.polyfit(np.log(1.0 / np.array(sizes)), np.log(errors), 1)[0]
    assert slope == pytest.approx(4.0, abs=0.2), f"order {slope:.3f}, errors {errors}"


def test_empty_and_loaded_shift_as_the_masses_say(modes_json, fmu_path):
    """First-order perturbation: df_k/f_k = -1/2 sum dm_j phi_k(x_j)^2 (mass-normalised)."""
    case = default_case()
    bare = bare_beam(case)
    f_bare, phi = natural_frequencies(bare, 5)
    removed = [-case.beam.density * h.volume for h in case.holes]
    added = [0.00640884901] * 4                   # m_p per hole, the FMU's particle_mass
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


def test_attachment_reads_and_applies_at_the_same_point():
    beam = bare_beam(default_case(), 10)
    rng = np.random.default_rng(3)
    u = rng.normal(size=beam.ndof)
    for x in (0.0, 0.05, 0.1, 0.37, 0.999, 1.0):
        p = beam.attachment(x)
        # p.u interpolates the deflection; a unit force at x does work p.u
        assert np.isclose(p @ u, u @ p)
    assert np.allclose(beam.attachment(0.0), 0.0), "clamped end does not move"
    tip = beam.attachment(1.0)
    assert tip[-2] == 1.0 and np.count_nonzero(tip) == 1, "the tip is the last node's w"
    with pytest.raises(ValueError, match="outside the beam"):
        beam.attachment(1.5)
