"""The examples run, and print the expected result their header states."""

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

# example -> [(pattern with one number in the output, the number its header states)]
EXPECTED = {
    "fmu_alone.py": [(r"c_eq = ([-\d.e]+)", "0.180273"), (r"force = ([-\d.e]+) mN", "-1.80273"),
                     (r"energy = ([-\d.e]+)", "1.80273e-07")],
    "frf_paper_case.py": [(r"a_f = ([\d.]+)", "412.6"), (r"a_p = ([\d.]+)", "11.0")],
    "plate_modal.py": [(r"f_11 = ([\d.]+) Hz", "110.40"), (r"a_f = ([\d.]+)", "1.336"),
                       (r"a_p = ([\d.]+)", "1.224")],
    "packing_study.py": [(r"packing 0.35: .* a_p = ([\d.]+)", "12.6"),
                         (r"packing 0.90: .* a_p = ([\d.]+)", "1.6"),
                         (r"packing 0.35: .*delta_a = ([\d.]+)", "400.0"),
                         (r"packing 0.90: .*delta_a = ([\d.]+)", "411.0")],
}


def test_every_example_is_checked():
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == sorted(EXPECTED)


def _header_numbers(path: Path) -> str:
    doc = ast.get_docstring(ast.parse(path.read_text()))
    assert doc and "Expected" in doc, f"{path.name}: no 'Expected result' in its docstring"
    return doc.replace("\n", " ")


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_example_prints_what_its_header_says(name, tmp_path, fmu_path):
    path = EXAMPLES / name
    header = _header_numbers(path)
    args = [str(fmu_path)] if name == "fmu_alone.py" else []
    done = subprocess.run([sys.executable, str(path), *args], capture_output=True, text=True,
                          cwd=tmp_path, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    for pattern, stated in EXPECTED[name]:
        assert stated.lstrip("-").rstrip("0").rstrip(".") in header.replace("e-7", "e-07"), \
            f"{name}: the header does not state {stated}"
        match = re.search(pattern, done.stdout)
        assert match, f"{name}: no {pattern!r} in its output:\n{done.stdout}"
        digits = len(stated.split("e")[0].lstrip("-").replace(".", "").lstrip("0"))
        got = float(match.group(1))
        assert f"{got:.{digits}g}" == f"{float(stated):.{digits}g}", \
            f"{name}: printed {match.group(1)}, the header says {stated}"
