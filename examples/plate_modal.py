"""Powder in a plate the host did not build: a modal model from closed-form modes.

A simply supported aluminium plate a x b x t = 1.2 m x 0.8 m x 20 mm (Kirchhoff,
bending stiffness D = E t^3 / (12 (1 - nu^2)), mass per area rho t) has the modes

    omega_mn = sqrt(D / (rho t)) ((m pi / a)^2 + (n pi / b)^2),
    phi_mn(x, y) = 2 / sqrt(rho t a b) sin(m pi x / a) sin(n pi y / b),

mass-normalised (the integral of rho t phi^2 over the plate is 1). The first,
f_11 = sqrt(D / (rho t)) pi (1/a^2 + 1/b^2) / 2, is 110.40 Hz. This script writes
the 30 lowest modes (to 1.2 kHz) at 24 tungsten-filled holes on a 0.2 m grid
(10 mm x 12 mm, packing 0.4: 154 g of powder on the 52 kg plate) and four
measurement points as ``shapes.csv`` and a case file (``[structure] kind =
"modal"``), then computes the inertance at P3, driven at P3 with 10 N, by
harmonic balance around the first mode, empty and with the powder. The empty
peak is phi_11(P3)^2 / (2 zeta) = 1.336 (m/s2)/N (zeta = 0.005).

Expected result (printed): f_11 = 110.40 Hz; at P3 a_f = 1.336 (m/s2)/N empty,
a_p = 1.224 (m/s2)/N with the powder (an 8 % drop).
"""

from __future__ import annotations

import math
import sys
import tempfile
from pathlib import Path

import numpy as np

import beam_host as bh
from damper_fmu.packaging.fmu_file import ensure_fmu

ensure_fmu()   # the damper FMU, built on first use (library calls never build it)

PLATE = dict(a=1.2, b=0.8, t=0.02, E=70e9, nu=0.33, rho=2700.0)
HOLES = [((i + 0.5) * 0.2, (j + 0.5) * 0.2) for j in range(4) for i in range(6)]
POINTS = {"P1": (0.23, 0.17), "P2": (0.61, 0.33), "P3": (0.97, 0.59), "P4": (0.41, 0.66)}


def modes(count: int, a, b, t, E, nu, rho) -> list:
    """The ``count`` lowest (f [Hz], m, n)."""
    c = math.sqrt(E * t ** 3 / (12 * (1 - nu ** 2)) / (rho * t))
    return sorted((c * ((m * math.pi / a) ** 2 + (n * math.pi / b) ** 2) / (2 * math.pi), m, n)
                  for m in range(1, 30) for n in range(1, 30))[:count]


def write_plate_case(folder: Path, count: int = 30) -> Path:
    """shapes.csv and case.toml of the plate in ``folder``; returns the case file."""
    p = PLATE
    table = modes(count, **p)
    locations = {f"H{k + 1}": xy for k, xy in enumerate(HOLES)} | POINTS
    scale = 2.0 / math.sqrt(p["rho"] * p["t"] * p["a"] * p["b"])
    with open(folder / "shapes.csv", "w") as fh:
        fh.write("location," + ",".join(f"mode_{k + 1}" for k in range(count)) + "\n")
        for name, (x, y) in locations.items():
            row = [scale * math.sin(m * math.pi * x / p["a"]) * math.sin(n * math.pi * y / p["b"])
                   for _, m, n in table]
            fh.write(name + "," + ",".join(repr(v) for v in row) + "\n")
    holes = "".join(f'[[holes]]\nlocation = "H{k + 1}"\ndiameter = 0.010\ndepth = 0.012\n\n'
                    for k in range(len(HOLES)))
    case = folder / "plate.toml"
    case.write_text(
        '[structure]\nkind = "modal"\nshapes = "shapes.csv"\n'
        f"frequencies = [{', '.join(repr(f) for f, _, _ in table)}]\n\n"
        '[measurement]\npoints = ["P1", "P2", "P3", "P4"]\n\n'
        '[excitation]\npoint = "P3"\namplitude = 10.0\n\n'
        "[damping]\nzeta = 0.005\nmodes = [1, 2]\n\n" + holes)
    return case


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        case = bh.load_case(write_plate_case(Path(tmp))).with_options(backend="inprocess")
        f11 = bh.assemble(case, "empty").natural_frequencies(1)[0][0]
        frf = bh.compute_frf(case, np.arange(100.0, 121.0, 1.0), "hb")
    peak = next(r for r in frf.peaks if r.mode == 1 and r.point_name == "P3")
    print(f"f_11 = {f11:.2f} Hz; P3: a_f = {peak.a_f:.3f} (m/s2)/N, "
          f"a_p = {peak.a_p:.3f} (m/s2)/N ({case.describe()})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
