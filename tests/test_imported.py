"""Imported structures: the beam's export round trip, the plate against its closed
form, the sparse reduction against a direct sparse solve, bad input."""

import csv
import importlib.util
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.io
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg

import beam_host as bh
import plate
from small_structures import MODAL_CASE, SHAPES
from beam_host.structures.beam import rayleigh_coefficients
from beam_host.solvers.harmonic import DampingCurve, harmonic_balance
from beam_host.structures.structure import assemble

EPS = np.finfo(float).eps
ROOT = Path(__file__).resolve().parents[1]


def beam_host(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "beam_host", *map(str, args)],
                          capture_output=True, text=True, timeout=900, cwd=cwd)


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """The default beam exported both ways by the command."""
    out = tmp_path_factory.mktemp("export")
    for kind in ("modal", "matrices"):
        done = beam_host("export", "--kind", kind, "--out", out / kind)
        assert done.returncode == 0, done.stderr
    return out


def _scaled_condition(K) -> float:
    d = 1 / np.sqrt(np.diag(K))
    return float(np.linalg.cond(K * np.outer(d, d)))


def _frfs(case, freqs):
    with DampingCurve.open("inprocess", bh.hole_parameters(case)) as curve:
        empty = harmonic_balance(assemble(case, "empty"), freqs, case.excite_point, 1.0).H
        loaded = harmonic_balance(assemble(case, "loaded", curve.rigid_masses), freqs,
                                  case.excite_point, 1.0, curve).H
        f_l = assemble(case, "loaded", curve.rigid_masses).natural_frequencies(5)[0]
    return empty, loaded, assemble(case, "empty").natural_frequencies(5)[0], f_l


@pytest.mark.parametrize("kind", ["modal", "matrices"])
def test_the_exported_beam_imports_back_to_the_built_in_results(exported, kind):
    beam = bh.default_case().with_options(backend="inprocess")
    case = bh.load_case(exported / kind / "case.toml").with_options(backend="inprocess")
    assert case.imported and case.structure.kind == kind, case.describe()
    assert case.point_names == beam.point_names and case.excite_name == "P6", case
    freqs = np.arange(1.0, 451.0, 1.0)
    ref, got = _frfs(beam, freqs), _frfs(case, freqs)
    # natural frequencies: the eigenvalues of the same pencil in other coordinates,
    # each to round-off x the (diagonally scaled) condition of its stiffness matrix:
    # 1.3e7 for the beam's, 4.3e7 for the exported K (the change to location DOFs)
    cond = max(_scaled_condition(assemble(beam, "empty").K),
               _scaled_condition(scipy.io.mmread(exported / kind / "K.mtx").toarray())
               if kind == "matrices" else 0.0)
    for name, a, b in (("empty", ref[2], got[2]), ("loaded", ref[3], got[3])):
        np.testing.assert_allclose(b, a, rtol=10 * cond * EPS,
                                   err_msg=f"{kind}: {name} frequencies (condition {cond:.3g})")
    # FRFs within 1e-6 of each point's FRF scale (its largest |H| over the sweep;
    # measured 8e-8 modal, 2.6e-8 matrices): at a zeta = 0.003 resonance an error
    # df/f in the frequencies becomes (df/f) / zeta of the peak
    for name, a, b in (("empty", ref[0], got[0]), ("loaded", ref[1], got[1])):
        scale = np.abs(a).max(axis=0)
        err = np.abs(b - a) / scale
        assert err.max() < 1e-6, f"{kind} {name}: {err.max():.3g} of the FRF's scale at " \
            f"{freqs[np.unravel_index(np.argmax(err), err.shape)[0]]:g} Hz"


def test_the_bouncing_bed_on_the_exported_beam_gives_the_built_in_results(exported):
    # bed_model = 1 on the imported beam: harmonic balance with the bed's describing
    # function around mode 1 (Gamma up to ~20 at the tip), and a free vibration whose
    # beds lift off and strike (Gamma ~ 3 at the tip after the release). Same system
    # in other coordinates, the same beds: the round trip's criterion, 1e-6 of scale
    # (measured 3e-7 for hb at the peak, 5e-8 for the free vibration)
    from beam_host.experiments.free import free_vibration

    cases = [c.with_options(backend="inprocess").with_options(bed_model=1) for c in
             (bh.default_case(), bh.load_case(exported / "modal" / "case.toml"))]
    freqs = np.array([11.0, 11.5, 11.8, 12.0])
    H, records = [], []
    for case in cases:
        with DampingCurve.open("inprocess", bh.hole_parameters(case)) as curve:
            res = harmonic_balance(assemble(case, "loaded", curve.rigid_masses), freqs,
                                   case.excite_point, case.force_amplitude, curve)
        assert not res.unconverged, res.unconverged
        H.append(res.H)
        run = free_vibration(case, "loaded", 0.3)
        assert run.damper_energy.sum() > 1e-3 * run.initial_energy, \
            "the beds dissipate almost nothing: no impacts, the test would be vacuous"
        records.append(run.acceleration)
    scale = np.abs(H[0]).max(axis=0)
    np.testing.assert_allclose(H[1] / scale, H[0] / scale, atol=1e-6, rtol=0,
                               err_msg="bed_model = 1, harmonic balance: imported vs built-in")
    scale = np.abs(records[0]).max(axis=0)
    np.testing.assert_allclose(records[1] / scale, records[0] / scale, atol=1e-6, rtol=0,
                               err_msg="bed_model = 1, free vibration: imported vs built-in")


@pytest.mark.slow
def test_the_exported_beam_runs_free_and_the_cosimulation_through_the_fmu(exported, fmu_path,
                                                                         tmp_path):
    # the same linear system in other coordinates: generalized-alpha is invariant
    # under a change of coordinates, so the time-domain results agree to round-off
    # and to the dampers' (identical) response
    case_file = exported / "modal" / "case.toml"
    done = beam_host("frf", "--case", case_file, "--fmu", fmu_path, "--fmin", "11",
                     "--fmax", "12", "--df", "1", "--out", tmp_path / "imported")
    assert done.returncode == 0, done.stderr
    done = beam_host("frf", "--fmu", fmu_path, "--fmin", "11", "--fmax", "12", "--df", "1",
                     "--out", tmp_path / "beam")
    assert done.returncode == 0, done.stderr
    tables = {}
    for name in ("imported", "beam"):
        with open(tmp_path / name / "frf.csv") as fh:
            rows = list(csv.reader(fh))
        tables[name] = (rows[0], np.array(rows[1:], dtype=float))
    assert tables["imported"][0] == tables["beam"][0], "the columns differ"
    np.testing.assert_allclose(tables["imported"][1], tables["beam"][1], rtol=1e-5,
                               err_msg="stepped sine through the FMU: imported vs built-in")
    summaries = {}
    for name, extra in (("imported", ["--case", case_file]), ("beam", [])):
        done = beam_host("free", *extra, "--fmu", fmu_path, "--duration", "1.1",
                         "--out", tmp_path / f"free_{name}")
        assert done.returncode == 0, done.stderr
        summaries[name] = json.loads((tmp_path / f"free_{name}" / "summary.json").read_text())
        with open(tmp_path / f"free_{name}" / "free.csv") as fh:
            summaries[name]["record"] = np.array(list(csv.reader(fh))[1:], dtype=float)
    a, b = summaries["imported"], summaries["beam"]
    for key in ("f1_empty", "f1_loaded", "zeta_empty", "zeta_loaded"):
        assert a[key] == pytest.approx(b[key], rel=1e-6), (key, a[key], b[key])
    scale = np.abs(b["record"]).max(axis=0)
    np.testing.assert_allclose(a["record"] / scale, b["record"] / scale, atol=1e-6, rtol=0,
                               err_msg="free vibration: imported vs built-in")


def _example():
    spec = importlib.util.spec_from_file_location("plate_modal", ROOT / "examples" /
                                                  "plate_modal.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_plate_example_against_its_closed_form(tmp_path):
    ex = _example()
    case = bh.load_case(ex.write_plate_case(tmp_path)).with_options(backend="inprocess")
    p = ex.PLATE
    table = ex.modes(30, **p)
    # empty: the modal sum of the closed-form modes, -w^2 sum phi(P)phi(E)/(w_k^2 - w^2 + 2i zeta w_k w)
    freqs = np.arange(20.0, 1001.0, 7.0)
    H = harmonic_balance(assemble(case, "empty"), freqs, case.excite_point, 10.0).H
    w = 2 * math.pi * freqs[:, None]
    wk = 2 * math.pi * np.array([f for f, _, _ in table])[None, :]
    scale = 2 / math.sqrt(p["rho"] * p["t"] * p["a"] * p["b"])

    def phi(x, y):
        return np.array([scale * math.sin(m * math.pi * x / p["a"]) *
                         math.sin(n * math.pi * y / p["b"]) for _, m, n in table])

    exc = phi(*ex.POINTS["P3"])
    for k, name in enumerate(case.point_names):
        direct = (-w ** 2 * phi(*ex.POINTS[name]) * exc / (wk ** 2 - w ** 2 + 2j * 0.005 * wk * w)
                  ).sum(axis=1)
        # diagonal modal solves: round-off only
        np.testing.assert_allclose(H[:, k], direct, rtol=1e-10, atol=1e-12 * np.abs(direct).max(),
                                   err_msg=f"plate, empty, {name}")
    # loaded: the powder's mass at the holes, M = I + sum m phi phi^T (dense, direct)
    with DampingCurve.open("inprocess", bh.hole_parameters(case)) as curve:
        masses = curve.rigid_masses.copy()
    Ph = np.array([phi(*xy) for xy in ex.HOLES]).T
    w2 = scipy.linalg.eigh(np.diag(wk[0] ** 2), np.eye(30) + (Ph * masses) @ Ph.T,
                           eigvals_only=True)
    np.testing.assert_allclose(assemble(case, "loaded", masses).natural_frequencies(5)[0],
                               np.sqrt(w2[:5]) / (2 * math.pi), rtol=1e-12,
                               err_msg="plate, loaded frequencies")


def test_a_reduction_that_does_not_settle_says_so(tmp_path, monkeypatch):
    # the same plate: the reduction settles (no warning); allowed a single static-
    # correction block it cannot compare two, and warns rather than going on silently
    import warnings

    import beam_host.structures.reduction as reduction
    from beam_host.structures.imported import modal_model

    path = plate.write_matrices_case(tmp_path, 40, 30, 8)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        modal_model(bh.load_case(path).structure)
    monkeypatch.setattr(reduction, "MAX_BLOCKS", 1)
    modal_model.cache_clear()
    with pytest.warns(UserWarning, match="did not settle within 1 static-correction"):
        modal_model(bh.load_case(path).structure)
    modal_model.cache_clear()


def test_the_sparse_reduction_matches_a_direct_sparse_solve(tmp_path):
    # 1200 DOFs: reduced to the modes below 2 fmax and the static correction; the
    # empty FRF at every frequency below fmax within 1e-4 (relative, over the points)
    for damping in (False, True):
        folder = tmp_path / ("damped" if damping else "rayleigh")
        path = plate.write_matrices_case(folder, 40, 30, 8, fmax=450.0, damping=damping)
        case = bh.load_case(path).with_options(backend="inprocess")
        s = assemble(case, "empty")
        np.testing.assert_allclose(s.natural_frequencies(6)[0],
                                   plate.fd_frequencies(6, 40, 30, **plate.PLATE), rtol=1e-9,
                                   err_msg="reduced model's modes vs the FD plate's closed form")
        freqs = np.arange(5.0, 451.0, 5.0)
        H = harmonic_balance(s, freqs, case.excite_point, 1.0).H
        K = scipy.io.mmread(folder / "K.mtx").tocsc()
        M = scipy.io.mmread(folder / "M.mtx").tocsc()
        with open(folder / "locations.csv") as fh:
            loc = {r["location"]: int(r["dof"]) for r in csv.DictReader(fh)}
        if damping:
            C = scipy.io.mmread(folder / "C.mtx").tocsc()
        else:
            f = np.sort(np.sqrt(np.diag(s.K))) / (2 * math.pi)
            a, b = rayleigh_coefficients(f[0], f[3], case.zeta)
            C = a * M + b * K
        rhs = np.zeros(K.shape[0])
        rhs[loc[case.excite_point]] = 1.0
        for i, fr in enumerate(freqs):
            wr = 2 * math.pi * fr
            x = scipy.sparse.linalg.spsolve((K - wr * wr * M + 1j * wr * C).tocsc(), rhs)
            direct = -wr * wr * x[[loc[n] for n in case.point_names]]
            err = np.linalg.norm(H[i] - direct) / np.linalg.norm(direct)
            assert err < 1e-4, f"damping={damping}: {err:.3g} at {fr:g} Hz"


@pytest.mark.slow
def test_free_frf_study_calibrate_on_an_imported_plate(tmp_path):
    path = plate.write_matrices_case(tmp_path / "plate", 40, 30, 8)
    case = bh.load_case(path).with_options(backend="inprocess")
    freqs = np.linspace(105.0, 115.0, 12)
    rows = bh.run_study(case, "packing", [0.4, 0.8], point=3, modes=1).table()
    assert [r["point"] for r in rows] == ["P3", "P3"], rows
    done = beam_host("study", "aspect", "--case", path, "--backend", "inprocess")
    assert done.returncode == 2 and "drilled volume" in done.stderr, done.stderr
    done = beam_host("run", "--case", path, "--backend", "inprocess")
    assert done.returncode == 2 and "imported" in done.stderr, done.stderr
    done = beam_host("frf", "--case", path, "--backend", "inprocess", "--method", "hb",
                     "--fmin", "100", "--fmax", "500", "--out", tmp_path / "x")
    assert done.returncode == 2 and "structure.fmax" in done.stderr, done.stderr
    # calibrate: damping_scale from the plate's own FRF at P1 and P3 (noise-free)
    truth = case.with_options(damping_scale=0.3)
    from beam_host.experiments.calibration import Level, Measurement, calibrate, forward

    data = Measurement("synthetic", ("P1", "P3"), [Level(5.0, np.arange(12) + 2, freqs, {})])
    with DampingCurve.open("inprocess", bh.hole_parameters(truth)) as curve:
        model = forward(truth, data, curve)
    data.levels[0].magnitude = model[0]
    cal = calibrate(case, data, fit=("damping_scale",))
    assert cal.fitted["damping_scale"][0] == pytest.approx(0.3, rel=1e-4), cal.fitted
    done = beam_host("free", "--case", path, "--backend", "inprocess", "--duration", "1.1",
                     "--out", tmp_path / "free")
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / "free" / "summary.json").read_text())
    assert summary["decay_point"] == "P3", summary["decay_point"]
    with open(tmp_path / "free" / "free.csv") as fh:
        assert next(csv.reader(fh)) == ["time", "P1", "P2", "P3", "P4"]


# ---------------------------------------------------------------------------
# Bad input: exit 2, one line naming the file, row and column (or the field)
# ---------------------------------------------------------------------------



def _modal(tmp_path, freqs="[10.0, 30.0]", shapes=SHAPES, excite="B"):
    (tmp_path / "shapes.csv").write_text("\n".join(shapes) + "\n")
    case = tmp_path / "case.toml"
    case.write_text(MODAL_CASE.replace("FREQS", freqs).replace("EXC", excite))
    return case


def _refused_naming(case, expected):
    """``modes`` on ``case`` exits 2 with one line that holds every text in ``expected``."""
    done = beam_host("modes", "--case", case)
    assert done.returncode == 2, (done.returncode, done.stderr)
    line = done.stderr.strip()
    assert "\n" not in line and "Traceback" not in line, done.stderr
    for text in expected:
        assert text in line, f"{text!r} not in: {line}"


@pytest.mark.parametrize("change,expected", [
    (dict(shapes=SHAPES[:2] + ["A,0.3,nan"] + SHAPES[3:]), ["shapes.csv", "row 3", "'mode_2'",
                                                            "finite"]),
    (dict(shapes=SHAPES[:2] + ["A,0.3,inf"] + SHAPES[3:]), ["shapes.csv", "row 3", "'mode_2'"]),
    (dict(shapes=SHAPES[:3] + ["B,0.5,x"]), ["shapes.csv", "row 4", "'mode_2'", "not a number"]),
    (dict(shapes=["location,mode_1"] + [r.rsplit(",", 1)[0] for r in SHAPES[1:]]),
     ["shapes.csv", "row 1", "missing column mode_2", "mode_1,mode_2"]),
    (dict(freqs="[10.0, -30.0]"), ["structure.frequencies[1]", "-30.0", "> 0"]),
    (dict(freqs="[30.0, 10.0]"), ["structure.frequencies[1]", "10.0", "ascending"]),
    (dict(excite="NOWHERE"), ["excitation.point", "'NOWHERE'", "a location of shapes.csv"]),
    (dict(shapes=[r for r in SHAPES if not r.startswith("H1")]),
     ["holes[0].location", "'H1'", "a location of shapes.csv"]),
    (dict(shapes=[r for r in SHAPES if not r.startswith("A,")]),
     ["measurement.points[0]", "'A'", "a location of shapes.csv"]),
])
def test_bad_modal_input_exits_2_naming_where(tmp_path, change, expected):
    _refused_naming(_modal(tmp_path, **change), expected)


def _matrices(tmp_path, K=None, M=None, locations=None):
    n = 6
    K0 = scipy.sparse.diags([-np.ones(n - 1), 2 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1])
    scipy.io.mmwrite(tmp_path / "K.mtx", (1e4 * K0 if K is None else K).tocoo())
    scipy.io.mmwrite(tmp_path / "M.mtx", (scipy.sparse.identity(n) if M is None else M).tocoo())
    (tmp_path / "locations.csv").write_text(
        "\n".join(locations or ["location,dof", "H1,1", "A,3", "B,5"]) + "\n")
    case = tmp_path / "case.toml"
    case.write_text(MODAL_CASE.replace('kind = "modal"\nfrequencies = FREQS\nshapes = '
                                       '"shapes.csv"', 'kind = "matrices"\nmass = "M.mtx"\n'
                                       'stiffness = "K.mtx"\nlocations = "locations.csv"\n'
                                       'fmax = 10.0').replace("EXC", "B")
                    + "\n[damping]\nzeta = 0.01\nmodes = [1, 2]\n")
    return case


def test_a_tiny_matrix_model_runs(tmp_path):
    done = beam_host("modes", "--case", _matrices(tmp_path), "--count", "2", "--json")
    assert done.returncode == 0, done.stderr
    f = json.loads(done.stdout)["empty"]
    exact = np.sqrt(1e4 * (2 - 2 * np.cos(np.arange(1, 3) * np.pi / 7))) / (2 * np.pi)
    np.testing.assert_allclose(f, exact, rtol=1e-10, err_msg="6-DOF chain")


@pytest.mark.parametrize("change,expected", [
    (dict(K=scipy.sparse.csr_matrix(np.triu(np.ones((6, 6))) + 6 * np.eye(6))),
     ["K.mtx", "row 1", "column '2'", "not symmetric"]),
    # the file named first is the bad one (the stiffness is the reference)
    (dict(M=scipy.sparse.identity(5)), ["M.mtx: 5 x 5", "stiffness K.mtx is 6 x 6",
                                        "same size"]),
    (dict(K=scipy.sparse.csr_matrix(np.ones((6, 5)))), ["K.mtx", "6 x 5", "square"]),
    (dict(locations=["location,dof", "H1,1", "A,6", "B,5"]),
     ["locations.csv", "row 3", "'dof'", "out of range", "0..5"]),
    (dict(locations=["location,dof", "H1,1", "A,-1", "B,5"]), ["locations.csv", "row 3"]),
    (dict(locations=["location,dof", "H1,1", "A,2.5", "B,5"]),
     ["locations.csv", "row 3", "'dof'", "not an integer"]),
    (dict(locations=["location,dof", "H1,1", "B,5"]),
     ["measurement.points[0]", "'A'", "a location of locations.csv"]),
])
def test_bad_matrix_input_exits_2_naming_where(tmp_path, change, expected):
    _refused_naming(_matrices(tmp_path, **change), expected)
