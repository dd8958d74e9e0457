"""Design the damper: which layout to drill for a mass budget (host-and-cosim.md, 9).

What a design may change is :mod:`beam_host.design.space`'s. The
prediction uses the case's damper model (``[damper] bed_model``, or
``--bed-model``; 2 with a describing-function table, ``--table``).

The objectives, all minimised, are the refined resonance peak |H| of each
target mode at the excitation point, at the user's force (the damping
depends on amplitude), from harmonic balance through the dampers, and the
added mass Σ m_p. Designs heavier than the mass budget, or whose holes
overlap, are infeasible. Every design is flagged where it leaves the
model's validity (:func:`beam_host.experiments.reading.verdict` at each peak, and a
packing above random close packing). The search is NSGA-II
(:mod:`beam_host.design.optimise`); the answer is the Pareto front of every
feasible evaluation.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from damper_fmu.component import RANDOM_CLOSE_PACKING

from beam_host.case import Case, case_to_toml
from beam_host.errors import CaseError, InputError
from beam_host.design.space import DEFAULT_PACKING, DesignSettings, DesignSpace, \
    added_mass, check_design, design_space, lightest_mass, overlap, packing_for_headspace, \
    parse_design
from beam_host.design.optimise import Archive, Evaluation, non_dominated, search
from beam_host.experiments.reading import validity_at_peak, verdict
from beam_host.experiments.studies import loaded_peak
from beam_host.runtime import own
from beam_host.solvers.peaks import mode_window
from beam_host.structures.structure import assemble

__all__ = ["DesignSpace", "DesignSettings", "DesignResult", "parse_design", "design_space",
           "added_mass", "lightest_mass", "check_design", "packing_for_headspace",
           "evaluate_case", "evaluate_design", "run_design", "pick", "check_pick", "PICKS",
           "DEFAULT_PACKING"]

#: An infeasible design's objectives (pymoo needs finite numbers; feasibility
#: comes first in its ranking, so these are never compared with real ones).
_UNEVALUATED = 1e30


# ---------------------------------------------------------------------------
# Evaluating designs
# ---------------------------------------------------------------------------

def evaluate_case(case: Case, settings: DesignSettings, runtime, design: dict | None = None) \
        -> Evaluation:
    """A layout's objectives (added mass, then each target mode's peak |H| at the
    excitation point [(m/s²)/N]), constraints (mass over budget [kg], hole overlap
    [m]) and, in ``extra``, each peak's frequency, Γ, η_bed, verdict and the
    validity flag."""
    design = {} if design is None else design
    mass = added_mass(case)
    over = mass - settings.mass_budget if settings.mass_budget is not None else -1.0
    apart = overlap(case)
    constraints = (over, apart if apart > 0 else 0.0)
    modes = settings.modes
    if over > 0 or apart > 0:
        return Evaluation(design, (mass,) + (_UNEVALUATED,) * len(modes), constraints,
                          dict(reason="over the mass budget" if over > 0 else "holes overlap"))
    case = case.with_options(force_amplitude=settings.force)
    curve = runtime.damping_curve(case)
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
    dense = [i + 1 for i in range(len(case.holes)) if case.damper.packing_definition == 0
             and case.hole_packing(i) > RANDOM_CLOSE_PACKING]
    if dense:
        why.append(f"packing above random close packing ({RANDOM_CLOSE_PACKING}) in hole "
                   + ", ".join(map(str, dense)))
    extra.update(valid=not why, why="; ".join(why))
    return Evaluation(design, (mass, *peaks), constraints, extra)


def evaluate_design(runtime, case: Case, space: DesignSpace, settings: DesignSettings,
                    design: dict) -> Evaluation:
    """:func:`evaluate_case` of ``design`` applied to ``case``; a design whose holes
    do not fit the structure (a case error) is infeasible."""
    try:
        variant = space.apply(case, design)
    except CaseError as err:
        return Evaluation(design, (_UNEVALUATED,) * (1 + len(settings.modes)), (0.0, 1.0),
                          dict(reason=str(err)))
    return evaluate_case(variant, settings, runtime, design)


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
               runtime=None, archive_path: Path | None = None,
               progress=None) -> DesignResult:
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
    runtime : Runtime, optional
        The dampers, the FMU and where each generation's designs run (default: a
        runtime of its own, serial); the backend is the case's.
    archive_path : path, optional
        A JSON-lines file of the evaluations, appended as each generation ends;
        a run started again with the same case, space, settings, seed and
        population takes its evaluations from there (an interrupted run resumes).
    progress : tqdm-like, optional
        Advanced by one per design.
    """
    from threadpoolctl import threadpool_limits

    check_design(case, space, settings)
    if isinstance(evaluations, bool) or not isinstance(evaluations, int) or evaluations < 1:
        raise InputError("evaluations", evaluations, "an integer >= 1")
    population = population or default_population(space)
    archive = Archive(archive_path, settings_tag(case, space, settings, seed, population))
    with own(runtime) as r:
        def evaluate(designs):
            # in this process too through the runtime's map: one BLAS thread, the same
            # digits
            return r.map(evaluate_design, [(case, space, settings, d) for d in designs])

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
