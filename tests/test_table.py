"""The tabulated damper (bed_model = 2): the table's reading and interpolation, the
FMU with an embedded or a named table (equal to the table at its points, bit for
bit equal to the in-process core, clean failures), and the host's harmonic balance
against its stepped sine."""

from __future__ import annotations

import csv
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from damper_fmu.dynamics import make_core
from damper_fmu.model import DamperParameters
from damper_fmu.table import TableError, parse_table, read_table

HEADER = ["frequency", "velocity_amplitude", "gamma", "damping", "added_mass",
          "energy_per_cycle", "std_error", "bed_rests"]
FREQS = (10.0, 14.0, 70.0, 80.0)
AMPS = (0.01, 0.03, 0.1, 0.3, 1.0)


def c_of(f, v):
    return 0.2 + 0.5 * math.log10(v / 0.01) + f / 400.0


def m_of(f, v):
    return 0.0064 / (1.0 + 3.0 * v) + f * 1e-6


def write_table(path: Path, blank=True) -> Path:
    """A measured-style table (gamma, energy, error, rests blank) on FREQS x AMPS."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(HEADER)
        for f in FREQS:
            for v in AMPS:
                w.writerow([f, v, "", repr(c_of(f, v)), repr(m_of(f, v)), "", "", ""])
    return path


@pytest.fixture(scope="module")
def table_csv(tmp_path_factory) -> Path:
    return write_table(tmp_path_factory.mktemp("table") / "table.csv")


@pytest.fixture(scope="module")
def table_fmu(tmp_path_factory, table_csv) -> Path:
    from damper_fmu.build import build

    return build(tmp_path_factory.mktemp("table_fmu"), table=table_csv)


def test_the_table_is_exact_at_its_points_and_bilinear_in_log_v_and_f(table_csv):
    t = read_table(table_csv)
    for f in FREQS:
        for v in AMPS:
            c, m, clamped = t.lookup(v, f)
            assert (c, m, clamped) == (c_of(f, v), m_of(f, v), False), (f, v, c, m)
    # halfway in log V and in f: the mean of the four corners
    v, f = math.sqrt(0.03 * 0.1), 0.5 * (70.0 + 80.0)
    corners = [(ff, vv) for ff in (70.0, 80.0) for vv in (0.03, 0.1)]
    c, m, clamped = t.lookup(v, f)
    want_c = sum(c_of(*k) for k in corners) / 4
    want_m = sum(m_of(*k) for k in corners) / 4
    assert not clamped
    np.testing.assert_allclose([c, m], [want_c, want_m], rtol=4e-16 * 8,
                               err_msg="bilinear in (log V, f): the corners' mean")
    # outside: the edge's values, flagged
    assert t.lookup(5.0, 200.0) == (c_of(80.0, 1.0), m_of(80.0, 1.0), True)
    assert t.lookup(1e-5, 1.0) == (c_of(10.0, 0.01), m_of(10.0, 0.01), True)


@pytest.mark.parametrize("text,needle", [
    ("frequency,velocity_amplitude,damping\n10,0.1,1\n", "row 1: no column 'added_mass'"),
    ("frequency,velocity_amplitude,damping,added_mass\n10,0.1,x,1\n",
     "row 2, column 'damping': 'x' is not a number"),
    ("frequency,velocity_amplitude,damping,added_mass\n10,-0.1,1,1\n",
     "row 2, column 'velocity_amplitude': '-0.1' must be > 0"),
    ("frequency,velocity_amplitude,damping,added_mass\n10,0.1,1,1\n10,1,1,1\n20,0.1,1,1\n",
     "no row for f = 20.0 Hz, V = 1.0 m/s"),
    ("frequency,velocity_amplitude,damping,added_mass\n10,0.1,1,1\n10,0.1,2,1\n",
     "row 3: the point f = 10.0 Hz, V = 0.1 m/s again (first in row 2)"),
    ("frequency,velocity_amplitude,damping,added_mass\n10,0.1,1\n", "row 2: 3 fields"),
    ("frequency,velocity_amplitude,damping,added_mass\n", "no data rows"),
])
def test_a_malformed_table_names_its_row_and_column(text, needle):
    with pytest.raises(TableError) as err:
        parse_table(text, "t.csv")
    assert needle in str(err.value), str(err.value)


def _run_both(fmu_path, fmu_params: dict, core_params: dict, n=300, h=1e-3):
    """The FMU through fmpy and the in-process core, stepped alike."""
    from damper_fmu.fmi import ExtractedFmu, FmuInstance

    core = make_core(DamperParameters(**core_params), 12.0)
    out_fmu, out_core = [], []
    with ExtractedFmu(fmu_path) as x, FmuInstance(x, "t") as inst:
        inst.initialize(frequency=12.0, **fmu_params)
        rigid = inst.get("rigid_mass")[0]
        for k in range(n):
            v = 0.25 * math.sin(2 * math.pi * 12.0 * k * h) + 0.05 * math.sin(0.3 * k)
            inst.set(velocity=v, frequency=12.0)
            inst.step(k * h, h)
            out_fmu.append(inst.get("force", "damping", "damping_bottom", "power", "energy",
                                    "eta_bed", "in_validity"))
            o = core.step(k * h, h, v, 12.0)
            out_core.append([o.force, o.damping, o.damping_bottom, o.power, o.energy,
                             o.eta_bed, o.in_validity])
    return out_fmu, out_core, rigid


@pytest.mark.parametrize("embedded", [True, False])
def test_the_fmu_with_a_table_equals_the_in_process_core_bit_for_bit(table_fmu, table_csv,
                                                                     embedded):
    # the FMU reads the embedded table (table_file empty) or the file; the
    # in-process core always names the file
    params = dict(bed_model=2, table_file="" if embedded else str(table_csv),
                  damping_scale=1.3)
    out_fmu, out_core, rigid = _run_both(table_fmu, params,
                                         dict(params, table_file=str(table_csv)))
    assert out_fmu == out_core, "the FMU's outputs differ from the in-process core's"
    assert rigid == 0.0, f"rigid_mass {rigid}: the table's inertia is in its force"
    forces = [row[0] for row in out_fmu]
    assert max(abs(x) for x in forces) > 0.01, "the table's force never acted"


def test_the_fmu_equals_the_table_at_its_points(table_fmu):
    """Instantaneous amplitude (amplitude_mode 1), the frequency input: at each of
    the table's points the damping output is kappa c and the force is -kappa c v
    (the first step, whose wall acceleration is 0), to the last digit."""
    from damper_fmu.fmi import ExtractedFmu, FmuInstance

    kappa = 0.7
    with ExtractedFmu(table_fmu) as x:
        for f in FREQS:
            for v in AMPS:
                with FmuInstance(x, "p") as inst:
                    inst.initialize(frequency=f, bed_model=2, amplitude_mode=1,
                                    damping_scale=kappa)
                    inst.set(velocity=v, frequency=f)
                    inst.step(0.0, 1e-4)
                    damping, force = inst.get("damping", "force")
                assert damping == kappa * c_of(f, v), (f, v, damping, kappa * c_of(f, v))
                assert force == -kappa * c_of(f, v) * v, (f, v, force)


def test_a_bad_table_fails_initialisation_with_its_row_and_column(table_fmu, tmp_path):
    from damper_fmu.fmi import ExtractedFmu, FmuError, FmuInstance

    bad = tmp_path / "bad.csv"
    bad.write_text("frequency,velocity_amplitude,damping,added_mass\n10,0.1,1,1\n10,1,oops,1\n")
    with ExtractedFmu(table_fmu) as x:
        with FmuInstance(x, "bad") as inst:
            with pytest.raises(FmuError) as err:
                inst.initialize(bed_model=2, table_file=str(bad))
        assert "row 3, column 'damping': 'oops' is not a number" in str(err.value), err.value
        # and the FMU without a table says what to do
    from damper_fmu.fmu_file import ensure_fmu

    with ExtractedFmu(ensure_fmu(None)) as x, FmuInstance(x, "none") as inst:
        with pytest.raises(FmuError) as err:
            inst.initialize(bed_model=2)
        assert "build --table" in str(err.value), err.value


def test_the_table_fmu_validates_and_passes_the_manipulation_toolbox_check(table_fmu):
    import zipfile

    from fmpy.validation import validate_fmu

    assert validate_fmu(str(table_fmu)) == [], validate_fmu(str(table_fmu))
    with zipfile.ZipFile(table_fmu) as zf:
        assert "resources/table.csv" in zf.namelist(), zf.namelist()
    exe = shutil.which("fmutool") or str(Path(sys.executable).parent / "fmutool")
    done = subprocess.run([exe, "-input", str(table_fmu), "-check"], capture_output=True,
                          text=True, timeout=300)
    text = done.stdout + done.stderr
    assert done.returncode == 0 and "No semantic error" in text, text


def test_a_malformed_table_is_refused_by_build_and_by_the_host(tmp_path, capsys):
    import damper_fmu.__main__ as damper_cli
    from beam_host import cli

    bad = tmp_path / "bad.csv"
    bad.write_text("frequency,velocity_amplitude,damping\n10,0.1,1\n")
    assert damper_cli.main(["build", "--out", str(tmp_path / "o"), "--table", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no column 'added_mass'" in err[0], err
    assert cli.main(["frf", "--method", "hb", "--bed-model", "2", "--table", str(bad),
                     "--backend", "inprocess", "--out", str(tmp_path / "f")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "damper.table" in err[0] and "added_mass" in err[0], err
    assert not (tmp_path / "o").exists() and not (tmp_path / "f").exists()


def test_harmonic_balance_with_a_table_matches_its_stepped_sine_near_mode_1(table_csv):
    """The table's describing function in harmonic balance against the time-domain
    co-simulation (the FMU's force with its backward-difference wall acceleration),
    within 5 % at three frequencies around mode 1."""
    from beam_host.case import default_case
    from beam_host.experiments.frf import compute_frf

    case = default_case().with_options(backend="inprocess").with_options(
        bed_model=2, table=str(table_csv))
    freqs = np.array([11.0, 12.0, 13.0])
    hb = compute_frf(case, freqs, "hb")
    td = compute_frf(case, freqs, "cosim")
    a, b = np.abs(td.H_loaded[:, 5]), np.abs(hb.H_loaded[:, 5])
    np.testing.assert_allclose(a, b, rtol=0.05, err_msg="stepped sine vs harmonic balance")


def test_calibrate_fits_kappa_on_the_table(table_csv, tmp_path):
    """The knob of a table is kappa: a synthetic measurement made with kappa = 0.6
    is fitted back (the default knobs with bed_model 2), and I_2D is refused."""
    from beam_host.experiments.calibration import calibrate, check_calibration, read_measurement
    from beam_host.case import POINT_NAMES, default_case
    from beam_host.errors import InputError
    from beam_host.experiments.frf import compute_frf

    case = default_case().with_options(backend="inprocess").with_options(
        bed_model=2, table=str(table_csv))
    freqs = np.linspace(11.0, 13.5, 11)
    truth = compute_frf(case.with_options(damping_scale=0.6), freqs, "hb")
    path = tmp_path / "measured.csv"
    path.write_text("force,frequency,P6\n" + "".join(
        f"1.0,{float(f)!r},{float(abs(h))!r}\n" for f, h in zip(freqs, truth.H_loaded[:, 5])))
    m = read_measurement(path, POINT_NAMES)
    cal = calibrate(case, m)
    assert list(cal.fitted) == ["damping_scale"], cal.fitted
    np.testing.assert_allclose(cal.fitted["damping_scale"][0], 0.6, rtol=1e-4,
                               err_msg="kappa fitted back from its own harmonic balance")
    with pytest.raises(InputError) as err:
        check_calibration(case, m, ("strain_rate_invariant", "damping_scale"))
    assert "bed_model = 2" in str(err.value), err.value
