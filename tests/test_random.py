"""Random vibration (host-and-cosim.md section 10): the RMS response to a PSD.

- a one-mode modal structure under a flat band: the empty RMS is the closed
  form √∫|H|²S df (scipy's adaptive quadrature, independent of the method's
  grid): to the grid's accuracy by statistical linearisation, to the time
  stepping's by the multisine realisations (one whole period: no statistical
  error for a linear structure);
- the bouncing bed in its hole: the two methods' loaded RMS in the band agree
  within 25 % (a bed's impacts add harmonics above the band, reported apart);
- the files: % and dB follow from the RMS values, the seeds' spread reported,
  a parallel run equal to the serial one digit for digit; bad inputs exit 2
  with one line.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
import scipy.integrate

import beam_host as bh
from beam_host.random_vibration.psd import Psd
from beam_host.random_vibration.response import compute_random, linear_response, multisine

F_N, ZETA, SHAPE_H = 30.0, 0.01, 3.0
BAND, LEVEL = (10.0, 100.0), 0.02          # Γ_rms of the hole about 1.3
EPS = np.finfo(float).eps


def _case_file(tmp_path, bed_model: int = 1, zeta: float = ZETA):
    """One mode (F_N, ``zeta``), shape 1/√kg at the tip T and SHAPE_H at the hole H
    (the hole's effective mass 1/9 kg, the powder's about 1 g per cm of depth)."""
    (tmp_path / "shapes.csv").write_text(f"location,mode_1\nH,{SHAPE_H}\nT,1.0\n")
    path = tmp_path / "case.toml"
    path.write_text(
        f'[structure]\nkind = "modal"\nfrequencies = [{F_N}]\ndamping_ratios = [{zeta}]\n'
        'shapes = "shapes.csv"\n[measurement]\npoints = ["T"]\n[excitation]\npoint = "T"\n'
        '[[holes]]\nlocation = "H"\ndiameter = 0.01\ndepth = 0.012\n'
        f'[damper]\nbed_model = {bed_model}\n[simulation]\nbackend = "inprocess"\n'
        'step = 2e-4\n')                   # 50 steps a period at the band's top
    return path


@pytest.fixture(scope="module")
def one_mode(tmp_path_factory):
    return bh.load_case(_case_file(tmp_path_factory.mktemp("one_mode")))


def _closed_form(level: float) -> float:
    """√∫ |ω²/(ω_n² − ω² + 2iζω_nω)|² S df over the band (unit modal mass, T excited
    and measured)."""
    wn = 2 * math.pi * F_N

    def integrand(f):
        w = 2 * math.pi * f
        return w ** 4 / abs(wn * wn - w * w + 2j * ZETA * wn * w) ** 2 * level

    value, error = scipy.integrate.quad(integrand, *BAND, points=[F_N], limit=500,
                                        epsabs=0.0, epsrel=1e-12)
    return math.sqrt(value)


@pytest.fixture(scope="module")
def linearized(one_mode):
    return compute_random(one_mode, Psd.flat(*BAND, LEVEL), "linearized")


@pytest.fixture(scope="module")
def time_domain(one_mode):
    return compute_random(one_mode, Psd.flat(*BAND, LEVEL), "time", seeds=2, duration=3.4)


def test_a_multisine_has_the_psds_mean_square():
    psd = Psd.flat(5.0, 50.0, 0.3)
    x = multisine(psd, 20000, 1e-3, 7)               # Δf = 0.05 Hz: 901 lines in the band
    df = 0.05
    lines = np.arange(100, 1001) * df
    want = float(np.sum(psd(lines)) * df)
    # the mean square of the inverse FFT: round-off ~ ε √N per sample
    assert np.mean(x * x) == pytest.approx(want, rel=1e3 * EPS), "the multisine's mean square"


def test_linearized_empty_rms_is_the_closed_form(linearized):
    want = _closed_form(LEVEL)
    # the trapezoidal rule at half the half-bandwidth: e^(-4π) ~ 3e-6 on the peak,
    # the band's ends O(df²)
    np.testing.assert_allclose(linearized.rms_empty, [want], rtol=5e-3,
                               err_msg="linearized empty RMS vs √∫|H|²S df")


@pytest.mark.slow
def test_time_domain_empty_rms_is_the_closed_form(time_domain):
    want = _closed_form(LEVEL)
    # one whole period of the multisine (no statistical error for a linear
    # structure); generalized-α's period error (ωh)²/12 ~ 1e-4 at 30 Hz and the
    # transient's e^-6 left, well inside 5 %
    np.testing.assert_allclose(time_domain.rms_empty, [want], rtol=0.05,
                               err_msg="time-domain empty RMS vs √∫|H|²S df")
    np.testing.assert_allclose(time_domain.broadband_empty, time_domain.rms_empty, rtol=1e-3,
                               err_msg="a linear structure has nothing outside the band")


@pytest.mark.slow
def test_the_bouncing_bed_lowers_the_rms_alike_by_both_methods(linearized, time_domain):
    drop = 1 - linearized.rms_loaded[0] / linearized.rms_empty[0]
    assert drop > 0.2, f"the bed lowers the RMS by only {100 * drop:.1f} %: it proves nothing"
    np.testing.assert_allclose(time_domain.rms_loaded, linearized.rms_loaded, rtol=0.25,
                               err_msg="the bed's loaded RMS in the band: time vs linearized")
    assert time_domain.broadband_loaded[0] > time_domain.rms_loaded[0], \
        "the impacts' harmonics above the band"
    assert linearized.iterations > 1, linearized.iterations


def _cli(args, timeout=600):
    return subprocess.run([sys.executable, "-m", "beam_host", "random", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout)


@pytest.mark.slow
def test_the_files_report_consistent_percent_and_db(tmp_path):
    # ζ 0.05: a transient of six time constants is 0.6 s (the files are tested here);
    # five times the level keeps the hole's Γ_rms about 1.3, where the bed is nonlinear
    case = _case_file(tmp_path, zeta=0.05)
    done = _cli(["--case", case, "--band", "10,100", "--level", 5 * LEVEL, "--method", "time",
                 "--duration", 1.0, "--seeds", 2, "--workers", 2, "--out", tmp_path / "par"])
    assert done.returncode == 0, done.stderr
    serial = _cli(["--case", case, "--band", "10,100", "--level", 5 * LEVEL, "--method", "time",
                   "--duration", 1.0, "--seeds", 2, "--workers", 1, "--out", tmp_path / "ser"])
    assert serial.returncode == 0, serial.stderr
    info = json.loads((tmp_path / "par" / "random.json").read_text())
    assert info == json.loads((tmp_path / "ser" / "random.json").read_text()), \
        "a parallel run is the serial one digit for digit"
    rms = info["rms"]["T"]
    assert rms["reduction_percent"] == pytest.approx(100 * (1 - rms["loaded"] / rms["empty"]),
                                                     rel=1e-12), rms
    assert rms["reduction_db"] == pytest.approx(20 * math.log10(rms["empty"] / rms["loaded"]),
                                                rel=1e-12), rms
    assert info["seeds"] == 2 and info["rms_seed_spread"] == rms["seed_spread"] > 0, info
    assert info["method"] == "time" and info["band"] == [10.0, 100.0], info
    header = (tmp_path / "par" / "random.csv").read_text().splitlines()[0]
    assert header == "frequency,psd_T_empty,psd_T_loaded", header
    assert (tmp_path / "par" / "random.png").stat().st_size > 0


@pytest.mark.parametrize("args,names", [
    (["--band", "100,10", "--level", "0.1"], "--band"),
    (["--band", "10,100", "--level", "-1"], "--level"),
    (["--psd", "PSD"], "--psd"),
    (["--band", "10,100"], "--level"),
    # too short a period, with the paper's model: refused before its warning
    (["--band", "10,100", "--level", "0.1", "--method", "time", "--duration", "0.001",
      "--bed-model", "0"], "--duration"),
])
def test_bad_inputs_exit_2_with_one_line(tmp_path, args, names):
    (tmp_path / "PSD").write_text("this is, not a psd\n1,2\n")
    args = [str(tmp_path / "PSD") if a == "PSD" else a for a in args]
    done = _cli(["--case", _case_file(tmp_path), *args, "--out", tmp_path / "out"])
    assert done.returncode == 2, (done.returncode, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and names in lines[0], done.stderr
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir()), \
        "nothing written"


def test_a_base_input_moves_the_beam_as_its_clamp_below_its_first_mode():
    """--input base on the built-in beam: the structure relative to the clamp under
    −M r a_b (r the rigid translation), the response absolute. Against a direct dense
    solve of (K − ω²M + iωC0) X = −M r at the grid's frequencies, to round-off ×
    the condition of the solve; far below the first mode the tip follows the clamp
    (|a/a_b|² → 1, the static deflection's (ω/ω1)² correction)."""
    import scipy.linalg

    case = bh.default_case()
    psd = Psd.flat(0.5, 30.0, 1.0)
    grid, acc, _ = linear_response(case, "empty", psd, input_="base")
    s = bh.assemble(case, "empty")
    r = np.zeros(s.ndof)
    r[0::2] = 1.0
    picks = np.searchsorted(grid, [0.5, 5.0, 11.0, 12.09, 20.0])
    for i in picks:
        w = 2 * math.pi * grid[i]
        D = s.K - w * w * s.M + 1j * w * s.C0
        X = scipy.linalg.solve(D, -s.M @ r)
        want = np.abs(-w * w * (s.points.T @ X) + s.points.T @ r) ** 2
        kappa = np.linalg.cond(D)
        np.testing.assert_allclose(acc[i], want, rtol=100 * EPS * kappa,
                                   err_msg=f"base transmissibility² at {grid[i]:.3f} Hz")
    f1 = s.natural_frequencies(1)[0][0]
    assert abs(acc[0, -1] - 1) < 10 * (0.5 / f1) ** 2, \
        f"|a_tip/a_b|² = {acc[0, -1]} at 0.5 Hz: the tip does not follow the clamp"


def test_a_psd_file_with_a_byte_order_mark_reads_as_without(tmp_path):
    """A spreadsheet's UTF-8 CSV starts with a BOM: the same PSD as without."""
    text = "frequency,psd\n10,0.01\n100,0.02\n"
    (tmp_path / "plain.csv").write_text(text)
    (tmp_path / "bom.csv").write_bytes(b"\xef\xbb\xbf" + text.encode())
    plain, bom = Psd.read(tmp_path / "plain.csv"), Psd.read(tmp_path / "bom.csv")
    f = np.geomspace(10, 100, 7)
    np.testing.assert_array_equal(bom(f), plain(f), err_msg="a BOM changed the PSD")


def test_the_time_domain_warns_where_its_step_under_resolves_the_band(one_mode):
    """Nyquist 2500 Hz at the case's 2e-4 s: a band to 300 Hz has 16.7 steps a period
    at its top (below 20): a warning that names the step and the fix, before any
    work (the duration is refused right after it, so nothing runs)."""
    with pytest.warns(UserWarning, match=r"--step 0\.0002 s gives 16\.7 steps a period"):
        with pytest.raises(bh.InputError, match="--duration"):
            compute_random(one_mode, Psd.flat(10.0, 300.0, LEVEL), "time", duration=1e9)


def test_the_linearized_method_says_it_ignores_duration_and_seeds(one_mode):
    with pytest.warns(UserWarning, match="--duration and --seeds apply to --method time"):
        compute_random(one_mode, Psd.flat(*BAND, LEVEL), "linearized", seeds=3, duration=2.0)
