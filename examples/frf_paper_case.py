"""The paper's rig: inertance at the tip with and without powder, by harmonic balance.

At each frequency the beam's complex amplitude X solves

    (K - w^2 M + i w (C0 + sum_j c_j p_j p_j^T)) X = F0 p_tip,
    c_j = c_eq(V_j, f),  V_j = w |p_j . X|   (iterated to a fixed point),

with c_eq from the damper FMU. Expected result (default case: four 10 x 12 mm
holes of tungsten powder at packing 0.4): the first resonance at the tip
drops from a_f = 412.6 to a_p = 11.0 (m/s^2)/N (peaks refined between grid
points), and the frequency falls from 12.09 to about 11.9 Hz.
"""

import beam_host as bh
from damper_fmu.packaging.fmu_file import ensure_fmu

ensure_fmu()   # the damper FMU, built on first use (library calls never build it)

case = bh.default_case()
frf = bh.compute_frf(case, bh.sweep_frequencies(1.0, 450.0, 1.0), "hb")
tip = next(p for p in frf.peaks if p.mode == 1 and p.point_name == "P6")
print(f"mode 1 at P6: a_f = {tip.a_f:.1f} at {tip.frequency_empty:.2f} Hz, "
      f"a_p = {tip.a_p:.1f} (m/s^2)/N at {tip.frequency_loaded:.2f} Hz, "
      f"{tip.reduction_percent:.1f} % ({tip.reduction_db:.1f} dB) lower")
bh.write_frf("results/example_frf", frf)          # frf.csv, frf.png, summary.json
