"""``dem --anchor``: runs of other folders at other grain sizes taken into a table
(damper_fmu.dem.anchors; damper-model.md section 10.2, "Anchors").

- an anchor at a row's own modulus is one more size of the row's extrapolation;
- one at the powder's own size and another modulus widens the row's coarse_error
  to its distance from the row;
- an anchor that is partial, made for another powder, or repeats a size of the
  table is refused in one line, before any run;
- a table rewritten without its ``pours/`` (not kept in git) keeps its pours'
  records and their cost.

Coarse grains (4, 3.5 and 3 mm, the "powder" set to 3 mm) and two cycles keep
the LAMMPS runs to seconds. The refusals need no LAMMPS.
"""

from __future__ import annotations

import csv
import json
import shutil

import numpy as np
import pytest

import damper_fmu.__main__ as cli

COMMON = ["--set", "packing_ratio=0.4", "--set", "particle_diameter=3e-3", "--fill", "height",
          "--cycles", "2", "--max-cycles", "2", "--warmup", "1", "--max-warmup", "1",
          "--steps-per-contact", "15", "--frequencies", "75", "--workers", "1"]


def _csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(line for line in f if not line.startswith("#")))


@pytest.mark.slow
def test_an_anchor_joins_the_extrapolation_at_its_modulus_and_widens_it_at_another(tmp_path,
                                                                                   dem):
    from damper_fmu.dem.stats import extrapolate

    table, same, other = tmp_path / "table", tmp_path / "same", tmp_path / "other"
    sizes = ["--grain-diameter", "4e-3,3.5e-3", "--modulus", "5e9"]
    assert cli.main(["dem", "--out", str(table), *COMMON, *sizes, "--gammas", "2,4"]) == 0
    before = {r["gamma"]: r for r in _csv(table / "table.csv")}
    assert cli.main(["dem", "--out", str(same), *COMMON, "--grain-diameter", "3e-3",
                     "--modulus", "5e9", "--gammas", "2"]) == 0
    assert cli.main(["dem", "--out", str(other), *COMMON, "--grain-diameter", "3e-3",
                     "--modulus", "2e10", "--gammas", "4"]) == 0
    first = json.loads((table / "dem.json").read_text())
    shutil.rmtree(table / "pours")          # as in a clone: pours/ is not kept in git
    assert cli.main(["dem", "--out", str(table), *COMMON, *sizes, "--gammas", "2,4",
                     "--anchor", str(same), "--anchor", str(other)]) == 0
    info = json.loads((table / "dem.json").read_text())
    assert info["runs"] == first["runs"], "the table's runs changed, or the anchors' joined them"
    assert info["pours"] == first["pours"], "the pours' records were lost with pours/"
    assert info["setup"]["anchors"] == [str(same), str(other)], info["setup"]
    after = {r["gamma"]: r for r in _csv(table / "table.csv")}
    conv = _csv(table / "convergence.csv")
    # Γ 2: three sizes at 5e9, extrapolated together to x0 = 3 mm / D
    three = sorted((r for r in conv if r["gamma"] == after["2.0"]["gamma"]
                    and float(r["modulus"]) == 5e9), key=lambda r: -float(r["grain_diameter"]))
    assert [float(r["grain_diameter"]) for r in three] == [4e-3, 3.5e-3, 3e-3], three
    D = info["setup"]["parameters"]["hole_diameter"]
    want = extrapolate([float(r["grain_diameter"]) / D for r in three],
                       [float(r["damping"]) for r in three],
                       [float(r["std_error"]) for r in three], 3e-3 / D)
    np.testing.assert_allclose(float(after["2.0"]["damping"]), max(want.value, 0.0),
                               rtol=1e-12, err_msg="Γ 2: the row is the three sizes' "
                               "extrapolation (csv round-trip: 17 digits)")
    # Γ 4: the same two sizes; the 2e10 anchor at the powder's size widens coarse_error
    anchor = _csv(other / "table.csv")[0]
    assert after["4.0"]["damping"] == before["4.0"]["damping"], (before["4.0"], after["4.0"])
    gap = abs(float(anchor["damping"]) - float(after["4.0"]["damping"]))
    assert gap > float(before["4.0"]["coarse_error"]), \
        f"the stiffer anchor ({anchor['damping']}) lies inside the row's coarse_error " \
        f"({before['4.0']['coarse_error']}): this test needs one outside it"
    np.testing.assert_allclose(float(after["4.0"]["coarse_error"]),
                               max(float(before["4.0"]["coarse_error"]), gap), rtol=1e-12,
                               err_msg="Γ 4: coarse_error is at least the anchor's distance")
    cost = next(line for line in (table / "table.csv").read_text().splitlines()
                if line.startswith("# cost:"))
    assert "s in the --anchor runs" in cost, cost
    poured = sum(q["wall_time"] for q in first["pours"])
    assert f"({poured:.0f} s pouring;" in cost, (poured, cost)


def _anchor(folder, setup, partial=False, diameter=3e-4):
    folder.mkdir()
    run = dict(frequency=75.0, velocity_amplitude=0.05, grain_diameter=diameter, seed=12345,
               modulus=5e10, damping=1.0, wall_time=10.0)
    (folder / "dem.json").write_text(json.dumps(dict(setup=setup, partial=partial,
                                                     points_done=1, points=2, runs=[run])))
    return str(folder)


def _setup(**parameters) -> dict:
    """A table's setup: 2.5 and 1.5 mm at 5e10 Pa, the default settings."""
    from damper_fmu.component.model import DamperParameters
    from damper_fmu.dem.run import DemSettings
    from damper_fmu.dem.table import _setup as setup

    return setup(DamperParameters(**parameters), DemSettings(), [2.5e-3, 1.5e-3], [5e10])


@pytest.mark.parametrize("case,needle", [
    ("missing", "no dem.json there"),
    ("partial", "its dem.json is partial (1 of 2 points); finish that run first"),
    ("packing", "was made with other parameters.packing_ratio than this table"),
    ("size", "its grain size 2.5 mm is one of the table's --grain-diameter"),
    ("twice", "given twice"),
    ("garbage", "its dem.json cannot be read (not what dem writes"),
    ("copied", "is also in --anchor"),
])
def test_a_bad_anchor_is_named_with_what_is_wrong(tmp_path, case, needle):
    from damper_fmu.dem.anchors import read_anchors
    from damper_fmu.dem.run import DemError

    folder = tmp_path / "a"
    setup = _setup(packing_ratio=0.4)
    if case != "missing":
        _anchor(folder, _setup(packing_ratio=0.57) if case == "packing" else setup,
                partial=case == "partial", diameter=2.5e-3 if case == "size" else 3e-4)
    if case == "garbage":
        (folder / "dem.json").write_text("[1, 2]")
    folders = [str(folder)] * (2 if case == "twice" else 1)
    if case == "copied":                 # one run in two folders
        shutil.copytree(folder, tmp_path / "b")
        folders = [str(tmp_path / "b"), str(folder)]
    with pytest.raises(DemError) as err:
        read_anchors(folders, setup, [2.5e-3, 1.5e-3])
    assert str(err.value).startswith(f"--anchor {str(folder)!r}") and needle in str(err.value), \
        str(err.value)


def test_a_good_anchor_is_read_by_point_and_a_soft_pour_may_differ(tmp_path):
    from damper_fmu.dem.anchors import read_anchors

    setup = _setup(packing_ratio=0.4)
    soft = json.loads(json.dumps(setup))
    soft["settings"]["pour_modulus"] = 5e7
    found = read_anchors([_anchor(tmp_path / "a", soft)], setup, [2.5e-3, 1.5e-3])
    assert found.wall_time == 10.0, found.wall_time
    assert list(found.runs) == [(75.0, 0.05)], found.runs
    assert list(found.runs[(75.0, 0.05)]) == [(3e-4, 5e10)], found.runs


def test_a_bad_anchor_ends_the_command_in_one_line_before_any_run(tmp_path, capsys):
    out = tmp_path / "o"
    code = cli.main(["dem", "--out", str(out), "--set", "packing_ratio=0.4", "--grain-diameter",
                     "2.5e-3,1.5e-3", "--modulus", "5e10", "--frequencies", "75",
                     "--gammas", "2", "--anchor", str(tmp_path / "nowhere")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2, (code, err)
    assert len(err) == 1 and "--anchor" in err[0] and "no dem.json there" in err[0], err
    assert not out.exists(), "a refused run wrote its folder"
