"""The files of ``python -m beam_host calibrate``: calibration.json,
calibrated.toml, calibration.csv and calibration.png from a
:class:`beam_host.experiments.calibration.Calibration`, whose fitted curves the computation
made (the computation is :mod:`beam_host.experiments.calibration`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from beam_host.files import atomic_path, write_csv, write_json

from beam_host.experiments.calibration import Calibration
from beam_host.case import case_to_toml
from beam_host.reports.plots import finish_figure, pyplot

__all__ = ["write_calibration"]


def _figure(path: Path, cal: Calibration) -> Path:
    plt = pyplot()
    levels = cal.measurement.levels
    curves = cal.curves
    columns = max(len(c) for c in curves)
    fig, axes = plt.subplots(len(levels), columns, figsize=(5 * columns, 3.6 * len(levels)),
                             squeeze=False)
    for row, (lv, bands) in enumerate(zip(levels, curves)):
        for col, (grid, fitted) in enumerate(bands):
            ax = axes[row, col]
            inside = (lv.frequency >= grid[0]) & (lv.frequency <= grid[-1])
            for k, p in enumerate(cal.measurement.points):
                ax.semilogy(grid, fitted[p], "-", color=f"C{k}", lw=1, label=f"{p} fitted")
                ax.semilogy(lv.frequency[inside], lv.magnitude[p][inside], "o", color=f"C{k}",
                            ms=2.5, label=f"{p} measured")
            ax.set_title(f"force {lv.force:g} N, {grid[0]:g}–{grid[-1]:g} Hz", fontsize=10)
            ax.set_xlabel("frequency [Hz]")
            ax.set_ylabel("|H| [(m/s²)/N]")
            ax.grid(which="both", alpha=0.3)
        for col in range(len(bands), columns):
            axes[row, col].axis("off")
    axes[0, 0].legend(fontsize=7, ncol=2)
    knobs = ", ".join(f"{n} = {v:.4g} (±{100 * s:.1f} %)" for n, (v, s) in cal.fitted.items())
    return finish_figure(fig, path, f"Calibration: {knobs}; residual rms "
                         f"{cal.residual_rms:.4f} in log10|H|", title_size=10)


def write_calibration(out: Path, cal: Calibration) -> list:
    """calibration.json, calibrated.toml, calibration.csv, calibration.png in ``out``.

    Parameters
    ----------
    out : path
        The folder; made if missing.
    cal : Calibration
        What :func:`calibrate` returned.
    """
    out = Path(out)
    rows = []
    for lv, mod in zip(cal.measurement.levels, cal.model):
        for i, f in enumerate(lv.frequency):
            for p in cal.measurement.points:
                if np.isfinite(lv.magnitude[p][i]):
                    rows.append([lv.force, f, p, lv.magnitude[p][i], mod[p][i]])
    summary = {"fitted": {n: {"value": v, "relative_std": s} for n, (v, s) in
                          cal.fitted.items()},
               "residual_rms": cal.residual_rms, "rows": len(rows),
               "force_levels": [lv.force for lv in cal.measurement.levels],
               "converged": cal.converged, "evaluations": cal.evaluations,
               "seconds": cal.seconds, "message": cal.message,
               "searches": cal.searches,
               "measured": str(cal.measurement.path), "case": cal.case.describe()}
    paths = [write_json(out / "calibration.json", summary)]
    toml = out / "calibrated.toml"
    with atomic_path(toml) as tmp:
        tmp.write_text(case_to_toml(cal.case))
    paths.append(toml)
    paths.append(write_csv(out / "calibration.csv",
                           ["force", "frequency", "point", "measured", "fitted"], rows))
    paths.append(_figure(out / "calibration.png", cal))
    return paths
