"""A damper measured on a shaker, into the FMU's table, and the rig's FRF with it.

Per sine dwell the shaker's force F drives the container and its powder, whose
acceleration is A; their fundamentals' ratio is the complex effective mass, and
the empty container's M_0 is subtracted (damper-model.md section 12):

    M = F / A,    m_eff = Re(M - M_0),    c = -omega Im(M - M_0).

The "measurement" here has a known answer: a powder that acts as a dashpot
c(V) = 0.02 + 0.5 V [N s/m] in parallel with a mass m = 4.5 g (a hole of the
paper's rig holds 6.4 g of tungsten powder), in a container of 50 g, dwells
at 8, 12 and 16 Hz and V = 0.005, 0.02, 0.08 m/s, 40 cycles each at 200
samples a cycle, the force and acceleration with noise 80 dB below their RMS
(tests/test_measured.py takes 60 dB, and the bouncing bed).
``python -m damper_fmu measured`` reduces the folder of time histories to
table.csv; the rig's four holes then take that table (bed_model 2) and
harmonic balance gives the tip's FRF around the first mode.

Expected result: c = 0.0300 N s/m at 12 Hz and V = 0.02 m/s (0.02 + 0.5 x
0.02), m_eff = 4.500 g; the loaded first peak at the tip, a_p = 189.9
(m/s2)/N at 11.87 Hz: the same, to its printed digits, as with a table
written straight from c(V) and m (tests/test_examples.py).
"""

import math
import sys
import tempfile
from pathlib import Path

import numpy as np

import beam_host as bh
import damper_fmu.__main__ as damper_tools

C0, C1, MASS, CONTAINER = 0.02, 0.5, 4.5e-3, 0.05     # N s/m, N s2/m2, kg, kg
FREQS, AMPS, CYCLES, SAMPLES = (8.0, 12.0, 16.0), (0.005, 0.02, 0.08), 40, 200


def dwell(folder: Path, name: str, f: float, v: float, powder: bool, seed: int) -> None:
    """One dwell's time histories: F = (m_c + m) A + c(V) v, with noise."""
    w = 2 * math.pi * f
    t = np.arange(CYCLES * SAMPLES) / (SAMPLES * f)
    vel, acc = v * np.sin(w * t), v * w * np.cos(w * t)
    force = CONTAINER * acc + ((MASS * acc + (C0 + C1 * v) * vel) if powder else 0.0)
    rng = np.random.default_rng(seed)
    force = force + rng.normal(0, 1e-4 * np.sqrt(np.mean(force ** 2)), t.size)
    acc = acc + rng.normal(0, 1e-4 * np.sqrt(np.mean(acc ** 2)), t.size)
    rows = "\n".join(f"{a!r},{b!r},{c!r}" for a, b, c in zip(t.tolist(), force.tolist(),
                                                           acc.tolist()))
    (folder / f"{name}.csv").write_text("time,force,acceleration\n" + rows + "\n")


def peak(case) -> tuple:
    """The tip's loaded first peak: (a_p [(m/s2)/N], f [Hz])."""
    frf = bh.compute_frf(case, np.arange(10.5, 13.5, 0.05), "hb")
    first = next(p for p in frf.peaks if p.mode == 1 and p.point == len(frf.point_names))
    return first.a_p, first.frequency_loaded


def main(out: Path) -> None:
    data, empty = out / "dwells", out / "empty"
    data.mkdir(parents=True, exist_ok=True)
    empty.mkdir(exist_ok=True)
    seed = 0
    for f in FREQS:
        for v in AMPS:
            seed += 1
            dwell(data, f"f{f:g}_v{v:g}", f, v, True, seed)
        dwell(empty, f"f{f:g}", f, AMPS[1], False, 100 + seed)
    status = damper_tools.main(["measured", "--out", str(out / "table"), "--dwells",
                                str(data), "--empty", str(empty)])
    assert status == 0, status
    table = out / "table" / "table.csv"
    from damper_fmu.component.table import read_table

    c, m, _ = read_table(table).lookup(0.02, 12.0)
    print(f"measured at 12 Hz, V = 0.02 m/s: c = {c:.4f} N s/m, m_eff = {1e3 * m:.3f} g")
    case = bh.default_case().with_options(backend="inprocess", bed_model=2,
                                          table=str(table))
    a_p, f_p = peak(case)
    print(f"the rig with the measured table: a_p = {a_p:.1f} (m/s2)/N at {f_p:.2f} Hz")


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else tempfile.mkdtemp()))
