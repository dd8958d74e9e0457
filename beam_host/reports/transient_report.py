"""The files of ``python -m beam_host transient``: ``transient.csv`` (time first:
the acceleration at every point, the velocity at every hole and, with the exact
modal step, each damper's force) and ``transient.png`` (the tip's acceleration).
The computation is :func:`beam_host.experiments.time_history.transient`."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from beam_host.files import write_csv

from beam_host.reports.plots import finish_figure, pyplot
from beam_host.experiments.time_history import Transient

__all__ = ["write_transient"]


def write_transient(out, run: Transient, holes) -> list:
    """Write ``run`` into the folder ``out``; return the paths.

    Parameters
    ----------
    out : path
        The results folder (made if missing).
    run : Transient
        The time history.
    holes : sequence of str
        The holes' names, for the columns.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    header = ["time"] + [f"a_{p}" for p in run.point_names] + [f"v_{h}" for h in holes]
    columns = [run.time[:, None], run.acceleration, run.hole_velocity]
    if not np.all(np.isnan(run.damper_force)):
        header += [f"F_{h}" for h in holes]
        columns.append(run.damper_force)
    comments = [f"integrator {run.integrator}, coupling {run.coupling}, step {run.step!r} s, "
                f"excitation {run.frequency!r} Hz; a [m/s2], v [m/s], F [N], time [s]"]
    csv_path = write_csv(out / "transient.csv", header, np.hstack(columns), comments)
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 3.5))
    tip = len(run.point_names) - 1
    ax.plot(run.time, run.acceleration[:, tip], lw=0.8)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(f"a at {run.point_names[tip]} [m/s²]")
    ax.grid(alpha=0.3)
    png = finish_figure(fig, out / "transient.png",
                        f"{run.integrator}, {run.coupling} coupling, h = {run.step:g} s, "
                        f"{run.frequency:g} Hz")
    return [csv_path, png]
