"""`python -m damper_fmu characterize`: the FMU in isolation over V x f."""

import csv
import math
import subprocess
import sys

import pytest

from damper_fmu.importer.characterize import COLUMNS
from figures import assert_figure
from damper_fmu.component.model import DamperParameters, evaluate, particle_mass


def test_characterize_writes_table_equal_to_the_model(fmu_path, tmp_path):
    out = tmp_path / "char"
    done = subprocess.run(
        [sys.executable, "-m", "damper_fmu", "characterize", "--fmu", str(fmu_path),
         "--out", str(out), "--nf", "3", "--nv", "5", "--set", "packing_ratio=0.57",
         "--set", "coefficient_set=1"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    with open(out / "characterization.csv") as fh:
        rows = list(csv.reader(fh))
    # the interface contract's six columns, then eta_bed and Gamma (spec section 9)
    assert rows[0][:6] == ["frequency", "velocity_amplitude", "damping", "damping_bottom",
                           "damping_lateral", "in_validity"], rows[0]
    assert rows[0] == COLUMNS and COLUMNS[6:] == ["eta_bed", "gamma"], rows[0]
    assert len(rows) == 1 + 3 * 5
    p = DamperParameters(packing_ratio=0.57, coefficient_set=1)
    for row in rows[1:]:
        f, V, c, cb, cw, valid, eta, gamma = map(float, row)
        r = evaluate(p, V, f)
        # a sampled sine held over a whole period has mean square exactly V^2/2
        assert c == pytest.approx(r.total, rel=1e-10), f"f={f}, V={V}"
        assert cb + cw == pytest.approx(c, rel=1e-14), f"f={f}, V={V}: the split"
        assert valid == float(r.in_validity), f"f={f}, V={V}: in_validity"
        assert eta == pytest.approx(c / (particle_mass(p) * 2 * math.pi * f), rel=1e-14), \
            f"f={f}, V={V}: eta_bed = c / (m_p w)"
        assert gamma == pytest.approx(V * 2 * math.pi * f / p.gravity, rel=1e-14), \
            f"f={f}, V={V}: Gamma = V w / g"
    assert_figure(out / "characterization.png", min_size=(1200, 450))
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
