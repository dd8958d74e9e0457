"""The powder by DEM (LAMMPS): one grain against the bouncing bed, the restitution
of a drop, a resting bed, steady state and the walls' power from their forces
against the grains' momentum, the statistical error, a convergence run over grain
sizes, Γ-spaced points, and the dem command's table that resumes.

Tiny systems (one grain, or 11-27 coarse grains) and few cycles keep each run to
seconds. The tests skip, saying why, where no usable LAMMPS is installed
(``pip install -e ".[dem]"``, which .ci/run does).
"""

from __future__ import annotations

import csv
import json
import math
import re
import shlex
from dataclasses import replace

import numpy as np
import pytest

from damper_fmu.component.model import DamperParameters, evaluate, particle_mass

dem = pytest.importorskip("damper_fmu.dem")
try:
    dem.check_engine()
except dem.DemError as err:               # pragma: no cover - depends on the machine
    pytest.skip(f"no usable LAMMPS: {err}", allow_module_level=True)

G = 9.81


def params(**changes) -> DamperParameters:
    return DamperParameters(**changes)


@pytest.mark.slow
@pytest.mark.parametrize("gamma", [1.5, 2.0, 3.0])
def test_one_grain_without_a_lid_dissipates_as_the_bouncing_bed(gamma):
    """Two implementations of one physics: a grain on a vibrated floor (DEM,
    Hertz contacts) and the bouncing bed's rigid impacts (bed_model = 1) at the
    same restitution. At e = 0.1 the orbit is periodic (higher e can be chaotic);
    the contacts' finite duration (~1/400 of a period here) and the restitution's
    time-step error (below 2 %, next test) bound the difference at 3 %."""
    from damper_fmu.component.bed import describing_function

    e, f = 0.1, 50.0
    p = params(restitution=e, bed_restitution=e, bed_model=1, lid=0, gas_drag=0,
               particle_diameter=1e-3)
    w = 2 * math.pi * f
    V = gamma * G / w
    r = dem.run_point(p, f, V, dem.DemSettings(grains=1, cycles=8, max_cycles=8, warmup=6,
                                               lid=False))
    D = describing_function(p, V, f, steps_per_period=2048, warmup=10, periods=8)
    eta_bed = -D.real / (particle_mass(p) * w)
    eta_dem = r.damping / (r.grain_mass * w)
    assert abs(eta_dem / eta_bed - 1) <= 0.03, \
        f"Gamma {gamma}: DEM eta {eta_dem:.5f}, bouncing bed {eta_bed:.5f}"
    assert r.overlap_walls < dem.OVERLAP_LIMIT, f"overlap {r.overlap_walls:.4f} d"


@pytest.mark.parametrize("restitution", [0.1, 0.6])
def test_the_default_steps_per_contact_keep_the_restitution_asked(restitution):
    """LAMMPS's coeff_restitution damping gives e exactly in continuous time; the
    velocity-Verlet step adds an error of first order in dt (measured: 7 % at 40
    steps per contact for e = 0.1, 1.3 % at 150). The default is the fewest steps
    that keep it within 2 % at five speeds (0.05-5 m/s); checked here at two other
    speeds, and the rung below it misses 2 % somewhere."""
    p = params(restitution=restitution)
    s = dem.DemSettings(grain_diameter=1e-3)
    n = dem.steps_per_contact(p, s)
    for speed in (0.1, 1.0):
        measured = dem.drop_restitution(p, speed, s, n)
        assert abs(measured / restitution - 1) <= 0.02, \
            f"e = {restitution} at {speed} m/s, {n} steps: the grain rebounds with {measured:.5f}"
    below = dem.STEP_LADDER[dem.STEP_LADDER.index(n) - 1]
    assert any(abs(dem.drop_restitution(p, v, s, below) / restitution - 1) > 0.02
               for v in (0.05, 0.2, 0.5, 2.0, 5.0)), f"{below} steps would do too"


def test_a_bed_below_gamma_one_rests_and_dissipates_almost_nothing():
    """At Γ = 0.58 the bed moves with the walls: m_eff is its mass and c is
    below 10⁻³ of the paper model's c_eq. What it still dissipates comes from the
    contacts' elastic vibration, which falls as the modulus rises (about as
    1/E: 0.24, 0.023 and 0.0031 N·s/m at 5e7, 5e8 and 5e9 Pa at 75 Hz, Γ = 0.48),
    so the test uses 5e9 Pa."""
    p = params(packing_ratio=0.4)
    f, V = 30.0, 0.03
    r = dem.run_point(p, f, V, dem.DemSettings(grain_diameter=3e-3, modulus=5e9, cycles=3,
                                               max_cycles=3, warmup=1))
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
    s = dem.DemSettings(grain_diameter=3e-3, warmup=4, gas=0)
    bed = dem.pour(p, s)
    return {n: dem.measure_point(p, bed, f, V, replace(s, cycles=n, max_cycles=n))
            for n in (4, 16)}


def power_tolerance(r) -> float:
    """How far the walls' power from their forces (Σ F v_w) and from the grains'
    momentum (−Σ a_w P) may differ: the two sums are one integral summed by parts at
    the sample times, apart by the discrete product rule's O((ω dt)²) of the
    reactive power M V² ω, against the dissipated c V²/2: 10 (ω dt)² / η."""
    w = 2 * math.pi * r.frequency
    eta = r.damping / (r.grains * r.grain_mass * r.mass_scale * w)
    return 10 * (w * r.time_step) ** 2 / eta


def test_a_vibrated_bed_is_in_steady_state_and_its_power_balances(bouncing):
    r = bouncing[16]
    assert r.energy_dissipated > 0, r.energy_dissipated
    assert abs(r.energy_change) < 0.05 * r.energy_dissipated, \
        f"the grains' energy changed by {r.energy_change:.3g} J over the cycles, " \
        f"{r.energy_dissipated:.3g} J dissipated"
    # two independent sums: the walls' forces against the wall's velocity, and the
    # grains' momentum against the wall's acceleration
    tol = power_tolerance(r)
    assert abs(r.wall_power - r.momentum_power) <= tol * abs(r.wall_power), \
        f"walls' power {r.wall_power:.8g} W from the forces, {r.momentum_power:.8g} W " \
        f"from the momentum (tolerance {tol:.2g})"
    # and the describing function's c is the forces' power: c V^2 / 2 = <F_w v_w>
    V = r.velocity_amplitude
    np.testing.assert_allclose(r.damping * V * V / 2, r.wall_power, rtol=1e-12,
                               err_msg="c V²/2 against the walls' mean power")
    assert r.damping > 0 and not r.bed_rests, (r.damping, r.bed_rests)
    assert max(r.overlap_grains, r.overlap_walls) < dem.OVERLAP_LIMIT, \
        (r.overlap_grains, r.overlap_walls)


def test_the_statistical_error_shrinks_with_more_cycles(bouncing):
    short, long = bouncing[4].std_error, bouncing[16].std_error
    assert long < short, f"std error {short:.4g} over 4 cycles, {long:.4g} over 16"


@pytest.mark.slow
def test_the_dem_command_writes_a_table_and_resumes(tmp_path):
    import damper_fmu.__main__ as cli
    from damper_fmu.dem.table import CONVERGENCE_COLUMNS, TABLE_COLUMNS

    common = ["dem", "--out", str(tmp_path), "--set", "packing_ratio=0.4",
              "--grain-diameter", "4e-3", "--cycles", "2", "--max-cycles", "2", "--warmup",
              "1", "--frequencies", "75"]
    assert cli.main(common + ["--amplitudes", "0.01,0.05"]) == 0
    text = (tmp_path / "table.csv").read_text()
    made_by = text.splitlines()[0]
    assert made_by == "# made by: python -m damper_fmu " + shlex.join(
        common + ["--amplitudes", "0.01,0.05"]), made_by
    first = list(csv.reader(line for line in text.splitlines() if not line.startswith("#")))
    assert first[0] == list(TABLE_COLUMNS), first[0]
    assert len(first) == 3, first
    # one size: not converged, coarse_error blank
    assert [row[7] for row in first[1:]] == ["", ""], first
    assert cli.main(common + ["--amplitudes", "0.01,0.05,0.1"]) == 0
    with open(tmp_path / "table.csv") as f:
        second = list(csv.reader(line for line in f if not line.startswith("#")))
    assert second[1:3] == first[1:3], "the points done were changed"
    assert len(second) == 4, second
    with open(tmp_path / "convergence.csv") as f:
        conv = list(csv.reader(line for line in f if not line.startswith("#")))
    assert conv[0] == list(CONVERGENCE_COLUMNS) and len(conv) == 4, conv
    # the table is read by the FMU's reader, header comments and all
    from damper_fmu.component.table import read_table
    assert read_table(tmp_path / "table.csv").amplitudes(75.0) == (0.01, 0.05, 0.1)
    # more points with other settings would mix two setups in one table: refused
    before = (tmp_path / "table.csv").read_text()
    assert cli.main(common[:-2] + ["--modulus", "1e8", "--frequencies", "75",
                                   "--amplitudes", "0.2"]) == 2
    assert (tmp_path / "table.csv").read_text() == before, "a refused run changed the table"
    info = json.loads((tmp_path / "dem.json").read_text())
    # every run's details, the two of the first run kept as they were
    assert [d["velocity_amplitude"] for d in info["runs"]] == [0.01, 0.05, 0.1], info["runs"]
    assert info["engine"].startswith("LAMMPS"), info["engine"]
    assert len(info["pours"]) == 1, "one pour for every point of the size"
    assert (tmp_path / "dem.png").stat().st_size > 0


@pytest.mark.slow
def test_a_convergence_run_extrapolates_to_the_powder_with_its_coarse_error(tmp_path):
    """Three sizes of one point: a convergence.csv row per size and a table row
    extrapolated to the powder's 0.3 mm, with coarse_error > 0 and not below a
    quarter of the last refinement's change (the coarse grains of the test keep it
    to seconds; the rig's run is in docs/validation.md). Each size is poured once
    for both of its points."""
    import damper_fmu.__main__ as cli

    out = tmp_path / "conv"
    assert cli.main(["dem", "--out", str(out), "--set", "packing_ratio=0.4",
                     "--grain-diameter", "4e-3,3.5e-3,3e-3", "--fill", "height", "--cycles",
                     "4", "--max-cycles", "4", "--warmup", "1", "--frequencies", "75",
                     "--gammas", "2,4"]) == 0
    with open(out / "convergence.csv") as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    with open(out / "table.csv") as f:
        table = list(csv.DictReader(line for line in f if not line.startswith("#")))
    assert len(rows) == 6 and len(table) == 2, (rows, table)
    for point in table:
        sizes = sorted((r for r in rows if r["velocity_amplitude"] == point["velocity_amplitude"]),
                       key=lambda r: -float(r["grain_diameter"]))
        assert [float(r["grain_diameter"]) for r in sizes] == [4e-3, 3.5e-3, 3e-3], sizes
        last = abs(float(sizes[-1]["damping"]) - float(sizes[-2]["damping"]))
        coarse = float(point["coarse_error"])
        assert float(point["damping"]) > 0, point
        assert coarse > 0 and coarse >= last / 4, (coarse, last)
        # the Γ-spaced point: V = Γ g / ω at its frequency
        np.testing.assert_allclose(float(point["gamma"]) * G / (2 * math.pi * 75.0),
                                   float(point["velocity_amplitude"]), rtol=1e-15,
                                   err_msg="the point's V from its Γ")
    info = json.loads((out / "dem.json").read_text())
    assert len(info["pours"]) == 3 and len(info["runs"]) == 6, (info["pours"], len(info["runs"]))
    assert (out / "convergence.png").stat().st_size > 0


def test_two_pours_put_their_spread_into_the_error():
    """--pours 2: the point's std_error holds the two pours' spread (it is at least
    their difference over 2)."""
    p = params(packing_ratio=0.4)
    s = dem.DemSettings(grain_diameter=3e-3, cycles=4, max_cycles=4, warmup=1, pours=2,
                        gas=0)
    r = dem.run_point(p, 75.0, 3.0 * G / (2 * math.pi * 75.0), s)
    a, b = r.pour_damping
    assert r.pours == 2 and a != b, r.pour_damping
    assert r.std_error >= abs(a - b) / 2, (r.std_error, a, b)
    se = np.array(r.pour_std_error)
    np.testing.assert_allclose(r.std_error, math.sqrt((np.mean(se ** 2) + np.var([a, b], ddof=1))
                                                      / 2), rtol=1e-12,
                               err_msg="std_error² = (mean of the pours' errors² + their "
                               "variance) / 2")
    np.testing.assert_allclose(r.damping, (a + b) / 2, rtol=1e-15, err_msg="the pours' mean")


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
    unsteady = replace(good, energy_change=0.06 * good.energy_dissipated)
    assert len(unsteady.problems()) == 1 and "not steady" in unsteady.problems()[0], \
        unsteady.problems()
    drifting = replace(good, drifting=True, drift=0.3, converged=False)
    assert drifting.problems() == [f"c drifts by 30 % over the last {good.cycles} cycles at "
                                   f"the cap of {good.cycles}: more --max-cycles"], \
        drifting.problems()
    unsure = replace(good, converged=False)
    assert len(unsure.problems()) == 1 and "above the 2 % asked" in unsure.problems()[0], \
        unsure.problems()
    missed = replace(good, momentum_power=1.05 * good.wall_power)
    assert len(missed.problems()) == 1 and "the grains' momentum" in missed.problems()[0], \
        missed.problems()


@pytest.mark.slow
def test_the_points_on_a_dask_cluster_and_on_two_processes_equal_the_serial_ones(tmp_path):
    """Every point is an independent LAMMPS run: the table is the same wherever the
    points run (serial, --workers 2, --scheduler)."""
    import damper_fmu.__main__ as cli

    distributed = pytest.importorskip("dask.distributed")
    common = ["dem", "--set", "packing_ratio=0.4", "--grain-diameter", "4e-3", "--cycles",
              "2", "--max-cycles", "3", "--warmup", "1", "--frequencies", "75",
              "--amplitudes", "0.02,0.08"]
    assert cli.main(common + ["--out", str(tmp_path / "serial")]) == 0
    assert cli.main(common + ["--out", str(tmp_path / "pool"), "--workers", "2"]) == 0
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        assert cli.main(common + ["--out", str(tmp_path / "dask"), "--scheduler",
                                  cluster.scheduler_address]) == 0
    # all but the "# made by" line, which names each run's own command, and the
    # "# cost" line, its own run times
    tables = {name: [line for line in (tmp_path / name / "table.csv").read_text().splitlines()
                     if not line.startswith(("# made by", "# cost"))]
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
                     "--warmup", "1", "--frequencies", "75", "--amplitudes", "0.1",
                     "--workers", "1"])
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
    by the mass removed), so the walls' power from their forces still equals that
    from the grains' momentum, scaled alike."""
    from damper_fmu.component.model import bed_height

    p = DamperParameters(packing_ratio=0.57)
    # the error asked is loose: the fill, not the precision, is tested here
    s = dem.DemSettings(grain_diameter=4e-3, modulus=2e9, cycles=8, max_cycles=8, warmup=3,
                        steps_per_contact=40, fill="height", gas=0, rel_error=0.5)
    r = dem.run_point(p, 75.0, 0.1, s)
    poured = dem.grain_count(p, 4e-3)
    assert 1 <= r.grains < poured, (r.grains, poured)
    assert r.mass_scale == poured / r.grains, (r.mass_scale, poured, r.grains)
    # the trimmed bed: no grain centre above the real bed's height minus d/2 at the cut
    assert r.bed_height <= bed_height(p) + 1e-9, (r.bed_height, bed_height(p))
    assert r.headspace > 0 and not r.problems(), (r.headspace, r.problems())
    tol = power_tolerance(r)
    assert abs(r.wall_power - r.momentum_power) <= tol * abs(r.wall_power), \
        f"walls' power {r.wall_power:.8g} W from the forces, {r.momentum_power:.8g} W " \
        f"from the momentum (tolerance {tol:.2g})"
    with pytest.raises(dem.DemError, match="fill = 'volume'"):
        dem.DemSettings(fill="volume")


@pytest.mark.parametrize("argv,code,needle", [
    (["--grain-diameter", "1e-6"], 2, "grain_diameter = 1e-06: 720000000000 grains in the "
     "hole; at most 200000"),
    (["--grain-diameter", "6e-3"], 2, "grain_diameter = 0.006: below half the hole's"),
    (["--rel-error", "1.5"], 2, "--rel-error = '1.5': a number between 0 and 1"),
    pytest.param(["--scheduler", "tcp://127.0.0.1:9"], 3, "--scheduler tcp://127.0.0.1:9: "
                 "no Dask scheduler answers there", marks=pytest.mark.slow),  # its 10 s timeout
])
def test_bad_dem_inputs_end_in_one_line_before_any_run(tmp_path, capsys, argv, code, needle):
    import damper_fmu.__main__ as cli

    out = tmp_path / "o"
    try:
        got = cli.main(["dem", "--out", str(out), "--frequencies", "75", "--gammas", "2"] + argv)
    except SystemExit as stop:                 # argparse's own refusals
        got = stop.code
    assert got == code, got
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err
    assert not out.exists(), "a refused run wrote its folder"


@pytest.mark.slow
def test_the_gas_lowers_the_dems_damping_at_lift_off_as_it_lowers_the_beds():
    """The rig's hole and powder at 11.64 Hz, 0.2 m/s (Γ 1.5), with and without the
    porous piston (damper-model.md section 11): the gas holds the bed back as it
    lifts off, so it flies less high and strikes softer. The bouncing bed's c
    falls by 23 %; the DEM's (3 mm grains, the gas with the powder's own d) must
    fall too, by more than twice its statistical error (measured: 0.109 -> 0.086,
    21 %; docs/validation.md)."""
    from damper_fmu.component.bed import describing_function

    c, err = {}, {}
    for gas in (0, 1):
        p = DamperParameters(packing_ratio=0.4, gas_drag=gas)
        s = dem.DemSettings(grain_diameter=3e-3, fill="height", modulus=5e9, cycles=8,
                            max_cycles=16, rel_error=0.03, gas=gas)
        r = dem.run_point(p, 11.64, 0.2, s)
        c[gas], err[gas] = r.damping, r.std_error
        assert (r.gas_power > 0) == bool(gas), (gas, r.gas_power)
    bed = {gas: -describing_function(DamperParameters(packing_ratio=0.4, gas_drag=gas,
                                                      bed_model=1), 0.2, 11.64,
                                     warmup=20, periods=20).real for gas in (0, 1)}
    assert bed[1] < bed[0], f"the bed: {bed}"
    assert c[0] - c[1] > 2 * math.hypot(err[0], err[1]), \
        f"the DEM's c with gas {c[1]:.4g} ± {err[1]:.2g}, without {c[0]:.4g} ± {err[0]:.2g}"
