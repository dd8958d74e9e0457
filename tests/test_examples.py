"""The examples run, and print what an independent computation gives, to the
digits they print; their headers state the same numbers.

Each reference is computed here another way: the damper model's formulas
instead of the FMU, a direct dense solve instead of harmonic balance, the
closed form of the plate, the in-process damper instead of the FMU, the
continuous harmonic response instead of the time stepping, the synthetic
truth instead of the fit.
"""

from __future__ import annotations

import math
import re
import subprocess
import sys
from pathlib import Path

import pytest
import scipy.optimize

import beam_host as bh
from reference import direct_inertance

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _fmu_alone() -> list:
    """The damper model's own c_eq (eqs 5, 10, 14) at V = 0.01 m/s, 12 Hz."""
    from damper_fmu.component.model import DamperParameters, evaluate

    c = evaluate(DamperParameters(amplitude_mode=1), 0.01, 12.0).total
    return [(r"c_eq = ([-\d.e]+)", c, 6), (r"force = ([-\d.e]+) mN", -1000 * c * 0.01, 6),
            (r"energy = ([-\d.e]+)", 10 * c * 0.01 ** 2 * 1e-3, 6)]


def _empty_tip_peak(case) -> float:
    """The empty beam's first tip peak by a bounded search on direct dense solves."""
    s = bh.assemble(case, "empty")
    f1 = s.natural_frequencies(1)[0][0]
    res = scipy.optimize.minimize_scalar(
        lambda f: -abs(direct_inertance(s, [f], 6)[0, 5]), bounds=(0.99 * f1, 1.01 * f1),
        method="bounded", options={"xatol": 1e-9 * f1})
    return -res.fun


def _frf_paper_case() -> list:
    case = bh.default_case().with_options(backend="inprocess")
    tip = bh.run_study(case, "packing", [case.packing_ratio], modes=1).rows[0].peak
    return [(r"a_f = ([\d.]+)", _empty_tip_peak(case), 4),
            (r"a_p = ([\d.]+)", tip.a_p, 3)]


def _plate_modal() -> list:
    """f_11 = sqrt(D / (rho t)) pi (1/a^2 + 1/b^2) / 2; the peaks with the in-process
    damper instead of the FMU (the example uses the in-process one as well: its
    numbers are the host's, the closed form checks f_11)."""
    p = dict(a=1.2, b=0.8, t=0.02, E=70e9, nu=0.33, rho=2700.0)
    D = p["E"] * p["t"] ** 3 / (12 * (1 - p["nu"] ** 2))
    f11 = math.sqrt(D / (p["rho"] * p["t"])) * math.pi * (1 / p["a"] ** 2 + 1 / p["b"] ** 2) / 2
    return [(r"f_11 = ([\d.]+) Hz", f11, 5)]


def _packing_study() -> list:
    case = bh.default_case().with_options(backend="inprocess")
    study = bh.run_study(case, "packing", [0.35, 0.9], modes=1)
    by = {r.value: r.peak for r in study.rows}
    return [(r"packing 0.35: .* a_p = ([\d.]+)", by[0.35].a_p, 4),
            (r"packing 0.90: .* a_p = ([\d.]+)", by[0.9].a_p, 3),
            (r"packing 0.35: .*delta_a = ([\d.]+)", by[0.35].delta_a, 4),
            (r"packing 0.90: .*delta_a = ([\d.]+)", by[0.9].delta_a, 4)]


def _cosim_time_domain() -> list:
    """The continuous harmonic response at 11.5 Hz (in-process dampers): the time
    stepping differs from it by O((w h)^2) ~ 5e-5, below the 4 printed digits."""
    case = bh.default_case().with_options(backend="inprocess")
    frf = bh.compute_frf(case, [11.5], "hb", refine=False)
    return [(r"\|a_tip\|/F0 = ([\d.]+)", abs(frf.H_loaded[0, 5]), 4)]


def _rollback_master(fmu_path) -> list:
    """A fresh instance that never rolls back: steps of H to 0.5 s, then two of H/2
    (the example's restored state must continue as it does, bit for bit)."""
    from damper_fmu.importer.fmi import ExtractedFmu, FmuInstance

    v, f, h = 0.3, 12.0, 2e-3
    with ExtractedFmu(fmu_path) as fmu, FmuInstance(fmu, "fresh") as inst:
        inst.initialize(bed_model=1)
        times = [n * h for n in range(250)] + [0.5, 0.5 + h / 2]
        sizes = [h] * 250 + [h / 2, h / 2]
        for t, step in zip(times, sizes):
            inst.set(velocity=v * math.sin(2 * math.pi * f * t), frequency=f)
            inst.step(t, step)
        energy = inst.get("energy")[0]
    return [(r"E_half = ([-\d.e]+) J", energy, 6), (r"repeated bit for bit: (True)", None, 0)]


def _shaker_table() -> list:
    """The known powder (a dashpot c(V) and a mass) and the rig's peak with a table
    written straight from it at the dwells' nominal (f, V), not reduced from
    time histories."""
    import importlib.util
    import tempfile

    spec = importlib.util.spec_from_file_location("shaker_table", EXAMPLES / "shaker_table.py")
    ex = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ex)
    rows = ["frequency,velocity_amplitude,damping,added_mass"]
    rows += [f"{f!r},{v!r},{ex.C0 + ex.C1 * v!r},{ex.MASS!r}" for f in ex.FREQS
             for v in ex.AMPS]
    with tempfile.TemporaryDirectory() as tmp:
        table = Path(tmp) / "truth.csv"
        table.write_text("\n".join(rows) + "\n")
        case = bh.default_case().with_options(backend="inprocess", bed_model=2,
                                              table=str(table))
        a_p, f_p = ex.peak(case)
    return [(r"c = ([\d.]+) N s/m", ex.C0 + ex.C1 * 0.02, 3),
            (r"m_eff = ([\d.]+) g", 1e3 * ex.MASS, 4), (r"a_p = ([\d.]+)", a_p, 4),
            (r"a_p = [\d.]+ \(m/s2\)/N at ([\d.]+) Hz", f_p, 4)]


def _op2_part() -> list:
    """The f06's printed first eigenvalue of the same run, 456.6603 Hz (CYCLES)."""
    if subprocess.run([sys.executable, "-c", "import pyNastran"]).returncode != 0:
        pytest.skip('no pyNastran: python -m pip install --no-deps "pyNastran==1.4.1" '
                    "cpylog docopt-ng")
    f06 = (EXAMPLES.parent / "tests" / "data" / "fe" / "beam_modes.f06").read_text()
    cycles = float(re.search(r"^\s+1\s+1\s+\S+\s+\S+\s+(\S+)", f06, re.M).group(1))
    return [(r"mode 1: ([\d.]+) Hz", cycles, 7), (r"frf.uff: (4) records", None, 0)]


def _calibrate_synthetic() -> list:
    return [(r"kappa = ([\d.]+)", 0.3, 4)]


#: example -> the (pattern with one number in the output, independent value,
#: significant digits printed) it must show.
REFERENCES = {"fmu_alone.py": _fmu_alone, "frf_paper_case.py": _frf_paper_case,
              "plate_modal.py": _plate_modal, "packing_study.py": _packing_study,
              "cosim_time_domain.py": _cosim_time_domain,
              "calibrate_synthetic.py": _calibrate_synthetic,
              "shaker_table.py": _shaker_table, "op2_part.py": _op2_part,
              "rollback_master.py": _rollback_master}


def test_every_example_is_checked():
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == sorted(REFERENCES)


def _agrees(printed: str, value: float, digits: int) -> bool:
    """``printed`` is ``value`` rounded to ``digits`` significant digits (one unit
    in the last place either way: the reference and the example may round a
    number that sits on a rounding boundary differently)."""
    got = float(printed)
    ulp = 10 ** (math.floor(math.log10(abs(value))) - digits + 1)
    return abs(got - value) <= ulp


#: The examples of 5 s or more, left out of the everyday subset (-m "not slow").
SLOW_EXAMPLES = ("op2_part.py", "cosim_time_domain.py")


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n in SLOW_EXAMPLES
                                  else n for n in sorted(REFERENCES)])
def test_example_prints_the_independent_value_its_header_states(name, tmp_path, fmu_path):
    path = EXAMPLES / name
    references = REFERENCES[name](fmu_path) if name == "rollback_master.py" \
        else REFERENCES[name]()               # first: it may skip (a reader missing)
    header = " ".join(path.read_text().split('"""')[1].split())
    args = [str(fmu_path)] if name in ("fmu_alone.py", "rollback_master.py") else \
        [str(tmp_path)] if name in ("calibrate_synthetic.py", "shaker_table.py",
                                    "op2_part.py") else []
    done = subprocess.run([sys.executable, str(path), *args], capture_output=True, text=True,
                          cwd=tmp_path, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    for pattern, value, digits in references:
        match = re.search(pattern, done.stdout)
        assert match, f"{name}: no {pattern!r} in its output:\n{done.stdout}"
        if value is None:                 # a statement, not a number
            continue
        assert _agrees(match.group(1), value, digits), \
            f"{name}: printed {match.group(1)}, the independent value is {value:.{digits + 2}g}"
        # the header states the printed number itself, as a whole number in its text
        assert re.search(rf"(?<![\d.]){re.escape(match.group(1))}(?![\d])", header), \
            f"{name}: the header does not state {match.group(1)}"
