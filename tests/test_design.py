"""The design command: known optima, the optimal gap, the Pareto front against an
exhaustive grid, serial = parallel, resuming, and the files.

Known optima (host-and-cosim.md section 9): a single hole for mode k belongs
where the mode's |φ| is largest among the candidates; a bouncing bed at
large Γ dissipates most (per kilogram) when its free travel is about π times
the wall's displacement amplitude X = V/ω (the bed leaves the floor, crosses
the gap and strikes the lid once each half cycle; the leading order in 1/Γ).
"""

from __future__ import annotations

import csv
import json
import math
import tomllib

import numpy as np
import pytest

from beam_host.case import Hole, default_case, load_case
from beam_host.design.search import DesignSettings, DesignSpace, evaluate_design, parse_design, \
    run_design
from beam_host.reports.design_report import write_design
from beam_host.design.optimise import Evaluation, Real, non_dominated, search
from beam_host.runtime import Runtime
from beam_host.structures.structure import assemble


def one_hole(position=0.9, **changes):
    case = default_case().with_options(backend="inprocess",
                                       holes=(Hole(position, 0.010, 0.012),))
    return case.with_options(**changes) if changes else case


def mode_shape_at(case, positions, k: int) -> np.ndarray:
    """|φ_k| of the bare beam at ``positions`` [m] (mass-normalised)."""
    bare = assemble(case, "bare")
    _, shapes = bare.natural_frequencies(k)
    out = []
    for x in positions:
        probe = assemble(case.with_options(holes=(Hole(x, 0.010, 0.012),)), "bare")
        out.append(abs(float(probe.holes[:, 0] @ shapes[:, k - 1])))
    return np.array(out)


@pytest.mark.parametrize("mode,candidates", [
    (1, [0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.98]),
    # mode 2's node is at 0.783 L; without the tip its antinode is inside
    (2, [0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55, 0.6, 0.65, 0.7]),
])
def test_one_hole_goes_where_the_mode_shape_is_largest(mode, candidates):
    case = one_hole()
    space = parse_design({"locations": candidates}, case)
    with Runtime() as runtime:
        result = run_design(case, space, DesignSettings(modes=(mode,)), evaluations=24,
                            population=8, seed=3, runtime=runtime)
    # one hole, one powder: the mass is fixed, so the front is the best location
    best = min(result.front, key=lambda ev: ev.objectives[1])
    phi = mode_shape_at(case, candidates, mode)
    expected = candidates[int(np.argmax(phi))]
    assert best.design["location_1"] == expected, \
        f"mode {mode}: design at {best.design['location_1']}, |phi| largest at {expected} " \
        f"(|phi| = {np.round(phi, 4)})"
    if mode == 1:
        assert expected == 0.98, f"mode 1's largest |phi| among {candidates} is at the tip"
    else:
        assert 0.4 <= expected <= 0.55, f"mode 2's inner antinode is near 0.47 L: {expected}"


def _gap_objective(headspace: float) -> float:
    """-(energy dissipated per cycle per kg of powder) [J/kg] of a bouncing bed
    (restitution 0) at Γ = 20, 75 Hz, with ``headspace`` [m] above it."""
    from damper_fmu.component.bed import describing_function
    from damper_fmu.component.model import DamperParameters, particle_mass

    p0 = one_hole().with_options(bed_model=1, bed_restitution=0.0).damper_parameters(0)
    packing = p0["bulk_packing"] * (1.0 - headspace / p0["hole_depth"])
    p = DamperParameters(**dict(p0, packing_ratio=packing))
    w = 2 * math.pi * GAP_FREQUENCY
    V = GAP_GAMMA * p.gravity / w
    c = -describing_function(p, V, GAP_FREQUENCY).real
    return -math.pi * c * V * V / w / particle_mass(p)


GAP_FREQUENCY, GAP_GAMMA = 75.0, 20.0
GAP_BOUNDS = (0.5e-3, 5e-3)


@pytest.mark.slow
def test_the_optimal_gap_of_a_bouncing_bed_matches_a_brute_force_grid():
    grid = np.linspace(*GAP_BOUNDS, 200)
    values = np.array([_gap_objective(s) for s in grid])
    s_grid, e_grid = grid[np.argmin(values)], -values.min()

    def evaluate(designs):
        return [Evaluation(d, (_gap_objective(d["headspace"]),), (0.0,)) for d in designs]

    archive = search([Real("headspace", *GAP_BOUNDS)], evaluate, 1, 1, evaluations=60,
                     population=10, seed=2)
    best = min(archive.evaluations, key=lambda ev: ev.objectives[0])
    s_opt, e_opt = best.design["headspace"], -best.objectives[0]
    assert abs(s_opt - s_grid) <= 0.05 * s_grid, \
        f"optimiser's headspace {1e3 * s_opt:.4f} mm, grid's {1e3 * s_grid:.4f} mm"
    assert abs(e_opt - e_grid) <= 0.01 * e_grid, \
        f"dissipation {e_opt:.6g} J/kg at the optimiser's optimum, {e_grid:.6g} on the grid"
    # the closed form's leading order: free travel = pi X (gravity is O(1/Gamma) = 5 %)
    X = GAP_GAMMA * 9.81 / (2 * math.pi * GAP_FREQUENCY) ** 2
    assert abs(s_grid / (math.pi * X) - 1.0) <= 0.1, \
        f"the best headspace {1e3 * s_grid:.3f} mm against pi X = {1e3 * math.pi * X:.3f} mm"


# the Pareto test: one hole, packing x location, modes 1 and 2, without the tip,
# so that mode 1 (at the last candidate) and mode 2 (near 0.47 L) pull apart
PARETO_LOCATIONS = [round(0.30 + 0.025 * i, 3) for i in range(20)]    # 0.30 .. 0.775
PARETO_PACKINGS = np.linspace(0.1, 0.9, 20)


def _grid_front(case, runtime):
    space = DesignSpace(holes=1, packing=(0.1, 0.9), locations=tuple(PARETO_LOCATIONS))
    settings = DesignSettings(modes=(1, 2))
    evaluations = [evaluate_design(runtime, case, space, settings,
                                   {"packing_1": float(a), "location_1": x})
                   for a in PARETO_PACKINGS for x in PARETO_LOCATIONS]
    return space, settings, non_dominated(evaluations)


@pytest.mark.slow
def test_the_front_is_within_2_percent_of_an_exhaustive_grid_in_a_quarter_of_its_cost():
    case = one_hole()
    with Runtime() as runtime:
        space, settings, grid_front = _grid_front(case, runtime)
        budget = len(PARETO_PACKINGS) * len(PARETO_LOCATIONS) // 4
        result = run_design(case, space, settings, evaluations=budget, population=20,
                            seed=1, runtime=runtime)
    assert result.evaluations <= budget, f"{result.evaluations} evaluations > {budget}"
    G = np.array([ev.objectives for ev in grid_front])
    worst = 0.0
    for ev in result.front:
        # by how much the grid point that beats this design most beats it in every
        # objective at once (multiplicative epsilon-dominance): a factor of 1.02
        # means the grid's front is nowhere more than 2 % below this design
        behind = np.max(np.min(np.log(np.array(ev.objectives) / G), axis=1))
        worst = max(worst, behind)
    assert math.exp(worst) <= 1.02, \
        f"a front design is {100 * (math.exp(worst) - 1):.2f} % behind the grid's front"
    # and it spans the grid front's masses (lightest to heaviest): NSGA-II reaches
    # a bound only as closely as its mutations do, so 95 % of the range
    masses = np.array([ev.objectives[0] for ev in result.front])
    lo, hi = G[:, 0].min(), G[:, 0].max()
    span = (min(masses.max(), hi) - max(masses.min(), lo)) / (hi - lo)
    assert span >= 0.95, \
        f"front masses {masses.min():.4g}..{masses.max():.4g} kg, grid {lo:.4g}..{hi:.4g} kg"
    assert len(result.front) >= 10, f"{len(result.front)} designs on the front"


def _small_run(case, runtime=None, archive_path=None, evaluations=16):
    space = parse_design(None, case)
    return run_design(case, space, DesignSettings(modes=(1,)), evaluations=evaluations,
                      population=8, seed=5, runtime=runtime, archive_path=archive_path)


def _front(result):
    return [(ev.design, ev.objectives) for ev in result.front]


@pytest.mark.slow
def test_a_parallel_run_gives_the_serial_front(fmu_path):
    case = default_case()                       # through the FMU, one instance per hole
    with Runtime(fmu_path) as runtime:
        serial = _small_run(case, runtime)
    assert len(serial.front) >= 3, f"{len(serial.front)} designs on the front"
    with Runtime(fmu_path, workers=2) as runtime:
        parallel = _small_run(case, runtime)
    assert _front(parallel) == _front(serial), "the 2-process front differs from the serial one"
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            Runtime(fmu_path, scheduler=cluster.scheduler_address) as runtime:
        cluster_run = _small_run(case, runtime)
    assert _front(cluster_run) == _front(serial), "the Dask front differs from the serial one"
    # the in-process cores give the FMU's numbers
    inprocess = _small_run(case.with_options(backend="inprocess"))
    assert _front(inprocess) == _front(serial), "the in-process front differs from the FMU's"


@pytest.mark.slow
def test_an_interrupted_run_resumes_from_its_evaluations(tmp_path):
    case = one_hole()
    log = tmp_path / "evaluations.jsonl"
    first = _small_run(case, archive_path=log, evaluations=16)
    assert (first.computed, first.reused) == (16, 0), (first.computed, first.reused)
    # an interruption can cut the last line
    with open(log, "a") as f:
        f.write('{"tag": "')
    resumed = _small_run(case, archive_path=log, evaluations=32)
    assert (resumed.computed, resumed.reused) == (16, 16), \
        f"resumed run computed {resumed.computed}, reused {resumed.reused}"
    straight = _small_run(case, evaluations=32)
    assert _front(resumed) == _front(straight), "the resumed front differs from a straight run"
    # another run's evaluations are not taken
    other = run_design(case, parse_design(None, case), DesignSettings(modes=(1,), force=2.0),
                       evaluations=8, population=8, seed=5, archive_path=log)
    assert other.reused == 0, f"{other.reused} evaluations of another run were reused"


def test_the_mass_budget_bounds_the_front_and_the_files_describe_it(tmp_path):
    case = default_case().with_options(backend="inprocess")
    space = parse_design({"packing": [0.1, 0.9], "shared": True}, case)
    budget = 0.03
    result = run_design(case, space, DesignSettings(modes=(1, 2), mass_budget=budget),
                        evaluations=24, population=8, seed=1)
    assert result.front and all(ev.objectives[0] <= budget for ev in result.front), \
        [ev.objectives[0] for ev in result.front]
    paths = write_design(tmp_path, result, "mode1")
    assert sorted(p.name for p in paths) == ["best.toml", "design.json", "pareto.csv",
                                             "pareto.png"], paths
    with open(tmp_path / "pareto.csv") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0])[:2] == ["packing", "added_mass"], list(rows[0])
    assert len(rows) == len(result.front), (len(rows), len(result.front))
    for row, ev in zip(rows, result.front):
        assert float(row["peak_mode2"]) == ev.objectives[2], (row, ev.objectives)
        # valid is the verdicts' and the packing's conjunction
        expected = all(v == "trusted" for v in ev.extra["verdict"]) \
            and float(row["packing"]) <= 0.64
        assert row["valid"] == str(int(expected)), (row["valid"], ev.extra)
    # best.toml: the design with the lowest mode-1 peak, a complete case frf can run
    chosen = min(result.front, key=lambda ev: ev.objectives[1])
    best = load_case(tmp_path / "best.toml")
    assert all(h.packing_ratio == chosen.design["packing"] for h in best.holes), best.holes
    info = json.loads((tmp_path / "design.json").read_text())
    assert info["picked"]["peaks"]["mode1"] == chosen.objectives[1], info["picked"]
    assert info["evaluations"]["total"] == 24 and info["seed"] == 1, info["evaluations"]
    # the reference is the case itself: packing 0.4 in every hole
    assert info["reference"]["design"] == {"packing": 0.4}, info["reference"]
    tomllib.loads((tmp_path / "best.toml").read_text())


@pytest.mark.parametrize("mode,expected", [(1, "H2"), (2, "H3")])
def test_on_an_imported_structure_the_hole_goes_to_the_named_location_of_largest_phi(
        tmp_path, mode, expected):
    from small_structures import MODAL_CASE

    (tmp_path / "shapes.csv").write_text(
        "location,mode_1,mode_2\nH1,0.1,0.2\nH2,0.4,-0.05\nH3,0.25,0.35\nA,0.3,-0.1\n"
        "B,0.5,0.4\n")
    (tmp_path / "case.toml").write_text(
        MODAL_CASE.replace("FREQS", "[10.0, 30.0]").replace("EXC", "B")
        + '\n[simulation]\nbackend = "inprocess"\n'
        + '\n[design]\nlocations = ["H1", "H2", "H3"]\n')
    from beam_host.design.search import design_space

    case = load_case(tmp_path / "case.toml")
    space = parse_design(design_space(tmp_path / "case.toml"), case)
    result = run_design(case, space, DesignSettings(modes=(mode,)), evaluations=8,
                        population=4, seed=1)
    best = min(result.front, key=lambda ev: ev.objectives[1])
    assert best.design["location_1"] == expected, \
        f"mode {mode}: the hole went to {best.design['location_1']}, |phi| is largest at " \
        f"{expected}"


def test_depth_diameter_and_powder_vary_within_their_bounds_and_best_toml_holds_them(
        tmp_path):
    from beam_host import cli
    from damper_fmu.component.model import DamperParameters, particle_mass

    case = tmp_path / "case.toml"
    case.write_text('[simulation]\nbackend = "inprocess"\n\n[design]\n'
                    'packing = [0.2, 0.6]\nshared = true\ndepth = [0.006, 0.014]\n'
                    'diameter = [0.006, 0.009]\npowders = ["tungsten", "steel"]\n')
    out = tmp_path / "out"
    status = cli.main(["design", "--case", str(case), "--modes", "1", "--evaluations", "16",
                       "--population", "8", "--pick", "lightest", "--out", str(out)])
    assert status == 0, status
    with open(out / "pareto.csv") as f:
        rows = list(csv.DictReader(f))
    assert rows, "an empty front"
    for r in rows:
        for i in range(1, 5):
            assert 0.006 <= float(r[f"depth_{i}"]) <= 0.014, r
            assert 0.006 <= float(r[f"diameter_{i}"]) <= 0.009, r
        assert 0.2 <= float(r["packing"]) <= 0.6 and r["powder"] in ("tungsten", "steel"), r
    # best.toml is the lightest design, a complete case: its powder mass is pareto.csv's
    best = load_case(out / "best.toml")
    lightest = min(rows, key=lambda r: float(r["added_mass"]))
    assert best.particle_set == lightest["powder"], (best.particle_set, lightest["powder"])
    mass = sum(particle_mass(DamperParameters(**best.damper_parameters(i)))
               for i in range(len(best.holes)))
    assert mass == pytest.approx(float(lightest["added_mass"]), rel=1e-12), \
        (mass, lightest["added_mass"])
    assert [h.depth for h in best.holes] == [float(lightest[f"depth_{i}"]) for i in
                                             range(1, 5)], best.holes
    # and frf runs it
    assert cli.main(["frf", "--case", str(out / "best.toml"), "--backend", "inprocess",
                     "--method", "hb", "--fmin", "5", "--fmax", "20",
                     "--out", str(tmp_path / "frf")]) == 0
