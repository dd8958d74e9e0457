"""The FMU driven through fmpy equals the pure model, bit for bit.

The slave delegates to the same core (make_core), running in the same interpreter
on the same doubles (FMI passes them unchanged), so for the same inputs the
outputs are identical: the FMU layer adds no error.
"""

import math
import random

import numpy as np
import pytest

from damper_fmu.component.dynamics import OUTPUT_NAMES, make_core
from damper_fmu.component.interface import CALCULATED
from damper_fmu.component.model import DamperParameters
from fmi_helpers import instance



def random_parameters(rng: random.Random, coefficient_set: int, amplitude_mode: int) -> dict:
    hole_d = rng.uniform(3e-3, 20e-3)
    return dict(
        packing_ratio=rng.uniform(0.05, 0.6),
        particle_density=rng.uniform(2000.0, 20000.0),
        particle_diameter=rng.uniform(0.05, 0.5) * hole_d / 5,
        restitution=rng.uniform(0.0, 1.0),
        particle_friction=rng.uniform(0.0, 1.0),
        wall_friction=rng.uniform(0.0, 1.0),
        strain_rate_invariant=rng.uniform(1.0, 1e4),
        hole_diameter=hole_d,
        hole_depth=rng.uniform(2e-3, 40e-3),
        gas_density=rng.uniform(0.0, 2.0),
        gravity=rng.uniform(1.0, 20.0),
        coefficient_set=coefficient_set,
        amplitude_mode=amplitude_mode,
        frequency_source=rng.randint(0, 1),
        damping_scale=rng.uniform(0.1, 10.0),
        packing_definition=rng.randint(0, 1),
        bulk_packing=rng.uniform(0.3, 0.74),
        bed_model=rng.randint(0, 1),
        bed_restitution=rng.uniform(0.0, 0.9),
        lid=rng.randint(0, 1),
    )


def drive_signal(rng, n, h):
    amp, f = 10 ** rng.uniform(-4, 0), rng.uniform(5.0, 200.0)
    t = np.arange(n) * h
    v = amp * np.sin(2 * math.pi * f * t + rng.uniform(0, 6.28)) * (1 + 0.3 * np.sin(7 * t))
    return t, v, np.full(n, f)


def reference(params, t, h, v, f):
    core = make_core(DamperParameters(**params), f[0])
    return np.array([core.step(t[k], h, v[k], f[k]) for k in range(len(t))]), core


CASES = [(cs, am, seed) for cs in (0, 1) for am in (0, 1) for seed in range(3)]


@pytest.mark.parametrize("cset,mode,seed", CASES)
def test_fmu2slave_equals_pure_model(fmu, cset, mode, seed):
    rng = random.Random(1000 * cset + 100 * mode + seed)
    params = random_parameters(rng, cset, mode)
    h, n = 2e-4, 400
    t, v, f = drive_signal(rng, n, h)
    expected, core = reference(params, t, h, v, f)
    got = np.empty_like(expected)
    with instance(fmu, frequency=f[0], **params) as fm:
        for name in CALCULATED:
            (value,) = fm.get(name)
            assert value == getattr(core, name), f"{name}: {value!r} vs {getattr(core, name)!r}"
        for k in range(n):
            fm.set(velocity=v[k], frequency=f[k])
            fm.step(t[k], h)
            got[k] = fm.get(*OUTPUT_NAMES)
    for j, name in enumerate(OUTPUT_NAMES):
        np.testing.assert_array_equal(got[:, j], expected[:, j],
                                      err_msg=f"{name}, params {params}")
    if params["bed_model"] == 0:
        assert expected[:, OUTPUT_NAMES.index("energy")][-1] > 0, "nothing was dissipated"
    else:   # a bed below Gamma = 1 dissipates nothing but pushes
        assert np.any(expected[:, OUTPUT_NAMES.index("force")] != 0), "the bed never pushed"


@pytest.mark.parametrize("cset,mode", [(0, 0), (1, 1)])
def test_simulate_fmu_with_input_signal_equals_pure_model(fmu_path, cset, mode):
    from fmpy import simulate_fmu

    rng = random.Random(77 + cset)
    params = random_parameters(rng, cset, mode)
    params["frequency_source"] = 0
    h, n = 5e-4, 300
    t, v, f = drive_signal(rng, n + 1, h)
    signal = np.array(list(zip(t, v, f)), dtype=[("time", float), ("velocity", float),
                                                 ("frequency", float)])
    res = simulate_fmu(str(fmu_path), start_time=0.0, stop_time=n * h, step_size=h,
                       output_interval=h, input=signal, start_values=params,
                       output=list(OUTPUT_NAMES))
    expected, _ = reference(params, t[:n], h, v[:n], f[:n])
    assert len(res) == n + 1, f"{len(res)} rows"
    np.testing.assert_allclose(res["time"][1:], t[1:], rtol=1e-15, err_msg="time grid")
    # fmpy interpolates the input signal at its own time points, so the inputs the
    # FMU sees differ from v[k] by round-off (measured 3e-15 relative in the
    # outputs); the FMU layer itself is bit for bit (test above)
    for j, name in enumerate(OUTPUT_NAMES):
        np.testing.assert_allclose(res[name][1:], expected[:, j], rtol=1e-12, atol=0,
                                   err_msg=f"{name} (row k after step k-1)")


def test_hand_computed_values_through_the_fmu(fmu):
    """Default parameters, instantaneous mode, f = 12 Hz, v = 0.01 m/s.

    Hand arithmetic (spec section 8 coefficients, set 0):
      c_c = 0.779947*0.1 + 0.0890391*0.01 - 0.0101647*0.001 = 0.0788749 N.s/m
      c_f = 9.9957*0.01 + 14.6244*1e-4 - 21.3964*1e-6      = 0.101398 N.s/m
      c_eq = 0.180273; epsilon = 0.380777
      c_b = 0.180273/1.380777 = 0.130560, c_w = 0.180273 - 0.130560 = 0.049713
      force = -0.180273*0.01 = -1.80273e-3 N; power = 0.180273e-4 = 1.80273e-5 W
      after 10 steps of 1 ms: energy = 10 * 1.80273e-5 * 1e-3 = 1.80273e-7 J
    """
    with instance(fmu, amplitude_mode=1, frequency=12.0) as fm:
        for k in range(10):
            fm.set(velocity=0.01, frequency=12.0)
            fm.step(k * 1e-3, 1e-3)
        got = dict(zip(OUTPUT_NAMES, fm.get(*OUTPUT_NAMES)))
    hand = {"damping_collision": 0.0788749, "damping_friction": 0.101398,
            "damping": 0.180273, "damping_bottom": 0.180273 / 1.380777,
            "damping_lateral": 0.180273 - 0.180273 / 1.380777, "force": -1.80273e-3,
            "power": 1.80273e-5, "energy": 1.80273e-7, "velocity_amplitude": 0.01,
            "frequency_used": 12.0}
    for name, value in hand.items():
        assert got[name] == pytest.approx(value, rel=2e-5), f"{name}: {got[name]} vs {value}"
    # set 1 at V = 0.1: c_eq = 2.07 (spec table)
    with instance(fmu, amplitude_mode=1, coefficient_set=1, frequency=12.0) as fm:
        fm.set(velocity=-0.1)
        fm.step(0.0, 1e-3)
        damping, force = fm.get("damping", "force")
    assert damping == pytest.approx(2.07000, rel=5e-6), damping
    assert force == pytest.approx(+0.207000, rel=5e-6), "force opposes v = -0.1 m/s"
