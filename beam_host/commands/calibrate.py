"""``calibrate``: fit damper knobs to a measured FRF."""

from __future__ import annotations

from pathlib import Path

from beam_host.experiments.calibration import calibrate, check_calibration, default_fit, \
    read_measurement
from beam_host.reports.calibration_report import write_calibration
from beam_host.commands.command import Command
from beam_host.commands.options import fit_names as _fit_names


def add(p) -> None:
    p.add_argument("--measured", type=Path, required=True, metavar="FILE",
                   help="CSV: force [N], frequency [Hz] and one or more of P1..P6 holding "
                   "|H| [(m/s2)/N]")
    p.add_argument("--fit", type=_fit_names, default=None, metavar="NAMES",
                   help="comma list out of strain_rate_invariant, damping_scale, zeta, "
                   "bed_restitution (bed_model = 1 only); default "
                   "strain_rate_invariant,damping_scale (damping_scale with bed_model 2)")


COMMAND = Command("calibrate", "fit damper knobs to a measured FRF (harmonic balance at each force "
    "level)", add, writes=True)


def run(args, runtime) -> int:
    case = args.case_
    nodes = {(node, abs(direction)): name for name in case.point_names
             for node, direction in [case.uff_node(name)]}
    measurement = read_measurement(args.measured, case.point_names, nodes,
                                   case.uff_node(case.excite_name))
    fit = args.fit or default_fit(case)
    check_calibration(case, measurement, fit)     # before the bar
    with runtime.bar(desc="calibrate", unit="model") as bar:
        cal = calibrate(case, measurement, fit, runtime, bar)
    for name, (value, rel) in cal.fitted.items():
        print(f"{name} = {value:.6g} (relative std {100 * rel:.2g} %)")
    print(f"residual rms {cal.residual_rms:.4g} in log10|H| over {measurement.count} values; "
          f"{'converged' if cal.converged else 'NOT converged: ' + cal.message}")
    print("wrote " + ", ".join(map(str, write_calibration(args.out, cal))))
    return 0
