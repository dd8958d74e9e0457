"""Newmark's exact discrete phase; the work balance of a damped run (criterion 2)."""

import math

import numpy as np
import pytest

from beam_host.case import default_case
from beam_host.experiments import free_vibration
from beam_host.newmark import Newmark, discrete_phase


@pytest.mark.parametrize("wh", [0.01, 0.3, 1.0, 3.0])
def test_single_undamped_mode_has_the_exact_discrete_phase(wh):
    """Average acceleration: u_n = cos(n Omega h), Omega h = 2 atan(w h / 2), exactly."""
    w = 2 * math.pi * 7.0
    h = wh / w
    one = np.eye(1)
    nm = Newmark(one, 0 * one, w * w * one, h, rho_inf=1.0)
    u, v = np.array([1.0]), np.array([0.0])
    a = nm.initial_acceleration(u, v, np.zeros(1))
    n = 400
    history = []
    for _ in range(n):
        u, v, a = nm.step(u, v, a, np.zeros(1))
        history.append(u[0])
    k = np.arange(1, n + 1)
    expected = np.cos(k * discrete_phase(w, h))
    np.testing.assert_allclose(history, expected, atol=1e-11,
                               err_msg=f"w h = {wh}: phase error not Newmark's")
    # and the energy of the undamped mode is conserved
    assert 0.5 * v[0] ** 2 + 0.5 * w * w * u[0] ** 2 == pytest.approx(0.5 * w * w, rel=1e-11)


def test_generalized_alpha_damps_only_high_modes():
    one = np.eye(1)
    for wh, bound in ((0.01, 1e-9), (100.0, None)):
        nm = Newmark(one, 0 * one, (wh / 1e-3) ** 2 * one, 1e-3, rho_inf=0.9)
        u, v = np.array([1.0]), np.array([0.0])
        a = nm.initial_acceleration(u, v, np.zeros(1))
        e0 = 0.5 * v[0] ** 2 + 0.5 * (wh / 1e-3) ** 2 * u[0] ** 2
        for _ in range(100):
            u, v, a = nm.step(u, v, a, np.zeros(1), F_prev=np.zeros(1))
        e = 0.5 * v[0] ** 2 + 0.5 * (wh / 1e-3) ** 2 * u[0] ** 2
        if bound is not None:
            assert abs(e / e0 - 1) < 1e-6, f"w h = {wh}: low mode lost {1 - e / e0}"
        else:
            # spectral radius -> rho_inf = 0.9 as w h -> inf; at w h = 100 it is below 0.95
            assert e / e0 < 0.95 ** 200, f"w h = {wh}: stiff mode not damped ({e / e0})"


@pytest.mark.parametrize("backend", ["inprocess", "fmu"])
def test_work_balance_of_free_vibration_with_dampers(fmu_path, backend):
    case = default_case()
    duration = 1.0 if backend == "inprocess" else 0.3
    fv = free_vibration(case, True, duration=duration, backend=backend, fmu_path=fmu_path)
    dampers = float(np.sum(fv.damper_energy))
    total = fv.final_energy + fv.structural_dissipation + dampers
    assert dampers > 0.5 * fv.initial_energy, "the powder should take most of the energy"
    assert total == pytest.approx(fv.initial_energy, rel=5e-3), \
        f"initial {fv.initial_energy} J vs final {fv.final_energy} + structural " \
        f"{fv.structural_dissipation} + FMU {dampers} = {total} J"


def test_work_balance_is_exact_for_average_acceleration_without_dampers():
    import dataclasses

    case = dataclasses.replace(default_case(), rho_inf=1.0)
    fv = free_vibration(case, False, duration=0.5)
    total = fv.final_energy + fv.structural_dissipation
    assert total == pytest.approx(fv.initial_energy, rel=1e-9), \
        "trapezoidal energy identity: initial = final + h sum vm.C0.vm"
