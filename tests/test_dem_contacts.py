"""The DEM converged in its contacts (damper-model.md section 10.2): the bed's
contact resonance against its closed-form scaling, the modulus ladder's choice,
the ladder through the ``dem`` command, warm-up until steady, the filling as a
setting, and a table of an earlier round resumed.

The LAMMPS runs use 11-27 coarse grains and a few cycles (seconds each); they
skip, saying why, where no usable LAMMPS is installed.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import asdict, replace

import numpy as np
import pytest

from damper_fmu.component.model import DamperParameters
from damper_fmu.dem.stats import choose_modulus

G = 9.81


def test_the_contact_resonance_goes_as_the_cube_root_of_the_modulus():
    """f_c = √(M/ρ_b)/(4H), M = 2 E*^(2/3) (3P/16)^(1/3), P ∝ H: so f_c ∝ E^(1/3)
    and ∝ H^(-5/6) (the bed's height goes with the packing at a fixed φ_b);
    round-off only (a few ulps through the powers)."""
    from damper_fmu.dem import contact_resonance

    p = DamperParameters(packing_ratio=0.4)
    ratio = contact_resonance(p, 8e9, 0.3) / contact_resonance(p, 1e9, 0.3)
    np.testing.assert_allclose(ratio, 2.0, rtol=1e-13, err_msg="f_c(8E)/f_c(E) = 8^(1/3)")
    shorter = DamperParameters(packing_ratio=0.2)        # bed heights 4 and 8 mm
    ratio = contact_resonance(p, 5e9, 0.3) / contact_resonance(shorter, 5e9, 0.3)
    np.testing.assert_allclose(ratio, 2.0 ** (-5.0 / 6.0), rtol=1e-13,
                               err_msg="f_c of a bed twice as tall: 2^(-5/6)")
    # the default rig at 5 GPa: its bed's resonance is 3x the rig's mode 4
    f_c = contact_resonance(p, 5e9, p.particle_poisson)
    assert 1000.0 < f_c < 1500.0, f"f_c = {f_c:.0f} Hz at 5 GPa, packing 0.40"


@pytest.mark.parametrize("values,errors,index,error,converged", [
    # converging: the softest within 3 % (+ noise) of both stiffer ones
    ([1.20, 1.02, 1.00], [0.0, 0.0, 0.0], 1, 0.02, True),
    # not converged below the real one: the real modulus itself, no modulus error
    ([3.0, 2.3, 2.1], [0.05, 0.04, 0.04], 2, 0.0, True),
    # agreeing within the noise (a difference the statistics cannot resolve)
    ([1.06, 1.00, 1.01], [0.05, 0.05, 0.05], 0, 0.06, True),
    # the stiffest agrees with the softest but not with the middle one: not the softest
    ([1.00, 1.30, 1.00], [0.0, 0.0, 0.0], 2, 0.0, True),
])
def test_the_ladder_takes_the_softest_modulus_that_agrees_with_every_stiffer_one(
        values, errors, index, error, converged):
    moduli = [5e9, 5e10, 4.1e11]
    got = choose_modulus(moduli, values, errors, floor=0.0, rel_error=0.03, real=4.1e11)
    assert (got.index, got.modulus, got.converged) == (index, moduli[index], converged), got
    np.testing.assert_allclose(got.modulus_error, error, rtol=1e-12, atol=1e-15,
                               err_msg="the largest difference to a stiffer modulus")


def test_a_ladder_that_stops_short_of_the_real_modulus_adds_its_last_step():
    got = choose_modulus([5e9, 5e10], [3.0, 2.3], [0.0, 0.0], 0.0, 0.03, real=4.1e11)
    assert (got.index, got.converged) == (1, False), got
    np.testing.assert_allclose(got.modulus_error, 0.7, rtol=1e-12,
                               err_msg="the stiffest's distance to the real one, unmeasured, "
                               "taken as the last step's change")
    got = choose_modulus([5e9, 5e10], [1.0, 1.01], [0.0, 0.0], 0.0, 0.03, real=4.1e11)
    assert (got.index, got.converged) == (0, True), got
    np.testing.assert_allclose(got.modulus_error, 0.02, rtol=1e-9,
                               err_msg="the step, once to the stiffer and once beyond it")
    with pytest.raises(ValueError, match="ascending"):
        choose_modulus([5e10, 5e9], [1.0, 1.0], [0.0, 0.0], 0.0, 0.03, real=4.1e11)


def test_a_table_of_an_earlier_round_keeps_its_steady_runs_at_its_modulus(tmp_path):
    """A dem.json from before the ladder (its runs carry no modulus, its setup one
    settings.modulus, no particle_modulus) is resumed: its steady runs are runs of
    the ladder's rung at that modulus; an unsteady one is run again."""
    from damper_fmu.dem import DemSettings
    from damper_fmu.dem.files import previous_runs
    from damper_fmu.dem.point import DemPoint
    from damper_fmu.dem.table import _setup

    p = DamperParameters(packing_ratio=0.4)
    s = DemSettings(modulus=5e9, fill="height", steps_per_contact=15, gas=1)
    new = _setup(p, s, [2.5e-3, 1.5e-3], [5e9, 5e10])
    old = json.loads(json.dumps(new))
    del old["moduli"]
    for key in ("filling", "max_warmup", "pour_modulus"):
        old["settings"].pop(key)
    for key in ("particle_modulus", "particle_poisson"):
        old["parameters"].pop(key)
    old["settings"]["modulus"] = 5e9
    base = DemPoint(frequency=75.0, velocity_amplitude=0.03, gamma=1.44, damping=0.7,
                    added_mass=0.005, energy_per_cycle=1e-5, std_error=0.01, bed_rests=False,
                    grains=33, grain_diameter=2.5e-3, grain_mass=1.4e-4, bed_height=8e-3,
                    bulk_packing=0.5, headspace=4e-3, overlap_grains=1e-4, overlap_walls=1e-4,
                    wall_power=3e-4, momentum_power=3e-4, gas_power=1e-5, energy_change=1e-7,
                    energy_dissipated=1e-4, cycles=8)
    steady = dict(asdict(base), seed=12345)
    unsteady = dict(asdict(replace(base, velocity_amplitude=0.05, energy_change=2e-5)),
                    seed=12345)
    for r in (steady, unsteady):
        r.pop("modulus"), r.pop("warmup_cycles")
    (tmp_path / "dem.json").write_text(json.dumps(dict(setup=old, runs=[steady, unsteady])))
    runs = previous_runs(tmp_path / "dem.json", new)
    assert list(runs) == [(75.0, 0.03, 2.5e-3, 12345, 5e9)], list(runs)
    other = json.loads(json.dumps(old))
    other["settings"]["rel_error"] = 0.5
    (tmp_path / "dem.json").write_text(json.dumps(dict(setup=other, runs=[steady])))
    assert previous_runs(tmp_path / "dem.json", new) == {}, "other settings: not its runs"


# ---- LAMMPS runs ---------------------------------------------------------------------

# (the ``dem`` fixture, in conftest.py, skips them without a usable LAMMPS)


@pytest.mark.slow
def test_a_point_not_steady_is_warmed_up_until_it_is(dem):
    """Started with no warm-up (the drive switched on at once), a bed near lift-off
    is not steady over its first cycles; with a warm-up cap it counts them as
    warm-up and measures again until steady; at a cap of 0 it is flagged."""
    p = DamperParameters(packing_ratio=0.4)
    s = dem.DemSettings(grain_diameter=3e-3, warmup=0, cycles=2, max_cycles=2, gas=0,
                        max_warmup=0)
    bed = dem.pour(p, s)
    f = 75.0
    v = 1.1 * G / (2 * math.pi * f)
    capped = dem.measure_point(p, bed, f, v, s)
    assert not capped.steady and capped.warmup_cycles == 0, \
        (capped.unsteadiness, capped.warmup_cycles)
    assert any(x.startswith("not steady after 0 warm-up cycles") for x in capped.problems()), \
        capped.problems()
    warmed = dem.measure_point(p, bed, f, v, replace(s, max_warmup=12))
    assert warmed.steady or warmed.warmup_cycles + warmed.cycles > 12, \
        (warmed.unsteadiness, warmed.warmup_cycles)
    assert warmed.warmup_cycles >= 2 and warmed.warmup_cycles % 2 == 0, \
        f"the measured cycles become warm-up two at a time: {warmed.warmup_cycles}"
    per_cycle = round(1.0 / (f * warmed.time_step))
    assert warmed.steps == (warmed.warmup_cycles + warmed.cycles) * per_cycle, \
        (warmed.steps, warmed.warmup_cycles, warmed.cycles, per_cycle)


@pytest.mark.slow
def test_the_modulus_ladder_runs_where_the_contacts_come_near_the_drive(dem, tmp_path):
    """--modulus 2e9,2e10: at 75 Hz (the bed's contact resonance at 2 GPa is 12x f)
    the coarsest size runs at both and the finer one at the chosen modulus; at
    15 Hz (62x f) both sizes run at the softest alone, and modulus_error is blank.
    The table's modulus and modulus_error are choose_modulus's from the coarse
    rows, exactly."""
    import damper_fmu.__main__ as cli
    from damper_fmu.component.table import read_table
    from damper_fmu.dem.table import LADDER_RATIO, ladder_runs

    p = DamperParameters(packing_ratio=0.4)
    assert ladder_runs(p, 75.0, [2e9, 2e10]) and not ladder_runs(p, 15.0, [2e9, 2e10]), \
        f"the ladder's rule at {LADDER_RATIO} f"
    out = tmp_path / "ladder"
    assert cli.main(["dem", "--out", str(out), "--set", "packing_ratio=0.4", "--set",
                     "gas_drag=0", "--grain-diameter", "4e-3,3.5e-3", "--fill", "height",
                     "--modulus", "2e9,2e10", "--cycles", "4", "--max-cycles", "4",
                     "--warmup", "1", "--max-warmup", "9", "--frequencies", "15,75",
                     "--gammas", "3", "--workers", "2"]) == 0
    with open(out / "convergence.csv") as fh:
        conv = list(csv.DictReader(line for line in fh if not line.startswith("#")))
    with open(out / "table.csv") as fh:
        table = {float(r["frequency"]): r for r in
                 csv.DictReader(line for line in fh if not line.startswith("#"))}
    runs = {(float(r["frequency"]), float(r["grain_diameter"]), float(r["modulus"])): r
            for r in conv}
    chosen = float(table[75.0]["modulus"])
    assert set(runs) == {(15.0, 4e-3, 2e9), (15.0, 3.5e-3, 2e9), (75.0, 4e-3, 2e9),
                         (75.0, 4e-3, 2e10), (75.0, 3.5e-3, chosen)}, sorted(runs)
    coarse = [runs[(75.0, 4e-3, e)] for e in (2e9, 2e10)]
    want = choose_modulus([2e9, 2e10], [float(r["damping"]) for r in coarse],
                          [float(r["std_error"]) for r in coarse],
                          _floor(p, 75.0), 0.02,
                          p.particle_modulus)
    assert chosen == want.modulus, (chosen, want)
    np.testing.assert_allclose(float(table[75.0]["modulus_error"]), want.modulus_error,
                               rtol=1e-12, err_msg="modulus_error: choose_modulus's")
    assert table[15.0]["modulus_error"] == "" and float(table[15.0]["modulus"]) == 2e9, \
        table[15.0]
    read = read_table(out / "table.csv")
    v75 = float(table[75.0]["velocity_amplitude"])
    parts = read.error_parts(v75, 75.0)
    np.testing.assert_allclose(parts["modulus"], want.modulus_error / float(
        table[75.0]["damping"]), rtol=1e-12, err_msg="the reader's modulus error over c")
    setup = read.setup
    assert setup["moduli"] == [2e9, 2e10] and setup["settings"]["filling"] == "poured", setup


def _floor(p: DamperParameters, f: float) -> float:
    from damper_fmu.component.model import particle_mass
    from damper_fmu.dem.point import ETA_FLOOR

    return ETA_FLOOR * particle_mass(p) * 2 * math.pi * f


@pytest.mark.slow
def test_the_filling_is_a_setting_recorded_in_the_table(dem, tmp_path):
    """--filling settled pours the grains without friction (then every point runs
    with it); the setup records it, and a rerun with the other filling into the same
    folder is refused."""
    import damper_fmu.__main__ as cli

    out = tmp_path / "settled"
    common = ["dem", "--out", str(out), "--set", "packing_ratio=0.4", "--set", "gas_drag=0",
              "--grain-diameter", "4e-3", "--cycles", "2", "--max-cycles", "2", "--warmup",
              "1", "--frequencies", "75", "--gammas", "3", "--workers", "1"]
    assert cli.main(common + ["--filling", "settled"]) == 0
    head = (out / "table.csv").read_text().splitlines()
    setup = json.loads(next(x for x in head if x.startswith("# setup: "))[len("# setup: "):])
    assert setup["settings"]["filling"] == "settled", setup["settings"]
    script = _pour_script_of(dem, "settled")
    assert "mindlin NULL 1.0 0.0" in script and "mindlin NULL 1.0 0.3" not in script, \
        "the settled pour runs without friction"
    assert cli.main(common) == 2, "a poured rerun into a settled table"


def _pour_script_of(dem, filling: str) -> str:
    from damper_fmu.dem import script as dem_script

    seen = []
    real = dem_script.pour_script

    def spy(*args, **kwargs):
        seen.append(real(*args, **kwargs))
        return seen[-1]

    from damper_fmu.dem import run as dem_run

    original = dem_run.pour_script
    dem_run.pour_script = spy
    try:
        dem.pour(DamperParameters(packing_ratio=0.4),
                 dem.DemSettings(grain_diameter=4e-3, filling=filling, gas=0))
    finally:
        dem_run.pour_script = original
    return seen[-1]


@pytest.mark.slow
def test_a_large_bed_starts_on_a_lattice_packed_to_its_height(dem, monkeypatch):
    """Beds above LATTICE_GRAINS start on a jittered simple cubic lattice (O(n), a
    short fall) instead of random places in a tall column (O(n²)): lowered here to
    pour 90 grains of 2 mm both ways. Both keep every grain, no two overlap by
    more than the 2 % allowed, and they settle to the same bed height within two
    grain diameters (a bed of 5 grains across: the wall orders it)."""
    from damper_fmu.dem import run as dem_run, script as dem_script

    p = DamperParameters(packing_ratio=0.4)
    s = dem.DemSettings(grain_diameter=2e-3, gas=0)
    column = dem_script.lattice_column(90, 2e-3, 5e-3)
    assert column < 0.5 * dem_run._column(p, 90, 2e-3), "the lattice's column is the shorter"
    random_start = dem.pour(p, s)
    monkeypatch.setattr(dem_run, "LATTICE_GRAINS", 10)
    lattice_start = dem.pour(p, s)
    assert random_start.grains == lattice_start.grains == 90, \
        (random_start.grains, lattice_start.grains)
    assert abs(lattice_start.bed_height - random_start.bed_height) < 2 * 2e-3, \
        (lattice_start.bed_height, random_start.bed_height)
    r = dem.measure_point(p, lattice_start, 75.0, 3.0 * G / (2 * math.pi * 75.0),
                          replace(s, cycles=2, max_cycles=2, warmup=1))
    assert max(r.overlap_grains, r.overlap_walls) < dem.OVERLAP_LIMIT, \
        (r.overlap_grains, r.overlap_walls)



def _stiffened(dem, p, s, folder):
    """The bed, and the grains' kinetic energy [J] printed while it was stiffened."""
    bed = dem.pour(p, s, keep=folder)
    rows = [line.split() for line in (folder / "stiffen.log").read_text().splitlines()]
    ke = [float(r[2]) for r in rows if len(r) == 4 and r[0].isdigit()]
    return bed, np.array(ke)


@pytest.mark.slow
def test_a_bed_poured_soft_is_stiffened_a_modulus_at_a_time(dem, tmp_path, monkeypatch):
    """A bed settled at E₀ holds overlaps δ₀ ∝ E₀^(-2/3); switched to E₁ at once they
    store E₁/E₀ times its elastic energy U₀ and throw the bed up. In stages of 10x
    the first releases 9 U₀ and the next 9 U₀ 10^(-2/3): against (E₁/E₀ − 1) U₀ =
    99 U₀ at once (90 grains of 2 mm, 10 MPa to 1 GPa), 11x less. The kinetic
    share of a release need not be the same each time: the test asks for the
    peak kinetic energy at once to be over 11/2 times the staged one's, and the
    staged bed to end the lower by as much (the one thrown up is still moving)."""
    from damper_fmu.dem import run as dem_run

    p = DamperParameters(packing_ratio=0.4)
    s = dem.DemSettings(grain_diameter=2e-3, gas=0, modulus=1e9, pour_modulus=1e7,
                        steps_per_contact=15)
    staged, ke_staged = _stiffened(dem, p, s, tmp_path / "staged")
    assert staged.modulus == 1e9, f"the bed is settled at {staged.modulus} Pa, not 1e9"
    assert (tmp_path / "staged" / "stiffen.in").read_text().count("pair_coeff") == 2, \
        "10 MPa to 1 GPa in two stages of 10x"
    monkeypatch.setattr(dem_run, "STIFFEN_FACTOR", 1e9)           # one stage
    at_once, ke_at_once = _stiffened(dem, p, s, tmp_path / "at-once")
    assert (tmp_path / "at-once" / "stiffen.in").read_text().count("pair_coeff") == 1
    assert ke_at_once.max() > 5.5 * ke_staged.max(), \
        f"peak kinetic energy {ke_at_once.max():.3g} J at once, {ke_staged.max():.3g} J staged"
    assert ke_at_once[-1] > 5.5 * ke_staged[-1], \
        f"at the end: {ke_at_once[-1]:.3g} J at once, {ke_staged[-1]:.3g} J staged"
    assert at_once.grains == staged.grains, (at_once.grains, staged.grains)
    assert staged.wall_time > 0 and staged.bed_height < p.hole_depth, staged


@pytest.mark.slow
def test_a_soft_pour_kept_from_an_earlier_round_is_stiffened_not_poured_again(dem, tmp_path):
    """A pour saved before pours recorded their modulus, in a table poured soft
    (--pour-modulus), was settled at that modulus: the rerun stiffens it (its
    recorded wall time grows from the one kept) and records the modulus reached."""
    import damper_fmu.__main__ as cli
    from damper_fmu.dem.files import save_pour

    p = DamperParameters(packing_ratio=0.4, gas_drag=0)
    out = tmp_path / "resumed"
    soft = replace(dem.pour(p, dem.DemSettings(grain_diameter=2e-3, gas=0, modulus=1e7,
                                               steps_per_contact=15)), wall_time=1000.0)
    save_pour(out, soft)
    meta = out / "pours" / "d0.002-seed12345.json"
    info = json.loads(meta.read_text())
    del info["modulus"]                                  # as an earlier round wrote it
    meta.write_text(json.dumps(info))
    assert cli.main(["dem", "--out", str(out), "--set", "packing_ratio=0.4", "--set",
                     "gas_drag=0", "--grain-diameter", "2e-3", "--modulus", "1e9",
                     "--pour-modulus", "1e7", "--steps-per-contact", "15", "--cycles", "2",
                     "--max-cycles", "2", "--warmup", "1", "--max-warmup", "2",
                     "--frequencies", "75", "--gammas", "3", "--workers", "1"]) == 0
    kept = json.loads(meta.read_text())
    assert kept["modulus"] == 1e9, kept
    assert kept["wall_time"] > 1000.0, f"re-poured: wall time {kept['wall_time']} s"
    assert kept["grains"] == soft.grains and kept["sha256"] != info["sha256"], kept


@pytest.mark.slow
def test_a_second_grain_size_added_to_a_table_keeps_the_first_sizes_runs(dem, tmp_path):
    """docs/validation.md, 'What to run for your own hole': a coarse table first, then
    a second size into the same --out. The first size's run is kept (the same
    details, wall time included), the new size runs, and the table becomes the
    extrapolation, with a coarse_error."""
    import damper_fmu.__main__ as cli

    out = tmp_path / "grown"
    common = ["dem", "--out", str(out), "--set", "packing_ratio=0.4", "--set", "gas_drag=0",
              "--cycles", "2", "--max-cycles", "2", "--warmup", "1", "--max-warmup", "2",
              "--frequencies", "75", "--gammas", "3", "--workers", "1", "--fill", "height"]
    assert cli.main(common + ["--grain-diameter", "4e-3"]) == 0
    first = json.loads((out / "dem.json").read_text())["runs"]
    assert cli.main(common + ["--grain-diameter", "4e-3,3.5e-3"]) == 0
    runs = json.loads((out / "dem.json").read_text())["runs"]
    assert len(first) == 1 and first[0] in runs, "the 4 mm run is kept as it was"
    assert sorted(r["grain_diameter"] for r in runs) == [3.5e-3, 4e-3], runs
    with open(out / "table.csv") as fh:
        row = next(csv.DictReader(line for line in fh if not line.startswith("#")))
    assert row["coarse_error"] != "", row


@pytest.mark.slow
def test_a_ladders_stiffer_rung_starts_from_its_bed_stiffened_in_stages(dem):
    """A point at a modulus above its bed's (a ladder's stiffer rung, 1e7 → 1e9 Pa)
    first brings the bed there in stages (damper_fmu.dem.run.stiffen), not at
    once: its c is that of the same point driven from the bed stiffened
    beforehand, to round-off (serial LAMMPS repeats itself bit for bit), and it
    says so (start "stiffened"); a bed already at the point's modulus is
    "settled"."""
    p = DamperParameters(packing_ratio=0.4, gas_drag=0)
    soft = dem.DemSettings(grain_diameter=4e-3, gas=0, modulus=1e7, steps_per_contact=15,
                           cycles=2, max_cycles=2, warmup=1, max_warmup=1)
    stiff = replace(soft, modulus=1e9)
    bed = dem.pour(p, soft)
    v = 3.0 * G / (2 * math.pi * 75.0)
    rung = dem.measure_point(p, bed, 75.0, v, stiff)
    from damper_fmu.dem.run import stiffen

    before = dem.measure_point(p, stiffen(p, stiff, bed), 75.0, v, stiff)
    assert (rung.start, before.start) == ("stiffened", "settled"), (rung.start, before.start)
    np.testing.assert_allclose(rung.damping, before.damping, rtol=1e-12,
                               err_msg="the rung's c against the point from the stiffened bed")
