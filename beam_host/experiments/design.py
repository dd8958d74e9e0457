"""Design the damper: which layout to drill for a mass budget (host-and-cosim.md, 9).

A design sets, within the bounds of the case file's ``[design]`` table,

- each hole's packing ratio (``packing``) or its headspace above the bed
  (``headspace``, the packing then follows: α_p = φ_b (1 - s/h)), per hole or
  one for every hole (``shared = true``);
- each hole's depth and diameter (``depth``, ``diameter``; built-in beam only);
- each hole's location out of named candidates (``locations``: positions [m]
  on the beam, location names of an imported structure);
- the powder, out of the case's particle sets (``powders``).

Without a ``[design]`` table every hole's packing varies in 0.1–0.9. The
prediction uses the case's damper model (``[damper] bed_model``, or
``--bed-model``; 2 with a describing-function table, ``--table``).

The objectives, all minimised, are the refined resonance peak |H| of each
target mode at the excitation point, at the user's force (the damping
depends on amplitude), from harmonic balance through the dampers, and the
added mass Σ m_p. Designs heavier than the mass budget, or whose holes
overlap, are infeasible. Every design is flagged where it leaves the
model's validity (:func:`beam_host.experiments.reading.verdict` at each peak, and a
packing above random close packing). The search is NSGA-II
(:mod:`beam_host.experiments.optimise`); the answer is the Pareto front of every
feasible evaluation.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from damper_fmu.model import RANDOM_CLOSE_PACKING, particle_mass

from beam_host.case import Case, case_to_toml
from beam_host.errors import CaseError, InputError, no_extra
from beam_host.experiments.optimise import Archive, Choice, Evaluation, Real, non_dominated, search

__all__ = ["DesignSpace", "DesignSettings", "DesignResult", "parse_design", "design_space",
           "added_mass", "lightest_mass", "check_design", "evaluate_case", "evaluate_design",
           "run_design", "pick", "check_pick", "PICKS", "DEFAULT_PACKING"]

#: Without a [design] table: every hole's packing in this range.
DEFAULT_PACKING = (0.1, 0.9)
#: Frequencies of the harmonic-balance sweep over a mode's window before the
#: peak is refined (the studies use 200; at the default rig's packings 0.1–0.9,
#: under both models, 21 already gives the same refined peaks to 4 digits).
SWEEP_POINTS = 31
#: An infeasible design's objectives (pymoo needs finite numbers; feasibility
#: comes first in its ranking, so these are never compared with real ones).
_UNEVALUATED = 1e30
KEYS = ("packing", "headspace", "shared", "depth", "diameter", "locations", "powders")


@dataclass(frozen=True)
class DesignSpace:
    """The design variables and their bounds (validated against the case)."""

    holes: int
    packing: tuple | None = None       # (low, high) [-]
    headspace: tuple | None = None     # (low, high) [m]
    shared: bool = False
    depth: tuple | None = None         # (low, high) [m]
    diameter: tuple | None = None      # (low, high) [m]
    locations: tuple | None = None     # candidates: positions [m] or names
    powders: tuple | None = None       # particle-set names

    def _per_hole(self, name: str) -> list:
        return [name] if self.shared else [f"{name}_{i + 1}" for i in range(self.holes)]

    @property
    def variables(self) -> list:
        """The optimiser's variables (:mod:`beam_host.experiments.optimise`), in pareto.csv's order."""
        out = []
        for name in ("packing", "headspace"):
            bounds = getattr(self, name)
            if bounds is not None:
                out += [Real(n, *bounds) for n in self._per_hole(name)]
        for name in ("depth", "diameter"):
            bounds = getattr(self, name)
            if bounds is not None:
                out += [Real(f"{name}_{i + 1}", *bounds) for i in range(self.holes)]
        if self.locations is not None:
            out += [Choice(f"location_{i + 1}", self.locations) for i in range(self.holes)]
        if self.powders is not None:
            out.append(Choice("powder", self.powders))
        return out

    @property
    def names(self) -> list:
        return [v.name for v in self.variables]

    def _value(self, design: dict, name: str, i: int):
        return design[name] if self.shared else design[f"{name}_{i + 1}"]

    def apply(self, case: Case, design: dict) -> Case:
        """The case with ``design``'s values (raises CaseError where they do not fit)."""
        holes = []
        changes = {}
        if self.powders is not None:
            changes["particle_set"] = design["powder"]
        for i, h in enumerate(case.holes):
            if self.depth is not None:
                h = replace(h, depth=design[f"depth_{i + 1}"])
            if self.diameter is not None:
                h = replace(h, diameter=design[f"diameter_{i + 1}"])
            if self.locations is not None:
                where = design[f"location_{i + 1}"]
                h = replace(h, location=where) if case.imported else replace(h, position=where)
            if self.packing is not None:
                h = replace(h, packing_ratio=self._value(design, "packing", i))
            if self.headspace is not None:
                h = replace(h, packing_ratio=packing_for_headspace(
                    case, self._value(design, "headspace", i), h.depth))
            holes.append(h)
        return case.with_options(holes=tuple(holes), **changes)

    def design_of(self, case: Case) -> dict:
        """The design values that describe ``case`` itself (the reference layout)."""
        out = {}
        for i, h in enumerate(case.holes):
            p = case.dampers[i]
            if self.packing is not None:
                out["packing" if self.shared else f"packing_{i + 1}"] = case.hole_packing(i)
            if self.headspace is not None:
                from damper_fmu.model import headspace

                out["headspace" if self.shared else f"headspace_{i + 1}"] = headspace(p)
            if self.depth is not None:
                out[f"depth_{i + 1}"] = h.depth
            if self.diameter is not None:
                out[f"diameter_{i + 1}"] = h.diameter
            if self.locations is not None:
                out[f"location_{i + 1}"] = h.location if case.imported else h.position
        if self.powders is not None:
            out["powder"] = case.particle_set
        return out

    def to_table(self) -> dict:
        """The space as a [design] table (design.json)."""
        return {k: (list(v) if isinstance(v, tuple) else v)
                for k, v in (("packing", self.packing), ("headspace", self.headspace),
                             ("shared", self.shared), ("depth", self.depth),
                             ("diameter", self.diameter), ("locations", self.locations),
                             ("powders", self.powders)) if v is not None}


@dataclass(frozen=True)
class DesignSettings:
    """What a design is judged by: the target ``modes`` (1-based), the ``force``
    amplitude [N] at the case's excitation point, the ``mass_budget`` [kg] (None:
    no limit), and the sweep points per mode before a peak is refined."""

    modes: tuple = (1,)
    force: float = 1.0
    mass_budget: float | None = None
    sweep_points: int = SWEEP_POINTS


# ---------------------------------------------------------------------------
# The [design] table
# ---------------------------------------------------------------------------

def _bounds(table: dict, key: str, low: float, high: float, allowed: str,
            closed_low: bool = False) -> tuple | None:
    if key not in table:
        return None
    value = table[key]
    name = f"design.{key}"
    if not (isinstance(value, list) and len(value) == 2
            and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                    and math.isfinite(x) for x in value)):
        raise CaseError(name, value, f"[low, high] with {allowed}")
    lo, hi = float(value[0]), float(value[1])
    above = lo >= low if closed_low else lo > low
    if not (above and hi < high and lo < hi):
        raise CaseError(name, value, f"[low, high] with {allowed}")
    return lo, hi


def parse_design(table: dict | None, case: Case) -> DesignSpace:
    """The design space of a ``[design]`` table, checked against ``case``; a bad
    key or bound raises CaseError naming ``design.<key>``, its value and what is
    allowed.

    Parameters
    ----------
    table : dict or None
        The ``[design]`` table (:func:`design_space` reads it from a case file);
        None: every hole's packing in 0.1–0.9 [-].
    case : Case
        The case designed: its holes, beam (for the depth and diameter limits
        [m]) and particle sets.
    """
    n = len(case.holes)
    if not table:
        return DesignSpace(holes=n, packing=DEFAULT_PACKING)
    no_extra(table, "design", KEYS)
    if "packing" in table and "headspace" in table:
        raise CaseError("design.headspace", table["headspace"],
                        "not with design.packing (the headspace sets the packing)")
    shared = table.get("shared", False)
    if not isinstance(shared, bool):
        raise CaseError("design.shared", shared, "true (one packing or headspace for every "
                        "hole) or false (one per hole)")
    packing = _bounds(table, "packing", 0.0, 1.0, "0 < low < high < 1 (the packing ratio)")
    if case.imported and ("depth" in table or "diameter" in table):
        key = "depth" if "depth" in table else "diameter"
        raise CaseError(f"design.{key}", table[key], "not for an imported structure: the "
                        "holes' drilled volume is part of the imported model")
    t, w = case.beam.thickness, case.beam.width
    depth = _bounds(table, "depth", 0.0, t, f"0 < low < high < beam.thickness = {t:g} m")
    diameter = _bounds(table, "diameter", 0.0, w, f"0 < low < high < beam.width = {w:g} m")
    shallowest = depth[0] if depth else min(h.depth for h in case.holes)
    headspace = _bounds(table, "headspace", 0.0, shallowest,
                        f"0 <= low < high < the shallowest hole's depth = {shallowest:g} m",
                        closed_low=True)
    space = DesignSpace(holes=n, packing=packing, headspace=headspace, shared=shared,
                        depth=depth, diameter=diameter,
                        locations=_locations(table, case), powders=_powders(table, case))
    if not space.variables:
        raise CaseError("design", table, f"at least one of {', '.join(KEYS[:2] + KEYS[3:])}")
    return space


def _locations(table: dict, case: Case) -> tuple | None:
    if "locations" not in table:
        return None
    value = table["locations"]
    name, n = "design.locations", len(case.holes)
    if case.imported:
        known = case.structure.location_names
        ok = isinstance(value, list) and all(isinstance(x, str) and x in known for x in value)
        allowed = f"location names of {case.structure.locations_file}"
    else:
        L = case.beam.length
        ok = isinstance(value, list) and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and 0 < x <= L
            for x in value)
        allowed = f"positions 0 < x <= beam.length = {L:g} m"
    if not ok or len(set(value)) != len(value) or len(value) < n:
        raise CaseError(name, value, f"{n} or more distinct {allowed} (one per hole)")
    return tuple(value if case.imported else (float(x) for x in value))


def _powders(table: dict, case: Case) -> tuple | None:
    if "powders" not in table:
        return None
    value = table["powders"]
    if not (isinstance(value, list) and value and len(set(value)) == len(value)
            and all(isinstance(x, str) and x in case.particle_sets for x in value)):
        raise CaseError("design.powders", value, "distinct particle sets of the case "
                        f"({', '.join(case.particle_sets)})")
    return tuple(value)


def design_space(path) -> dict | None:
    """The ``[design]`` table of a case file (None without a file or a table)."""
    if path is None:
        return None
    from beam_host.case import read_toml

    return read_toml(path).get("design")


def packing_for_headspace(case: Case, headspace: float, depth: float) -> float:
    """The packing ratio that leaves ``headspace`` [m] above the bed in a hole of
    ``depth`` [m]: the fill 1 - s/h, times φ_b where the packing is a solid
    fraction (damper-model.md section 9)."""
    free = 1.0 - headspace / depth
    return free if case.damper["packing_definition"] == 1 else case.damper["bulk_packing"] * free


# ---------------------------------------------------------------------------
# Mass and validity
# ---------------------------------------------------------------------------

def added_mass(case: Case) -> float:
    """Σ m_p [kg], the powder of every hole (eq 21)."""
    return float(sum(particle_mass(p) for p in case.dampers))


def lightest_mass(case: Case, space: DesignSpace) -> float:
    """The lightest added mass [kg] the bounds allow: m_p rises with the packing,
    the depth, the diameter and the density and falls with the headspace, so it
    is each bound's light end and the lightest powder, in every hole."""
    powders = space.powders or (case.particle_set,)
    lightest = min(powders, key=lambda s: case.particle_sets[s]["particle_density"])
    total = 0.0
    for i, h in enumerate(case.holes):
        depth = space.depth[0] if space.depth else h.depth
        d = space.diameter[0] if space.diameter else h.diameter
        packing = space.packing[0] if space.packing else case.hole_packing(i)
        if space.headspace:
            packing = packing_for_headspace(case, space.headspace[1], depth)
        total += particle_mass(replace(case.dampers[i], **case.particle_sets[lightest],
                                       packing_ratio=packing, hole_depth=depth,
                                       hole_diameter=d))
    return total


def check_design(case: Case, space: DesignSpace, settings: DesignSettings) -> None:
    """Refuse, before any work, what cannot be designed: a target mode the case
    has not, a force <= 0, a table (bed_model 2) with anything but locations
    varied, an excitation point that is not a measurement point, a mass budget
    below the lightest design (each an InputError naming it)."""
    modes = settings.modes
    if not modes or any(isinstance(k, bool) or not isinstance(k, int) or k < 1
                        for k in modes) or len(set(modes)) != len(modes):
        raise InputError("modes", ",".join(map(str, modes)), "distinct mode numbers >= 1")
    if max(modes) > 6:
        raise InputError("modes", ",".join(map(str, modes)), "mode numbers 1..6")
    if not (math.isfinite(settings.force) and settings.force > 0):
        raise InputError("force", settings.force, "> 0 [N]")
    if case.bed_model == 2:
        fixed = [k for k in ("packing", "headspace", "depth", "diameter", "powders")
                 if getattr(space, k) is not None]
        if fixed:
            raise InputError("design", ", ".join(fixed), "not with bed_model = 2: a table is "
                             "one hole's describing function at its size, packing and powder; "
                             "vary the locations only ([design] locations = [...])")
    if case.excite_name not in case.point_names:
        raise InputError("excitation.point", case.excite_point, "a measurement point (the "
                         "peaks are read at the excitation point)")
    budget = settings.mass_budget
    if budget is not None:
        lightest = lightest_mass(case, space)
        if not (math.isfinite(budget) and budget >= lightest):
            raise InputError("mass_budget", budget, f">= {lightest:.4g} kg, the lightest "
                             "design the bounds allow")
    if settings.sweep_points < 3:
        raise InputError("sweep_points", settings.sweep_points, ">= 3")


def _overlap(case: Case) -> float:
    """How far [m] the beam's holes overlap one another (0 when none do; an
    imported structure's holes need distinct locations: 1 per clash)."""
    if case.imported:
        names = [h.location for h in case.holes]
        return float(len(names) - len(set(names)))
    worst = 0.0
    for i, a in enumerate(case.holes):
        for b in case.holes[i + 1:]:
            worst = max(worst, 0.5 * (a.diameter + b.diameter) - abs(a.position - b.position))
    return worst


# ---------------------------------------------------------------------------
# Evaluating designs
# ---------------------------------------------------------------------------

def evaluate_case(case: Case, settings: DesignSettings, rig, design: dict | None = None) \
        -> Evaluation:
    """A layout's objectives (added mass, then each target mode's peak |H| at the
    excitation point [(m/s²)/N]), constraints (mass over budget [kg], hole overlap
    [m]) and, in ``extra``, each peak's frequency, Γ, η_bed, verdict and the
    validity flag."""
    from beam_host.dampers import hole_parameters
    from beam_host.solvers.peaks import mode_window
    from beam_host.experiments.reading import validity_at_peak, verdict
    from beam_host.structures.structure import assemble
    from beam_host.experiments.studies import loaded_peak

    design = {} if design is None else design
    mass = added_mass(case)
    over = mass - settings.mass_budget if settings.mass_budget is not None else -1.0
    overlap = _overlap(case)
    constraints = (over, overlap if overlap > 0 else 0.0)
    modes = settings.modes
    if over > 0 or overlap > 0:
        return Evaluation(design, (mass,) + (_UNEVALUATED,) * len(modes), constraints,
                          dict(reason="over the mass budget" if over > 0 else "holes overlap"))
    case = case.with_options(force_amplitude=settings.force)
    curve = rig.damping_curve(hole_parameters(case))
    loaded = assemble(case, "loaded", curve.rigid_masses)
    fl = assemble(case, "loaded", curve.particle_masses).natural_frequencies(max(modes) + 1)[0]
    point = case.point_names.index(case.excite_name) + 1
    bed_model = case.bed_model
    peaks, extra = [], dict(frequency=[], gamma=[], eta_bed=[], verdict=[])
    for k in modes:
        f, a, speeds = loaded_peak(loaded, curve, case.excite_point, settings.force, point,
                                   mode_window(fl, k - 1), settings.sweep_points)
        v = validity_at_peak(case, speeds, f)
        peaks.append(float(a))
        extra["frequency"].append(float(f))
        extra["gamma"].append(float(v.gamma))
        extra["eta_bed"].append(float(v.eta_bed))
        extra["verdict"].append(verdict(bed_model, v.gamma, v.eta_bed))
    why = [f"mode {k}: {w}" for k, w in zip(modes, extra["verdict"]) if w != "trusted"]
    dense = [i + 1 for i in range(len(case.holes)) if case.damper["packing_definition"] == 0
             and case.hole_packing(i) > RANDOM_CLOSE_PACKING]
    if dense:
        why.append(f"packing above random close packing ({RANDOM_CLOSE_PACKING}) in hole "
                   + ", ".join(map(str, dense)))
    extra.update(valid=not why, why="; ".join(why))
    return Evaluation(design, (mass, *peaks), constraints, extra)


def evaluate_design(case: Case, space: DesignSpace, settings: DesignSettings, design: dict,
                    rig) -> Evaluation:
    """:func:`evaluate_case` of ``design`` applied to ``case``; a design whose holes
    do not fit the structure (a case error) is infeasible."""
    try:
        variant = space.apply(case, design)
    except CaseError as err:
        return Evaluation(design, (_UNEVALUATED,) * (1 + len(settings.modes)), (0.0, 1.0),
                          dict(reason=str(err)))
    return evaluate_case(variant, settings, rig, design)


def _evaluate_job(case, space, settings, design, backend, fmu, rig=None) -> Evaluation:
    """One design: an independent job (in a worker, on the process's rig)."""
    from beam_host.rig import process_rig

    return evaluate_design(case, space, settings, design, rig or process_rig(backend, fmu))


# ---------------------------------------------------------------------------
# The search
# ---------------------------------------------------------------------------

@dataclass
class DesignResult:
    """A design run: the Pareto ``front`` (Evaluations, lightest first), the
    ``reference`` (the case's own layout), and the run's bookkeeping."""

    case: Case
    space: DesignSpace
    settings: DesignSettings
    front: list
    reference: Evaluation
    evaluations: int
    computed: int
    reused: int
    seed: int
    population: int
    #: every evaluation, in the order asked (generation by generation)
    history: list = field(default_factory=list)

    def case_of(self, evaluation: Evaluation) -> Case:
        """The complete case of a front design (at the design's force)."""
        return self.space.apply(self.case, evaluation.design).with_options(
            force_amplitude=self.settings.force)

    def best_toml(self, evaluation: Evaluation) -> str:
        return case_to_toml(self.case_of(evaluation))


def default_population(space: DesignSpace) -> int:
    """NSGA-II's population: 4 per variable, within 8..40."""
    return int(min(40, max(8, 4 * len(space.variables))))


def settings_tag(case: Case, space: DesignSpace, settings: DesignSettings, seed: int,
                 population: int) -> str:
    """What an archive's evaluations belong to: a digest of the case, the space, the
    settings, the seed and the population (an archive of another run is not used)."""
    text = json.dumps(dict(case=case_to_toml(case), space=space.to_table(),
                           settings=[list(settings.modes), settings.force,
                                     settings.mass_budget, settings.sweep_points],
                           seed=seed, population=population), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def run_design(case: Case, space: DesignSpace, settings: DesignSettings,
               evaluations: int = 320, seed: int = 1, population: int | None = None,
               backend: str | None = None, fmu_path=None, jobs=None, rig=None,
               archive_path: Path | None = None, progress=None) -> DesignResult:
    """Search the design space with NSGA-II; returns the Pareto front.

    Parameters
    ----------
    case : Case
        The rig the designs start from (its holes, powder, damper model).
    space : DesignSpace
        The variables (:func:`parse_design`).
    settings : DesignSettings
        Target modes, force [N], mass budget [kg].
    evaluations : int
        Designs to evaluate [-].
    seed : int
        The optimiser's seed: the same seed gives the same front, serially or in
        parallel.
    population : int, optional
        NSGA-II's population (default :func:`default_population`).
    backend : str, optional
        "fmu" or "inprocess" (default: the case's).
    fmu_path : path, optional
        The damper FMU (default: the built one).
    jobs : beam_host.parallel.Jobs, optional
        Where each generation's designs run (default: serially here).
    rig : Rig, optional
        The dampers opened once, for the serial evaluations.
    archive_path : path, optional
        A JSON-lines file of the evaluations, appended as each generation ends;
        a run started again with the same case, space, settings, seed and
        population takes its evaluations from there (an interrupted run resumes).
    progress : tqdm-like, optional
        Advanced by one per design.
    """
    from threadpoolctl import threadpool_limits

    from beam_host.parallel import Jobs
    from beam_host.rig import using

    check_design(case, space, settings)
    if isinstance(evaluations, bool) or not isinstance(evaluations, int) or evaluations < 1:
        raise InputError("evaluations", evaluations, "an integer >= 1")
    backend = backend or case.backend
    population = population or default_population(space)
    runner = jobs or Jobs()
    archive = Archive(archive_path, settings_tag(case, space, settings, seed, population))
    with using(rig, backend, fmu_path) as r:
        here = runner.scheduler is None and runner.workers == 1
        fmu = None if here or backend != "fmu" else runner.fmu(r.fmu_path)

        def evaluate(designs):
            # in this process too through the runner: one BLAS thread, the same digits
            return runner.map(_evaluate_job, [(case, space, settings, d, backend, fmu)
                                              + ((r,) if here else ()) for d in designs])

        search(space.variables, evaluate, 1 + len(settings.modes), 2, evaluations, population,
               seed, archive, progress)
        # the case's own layout, whatever its mass (the figure marks it)
        with threadpool_limits(limits=1):
            reference = evaluate_case(case, replace(settings, mass_budget=None), r,
                                      space.design_of(case))
    front = sorted(non_dominated(archive.evaluations), key=lambda ev: ev.objectives)
    return DesignResult(case=case, space=space, settings=settings, front=front,
                        reference=reference, evaluations=len(archive.evaluations),
                        computed=len(archive.evaluations) - archive.reused,
                        reused=archive.reused, seed=seed, population=population,
                        history=list(archive.evaluations))


# ---------------------------------------------------------------------------
# Picking one design
# ---------------------------------------------------------------------------

PICKS = "knee | lightest | mode<K> (the lowest peak of mode K) | <N> (pareto.csv's row N)"


def check_pick(how: str, modes) -> None:
    """Refuse, before any work, a ``--pick`` that names no design."""
    if how in ("knee", "lightest") or how.isdigit() and int(how) >= 1:
        return
    if how.startswith("mode") and how[4:].isdigit() and int(how[4:]) in modes:
        return
    raise InputError("pick", how, f"{PICKS}, with K a target mode "
                     f"({','.join(map(str, modes))})")


def pick(result: DesignResult, how: str = "knee") -> Evaluation:
    """One design of the front.

    - ``knee``: nearest the ideal point once every objective is scaled to [0, 1]
      over the front (the best compromise between mass and peaks);
    - ``lightest``; ``mode<K>``: the lowest peak of target mode K;
    - ``<N>``: row N (1-based) of pareto.csv (the front, lightest first).
    """
    front = result.front
    if not front:
        raise InputError("pick", how, "a front with at least one feasible design")
    modes = result.settings.modes
    if how == "knee":
        F = np.array([ev.objectives for ev in front])
        span = F.max(axis=0) - F.min(axis=0)
        scaled = (F - F.min(axis=0)) / np.where(span > 0, span, 1.0)
        return front[int(np.argmin(np.linalg.norm(scaled, axis=1)))]
    if how == "lightest":
        return front[0]
    if how.startswith("mode") and how[4:].isdigit() and int(how[4:]) in modes:
        j = 1 + modes.index(int(how[4:]))
        return min(front, key=lambda ev: ev.objectives[j])
    if how.isdigit() and 1 <= int(how) <= len(front):
        return front[int(how) - 1]
    raise InputError("pick", how, f"{PICKS}; the front has {len(front)} rows and the target "
                     f"modes are {','.join(map(str, modes))}")
