"""Time to a converged Pareto front: the default rig, 4 holes x (packing, depth),
modes 1 and 2 at 1 N, the paper's model, NSGA-II on ``--workers`` processes.

The front's quality after each generation is its hypervolume (pymoo's
indicator) in (added mass, peak mode 1, peak mode 2), each objective scaled
by the range of every feasible evaluation, against the reference point
(1.1, 1.1, 1.1). The front has converged when its hypervolume is within 1 %
of the last generation's; the script prints the wall time and the
evaluations to get there.

    python benchmarks/design.py [--workers 2] [--evaluations 1600] [--backend fmu]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np


class _Clock:
    """A progress object that stamps each generation: (seconds, designs so far)."""

    def __init__(self):
        self.start, self.stamps, self.count = time.perf_counter(), [], 0

    def update(self, n):
        self.count += n
        self.stamps.append((time.perf_counter() - self.start, self.count))


def main(argv=None) -> int:
    from pymoo.indicators.hv import HV

    from beam_host.case import default_case
    from beam_host.design.search import DesignSettings, parse_design, run_design
    from beam_host.design.optimise import non_dominated
    from beam_host.runtime import Runtime
    from damper_fmu.packaging.fmu_file import ensure_fmu

    ensure_fmu()                    # the default FMU, built on first use

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--evaluations", type=int, default=1600)
    ap.add_argument("--backend", default="fmu")
    ap.add_argument("--json", help="write the figures to this file")
    args = ap.parse_args(argv)

    case = default_case().with_options(backend=args.backend)
    space = parse_design({"packing": [0.1, 0.9], "depth": [0.006, 0.014]}, case)
    settings = DesignSettings(modes=(1, 2), force=1.0)
    clock = _Clock()
    with Runtime(workers=args.workers) as runtime:
        result = run_design(case, space, settings, args.evaluations, seed=1, runtime=runtime,
                            progress=clock)
    feasible = np.array([ev.objectives for ev in result.history if ev.feasible])
    lo, hi = feasible.min(axis=0), feasible.max(axis=0)
    indicator = HV(ref_point=np.full(feasible.shape[1], 1.1))
    curve = []
    for seconds, count in clock.stamps:
        front = np.array([ev.objectives for ev in non_dominated(result.history[:count])])
        curve.append((seconds, count, float(indicator((front - lo) / (hi - lo)))))
    final = curve[-1][2]
    converged = next(c for c in curve if c[2] >= 0.99 * final)
    print(f"{len(space.variables)} variables, population {result.population}, "
          f"{args.workers} workers, {args.backend}")
    print(f"{'generation':>10} {'designs':>8} {'wall [s]':>9} {'hypervolume':>12}")
    for i, (seconds, count, hv) in enumerate(curve):
        print(f"{i + 1:>10} {count:>8} {seconds:>9.1f} {hv:>12.5f}")
    print(f"converged (hypervolume within 1 % of the last generation's): "
          f"{converged[0]:.1f} s, {converged[1]} designs; all {args.evaluations}: "
          f"{curve[-1][0]:.1f} s; {len(result.front)} designs on the front")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(dict(curve=curve, converged_seconds=converged[0],
                           converged_designs=converged[1], workers=args.workers,
                           backend=args.backend, population=result.population), f, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
