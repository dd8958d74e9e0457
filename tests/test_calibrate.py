"""`calibrate`: recovery of known knobs from synthetic FRFs, model-form error,
bad measurement files, the calibrated case reproducing the fit.

The synthetic measurements are the model's own harmonic-balance |H| at known
knobs times (1 + 0.02 n), n standard normal (seeded): 2 % multiplicative noise,
a residual of log10(1.02) = 0.0086 in log10|H| when the model is right.
"""

import csv
import json
import math
import subprocess
import sys

import numpy as np
import pytest

import beam_host as bh
from beam_host.experiments.calibration import Level, Measurement, calibrate, forward
from beam_host.case import load_case
from beam_host.solvers.harmonic import DampingCurve

NOISE = 0.02
NOISE_LOG10 = math.log10(1 + NOISE)      # the rms residual of a right model
POINTS = ("P1", "P2", "P3", "P4", "P5", "P6")


def beam_host(*args):
    return subprocess.run([sys.executable, "-m", "beam_host", *map(str, args)],
                          capture_output=True, text=True, timeout=900)


def synthetic(truth, freqs, forces, seed=1, points=POINTS, bed_steps=None) -> Measurement:
    """The model's |H| at ``truth`` with 2 % multiplicative noise."""
    levels = [Level(F, np.arange(len(freqs)) + 2, np.asarray(freqs), {}) for F in forces]
    measurement = Measurement("synthetic", points, levels)
    with DampingCurve.open("inprocess", bh.hole_parameters(truth), bed_steps=bed_steps) as curve:
        model = forward(truth, measurement, curve)
    rng = np.random.default_rng(seed)
    for lv, mod in zip(levels, model):
        lv.magnitude = {p: mod[p] * (1 + NOISE * rng.standard_normal(len(freqs)))
                        for p in points}
    return measurement


def write_measurement(path, measurement) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["force", "frequency", *measurement.points])
        for lv in measurement.levels:
            for i, f in enumerate(lv.frequency):
                w.writerow([repr(lv.force), repr(float(f)),
                            *(repr(float(lv.magnitude[p][i])) for p in measurement.points)])


def around_modes_1_and_2(per_mode: int) -> np.ndarray:
    return np.concatenate([np.linspace(11.3, 12.3, per_mode), np.linspace(73.5, 75.0, per_mode)])


@pytest.mark.slow
def test_recovers_known_knobs_through_the_fmu_and_the_toml_reproduces_the_fit(tmp_path,
                                                                               fmu_path):
    # I_2D is seen only through the friction series' curvature in V (at small V
    # c_f ~ kappa I_2D^-1/4, one knob): the truth is where the 2 N level reaches
    # x_f ~ 0.9, and all six points, 50 frequencies per mode; Jacobian standard
    # deviations 1.5 % (I_2D) and 0.3 % (kappa), so 5 % is over 3 sigma
    truth = {"strain_rate_invariant": 30.0, "damping_scale": 0.15}
    base = bh.default_case()
    data = synthetic(base.with_options(**truth), around_modes_1_and_2(50), (0.2, 2.0))
    write_measurement(tmp_path / "measured.csv", data)
    done = beam_host("calibrate", "--measured", tmp_path / "measured.csv", "--fmu", fmu_path,
                     "--out", tmp_path / "out")
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / "out" / "calibration.json").read_text())
    assert summary["converged"], summary
    assert summary["rows"] == data.count, summary
    assert summary["force_levels"] == [0.2, 2.0], summary
    for name, value in truth.items():
        got = summary["fitted"][name]
        err = got["value"] / value - 1
        assert abs(err) < 0.05, f"{name}: fitted {got['value']}, true {value} ({err:+.2%})"
        # the Jacobian's standard deviation covers the error (3 sigma)
        assert abs(err) <= 3 * got["relative_std"], \
            f"{name}: error {err:+.2%} against relative std {got['relative_std']:.2%}"
    # a right model fits to the noise: its rms within the chi-square spread of the noise's
    spread = NOISE_LOG10 * 3 * math.sqrt(2 / data.count)
    assert abs(summary["residual_rms"] - NOISE_LOG10) < spread + 0.0005, summary
    # calibrated.toml reproduces the fitted column of calibration.csv
    case = load_case(tmp_path / "out" / "calibrated.toml")
    for name, value in truth.items():
        np.testing.assert_allclose(getattr(case.damper, name), summary["fitted"][name]["value"],
                                   rtol=1e-12, err_msg=f"calibrated.toml {name}")
    with open(tmp_path / "out" / "calibration.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["force", "frequency", "point", "measured", "fitted"], rows[0]
    assert len(rows) == data.count, len(rows)
    with DampingCurve.open(case.backend, bh.hole_parameters(case), fmu_path) as curve:
        again = forward(case, data, curve)
    index = {(lv.force, float(f)): (k, i) for k, lv in enumerate(data.levels)
             for i, f in enumerate(lv.frequency)}
    got = np.array([again[index[float(r["force"]), float(r["frequency"])][0]][r["point"]][
        index[float(r["force"]), float(r["frequency"])][1]] for r in rows])
    # the harmonic balance's own tolerance (1e-10 in c) through a well-conditioned solve
    np.testing.assert_allclose(got, [float(r["fitted"]) for r in rows], rtol=1e-7,
                               err_msg="--case calibrated.toml does not reproduce the fit")
    assert (tmp_path / "out" / "calibration.png").stat().st_size > 10_000


@pytest.mark.slow
def test_a_bouncing_bed_fitted_as_a_dashpot_leaves_a_residual_far_above_the_noise():
    # the data: bed_model = 1 (rests below Gamma = 1, flies above); the model fitted:
    # the paper's dashpot. No (I_2D, kappa) makes a dashpot a bouncing bed (the dry
    # bed: its describing functions are shared by every frequency, the gas's are not)
    base = bh.default_case().with_options(backend="inprocess")
    data = synthetic(base.with_options(bed_model=1, gas_drag=0), around_modes_1_and_2(6),
                     (0.2, 2.0), points=("P4", "P6"))
    cal = calibrate(base, data)
    assert cal.residual_rms > 5 * NOISE_LOG10, \
        f"residual {cal.residual_rms:.4f} is not far above the noise {NOISE_LOG10:.4f}"


@pytest.mark.slow
def test_fits_the_beds_restitution_with_bed_model_1():
    # mode 1 at 0.1 and 1 N: Gamma from below 1 to about 3, where the bed's
    # describing function is regular (at larger Gamma it turns chaotic and rough).
    # The dry bed: the fit is what is tested, and the gas's describing functions,
    # nodes per frequency as well as per Gamma, cost 2.5x the CPU (257 against
    # 102 s, measured once, when the fit with the gas gave e_b 0.419 against 0.422)
    base = bh.default_case().with_options(backend="inprocess").with_options(bed_model=1,
                                                                            gas_drag=0)
    true_e = 0.45
    data = synthetic(base.with_options(bed_restitution=true_e), np.linspace(11.0, 12.6, 6),
                     (0.1, 1.0), bed_steps=512)
    cal = calibrate(base, data, fit=("bed_restitution",))
    value, rel = cal.fitted["bed_restitution"]
    sd = rel * value
    assert abs(value - true_e) <= 3 * sd, f"e_b fitted {value:.3f} +- {sd:.3f}, true {true_e}"
    assert sd < 0.2, f"e_b standard deviation {sd:.3f}: the data do not identify e_b"
    assert cal.residual_rms < 1.3 * NOISE_LOG10, cal.residual_rms


def test_bed_restitution_needs_the_bed_model(tmp_path):
    path = tmp_path / "m.csv"
    path.write_text("force,frequency,P6\n1,10,1\n1,11,2\n1,12,1\n")
    done = beam_host("calibrate", "--measured", path, "--fit", "bed_restitution",
                     "--backend", "inprocess", "--out", tmp_path / "out")
    assert done.returncode == 2, done.stderr
    assert "bed_restitution" in done.stderr and "bed_model = 1" in done.stderr, done.stderr


GOOD = ["force,frequency,P4,P6", "0.5,10,1.0,2.0", "0.5,11,1.5,3.0", "0.5,12,1.0,2.0"]


@pytest.mark.parametrize("lines,row,column", [
    (["force,P6", "0.5,1", "0.5,2", "0.5,3"], "row 1", "'frequency'"),
    (["frequency,P6", "10,1", "11,2", "12,3"], "row 1", "'force'"),
    (["force,frequency,P6,P9", "0.5,10,1,1"], "row 1", "'P9'"),
    (["force,frequency", "0.5,10", "0.5,11", "0.5,12"], "row 1", None),
    (GOOD[:2] + ["0.5,11,abc,3.0"] + GOOD[3:], "row 3", "'P4'"),
    (GOOD[:3] + ["0.5,12,1.0,-2.0"], "row 4", "'P6'"),
    (GOOD[:3] + ["0.5,12,1.0,0"], "row 4", "'P6'"),
    (GOOD[:2] + ["zero,11,1.5,3.0"] + GOOD[3:], "row 3", "'force'"),
    (GOOD[:2] + ["0.5,nan,1.5,3.0"] + GOOD[3:], "row 3", "'frequency'"),
    (GOOD + ["5,10,1,1", "5,11,1,1"], "row 6", "'frequency'"),     # 2 frequencies at 5 N
    (GOOD[:3] + ["0.5,11,1.0,2.0"], "row 4", "'frequency'"),         # 11 Hz twice
    (GOOD[:3] + ["0.5,12,1.0"], "row 4", None),                      # a field short
])
def test_bad_measurement_files_exit_2_naming_row_and_column(tmp_path, lines, row, column):
    path = tmp_path / "measured.csv"
    path.write_text("\n".join(lines) + "\n")
    done = beam_host("calibrate", "--measured", path, "--backend", "inprocess",
                     "--out", tmp_path / "out")
    assert done.returncode == 2, (done.returncode, done.stderr)
    line = done.stderr.strip()
    assert "\n" not in line, f"more than one line:\n{done.stderr}"
    assert str(path) in line and row in line, line
    if column is not None:
        assert f"column {column}" in line, line
    assert not (tmp_path / "out").exists(), "a failed calibration wrote files"


@pytest.mark.parametrize("fit", ["zeta,zeta", "kappa", ""])
def test_bad_fit_lists_exit_2(tmp_path, fit):
    path = tmp_path / "m.csv"
    path.write_text("\n".join(GOOD) + "\n")
    done = beam_host("calibrate", "--measured", path, "--fit", fit, "--backend", "inprocess",
                     "--out", tmp_path / "out")
    assert done.returncode == 2, done.stderr
    assert "--fit" in done.stderr and "strain_rate_invariant" in done.stderr, done.stderr


def test_fits_the_structural_damping_ratio_alone():
    # zeta0 sets the empty modes' width; with the powder's damping fixed it is one
    # well-determined number (the grid: decades, then least squares in log scale)
    base = bh.default_case().with_options(backend="inprocess")
    data = synthetic(base.with_options(zeta=0.0071), around_modes_1_and_2(10), (0.5,),
                     points=("P4", "P6"))
    cal = calibrate(base, data, fit=("zeta",))
    value, rel = cal.fitted["zeta"]
    err = value / 0.0071 - 1
    assert abs(err) <= 3 * rel and rel < 0.1, f"zeta0 {value:.5f} +- {rel:.1%}, true 0.0071"
    assert cal.case.zeta == value, (cal.case.zeta, value)
