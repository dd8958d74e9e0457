"""Co-simulation master: backends, couplings, split, the passivity monitor."""

import dataclasses

import numpy as np
import pytest

from beam_host.case import Hole, default_case
from beam_host.solvers.coupling import CouplingError, CouplingUnstable, Monolithic
from beam_host.solvers.cosim import Master
from beam_host.dampers import hole_parameters, open_bank
from beam_host.experiments.stepped import stepped_sine
from beam_host.structures.structure import assemble


def forced_run(case, backend, coupling, h, duration, f=11.8, fmu_path=None, split=True):
    with open_bank(backend, hole_parameters(case), f, fmu_path) as bank:
        s = assemble(case, "loaded", bank.particle_masses)
        master = Master(s, bank, coupling, split=split, rho_inf=case.rho_inf)
        seg = master.advance(int(round(duration / h)), h, s.force_vector(6), 1.0, f)
        return seg, bank.energies(), master


def test_fmu_and_inprocess_backends_agree_bit_for_bit(fmu_path):
    """0.5 s forced run with four holes: the FMU runs the same code on the same
    doubles, so the histories are identical; the FMU layer adds no error."""
    case = default_case()
    a, ea, _ = forced_run(case, "inprocess", "implicit", 1e-4, 0.5)
    b, eb, _ = forced_run(case, "fmu", "implicit", 1e-4, 0.5, fmu_path=fmu_path)
    np.testing.assert_array_equal(a.time, b.time, err_msg="time grid")
    np.testing.assert_array_equal(b.acceleration, a.acceleration,
                                  err_msg="accelerations at P1..P6")
    np.testing.assert_array_equal(b.displacement, a.displacement, err_msg="displacements")
    np.testing.assert_array_equal(eb, ea, err_msg="dissipated energies")
    assert np.all(ea > 0), f"nothing dissipated: {ea}"


def test_time_is_t0_plus_n_h():
    case = default_case()
    seg, _, master = forced_run(case, "inprocess", "implicit", 3e-4, 0.03)
    n = len(seg.time) - 1
    assert np.array_equal(seg.time, 3e-4 * np.arange(n + 1)), "time must be t0 + n h"
    assert master.t == n * 3e-4


@pytest.mark.slow
@pytest.mark.parametrize("coupling,order", [("implicit", 1.0), ("explicit", 1.0)])
def test_couplings_converge_to_the_monolithic_reference(coupling, order):
    case = default_case()
    steps = [4e-4, 2e-4, 1e-4, 5e-5]
    errors = []
    for h in steps:
        ref, _, _ = forced_run(case, "inprocess", "monolithic", h, 0.2)
        got, _, _ = forced_run(case, "inprocess", coupling, h, 0.2)
        tip_ref, tip = ref.displacement[:, 5], got.displacement[:, 5]
        errors.append(np.max(np.abs(tip - tip_ref)) / np.max(np.abs(tip_ref)))
    slope = np.polyfit(np.log(steps), np.log(errors), 1)[0]
    assert slope == pytest.approx(order, abs=0.15), f"{coupling}: order {slope:.3f}, {errors}"
    assert errors[-1] < errors[0] / 6, errors


def test_monolithic_reference_raises_when_it_does_not_converge():
    """The reference can fail: two iterations are not enough at a 1 ms step."""
    case = default_case()
    old = Monolithic.MAX_ITERATIONS
    Monolithic.MAX_ITERATIONS = 2
    try:
        with pytest.raises(CouplingError, match="did not converge in 2 iterations"):
            forced_run(case, "inprocess", "monolithic", 1e-3, 0.05)
    finally:
        Monolithic.MAX_ITERATIONS = old


@pytest.mark.slow
def test_default_step_loaded_tip_frf_peak_within_half_percent_of_reference():
    case = default_case()
    freqs = [11.8, 12.0, 12.2]          # around the loaded peak (12.0 Hz on a 0.2 Hz grid)
    peaks = {}
    for coupling in ("implicit", "monolithic"):
        r = stepped_sine(case.with_options(backend="inprocess", coupling=coupling), "loaded", freqs)
        peaks[coupling] = np.max(np.abs(r.H[:, 5]))
        assert not r.unsettled, f"{coupling}: unsettled at {r.unsettled}"
    assert peaks["implicit"] == pytest.approx(peaks["monolithic"], rel=5e-3), peaks


def test_split_equals_unsplit_to_round_off():
    case = default_case()
    for coupling in ("implicit", "explicit"):
        a, ea, _ = forced_run(case, "inprocess", coupling, 1e-4, 0.2, split=True)
        b, eb, _ = forced_run(case, "inprocess", coupling, 1e-4, 0.2, split=False)
        # Round-off: ~1e-16 per operation, amplified by the Woodbury solve's
        # conditioning and carried through 2000 nonlinear steps; any modelling
        # difference between the two would show at O(1).
        scale = np.max(np.abs(a.displacement))
        np.testing.assert_allclose(a.displacement, b.displacement, rtol=0, atol=1e-10 * scale,
                                   err_msg=f"{coupling}: F_b, F_w apart vs together")
        np.testing.assert_allclose(ea, eb, rtol=1e-10,
                                   err_msg=f"{coupling}: dissipated energies, split vs not")


def big_hole_case():
    """Large, densely packed holes: strong dampers that explicit coupling cannot hold."""
    case = default_case()
    holes = tuple(Hole(h.position, 0.03, 0.014) for h in case.holes)
    return dataclasses.replace(case, packing_ratio=0.9, holes=holes)


def test_explicit_instability_is_detected_and_implicit_is_stable():
    case = big_hole_case()
    for coupling in ("explicit", "implicit"):
        with open_bank("inprocess", hole_parameters(case), 11.0) as bank:
            s = assemble(case, "loaded", bank.particle_masses)
            master = Master(s, bank, coupling, rho_inf=case.rho_inf)
            u0 = np.linalg.solve(s.K, s.force_vector(6))
            master.set_state(u0 * 0.005 / (s.points[:, 5] @ u0))
            if coupling == "explicit":
                with pytest.raises(CouplingUnstable, match="implicit.*smaller --step"):
                    master.advance(100, 5e-3, damper_frequency=11.0)
            else:
                seg = master.advance(100, 5e-3, damper_frequency=11.0)
                assert np.all(np.isfinite(seg.displacement)), "implicit: not finite"
                assert np.max(np.abs(seg.displacement[-1])) < 0.005, \
                    "implicit: the release did not decay"
