"""A part straight from Nastran: powder in holes at two of its nodes, the FRF
through the damper FMU, and the FRFs out as UFF 58 for a test engineer's tool.

The host takes the OP2 of a normal-modes run (SOL 103) as a modal model,

    H_pe(omega) = sum_k phi_pk phi_ek (-omega^2) / (omega_k^2 - omega^2 + 2 i zeta omega_k omega),

with the shapes phi mass-normalised from the OP2's own generalised masses (this
run used EIGRL NORM=MAX: its masses are 0.0037-0.022, not 1), in SI from the
units the case declares (in-lbf-s here: Nastran files carry none), and the
locations named by grid and direction. The part is pyNastran's beam_modes
model (tests/data/fe: a 10 in CBAR/CBEAM cantilever with a tip mass), its
first bending mode in Y at 456.6603 Hz as the run's .f06 prints it. Two
holes of 10 x 12 mm at grids 6 and 9 take the paper's tungsten powder; the
tip (grid 11) is excited along Y and measured with grid 7.

Expected result: mode 1 at 456.6603 Hz (456.04 Hz loaded); frf.uff with 4
records (empty and loaded at the two points: dataset 58, accelerance), which
pyuff reads back as the same numbers as frf.csv (tests/test_fe_files.py
checks that), the loaded tip peak about 105 (m/s2)/N on the 2 Hz grid.
"""

import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parents[1] / "tests" / "data" / "fe"
CASE = """[structure]
kind = "nastran"
file = "beam_modes_m1.op2"
units = "in-lbf-s"
fmax = 3000.0
[structure.locations]
H1 = [6, "Y"]
H2 = [9, "Y"]
TIP = [11, "Y"]
MID = [7, "Y"]
[measurement]
points = ["TIP", "MID"]
[excitation]
point = "TIP"
amplitude = 1.0
[[holes]]
location = "H1"
diameter = 0.01
depth = 0.012
[[holes]]
location = "H2"
diameter = 0.01
depth = 0.012
"""


def host(*args) -> str:
    done = subprocess.run([sys.executable, "-m", "beam_host", *map(str, args)],
                          capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(done.stderr.strip())
    return done.stdout


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    shutil.copy(DATA / "beam_modes_m1.op2", out)
    (out / "case.toml").write_text(CASE)
    modes = json.loads(host("modes", "--case", out / "case.toml", "--count", "2", "--json"))
    print(f"mode 1: {modes['empty'][0]:.4f} Hz (loaded {modes['loaded'][0]:.4f} Hz)")
    host("frf", "--case", out / "case.toml", "--method", "hb", "--fmin", "400", "--fmax",
         "500", "--df", "2", "--out", out / "frf")
    import pyuff

    records = pyuff.UFF(str(out / "frf" / "frf.uff")).read_sets()
    peak = max(np.abs(r["data"]).max() for r in records if r["id1"].strip() == "loaded TIP")
    print(f"frf.uff: {len(records)} records; loaded tip peak {peak:.4g} (m/s2)/N")


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else tempfile.mkdtemp()))
