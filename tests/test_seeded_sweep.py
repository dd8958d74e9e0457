"""The seeded stepped sine: exact discrete steady states, the check, sweeps in pieces.

Closed form: driven by F0 sin(w t_n), generalized-alpha has the harmonic
solution u_n = Re(X z^n), z = exp(i w h), with (K + k_m M + s_v C) X = -i F0 p
(``steady_state_symbols``); with dampers in envelope mode c_j = c_eq(|s_v p_j.X|, f)
is constant over a whole period, so the same holds with C + sum c_j p_j p_j^T.
"""

import cmath
import math

import numpy as np
import pytest
import scipy.linalg

from beam_host.case import default_case
from beam_host.solvers.cosim import Master
from beam_host.experiments.frf import stepped_sine_frf
from beam_host.solvers.integrator import alpha_parameters, period_steps, steady_state_symbols
from beam_host.runtime import Runtime
from beam_host.experiments.stepped import Protocol, periodic_state, stepped_sine, steady_state_seeds
from beam_host.structures.structure import assemble


@pytest.mark.parametrize("rho_inf", [1.0, 0.9])
def test_symbols_tend_to_the_continuous_ones_at_second_order(rho_inf):
    """k_m, s_v, |s_a| at second order; arg s_a is the acceleration's time shift."""
    w = 2 * math.pi * 50.0
    gamma = alpha_parameters(rho_inf)[3]
    hs = np.array([4e-4, 2e-4, 1e-4, 5e-5])
    errors = []
    for h in hs:
        k_m, s_v, s_a = steady_state_symbols(w, h, rho_inf)
        errors.append(max(abs(k_m / -w**2 - 1), abs(s_v / (1j * w) - 1),
                          abs(abs(s_a) / w**2 - 1)))
        shift = -cmath.phase(s_a / -w**2)
        assert shift == pytest.approx((gamma - 0.5) * w * h, rel=2 * w * h, abs=1e-12), \
            f"rho_inf {rho_inf}, h {h}: phase of s_a"
    slope = np.polyfit(np.log(hs), np.log(errors), 1)[0]
    assert slope == pytest.approx(2.0, abs=0.1), f"order {slope:.3f}, errors {errors}"


@pytest.mark.parametrize("f", [3.0, 12.093, 74.0, 431.0])
def test_periodic_state_is_a_period_of_the_time_stepping(f):
    """One period of generalized-alpha steps from periodic_state returns to it.

    Round-off only: the solve loses eps cond(A) in u and v; every step adds
    eps-sized stiff-mode accelerations, eps (w_max / w)^2 relative to a.
    """
    case = default_case()
    s = assemble(case, "empty")
    n, h = period_steps(f, case.step, 512)
    k_m, s_v, _ = steady_state_symbols(2 * math.pi * f, h, case.rho_inf)
    eps = np.finfo(float).eps
    cond = np.linalg.cond(s.K + k_m * s.M + s_v * s.C0)
    w_max2 = scipy.linalg.eigh(s.K, s.M, eigvals_only=True)[-1]
    master = Master(s, rho_inf=case.rho_inf)
    load = s.force_vector(6)
    master.set_harmonic(*periodic_state(s, h, load, 1.0, f, case.rho_inf), 0.0)
    start = master.u.copy(), master.v.copy(), master.a.copy()
    master.advance(n, h, load, 1.0, f, record=False, phase_origin=0.0)
    bounds = (100 * eps * cond, 100 * eps * cond, 100 * eps * w_max2 / (2 * math.pi * f) ** 2)
    for name, x0, x1, bound in zip("uva", start, (master.u, master.v, master.a), bounds):
        err = np.max(np.abs(x1 - x0)) / np.max(np.abs(x0))
        assert err < bound, f"{f} Hz: {name} off by {err:.3g} after one period (> {bound:.3g})"


@pytest.fixture(scope="module")
def case():
    return default_case().with_options(backend="inprocess")


def test_co_simulation_reproduces_the_predicted_steady_state(case):
    """With four dampers in envelope mode the seed is a period of the co-simulation."""
    freqs = np.array([3.0, 12.0, 74.0, 449.0])
    seeds = steady_state_seeds(case, "loaded", freqs)
    r = stepped_sine(case, "loaded", freqs, Protocol("seeded"), seeds=seeds)
    assert r.seed_rejected == [] and r.unsettled == [], (r.seed_rejected, r.unsettled)
    np.testing.assert_array_equal(r.periods, 4, err_msg="priming, the check (it is the "
                                  "measurement), two for the perturbation's decay")
    s = assemble(case, "loaded", r.particle_masses)
    # the seeds are for the sine drive Re(-i F0 z^n); H is relative to the force's phasor
    pred = seeds.s_a[:, None] * (seeds.X @ s.points) / (-1j * case.force_amplitude)
    # round-off through the Woodbury solves and the envelope's prefix sums
    np.testing.assert_allclose(r.H, pred, rtol=0, atol=1e-7 * np.abs(pred).max(),
                               err_msg="measured vs predicted inertance")
    vpred = seeds.s_v[:, None] * (seeds.X @ s.holes) / -1j
    np.testing.assert_allclose(r.hole_velocity, vpred, rtol=0, atol=1e-7 * np.abs(vpred).max(),
                               err_msg="measured vs predicted hole velocities")


@pytest.mark.slow
def test_seeded_equals_the_rigs_protocol_within_the_dwell_tolerance(case):
    freqs = np.arange(10.0, 14.01, 1.0)          # the heavily damped first mode
    seeded = stepped_sine(case, "loaded", freqs, Protocol("seeded"))
    rig = stepped_sine(case, "loaded", freqs, Protocol("continue"))
    assert not rig.unsettled and not seeded.seed_rejected, (rig.unsettled, seeded.seed_rejected)
    # the rig's dwell stops when a period changes by < tol = 1e-3
    np.testing.assert_allclose(np.abs(seeded.H), np.abs(rig.H), rtol=2e-3,
                               err_msg="seeded vs continued stepped sine")
    assert seeded.periods.sum() < rig.periods.sum() / 2, (seeded.periods, rig.periods)


def test_a_wrong_seed_is_caught_and_the_dwell_goes_on(case):
    freqs = np.array([12.0, 13.0])
    seeds = steady_state_seeds(case, "loaded", freqs)
    good = stepped_sine(case, "loaded", freqs, Protocol("seeded"), seeds=seeds)
    seeds.X = 1.05 * seeds.X                   # 5 % too large an amplitude
    bad = stepped_sine(case, "loaded", freqs, Protocol("seeded"), seeds=seeds)
    assert bad.seed_rejected == [12.0, 13.0], bad.seed_rejected
    assert np.all(bad.periods > 6) and not bad.unsettled, (bad.periods, bad.unsettled)
    np.testing.assert_allclose(np.abs(bad.H), np.abs(good.H), rtol=1e-2,
                               err_msg="the dwell from a wrong seed settles near the steady state")


def test_seeds_for_other_frequencies_are_refused(case):
    seeds = steady_state_seeds(case, "empty", [10.0, 11.0])
    with pytest.raises(ValueError, match="other frequencies"):
        stepped_sine(case, "empty", [10.0, 12.0], Protocol("seeded"), seeds=seeds)


class CountingRuntime(Runtime):
    def map(self, fn, jobs, progress=None, sizes=None):
        self.count = len(jobs)
        return super().map(fn, jobs, progress, sizes)


@pytest.mark.slow
def test_sweep_in_pieces_over_a_pool_equals_the_serial_sweep(fmu_path):
    """FMU backend: pieces start from fresh or reset instances; same digits."""
    case = default_case()
    freqs = np.arange(40.0, 61.0, 2.0)
    with CountingRuntime(fmu_path, workers=1) as runtime:
        serial = stepped_sine_frf(case, freqs, runtime=runtime)
    assert runtime.count == 2, "serially one piece per sweep"
    with CountingRuntime(fmu_path, workers=2) as runtime:
        pieces = stepped_sine_frf(case, freqs, runtime=runtime)
    assert runtime.count >= 4, f"{runtime.count} pieces"
    for a, b, what in zip(serial, pieces, ("empty", "loaded")):
        np.testing.assert_array_equal(a.frequency, b.frequency, err_msg=what)
        np.testing.assert_array_equal(a.H, b.H, err_msg=f"{what}: H")
        np.testing.assert_array_equal(a.hole_velocity, b.hole_velocity, err_msg=what)
    assert serial[1].seed_rejected == [] and serial[1].unsettled == [], \
        (serial[1].seed_rejected, serial[1].unsettled)
