"""`python -m damper_fmu characterize`: the FMU in isolation over V x f."""

import csv
import subprocess
import sys

import pytest

from damper_fmu.characterize import COLUMNS
from damper_fmu.model import DamperParameters, evaluate


def test_characterize_writes_table_equal_to_the_model(fmu_path, tmp_path):
    out = tmp_path / "char"
    done = subprocess.run(
        [sys.executable, "-m", "damper_fmu", "characterize", "--fmu", str(fmu_path),
         "--out", str(out), "--nf", "3", "--nv", "5", "--set", "packing_ratio=0.57",
         "--set", "coefficient_set=1"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    with open(out / "characterization.csv") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == COLUMNS == ["frequency", "velocity_amplitude", "damping",
                                  "damping_bottom", "damping_lateral", "in_validity"]
    assert len(rows) == 1 + 3 * 5
    p = DamperParameters(packing_ratio=0.57, coefficient_set=1)
    for row in rows[1:]:
        f, V, c, cb, cw, valid = map(float, row)
        r = evaluate(p, V, f)
        # a sampled sine held over a whole period has mean square exactly V^2/2
        assert c == pytest.approx(r.total, rel=1e-10), f"f={f}, V={V}"
        assert cb + cw == pytest.approx(c, rel=1e-14)
        assert valid == float(r.in_validity)
    png = (out / "characterization.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    assert not list(out.glob("*.partial")), "temporary files left behind"


@pytest.mark.parametrize("args,needle", [
    (["--set", "packing_ratio=1.5"], "packing_ratio = 1.5"),
    (["--set", "bogus=1"], "bogus"),
    (["--fmu", "/no/such.fmu"], "/no/such.fmu"),
    (["--set", "amplitude_mode=1"], "amplitude_mode"),
])
def test_characterize_bad_input_exits_2_with_one_line(tmp_path, args, needle):
    done = subprocess.run([sys.executable, "-m", "damper_fmu", "characterize", "--out",
                           str(tmp_path / "x")] + args, capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 2, (done.returncode, done.stderr)
    last = done.stderr.strip().splitlines()[-1]
    assert needle in last, done.stderr
    assert not (tmp_path / "x" / "characterization.csv").exists()
