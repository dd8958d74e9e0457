"""The engineer's own files (host-and-cosim.md section 11): modal models from a
Nastran OP2, an MAPDL .rst/.full and UFF 55; UFF 58 measurements and PSDs in;
every FRF out as UFF 58.

Real files from the readers' projects are in tests/data/fe (README there: origin
and licence); each is checked against a value computed without the importer:
the .f06's printed eigenvalues, a dense eigen-solve of the .full's own
matrices, a modal FRF summed here from the UFF file's raw numbers. The built-in
beam goes out and back as UFF 55 + 15 (its shapes NORM=MAX-scaled, their modal
masses given) and in inch–pound units. The tests of a reader skip, saying how to
install it, where it is missing (.ci/run installs them).
"""

from __future__ import annotations

import csv
import json
import math
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

import beam_host as bh
from beam_host import cli

DATA = Path(__file__).resolve().parent / "data" / "fe"
ROOT = Path(__file__).resolve().parents[1]
EPS = np.finfo(float).eps
#: UFF 55 writes E13.5: 6 significant digits, a relative rounding of 5e-6.
UFF55 = 5e-6


def _pynastran():
    done = subprocess.run([sys.executable, "-c", "import pyNastran"], capture_output=True)
    if done.returncode != 0:
        pytest.skip('no pyNastran: python -m pip install --no-deps "pyNastran==1.4.1" '
                    "cpylog docopt-ng")


def _case(folder: Path, structure: str, points=("P1", "P2"), holes=("H1", "H2"),
          excite="P1", extra: str = "") -> Path:
    text = (structure + "\n[measurement]\npoints = " + json.dumps(list(points))
            + f'\n[excitation]\npoint = "{excite}"\n'
            + "".join(f'[[holes]]\nlocation = "{h}"\ndiameter = 0.01\ndepth = 0.012\n'
                      for h in holes)
            + '[simulation]\nbackend = "inprocess"\n' + extra)
    path = folder / "case.toml"
    path.write_text(text)
    return path


def _run(capsys, *argv) -> tuple:
    try:
        status = cli.main([str(a) for a in argv])
    except SystemExit as stop:
        status = stop.code
    captured = capsys.readouterr()
    return status, captured.out, captured.err


# ---------------------------------------------------------------------------
# Nastran
# ---------------------------------------------------------------------------

NASTRAN = '''[structure]
kind = "nastran"
file = "beam_modes_m1.op2"
units = "in-lbf-s"
fmax = 6000.0
[structure.locations]
H1 = [6, "Y"]
H2 = [11, "Y"]
P1 = [12, "Y"]
P2 = [7, "Z"]
'''


def _f06_cycles(path: Path) -> np.ndarray:
    """The CYCLES column of the .f06's REAL EIGENVALUES table, as printed."""
    lines = path.read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if "R E A L   E I G E N V A L U E S" in line)
    out = []
    for line in lines[start + 3:]:
        parts = line.split()
        if len(parts) != 7 or not parts[0].isdigit():
            break
        out.append(float(parts[4]))
    return np.array(out)


def test_a_nastran_op2_with_norm_max_gives_the_f06s_frequencies(tmp_path, capsys):
    """beam_modes_m1.op2 (EIGRL NORM=MAX, generalised masses 0.0037–0.022): the
    imported modes are the .f06's printed cycles to its 7 digits (a 5e-7 relative
    rounding), and `modes` prints the file's numbers beside them."""
    _pynastran()
    shutil.copy(DATA / "beam_modes_m1.op2", tmp_path)
    case = _case(tmp_path, NASTRAN)
    status, out, err = _run(capsys, "modes", "--case", case, "--count", "10", "--json")
    assert status == 0, err
    got = json.loads(out)
    f06 = _f06_cycles(DATA / "beam_modes.f06")
    assert len(f06) == 10, f06
    np.testing.assert_allclose(got["empty"], f06, rtol=5e-7, err_msg="against the f06")
    np.testing.assert_allclose(got["file"], f06, rtol=5e-7, err_msg="the file's own column")
    assert all(a < b for a, b in zip(got["loaded"][::2], got["empty"][::2])), \
        "the powder's mass lowers the Y bending modes"


def test_the_same_op2_in_other_units_scales_frequencies_by_the_time_unit(tmp_path, capsys):
    """mm-kg-ms reads the file's 456.66 cycles per ms as 456 660 Hz: fmax 6000 Hz
    then keeps none, and says so (the units are applied, not ignored)."""
    _pynastran()
    shutil.copy(DATA / "beam_modes_m1.op2", tmp_path)
    case = _case(tmp_path, NASTRAN.replace('"in-lbf-s"', '"mm-kg-ms"'))
    status, _, err = _run(capsys, "modes", "--case", case)
    assert status == 2 and "no mode below 2 fmax = 12000 Hz (the first is 456660 Hz)" in err, err


def test_a_free_free_op2s_rigid_body_modes_are_refused_or_kept_at_zero(tmp_path, capsys):
    _pynastran()
    shutil.copy(DATA / "modes_elements.op2", tmp_path)
    table = ('[structure]\nkind = "nastran"\nfile = "modes_elements.op2"\nunits = "SI"\n'
             '[structure.locations]\nH1 = [1, "Z"]\nH2 = [2, "Z"]\nP1 = [3, "Z"]\n'
             'P2 = [4, "X"]\n')
    case = _case(tmp_path, table)
    status, _, err = _run(capsys, "modes", "--case", case)
    lines = err.strip().splitlines()
    assert status == 2 and len(lines) == 1 and "3 rigid-body mode(s)" in lines[0], err
    assert 'rigid_modes = "keep"' in lines[0], lines
    case = _case(tmp_path, table.replace('units = "SI"', 'units = "SI"\nrigid_modes = "keep"'))
    status, out, err = _run(capsys, "modes", "--case", case, "--count", "3", "--json")
    assert status == 0, err
    assert json.loads(out)["empty"] == [0.0, 0.0, 0.0], out


# ---------------------------------------------------------------------------
# MAPDL
# ---------------------------------------------------------------------------

def _mapdl_examples() -> Path:
    examples = pytest.importorskip("ansys.mapdl.reader.examples",
                                   reason='no ansys-mapdl-reader: python -m pip install -e '
                                   '".[ansys]"')
    return Path(examples.__file__).parent


def test_an_mapdl_full_is_a_matrices_structure_with_the_full_files_own_frequencies(
        tmp_path, capsys):
    """file.full's K and M (one triangle stored, constrained DOFs zero): the host's
    lowest modes equal a dense eigen-solve of the same matrices here, to the
    reduction's 1e-8."""
    import scipy.linalg
    from ansys.mapdl import reader

    full = _mapdl_examples() / "file.full"
    dofs, k, m = reader.read_binary(str(full)).load_km(sort=True)
    K, M = k.toarray(), m.toarray()
    K, M = K + np.triu(K, 1).T, M + np.triu(M, 1).T
    free = np.diag(K) != 0
    w2 = scipy.linalg.eigh(K[np.ix_(free, free)], M[np.ix_(free, free)], eigvals_only=True,
                           subset_by_index=[0, 5])
    want = np.sqrt(w2) / (2 * np.pi)
    node = int(dofs[free][0][0])
    table = (f'[structure]\nkind = "matrices"\nfull = "{full}"\nunits = "SI"\nfmax = 12000.0\n'
             f'[structure.locations]\nH1 = [{node}, "Z"]\nH2 = [{node}, "Y"]\n'
             f'P1 = [{node}, "X"]\nP2 = [{int(dofs[free][-1][0])}, "Z"]\n')
    status, out, err = _run(capsys, "modes", "--case", _case(tmp_path, table), "--count", "6",
                            "--json")
    assert status == 0, err
    np.testing.assert_allclose(json.loads(out)["empty"], want, rtol=1e-8,
                               err_msg="the .full's own eigen-solve")


def test_an_mapdl_rst_gives_its_frequencies_and_needs_its_normalisation_said(tmp_path,
                                                                            capsys):
    """file.rst keeps no generalised masses: without full = or normalisation = it is
    refused in one line; with normalisation = "mass" its modes are the .rst's own
    time values (Hz). (ansys-mapdl-reader's shipped file.full is another model:
    its first mode is 1283.2 Hz where file.rst's is 7366.5 Hz, so the pair cannot
    check one another.)"""
    from ansys.mapdl import reader

    rst = _mapdl_examples() / "file.rst"
    table = (f'[structure]\nkind = "ansys"\nfile = "{rst}"\nunits = "SI"\nfmax = 15000.0\n'
             '[structure.locations]\nH1 = [10, "Z"]\nH2 = [20, "Y"]\nP1 = [30, "X"]\n'
             'P2 = [40, "Z"]\n')
    status, _, err = _run(capsys, "modes", "--case", _case(tmp_path, table))
    assert status == 2 and "holds no generalised masses" in err, err
    table = table.replace('units = "SI"', 'units = "SI"\nnormalisation = "mass"')
    status, out, err = _run(capsys, "modes", "--case", _case(tmp_path, table), "--count", "6",
                            "--json")
    assert status == 0, err
    want = reader.read_binary(str(rst)).time_values[:6]
    np.testing.assert_allclose(json.loads(out)["empty"], want, rtol=1e-12,
                               err_msg="the .rst's frequencies")


# ---------------------------------------------------------------------------
# UFF 55 + 15
# ---------------------------------------------------------------------------

def _write_uff(path: Path, records: list) -> None:
    import pyuff

    path.unlink(missing_ok=True)
    uff = pyuff.UFF(str(path))
    for r in records:
        uff.write_sets(r, mode="add")


def test_a_uff55_modal_frf_summed_by_hand_is_the_hosts_empty_frf(tmp_path, capsys):
    """pyuff's uff55_translation.uff (3 modes, no modal masses, no nodes): said
    mass-normalised, in SI. H(ω) = Σ_k φ_ik φ_jk (−ω²)/(ω_k² − ω² + 2iζω_kω), summed
    here from pyuff's raw read, equals frf's empty accelerance at two locations to
    round-off (the host solves the same three modes)."""
    import pyuff

    shutil.copy(DATA / "uff55_translation.uff", tmp_path)
    table = ('[structure]\nkind = "uff"\nfile = "uff55_translation.uff"\nunits = "SI"\n'
             'normalisation = "mass"\nfmax = 20.0\n[structure.locations]\nH1 = [1, "X"]\n'
             'H2 = [2, "Y"]\nP1 = [3, "Z"]\nP2 = [2, "X"]\n')
    zeta = 0.02
    case = _case(tmp_path, table, extra=f"[damping]\nzeta = {zeta}\n")
    status, _, err = _run(capsys, "frf", "--case", case, "--method", "hb", "--fmin", "5",
                          "--fmax", "16", "--df", "0.25", "--out", tmp_path / "out")
    assert status == 0, err
    raw = pyuff.UFF(str(DATA / "uff55_translation.uff")).read_sets()
    f = np.arange(5, 16.0001, 0.25)
    w = 2 * np.pi * f

    def phi(n, d):
        return np.array([np.real(r[f"r{d}"][list(r["node_nums"]).index(n)]) for r in raw])

    wk = 2 * np.pi * np.array([r["freq"] for r in raw])
    with open(tmp_path / "out" / "frf.csv") as fh:
        rows = list(csv.DictReader(line for line in fh if not line.startswith("#")))
    excite = phi(3, 3)
    for name, (n, d) in (("P1", (3, 3)), ("P2", (2, 1))):
        H = np.array([np.sum(phi(n, d) * excite * (-x * x) / (wk ** 2 - x * x
                                                              + 2j * zeta * wk * x))
                      for x in w])
        got = np.array([float(r[f"empty_{name}"]) for r in rows])
        np.testing.assert_allclose(got, np.abs(H), rtol=1e-10, err_msg=f"{name}: hand sum")


def _beam_modes(tmp_path: Path, capsys) -> tuple:
    """The built-in beam's modal export: (frequencies, damping ratios, names, shapes)."""
    status, _, err = _run(capsys, "export", "--kind", "modal", "--out", tmp_path / "modal")
    assert status == 0, err
    exported = tomllib.loads((tmp_path / "modal" / "case.toml").read_text())["structure"]
    with open(tmp_path / "modal" / "shapes.csv") as fh:
        rows = list(csv.reader(fh))[1:]
    names = [r[0] for r in rows]
    shapes = np.array([[float(x) for x in r[1:]] for r in rows])
    return (np.array(exported["frequencies"]), np.array(exported["damping_ratios"]), names,
            shapes)


def _uff_of(freqs, shapes, names, length: float, mass: float, gm_scale) -> list:
    """UFF 164 (units) + 15 (nodes) + 55 (modes) of mass-normalised SI ``shapes``
    (locations × modes) in a unit system of ``length`` m and ``mass`` kg, each
    mode scaled by ``gm_scale[k]`` with its modal mass 1/gm_scale² (NORM=MAX-like)."""
    import pyuff

    nodes = np.arange(1, len(names) + 1)
    force = mass * length            # (time in s): the unit force
    records = [pyuff.prepare_164(units_code=9, units_description="test", temp_mode=1,
                                 length=1.0 / length, force=1.0 / force, temp=1.0,
                                 temp_offset=273.15),
               pyuff.prepare_15(node_nums=nodes, def_cs=np.zeros(len(nodes), int),
                                disp_cs=np.zeros(len(nodes), int),
                                color=np.ones(len(nodes), int),
                                x=np.arange(len(nodes), dtype=float), y=np.zeros(len(nodes)),
                                z=np.zeros(len(nodes)))]
    for k, f in enumerate(freqs):
        psi = shapes[:, k] * math.sqrt(mass) * gm_scale[k]      # φ in √(mass unit)⁻¹, scaled
        zero = np.zeros(len(nodes))
        records.append(pyuff.prepare_55(model_type=1, id1="NONE", id2="NONE", id3="NONE",
                                        id4="NONE", id5="NONE", analysis_type=2, data_ch=2,
                                        spec_data_type=8, data_type=2, load_case=1,
                                        mode_n=k + 1, freq=float(f),
                                        modal_m=gm_scale[k] ** 2, modal_damp_vis=0.0,
                                        modal_damp_his=0.0, node_nums=nodes, r1=zero, r2=zero,
                                        r3=psi))
    return records


@pytest.fixture(scope="module")
def beam_round_trip(tmp_path_factory):
    """The built-in beam as UFF 55 + 15 in SI and in in–lbf–s, imported."""
    pytest.importorskip("pyuff")
    tmp = tmp_path_factory.mktemp("uff_beam")

    class _Capsys:                      # the export, outside pytest's capture fixture
        def readouterr(self):
            return type("C", (), {"out": "", "err": ""})()

    freqs, ratios, names, shapes = _beam_modes(tmp, _Capsys())
    scale = 1.0 / np.max(np.abs(shapes), axis=0)               # max component 1
    cases = {}
    for units, (length, mass) in (("SI", (1.0, 1.0)),
                                  ("in-lbf-s", (0.0254, 4.4482216152605 / 0.0254))):
        folder = tmp / units
        folder.mkdir()
        _write_uff(folder / "beam.uff", _uff_of(freqs, shapes, names, length, mass, scale))
        locations = "".join(f'{n} = [{i + 1}, "Z"]\n' for i, n in enumerate(names))
        # every mode kept (fmax above half the last): the beam's FE FRF has them all
        table = ('[structure]\nkind = "uff"\nfile = "beam.uff"\n'
                 f"fmax = {float(freqs.max())!r}\n"
                 f"damping_ratios = {json.dumps(list(ratios))}\n"
                 "[structure.locations]\n" + locations)
        points = [n for n in names if n.startswith("P")]
        cases[units] = bh.load_case(_case(folder, table, points=points,
                                          holes=[n for n in names if n.startswith("H")],
                                          excite="P6"))
    return cases, freqs, names, shapes, ratios


def _assert_round_trip(case, freqs, ratios, names, shapes, eps: float, what: str) -> None:
    """The imported ``case`` against the built-in beam: frequencies to ``eps``, the
    empty and loaded FRFs 1–450 Hz at the six points within what a relative
    rounding ``eps`` of every stored number allows. Each modal term
    φ_p φ_e ω²/Δ_k (Δ_k = ω_k² − ω² + 2iζ_kω_kω) moves by ``eps`` per rounded
    factor, and by eps · 2ω_k²/|Δ_k| through its frequency (a resonance of
    half-width ζ shifts by δ/ζ): the bound is 4 × the sum of those over the modes,
    over |H| (large where the terms cancel, at an antiresonance). The loaded
    structure adds the powder's mass at the holes, a small change of the same
    terms: its bound is the empty one's, scaled by the loaded |H|."""
    base = bh.default_case().with_options(backend="inprocess")
    np.testing.assert_allclose(case.structure.frequencies, freqs, rtol=eps,
                               err_msg=f"{what}: frequencies")
    f = np.arange(1.0, 451.0, 1.0)
    ref = bh.compute_frf(base, f, "hb", refine=False)
    out = bh.compute_frf(case, f, "hb", refine=False)
    w, wk = 2 * np.pi * f[:, None], 2 * np.pi * freqs[None, :]
    delta = np.abs(wk ** 2 - w ** 2 + 2j * ratios[None, :] * wk * w)
    excite = shapes[names.index("P6")]
    for j, point in enumerate(ref.point_names):
        terms = np.abs(shapes[names.index(point)] * excite)[None, :] * w ** 2 / delta
        rounding = 4 * eps * np.sum(terms * (3 + 2 * wk ** 2 / delta), axis=1)
        for state in ("H_empty", "H_loaded"):
            a, b = getattr(ref, state)[:, j], getattr(out, state)[:, j]
            err = np.abs(b - a)
            bound = rounding * np.maximum(1.0, np.abs(a) / np.abs(ref.H_empty[:, j]))
            worst = int(np.argmax(err / bound))
            assert np.all(err <= bound), \
                f"{what}, {state} {point}: {err[worst]:.3g} at {f[worst]} Hz, bound " \
                f"{bound[worst]:.3g}"


def test_the_beam_out_and_back_as_uff55_gives_its_frequencies_and_frfs(beam_round_trip):
    """UFF 55 stores E13.5: 6 digits, a relative rounding of 5e-6 (1e-8 is out of
    this format's reach); every shape NORM=MAX-scaled with its modal mass given."""
    cases, freqs, names, shapes, ratios = beam_round_trip
    _assert_round_trip(cases["SI"], freqs, ratios, names, shapes, UFF55, "UFF 55")


@pytest.mark.slow
def test_the_beam_out_and_back_as_an_op2_written_by_pynastran(beam_round_trip, tmp_path,
                                                             capsys):
    """The beam's 80 modes written as an OP2 by pyNastran's own writer
    (tests/op2_writer.py, on the grids of a real OP2) and imported back. OP2
    eigenvectors and their headers' eigenvalues are single precision: a rounding
    of 2^-24 = 6e-8 (1e-8 is out of reach here too). pyNastran writes no
    eigenvalue table (LAMA): without `normalisation = "mass"` that OP2 is refused,
    its generalised masses unknown; with it, the FRFs within the rounding's bound."""
    _pynastran()
    cases, freqs, names, shapes, ratios = beam_round_trip
    np.savez(tmp_path / "modes.npz", frequencies=freqs, shapes=shapes)
    done = subprocess.run([sys.executable, str(Path(__file__).parent / "op2_writer.py"),
                           str(DATA / "beam_modes_m1.op2"), str(tmp_path / "modes.npz"),
                           str(tmp_path / "beam.op2")], capture_output=True, text=True,
                          cwd=ROOT, env={**__import__("os").environ, "PYTHONPATH": str(ROOT)})
    assert done.returncode == 0, done.stderr[-2000:]
    locations = "".join(f'{n} = [{i + 1}, "Z"]\n' for i, n in enumerate(names))
    table = ('[structure]\nkind = "nastran"\nfile = "beam.op2"\nunits = "SI"\n'
             f"fmax = {float(freqs.max())!r}\ndamping_ratios = {json.dumps(list(ratios))}\n"
             "[structure.locations]\n" + locations)
    points = [n for n in names if n.startswith("P")]
    holes = [n for n in names if n.startswith("H")]
    path = _case(tmp_path, table, points=points, holes=holes, excite="P6")
    status, _, err = _run(capsys, "modes", "--case", path)
    assert status == 2 and "no eigenvalue table (LAMA)" in err, err
    path = _case(tmp_path, table.replace('units = "SI"', 'units = "SI"\nnormalisation = "mass"'),
                 points=points, holes=holes, excite="P6")
    _assert_round_trip(bh.load_case(path), freqs, ratios, names, shapes, 2.0 ** -24, "OP2")


def test_a_model_in_inch_pounds_gives_the_same_si_answer(beam_round_trip):
    """The same beam written in in–lbf–s (lengths in inches, masses in lbf·s²/in,
    a UFF 164 saying so): the same frequencies and FRFs as in SI, to the two
    files' 6-digit roundings."""
    cases = beam_round_trip[0]
    np.testing.assert_allclose(cases["in-lbf-s"].structure.frequencies,
                               cases["SI"].structure.frequencies, rtol=2 * UFF55,
                               err_msg="frequencies")
    f = np.array([5.0, 40.0, 150.0, 300.0])
    a = bh.compute_frf(cases["SI"], f, "hb", refine=False).H_loaded
    b = bh.compute_frf(cases["in-lbf-s"], f, "hb", refine=False).H_loaded
    np.testing.assert_allclose(np.abs(b), np.abs(a), rtol=1e-4, err_msg="FRFs")


# ---------------------------------------------------------------------------
# UFF 58: FRFs out, measurements and PSDs in
# ---------------------------------------------------------------------------

def test_every_frf_is_written_as_uff58_and_pyuff_reads_the_same_numbers(tmp_path, capsys):
    import pyuff

    status, _, err = _run(capsys, "frf", "--method", "hb", "--backend", "inprocess", "--fmin",
                          "8", "--fmax", "16", "--df", "0.5", "--out", tmp_path)
    assert status == 0, err
    records = pyuff.UFF(str(tmp_path / "frf.uff")).read_sets()
    assert [r["id1"].strip() for r in records] == \
        [f"{s} P{k}" for s in ("empty", "loaded") for k in range(1, 7)]
    with open(tmp_path / "frf.csv") as fh:
        rows = list(csv.DictReader(line for line in fh if not line.startswith("#")))
    for r in records:
        state, point = r["id1"].split()
        assert (r["func_type"], r["ordinate_spec_data_type"], r["orddenom_spec_data_type"],
                r["abscissa_spec_data_type"]) == (4, 12, 13, 18), r["id1"]
        assert (r["rsp_node"], r["rsp_dir"], r["ref_node"], r["ref_dir"]) == \
            (int(point[1:]), 3, 6, 3), r["id1"]
        np.testing.assert_array_equal(r["x"], [float(x["frequency"]) for x in rows])
        np.testing.assert_allclose(np.abs(r["data"]),
                                   [float(x[f"{state}_{point}"]) for x in rows], rtol=EPS,
                                   err_msg=r["id1"])


def _measured_uff(path: Path, data, form: str, binary: int) -> None:
    """The CSV's |A/F| as UFF 58 FRFs of ``form`` (accelerance or mobility), each
    record one point at one force level (its z-axis value)."""
    import pyuff

    records = []
    for lv in data.levels:
        w = 2 * np.pi * lv.frequency
        for p in data.points:
            a = lv.magnitude[p]
            value = a if form == "accelerance" else a / w          # |V/F| = |A/F| / ω
            records.append(pyuff.prepare_58(
                binary=binary, func_type=4, id1=f"{p}", rsp_node=int(p[1:]), rsp_dir=3,
                ref_node=6, ref_dir=3, ord_data_type=6 if binary else 5,
                abscissa_spacing=0, abscissa_spec_data_type=18,
                ordinate_spec_data_type=12 if form == "accelerance" else 11,
                ordinate_axis_units_lab="m/s^2" if form == "accelerance" else "mm/s",
                orddenom_spec_data_type=13, orddenom_axis_units_lab="N",
                z_axis_spec_data_type=13, z_axis_value=lv.force,
                data=(value * (1.0 if form == "accelerance" else 1e3)).astype(complex),
                x=lv.frequency))
    _write_uff(path, records)


@pytest.fixture(scope="module")
def synthetic_zeta():
    """(the case, the synthetic measurement, ζ0 fitted from it as the CSV gives it)."""
    from beam_host.experiments.calibration import calibrate
    from test_calibrate import around_modes_1_and_2, synthetic

    base = bh.default_case().with_options(backend="inprocess")
    data = synthetic(base.with_options(zeta=0.0071), around_modes_1_and_2(10), (0.5,),
                     points=("P4", "P6"))
    return base, data, calibrate(base, data, fit=("zeta",)).fitted["zeta"][0]


@pytest.mark.parametrize("form,binary", [("accelerance", 1), ("mobility", 1),
                                         ("accelerance", 0), ("mobility", 0)])
def test_calibrate_from_uff58_recovers_the_csvs_knobs(tmp_path, synthetic_zeta, form,
                                                      binary):
    """Synthetic |H| (the model at ζ0 = 0.0071, 2 % noise) as the CSV and as UFF 58
    (accelerance in m/s², mobility in mm/s, binary and ASCII): the measurement
    read back equals the CSV's, to the double (binary) or to E13.5's 6 digits
    (ASCII), and the fitted ζ0 to 1e-6 (binary) or to the rounding's effect on the
    fit, the rounding over √N of the 40 values (ASCII)."""
    from beam_host.experiments.calibration import calibrate, read_measurement

    base, data, ref = synthetic_zeta
    _measured_uff(tmp_path / "m.uff", data, form, binary)
    got = read_measurement(tmp_path / "m.uff", base.point_names)
    assert got.points == data.points and len(got.levels) == 1
    tol = 1e-13 if binary else UFF55
    for p in data.points:
        np.testing.assert_allclose(got.levels[0].magnitude[p], data.levels[0].magnitude[p],
                                   rtol=tol, err_msg=f"{form}, binary {binary}: {p}")
    fit = calibrate(base, got, fit=("zeta",)).fitted["zeta"][0]
    bound = 1e-6 if binary else UFF55 / math.sqrt(40) * 10
    assert abs(fit / ref - 1) <= bound, f"zeta {fit} against the CSV's {ref}"


def test_a_controllers_uff58_psd_profile_is_read_in_si(tmp_path):
    """pyuff's sample_dataset58_psd.uff (VibControl Random, g²/Hz, 0–3200 Hz): the
    0 Hz line dropped, every level × g0² = 96.17 (m/s²)²/Hz per g²/Hz, and it is an
    acceleration: --input force refuses it."""
    import pyuff

    from beam_host.random_vibration.psd import Psd

    raw = pyuff.UFF(str(DATA / "sample_dataset58_psd.uff")).read_sets()
    psd = Psd.read(DATA / "sample_dataset58_psd.uff")
    assert psd.quantity == "acceleration"
    np.testing.assert_array_equal(psd.frequency, raw["x"][1:])
    np.testing.assert_allclose(psd.level, np.real(raw["data"][1:]) * 9.80665 ** 2, rtol=EPS,
                               err_msg="g²/Hz to (m/s²)²/Hz")
    with pytest.raises(bh.InputError, match="an acceleration PSD, while --input force"):
        bh.compute_random(bh.default_case().with_options(backend="inprocess"), psd)


# ---------------------------------------------------------------------------
# Bad files: one line, status 2, nothing written
# ---------------------------------------------------------------------------

def _bad_uff_frf(folder: Path, what: str) -> Path:
    import pyuff

    f = np.array([10.0, 11.0, 12.0, 13.0])
    if what == "order":
        f = np.array([10.0, 12.0, 11.0, 13.0])
    record = pyuff.prepare_58(binary=1, func_type=4, rsp_node=99 if what == "node" else 6,
                              rsp_dir=3, ref_node=6, ref_dir=3, ord_data_type=6,
                              abscissa_spacing=0, abscissa_spec_data_type=18,
                              ordinate_spec_data_type=12, orddenom_spec_data_type=13,
                              z_axis_spec_data_type=13, z_axis_value=1.0,
                              data=np.ones(4, complex), x=f)
    path = folder / f"{what}.uff"
    _write_uff(path, [record])
    if what == "nan":        # pyuff's writer turns NaN into 0: put one into the doubles
        import struct

        raw = path.read_bytes()
        one = struct.pack("<d", 1.0)
        assert raw.count(one) >= 4, "the record's values are not where expected"
        path.write_bytes(raw.replace(one, struct.pack("<d", math.nan), 1))
    return path


def _structure_case(folder: Path, name: str) -> Path:
    shutil.copy(DATA / "beam_modes_m1.op2", folder)
    shutil.copy(DATA / "static_elements.op2", folder)
    shutil.copy(DATA / "heat_engine_housing.uff", folder)
    shutil.copy(DATA / "sample_dataset58_psd.uff", folder)
    tables = {
        "op2-static": NASTRAN.replace("beam_modes_m1.op2", "static_elements.op2"),
        "op2-node": NASTRAN.replace('P1 = [12, "Y"]', 'P1 = [1042, "Y"]'),
        "op2-direction": NASTRAN.replace('P1 = [12, "Y"]', 'P1 = [12, "R2"]'),
        "op2-no-units": NASTRAN.replace('units = "in-lbf-s"\n', ""),
        "uff-no-modes": NASTRAN.replace('"nastran"', '"uff"').replace(
            "beam_modes_m1.op2", "heat_engine_housing.uff"),
        "uff-a-psd": NASTRAN.replace('"nastran"', '"uff"').replace(
            "beam_modes_m1.op2", "sample_dataset58_psd.uff"),
    }
    return _case(folder, tables[name])


@pytest.mark.parametrize("name,needle", [
    ("op2-static", "no normal modes in it"),
    ("op2-node", "node 1042 is not in beam_modes_m1.op2"),
    ("op2-direction", "a direction of the model's global frame"),
    ("op2-no-units", "beam_modes_m1.op2 does not say its units (Nastran files never do)"),
    ("uff-no-modes", "no mode shapes in it"),
    ("uff-a-psd", "no mode shapes in it"),
])
def test_a_bad_structure_file_is_one_line_status_2_and_nothing_written(tmp_path, capsys,
                                                                       name, needle):
    if name.startswith("op2-") and name not in ("op2-direction", "op2-no-units"):
        _pynastran()
    case = _structure_case(tmp_path, name)
    before = set(tmp_path.rglob("*"))
    status, _, err = _run(capsys, "frf", "--case", case, "--method", "hb", "--out",
                          tmp_path / "out")
    lines = err.strip().splitlines()
    assert status == 2 and len(lines) == 1 and needle in lines[0], err
    assert set(tmp_path.rglob("*")) == before, "something was written"


@pytest.mark.parametrize("what,needle", [
    ("node", "the response node 99 +Z is no measurement point of the case"),
    ("nan", "a value that is not a finite number"),
    ("order", "the frequencies do not ascend (12.0 then 11.0 Hz)"),
])
def test_a_bad_measured_uff_is_one_line_status_2(tmp_path, capsys, what, needle):
    path = _bad_uff_frf(tmp_path, what)
    before = set(tmp_path.rglob("*"))
    status, _, err = _run(capsys, "calibrate", "--measured", path, "--backend", "inprocess",
                          "--out", tmp_path / "out")
    lines = err.strip().splitlines()
    assert status == 2 and len(lines) == 1 and needle in lines[0], err
    assert set(tmp_path.rglob("*")) == before, "something was written"


def test_a_missing_reader_is_named_with_the_command_that_installs_it(tmp_path, capsys,
                                                                     monkeypatch):
    """pyNastran hidden from the OP2 reader's child process (a package of that name
    without its op2 module first on PYTHONPATH), ansys-mapdl-reader hidden in this
    one: one line each, naming how to install it, status 2."""
    fake = tmp_path / "hide" / "pyNastran"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text("")
    monkeypatch.setenv("PYTHONPATH", f"{fake.parent}:{ROOT}")
    shutil.copy(DATA / "beam_modes_m1.op2", tmp_path)
    status, _, err = _run(capsys, "modes", "--case", _case(tmp_path, NASTRAN))
    lines = err.strip().splitlines()
    assert status == 2 and len(lines) == 1, err
    assert 'pip install --no-deps "pyNastran==1.4.1" cpylog docopt-ng' in lines[0], lines
    monkeypatch.setitem(sys.modules, "ansys.mapdl.reader", None)
    table = ('[structure]\nkind = "ansys"\nfile = "beam_modes_m1.op2"\nunits = "SI"\n'
             'normalisation = "mass"\n[structure.locations]\nH1 = [1, "Z"]\nH2 = [2, "Z"]\n'
             'P1 = [3, "Z"]\nP2 = [4, "Z"]\n')
    status, _, err = _run(capsys, "modes", "--case", _case(tmp_path, table))
    lines = err.strip().splitlines()
    assert status == 2 and len(lines) == 1 and 'pip install -e ".[ansys]"' in lines[0], err
