"""``python -m damper_fmu dem``: a DEM describing-function table over a grid of
frequencies and velocity amplitudes (damper-model.md section 10).

Every grid point is an independent LAMMPS run (:func:`damper_fmu.dem.run_point`).
The points run over local processes (``workers``) or a Dask cluster
(``scheduler``), and each finished point is added to ``table.csv`` at once
(the file is rewritten atomically). An interrupted run therefore keeps the
points already done, and a rerun skips them. ``dem.json`` (settings, engine
version, and per point the bed geometry, overlaps, energy balance, wall time)
is rewritten with each point too, and keeps the points of earlier runs;
``dem.png`` (η = c/(m_p ω) against Γ, beside the paper's model and the
bouncing bed) is written at the end.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import asdict, replace
from pathlib import Path

from .dem import TABLE_COLUMNS, DemError, DemSettings, engine_version, run_point
from .model import DamperParameters, particle_mass
from .results import write_csv, write_json

__all__ = ["read_done", "run_table", "dem_figure"]


#: The header lines of a table.csv that say how it was made ("# key: value").
_MADE_BY, _SETUP = "made by", "setup"


def _header(command: str, p: DamperParameters, settings: DemSettings) -> list:
    """table.csv's comment lines: the command, and the setup its points share
    (the MPI ranks aside: they change how a point runs, not what it is)."""
    setup = dict(parameters=asdict(p),
                 settings={k: v for k, v in asdict(settings).items() if k != "mpi"})
    return [f"{_MADE_BY}: {command or '(the Python API)'}",
            f"engine: {engine_version()}",
            f"{_SETUP}: {json.dumps(setup, sort_keys=True)}"]


def read_done(path: Path) -> tuple:
    """The points already in a table.csv: ({(frequency, amplitude): row}, setup),
    with setup the parameters and settings its header records (None if none)."""
    path = Path(path)
    if not path.exists():
        return {}, None
    setup = None
    with open(path, newline="") as f:
        lines = [line for line in f]
    for line in lines:
        if line.startswith(f"# {_SETUP}: "):
            setup = json.loads(line[len(f"# {_SETUP}: "):])
    reader = csv.reader(line for line in lines if not line.startswith("#"))
    header = next(reader, None)
    if header is None or tuple(header[:len(TABLE_COLUMNS)]) != TABLE_COLUMNS:
        return {}, setup
    return {(float(r[0]), float(r[1])): [float(x) for x in r[:-1]] + [int(float(r[-1]))]
            for r in reader if r}, setup


def _check_setup(path: Path, found, wanted: dict) -> None:
    """A rerun adds points only to a table of the same hole, powder and settings."""
    if found is None or found == wanted:
        return
    differ = sorted(f"{group}.{k}" for group in wanted for k in wanted[group]
                    if found.get(group, {}).get(k) != wanted[group][k])
    raise DemError(f"{path} was made with other {', '.join(differ) or 'settings'} "
                   f"than asked now; give another --out, or the same settings")


def _previous_details(path: Path, done: dict) -> dict:
    """The details (dem.json's points) of the points already in the table."""
    if not path.exists():
        return {}
    try:
        points = json.loads(path.read_text()).get("points", [])
    except (OSError, ValueError):
        return {}
    return {key: d for d in points
            if (key := (float(d["frequency"]), float(d["velocity_amplitude"]))) in done}


def _point(params: dict, f: float, v: float, settings: DemSettings):
    return run_point(DamperParameters(**params), f, v, settings)


def run_table(out: Path, params: dict, frequencies: list, amplitudes: list,
              settings: DemSettings, workers: int = 1, scheduler: str | None = None,
              progress=None, command: str = "", warn=None) -> tuple:
    """Compute the grid's missing points and write table.csv, dem.json, dem.png.

    Parameters
    ----------
    out : path
        The output folder (made if missing); a table.csv there gives the points
        already done.
    params : dict
        The damper parameters (FMU names, SI), over DamperParameters' defaults.
    frequencies, amplitudes : list of float
        The grid: f [Hz] x V [m/s].
    settings : DemSettings
        Grain size, modulus, cycles, MPI ranks.
    workers : int
        Local processes [-].
    scheduler : str, optional
        A dask.distributed scheduler's address (takes precedence over workers).
    progress : tqdm-like, optional
        Advanced by one per point.
    command : str
        The command line, written into dem.json.
    warn : callable, optional
        Called with one line for each doubtful point (:meth:`DemPoint.problems`);
        default :func:`warnings.warn`.
    """
    import warnings

    warn = warn or warnings.warn
    out = Path(out)
    p = DamperParameters(**params)
    done, setup = read_done(out / "table.csv")
    comments = _header(command, p, settings)
    _check_setup(out / "table.csv", setup, json.loads(comments[-1].split(": ", 1)[1]))
    grid = [(float(f), float(v)) for f in frequencies for v in amplitudes]
    todo = [g for g in grid if g not in done]
    if progress is not None:
        progress.update(len(grid) - len(todo))
    details = _previous_details(out / "dem.json", done)

    def write_info() -> Path:
        info = dict(command=command, engine=engine_version(), parameters=asdict(p),
                    settings=asdict(settings), powder_mass=particle_mass(p),
                    points=[details[k] for k in sorted(details)],
                    reused=len(grid) - len(todo))
        return write_json(out / "dem.json", info)

    def record(key, point):
        for problem in point.problems():
            warn(f"f = {key[0]:g} Hz, V = {key[1]:g} m/s: {problem}")
        done[key] = point.row()
        details[key] = point.to_dict()
        rows = [done[k] for k in sorted(done)]
        write_csv(out / "table.csv", list(TABLE_COLUMNS), rows, comments)
        write_info()                  # each point's details kept, as its row is
        if progress is not None:
            progress.update(1)

    for key, point in _map(params, todo, settings, workers, scheduler):
        record(key, point)
    paths = [out / "table.csv", write_info()]
    paths.append(dem_figure(out / "dem.png", p, [done[k] for k in sorted(done)]))
    return paths


def _map(params, todo, settings, workers, scheduler):
    """(key, DemPoint) as each point finishes."""
    if scheduler is not None:
        from dask.distributed import Client, as_completed

        with Client(scheduler) as client:
            futures = {client.submit(_point, params, f, v, settings, pure=False): (f, v)
                       for f, v in todo}
            for future in as_completed(futures):
                yield futures[future], future.result()
        return
    if workers <= 1 or len(todo) <= 1:
        for f, v in todo:
            yield (f, v), _point(params, f, v, settings)
        return
    from concurrent.futures import ProcessPoolExecutor, as_completed

    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = {pool.submit(_point, params, f, v, settings): (f, v) for f, v in todo}
        for future in as_completed(futures):
            yield futures[future], future.result()


def dem_figure(path: Path, p: DamperParameters, rows: list) -> Path:
    """η = c/(m_p ω) against Γ: the DEM's points (error bars: the statistical error),
    the paper's model and the bouncing bed at the same V and f."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .bed import describing_function
    from .model import evaluate
    from .results import atomic_path

    fig, ax = plt.subplots(figsize=(7.5, 4.6))
    m = particle_mass(p)
    for f in sorted({r[0] for r in rows}):
        sel = sorted((r for r in rows if r[0] == f), key=lambda r: r[2])
        w = 2 * math.pi * f
        g = [r[2] for r in sel]
        line = ax.errorbar(g, [r[3] / (m * w) for r in sel], [r[6] / (m * w) for r in sel],
                           fmt="o-", ms=4, capsize=2, label=f"DEM, {f:g} Hz")
        color = line[0].get_color()
        ax.plot(g, [evaluate(p, r[1], f).total / (m * w) for r in sel], ":", color=color,
                label=f"paper's model, {f:g} Hz")
        bed = replace(p, bed_model=1)
        ax.plot(g, [-describing_function(bed, r[1], f).real / (m * w) for r in sel], "--",
                color=color, label=f"bouncing bed, {f:g} Hz")
    ax.set_xscale("log")
    ax.set_yscale("symlog", linthresh=1e-3)
    ax.set_xlabel("Γ = V ω / g [–]")
    ax.set_ylabel("η = c / (m_p ω) [–]")
    ax.grid(which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.suptitle("The powder by DEM against the closed forms")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
    return Path(path)
