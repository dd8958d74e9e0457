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
  in x = d/D (:func:`damper_fmu.dem.stats.extrapolate`) with ``coarse_error``
  (blank with a single size: not converged);
- ``dem.png`` (η = c/(m_p ω) against Γ beside the closed forms) and, with
  several sizes, ``convergence.png`` (c against d/D), at the end.

Until the last point is in, ``table.csv`` and ``convergence.csv`` carry ``#
partial: K of N points`` and ``dem.json`` ``"partial": true`` (a killed run's
files say so; every table reader refuses a partial table). A ``table.csv`` or
``dem.json`` in ``out`` that cannot be read is an error, never overwritten.
"""

from __future__ import annotations

import math
from dataclasses import asdict, replace
from pathlib import Path

from damper_fmu.dem.run import ETA_FLOOR, DemError, DemPoint, DemSettings, Pour, check_grains, combine, \
    contact_resonance, measure_point, pour, steps_per_contact, stiffen
from damper_fmu.dem.anchors import Anchors, read_anchors, widened
from damper_fmu.dem.engine import engine_version
from damper_fmu.component.model import DamperParameters, particle_mass
from damper_fmu.dem.files import PARTIAL, as_point, compatible, header, load_pours, \
    previous, read_done, read_setup, run_key, save_pour
from damper_fmu.dem.stats import choose_modulus, extrapolate, is_real_modulus
from damper_fmu.tools.jobs import as_completed
from damper_fmu.tools.results import output_lock, write_csv, write_json

__all__ = ["TABLE_COLUMNS", "CONVERGENCE_COLUMNS", "read_done", "read_setup", "points",
           "run_table", "ladder_runs", "LADDER_RATIO"]

#: table.csv's columns (damper-model.md section 10, coarse_error after std_error and
#: modulus_error after it), then this tool's: the gas's share of the dissipation (at the
#: finest size), the contact modulus the row ran at [Pa] and whether all its runs were
#: steady (1/0).
TABLE_COLUMNS = ("frequency", "velocity_amplitude", "gamma", "damping", "added_mass",
                 "energy_per_cycle", "std_error", "coarse_error", "modulus_error",
                 "bed_rests", "gas_share", "modulus", "steady")
#: convergence.csv's columns (interfaces.md round 4), then this tool's extras.
CONVERGENCE_COLUMNS = ("frequency", "velocity_amplitude", "grain_diameter", "grains",
                       "damping", "added_mass", "std_error", "pours", "gamma", "cycles",
                       "bulk_packing", "headspace", "mass_scale", "converged", "modulus",
                       "steady", "warmup_cycles")
#: A point runs its modulus ladder unless the bed's contact resonance at the softest
#: modulus is this many times its frequency or more (damper-model.md section 10.2).
LADDER_RATIO = 50.0



def points(frequencies, amplitudes=None, gammas=None, gravity: float = 9.81) -> list:
    """The (f, V) points: every frequency with every amplitude, or with every Γ
    (V = Γ g / (2π f)).

    Parameters
    ----------
    frequencies : sequence of float
        f [Hz].
    amplitudes : sequence of float, optional
        V [m/s].
    gammas : sequence of float, optional
        Γ [-].
    gravity : float
        g [m/s²].
    """
    if (amplitudes is None) == (gammas is None):
        raise DemError("give either amplitudes or gammas")
    out = []
    for f in frequencies:
        for x in (amplitudes if gammas is None else gammas):
            v = float(x) if gammas is None else float(x) * gravity / (2.0 * math.pi * float(f))
            out.append((float(f), v))
    return sorted(set(out))


def _setup(p: DamperParameters, settings: DemSettings, diameters: list, moduli: list) -> dict:
    """What a table's points share: the parameters, the DEM settings (MPI ranks aside:
    they change how a point runs, not what it is), the grain sizes and the moduli."""
    kept = {k: v for k, v in asdict(settings).items()
            if k not in ("mpi", "grain_diameter", "modulus")}
    return dict(parameters=asdict(p), settings=kept, grain_diameters=list(diameters),
                moduli=list(moduli))


def _check_setup(path: Path, found, wanted: dict) -> None:
    """A rerun adds points only to a table of the same hole, powder and settings (its
    grain sizes and moduli may change: each run keeps its own)."""
    if found is None or found == wanted:
        return
    differ = compatible(found, wanted)
    if differ:
        raise DemError(f"{path} was made with other {', '.join(sorted(differ))} "
                       f"than asked now; give another --out, or the same settings")


def _pour_job(params: dict, settings: DemSettings, seed: int, soft: Pour | None) -> Pour:
    p = DamperParameters(**params)
    return pour(p, settings, seed) if soft is None else stiffen(p, settings, soft)


def _point_job(params: dict, settings: DemSettings, bed: Pour, f: float, v: float) -> DemPoint:
    return measure_point(DamperParameters(**params), bed, f, v, settings)


def _map(jobs: list, workers: int, scheduler: str | None):
    """(key, result) as each job (key, function, args) finishes (damper_fmu.tools.jobs)."""
    calls = [(fn, args) for _, fn, args in jobs]
    for i, result in as_completed(_call, calls, workers, scheduler):
        yield jobs[i][0], result


def _call(fn, args):
    return fn(*args)


def _combined(runs: dict, f: float, v: float, d: float, seeds: list, modulus: float):
    """A point at one size and modulus, its pours combined (None until all are in)."""
    pours = [runs.get(run_key(f, v, d, s, modulus)) for s in seeds]
    return None if any(r is None for r in pours) else combine([as_point(r) for r in pours])


def ladder_runs(p: DamperParameters, f: float, moduli: list) -> bool:
    """Whether a point at ``f`` [Hz] runs the modulus ladder (the bed's contact
    resonance at the softest modulus below LADDER_RATIO f, and more than one
    modulus given)."""
    return len(moduli) > 1 and contact_resonance(p, moduli[0], p.particle_poisson) < LADDER_RATIO * f


def _choice(p: DamperParameters, settings: DemSettings, f: float, v: float, diameters: list,
            moduli: list, seeds: list, runs: dict):
    """(the modulus the point's sizes run at, its ModulusChoice or None) once known."""
    if not ladder_runs(p, f, moduli):
        return moduli[0], None
    coarse = [_combined(runs, f, v, diameters[0], seeds, e) for e in moduli]
    if any(q is None for q in coarse):
        return None, None
    floor = ETA_FLOOR * particle_mass(p) * 2.0 * math.pi * f
    choice = choose_modulus(moduli, [q.damping for q in coarse], [q.std_error for q in coarse],
                            floor, settings.rel_error, p.particle_modulus)
    return choice.modulus, choice


def _convergence_row(f: float, v: float, d: float, e: float, q: DemPoint) -> list:
    return [f, v, d, q.grains, q.damping, q.added_mass, q.std_error, q.pours, q.gamma,
            q.cycles, q.bulk_packing, q.headspace, q.mass_scale, int(q.converged), e,
            int(q.steady), "" if q.warmup_cycles is None else q.warmup_cycles]


def _rows(p: DamperParameters, settings: DemSettings, grid: list, diameters: list,
          moduli: list, seeds: list, runs: dict, anchors: Anchors = Anchors()) -> tuple:
    """convergence.csv's and table.csv's rows from the runs finished so far (a point
    appears once all its pours, and in the table once its modulus ladder and all
    its sizes at the chosen modulus, are done), with the ``anchors``' runs there
    (damper_fmu.dem.anchors: more sizes, or checks that widen coarse_error)."""
    convergence, table, sizes = [], [], {}
    for f, v in grid:
        for e in moduli:
            for d in diameters:
                q = _combined(runs, f, v, d, seeds, e)
                if q is not None:
                    convergence.append(_convergence_row(f, v, d, e, q))
        modulus, choice = _choice(p, settings, f, v, diameters, moduli, seeds, runs)
        if modulus is None:
            continue
        done = {d: _combined(runs, f, v, d, seeds, modulus) for d in diameters}
        if any(q is None for q in done.values()):
            continue
        extra, checks = anchors.at(f, v, modulus, p.particle_diameter)
        convergence += [_convergence_row(f, v, d, modulus, q) for d, q in extra.items()]
        done.update(extra)
        sizes[(f, v)] = done
        ds = sorted(done, reverse=True)
        x = [d / p.hole_diameter for d in ds]
        x0 = p.particle_diameter / p.hole_diameter
        c = extrapolate(x, [done[d].damping for d in ds], [done[d].std_error for d in ds], x0)
        m = extrapolate(x, [done[d].added_mass for d in ds], [0.0] * len(ds), x0)
        damping, coarse = c.value, widened(c.coarse_error, c.value, checks)
        if damping < 0.0:                      # a bed at rest: c is 0 within the error
            coarse, damping = max(coarse or 0.0, -damping), 0.0
        if choice is not None:
            modulus_error = choice.modulus_error
        else:                                  # one modulus: known only if it is the real one
            modulus_error = 0.0 if is_real_modulus(modulus, p.particle_modulus) else ""
        finest = done[ds[-1]]
        w = 2.0 * math.pi * f
        share = finest.gas_power / finest.wall_power if finest.wall_power > 0 else 0.0
        table.append([f, v, v * w / p.gravity, damping, m.value,
                      math.pi * damping * v * v / w, c.std_error,
                      "" if coarse is None else coarse, modulus_error,
                      int(finest.bed_rests), min(max(share, 0.0), 1.0), modulus,
                      int(all(q.steady for q in done.values()))])
    return convergence, table, sizes


def run_table(out: Path, params: dict, frequencies: list, amplitudes: list | None,
              settings: DemSettings, diameters: list | None = None,
              gammas: list | None = None, workers: int = 1, scheduler: str | None = None,
              progress=None, command: str = "", warn=None, moduli: list | None = None,
              anchors: list | None = None) -> list:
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
    moduli : list of float, optional
        The contact moduli [Pa] of the ladder (default ``settings.modulus`` alone):
        the coarsest size runs at each, and the finer sizes at the softest that
        agrees with the stiffer ones (:func:`damper_fmu.dem.stats.choose_modulus`),
        where the bed's contact resonance is below LADDER_RATIO f.
    anchors : list of str, optional
        Finished dem folders of the same hole, powder and settings at other grain
        sizes (:mod:`damper_fmu.dem.anchors`): their runs at the table's points
        join the rows' extrapolation, or widen their coarse_error.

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
    moduli = sorted({float(e) for e in (moduli or [settings.modulus])})
    for e in moduli:
        if not 0 < e < math.inf:
            raise DemError(f"modulus = {e!r}: finite, > 0 [Pa]")
    settings = replace(settings, modulus=moduli[0])
    for d in diameters:
        check_grains(p, replace(settings, grain_diameter=d))
    if settings.steps_per_contact is None:
        settings = replace(settings, steps_per_contact=steps_per_contact(
            p, replace(settings, grain_diameter=diameters[-1])))
    found = read_anchors(anchors, _setup(p, settings, diameters, moduli), diameters)
    with output_lock(out):
        return _run_table(Path(out), p, params, settings, diameters, moduli, frequencies,
                          amplitudes, gammas, workers, scheduler, progress, command, warn,
                          found)


def _run_table(out, p, params, settings, diameters, moduli, frequencies, amplitudes, gammas,
               workers, scheduler, progress, command, warn, anchors) -> list:
    import warnings

    run = _TableRun(out, params, settings, diameters, moduli, command, anchors)
    grid = points(frequencies, amplitudes, gammas, p.gravity)
    run.grid = sorted(set(grid) | {(k[0], k[1]) for k in run.runs})
    # first the ladder at the coarsest size (or, off the ladder, every size at the
    # softest modulus), then the finer sizes at each ladder point's chosen modulus
    first = [(f, v, d, s, e) for f, v in grid for s in run.seeds
             for d, e in ([(diameters[0], e) for e in moduli] if ladder_runs(p, f, moduli)
                          else [(d, moduli[0]) for d in diameters])]
    later = sum(1 for f, _ in grid if ladder_runs(p, f, moduli)) * (len(diameters) - 1) \
        * len(run.seeds)
    todo = [k for k in first if run_key(*k) not in run.runs]
    if progress is not None:
        progress.total = len(first) + later
        progress.update(len(first) - len(todo))
    run.pour(sorted({(d, s) for _, _, d, s, _ in todo} - set(run.beds), reverse=True),
             workers, scheduler)
    run.measure(todo, workers, scheduler, warn or warnings.warn, progress)
    second = []
    for f, v in grid:
        if ladder_runs(p, f, moduli):
            modulus, _ = _choice(p, settings, f, v, diameters, moduli, run.seeds, run.runs)
            second += [(f, v, d, s, modulus) for d in diameters[1:] for s in run.seeds]
    todo = [k for k in second if run_key(*k) not in run.runs]
    if progress is not None:
        progress.update(len(second) - len(todo))
    run.pour(sorted({(d, s) for _, _, d, s, _ in todo} - set(run.beds), reverse=True),
             workers, scheduler)
    run.measure(todo, workers, scheduler, warn or warnings.warn, progress)
    return run.finish()


class _TableRun:
    """One dem command's state: the setup, the pours and runs done, the outputs."""

    def __init__(self, out: Path, params: dict, settings: DemSettings, diameters: list,
                 moduli: list, command: str, anchors: Anchors = Anchors()):
        self.out, self.params, self.settings, self.command = out, params, settings, command
        self.p = DamperParameters(**params)
        self.diameters, self.moduli = diameters, moduli
        self.seeds = [settings.seed + k for k in range(settings.pours)]
        self.setup = _setup(self.p, settings, diameters, moduli)
        self.anchors = anchors
        if anchors.folders:
            self.setup["anchors"] = list(anchors.folders)
        _check_setup(out / "table.csv", read_setup(out / "table.csv"), self.setup)
        self.comments = header(command, self.setup)
        # the runs kept, and the pours' records for those whose restarts are not here
        self.runs, self.poured = previous(out / "dem.json", self.setup)
        beds = load_pours(out, diameters, self.seeds, settings.pour_modulus or settings.modulus)
        # a bed kept softer than the softest modulus is stiffened before it is used
        self.soft = {k: b for k, b in beds.items() if b.modulus < settings.modulus}
        self.beds = {k: b for k, b in beds.items() if k not in self.soft}
        self.grid = []
        self.table, self.sizes = [], {}         # the rows of the last write

    def pour(self, wanted: list, workers: int, scheduler) -> None:
        """Pour the beds ``wanted`` [(d, seed)], at the softest modulus (every modulus
        starts from them: a stiffer contact law settles them in the warm-up)."""
        jobs = [((d, s), _pour_job, (self.params, replace(self.settings, grain_diameter=d), s,
                                     self.soft.get((d, s)))) for d, s in wanted]
        for (d, s), bed in _map(jobs, workers, scheduler):
            self.beds[(d, s)] = bed
            save_pour(self.out, bed)

    def measure(self, todo: list, workers: int, scheduler, warn, progress) -> None:
        jobs = [((f, v, d, s, e), _point_job,
                 (self.params, replace(self.settings, grain_diameter=d, modulus=e),
                  self.beds[(d, s)], f, v)) for f, v, d, s, e in todo]
        for (f, v, d, s, e), point in _map(jobs, workers, scheduler):
            for problem in point.problems():
                warn(f"f = {f:g} Hz, V = {v:g} m/s, d = {1e3 * d:g} mm, E = {e:.3g} Pa, "
                     f"seed {s}: {problem}")
            self.runs[run_key(f, v, d, s, e)] = dict(point.to_dict(), seed=s, modulus=e)
            self.write(partial=True)
            if progress is not None:
                progress.update(1)

    def write(self, partial: bool = False) -> list:
        """dem.json, convergence.csv and table.csv from the runs so far; ``partial``
        (the command has not finished): marked so in each (``# partial: K of N
        points``, and ``partial``, ``points_done``, ``points`` in dem.json), so that
        no reader takes them for whole."""
        convergence, table, self.sizes = _rows(self.p, self.settings, self.grid,
                                               self.diameters, self.moduli, self.seeds,
                                               self.runs, self.anchors)
        self.table = table
        comments = list(self.comments) + [self.cost()]
        if partial:
            comments.append(f"{PARTIAL}: {len(table)} of {len(self.grid)} points")
        info = dict(command=self.command, engine=engine_version(), setup=self.setup,
                    partial=partial, points_done=len(table), points=len(self.grid),
                    powder_mass=particle_mass(self.p),
                    pours=[record for _, record in sorted(self._pours().items())],
                    runs=[self.runs[k] for k in sorted(self.runs)])
        return [write_json(self.out / "dem.json", info),
                write_csv(self.out / "convergence.csv", list(CONVERGENCE_COLUMNS),
                          convergence, comments),
                write_csv(self.out / "table.csv", list(TABLE_COLUMNS), table, comments)]

    def _pours(self) -> dict:
        """{(d, seed): a pour's record}: the beds here, and those only dem.json recorded."""
        here = {k: {n: v for n, v in asdict(b).items() if n != "restart"}
                for k, b in self.beds.items()}
        return {**self.poured, **here}

    def cost(self) -> str:
        """The ``# cost:`` header line: the runs' and pours' time, and the stiffer
        moduli's share of it."""
        runs = sum(r.get("wall_time", 0.0) for r in self.runs.values())
        stiffer = sum(r.get("wall_time", 0.0) for k, r in self.runs.items()
                      if k[4] > self.moduli[0])
        pours = sum(float(b.get("wall_time", 0.0)) for b in self._pours().values())
        ranks = self.settings.mpi
        anchors = (f"; and {self.anchors.wall_time:.0f} s in the --anchor runs"
                   if self.anchors.folders else "")
        return (f"cost: {runs + pours:.0f} s of run time at {ranks} MPI rank(s) a run "
                f"({pours:.0f} s pouring; {stiffer:.0f} s at the moduli above "
                f"{self.moduli[0]:.3g} Pa){anchors}")

    def finish(self) -> list:
        paths = self.write()
        table, sizes = self.table, self.sizes
        from damper_fmu.dem.figures import convergence_figure, dem_figure

        paths.append(dem_figure(self.out / "dem.png", self.p, table))
        if len(self.diameters) > 1:
            paths.append(convergence_figure(self.out / "convergence.png", self.p, sizes, table))
        return paths
