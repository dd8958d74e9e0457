"""A damper measured on a shaker (damper-model.md section 12): ``python -m
damper_fmu measured`` turns dwells into the table that ``dem`` writes.

- the fundamental's least-squares fit against a closed form (a sine with an
  offset and a third harmonic);
- a synthetic shaker test made by the project's bouncing bed (tests/shaker.py),
  independent of the reduction: c within 3 % of the energy the model dissipates
  per cycle, c and m_eff within the noise's own bound of the model's describing
  function, the bed at rest dissipating nothing within that bound;
- the FMU built from the measured table equals the table at its points;
- the same dwells as effective masses (CSV, UFF 58 binary) give the same table
  to 1e-9, and a dwell's time histories as UFF 58 the same dwell as its CSV;
- every bad measurement: status 2, one line, nothing written;
- a measured table's verdict is "measured".
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

import damper_fmu.__main__ as cli
from damper_fmu.component.bed import describing_function
from damper_fmu.component.model import DamperParameters, particle_mass
from damper_fmu.component.table import read_table
from damper_fmu.shaker.measured import fundamental, read_dwell
import shaker

P = DamperParameters(bed_model=1)
#: The grid: two of the rig's mode frequencies [Hz] × Γ (0.8: the bed rests).
FREQS, GAMMAS = (75.0, 210.0), (0.8, 1.5, 3.0, 6.0)
CONTAINER = 0.05          # kg: the empty container with the impedance head's seismic mass
REPEATS = 2               # dwells per point (two noise seeds): std_error
EPS = np.finfo(float).eps


def _v(f: float, gamma: float) -> float:
    return gamma * P.gravity / (2 * math.pi * f)


def test_the_fundamental_fit_is_the_first_fourier_coefficient():
    """x = 2 + 3 cos(ωt + 0.4) + 0.5 cos(3ωt) over 5 whole cycles: X = 3 e^{0.4i},
    the residual's RMS 0.5/√2 (the third harmonic), to round-off."""
    f = 37.0
    t = np.arange(5 * 200) / (200 * f)
    w = 2 * math.pi * f
    x = 2 + 3 * np.cos(w * t + 0.4) + 0.5 * np.cos(3 * w * t)
    X, rms = fundamental(t, x, f)
    np.testing.assert_allclose(X, 3 * np.exp(0.4j), rtol=0, atol=1e3 * EPS * 3,
                               err_msg="the fundamental")
    np.testing.assert_allclose(rms, 0.5 / math.sqrt(2), rtol=1e3 * EPS,
                               err_msg="the harmonic's RMS")


@pytest.fixture(scope="module")
def shaker_test(tmp_path_factory):
    """The grid's dwells as time-history CSVs (REPEATS each) and the empty
    container's (two a frequency), reduced by the command; (folder, truth)."""
    root = tmp_path_factory.mktemp("shaker")
    (root / "dwells").mkdir()
    (root / "empty").mkdir()
    truth = {}
    seed = 0
    for f in FREQS:
        for gamma in GAMMAS:
            energies = []
            for r in range(REPEATS):
                seed += 1
                t, force, a, c = shaker.dwell(P, f, _v(f, gamma), CONTAINER, seed=seed)
                shaker.write_csv(root / "dwells" / f"f{f:g}_g{gamma:g}_{r}.csv", t, force, a)
                energies.append(c)
            D = describing_function(P, _v(f, gamma), f)
            truth[(f, gamma)] = dict(c_energy=float(np.mean(energies)), c=-D.real,
                                     m=-D.imag / (2 * math.pi * f), force=np.sqrt(np.mean(
                                         force ** 2)), samples=len(t))
        for r in range(2):
            seed += 1
            t, force, a, _ = shaker.dwell(P, f, _v(f, 3.0), CONTAINER, seed=seed, powder=False)
            shaker.write_csv(root / "empty" / f"f{f:g}_{r}.csv", t, force, a)
    out = root / "table"
    # the default settling time, a quarter of each record (7.5 of its 30 periods),
    # skips the SETTLE periods from rest
    status = cli.main(["measured", "--out", str(out), "--dwells", str(root / "dwells"),
                       "--empty", str(root / "empty"), "--set", "bed_model=1"])
    assert status == 0, status
    return root, truth


def _rows(path: Path) -> list:
    with open(path) as fh:
        return list(csv.DictReader(line for line in fh if not line.startswith("#")))


def test_a_shaker_test_of_the_bouncing_bed_recovers_its_c_and_added_mass(shaker_test):
    """Per point: c within 3 % of the energy dissipated per cycle (the stepping's
    own, which differs from the continuous describing function by the step's
    placement, up to 1.6 % here); c and m_eff within five times the noise's
    standard error of the describing function. The noise, 60 dB below the force's
    RMS σ = 1e-3 F_rms, moves a fundamental by σ √(2/N) (N samples): c by that over
    V, and through the acceleration's noise M by |M| 1e-3 √(2/N), for the dwells'
    mean and the empty container's (both subtracted): the bound below."""
    root, truth = shaker_test
    rows = {(float(r["frequency"]), float(r["velocity_amplitude"])): r
            for r in _rows(root / "table" / "table.csv")}
    assert len(rows) == len(FREQS) * len(GAMMAS), sorted(rows)
    report = []
    for (f, gamma), want in sorted(truth.items()):
        w = 2 * math.pi * f
        v = _v(f, gamma)
        key = min(rows, key=lambda k: abs(k[0] - f) + abs(k[1] - v) / v)
        row = rows[key]
        c, m = float(row["damping"]), float(row["added_mass"])
        assert row["dwells"] == str(REPEATS) and row["std_error"] != "", row
        assert abs(key[0] - f) < 1e-5 * f and abs(key[1] - v) < 1e-2 * v, (key, f, v)
        sigma = 1e-3 * want["force"] * math.sqrt(2.0 / want["samples"])     # N, a fit
        total_mass = CONTAINER + abs(want["m"]) + want["c"] / w
        bound_c = 5 * math.sqrt(1.5) * (sigma / v + total_mass * w * 1e-3
                                        * math.sqrt(2.0 / want["samples"])) / math.sqrt(REPEATS)
        bound_m = bound_c / w
        assert abs(c - want["c"]) <= bound_c, \
            f"{f} Hz, Γ {gamma}: c {c} against the describing function's {want['c']} " \
            f"(bound {bound_c:.3g})"
        assert abs(m - want["m"]) <= bound_m, \
            f"{f} Hz, Γ {gamma}: m_eff {m} against {want['m']} (bound {bound_m:.3g})"
        if gamma > 1:
            assert abs(c - want["c_energy"]) <= 0.03 * want["c_energy"], \
                f"{f} Hz, Γ {gamma}: c {c} against the energy's {want['c_energy']}"
            assert abs(m - want["m"]) <= 0.03 * abs(want["m"]) + bound_m, (f, gamma, m)
        share = want["c"] * v / want["force"] * math.sqrt(2)
        report.append((f, gamma, round(float(share), 4),
                       float(f"{abs(c - want['c']) / max(want['c'], 1e-12):.2g}"),
                       float(f"{abs(m - want['m']) / abs(want['m']):.2g}"),
                       float(f"{abs(c - want['c_energy']) / max(want['c_energy'], 1e-12):.2g}")))
    print("f, Γ, damping's share of |F|, relative error of c, of m_eff, c against the "
          "energy:", report)


def test_the_fmu_built_from_the_measured_table_equals_it_at_its_points(shaker_test,
                                                                       tmp_path):
    """The damping output at each row's (f, V) is the row's c to 1e-12: the table
    reads a row at V f / f_row, which round-off may move by an ulp off the row's
    V (the measured f and V are not round numbers)."""
    from damper_fmu.packaging.build import build
    from damper_fmu.importer.fmi import ExtractedFmu, FmuInstance

    root, _ = shaker_test
    table = root / "table" / "table.csv"
    rows = _rows(table)
    fmu = build(tmp_path, table=table)
    with ExtractedFmu(fmu) as x:
        for row in rows:
            f, v, c = (float(row[k]) for k in ("frequency", "velocity_amplitude", "damping"))
            with FmuInstance(x, "p") as inst:
                inst.initialize(frequency=f, bed_model=2, amplitude_mode=1)
                inst.set(velocity=v, frequency=f)
                inst.step(0.0, 1e-4)
                damping, = inst.get("damping")
            np.testing.assert_allclose(damping, c, rtol=1e-12, err_msg=f"{f} Hz, {v} m/s")


def _mass_rows(info: dict, empty: bool) -> list:
    return [d for d in info["dwells"] if d["empty"] is empty]


def _write_masses_csv(path: Path, dwells: list) -> None:
    lines = ["frequency,velocity_amplitude,mass_real,mass_imag"]
    lines += [f"{d['frequency']!r},{d['velocity_amplitude']!r},{d['mass_real']!r},"
              f"{d['mass_imag']!r}" for d in dwells]
    path.write_text("\n".join(lines) + "\n")


def _write_uff(path: Path, records: list) -> None:
    """pyuff 2.5 writes a list given with mode "overwrite" set by set over itself:
    one set at a time, added."""
    import pyuff

    path.unlink(missing_ok=True)
    uff = pyuff.UFF(str(path))
    for record in records:
        uff.write_sets(record, mode="add")


def _write_masses_uff(path: Path, dwells: list, binary: int) -> None:
    """One record of M over every dwell's frequency (uneven abscissa, ascending),
    then one of the velocity amplitudes over the same frequencies."""
    import pyuff

    dwells = sorted(dwells, key=lambda d: d["frequency"])
    f = np.array([d["frequency"] for d in dwells])
    common = dict(binary=binary, rsp_node=1, rsp_dir=3, ref_node=1, ref_dir=3,
                  abscissa_spec_data_type=18, abscissa_spacing=0, x=f)
    mass = pyuff.prepare_58(func_type=4, id1="effective mass", ord_data_type=6,
                            ordinate_spec_data_type=13, orddenom_spec_data_type=12,
                            data=np.array([complex(d["mass_real"], d["mass_imag"])
                                           for d in dwells]), **common)
    amplitude = pyuff.prepare_58(func_type=0, id1="velocity amplitude", ord_data_type=4,
                                 ordinate_spec_data_type=11, orddenom_spec_data_type=0,
                                 data=np.array([d["velocity_amplitude"] for d in dwells]),
                                 **common)
    _write_uff(path, [mass, amplitude])


def _table_numbers(path: Path) -> np.ndarray:
    keys = ("frequency", "velocity_amplitude", "damping", "added_mass", "std_error")
    return np.array([[float(r[k]) for k in keys] for r in _rows(path)])


@pytest.mark.parametrize("form", ["csv", "uff58b"])
def test_the_same_dwells_as_effective_masses_give_the_same_table(shaker_test, tmp_path,
                                                                 form):
    root, _ = shaker_test
    info = json.loads((root / "table" / "measured.json").read_text())
    files = {}
    for name, empty in (("dwells", False), ("empty", True)):
        path = tmp_path / (f"{name}.csv" if form == "csv" else f"{name}.uff")
        if form == "csv":
            _write_masses_csv(path, _mass_rows(info, empty))
        else:
            _write_masses_uff(path, _mass_rows(info, empty), binary=1)
        files[name] = path
    assert cli.main(["measured", "--out", str(tmp_path / "t"), "--dwells",
                     str(files["dwells"]), "--empty", str(files["empty"]),
                     "--set", "bed_model=1"]) == 0
    got, want = _table_numbers(tmp_path / "t" / "table.csv"), \
        _table_numbers(root / "table" / "table.csv")
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=0,
                               err_msg=f"the table from {form} effective masses")


def test_a_dwell_as_uff58_time_records_is_the_dwell_of_its_csv(tmp_path):
    import pyuff

    f, v = 75.0, _v(75.0, 3.0)
    t, force, a, _ = shaker.dwell(P, f, v, CONTAINER, seed=5)
    shaker.write_csv(tmp_path / "d.csv", t, force, a)
    for binary in (0, 1):
        # ASCII with an even abscissa (its start and increment in the header);
        # binary with the times as data (an uneven abscissa: every double kept)
        records = [pyuff.prepare_58(binary=binary, func_type=1, rsp_node=1, rsp_dir=3,
                                    ref_node=1, ref_dir=3, id1=name, ord_data_type=4,
                                    abscissa_spec_data_type=17, ordinate_spec_data_type=kind,
                                    orddenom_spec_data_type=0, abscissa_spacing=1 - binary,
                                    abscissa_min=float(t[0]),
                                    abscissa_inc=float(t[1] - t[0]), data=x, x=t)
                   for name, kind, x in (("force", 13, force), ("acceleration", 12, a))]
        path = tmp_path / f"d{binary}.uff"
        _write_uff(path, records)
        csv_dwell, uff_dwell = read_dwell(tmp_path / "d.csv"), read_dwell(path)
        # binary, uneven: the same doubles; ASCII, even: the time increment in the
        # header's E13.5 (6 digits), which moves f by up to 5e-6 relative, M with it
        tol = 1e-12 if binary else 1e-5
        for name in ("frequency", "velocity_amplitude"):
            np.testing.assert_allclose(getattr(uff_dwell, name), getattr(csv_dwell, name),
                                       rtol=tol, err_msg=f"{name}, binary={binary}")
        np.testing.assert_allclose(uff_dwell.mass, csv_dwell.mass, rtol=tol,
                                   err_msg=f"M, binary={binary}")


def _bad(tmp_path, name: str, make) -> tuple:
    folder = tmp_path / name
    folder.mkdir()
    argv = make(folder)
    before = set(folder.rglob("*"))
    return argv, before, folder


def _short(folder):
    t = np.arange(100) / 1000.0             # 0.1 s of 15 Hz: 1.5 cycles
    (folder / "d").mkdir()
    shaker.write_csv(folder / "d" / "x.csv", t, np.sin(2 * math.pi * 15 * t),
                     np.cos(2 * math.pi * 15 * t), frequency=15.0)
    return ["--dwells", str(folder / "d"), "--settle", "0.001"]


def _uneven(folder):
    t = np.arange(400) / 1000.0
    t[200:] += 3e-4
    (folder / "d").mkdir()
    shaker.write_csv(folder / "d" / "x.csv", t, np.sin(2 * math.pi * 50 * t),
                     np.cos(2 * math.pi * 50 * t))
    return ["--dwells", str(folder / "d")]


def _no_acceleration(folder):
    (folder / "d").mkdir()
    (folder / "d" / "x.csv").write_text("time,force\n0,1\n0.001,2\n0.002,3\n")
    return ["--dwells", str(folder / "d")]


def _empty_elsewhere(folder):
    (folder / "m.csv").write_text("frequency,velocity_amplitude,mass_real,mass_imag\n"
                                  "75,0.01,0.06,-0.002\n")
    (folder / "e.csv").write_text("frequency,velocity_amplitude,mass_real,mass_imag\n"
                                  "80,0.01,0.05,0\n")
    return ["--dwells", str(folder / "m.csv"), "--empty", str(folder / "e.csv")]


def _no_record(folder):
    import pyuff

    record = pyuff.prepare_58(binary=0, func_type=2, rsp_node=1, rsp_dir=3, ref_node=1,
                              ref_dir=3, ord_data_type=2, abscissa_spec_data_type=18,
                              ordinate_spec_data_type=12, orddenom_spec_data_type=12,
                              abscissa_spacing=1,
                              abscissa_min=1.0, abscissa_inc=1.0, data=np.ones(4),
                              x=np.arange(1.0, 5.0))
    _write_uff(folder / "psd.uff", [record])
    return ["--dwells", str(folder / "psd.uff")]


@pytest.mark.parametrize("name,make,needle", [
    ("short", _short, "1 whole cycle(s) of 15 Hz"),
    ("uneven", _uneven, "the time base is not uniform"),
    ("no-acceleration", _no_acceleration, "a force without an acceleration"),
    ("empty-elsewhere", _empty_elsewhere, "not measured at 75 Hz"),
    ("no-record", _no_record, "no usable record"),
])
def test_a_bad_measurement_is_one_line_status_2_and_nothing_written(tmp_path, capsys, name,
                                                                    make, needle):
    argv, before, folder = _bad(tmp_path, name, make)
    status = cli.main(["measured", "--out", str(folder / "out"), *argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2, (status, err)
    assert len(err) == 1 and needle in err[0], err
    assert set(folder.rglob("*")) == before, "something was written"


def test_a_measured_table_is_bound_to_its_hole_and_its_verdict_says_measured(shaker_test):
    from beam_host.experiments.reading import dem_verdict
    from damper_fmu.component.table import setup_mismatch

    root, _ = shaker_test
    table = read_table(root / "table" / "table.csv")
    assert table.setup["source"] == "measured", table.setup
    assert setup_mismatch(table, P) is None
    assert setup_mismatch(table, DamperParameters(hole_diameter=0.008))[0] == "hole_diameter"
    assert dem_verdict(table, 3.0, 75.0) == "measured"
    assert dem_verdict(table, 3.0, 20.0) == "extrapolated"
    assert abs(particle_mass(P) - table.setup["powder_mass"]) == 0.0


def test_a_shaker_test_of_one_dem_point_recovers_the_dems_c_and_added_mass(tmp_path):
    """One DEM point (27 grains of 3 mm, 75 Hz, Γ 3, no gas: seconds), its every
    measured step's total force on the grains Σf kept. The walls' force on the
    grains is Σf + M (g + a_w) (the drive is in the wall's frame), so the shaker's
    force on a container of 50 g is F = m_c a + Σf + M (g + a) (Newton, the
    grains' force on the wall the opposite): with noise 60 dB below each signal,
    reduced by the command's fit, c and m_eff are the DEM's own (its per-cycle
    Fourier sums, averaged over the cycles its statistics keep) within 3 %."""
    dem = pytest.importorskip("damper_fmu.dem")
    try:
        dem.check_engine()
    except dem.DemError as err:          # pragma: no cover - depends on the machine
        pytest.skip(f"no usable LAMMPS: {err}")
    from damper_fmu.shaker.measured import reduce_dwell

    p = DamperParameters(packing_ratio=0.4)
    f = 75.0
    v = 3.0 * p.gravity / (2 * math.pi * f)
    s = dem.DemSettings(grain_diameter=3e-3, warmup=4, gas=0, cycles=12, max_cycles=12)
    bed = dem.pour(p, s)
    point = dem.measure_point(p, bed, f, v, s, keep=tmp_path, history=True)
    rows = np.vstack([np.loadtxt(path, comments="#", ndmin=2)
                      for path in sorted(tmp_path.glob("history_*.txt"))])
    t = rows[:, 0] * point.time_step
    w = 2 * math.pi * f
    a = v * w * np.cos(w * t)
    mass = point.grains * point.grain_mass
    force = CONTAINER * a + point.mass_scale * (rows[:, 1] + mass * (p.gravity + a))
    rng = np.random.default_rng(3)
    force = force + rng.normal(0, 1e-3 * np.sqrt(np.mean(force ** 2)), t.size)
    noisy = a + rng.normal(0, 1e-3 * np.sqrt(np.mean(a ** 2)), t.size)
    d = reduce_dwell(t, force, noisy, "DEM point", frequency=f, settle=0.0)
    empty = CONTAINER + 0j
    c, m = -w * (d.mass - empty).imag, (d.mass - empty).real
    assert abs(c - point.damping) <= 0.03 * point.damping, (c, point.damping)
    assert abs(m - point.added_mass) <= 0.03 * abs(point.added_mass), (m, point.added_mass)
