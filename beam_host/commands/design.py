"""``design``: a Pareto front of layouts for a mass budget."""

from __future__ import annotations

from beam_host.design.search import DesignSettings, check_design, check_pick, \
    design_space, parse_design, run_design
from beam_host.reports.design_report import write_design
from beam_host.commands.command import Command
from beam_host.commands.options import modes as _modes, number as _number
from beam_host.design.search import PICKS


def add(p) -> None:
    p.add_argument("--modes", type=_modes, default=(1,), help="target modes, e.g. 1,2 (1)")
    p.add_argument("--force", type=_number("--force", lambda x: x > 0, "> 0 [N]"),
                   default=1.0, help="force amplitude at the excitation point [N] (1)")
    p.add_argument("--mass-budget", type=_number("--mass-budget", lambda x: x > 0,
                                                 "> 0 [kg]"),
                   help="the most powder the designs may add [kg] (default: no limit)")
    p.add_argument("--seed", type=_number("--seed", lambda n: n >= 0, "an integer >= 0", int),
                   default=1, help="the optimiser's seed (1); the same seed gives the same "
                   "front, serially or in parallel")
    p.add_argument("--evaluations", type=_number("--evaluations", lambda n: n >= 1,
                                                 "an integer >= 1", int),
                   default=320, help="designs to evaluate (320)")
    p.add_argument("--population", type=_number("--population", lambda n: n >= 4,
                                                "an integer >= 4", int),
                   help="NSGA-II's population (default: 4 per variable, 8..40)")
    p.add_argument("--pick", default="knee", help=f"best.toml's design: {PICKS} (knee)")


COMMAND = Command("design", "a Pareto front of layouts: peaks of the target modes against added "
    "mass (NSGA-II over the case's [design] table)", add, writes=True,
    jobs=lambda a: a.population or 8)


def run(args, runtime) -> int:
    case = args.case_
    space = parse_design(design_space(args.case), case)
    settings = DesignSettings(modes=args.modes, force=args.force, mass_budget=args.mass_budget)
    check_design(case, space, settings)            # before any work and any bar
    check_pick(args.pick, settings.modes)
    with runtime.bar(total=args.evaluations, desc="design", unit="design") as bar:
        result = run_design(case, space, settings, args.evaluations, args.seed,
                            args.population, runtime, args.out / "evaluations.jsonl", bar)
    paths = write_design(args.out, result, args.pick)
    print(f"{len(result.front)} designs on the Pareto front of {result.evaluations} "
          f"({result.computed} computed, {result.reused} from an earlier run)")
    print("wrote " + ", ".join(map(str, paths)))
    return 0
