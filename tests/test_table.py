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

from damper_fmu.component.dynamics import make_core
from damper_fmu.component.model import DamperParameters
from damper_fmu.component.table import TableError, parse_table, read_table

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
    from damper_fmu.packaging.build import build

    return build(tmp_path_factory.mktemp("table_fmu"), table=table_csv)


def test_the_table_is_exact_at_its_points_and_interpolates_eta_in_log_gamma_then_log_f(
        table_csv):
    """At its rows the table's own values; between them, at each of the two table
    frequencies around f, c/ω and m_eff interpolated linearly in log Γ among that
    frequency's rows (at one frequency log Γ = log V + const), then linearly in
    log f (damper-model.md section 10.1). The reference below is numpy's interp
    on the same rows: agreement to a few ulps of the values (rtol 1e-14)."""
    t = read_table(table_csv)
    for f in FREQS:
        for v in AMPS:
            c, m, outside = t.lookup(v, f)
            assert (c, m, outside) == (c_of(f, v), m_of(f, v), False), (f, v, c, m)

    def reference(v, f):
        lo, hi = max(x for x in FREQS if x <= f), min(x for x in FREQS if x >= f)
        s = math.log(f / lo) / math.log(hi / lo) if hi > lo else 0.0
        out = []
        for fi, weight in ((lo, 1 - s), (hi, s)):
            vi = v * f / fi                                    # the same Γ at fi
            logs = np.log(AMPS)
            c = np.interp(math.log(vi), logs, [c_of(fi, a) for a in AMPS])
            m = np.interp(math.log(vi), logs, [m_of(fi, a) for a in AMPS])
            out.append((weight, c / (2 * math.pi * fi), m))
        eta = sum(w * q for w, q, _ in out)
        return eta * 2 * math.pi * f, sum(w * m for w, _, m in out)

    for v, f in ((math.sqrt(0.03 * 0.1), 75.0), (0.05, 12.0), (0.2, 40.0)):
        c, m, outside = t.lookup(v, f)
        assert not outside, (v, f)
        np.testing.assert_allclose([c, m], reference(v, f), rtol=1e-14,
                                   err_msg=f"at V = {v}, f = {f}")
    # outside: at the edge frequency, at the query's own Γ (η and m_eff held), flagged
    c, m, outside = t.lookup(0.5, 160.0)
    assert outside and m == m_of(80.0, 1.0), (c, m, outside)
    np.testing.assert_allclose(c, c_of(80.0, 1.0) * 160.0 / 80.0, rtol=1e-15,
                               err_msg="η held beyond the top frequency at Γ's edge")
    assert t.lookup(1e-5, 10.0) == (c_of(10.0, 0.01), m_of(10.0, 0.01), True)


def hand_table(path: Path, rows, frequencies=(12.0, 75.0)) -> Path:
    """Rows (Γ, η, m_eff/m_p) at every frequency, each frequency its own amplitudes
    (V = Γ g / ω): a table that is not a grid in (f, V)."""
    from damper_fmu.component.model import particle_mass

    m = particle_mass(DamperParameters())
    lines = ["frequency,velocity_amplitude,damping,added_mass"]
    for f in frequencies:
        w = 2 * math.pi * f
        lines += [f"{f!r},{g * 9.81 / w!r},{eta * m * w!r},{mass * m!r}" for g, eta, mass in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


#: at rest below Γ = 1 (c = 0, m_eff = m_p), η = 0.3 from Γ = 1.2
LIFT_OFF = [(0.3, 0.0, 1.0), (0.6, 0.0, 1.0), (0.9, 0.0, 1.0), (1.2, 0.3, 0.6), (2.0, 0.3, 0.5),
            (5.0, 0.3, 0.4)]


def _driven(fmu_path, table: Path, f: float, gamma: float, steps_per_period=100, periods=12):
    """The FMU driven by v = V sin ωt at Γ: its last damping output, and the apparent
    damping of its force over the last four periods (the first Fourier coefficient
    of the force against the velocity's, each at its sample time), both over m_p ω."""
    import cmath

    from damper_fmu.importer.fmi import ExtractedFmu, FmuInstance

    w = 2 * math.pi * f
    V, h = gamma * 9.81 / w, 1.0 / (f * steps_per_period)
    total = 0j
    with ExtractedFmu(fmu_path) as x, FmuInstance(x, "hand") as inst:
        inst.initialize(frequency=f, bed_model=2, table_file=str(table))
        m = inst.get("particle_mass")[0]
        n = periods * steps_per_period
        for k in range(n):
            inst.set(velocity=V * math.sin(w * k * h), frequency=f)
            inst.step(k * h, h)
            if k >= n - 4 * steps_per_period:
                total += inst.get("force")[0] * cmath.exp(-1j * w * k * h)
        damping = inst.get("damping")[0]
    D = (2 / (4 * steps_per_period)) * total / (-1j * V)
    return damping / (m * w), -D.real / (m * w)


def test_the_fmu_rests_where_its_table_rests_and_lifts_where_it_lifts(tmp_path):
    """A hand-made table at 12 and 75 Hz: at 40 Hz, Γ 0.77 (at rest at both table
    frequencies) the FMU's damping is below 2 % of m_p ω (a table interpolated in
    (log V, f) gave η 0.26 there); at Γ 2, η 0.3 within 5 %: η, not c, is what
    interpolates across frequency. The envelope estimator's V of a sampled sine is
    within (π/100)² of V, which bounds the error at Γ 2 far inside 5 %."""
    from damper_fmu.packaging.fmu_file import ensure_fmu

    table = hand_table(tmp_path / "lift.csv", LIFT_OFF)
    fmu = ensure_fmu(None)
    eta, _ = _driven(fmu, table, 40.0, 0.77)
    assert 0.0 <= eta < 0.02, f"η {eta:.4g} at Γ 0.77, between two frequencies at rest"
    eta, apparent = _driven(fmu, table, 40.0, 2.0)
    assert abs(eta / 0.3 - 1) < 0.05, f"η {eta:.4g} at Γ 2, the table's 0.3"
    assert abs(apparent / 0.3 - 1) < 0.05, f"the force's η {apparent:.4g} at Γ 2"


def test_a_pure_added_mass_table_does_not_dissipate(tmp_path):
    """c = 0, m_eff = m_p everywhere, driven at 100 steps a period: the apparent
    damping of the force -m_eff a_w is below 1e-3 m_p ω. The wall's acceleration
    at t_n is the second-order backward difference of the last three inputs, whose
    phase error leaves (ωh)³/4 = 6.2e-5 at ωh = 2π/100; the first-order difference
    v_n - v_(n-1) left π/N = 0.031."""
    from damper_fmu.packaging.fmu_file import ensure_fmu

    table = hand_table(tmp_path / "mass.csv", [(0.1, 0.0, 1.0), (100.0, 0.0, 1.0)])
    eta, apparent = _driven(ensure_fmu(None), table, 40.0, 2.0)
    assert eta == 0.0, eta
    assert abs(apparent) < 1e-3, f"apparent damping {apparent:.3g} m_p ω of a pure mass"
    np.testing.assert_allclose(apparent, (2 * math.pi / 100) ** 3 / 4, rtol=0.05,
                               err_msg="the second-order difference's phase error")


def test_each_excursion_outside_the_table_is_warned(tmp_path):
    """The query leaves the table twice (two bursts above its Γ range): two warnings,
    not one per instance spent at t = 0."""
    table = read_table(hand_table(tmp_path / "lift.csv", LIFT_OFF))
    core = make_core(DamperParameters(bed_model=2, amplitude_mode=1), 12.0, table)
    core.pop_warnings()
    f, h = 12.0, 1e-3
    warned = []
    for k, v in enumerate([0.13] * 5 + [5.0] * 5 + [0.13] * 5 + [5.0] * 5):   # Γ 1, 38
        core.step(k * h, h, v, f)
        warned += core.pop_warnings()
    assert len(warned) == 2 and all("outside the table" in w for w in warned), warned


@pytest.mark.parametrize("text,needle", [
    ("frequency,velocity_amplitude,damping\n10,0.1,1\n", "row 1: no column 'added_mass'"),
    ("frequency,velocity_amplitude,damping,added_mass\n10,0.1,x,1\n",
     "row 2, column 'damping': 'x' is not a number"),
    ("frequency,velocity_amplitude,damping,added_mass\n10,-0.1,1,1\n",
     "row 2, column 'velocity_amplitude': '-0.1' must be > 0"),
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
    from damper_fmu.importer.fmi import ExtractedFmu, FmuInstance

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
    from damper_fmu.importer.fmi import ExtractedFmu, FmuInstance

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
    from damper_fmu.importer.fmi import ExtractedFmu, FmuError, FmuInstance

    bad = tmp_path / "bad.csv"
    bad.write_text("frequency,velocity_amplitude,damping,added_mass\n10,0.1,1,1\n10,1,oops,1\n")
    with ExtractedFmu(table_fmu) as x:
        with FmuInstance(x, "bad") as inst:
            with pytest.raises(FmuError) as err:
                inst.initialize(bed_model=2, table_file=str(bad))
        assert "row 3, column 'damping': 'oops' is not a number" in str(err.value), err.value
        # and the FMU without a table says what to do
    from damper_fmu.packaging.fmu_file import ensure_fmu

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


@pytest.mark.slow
def test_harmonic_balance_with_a_table_matches_its_stepped_sine_near_mode_1(table_csv):
    """The table's describing function in harmonic balance against the time-domain
    co-simulation (the FMU's force with its second-order backward-difference wall
    acceleration), within 5 % at three frequencies around mode 1."""
    from beam_host.case import default_case
    from beam_host.experiments.frf import compute_frf

    case = default_case().with_options(backend="inprocess").with_options(
        bed_model=2, table=str(table_csv))
    freqs = np.array([11.0, 12.0, 13.0])
    # the three frequencies themselves (no peak refinement: the grid values compare)
    hb = compute_frf(case, freqs, "hb", refine=False)
    td = compute_frf(case, freqs, "cosim", refine=False)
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
