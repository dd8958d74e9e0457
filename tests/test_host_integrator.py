"""Generalized-alpha against its closed forms (Newmark's exact discrete phase, the
spectral radius), and the work balance of a damped run."""

import math

import numpy as np
import pytest

from beam_host.case import default_case
from beam_host.experiments.free import free_vibration
from beam_host.runtime import Runtime
from beam_host.solvers.integrator import GeneralizedAlpha, discrete_phase
from beam_host.structures.structure import assemble


@pytest.mark.parametrize("wh", [0.01, 0.3, 1.0, 3.0])
def test_single_undamped_mode_has_the_exact_discrete_phase(wh):
    """Average acceleration: u_n = cos(n Omega h), Omega h = 2 atan(w h / 2), exactly."""
    w = 2 * math.pi * 7.0
    h = wh / w
    one = np.eye(1)
    nm = GeneralizedAlpha(one, 0 * one, w * w * one, h, rho_inf=1.0)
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


def _roots(wh: float, rho_inf: float) -> np.ndarray:
    """Eigenvalues of the one-step amplification matrix of an undamped mode."""
    one, h = np.eye(1), 1e-3
    nm = GeneralizedAlpha(one, 0 * one, (wh / h) ** 2 * one, h, rho_inf=rho_inf)
    A = np.empty((3, 3))
    for j, state in enumerate(np.eye(3)):
        u, v, a = nm.step(*(np.array([x]) for x in state), np.zeros(1), F_prev=np.zeros(1))
        A[:, j] = u[0], v[0], a[0]
    return np.linalg.eigvals(A)


def test_generalized_alpha_damps_only_high_modes():
    """rho_inf = 0.9: the principal roots lose O((w h)^4) per step at low w h (the
    scheme is second order, its amplitude error fourth), and the spectral
    radius tends to rho_inf as w h -> infinity."""
    low = np.array([0.005, 0.01, 0.02, 0.04])
    loss = [1 - np.max(np.abs(r[np.abs(r.imag) > 0])) for r in (_roots(x, 0.9) for x in low)]
    slope = np.polyfit(np.log(low), np.log(loss), 1)[0]
    assert slope == pytest.approx(4.0, abs=0.1), f"order of the loss {slope:.3f}: {loss}"
    assert loss[1] < 1e-12, f"w h = 0.01 loses {loss[1]:.3g} per step"
    radius = [np.max(np.abs(_roots(x, 0.9))) for x in (1e2, 1e3, 1e4, 1e6)]
    assert all(b < a for a, b in zip(radius, radius[1:])), f"not decreasing: {radius}"
    assert radius[-1] == pytest.approx(0.9, abs=1e-3), f"limit {radius[-1]} vs rho_inf 0.9"
    # a stiff mode decays, as its spectral radius says
    one = np.eye(1)
    w = 100.0 / 1e-3
    nm = GeneralizedAlpha(one, 0 * one, w * w * one, 1e-3, rho_inf=0.9)
    u, v = np.array([1.0]), np.array([0.0])
    a = nm.initial_acceleration(u, v, np.zeros(1))
    for _ in range(100):
        u, v, a = nm.step(u, v, a, np.zeros(1), F_prev=np.zeros(1))
    e = (0.5 * v[0] ** 2 + 0.5 * w * w * u[0] ** 2) / (0.5 * w * w)
    assert e < 0.95 ** 200, f"w h = 100: stiff mode not damped ({e})"


@pytest.mark.parametrize("backend", ["inprocess", "fmu"])
def test_work_balance_of_free_vibration_with_dampers(fmu_path, backend):
    case = default_case()
    duration = 1.0 if backend == "inprocess" else 0.3
    with Runtime(fmu_path) as runtime:
        fv = free_vibration(case.with_options(backend=backend), "loaded", duration=duration,
                            runtime=runtime)
    dampers = float(np.sum(fv.damper_energy))
    total = fv.final_energy + fv.structural_dissipation + dampers
    assert dampers > 0.5 * fv.initial_energy, "the powder should take most of the energy"
    assert total == pytest.approx(fv.initial_energy, rel=5e-3), \
        f"initial {fv.initial_energy} J vs final {fv.final_energy} + structural " \
        f"{fv.structural_dissipation} + FMU {dampers} = {total} J"


def test_work_balance_is_exact_for_average_acceleration_without_dampers():
    import dataclasses

    case = dataclasses.replace(default_case(), rho_inf=1.0)
    fv = free_vibration(case, "empty", duration=0.5)
    total = fv.final_energy + fv.structural_dissipation
    # exact in exact arithmetic; each step's solve carries ε × the condition of its
    # matrix M + β h² K (β = 1/4), summed over the steps at worst
    s = assemble(case, "empty")
    kappa = np.linalg.cond(s.M + 0.25 * case.step ** 2 * s.K)
    steps = len(fv.time) - 1
    assert total == pytest.approx(fv.initial_energy, rel=steps * np.finfo(float).eps * kappa), \
        "trapezoidal energy identity: initial = final + h sum vm.C0.vm"
