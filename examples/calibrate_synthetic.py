"""Calibrate the damper to a measured FRF: here a synthetic one with a known answer.

The model's knobs are fitted by least squares on log10 |H|, each evaluation a
harmonic-balance FRF at the measurement's force level:

    min over kappa of  sum_i (log10 |H_model(f_i; kappa)| - log10 |H_measured(f_i)|)^2.

The "measurement" is made by the model itself with the damping scale
kappa = 0.3 (the paper's rig, tungsten at packing 0.4, 0.5 N at the tip,
P4 and P6 at 24 frequencies around the first mode), written as the CSV a
user would bring; the fit starts from the case's kappa = 1.

Expected result: kappa = 0.3000 recovered (residual rms ~1e-12 in log10|H|:
noise-free data), and calibrated.toml that reproduces it.
"""

import csv
import sys
import tempfile
from pathlib import Path

import numpy as np

import beam_host as bh
from beam_host.solvers.harmonic import harmonic_balance

out = Path(sys.argv[1] if len(sys.argv) > 1 else tempfile.mkdtemp()) / "calibration"
case = bh.default_case().with_options(backend="inprocess", force_amplitude=0.5)
truth = case.with_options(damping_scale=0.3)
freqs = np.linspace(10.5, 13.5, 24)
with bh.DampingCurve.open("inprocess", bh.hole_parameters(truth)) as curve:
    structure = bh.assemble(truth, "loaded", curve.rigid_masses)
    H = np.abs(harmonic_balance(structure, freqs, 6, 0.5, curve).H)
out.mkdir(parents=True, exist_ok=True)
measured = out / "measured.csv"
with open(measured, "w", newline="") as fh:
    writer = csv.writer(fh)
    writer.writerow(["force", "frequency", "P4", "P6"])
    for f, row in zip(freqs, H):
        writer.writerow([0.5, f, row[3], row[5]])

data = bh.read_measurement(measured, case.point_names)
cal = bh.calibrate(case, data, fit=("damping_scale",))
kappa, relative_std = cal.fitted["damping_scale"]
print(f"kappa = {kappa:.4f} (relative std {relative_std:.1e}), residual rms "
      f"{cal.residual_rms:.1e} in log10|H|, {cal.evaluations} evaluations")
print("wrote " + ", ".join(str(p) for p in bh.write_calibration(out, cal)))
