"""Harmonic balance against the direct solve and the time domain."""

import numpy as np
import pytest

from beam_host.case import default_case
from beam_host.dampers import hole_parameters
from beam_host.solvers.harmonic import DampingCurve, continuous, harmonic_balance
from beam_host.experiments.stepped import Protocol, stepped_sine
from beam_host.structures.structure import assemble
from damper_fmu.component.model import evaluate
from reference import condition, direct_inertance

EPS = np.finfo(float).eps


def test_hb_on_the_empty_beam_is_the_direct_solve():
    case = default_case()
    s = assemble(case, "empty")
    freqs = np.arange(1.0, 451.0, 7.0)
    r = harmonic_balance(s, freqs, 6)
    # two solves of K - w^2 M + i w C0 (condition up to ~1e7 near resonances)
    cond = condition(s, freqs, continuous)
    np.testing.assert_allclose(r.H, direct_inertance(s, freqs, 6), rtol=100 * cond * EPS,
                               atol=0, err_msg=f"condition {cond:.3g}")


def test_hb_gives_the_inertance_per_newton_at_any_force():
    # |H| is acceleration per newton: the empty (linear) structure's is the same at
    # every force; with powder it changes with the force (amplitude-dependent damping)
    case = default_case().with_options(backend="inprocess")
    s = assemble(case, "empty")
    freqs = np.array([11.0, 12.0, 75.0])
    one, seven = (harmonic_balance(s, freqs, 6, F).H for F in (1.0, 7.0))
    # the same solve with a scaled load: round-off x the solve's condition
    cond = condition(s, freqs, continuous)
    np.testing.assert_allclose(seven, one, rtol=100 * cond * EPS,
                               err_msg=f"empty H at 7 N vs 1 N (condition {cond:.3g})")
    with DampingCurve.open("inprocess", hole_parameters(case)) as curve:
        loaded = assemble(case, "loaded", curve.rigid_masses)
        weak, strong = (harmonic_balance(loaded, freqs, 6, F, curve).H for F in (0.1, 2.0))
    assert np.all(np.abs(strong[:2, 5]) < 0.9 * np.abs(weak[:2, 5])), (weak[:, 5], strong[:, 5])
    assert np.all(np.abs(weak) < 10 * np.abs(one)), "loaded H is not per newton"


def test_hb_fixed_point_is_consistent(fmu_path):
    """At convergence c_j = c_eq(V_j, f) with V_j the hole's velocity amplitude."""
    case = default_case()
    params = hole_parameters(case)
    freqs = np.array([5.0, 11.9, 40.0, 74.0, 209.0])
    with DampingCurve.open("fmu", params, fmu_path) as curve:
        r = harmonic_balance(assemble(case, "loaded", curve.particle_masses), freqs, 6,
                             curve=curve)
    assert not r.unconverged, f"unconverged at {r.unconverged}"
    for i, f in enumerate(freqs):
        for j, p in enumerate(params):
            c = evaluate(p, abs(r.hole_velocity[i, j]), f).total
            # the fixed point stops at a relative change of c below tol = 1e-10; with
            # its contraction (slope > -1) the remaining error is within 1e-8
            assert r.damping[i, j] == pytest.approx(c, rel=1e-8), f"{f} Hz, hole {j + 1}"


def peaks(freqs, mag, windows):
    out = []
    for lo, hi in windows:
        sel = (freqs >= lo) & (freqs <= hi)
        i = np.flatnonzero(sel)[np.argmax(mag[sel])]
        out.append((freqs[i], mag[i]))
    return out


@pytest.mark.slow
@pytest.mark.parametrize("packing", [0.40, 0.80])
def test_hb_and_cosim_peaks_agree_on_the_loaded_beam(packing):
    """Envelope mode in the time domain, instantaneous c_eq(V, f) in hb: same peaks.

    The stepped sine is seeded (its equivalence with the rig's protocol is
    tests/test_seeded_sweep.py's; run's co-simulation check keeps the rig's)."""
    case = default_case().with_options(packing_ratio=packing, backend="inprocess")
    df = 4.0
    freqs = np.arange(6.0, 85.0, df)             # holds modes 1 (~12 Hz) and 2 (~74 Hz)
    with DampingCurve.open("inprocess", hole_parameters(case)) as curve:
        hb = harmonic_balance(assemble(case, "loaded", curve.particle_masses), freqs, 6,
                              curve=curve)
    td = stepped_sine(case, "loaded", freqs, Protocol("seeded"))
    assert not hb.unconverged and not td.unsettled, (hb.unconverged, td.unsettled)
    windows = [(6.0, 40.0), (40.0, 85.0)]
    for point in range(6):
        for (fh, ah), (ft, at) in zip(peaks(freqs, np.abs(hb.H[:, point]), windows),
                                      peaks(freqs, np.abs(td.H[:, point]), windows)):
            assert abs(fh - ft) <= df, f"P{point + 1}: peak at {fh} (hb) vs {ft} Hz (cosim)"
            assert ah == pytest.approx(at, rel=2e-2), f"P{point + 1}: {ah} vs {at} at {fh} Hz"


@pytest.mark.parametrize("packing", [0.35, 0.40, 0.90])
def test_hb_converges_through_heavily_damped_peaks(packing):
    """At 12 Hz (packing 0.4) plain Picard oscillates with slope ~ -0.97 and stalls."""
    case = default_case().with_options(packing_ratio=packing)
    with DampingCurve.open("inprocess", hole_parameters(case)) as curve:
        s = assemble(case, "loaded", curve.particle_masses)
        for freqs in (np.arange(9.0, 15.01, 0.5), np.arange(1.0, 451.0, 1.0)):
            r = harmonic_balance(s, freqs, 6, curve=curve)
            assert r.unconverged == [], f"packing {packing}: no fixed point at {r.unconverged}"
