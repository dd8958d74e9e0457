"""Free vibration and stepped-sine FRFs against closed forms."""

import numpy as np
import pytest
from scipy.signal import argrelextrema

from beam_host.case import default_case
from beam_host.experiments.free import compute_free, damping_vs_amplitude, decay_fit, free_vibration
from beam_host.solvers.harmonic import Discretized
from beam_host.experiments.stepped import min_steps, stepped_sine
from beam_host.structures.structure import assemble
from damper_fmu.component.model import DamperParameters, evaluate, particle_mass
from reference import condition, direct_inertance

EPS = np.finfo(float).eps


def test_empty_free_vibration_gives_f1_and_zeta0():
    case = default_case()
    fv = free_vibration(case, "empty", duration=2.0)
    f_modes = assemble(case, "empty").natural_frequencies(1)[0][0]
    f1, zeta = decay_fit(fv.time, fv.acceleration[:, 5], f_modes)
    assert f1 == pytest.approx(f_modes, rel=5e-3), f"f1 {f1} vs modes {f_modes}"
    assert zeta == pytest.approx(case.zeta, rel=0.05), f"zeta {zeta} vs zeta0 {case.zeta}"


def test_decay_fit_recovers_a_synthetic_decay():
    t = np.arange(40001) * 5e-5
    w = 2 * np.pi * 20.0
    x = np.exp(-0.01 * w * t) * np.cos(w * np.sqrt(1 - 1e-4) * t)
    f1, zeta = decay_fit(t, x + 0.3 * np.exp(-0.01 * 6 * w * t) * np.sin(6.3 * w * t), 20.0)
    assert f1 == pytest.approx(20.0, rel=1e-3), f"f1 {f1} vs 20 Hz"
    assert zeta == pytest.approx(0.01, rel=0.02), f"zeta {zeta} vs 0.01"


def test_damping_vs_amplitude_is_exact_for_a_damped_oscillation_beside_a_second_mode():
    # x = e^(-zeta w t) cos(w_d t) + a stiffer mode: every cycle's log decrement is
    # 2 pi zeta / sqrt(1 - zeta^2) exactly; what is left is the FIR's stop-band
    # leakage (100 dB: 1e-5 of the second mode) and the parabola's peak error
    t = np.arange(40001) * 5e-5
    w, zeta = 2 * np.pi * 20.0, 0.004
    x = 3.0 * np.exp(-zeta * w * t) * np.cos(w * np.sqrt(1 - zeta ** 2) * t)
    x += 2.0 * np.exp(-0.002 * 6.3 * w * t) * np.sin(6.3 * w * t)
    curve = damping_vs_amplitude(t, x, 20.0, 6.3 * 20.0)
    cycles = 2.0 * 20.0 - 2           # 2 s of 20 Hz less the filter's length
    assert curve.shape[1] == 2 and curve.shape[0] >= 0.8 * cycles, curve.shape
    assert np.all(np.diff(curve[:, 0]) < 0), "amplitudes are not largest first"
    # leakage 1e-5 x (2 / 3) in each peak ratio: ~1e-5 in delta, 6e-5 of zeta's 0.025 delta
    np.testing.assert_allclose(curve[:, 1], zeta, rtol=1e-3,
                               err_msg="per-cycle zeta of an exact damped oscillation")
    envelope = 3.0 * np.exp(-zeta * w * t)
    assert envelope.min() < curve[-1, 0] < curve[0, 0] < 3.0, (curve[0], curve[-1])


@pytest.mark.slow
def test_free_decay_damping_against_amplitude_empty_constant_loaded_falling():
    case = default_case().with_options(backend="inprocess")
    result = compute_free(case, 2.0)
    empty = np.array(result.zeta_vs_amplitude["empty"])
    loaded = np.array(result.zeta_vs_amplitude["loaded"])
    assert len(empty) >= 15 and len(loaded) >= 15, (len(empty), len(loaded))
    # the empty beam is linear with modal damping zeta0: per cycle zeta0 up to the
    # integrator's algorithmic damping at w h = 0.008 (~1e-7) and the filter's leakage
    np.testing.assert_allclose(empty[:, 1], case.zeta, rtol=5e-3,
                               err_msg="empty beam: zeta(A) is not zeta0 at every amplitude")
    assert np.all(np.diff(loaded[:, 0]) < 0), "loaded: amplitudes not largest first"
    # the powder's damping depends on amplitude: it falls as the vibration decays
    assert loaded[0, 1] > 2 * loaded[-1, 1] > 4 * case.zeta, loaded[[0, -1]]
    # the one exponential lies between the per-cycle extremes: an average
    assert loaded[:, 1].min() < result.zeta_loaded < loaded[:, 1].max(), result.zeta_loaded


def _bands(f_fine, mag_fine):
    """Half-power bands of every resonance and antiresonance of one FRF."""
    bands = []
    for i in argrelextrema(mag_fine, np.greater)[0]:
        lo = hi = i
        while lo > 0 and mag_fine[lo] >= mag_fine[i] / np.sqrt(2):
            lo -= 1
        while hi < len(mag_fine) - 1 and mag_fine[hi] >= mag_fine[i] / np.sqrt(2):
            hi += 1
        bands.append((f_fine[lo], f_fine[hi]))
    for i in argrelextrema(mag_fine, np.less)[0]:
        lo = hi = i
        while lo > 0 and mag_fine[lo] <= mag_fine[i] * np.sqrt(2):
            lo -= 1
        while hi < len(mag_fine) - 1 and mag_fine[hi] <= mag_fine[i] * np.sqrt(2):
            hi += 1
        bands.append((f_fine[lo], f_fine[hi]))
    return bands


@pytest.mark.slow
def test_empty_stepped_sine_matches_the_direct_solve():
    """The stepped sine is the discrete steady state of the time stepping, to
    round-off (eps cond); that differs from the continuous direct solve by the
    scheme's O((w h)^2), within 1 % off the half-power bands and 2 % at peaks."""
    case = default_case()
    structure = assemble(case, "empty")
    fn = structure.natural_frequencies(2)[0]
    grid = np.arange(2.0, 121.0, 3.0)
    # the exact resonances too, where the peak heights are compared
    freqs = np.sort(np.concatenate([grid, fn]))
    r = stepped_sine(case.with_options(excite_point=6), "empty", freqs)
    direct = direct_inertance(structure, freqs, 6)
    disc = Discretized(case.step, min_steps("empty"), case.rho_inf)
    p = structure.force_vector(6)
    for i, f in enumerate(freqs):
        k_m, s_v, s_a = disc(f)
        X = np.linalg.solve(structure.K + k_m * structure.M + s_v * structure.C0, p)
        predicted = s_a * (structure.points.T @ X)
        bound = 100 * EPS * condition(structure, [f], disc)
        np.testing.assert_allclose(r.H[i], predicted, rtol=0,
                                   atol=bound * np.max(np.abs(predicted)),
                                   err_msg=f"{f} Hz: stepped sine vs its discrete steady state")
    f_fine = np.arange(1.0, 125.0, 0.002)
    mag_fine = np.abs(direct_inertance(structure, f_fine, 6))
    checked = 0
    for point in range(6):
        bands = _bands(f_fine, mag_fine[:, point])
        for i, f in enumerate(freqs):
            if any(lo <= f <= hi for lo, hi in bands) or f in fn:
                continue
            checked += 1
            assert abs(r.H[i, point]) == pytest.approx(abs(direct[i, point]), rel=1e-2), \
                f"P{point + 1} at {f} Hz"
        for k, f in enumerate(fn):
            i = int(np.flatnonzero(freqs == f)[0])
            assert abs(r.H[i, point]) == pytest.approx(abs(direct[i, point]), rel=2e-2), \
                f"P{point + 1}: peak of mode {k + 1} at {f:.4f} Hz"
    assert checked > 150, f"only {checked} points outside the half-power bands"


@pytest.mark.slow
def test_loaded_peak_drops_and_shifts_as_mass_and_damping_say():
    """The loaded stepped sine equals the linear beam with c_eq(V_j, f) at the holes.

    V_j is the measured velocity amplitude of hole j; the peak moves to the
    loaded (mass-shifted) mode and drops far below the empty peak.
    """
    case = default_case()
    freqs = np.round(np.arange(11.2, 12.81, 0.2), 10)
    r = stepped_sine(case.with_options(backend="inprocess"), "loaded", freqs)
    assert not r.unsettled, f"unsettled at {r.unsettled}"
    params = [DamperParameters(**case.damper_parameters(j)) for j in range(len(case.holes))]
    masses = np.array([particle_mass(p) for p in params])
    np.testing.assert_array_equal(r.particle_masses, masses, err_msg="the dampers' m_p")
    loaded = assemble(case, "loaded", masses)
    empty = assemble(case, "empty")
    for i, f in enumerate(freqs):
        c = [evaluate(p, abs(v), f).total for p, v in zip(params, r.hole_velocity[i])]
        extra = loaded.holes @ np.diag(c) @ loaded.holes.T
        linear = direct_inertance(loaded, [f], 6, extra)[0]
        # the dwell stops when a period changes by < 1e-3; with the loaded mode's
        # tau ~ 0.9 s (1 - exp(-T/tau) ~ 0.09 per period) the state is within
        # ~1e-2 of steady; the continuous solve adds the scheme's O((w h)^2)
        np.testing.assert_allclose(np.abs(r.H[i]), np.abs(linear), rtol=2e-2,
                                   err_msg=f"{f} Hz: stepped sine vs c_eq(V) linear beam")
    f_empty = empty.natural_frequencies(1)[0][0]
    f_loaded = loaded.natural_frequencies(1)[0][0]
    empty_peak = np.abs(direct_inertance(empty, [f_empty], 6)[0, 5])
    loaded_mag = np.abs(r.H[:, 5])
    assert loaded_mag.max() < 0.2 * empty_peak, \
        f"loaded peak {loaded_mag.max()} not below 0.2 x the empty {empty_peak}"
    assert f_loaded < f_empty, "the powder's mass lowers the mode"
