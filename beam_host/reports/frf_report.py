"""The files of ``python -m beam_host frf``: frf.csv, frf.uff, frf.png and
summary.json from a :class:`beam_host.experiments.frf.FrfResult` (the computation
is :mod:`beam_host.experiments.frf`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from beam_host.files import write_csv, write_frf_uff, write_json

from beam_host.experiments.frf import FrfResult, frf_columns
from beam_host.reports.plots import frf_figure

__all__ = ["write_frf", "frf_uff_records"]


def frf_uff_records(result: FrfResult) -> list:
    """The FRFs as UFF 58 records (:func:`damper_fmu.tools.uff.write_frf_uff`): one per
    measurement point and state, empty then loaded, the complex accelerance with
    the point's and the excitation's node and direction (``Case.uff_node``)."""
    case = result.case
    ref_node, ref_dir = case.uff_node(case.excite_name)
    records = []
    for state, H in (("empty", result.H_empty), ("loaded", result.H_loaded)):
        for j, name in enumerate(result.point_names):
            node, direction = case.uff_node(name)
            records.append(dict(name=f"{state} {name}", data=H[:, j], node=node,
                                direction=direction, ref_node=ref_node,
                                ref_direction=ref_dir))
    return records


def write_frf(out: Path, result: FrfResult) -> list:
    """frf.csv, frf.uff, frf.png, summary.json in ``out``; returns their paths.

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
    paths.append(write_frf_uff(out / "frf.uff", result.frequency, frf_uff_records(result),
                               result.case.describe()))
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
