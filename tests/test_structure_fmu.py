"""Structure.fmu alone (host-and-cosim.md section 8): the reduced empty beam,
stepped exactly with its inputs held, against closed forms and the host.

- a free decay of one mode is the damped oscillator's closed form, to round-off;
- under the internal sine the steady state is the host's harmonic response of
  the same structure (full FE model, not reduced) to 1e-6, with and without
  rigid masses at the holes;
- the result does not depend on the step size (inputs held constant).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from beam_host.case import default_case
from beam_host.structures.modal_step import expm
from beam_host.structures.structure import assemble
from damper_fmu.importer.fmi import ExtractedFmu, FmuInstance

EPS = np.finfo(float).eps
#: A damping ratio large enough that the transient dies within a few seconds.
ZETA = 0.05


@pytest.fixture(scope="module")
def case():
    return default_case().with_options(zeta=ZETA)


@pytest.fixture(scope="module")
def structure_fmu(case, tmp_path_factory):
    from beam_host.interop.structure_fmu import build_structure_fmu

    return build_structure_fmu(case, tmp_path_factory.mktemp("structure"))


@pytest.fixture(scope="module")
def unpacked(structure_fmu):
    with ExtractedFmu(structure_fmu) as fmu:
        yield fmu


def _run(unpacked, steps: int, h: float, outputs, **parameters) -> np.ndarray:
    """(steps + 1, outputs) from t = 0 by steps of h."""
    with FmuInstance(unpacked, "structure") as fmu:
        fmu.initialize(**parameters)
        rows = [fmu.get(*outputs)]
        for n in range(steps):
            fmu.step(n * h, h)
            rows.append(fmu.get(*outputs))
    return np.array(rows)


def test_the_pure_python_exponential_is_scipys():
    import scipy.linalg

    rng = np.random.default_rng(3)
    for n, scale in ((6, 0.2), (30, 40.0)):
        A = rng.standard_normal((n, n)) * scale
        want = scipy.linalg.expm(A)
        got = np.array(expm(A.tolist()))
        # scaling and squaring: relative error ~ n eps x the number of squarings
        squarings = max(0, math.ceil(math.log2(np.abs(A).sum(axis=0).max() / 5.37)))
        np.testing.assert_allclose(got, want, rtol=0, atol=50 * n * EPS * (1 + squarings)
                                   * np.abs(want).max(), err_msg=f"exp of a {n}x{n}")


def test_a_free_decay_of_mode_1_is_the_damped_oscillators(unpacked, case):
    """q1(0) = 0, q1'(0) = v0 and nothing else: q1'(t) = v0 e^(-ζωt) (cos ω_d t
    - ζ/sqrt(1-ζ²) sin ω_d t), and v_H = φ_H1 q1' at each hole (Rayleigh
    damping is diagonal in the modes, so mode 1 stays alone)."""
    import json
    import zipfile

    with zipfile.ZipFile(unpacked.path) as zf:
        data = json.loads(zf.read("resources/structure.json"))
    w = math.sqrt(data["omega2"][0])
    zeta = data["damping"][0][0] / (2 * w)
    # the Rayleigh coefficients come from the full model's eigenvalues, ω² and the
    # modal damping from the reduced one's: each eigenvalue is backward stable,
    # relative error ~ ε κ with κ = λ_max/λ_min of (K, M), and ζ(λ) = (a/ω + bω)/2
    # moves by at most half of it (plus φᵀKφ's own ε κ in the b term)
    beam = assemble(case, "empty")
    lam = scipy.linalg.eigh(beam.K, beam.M, eigvals_only=True)
    kappa = lam[-1] / lam[0]
    assert zeta == pytest.approx(ZETA, rel=2 * EPS * kappa), \
        f"mode 1's damping ratio {zeta!r} is not the case's {ZETA} (κ = {kappa:.3g})"
    v0, h, steps = 0.7, 2e-3, 400
    holes = [f"v_{n}" for n in data["hole_names"]]
    got = _run(unpacked, steps, h, holes, initial_mode=1, initial_modal_velocity=v0)
    t = h * np.arange(steps + 1)
    wd = w * math.sqrt(1 - zeta * zeta)
    qd = v0 * np.exp(-zeta * w * t) * (np.cos(wd * t) - zeta / math.sqrt(1 - zeta * zeta)
                                       * np.sin(wd * t))
    want = np.outer(qd, [row[0] for row in data["holes"]])
    # exact stepping: round-off per step (the transition's error, ~r eps) accumulates
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * steps * np.abs(want).max(),
                               err_msg="the free decay of mode 1")


def _steady_amplitude(unpacked, f: float, names, periods: int, per_period: int,
                      **parameters) -> np.ndarray:
    """The complex amplitude (first Fourier coefficient) of each output over the
    last whole period of a run of ``periods`` periods under the internal sine
    (exact from 4 samples a period: the steady state of a linear structure
    under a sine is that sine alone)."""
    h = 1.0 / (f * per_period)
    rows = _run(unpacked, periods * per_period, h, names, excitation_amplitude=1.0,
                excitation_frequency=f, **parameters)
    last = rows[-per_period:]
    n = np.arange(len(rows) - per_period, len(rows))
    phase = np.exp(-2j * math.pi * n / per_period)
    # a sin(wt) + b cos(wt) -> complex amplitude X with x = Im(X e^{iwt})
    return 2 * (last * phase[:, None]).mean(axis=0) * 1j


@pytest.mark.parametrize("masses", [False, True], ids=["empty", "rigid masses"])
def test_the_steady_state_under_the_internal_sine_is_the_hosts_harmonic_response(
        unpacked, case, masses):
    points = [f"a_{p}" for p in case.point_names]
    hole_mass = 0.0064 if masses else 0.0
    st = assemble(case, "loaded", [hole_mass] * len(case.holes))
    p_e = st.force_vector(case.excite_point)
    parameters = {f"rigid_mass_H{i + 1}": hole_mass for i in range(len(case.holes))}
    for f in (9.0, 30.0, 120.0):
        w = 2 * math.pi * f
        u = np.linalg.solve(st.K - w * w * st.M + 1j * w * st.C0, p_e)
        want = -w * w * (st.points.T @ u)          # a = -w^2 u, force A sin(wt), A = 1 N
        # the slowest mode decays as e^(-ζ ω_1 t): 16 / (ζ ω_1) leaves e^-16 ~ 1e-7
        periods = math.ceil(16 / (ZETA * 2 * math.pi * 12.0) * f)
        got = _steady_amplitude(unpacked, f, points, periods, 4, **parameters)
        # the reduction's receptance tolerance (1e-9) and the transient left (~1e-7)
        np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6 * np.abs(want).max(),
                                   err_msg=f"steady state at {f} Hz, masses {hole_mass} kg")


def test_the_response_does_not_depend_on_the_step_size(unpacked, case):
    """With the inputs held (here: none, the internal sine), steps of h and h/4
    give the same outputs at the common times, to round-off."""
    import json
    import zipfile

    with zipfile.ZipFile(unpacked.path) as zf:
        w2 = json.loads(zf.read("resources/structure.json"))["omega2"]
    names = [f"a_{p}" for p in case.point_names] + ["v_H1", "v_H4"]
    common = dict(excitation_amplitude=1.0, excitation_frequency=23.0)
    steps = 50
    coarse = _run(unpacked, steps, 4e-3, names, **common)
    fine = _run(unpacked, 4 * steps, 1e-3, names, **common)[::4]
    # round-off only: eps of the balanced state per step (two roundings: the step and
    # the output), raised in q'' by the force-stiffness cancellation of the stiffest
    # basis vector, omega_max / omega_1 against a mode-1 response
    kappa = math.sqrt(w2[-1] / w2[0])
    for j, name in enumerate(names):
        bound = 2 * 4 * steps * EPS * kappa * np.abs(coarse[:, j]).max()
        np.testing.assert_allclose(fine[:, j], coarse[:, j], rtol=0, atol=bound,
                                   err_msg=f"{name}: steps of 4 ms against steps of 1 ms")


def test_a_value_out_of_range_is_an_error_not_a_crash(structure_fmu):
    """rigid_mass_H1 = -1 kg (below the model description's min = 0): fmi2Error
    from fmi2SetReal with a message naming it, its value and the range, and the
    importer (a separate fmpy process) frees the instance and exits cleanly, 30
    times over."""
    import subprocess
    import sys

    script = f"""
from damper_fmu.importer.fmi import ExtractedFmu, FmuInstance, FmuError
with ExtractedFmu({str(structure_fmu)!r}) as u:
    for attempt in range(30):
        with FmuInstance(u, "s") as f:
            try:
                f.initialize(rigid_mass_H1=-1.0)
            except FmuError as err:
                print("ERROR", err)
print("EXITED")
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    errors = [line for line in done.stdout.splitlines() if line.startswith("ERROR")]
    assert len(errors) == 30 and "rigid_mass_H1 = -1: outside its range [0, inf]" in errors[0], \
        done.stdout
    assert done.stdout.rstrip().endswith("EXITED"), done.stdout
    import zipfile
    with zipfile.ZipFile(structure_fmu) as zf:
        xml = zf.read("modelDescription.xml").decode()
    import re
    block = re.search(r'name="rigid_mass_H1".*?</ScalarVariable>', xml, re.S).group(0)
    assert 'min="0.0"' in block, block


def test_the_energy_stored_changes_by_the_work_in_less_the_damping_loss(unpacked, case):
    """Per step, with every input held (rigid masses at the holes, a random force
    at each hole and at the excitation point, new each step):

        E(t+h) - E(t) = W - D,  W = sum_j F_j (u_j(t+h) - u_j(t)),
                                D = integral over the step of q'^T Z q',

    E being the FMU's ``energy`` output. Independently of the FMU's stepping,
    the state follows from scipy: z' = A z + B f in the balanced coordinates
    z = (w q, q'), so z(t+h) = z_s + e^(A h) (z(t) - z_s) about the static
    state z_s; W is exact for forces held; D is w^T L w, w = z(t) - z_s, with
    A^T L + L A = e^(A^T h) Q e^(A h) - Q (the static state has q' = 0)."""
    import json
    import zipfile

    import scipy.linalg

    from beam_host.structures.modal_step import ModalModel

    with zipfile.ZipFile(unpacked.path) as zf:
        data = json.loads(zf.read("resources/structure.json"))
    holes, r = data["hole_names"], len(data["omega2"])
    masses = [0.0064, 0.003, 0.0, 0.0064][:len(holes)]
    m = ModalModel(data["omega2"], data["damping"], data["holes"], data["points"],
                   data["excitation"], masses)
    h, steps = 2e-3, 60
    rng = np.random.default_rng(7)
    forces = rng.uniform(-1.0, 1.0, (steps, len(holes) + 1))
    G = np.array(m.balanced_generator(0.0))
    A, B = G[:2 * r, :2 * r], G[:2 * r, 2 * r:2 * r + len(holes) + 1]
    Q = np.zeros((2 * r, 2 * r))
    Q[r:, r:] = np.array(data["damping"])
    eAh = scipy.linalg.expm(A * h)
    L = scipy.linalg.solve_continuous_lyapunov(A.T, eAh.T @ Q @ eAh - Q)
    # the displacements at the holes and the excitation point: phi . q, q = z[:r] / w
    U = np.vstack([np.array(data["holes"]), np.array(data["excitation"])]) / np.array(m.scale)
    names = [f"F_{n}" for n in holes] + ["F_excitation"]
    z, rows = np.zeros(2 * r), []
    with FmuInstance(unpacked, "structure") as fmu:
        fmu.initialize(**{f"rigid_mass_{n}": v for n, v in zip(holes, masses)})
        E = fmu.get("energy")[0]
        for n in range(steps):
            f = forces[n]
            fmu.set(**dict(zip(names, f)))
            fmu.step(n * h, h)
            E1 = fmu.get("energy")[0]
            z_static = -np.linalg.solve(A, B @ f)
            z1 = z_static + eAh @ (z - z_static)
            W = float(f @ (U @ z1[:r] - U @ z[:r]))
            D = float((z - z_static) @ L @ (z - z_static))
            rows.append((E1 - E, W, D, max(E1, E, abs(W), D)))
            z, E = z1, E1
    dE, W, D, size = np.array(rows).T
    # round-off, raised by the exponential's condition: scaling and squaring gives
    # exp(G h) to about eps ||G h||_1 of its entries (Higham 2005; ||G h|| ~ 6e5
    # here, from the stiff basis vectors' Rayleigh damping), the FMU's Pade and
    # scipy's alike; a state entry sums n = 2r + holes + 3 of them, and the
    # energies are quadratic in it
    n = G.shape[0]
    bound = 2 * n * EPS * np.abs(G * h).sum(axis=0).max() * size
    np.testing.assert_array_less(np.abs(dE - (W - D)), bound,
                                 err_msg="E(t+h) - E(t) against W - D, step by step")
    assert np.min(D / bound) > 100, "the damping loss is far above the round-off: it counts"


def test_fmpy_validates_it_and_the_toolbox_checks_it(structure_fmu):
    import shutil
    import stat
    import subprocess
    import sys
    from pathlib import Path

    from fmpy.validation import validate_fmu

    assert validate_fmu(str(structure_fmu)) == [], validate_fmu(str(structure_fmu))
    exe = shutil.which("fmutool") or str(Path(sys.executable).parent / "fmutool")
    done = subprocess.run([exe, "-input", str(structure_fmu), "-check"], capture_output=True,
                          text=True, timeout=300)
    text = done.stdout + done.stderr
    assert done.returncode == 0 and "compliant with FMI-2.0" in text, text
    assert "No semantic error" in text and \
        "ERROR" not in text.upper().replace("NO SEMANTIC ERROR", ""), text
    mode = stat.S_IMODE(structure_fmu.stat().st_mode)
    import os
    umask = os.umask(0)
    os.umask(umask)
    assert mode == 0o666 & ~umask, f"Structure.fmu has mode {oct(mode)} under umask {oct(umask)}"


def test_fmpy_simulate_with_a_value_below_its_min_fails_cleanly(structure_fmu):
    """fmpy's own simulate_fmu, given rigid_mass_H1 = -1 kg (min 0 in the model
    description): the FMU answers fmi2Error (status 3) to fmi2SetReal, fmpy
    raises, the importer lives."""
    import subprocess
    import sys

    script = f"""
from fmpy import simulate_fmu
try:
    simulate_fmu({str(structure_fmu)!r}, stop_time=0.01, step_size=1e-3,
                 start_values={{"rigid_mass_H1": -1.0}})
except Exception as err:
    print("RAISED", type(err).__name__, err)
print("EXITED")
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "RAISED" in done.stdout and "fmi2SetReal failed with status 3 (error)" in \
        done.stdout, done.stdout + done.stderr
    assert done.stdout.rstrip().endswith("EXITED"), done.stdout
