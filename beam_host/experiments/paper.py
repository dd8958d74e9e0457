"""``python -m beam_host run``, the computation: the paper's cases as named jobs,
and its findings as plain functions of the typed results.

Free vibration (Fig. 3), FRFs at P6/P4/P5 for the paper's packing ratios
(Figs. 6-8), excitation at P5 (Fig. 9), the steel set (Fig. 10), a
time-domain co-simulation check of the frequency-domain FRF, the three
parameter studies (Figs. 11-13), the first screen (each model at the tip
and at P5) and the bouncing bed's map. :func:`compute_paper` runs the
independent jobs and returns a :class:`PaperRun`; :mod:`beam_host.reports.paper_report`
writes its files and report.md (its ``run_paper`` does both).
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass

import numpy as np

from damper_fmu.component import headspace
from damper_fmu.importer.describing import inertia_ratio

from beam_host.case import Case
from beam_host.dampers.dem_tables import matching_table
from beam_host.experiments.free import compute_free, first_two_frequencies
from beam_host.experiments.frf import FrfResult, compute_frf, sweep_frequencies
from beam_host.solvers.peaks import BAND
from beam_host.experiments.reading import MODEL_NAMES, accelerance_peak_ratio, dem_reason, \
    dem_verdict, verdict, zeta_from_peaks
from beam_host.experiments.studies import DEFAULT_VALUES, StudyResult, run_study
from beam_host.runtime import own

__all__ = ["compute_paper", "PaperRun", "PaperPlan", "headline_rows",
           "mode1_peak_shift", "findings", "FREE_PACKINGS", "FRF_PACKINGS", "P5_PACKINGS",
           "STEEL_PACKINGS"]

FREE_PACKINGS = (0.40, 0.80)
FRF_PACKINGS = (0.35, 0.57, 0.70, 0.80, 0.90)      # Figs. 6-8
P5_PACKINGS = (0.57, 0.80)                           # Fig. 9
STEEL_PACKINGS = (0.57, 0.80)                        # Fig. 10
STUDY_KINDS = ("packing", "density", "aspect")
#: The models the first screen always compares (bed_model 0 and 1); the DEM
#: table (2) joins them when the case names one or a shipped table fits it.
HEADLINE_MODELS = (0, 1)
#: bed_model -> the folder-name part of its headline files.
MODEL_KEYS = {0: "paper", 1: "bed", 2: "dem"}


def _tag(a: float) -> str:
    return f"a{round(100 * a):03d}"


def _progress(message: str) -> None:
    print(message, flush=True)


# ---------------------------------------------------------------------------
# Jobs: top-level functions (they travel to worker processes), data only
# ---------------------------------------------------------------------------

def _call(runtime, fn, args):
    return fn(runtime, *args)


def _free_job(runtime, case: Case, duration: float):
    return compute_free(case, duration, runtime)


def _frf_job(runtime, case: Case, freqs):
    return compute_frf(case, freqs, "hb", runtime)


def _check_job(runtime, case: Case, freqs):
    """The rig's protocol, not seeded by a harmonic balance (an independent
    check), and harmonic balance on the same frequencies: the FRFs on the grid
    (the check compares them there; its peaks are not refined)."""
    return compute_frf(case, freqs, "cosim", runtime, dwell="continue", refine=False), \
        compute_frf(case, freqs, "hb", runtime, refine=False)


def _study_job(runtime, case: Case, kind: str, values, modes: int):
    with warnings.catch_warnings():        # the skipped values are in the result
        warnings.simplefilter("ignore")
        return run_study(case, kind, values, point=6, modes=modes, runtime=runtime)


#: The bed map's axes: Gamma = V w / g, and the headspace in mm (the default hole).
MAP_GAMMAS = tuple(float(x) for x in np.geomspace(1.1, 30.0, 14))
MAP_PACKINGS = (0.05, 0.2, 0.35, 0.45, 0.52, 0.57)     # headspaces 11 ... 0.6 mm


def _bed_map_job(runtime, case: Case, frequency: float):
    """eta_bed of the bouncing bed over Gamma x headspace (packing) at ``frequency``,
    by its describing function (the damper package's own stepping)."""
    rows = []
    for packing in MAP_PACKINGS:
        p = case.with_options(packing_ratio=packing, bed_model=1).dampers[0]
        etas = [inertia_ratio(p, g * p.gravity / (2 * math.pi * frequency), frequency)
                for g in MAP_GAMMAS]
        rows.append((packing, headspace(p), etas))
    return rows


@dataclass(frozen=True)
class _FrfSet:
    name: str          # particle set
    excited: str       # "P6" or "P5"
    packing: float
    case: Case

    @property
    def key(self) -> str:
        return f"frf_{self.name}_{self.excited.lower()}_{_tag(self.packing)}"


@dataclass(frozen=True)
class PaperPlan:
    """The main job's cases and settings."""

    tungsten: Case
    frf_sets: tuple
    check_case: Case
    check_freqs: np.ndarray
    freqs: np.ndarray
    duration: float
    quick: bool
    table: str = ""        # bed_model 2's table ("" none): the case's, else a shipped one

    @property
    def models(self) -> tuple:
        """The first screen's models: 0 and 1, and 2 when there is a table."""
        return HEADLINE_MODELS + ((2,) if self.table else ())

    @classmethod
    def of(cls, case: Case, quick: bool) -> "PaperPlan":
        tungsten = case.with_options(particle_set="tungsten") \
            if "tungsten" in case.particle_sets else case
        sets = [_FrfSet("tungsten", "P6", a, tungsten.with_options(packing_ratio=a,
                                                                    excite_point=6))
                for a in FRF_PACKINGS]
        sets += [_FrfSet("tungsten", "P5", a, tungsten.with_options(packing_ratio=a,
                                                                     excite_point=5))
                 for a in P5_PACKINGS]
        if "steel" in case.particle_sets:
            sets += [_FrfSet("steel", "P6", a, case.with_options(
                particle_set="steel", packing_ratio=a, excite_point=6))
                for a in STEEL_PACKINGS]
        table = tungsten.damper.table_file or matching_table(tungsten) or ""
        return cls(tungsten, tuple(sets), tungsten.with_options(packing_ratio=0.4),
                   np.arange(10.0, 14.01, 1.0) if quick else np.arange(9.0, 15.01, 0.5),
                   sweep_frequencies(1.0, 450.0, 10.0 if quick else 1.0),
                   1.1 if quick else 2.0, quick, str(table))

    def headline_points(self) -> tuple:
        """(name, number) of the excitation points of the first screen: the tip and P5."""
        return (("P6", 6), ("P5", 5))

    def headline_case(self, point: int, bed_model: int) -> Case:
        """The user's case (tungsten unless another set was asked for) excited at
        ``point`` under ``bed_model`` (2: the plan's table)."""
        case = self.tungsten.with_options(excite_point=point)
        if bed_model == 2:
            return case.with_options(bed_model=2, table=self.table)
        return case.with_options(bed_model=bed_model)

    def jobs(self) -> dict:
        """name -> (function, arguments) of every independent job (each function takes
        the runtime it runs on first)."""
        jobs = {f"free_{_tag(a)}": (_free_job, (self.tungsten.with_options(packing_ratio=a),
                                                self.duration))
                for a in FREE_PACKINGS}
        jobs.update({s.key: (_frf_job, (s.case, self.freqs)) for s in self.frf_sets})
        jobs["cosim_check"] = (_check_job, (self.check_case, self.check_freqs))
        fill = self.tungsten.with_options(packing_definition=1)
        for kind in STUDY_KINDS:
            values = DEFAULT_VALUES[kind][1::2] if self.quick else DEFAULT_VALUES[kind]
            jobs[f"study_{kind}"] = (_study_job, (self.tungsten, kind, values,
                                                  2 if self.quick else 3))
            # the same finding under the other reading of the packing ratio (mode 1)
            other = fill if self.tungsten.damper.packing_definition == 0 \
                else self.tungsten.with_options(packing_definition=0)
            jobs[f"reading_{kind}"] = (_study_job, (other, kind, values, 1))
        for excited, point in self.headline_points():
            for model in self.models:
                jobs[f"headline_{excited.lower()}_{model}"] = (_frf_job, (
                    self.headline_case(point, model), self.freqs))
        bed = self.tungsten.with_options(bed_model=1)
        jobs["bed_packing"] = (_study_job, (bed, "packing", DEFAULT_VALUES["packing"], 1))
        jobs["bed_map"] = (_bed_map_job, (self.tungsten, 12.0))
        return jobs


# ---------------------------------------------------------------------------
# The typed results, and the paper's findings as functions of them
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class PaperRun:
    """What :func:`compute_paper` computed, each job's typed result.

    Attributes
    ----------
    plan : PaperPlan
        The cases and settings.
    free : dict
        packing ratio -> :class:`~beam_host.experiments.free.FreeResult`.
    frf : dict
        a FRF set's key (``PaperPlan.frf_sets``) -> :class:`~beam_host.experiments.frf.FrfResult`.
    cosim_check : tuple
        (stepped sine, harmonic balance) :class:`~beam_host.experiments.frf.FrfResult` on the
        check's frequencies.
    studies, readings : dict
        kind -> :class:`~beam_host.experiments.studies.StudyResult`, under the case's reading of
        the packing ratio and under the other one.
    headline : dict
        (excited point's name, bed_model) -> :class:`~beam_host.experiments.frf.FrfResult`.
    bed_packing : StudyResult
        The packing study under the bouncing bed.
    bed_map : list
        (packing ratio, headspace [m], η_bed at each of :data:`MAP_GAMMAS`).
    elapsed : float
        Wall time of the jobs [s].
    """

    plan: PaperPlan
    free: dict
    frf: dict
    cosim_check: tuple
    studies: dict
    readings: dict
    headline: dict
    bed_packing: StudyResult
    bed_map: list
    elapsed: float

    @classmethod
    def of(cls, plan: PaperPlan, results: dict, elapsed: float) -> "PaperRun":
        """From :meth:`PaperPlan.jobs`' names and their results."""
        return cls(plan, {a: results[f"free_{_tag(a)}"] for a in FREE_PACKINGS},
                   {s.key: results[s.key] for s in plan.frf_sets}, results["cosim_check"],
                   {k: results[f"study_{k}"] for k in STUDY_KINDS},
                   {k: results[f"reading_{k}"] for k in STUDY_KINDS},
                   {(excited, m): results[f"headline_{excited.lower()}_{m}"]
                    for excited, _ in plan.headline_points() for m in plan.models},
                   results["bed_packing"], results["bed_map"], elapsed)


#: The first screen's rows' keys, headline_<point>.csv's columns.
HEADLINE_KEYS = ("mode", "point", "model", "a_f", "frequency_empty", "a_p",
                 "frequency_loaded", "drop_percent", "drop_db", "gamma", "eta_bed", "verdict",
                 "gas_share")


def headline_rows(result: FrfResult, bed_model: int, points, table=None,
                  gravity: float = 9.81) -> list:
    """The first screen's rows of one FRF result (dicts of :data:`HEADLINE_KEYS`):
    per mode and point in ``points`` (names), the refined empty and loaded peaks,
    the drop in % and dB, Γ and η_bed at the loaded peak, the verdict
    (:mod:`beam_host.experiments.reading`) and the gas's share of the bed's
    damping there (blank, ``None``, where no gas acts). With ``table`` (the DEM
    table's :class:`~damper_fmu.component.DescribingTable`) the DEM's rows get
    :func:`~beam_host.experiments.reading.dem_verdict`'s verdict.

    Parameters
    ----------
    gravity : float
        g [m/s²].
    """
    rows = []
    for pk in result.peaks:
        if pk.point_name not in points:
            continue
        d = result.diagnostic(pk.mode, pk.point)
        rows.append(dict(mode=pk.mode, point=pk.point_name, model=MODEL_NAMES[bed_model],
                         a_f=pk.a_f, frequency_empty=pk.frequency_empty,
                         a_p=pk.a_p, frequency_loaded=pk.frequency_loaded,
                         drop_percent=pk.reduction_percent, drop_db=pk.reduction_db,
                         gamma=d.gamma, eta_bed=d.eta_bed, gas_share=d.gas_share,
                         verdict=dem_verdict(table, d.gamma, pk.frequency_loaded, gravity)
                         if bed_model == 2 and table is not None
                         else verdict(bed_model, d.gamma, d.eta_bed),
                         reason=dem_reason(table, d.gamma, pk.frequency_loaded, gravity)
                         if bed_model == 2 and table is not None
                         and (table.setup or {}).get("source") != "measured" else ""))
    return rows


def mode1_peak_shift(case: Case, result: FrfResult) -> dict:
    """Mode 1 at P6 of one FRF result, read as one damped mode: the loaded natural
    frequency (the powder riding) f_n, the peak's frequency f_p, the damping
    ratio the drop implies (:func:`beam_host.experiments.reading.zeta_from_peaks`), the
    one-mode prediction f_n / sqrt(1 - 2 ζ²), and whether f_p lies at the edge
    of the peak search (no peak inside it)."""
    pk = next(p for p in result.peaks if p.mode == 1 and p.point == 6)
    f_n = first_two_frequencies(case)["loaded"][0]
    zeta = zeta_from_peaks(case.zeta, pk.a_f, pk.a_p)
    return dict(f_n=f_n, f_p=pk.frequency_loaded, zeta=zeta,
                predicted=f_n * accelerance_peak_ratio(zeta),
                at_edge=pk.frequency_loaded >= (1 + BAND) * f_n * (1 - 1e-6))


def _trend(study: StudyResult, mode: int = 1) -> tuple:
    """(values, Δa, Δa/m_p, peaks) of one mode, by increasing value."""
    rows = sorted(study.of_mode(mode), key=lambda r: r.value)
    return [r.value for r in rows], [r.peak.delta_a for r in rows], \
        [r.peak.delta_a_per_mass for r in rows], [r.peak for r in rows]


def findings(studies: dict) -> list:
    """The paper's four findings (section 4) from mode 1 of the ``packing``,
    ``density`` and ``aspect`` :class:`~beam_host.experiments.studies.StudyResult`: a list of
    (finding, what the model gives, reproduced)."""
    out = []
    x, da, dam, _ = _trend(studies["packing"])
    spread = max(dam) / min(dam)
    out.append(("damping grows with packing ratio",
                f"Δa {da[0]:.1f} → {da[-1]:.1f} over α_p {x[0]:g}–{x[-1]:g}",
                all(b > a for a, b in zip(da, da[1:]))))
    out.append(("…with roughly constant Δa/m_p",
                f"Δa/m_p {dam[0]:.0f} → {dam[-1]:.0f} (max/min {spread:.2f})", spread < 1.25))
    x, da, _, _ = _trend(studies["density"])
    out.append(("higher particle density damps more",
                f"Δa {da[0]:.1f} → {da[-1]:.1f} over ρ_p {x[0]:g}–{x[-1]:g} kg/m³",
                all(b > a for a, b in zip(da, da[1:]))))
    x, da, _, peaks = _trend(studies["aspect"])
    out.append(("a smaller D/h damps more",
                f"Δa {da[0]:.2f} → {da[-1]:.2f} over D/h {x[0]:.3g}–{x[-1]:g} (a_p "
                f"{peaks[0].a_p:.2f} → {peaks[-1].a_p:.2f})",
                all(b < a for a, b in zip(da, da[1:]))))
    return out


# ---------------------------------------------------------------------------
# Running it
# ---------------------------------------------------------------------------

def compute_paper(case: Case, quick: bool = False, runtime=None) -> PaperRun:
    """Every job of the paper's set, run where ``runtime`` says (default: a runtime of
    its own, serial); writes nothing.

    Parameters
    ----------
    case : Case
        The user's case (the tungsten set unless it has none).
    quick : bool
        Coarse sweeps and short records (a check that everything runs).
    runtime : Runtime, optional
        The dampers, the FMU and where the jobs run.
    """
    start = time.perf_counter()
    plan = PaperPlan.of(case, quick)
    planned = plan.jobs()
    with own(runtime) as r:
        where = f"dask {r.scheduler}" if r.scheduler else f"{r.workers} process(es)"
        _progress(f"{len(planned)} jobs ({where})")
        results = dict(zip(planned, r.map(_call, list(planned.values()))))
    return PaperRun.of(plan, results, time.perf_counter() - start)
