"""The files of ``python -m beam_host free``: free.csv, free_empty.csv, free.png,
decay.png and summary.json from a :class:`beam_host.experiments.free.FreeResult` (the
computation is :mod:`beam_host.experiments.free`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from beam_host.files import write_csv, write_json

from beam_host.case import Case
from beam_host.experiments.free import TIP_DEFLECTION, FreeResult
from beam_host.reports.plots import decay_figure, free_vibration_figure

__all__ = ["write_free"]


def write_free(out: Path, case: Case, result: FreeResult) -> list:
    """The files of ``free``: free.csv, free_empty.csv, free.png, decay.png,
    summary.json.

    Parameters
    ----------
    out : path
        The folder; made if missing.
    case : Case
        The case the records are of (for the titles).
    result : FreeResult
        What :func:`compute_free` returned (f1 [Hz], zeta [-], energies [J]).
    """
    out, empty, loaded = Path(out), result.empty, result.loaded
    header = ["time", *loaded.point_names]
    paths = [write_csv(out / "free_empty.csv", header,
                       np.column_stack([empty.time, empty.acceleration])),
             write_csv(out / "free.csv", header,
                       np.column_stack([loaded.time, loaded.acceleration]))]
    paths.append(free_vibration_figure(
        out / "free.png", empty, loaded,
        f"Free vibration from {1000 * TIP_DEFLECTION:g} mm tip deflection ({case.describe()})"))
    paths.append(decay_figure(out / "decay.png", result))
    paths.append(write_json(out / "summary.json", result.summary()))
    return paths
