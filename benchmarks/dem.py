"""CPU seconds of DEM points, this checkout against another, in one run: the rig's hole
and powder at 11.64 Hz, 0.2 and 3.5 m/s (Γ 1.5 and 26), at 2.5, 1.5 and 1.0 mm grains.

    python benchmarks/dem.py --before DIR [--sizes 2.5e-3,1.5e-3,1e-3] [--modulus 2e9]
                             [--before-steps-per-contact 40]

DIR is a checkout of an earlier commit (``git worktree add DIR COMMIT``). Both compute
the same physics (the same modulus, fill by mass, no gas): the earlier code with
the settings its shipped tables used (40 steps per contact, 4 warm-up and 8
measured cycles, a pour per point), this one with its defaults (one pour for both
points, the fewest steps per contact that keep the restitution within 2 %, cycles
until a 2 % error or the cap). Each size's two points run in a child process; its
CPU time (user + system, children included) is read from ``resource.getrusage``.
The sizes alternate between the checkouts (before, after, before, ...). Prints a
table of CPU-s per point and c, and the ratios. A measurement, not a test.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
POINTS = ((11.64, 0.2), (11.64, 3.5))

_CHILD = r"""
import json, sys
sys.path.insert(0, sys.argv[1])
from damper_fmu.dem import DemSettings
d, E, spc, new = float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4]), sys.argv[5] == "1"
try:
    from damper_fmu.component.model import DamperParameters
except ImportError:
    from damper_fmu.model import DamperParameters
points = [(11.64, 0.2), (11.64, 3.5)]
out = []
if new:
    from damper_fmu.dem import pour, measure_point, steps_per_contact
    p = DamperParameters(packing_ratio=0.4, gas_drag=0)
    s = DemSettings(grain_diameter=d, modulus=E, gas=0)
    s = DemSettings(grain_diameter=d, modulus=E, gas=0, steps_per_contact=steps_per_contact(p, s))
    bed = pour(p, s)
    for f, v in points:
        r = measure_point(p, bed, f, v, s)
        out.append(dict(c=r.damping, se=r.std_error, cycles=r.cycles, grains=r.grains))
else:
    from damper_fmu.dem import run_point
    p = DamperParameters(packing_ratio=0.4)
    s = DemSettings(grain_diameter=d, modulus=E, steps_per_contact=spc, cycles=8, warmup=4)
    for f, v in points:
        r = run_point(p, f, v, s)
        out.append(dict(c=r.damping, se=r.std_error, cycles=8, grains=r.grains))
print(json.dumps(out))
"""


def _run(checkout: Path, d: float, modulus: float, spc: int, new: bool) -> tuple:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    done = subprocess.run([sys.executable, "-c", _CHILD, str(checkout), repr(d), repr(modulus),
                           str(spc), "1" if new else "0"], capture_output=True, text=True,
                          cwd=checkout)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise SystemExit(f"{checkout}: {done.stderr.strip()[-600:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return cpu, json.loads(done.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", type=Path, required=True)
    ap.add_argument("--sizes", default="2.5e-3,1.5e-3,1e-3")
    ap.add_argument("--modulus", type=float, default=2e9)
    ap.add_argument("--before-steps-per-contact", type=int, default=40)
    ap.add_argument("--json", type=Path, help="write the figures here too")
    args = ap.parse_args(argv)
    rows = []
    for d in [float(x) for x in args.sizes.split(",")]:
        old_cpu, old = _run(args.before, d, args.modulus, args.before_steps_per_contact, False)
        new_cpu, new = _run(HERE, d, args.modulus, 0, True)
        rows.append(dict(d=d, before_cpu=old_cpu, after_cpu=new_cpu, before=old, after=new))
        print(f"{1e3 * d:g} mm ({new[0]['grains']} grains): CPU-s per point {old_cpu / 2:.1f} "
              f"-> {new_cpu / 2:.1f} (after / before {new_cpu / old_cpu:.2f}); c at 0.2 m/s "
              f"{old[0]['c']:.4g} -> {new[0]['c']:.4g} ({new[0]['c'] / old[0]['c'] - 1:+.1%}), "
              f"at 3.5 m/s {old[1]['c']:.4g} -> {new[1]['c']:.4g} "
              f"({new[1]['c'] / old[1]['c'] - 1:+.1%}); cycles {new[0]['cycles']}, "
              f"{new[1]['cycles']}", flush=True)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
