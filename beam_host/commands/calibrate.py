"""``calibrate``: fit damper knobs to a measured FRF."""

from __future__ import annotations

from beam_host.experiments.calibration import calibrate, check_calibration, default_fit, \
    read_measurement
from beam_host.reports.calibration_report import write_calibration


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
