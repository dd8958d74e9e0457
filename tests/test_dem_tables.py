"""The shipped DEM tables and the verdict they earn (damper-model.md section 10.1).

- the default rig's tables cover its four modes (≤ 11 to ≥ 415 Hz), dense at
  lift-off (at least 3 rows with 0.8 ≤ Γ ≤ 3 at every frequency), extrapolated
  in grain size with a coarse_error on every row;
- the DEM's verdict on a peak: "reference" inside the table with a total error
  below 3 dB of effect, "extrapolated" outside it, "not converged" with a
  larger or unknown error;
- a table used for another packing than its setup header's is refused, one
  line naming the field and both values.
"""

from __future__ import annotations

import csv
import math
import subprocess
import sys

import numpy as np
import pytest

from beam_host.case import default_case
from beam_host.dampers.dem_tables import matching_table, shipped_tables
from beam_host.experiments.reading import DEM_AGREEMENT_DB, dem_reason, dem_verdict, \
    verdict_sentence
from damper_fmu.component import read_table
from damper_fmu.component.table import parse_table


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(line for line in fh if not line.startswith("#")))


@pytest.mark.parametrize("name", ["default-rig-p0.40", "default-rig-p0.57"])
def test_a_shipped_table_covers_the_rigs_modes_dense_at_lift_off(name):
    path = next(p for p in shipped_tables() if p.parent.name == name)
    table = read_table(path)
    assert table.frequencies[0] <= 11.0 and table.frequencies[-1] >= 415.0, \
        f"{name}: {table.frequencies} Hz does not span the rig's modes (12-413 Hz)"
    rows = _rows(path)
    assert "coarse_error" in rows[0], f"{name}: no coarse_error column"
    for f in table.frequencies:
        mine = [r for r in rows if float(r["frequency"]) == f]
        lift_off = [r for r in mine if 0.8 <= float(r["gamma"]) <= 3.0]
        assert len(lift_off) >= 3, f"{name}, {f} Hz: {len(lift_off)} rows with 0.8 <= Γ <= 3"
        for r in mine:
            assert r["coarse_error"] != "" and float(r["coarse_error"]) >= 0.0, \
                f"{name}, {f} Hz, Γ {r['gamma']}: coarse_error {r['coarse_error']!r}"
    setup = table.setup
    assert len(setup["grain_diameters"]) >= 2, f"{name}: one grain size, not converged"



@pytest.mark.parametrize("name", ["default-rig-p0.40", "default-rig-p0.57"])
def test_a_shipped_table_is_converged_in_its_contacts(name):
    """Round 5 (damper-model.md section 10.2): every row at 75 Hz and above ran the
    modulus ladder (its modulus_error known) up to the powder's own modulus; no
    resting row (Γ < 1) holds more than η = 0.1, the bed's own dissipation at rest
    being its contacts' vibration, small at the real stiffness; and no row whose
    runs stayed unsteady at the warm-up cap is the reference."""
    from damper_fmu.component import DamperParameters, particle_mass

    path = next(p for p in shipped_tables() if p.parent.name == name)
    table = read_table(path)
    assert table.setup["moduli"][-1] == table.setup["parameters"]["particle_modulus"], \
        f"{name}: the ladder ends at {table.setup['moduli'][-1]:g} Pa"
    m_p = particle_mass(DamperParameters(**table.setup["parameters"]))
    for r in _rows(path):
        f, gamma, c = float(r["frequency"]), float(r["gamma"]), float(r["damping"])
        where = f"{name}, {f:g} Hz, Γ {gamma:.2g}"
        if f >= 75.0:
            assert r["modulus_error"] != "", f"{where}: modulus_error unknown"
        if gamma < 1.0:
            eta = c / (m_p * 2 * math.pi * f)
            assert eta <= 0.1, f"{where}: η_bed = {eta:.3f} at rest"
        if r["steady"] == "0":
            assert dem_verdict(table, gamma, f) == "not converged", \
                f"{where}: an unsteady row is {dem_verdict(table, gamma, f)!r}"


def _table(coarse: float | None, modulus: float | None = 0.0, steady: int | None = None):
    """c = 0.1 N s/m at 10 and 100 Hz over Γ 0.5-5; std_error 0.002; the optional
    columns coarse_error, modulus_error, steady where given."""
    extra = {"coarse_error": coarse, "modulus_error": modulus, "steady": steady}
    extra = {k: x for k, x in extra.items() if x is not None}
    lines = [",".join(["frequency", "velocity_amplitude", "damping", "added_mass",
                       "std_error", *extra])]
    for f in (10.0, 100.0):
        for gamma in (0.5, 1.0, 2.0, 5.0):
            v = gamma * 9.81 / (2 * math.pi * f)
            lines.append(",".join([f"{f},{v},0.1,0.006,0.002", *map(str, extra.values())]))
    return parse_table("\n".join(lines) + "\n", "hand-made")


def test_the_dem_is_the_reference_only_inside_its_table_with_a_small_error():
    # 3 dB of effect: a total error of 10^(3/20) - 1 = 41 % of c
    limit = 0.1 * (10 ** (DEM_AGREEMENT_DB / 20) - 1) - 0.002
    small, large = _table(0.5 * limit), _table(1.01 * limit)
    assert dem_verdict(small, 1.5, 30.0) == "reference"
    assert dem_verdict(small, 8.0, 30.0) == "extrapolated", "Γ above the table's"
    assert dem_verdict(small, 1.5, 200.0) == "extrapolated", "f above the table's"
    assert dem_verdict(large, 1.5, 30.0) == "not converged", "the error is too large"
    assert dem_verdict(_table(None), 1.5, 30.0) == "not converged", "no coarse_error"
    # round 5: the modulus error counts as well, and so does the steady state
    assert dem_verdict(_table(0.5 * limit, None), 1.5, 30.0) == "not converged", \
        "no modulus_error: the modulus is not converged"
    assert dem_reason(_table(0.5 * limit, None), 1.5, 30.0) == "modulus error unknown"
    split = _table(0.5 * limit, 0.6 * limit)
    assert dem_verdict(split, 1.5, 30.0) == "not converged", \
        "each error below the bound, their sum above it"
    assert dem_reason(split, 1.5, 30.0).startswith("modulus error 24 % of c"), \
        dem_reason(split, 1.5, 30.0)
    assert dem_verdict(_table(0.5 * limit, 0.0, steady=0), 1.5, 30.0) == "not converged", \
        "an unsteady row is never the reference"
    assert dem_verdict(_table(0.5 * limit, 0.0, steady=1), 1.5, 30.0) == "reference"
    zero = parse_table("frequency,velocity_amplitude,damping,added_mass,std_error,coarse_error,"
                       "modulus_error\n30,0.05,0,0.006,0.002,0.3,0\n30,0.5,0,0.006,0.002,0.3,0\n",
                       "hand-made")
    assert dem_reason(zero, 1.5, 30.0).startswith("c is 0 within its errors"), \
        dem_reason(zero, 1.5, 30.0)
    text = verdict_sentence(2, ["reference", "extrapolated", "not converged", "reference"])
    assert "reference at 2 of 4" in text and "1 extrapolated" in text \
        and "1 not converged" in text, text


def test_a_table_made_for_another_packing_is_refused(tmp_path):
    table = matching_table(default_case())
    assert table.parent.name == "default-rig-p0.40", table
    done = subprocess.run([sys.executable, "-m", "beam_host", "modes", "--bed-model", "2",
                           "--table", str(table), "--packing", "0.57", "--backend",
                           "inprocess"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 2, (done.returncode, done.stdout, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert "packing_ratio" in lines[0] and "0.57" in lines[0] and "0.4" in lines[0], lines[0]


def test_the_report_says_how_a_table_was_made_from_its_setup():
    """The report's line on the DEM table names its filling, grain sizes and moduli as
    its setup header records them, and says nothing it does not record."""
    from beam_host.experiments.reading import FILLING_WORDS, table_making

    path = next(p for p in shipped_tables() if p.parent.name == "default-rig-p0.40")
    setup = read_table(path).setup
    text = table_making(setup)
    assert text.startswith(FILLING_WORDS[setup["settings"]["filling"]]), text
    assert "grains of 2.5, 1.5 mm, extrapolated" in text, text
    assert "contact moduli 5e+09, 5e+10, 4.1e+11 Pa (per point" in text, text
    one = {"grain_diameters": [0.002], "moduli": [2e9], "settings": {"filling": "settled"}}
    assert table_making(one) == (FILLING_WORDS["settled"]
                                 + "; grains of 2 mm; contact moduli 2e+09 Pa"), table_making(one)
    assert table_making(None) == table_making({}) == "", "a table without a setup header"
    anchored = dict(one, anchors=["beam_host/data/dem/anchors/p0.40-real-size"])
    assert table_making(anchored) == table_making(one) + (
        "; with the runs of p0.40-real-size at other grain sizes (anchors)"), table_making(anchored)


def test_the_filling_check_compares_both_fillings_at_one_grain_size():
    """The 0.57 table's companion is the settled folder; at one of its points the
    ratio is the settled row's c over the poured 2.5 mm run's at the row's modulus,
    read straight from the CSV files (the interpolation at a grid point is exact
    but for round-off: rtol 1e-12). The 0.40 table has no companion, and the
    report says so instead of a ratio."""
    from beam_host.dampers.dem_tables import SHIPPED
    from beam_host.experiments.filling import companion, filling_check, filling_sentence

    poured = SHIPPED / "default-rig-p0.57" / "table.csv"
    assert companion(read_table(poured), poured) == \
        SHIPPED / "anchors" / "p0.57-settled" / "table.csv", "the 0.57 table's companion"
    p40 = SHIPPED / "default-rig-p0.40" / "table.csv"
    assert companion(read_table(p40), p40) is None, "a 0.40 companion"
    check = filling_check(read_table(poured), poured)
    assert (check.filling, check.other_filling, check.diameter) == ("poured", "settled", 2.5e-3)
    settled = {(r["frequency"], r["gamma"]): r for r in _rows(check.source)}
    chosen = {(r["frequency"], r["gamma"]): r["modulus"] for r in _rows(poured)}
    runs = [r for r in _rows(poured.parent / "convergence.csv")
            if float(r["grain_diameter"]) == 2.5e-3
            and r["modulus"] == chosen[(r["frequency"], r["gamma"])]]
    checked = 0
    for r in runs:
        if (r["frequency"], r["gamma"]) in settled and float(r["damping"]) > 0:
            want = float(settled[(r["frequency"], r["gamma"])]["damping"]) / float(r["damping"])
            got = check.ratio(float(r["gamma"]), float(r["frequency"]))
            np.testing.assert_allclose(got, want, rtol=1e-12, err_msg=f"at {r['frequency']} "
                                       f"Hz, Γ {r['gamma']}: settled over poured at 2.5 mm")
            checked += 1
    assert checked >= 20, f"only {checked} points in common"
    rows = [dict(mode=3, point="P6", model="DEM table", gamma=3.0, frequency_loaded=210.0),
            dict(mode=3, point="P6", model="paper's model", gamma=3.0, frequency_loaded=210.0)]
    text = filling_sentence(rows, check)
    k = check.ratio(3.0, 210.0)
    assert f"mode 3 at P6 (Γ 3, 210 Hz) ×{k:.2f}" in text and text.count("×") == 1, text
    # between two of the poured table's frequencies, at the one both tables ran
    assert check.nearest(11.76) == 11.0 and check.nearest(300.0) == 415.0, \
        (check.nearest(11.76), check.nearest(300.0))
    assert check.ratio(3.0, 11.76) == check.ratio(3.0, 11.0), "not at the common 11 Hz"
    assert "not varied" in filling_sentence(rows, None), filling_sentence(rows, None)


def test_a_partial_table_beside_the_shipped_ones_is_no_companion(tmp_path, monkeypatch):
    """A dem run still writing into a shipped folder leaves a table marked partial:
    the report's search for the other filling passes over it, and the run whose
    table it would have been goes on without the sentence's ratios."""
    import shutil

    from beam_host.dampers.dem_tables import SHIPPED
    from beam_host.experiments import filling

    for name in ("default-rig-p0.57", "anchors/p0.57-settled"):
        shutil.copytree(SHIPPED / name, tmp_path / name)
    monkeypatch.setattr(filling, "SHIPPED", tmp_path)
    poured = tmp_path / "default-rig-p0.57" / "table.csv"
    settled = tmp_path / "anchors" / "p0.57-settled" / "table.csv"
    assert filling.companion(read_table(poured), poured) == settled, "the copy's companion"
    text = settled.read_text()
    settled.write_text(text.replace("# cost:", "# partial: 3 of 24 points\n# cost:", 1))
    assert filling.companion(read_table(poured), poured) is None, \
        "a partial table was taken for the companion"
