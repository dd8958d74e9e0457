"""The powder by DEM (LAMMPS): one grain against the bouncing bed, the restitution
of a drop, a resting bed, steady state and the power balance, the statistical
error, and the dem command's table that resumes.

Tiny systems (one grain, or 11-27 coarse grains) and few cycles keep each run to
seconds. The tests skip, saying why, where LAMMPS is not installed
(``pip install -e ".[dem]"``, which .ci/run does).
"""

from __future__ import annotations

import csv
import json
import math
import re
import shlex

import pytest

from damper_fmu.model import DamperParameters, evaluate, particle_mass

dem = pytest.importorskip("damper_fmu.dem")
try:
    dem.find_lammps()
except dem.DemError as err:               # pragma: no cover - depends on the machine
    pytest.skip(f"LAMMPS is not installed: {err}", allow_module_level=True)

G = 9.81


def params(**changes) -> DamperParameters:
    return DamperParameters(**changes)


@pytest.mark.parametrize("gamma", [1.5, 2.0, 3.0])
def test_one_grain_without_a_lid_dissipates_as_the_bouncing_bed(gamma):
    """Two implementations of one physics: a grain on a vibrated floor (DEM,
    Hertz contacts) and the bouncing bed's rigid impacts (bed_model = 1) at the
    same restitution. At e = 0.1 the orbit is periodic (higher e can be chaotic);
    the contacts' finite duration (~1/400 of a period here) and the restitution's
    time-step error (below 2 %, next test) bound the difference at 3 %."""
    from damper_fmu.bed import describing_function

    e, f = 0.1, 50.0
    p = params(restitution=e, bed_restitution=e, bed_model=1, lid=0,
               particle_diameter=1e-3)
    w = 2 * math.pi * f
    V = gamma * G / w
    r = dem.run_point(p, f, V, dem.DemSettings(grains=1, cycles=8, warmup=6, lid=False))
    D = describing_function(p, V, f, steps_per_period=2048, warmup=10, periods=8)
    eta_bed = -D.real / (particle_mass(p) * w)
    eta_dem = r.damping / (r.grain_mass * w)
    assert abs(eta_dem / eta_bed - 1) <= 0.03, \
        f"Gamma {gamma}: DEM eta {eta_dem:.5f}, bouncing bed {eta_bed:.5f}"
    assert r.overlap_walls < dem.OVERLAP_LIMIT, f"overlap {r.overlap_walls:.4f} d"


@pytest.mark.parametrize("restitution", [0.1, 0.6])
def test_a_grain_dropped_on_the_floor_rebounds_with_the_restitution_asked(restitution):
    """LAMMPS's coeff_restitution damping gives e exactly in continuous time; the
    velocity-Verlet step adds an error of first order in dt (measured: 7 % at 40
    steps per contact for e = 0.1, 1.3 % at 150, the default)."""
    p = params(restitution=restitution)
    for speed in (0.1, 1.0):
        measured = dem.drop_restitution(p, speed)
        assert abs(measured / restitution - 1) <= 0.02, \
            f"e = {restitution} at {speed} m/s: the grain rebounds with {measured:.5f}"


def test_a_bed_below_gamma_one_rests_and_dissipates_almost_nothing():
    """At Γ = 0.58 the bed moves with the walls: m_eff is its mass and c is
    below 10⁻³ of the paper model's c_eq. What it still dissipates comes from the
    contacts' elastic vibration, which falls as the modulus rises (about as
    1/E: 0.24, 0.023 and 0.0031 N·s/m at 5e7, 5e8 and 5e9 Pa at 75 Hz, Γ = 0.48),
    so the test uses 5e9 Pa."""
    p = params(packing_ratio=0.4)
    f, V = 30.0, 0.03
    r = dem.run_point(p, f, V, dem.DemSettings(grain_diameter=3e-3, modulus=5e9, cycles=3,
                                               warmup=1))
    assert r.gamma < 0.8, r.gamma
    c_paper = evaluate(p, V, f).total
    assert abs(r.damping) < 1e-3 * c_paper, \
        f"c = {r.damping:.3g} N s/m at Gamma {r.gamma:.2f}; the paper's c_eq {c_paper:.3g}"
    mass = r.grains * r.grain_mass
    assert abs(r.added_mass / mass - 1) < 0.01, \
        f"m_eff {r.added_mass:.5g} kg, the grains {mass:.5g} kg"
    assert r.bed_rests, "the bed did not rest"


@pytest.fixture(scope="module")
def bouncing():
    """27 coarse grains at Γ = 3, 75 Hz: 4 and 16 measured cycles."""
    p = params(packing_ratio=0.4)
    f = 75.0
    V = 3.0 * G / (2 * math.pi * f)
    return {n: dem.run_point(p, f, V, dem.DemSettings(grain_diameter=3e-3, cycles=n,
                                                      warmup=4)) for n in (4, 16)}


def test_a_vibrated_bed_is_in_steady_state_and_its_power_balances(bouncing):
    r = bouncing[16]
    assert r.energy_dissipated > 0, r.energy_dissipated
    assert abs(r.energy_change) < 0.05 * r.energy_dissipated, \
        f"the grains' energy changed by {r.energy_change:.3g} J over the cycles, " \
        f"{r.energy_dissipated:.3g} J dissipated"
    # c V^2 / 2 from the describing function = the walls' mean power into the grains
    V = r.velocity_amplitude
    assert abs(r.damping * V * V / 2 - r.wall_power) <= 0.01 * abs(r.wall_power), \
        f"c V^2/2 = {r.damping * V * V / 2:.6g} W, wall power {r.wall_power:.6g} W"
    assert r.damping > 0 and not r.bed_rests, (r.damping, r.bed_rests)
    assert max(r.overlap_grains, r.overlap_walls) < dem.OVERLAP_LIMIT, \
        (r.overlap_grains, r.overlap_walls)


def test_the_statistical_error_shrinks_with_more_cycles(bouncing):
    short, long = bouncing[4].std_error, bouncing[16].std_error
    assert long < short, f"std error {short:.4g} over 4 cycles, {long:.4g} over 16"


def test_the_dem_command_writes_a_table_and_resumes(tmp_path):
    import damper_fmu.__main__ as cli

    common = ["dem", "--out", str(tmp_path), "--set", "packing_ratio=0.4",
              "--grain-diameter", "4e-3", "--cycles", "2", "--warmup", "1",
              "--frequencies", "75"]
    assert cli.main(common + ["--amplitudes", "0.01,0.05"]) == 0
    text = (tmp_path / "table.csv").read_text()
    made_by = text.splitlines()[0]
    assert made_by == "# made by: python -m damper_fmu " + shlex.join(
        common + ["--amplitudes", "0.01,0.05"]), made_by
    first = list(csv.reader(line for line in text.splitlines() if not line.startswith("#")))
    assert first[0] == list(dem.TABLE_COLUMNS), first[0]
    assert len(first) == 3, first
    assert cli.main(common + ["--amplitudes", "0.01,0.05,0.1"]) == 0
    with open(tmp_path / "table.csv") as f:
        second = list(csv.reader(line for line in f if not line.startswith("#")))
    assert second[1:3] == first[1:3], "the points done were changed"
    assert len(second) == 4, second
    # the table is read by the FMU's reader, header comments and all
    from damper_fmu.table import read_table
    assert read_table(tmp_path / "table.csv").amplitudes == (0.01, 0.05, 0.1)
    # more points with other settings would mix two setups in one table: refused
    before = (tmp_path / "table.csv").read_text()
    assert cli.main(common[:-2] + ["--modulus", "1e8", "--frequencies", "75",
                                   "--amplitudes", "0.2"]) == 2
    assert (tmp_path / "table.csv").read_text() == before, "a refused run changed the table"
    info = json.loads((tmp_path / "dem.json").read_text())
    # every point's details, the two of the first run kept
    assert info["reused"] == 2 and len(info["points"]) == 3, \
        (info["reused"], len(info["points"]))
    assert [d["velocity_amplitude"] for d in info["points"]] == [0.01, 0.05, 0.1]
    assert info["engine"].startswith("LAMMPS"), info["engine"]
    assert (tmp_path / "dem.png").stat().st_size > 0


def test_a_doubtful_point_says_why(bouncing):
    """Overlaps of 2 % of d or more, or an energy change of 5 % or more of the
    energy dissipated, are named (the dem command prints them as warnings)."""
    from dataclasses import replace

    good = bouncing[16]
    assert good.problems() == [], good.problems()
    soft = replace(good, overlap_walls=0.031)
    assert soft.problems() == ["overlap 3.1 % of d >= 2 %: raise --modulus"], soft.problems()
    pressed = replace(good, headspace=-3e-4)
    assert pressed.problems() == [
        "the poured bed stood 0.30 mm above the hole's depth and the lid pressed it down: use "
        "a smaller --grain-diameter or a lower packing_ratio"], pressed.problems()
    drifting = replace(good, energy_change=0.06 * good.energy_dissipated)
    assert len(drifting.problems()) == 1 and "not steady" in drifting.problems()[0], \
        drifting.problems()


def test_the_points_on_a_dask_cluster_and_on_two_processes_equal_the_serial_ones(tmp_path):
    """Every point is an independent LAMMPS run: the table is the same wherever the
    points run (serial, --workers 2, --scheduler)."""
    import damper_fmu.__main__ as cli

    distributed = pytest.importorskip("dask.distributed")
    common = ["dem", "--set", "packing_ratio=0.4", "--grain-diameter", "4e-3", "--cycles",
              "2", "--warmup", "1", "--frequencies", "75", "--amplitudes", "0.02,0.08"]
    assert cli.main(common + ["--out", str(tmp_path / "serial")]) == 0
    assert cli.main(common + ["--out", str(tmp_path / "pool"), "--workers", "2"]) == 0
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        assert cli.main(common + ["--out", str(tmp_path / "dask"), "--scheduler",
                                  cluster.scheduler_address]) == 0
    # all but the "# made by" line, which names each run's own command
    tables = {name: [line for line in (tmp_path / name / "table.csv").read_text().splitlines()
                     if not line.startswith("# made by")]
              for name in ("serial", "pool", "dask")}
    assert tables["pool"] == tables["serial"], "the 2-process table differs from the serial"
    assert tables["dask"] == tables["serial"], "the Dask table differs from the serial"
    assert len([r for r in tables["serial"] if not r.startswith("#")]) == 3, tables["serial"]


def test_grains_that_do_not_fit_under_the_lid_are_named(tmp_path, capsys):
    """Coarse grains pack looser in a narrow hole: at a high packing the poured
    bed can stand above the hole's depth, and the lid would cut through it. The
    error says so, with the bed's height, instead of LAMMPS's "Lost atoms"."""
    import damper_fmu.__main__ as cli

    code = cli.main(["dem", "--out", str(tmp_path / "t"), "--set", "packing_ratio=0.57",
                     "--grain-diameter", "4e-3", "--modulus", "2e9", "--cycles", "2",
                     "--warmup", "1", "--frequencies", "75", "--amplitudes", "0.1"])
    assert code == 2, code
    said = capsys.readouterr().err.strip()
    assert re.fullmatch(r"python -m damper_fmu dem: error: the poured bed of 16 grains of 4 mm "
                        r"reaches (\d+\.\d+) mm, above the hole's depth 12 mm: at "
                        r"packing_ratio = 0.57 they do not fit under the lid .*", said), said
    top = float(re.search(r"reaches (\S+) mm", said).group(1))
    # 16 spheres of 4 mm, 0.57 of the hole's volume: above 12 mm at any bulk fraction < 0.57
    assert 12.0 < top < 12.0 * 0.57 / 0.30, f"the bed's top {top} mm"
    assert not (tmp_path / "t" / "table.csv").exists(), "a table from a failed point"


def test_fill_height_keeps_the_real_bed_and_scales_the_forces_by_the_mass():
    """--fill height: the grains that do not fit are poured, those above the real
    powder's bed height removed; the describing function is the powder's (scaled
    by the mass removed), so c V^2/2 still equals the walls' power, scaled alike."""
    from damper_fmu.model import bed_height

    p = DamperParameters(packing_ratio=0.57)
    s = dem.DemSettings(grain_diameter=4e-3, modulus=2e9, cycles=2, warmup=1,
                        steps_per_contact=40, fill="height")
    r = dem.run_point(p, 75.0, 0.1, s)
    poured = dem.grain_count(p, 4e-3)
    assert 1 <= r.grains < poured, (r.grains, poured)
    assert r.mass_scale == poured / r.grains, (r.mass_scale, poured, r.grains)
    # the trimmed bed: no grain centre above the real bed's height minus d/2 at the cut
    assert r.bed_height <= bed_height(p) + 1e-9, (r.bed_height, bed_height(p))
    assert r.headspace > 0 and not r.problems(), (r.headspace, r.problems())
    V = r.velocity_amplitude
    assert abs(r.damping * V * V / 2 - r.wall_power) <= 0.01 * abs(r.wall_power), \
        f"c V^2/2 = {r.damping * V * V / 2:.6g} W, wall power {r.wall_power:.6g} W"
    with pytest.raises(dem.DemError, match="fill = 'volume'"):
        dem.DemSettings(fill="volume")
