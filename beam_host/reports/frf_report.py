"""The files of ``python -m beam_host frf``: frf.csv, frf.png and summary.json
from a :class:`beam_host.experiments.frf.FrfResult` (the computation is :mod:`beam_host.experiments.frf`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from beam_host.files import write_csv, write_json

from beam_host.experiments.frf import FrfResult, frf_columns
from beam_host.reports.plots import frf_figure

__all__ = ["write_frf"]


def write_frf(out: Path, result: FrfResult) -> list:
    """frf.csv, frf.png, summary.json in ``out``; returns their paths.

    Parameters
    ----------
    out : path
        The folder [-]; made if missing.
    result : FrfResult
        What :func:`compute_frf` returned.
    """
    out, point_names = Path(out), result.point_names
    mag_e, mag_l = np.abs(result.H_empty), np.abs(result.H_loaded)
    paths = [write_csv(out / "frf.csv", frf_columns(point_names),
                       np.column_stack([result.frequency, mag_e, mag_l]))]
    how = "harmonic balance" if result.method == "hb" else "stepped sine (co-simulation)"
    paths.append(frf_figure(out / "frf.png", result.frequency, mag_e, mag_l, point_names,
                            f"Inertance by {how}: {result.case.describe()}", result.peaks))
    summary = {"method": result.method, "particle_mass": result.total_particle_mass,
               "excite": result.case.excite_point,
               "peaks": [p.row() for p in result.peaks],
               "case": result.case.describe()}
    summary.update(result.notes)
    if result.diagnostics:
        summary["peak_diagnostics"] = [d.row() for d in result.diagnostics]
    paths.append(write_json(out / "summary.json", summary))
    return paths
