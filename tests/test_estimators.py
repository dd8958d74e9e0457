"""Envelope amplitude and zero-crossing frequency."""

import math

import numpy as np
import pytest

from damper_fmu.component.dynamics import AmplitudeEstimator, DamperCore
from damper_fmu.component.model import DamperParameters
from fmi_helpers import instance

FREQUENCIES = [5.0, 12.0, 50.0, 120.0, 500.0]
SAMPLES_PER_PERIOD = 40.5   # not an integer: windows cut samples


@pytest.mark.parametrize("f", FREQUENCIES)
@pytest.mark.parametrize("source", [0, 1])
def test_fmu_envelope_and_frequency_estimate(fmu, f, source):
    amp, h = 0.02, 1.0 / (f * SAMPLES_PER_PERIOD)
    n = int(math.ceil(2.0 / (f * h))) + 1          # a little over two periods
    v_amp, f_used = [], []
    with instance(fmu, frequency_source=source, frequency=f * 1.37) as fm:
        for k in range(n):
            t = k * h
            # with source 1 the frequency input is deliberately wrong
            fm.set(velocity=amp * math.sin(2 * math.pi * f * t + 0.4), frequency=f * 1.37
                   if source else f)
            fm.step(t, h)
            a, fu = fm.get("velocity_amplitude", "frequency_used")
            v_amp.append(a)
            f_used.append(fu)
    one_period = int(math.ceil(1.0 / (f * h)))
    for k in range(one_period, n):
        if source == 0 or k >= 2 * one_period - 1:
            assert v_amp[k] == pytest.approx(amp, rel=5e-3), \
                f"f={f}: V at step {k} is {v_amp[k]}, not within 0.5 % of {amp}"
    assert f_used[-1] == pytest.approx(f, rel=1e-2), \
        f"f={f}, source={source}: frequency_used {f_used[-1]}"
    if source == 1:
        assert f_used[0] == pytest.approx(f * 1.37), "input used until two crossings"


def test_frequency_estimate_over_the_range_in_process():
    """Many frequencies 5..500 Hz, pure core: within 1 % after two periods."""
    for f in np.geomspace(5.0, 500.0, 31):
        core = DamperCore(DamperParameters(frequency_source=1), 10.0)
        h = 1.0 / (f * 33.3)
        n = int(math.ceil(2.0 / (f * h)))
        for k in range(n + 1):
            out = core.step(k * h, h, 0.01 * math.cos(2 * math.pi * f * k * h + 1.0), 10.0)
        assert out.frequency_used == pytest.approx(f, rel=1e-2), f"f={f}"


def test_envelope_mean_over_elapsed_time_before_a_period():
    """Before T has elapsed V is sqrt(2 mean v^2) over the elapsed time."""
    est = AmplitudeEstimator()
    v = [0.1, 0.2, 0.3]
    for k, vk in enumerate(v):
        value, token = est.peek(k * 0.01, 0.01, vk, period=1.0)
        est.commit(token)
        expected = math.sqrt(2 * np.mean(np.square(v[:k + 1])))
        assert value == pytest.approx(expected, rel=1e-14), f"step {k}"


def test_envelope_window_is_one_period_of_held_samples():
    """Window T = 0.25 s over steps of 0.1 s: the oldest sample counts half."""
    est = AmplitudeEstimator()
    samples = [1.0, 2.0, 3.0, 4.0]
    for k, vk in enumerate(samples):
        value, token = est.peek(k * 0.1, 0.1, vk, period=0.25)
        est.commit(token)
    mean = (0.05 * 2.0 ** 2 + 0.1 * 3.0 ** 2 + 0.1 * 4.0 ** 2) / 0.25
    assert value == pytest.approx(math.sqrt(2 * mean), rel=1e-13)


def test_envelope_long_run_keeps_precision_and_bounded_history():
    est = AmplitudeEstimator()
    f, h = 50.0, 1e-4
    for k in range(200_000):
        value, token = est.peek(k * h, h, 0.3 * math.sin(2 * math.pi * f * k * h), 1 / f)
        est.commit(token)
    assert value == pytest.approx(0.3, rel=1e-6), value
    assert len(est._t) < 2 * (1 / f) / h + 200, f"history not trimmed: {len(est._t)}"
