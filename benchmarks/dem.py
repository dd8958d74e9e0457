"""The wall time of one DEM point (LAMMPS, one rank): the default hole, tungsten at
packing 0.4, coarse grains, for the given frequency and velocity amplitude. The
defaults are the resolution of the tables shipped for the default rig
(beam_host/data/dem/), at their slowest frequency.

    python benchmarks/dem.py [--frequency 11] [--amplitude 1] [--packing 0.4]
                             [--grain-diameter 2.5e-3] [--modulus 2e9]
                             [--steps-per-contact 40] [--cycles 8] [--warmup 4]
"""

from __future__ import annotations

import argparse
import time


def main(argv=None) -> int:
    from damper_fmu.dem import DemSettings, engine_version, run_point
    from damper_fmu.component.model import DamperParameters

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frequency", type=float, default=11.0)
    ap.add_argument("--amplitude", type=float, default=1.0)
    ap.add_argument("--packing", type=float, default=0.4)
    ap.add_argument("--grain-diameter", type=float, default=2.5e-3)
    ap.add_argument("--modulus", type=float, default=2e9)
    ap.add_argument("--steps-per-contact", type=int, default=40)
    ap.add_argument("--cycles", type=int, default=8)
    ap.add_argument("--warmup", type=int, default=4)
    args = ap.parse_args(argv)
    settings = DemSettings(grain_diameter=args.grain_diameter, modulus=args.modulus,
                           cycles=args.cycles, warmup=args.warmup,
                           steps_per_contact=args.steps_per_contact)
    start = time.perf_counter()
    r = run_point(DamperParameters(packing_ratio=args.packing), args.frequency,
                  args.amplitude, settings)
    wall = time.perf_counter() - start
    print(f"{engine_version()}: {r.grains} grains of {1e3 * r.grain_diameter:g} mm, "
          f"f = {args.frequency:g} Hz, Gamma = {r.gamma:.2f}, E = {args.modulus:g} Pa: "
          f"{r.steps} steps of {1e6 * r.time_step:.2f} us after the pour, {wall:.1f} s wall "
          f"({1e6 * wall / (r.steps * r.grains):.2f} us per grain-step, pour included)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
