"""``python -m damper_fmu dem``: a DEM describing-function table (damper-model.md
sections 10 and 10.1).

The points are frequencies × velocity amplitudes (``--amplitudes``) or
frequencies × Γ (``--gammas``: each frequency its own amplitudes V = Γ g/ω),
each run at every grain size given (largest first) and on ``pours`` pours.
Every size is poured once per pour seed, and its points start from that bed.
Pours and points run over local processes (``workers``, one per core by
default) or a Dask cluster (``scheduler``). Each finished run is recorded at
once in ``dem.json`` (rewritten atomically, with the pours' restarts beside it
in ``pours/``): an interrupted run keeps what it finished, and a rerun skips
it. The outputs, rewritten as runs finish:

- ``convergence.csv``: one row per point and grain size (its pours combined);
- ``table.csv``: one row per point, extrapolated to the powder's own diameter
  in x = d/D (:func:`damper_fmu.dem_stats.extrapolate`) with ``coarse_error``
  (blank with a single size: not converged);
- ``dem.png`` (η = c/(m_p ω) against Γ beside the closed forms) and, with
  several sizes, ``convergence.png`` (c against d/D), at the end.

Until the last point is in, ``table.csv`` and ``convergence.csv`` carry ``#
partial: K of N points`` and ``dem.json`` ``"partial": true`` (a killed run's
files say so; every table reader refuses a partial table). A ``table.csv`` or
``dem.json`` in ``out`` that cannot be read is an error, never overwritten.
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
from dataclasses import asdict, replace
from pathlib import Path

from .dem import DemError, DemPoint, DemSettings, Pour, check_grains, combine, \
    measure_point, pour, steps_per_contact
from .dem_engine import engine_version
from .component.bed import describing_function
from .component.model import DamperParameters, evaluate, particle_mass
from .dem_stats import extrapolate
from .jobs import as_completed
from .results import atomic_path, output_lock, write_csv, write_json

__all__ = ["TABLE_COLUMNS", "CONVERGENCE_COLUMNS", "read_done", "read_setup", "points",
           "run_table", "dem_figure"]

#: table.csv's columns (damper-model.md section 10, coarse_error after std_error), then
#: this tool's: the gas's share of the dissipation (at the finest size).
TABLE_COLUMNS = ("frequency", "velocity_amplitude", "gamma", "damping", "added_mass",
                 "energy_per_cycle", "std_error", "coarse_error", "bed_rests", "gas_share")
#: convergence.csv's columns (interfaces.md round 4), then this tool's extras.
CONVERGENCE_COLUMNS = ("frequency", "velocity_amplitude", "grain_diameter", "grains",
                       "damping", "added_mass", "std_error", "pours", "gamma", "cycles",
                       "bulk_packing", "headspace", "mass_scale", "converged")

#: The header lines of a table.csv that say how it was made ("# key: value").
_MADE_BY, _SETUP, _PARTIAL = "made by", "setup", "partial"


def points(frequencies, amplitudes=None, gammas=None, gravity: float = 9.81) -> list:
    """The (f, V) points: every frequency with every amplitude, or with every Γ
    (V = Γ g / (2π f))."""
    if (amplitudes is None) == (gammas is None):
        raise DemError("give either amplitudes or gammas")
    out = []
    for f in frequencies:
        for x in (amplitudes if gammas is None else gammas):
            v = float(x) if gammas is None else float(x) * gravity / (2.0 * math.pi * float(f))
            out.append((float(f), v))
    return sorted(set(out))


def _setup(p: DamperParameters, settings: DemSettings, diameters: list) -> dict:
    """What a table's points share: the parameters, the DEM settings (MPI ranks aside:
    they change how a point runs, not what it is) and the grain sizes."""
    kept = {k: v for k, v in asdict(settings).items() if k not in ("mpi", "grain_diameter")}
    return dict(parameters=asdict(p), settings=kept, grain_diameters=list(diameters))


def _header(command: str, setup: dict) -> list:
    return [f"{_MADE_BY}: {command or '(the Python API)'}",
            f"engine: {engine_version()}",
            f"{_SETUP}: {json.dumps(setup, sort_keys=True)}"]


def _unreadable(path: Path, err: Exception) -> DemError:
    why = (err.strerror if isinstance(err, OSError) and err.strerror
           else "not UTF-8 text" if isinstance(err, UnicodeDecodeError)
           else f"not what dem writes: {err}")
    return DemError(f"--out {str(path.parent)!r}: its {path.name} cannot be read ({why}); "
                    "move it away, or give another --out")


def read_setup(path: Path) -> dict | None:
    """The ``# setup:`` header of a table.csv (None if it has none); a file that
    cannot be read or whose header does not parse is a DemError naming it."""
    path = Path(path)
    if not path.exists():
        return None
    try:
        with open(path, encoding="utf-8") as f:
            for line in f:
                if line.startswith(f"# {_SETUP}: "):
                    setup = json.loads(line[len(f"# {_SETUP}: "):])
                    if not isinstance(setup, dict):
                        raise ValueError("its setup line is not a JSON object")
                    return setup
                if not line.startswith("#"):
                    break
    except (OSError, ValueError) as err:          # UnicodeDecodeError is a ValueError
        raise _unreadable(path, err) from None
    return None


def read_done(path: Path) -> tuple:
    """The rows of a table.csv: ({(frequency, amplitude): {column: value}}, setup)."""
    path = Path(path)
    if not path.exists():
        return {}, None
    setup = read_setup(path)
    try:
        with open(path, newline="", encoding="utf-8") as f:
            reader = csv.DictReader(line for line in f if not line.startswith("#"))
            rows = {(float(r["frequency"]), float(r["velocity_amplitude"])): r
                    for r in reader}
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise _unreadable(path, err) from None
    return rows, setup


def _check_setup(path: Path, found, wanted: dict) -> None:
    """A rerun adds points only to a table of the same hole, powder and settings."""
    if found is None or found == wanted:
        return
    differ = sorted(f"{group}.{k}" for group in ("parameters", "settings")
                    for k in wanted[group] if found.get(group, {}).get(k) != wanted[group][k])
    if found.get("grain_diameters") != wanted["grain_diameters"]:
        differ.append("grain diameters")
    raise DemError(f"{path} was made with other {', '.join(differ) or 'settings'} "
                   f"than asked now; give another --out, or the same settings")


def _pour_job(params: dict, settings: DemSettings, seed: int) -> Pour:
    return pour(DamperParameters(**params), settings, seed)


def _point_job(params: dict, settings: DemSettings, bed: Pour, f: float, v: float) -> DemPoint:
    return measure_point(DamperParameters(**params), bed, f, v, settings)


def _map(jobs: list, workers: int, scheduler: str | None):
    """(key, result) as each job (key, function, args) finishes (damper_fmu.jobs)."""
    calls = [(fn, args) for _, fn, args in jobs]
    for i, result in as_completed(_call, calls, workers, scheduler):
        yield jobs[i][0], result


def _call(fn, args):
    return fn(*args)


def _pour_files(out: Path, d: float, seed: int) -> tuple:
    """(the pour's details, its restart) in ``out/pours``."""
    base = f"d{d!r}-seed{seed}"
    return out / "pours" / f"{base}.json", out / "pours" / f"{base}.restart"


def _load_pours(out: Path, diameters, seeds) -> dict:
    found = {}
    for d in diameters:
        for seed in seeds:
            meta, data = _pour_files(out, d, seed)
            if meta.exists() and data.exists():
                try:            # a damaged pour is poured again (each is written atomically)
                    info = json.loads(meta.read_text())
                    restart = data.read_bytes()
                    if hashlib.sha256(restart).hexdigest() == info.pop("sha256", None):
                        found[(d, seed)] = Pour(restart=restart, **info)
                except (OSError, ValueError, TypeError, AttributeError):
                    continue
    return found


def _save_pour(out: Path, bed: Pour) -> None:
    meta, data = _pour_files(out, bed.grain_diameter, bed.seed)
    with atomic_path(data) as tmp:
        tmp.write_bytes(bed.restart)
    info = {k: v for k, v in asdict(bed).items() if k != "restart"}
    info["sha256"] = hashlib.sha256(bed.restart).hexdigest()
    write_json(meta, info)


def _key(f: float, v: float, d: float, seed: int) -> tuple:
    return (float(f), float(v), float(d), int(seed))


def _previous_runs(path: Path, setup: dict) -> dict:
    """The runs a dem.json of the same setup holds: {(f, V, d, seed): details}."""
    if not path.exists():
        return {}
    try:
        info = json.loads(path.read_text(encoding="utf-8"))
        if not isinstance(info, dict):
            raise ValueError("not a JSON object")
    except (OSError, ValueError) as err:        # never overwrite runs it may hold
        raise _unreadable(path, err) from None
    if info.get("setup") != setup:
        return {}
    return {_key(r["frequency"], r["velocity_amplitude"], r["grain_diameter"], r["seed"]): r
            for r in info.get("runs", [])}


def _as_point(details: dict) -> DemPoint:
    names = DemPoint.__dataclass_fields__
    return DemPoint(**{k: v for k, v in details.items() if k in names})


def _rows(p: DamperParameters, grid: list, diameters: list, seeds: list, runs: dict) -> tuple:
    """convergence.csv's and table.csv's rows from the runs finished so far (a point
    appears once all its pours, and in the table once all its sizes, are done)."""
    convergence, table, sizes = [], [], {}
    for f, v in grid:
        done = {}
        for d in diameters:
            pours = [runs.get(_key(f, v, d, s)) for s in seeds]
            if any(r is None for r in pours):
                continue
            point = combine([_as_point(r) for r in pours])
            done[d] = point
            convergence.append([f, v, d, point.grains, point.damping, point.added_mass,
                                point.std_error, point.pours, point.gamma, point.cycles,
                                point.bulk_packing, point.headspace, point.mass_scale,
                                int(point.converged)])
        if len(done) < len(diameters):
            continue
        sizes[(f, v)] = done
        x = [d / p.hole_diameter for d in diameters]
        x0 = p.particle_diameter / p.hole_diameter
        c = extrapolate(x, [done[d].damping for d in diameters],
                        [done[d].std_error for d in diameters], x0)
        m = extrapolate(x, [done[d].added_mass for d in diameters],
                        [0.0] * len(diameters), x0)
        damping, coarse = c.value, c.coarse_error
        if damping < 0.0:                      # a bed at rest: c is 0 within the error
            coarse, damping = max(coarse or 0.0, -damping), 0.0
        finest = done[min(diameters)]
        w = 2.0 * math.pi * f
        share = finest.gas_power / finest.wall_power if finest.wall_power > 0 else 0.0
        table.append([f, v, v * w / p.gravity, damping, m.value,
                      math.pi * damping * v * v / w, c.std_error,
                      "" if coarse is None else coarse, int(finest.bed_rests),
                      min(max(share, 0.0), 1.0)])
    return convergence, table, sizes


def run_table(out: Path, params: dict, frequencies: list, amplitudes: list | None,
              settings: DemSettings, diameters: list | None = None,
              gammas: list | None = None, workers: int = 1, scheduler: str | None = None,
              progress=None, command: str = "", warn=None) -> list:
    """Compute the missing pours and points and write the outputs (module doc).

    Parameters
    ----------
    out : path
        The output folder (made if missing); its dem.json gives the runs already
        done.
    params : dict
        The damper parameters (FMU names, SI), over DamperParameters' defaults.
    frequencies : list of float
        f [Hz].
    amplitudes, gammas : list of float
        V [m/s], or Γ [-] (one of them).
    settings : DemSettings
        Modulus, cycles, error asked, pours, MPI ranks (its grain_diameter is the
        size when ``diameters`` is not given).
    diameters : list of float, optional
        The grain sizes [m] (a convergence run with two or more).
    workers : int
        Local processes [-].
    scheduler : str, optional
        A dask.distributed scheduler's address (takes precedence over workers).
    progress : tqdm-like, optional
        Advanced by one per run (a point at one size on one pour).
    command : str
        The command line, written into the headers.
    warn : callable, optional
        Called with one line for each doubtful point; default :func:`warnings.warn`.

    Returns
    -------
    list of Path
        The files written.

    Raises
    ------
    OutputError
        If another command is writing into ``out`` now (its lock is held).
    """
    p = DamperParameters(**params)
    diameters = sorted({float(d) for d in (diameters or [settings.grain_diameter
                                                         or p.particle_diameter])},
                       reverse=True)
    for d in diameters:
        check_grains(p, replace(settings, grain_diameter=d))
    if settings.steps_per_contact is None:
        settings = replace(settings, steps_per_contact=steps_per_contact(
            p, replace(settings, grain_diameter=diameters[-1])))
    with output_lock(out):
        return _run_table(Path(out), p, params, settings, diameters, frequencies, amplitudes,
                          gammas, workers, scheduler, progress, command, warn)


def _run_table(out, p, params, settings, diameters, frequencies, amplitudes, gammas, workers,
               scheduler, progress, command, warn) -> list:
    import warnings

    run = _TableRun(out, params, settings, diameters, command)
    grid = points(frequencies, amplitudes, gammas, p.gravity)
    todo = [(f, v, d, s) for d in diameters for f, v in grid for s in run.seeds
            if _key(f, v, d, s) not in run.runs]
    run.grid = sorted(set(grid) | {(k[0], k[1]) for k in run.runs})
    if progress is not None:
        progress.update(len(grid) * len(diameters) * len(run.seeds) - len(todo))
    run.pour(sorted({(d, s) for _, _, d, s in todo} - set(run.beds), reverse=True), workers,
             scheduler)
    run.measure(todo, workers, scheduler, warn or warnings.warn, progress)
    return run.finish()


class _TableRun:
    """One dem command's state: the setup, the pours and runs done, the outputs."""

    def __init__(self, out: Path, params: dict, settings: DemSettings, diameters: list,
                 command: str):
        self.out, self.params, self.settings, self.command = out, params, settings, command
        self.p = DamperParameters(**params)
        self.diameters = diameters
        self.seeds = [settings.seed + k for k in range(settings.pours)]
        self.setup = _setup(self.p, settings, diameters)
        _check_setup(out / "table.csv", read_setup(out / "table.csv"), self.setup)
        self.comments = _header(command, self.setup)
        self.runs = _previous_runs(out / "dem.json", self.setup)
        self.beds = _load_pours(out, diameters, self.seeds)
        self.grid = []

    def pour(self, wanted: list, workers: int, scheduler) -> None:
        jobs = [((d, s), _pour_job, (self.params, replace(self.settings, grain_diameter=d), s))
                for d, s in wanted]
        for (d, s), bed in _map(jobs, workers, scheduler):
            self.beds[(d, s)] = bed
            _save_pour(self.out, bed)

    def measure(self, todo: list, workers: int, scheduler, warn, progress) -> None:
        jobs = [((f, v, d, s), _point_job,
                 (self.params, replace(self.settings, grain_diameter=d), self.beds[(d, s)], f,
                  v)) for f, v, d, s in todo]
        for (f, v, d, s), point in _map(jobs, workers, scheduler):
            for problem in point.problems():
                warn(f"f = {f:g} Hz, V = {v:g} m/s, d = {1e3 * d:g} mm, seed {s}: {problem}")
            self.runs[_key(f, v, d, s)] = dict(point.to_dict(), seed=s)
            self.write(partial=True)
            if progress is not None:
                progress.update(1)

    def write(self, partial: bool = False) -> list:
        """dem.json, convergence.csv and table.csv from the runs so far; ``partial``
        (the command has not finished): marked so in each (``# partial: K of N
        points``, and ``partial``, ``points_done``, ``points`` in dem.json), so that
        no reader takes them for whole."""
        convergence, table, _ = _rows(self.p, self.grid, self.diameters, self.seeds, self.runs)
        comments = list(self.comments)
        if partial:
            comments.append(f"{_PARTIAL}: {len(table)} of {len(self.grid)} points")
        info = dict(command=self.command, engine=engine_version(), setup=self.setup,
                    partial=partial, points_done=len(table), points=len(self.grid),
                    powder_mass=particle_mass(self.p),
                    pours=[{k: v for k, v in asdict(b).items() if k != "restart"}
                           for _, b in sorted(self.beds.items())],
                    runs=[self.runs[k] for k in sorted(self.runs)])
        return [write_json(self.out / "dem.json", info),
                write_csv(self.out / "convergence.csv", list(CONVERGENCE_COLUMNS),
                          convergence, comments),
                write_csv(self.out / "table.csv", list(TABLE_COLUMNS), table, comments)]

    def finish(self) -> list:
        paths = self.write()
        _, table, sizes = _rows(self.p, self.grid, self.diameters, self.seeds, self.runs)
        paths.append(dem_figure(self.out / "dem.png", self.p, table))
        if len(self.diameters) > 1:
            paths.append(convergence_figure(self.out / "convergence.png", self.p, sizes, table))
        return paths


def _eta_axes(ax, label: str):
    ax.set_xscale("log")
    ax.set_yscale("symlog", linthresh=1e-3)
    ax.set_xlabel(label)
    ax.set_ylabel("η = c / (m_p ω) [–]")
    ax.grid(which="both", alpha=0.3)


def dem_figure(path: Path, p: DamperParameters, rows: list) -> Path:
    """η = c/(m_p ω) against Γ: the table's points (error bars: statistical plus
    coarse-graining), the paper's model and the bouncing bed at the same V and f."""
    fig, ax = _figure()
    m = particle_mass(p)
    for f in sorted({r[0] for r in rows}):
        sel = sorted((r for r in rows if r[0] == f), key=lambda r: r[2])
        w = 2 * math.pi * f
        g = [r[2] for r in sel]
        err = [(r[6] + (r[7] if r[7] != "" else 0.0)) / (m * w) for r in sel]
        line = ax.errorbar(g, [r[3] / (m * w) for r in sel], err, fmt="o-", ms=4,
                           capsize=2, label=f"DEM, {f:g} Hz")
        color = line[0].get_color()
        ax.plot(g, [evaluate(p, r[1], f).total / (m * w) for r in sel], ":", color=color,
                label=f"paper's model, {f:g} Hz")
        bed = replace(p, bed_model=1)
        ax.plot(g, [-describing_function(bed, r[1], f).real / (m * w) for r in sel], "--",
                color=color, label=f"bouncing bed, {f:g} Hz")
    _eta_axes(ax, "Γ = V ω / g [–]")
    ax.legend(fontsize=6, ncol=2)
    return _save(fig, path, "The powder by DEM against the closed forms")


def convergence_figure(path: Path, p: DamperParameters, sizes: dict, rows: list) -> Path:
    """η against d/D at every point, with the extrapolated value at the powder's d/D
    (error bar: statistical plus coarse-graining)."""
    fig, ax = _figure()
    m = particle_mass(p)
    x0 = p.particle_diameter / p.hole_diameter
    table = {(r[0], r[1]): r for r in rows}
    for (f, v), done in sorted(sizes.items()):
        w = 2 * math.pi * f
        ds = sorted(done)
        line = ax.errorbar([d / p.hole_diameter for d in ds],
                           [done[d].damping / (m * w) for d in ds],
                           [done[d].std_error / (m * w) for d in ds], fmt="o-", ms=3,
                           capsize=2, label=f"{f:g} Hz, Γ {v * w / p.gravity:.2g}")
        r = table[(f, v)]
        ax.errorbar([x0], [r[3] / (m * w)], [(r[6] + (r[7] or 0.0)) / (m * w)], fmt="s",
                    ms=4, capsize=3, color=line[0].get_color())
    ax.axvline(x0, color="k", lw=0.8, ls=":")
    _eta_axes(ax, "d / D (grain over hole diameter) [–]")
    ax.legend(fontsize=6, ncol=2)
    return _save(fig, path, "Convergence in grain size (squares: extrapolated)")


def _figure():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt.subplots(figsize=(7.5, 4.6))


def _save(fig, path: Path, title: str) -> Path:
    import matplotlib.pyplot as plt

    fig.suptitle(title)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
    return Path(path)
