"""``design``: a Pareto front of layouts for a mass budget."""

from __future__ import annotations

from beam_host.experiments.design import DesignSettings, check_design, check_pick, \
    design_space, parse_design, run_design
from beam_host.reports.design_report import write_design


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
