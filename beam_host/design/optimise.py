"""Multi-objective search with pymoo's NSGA-II, driven by ask and tell.

The search is pymoo's (``MixedVariableGA`` with NSGA-II's rank-and-crowding
survival, so real and choice variables mix); this module only feeds it:

- each generation's designs are evaluated as one batch by the caller's
  ``evaluate`` (which may spread them over processes or a cluster), and the
  results are told back in the order asked, so a parallel run equals the
  serial one;
- every evaluation goes into an :class:`Archive`, which a caller can keep on
  disk: with the same seed the search asks the same designs again, so a run
  interrupted and started again takes its earlier evaluations from the
  archive and continues exactly where it stopped;
- the answer is the non-dominated set of every feasible evaluation (not only
  the last population's).

Objectives are minimised; a design is feasible when every constraint
value is <= 0.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["Real", "Choice", "Evaluation", "Archive", "search", "non_dominated"]


@dataclass(frozen=True)
class Real:
    """A real design variable ``name`` in ``low`` .. ``high`` [the variable's unit:
    m for positions and sizes, - for packings]."""

    name: str
    low: float
    high: float


@dataclass(frozen=True)
class Choice:
    """A design variable taking one of ``options`` (numbers or names)."""

    name: str
    options: tuple


@dataclass(frozen=True)
class Evaluation:
    """One evaluated design: its variables, objectives (minimised), constraints
    (feasible when every one is <= 0) and whatever else the evaluator reports."""

    design: dict
    objectives: tuple
    constraints: tuple
    extra: dict = field(default_factory=dict)

    @property
    def feasible(self) -> bool:
        return all(g <= 0.0 for g in self.constraints)


def design_key(design: dict) -> str:
    """A design's identity: its variables by name, numbers to every digit."""
    return json.dumps({k: design[k] for k in sorted(design)}, sort_keys=True)


class Archive:
    """Every evaluation of a search, in order, keyed by design; optionally kept in
    a JSON-lines file (one evaluation per line, appended as each batch ends) for
    an interrupted search to resume from. Lines of another search (another
    ``tag``) in the file are kept but not used."""

    def __init__(self, path: Path | None = None, tag: str = ""):
        self.path, self.tag = (Path(path) if path is not None else None), tag
        self.evaluations: list = []
        self._known: dict = {}
        self.reused = 0
        if self.path is not None and self.path.exists():
            for line in self.path.read_text().splitlines():
                try:
                    item = json.loads(line)
                except json.JSONDecodeError:       # a line cut by an interruption
                    continue
                if item.get("tag") == tag:
                    ev = Evaluation(item["design"], tuple(item["objectives"]),
                                    tuple(item["constraints"]), item.get("extra", {}))
                    self._known[design_key(ev.design)] = ev

    def lookup(self, design: dict) -> Evaluation | None:
        return self._known.get(design_key(design))

    def add(self, evaluations: list, new: list) -> None:
        """Record a batch (in the order asked); ``new`` those computed now, which
        are appended to the file."""
        self.evaluations += evaluations
        for ev in new:
            self._known[design_key(ev.design)] = ev
        if self.path is not None and new:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            text = "".join(json.dumps(dict(tag=self.tag, design=ev.design,
                                           objectives=list(ev.objectives),
                                           constraints=list(ev.constraints),
                                           extra=ev.extra)) + "\n" for ev in new)
            with open(self.path, "a+b") as f:
                f.seek(0, 2)
                if f.tell() > 0:                # a line cut by a kill: end it first
                    f.seek(-1, 2)
                    if f.read(1) != b"\n":
                        text = "\n" + text
                f.write(text.encode())          # one write: whole lines, appended
                f.flush()


def _pymoo_variable(v):
    from pymoo.core.variable import Choice as PChoice, Real as PReal

    if isinstance(v, Real):
        return PReal(bounds=(v.low, v.high))
    return PChoice(options=list(v.options))


def _plain(value):
    """A pymoo value as a JSON-safe Python number or name."""
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.floating, float)):
        return float(value)
    return value.item() if isinstance(value, np.generic) else value


def search(variables: list, evaluate, n_objectives: int, n_constraints: int,
           evaluations: int, population: int, seed: int, archive: Archive | None = None,
           progress=None) -> Archive:
    """Run NSGA-II until ``evaluations`` designs have been asked for.

    Parameters
    ----------
    variables : list of Real or Choice
        The design variables.
    evaluate : callable
        ``evaluate(designs) -> list of Evaluation``, one per design (a dict of
        variable values), in order.
    n_objectives, n_constraints : int
        How many objectives and constraints each Evaluation holds.
    evaluations : int
        The budget of designs asked for (a batch is cut to fit).
    population : int
        NSGA-II's population size.
    seed : int
        The random seed: the same seed asks the same designs.
    archive : Archive, optional
        Where evaluations are recorded and looked up (default: a new one in memory).
    progress : tqdm-like, optional
        Advanced by one per design.
    """
    from pymoo.algorithms.moo.nsga2 import RankAndCrowding
    from pymoo.core.evaluator import Evaluator
    from pymoo.core.mixed import MixedVariableGA
    from pymoo.core.problem import Problem
    from pymoo.problems.static import StaticProblem

    archive = archive if archive is not None else Archive()
    problem = Problem(vars={v.name: _pymoo_variable(v) for v in variables},
                      n_obj=n_objectives, n_ieq_constr=n_constraints)
    algorithm = MixedVariableGA(pop_size=population, survival=RankAndCrowding())
    algorithm.setup(problem, seed=seed, verbose=False)
    asked = 0
    while asked < evaluations:
        pop = algorithm.ask()
        if pop is None or len(pop) == 0:    # nothing new left to try (every choice seen)
            break
        pop = pop[:evaluations - asked]
        designs = [{k: _plain(x[k]) for k in x} for x in pop.get("X")]
        results = [archive.lookup(d) for d in designs]
        todo = [i for i, r in enumerate(results) if r is None]
        computed = list(evaluate([designs[i] for i in todo])) if todo else []
        for i, ev in zip(todo, computed):
            results[i] = ev
        archive.reused += len(designs) - len(todo)
        archive.add(results, computed)
        if progress is not None:
            progress.update(len(designs))
        F = np.array([r.objectives for r in results], dtype=float)
        G = np.array([r.constraints for r in results], dtype=float)
        Evaluator().eval(StaticProblem(problem, F=F, G=G), pop)
        algorithm.tell(infills=pop)
        asked += len(designs)
    return archive


def non_dominated(evaluations: list) -> list:
    """The feasible evaluations no other feasible one dominates (every objective <=,
    one <), each design once, in the order first evaluated."""
    seen, unique = set(), []
    for ev in evaluations:
        key = design_key(ev.design)
        if ev.feasible and key not in seen and all(math.isfinite(o) for o in ev.objectives):
            seen.add(key)
            unique.append(ev)
    if not unique:
        return []
    F = np.array([ev.objectives for ev in unique])
    keep = []
    for i, f in enumerate(F):
        dominated = np.any(np.all(F <= f, axis=1) & np.any(F < f, axis=1))
        if not dominated:
            keep.append(unique[i])
    return keep
