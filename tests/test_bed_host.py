"""The host with bouncing beds (bed_model = 1): rigid masses, coupling,
convergence, the describing function against the stepped sine, the CLI."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

import beam_host as bh
from beam_host.case import Hole
from beam_host.solvers.coupling import CouplingUnstable
from beam_host.solvers.cosim import Master
from damper_fmu.component.model import DamperParameters, particle_mass


@pytest.fixture(scope="module")
def case():
    return bh.default_case().with_options(backend="inprocess").with_options(bed_model=1)


def forced(case, coupling, h, duration, amplitude, f):
    with bh.open_bank(case.backend, bh.hole_parameters(case), f) as bank:
        s = bh.assemble(case, "loaded", bank.rigid_masses)
        master = Master(s, bank, coupling, rho_inf=case.rho_inf)
        seg = master.advance(int(round(duration / h)), h, s.force_vector(6), amplitude, f)
        return seg, bank.energies()


def test_the_structure_carries_rigid_mass_not_particle_mass(case):
    with bh.open_bank("inprocess", bh.hole_parameters(case), 12.0) as bank:
        m = particle_mass(DamperParameters(**case.damper_parameters(0)))
        np.testing.assert_array_equal(bank.particle_masses, m, err_msg="particle_mass")
        np.testing.assert_array_equal(bank.rigid_masses, 0.0, err_msg="rigid_mass of a bed")
        assert bank.force_coupled.all(), bank.force_coupled
        loaded = bh.assemble(case, "loaded", bank.rigid_masses)
    np.testing.assert_array_equal(loaded.M, bh.assemble(case, "empty").M,
                                  err_msg="the bed's inertia is inside the FMU")


@pytest.mark.slow
def test_below_gamma_1_beds_ride_as_rigid_masses_and_converge_to_the_reference(case):
    """0.05 N at 30 Hz: Gamma ~ 0.016 at the holes. The beds dissipate nothing;
    the co-simulation (the bed's force held over the step in the implicit
    scheme) converges to the monolithic reference at second order (the held
    force is a centred estimate of -m a), and to the rigidly loaded beam."""
    f, steps, errors = 30.0, [4e-4, 2e-4, 1e-4, 5e-5], []
    for h in steps:
        ref, e_ref = forced(case, "monolithic", h, 0.2, 0.05, f)
        got, e_got = forced(case, "implicit", h, 0.2, 0.05, f)
        assert np.all(e_ref == 0) and np.all(e_got == 0), (e_ref, e_got)
        errors.append(np.max(np.abs(got.displacement[:, 5] - ref.displacement[:, 5]))
                      / np.max(np.abs(ref.displacement[:, 5])))
    slope = np.polyfit(np.log(steps), np.log(errors), 1)[0]
    assert slope == pytest.approx(2.0, abs=0.15), f"order {slope:.3f}: {errors}"
    # the rigidly loaded beam: the same physics, its inertia weighted by generalized-
    # alpha at t_n+1-alpha_m where the held force is the step's mean: they differ at
    # first order in w h
    with bh.open_bank("inprocess", bh.hole_parameters(case), f) as bank:
        rigid = bh.assemble(case, "loaded", bank.particle_masses)
    h = steps[-1]
    seg = Master(rigid, None, rho_inf=case.rho_inf).advance(
        int(round(0.2 / h)), h, rigid.force_vector(6), 0.05, f)
    wh = 2 * math.pi * f * h
    np.testing.assert_allclose(got.displacement[:, 5], seg.displacement[:, 5], rtol=0,
                               atol=wh * np.max(np.abs(seg.displacement[:, 5])),
                               err_msg="beds at rest vs the rigidly loaded beam")


@pytest.mark.slow
def test_with_impacts_the_co_simulation_converges_as_the_step_shrinks(case):
    """1 N at 11.8 Hz (Gamma ~ 30 at the tip): the beds fly and strike. The
    interval-mode monolithic iteration has no fixed point when an impact falls
    at a step's end, so the yardstick is the co-simulation at h/8: first order."""
    f = 11.8
    ref, _ = forced(case, "implicit", 1.25e-5, 0.25, 1.0, f)
    steps, errors = [4e-4, 2e-4, 1e-4], []
    for h in steps:
        got, energy = forced(case, "implicit", h, 0.25, 1.0, f)
        k = int(round(h / 1.25e-5))
        errors.append(np.max(np.abs(got.displacement[:, 5] - ref.displacement[::k, 5]))
                      / np.max(np.abs(ref.displacement[:, 5])))
        assert energy.sum() > 0, "no impacts: the test proves nothing"
    slope = np.polyfit(np.log(steps), np.log(errors), 1)[0]
    assert 0.8 <= slope <= 2.2, f"order {slope:.3f}: {errors}"
    assert errors[-1] < 1e-2, f"at the default step {errors[-1]:.3g} from the fine run"


def test_free_vibration_with_beds_is_stable_at_the_default_step(case):
    fv = bh.free_vibration(case, "loaded", 1.0)
    assert np.all(np.isfinite(fv.acceleration)), "not finite"
    assert fv.damper_energy.sum() > 0.3 * fv.initial_energy, \
        f"the beds took only {fv.damper_energy.sum() / fv.initial_energy:.2f} of the energy"
    assert fv.final_energy < 0.3 * fv.initial_energy, "the release did not decay"


def test_beds_heavier_than_the_structure_at_the_hole_are_reported_not_run(case):
    big = case.with_options(packing_ratio=0.9,
                            holes=tuple(Hole(h.position, 0.03, 0.014) for h in case.holes))
    with pytest.raises(CouplingUnstable, match="outweighs the structure's moving mass"):
        bh.free_vibration(big, "loaded", 0.2)


@pytest.mark.parametrize("freqs,bound,gas", [([11.0, 11.76, 12.5], 0.10, True),
                                             ([74.0, 75.67, 77.0], 0.10, False)])
@pytest.mark.slow
def test_harmonic_balance_with_the_describing_function_matches_the_stepped_sine(
        case, freqs, bound, gas):
    """Near the first two peaks |H| at the tip by harmonic balance (the bed's
    describing function) within 10 % of the stepped sine's (docs/validation.md:
    within 5.1 % and 7.5 % over five frequencies each). Mode 2 dry: in the gas
    the bed at 77 Hz does not settle to a periodic response (still moving after
    1200 periods; damper-model.md section 11), where harmonic balance has no
    steady state to match."""
    if not gas:
        case = case.with_options(gas_drag=0)
    td = bh.stepped_sine(case, "loaded", freqs, bh.Protocol("seeded", max_periods=400))
    hb = bh.compute_frf(case, freqs, "hb", refine=False)
    assert not td.unsettled, td.unsettled
    np.testing.assert_allclose(np.abs(hb.H_loaded[:, 5]), np.abs(td.H[:, 5]), rtol=bound,
                               err_msg="hb vs stepped sine with beds")


@pytest.mark.slow
def test_free_and_frf_cosim_with_beds_through_the_fmu(fmu_path, tmp_path):
    base = [sys.executable, "-m", "beam_host"]
    done = subprocess.run(base + ["free", "--bed-model", "1", "--duration", "1.1", "--fmu",
                                  str(fmu_path), "--out", str(tmp_path / "free")],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    free = json.loads((tmp_path / "free" / "summary.json").read_text())
    assert free["energy"]["damper_dissipation"] > 0, free
    done = subprocess.run(base + ["frf", "--bed-model", "1", "--fmin", "40", "--fmax", "44",
                                  "--df", "2", "--fmu", str(fmu_path), "--workers", "1",
                                  "--out", str(tmp_path / "frf")],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / "frf" / "summary.json").read_text())
    assert summary["method"] == "cosim" and "bouncing bed" in summary["case"], summary["case"]
    # far from a resonance the beds rest: the seeds (discrete rigid describing
    # function) are exact and accepted
    assert summary["seed_rejected_loaded"] == [], summary["seed_rejected_loaded"]


@pytest.mark.slow
def test_an_unstable_seed_is_rejected_though_it_is_periodic():
    """Packing 0.9 at 11.2 Hz: the fixed point c = c_eq(V(c)) has three solutions
    on the time stepping (the damped one, |H_tip| 1.49; one with every series
    clamped, 59.3; and between them one with three holes clamped, 43.1, where
    the amplitude map's slope exceeds 1). A seed on the middle one passes the
    one-period periodicity check, but its perturbation grows: it is rejected,
    listed as unstable, dwells on, and settles on the damped branch. The other
    two are stable and accepted."""
    import scipy.linalg
    import scipy.optimize

    from beam_host.solvers.harmonic import DampingCurve, Discretized
    from beam_host.experiments.stepped import Seeds, min_steps

    case = bh.default_case().with_options(backend="inprocess", packing_ratio=0.9)
    disc = Discretized(case.step, min_steps("loaded"), case.rho_inf)
    f = 11.2
    k_m, s_v, s_a = disc(f)
    with DampingCurve.open("inprocess", bh.hole_parameters(case), discretization=disc) as curve:
        s = bh.assemble(case, "loaded", curve.rigid_masses)
        A, P, p = s.K + k_m * s.M + s_v * s.C0, s.holes, s.force_vector(6)

        def X_of(c):
            return scipy.linalg.solve(A + s_v * (P * c) @ P.T, p)

        def residual(c):
            return c - curve(np.abs(s_v * (P.T @ X_of(c))), f)

        starts = {"damped": np.full(4, 13.0), "middle": np.array([1.2, 0, 0, 0]),
                  "clamped": np.zeros(4)}
        solutions = {}
        for name, c0 in starts.items():
            c = scipy.optimize.fsolve(residual, c0, xtol=1e-13)
            assert np.max(np.abs(residual(c))) < 1e-8, (name, residual(c))
            solutions[name] = (c, -1j * X_of(c))
    heights = {n: abs(s_a * (s.points.T @ X)[5]) for n, (c, X) in solutions.items()}
    assert heights["damped"] < 2 < 40 < heights["middle"] < 50 < heights["clamped"], heights
    for name, (c, X) in solutions.items():
        seeds = Seeds(np.array([f]), X[None, :], np.array([s_v]), np.array([s_a]),
                      c[None, :], [])
        r = bh.stepped_sine(case, "loaded", [f], bh.Protocol("seeded"), seeds=seeds)
        if name == "middle":
            assert r.seed_unstable == [f] and r.seed_rejected == [f], (r.seed_unstable, name)
            assert abs(r.H[0, 5]) == pytest.approx(heights["damped"], rel=1e-2), \
                "the dwell from the unstable orbit settles on the damped branch"
        else:
            assert r.seed_rejected == [] and r.seed_unstable == [], (name, r.seed_rejected)
            assert abs(r.H[0, 5]) == pytest.approx(heights[name], rel=1e-3), name
