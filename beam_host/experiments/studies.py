"""Parameter studies of the paper's section 4 (Figs. 11-13), by harmonic balance.

For every value of the studied parameter the first modes' resonance peaks at
one point are found without powder (a_f, the linear empty beam) and with it
(a_p, harmonic balance), each refined to its maximum: a coarse scan over
+-10 % of the natural frequency, then a bounded scalar search. The metrics
are Δa = a_f - a_p (eq 23) and Δa / m_p (eq 24, m_p the total powder mass).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, replace

import numpy as np

from beam_host.case import Case
from beam_host.errors import CaseError, InputError
from beam_host.solvers.harmonic import harmonic_balance
from beam_host.solvers.peaks import Peak, mode_window, refine_peak
from beam_host.runtime import own
from beam_host.structures.structure import assemble

__all__ = ["STUDIES", "DEFAULT_VALUES", "STUDY_COLUMNS", "StudyRow", "StudyResult",
           "study_case", "mode_peaks", "loaded_peak", "check_study", "run_study"]

#: study.csv's columns (interfaces contract).
STUDY_COLUMNS = ["value", "mode", "point", "particle_mass", "a_f", "a_p", "delta_a",
                 "delta_a_per_mass"]

STUDIES = ("packing", "density", "aspect")

DEFAULT_VALUES = {
    "packing": [0.35, 0.40, 0.57, 0.70, 0.80, 0.90],
    "density": [2500.0, 4500.0, 7858.0, 11340.0, 17000.0, 19300.0],
    "aspect": [0.25, 0.5, 10.0 / 12.0, 1.0, 1.5, 2.0, 3.0],
}
LABELS = {"packing": "packing ratio α_p [–]", "density": "particle density ρ_p [kg/m³]",
          "aspect": "hole diameter / depth D/h [–]"}


@dataclass(frozen=True)
class StudyRow:
    """One studied value and one mode: its :class:`Peak` at the study's point, and
    ``hole_speeds``, every hole's velocity amplitude at the loaded peak [m/s]."""

    value: float
    peak: Peak
    hole_speeds: tuple

    def row(self, imported: bool = False) -> dict:
        """study.csv's columns (:data:`STUDY_COLUMNS`); an imported structure's point
        by its name, the beam's by its number."""
        p = self.peak
        return dict(value=self.value, particle_mass=p.particle_mass,
                    **p.row(p.point_name if imported else None))


@dataclass(frozen=True)
class StudyResult:
    """A parameter study: ``rows`` (:class:`StudyRow`, value by value in the order
    asked, mode by mode), the ``kind``, the measurement ``point`` (1-based) and its
    ``point_name``, and ``skipped``: why a value was left out (holes that do not
    fit)."""

    kind: str
    point: int
    point_name: str
    imported: bool
    rows: tuple
    skipped: tuple = ()

    def table(self) -> list:
        """The rows as study.csv holds them (dicts of :data:`STUDY_COLUMNS`)."""
        return [r.row(self.imported) for r in self.rows]

    def modes(self) -> list:
        """The modes the study has, in order."""
        return sorted({r.peak.mode for r in self.rows})

    def of_mode(self, mode: int) -> list:
        """The rows of one mode, value by value."""
        return [r for r in self.rows if r.peak.mode == mode]


def study_case(case: Case, kind: str, value: float) -> tuple:
    """(case for this value, warning or None). The powder is the case's set
    (tungsten by default), d_p as in the set.

    - packing: the packing ratio;
    - density: the particle density, at packing 0.9 in the same holes;
    - aspect: D/h at the case's hole volume, packing and particle mass.
    A value whose holes no longer fit in the beam (deeper than the
    thickness, wider than the width, or overlapping their neighbours) gives
    the warning and no case.

    Parameters
    ----------
    value : float
        The studied parameter's value [its unit: m, kg/m³ or -].
    """
    shared = tuple(replace(h, packing_ratio=None) for h in case.holes)   # one packing
    if kind == "packing":
        return case.with_options(packing_ratio=value, holes=shared), None
    if kind == "density":
        sets = dict(case.particle_sets)
        sets[case.particle_set] = dict(sets[case.particle_set], particle_density=value)
        return case.with_options(particle_sets=sets, packing_ratio=0.9, holes=shared), None
    if kind == "aspect":
        holes = []
        xs = sorted(h.position for h in case.holes)
        spacing = min((b - a for a, b in zip(xs, xs[1:])), default=math.inf)
        for h in case.holes:
            d = (4.0 * h.volume * value / math.pi) ** (1.0 / 3.0)
            depth = d / value
            problems = []
            if depth >= case.beam.thickness:
                problems.append(f"depth {1000 * depth:.1f} mm >= thickness "
                                f"{1000 * case.beam.thickness:g} mm")
            if d >= case.beam.width:
                problems.append(f"diameter {1000 * d:.1f} mm >= width "
                                f"{1000 * case.beam.width:g} mm")
            if d >= spacing:
                problems.append(f"diameter {1000 * d:.1f} mm >= hole spacing "
                                f"{1000 * spacing:g} mm")
            if problems:
                return None, f"D/h = {value:g}: the hole no longer fits ({'; '.join(problems)})"
            holes.append(replace(h, diameter=d, depth=depth))
        return case.with_options(holes=tuple(holes)), None
    raise ValueError(f"study {kind!r}: one of {', '.join(STUDIES)}")


#: The loaded peak's continuation sweep: frequencies over the mode's window
#: (+-10 %: steps of 0.2 % of f_n). On the paper's rig its refined peaks equal a
#: 200-point sweep's to 2e-10 (the packing, density, aspect and bouncing-bed
#: studies), at half the cost.
PEAK_SWEEP_POINTS = 100


def loaded_peak(loaded, curve, excite: int, force: float, point: int, window: tuple,
                points: int = PEAK_SWEEP_POINTS) -> tuple:
    """(frequency [Hz], |H| [(m/s²)/N], hole velocity amplitudes [m/s]) of the loaded
    structure's refined peak at ``point`` (1-based) inside ``window`` (Hz), by
    harmonic balance with ``curve``: an upward sweep over ``points`` frequencies
    (continuation), then a bounded search between the best one's neighbours,
    started from the nearest sweep point's solution.

    Parameters
    ----------
    force : float
        The excitation's amplitude [N].
    """
    grid = np.linspace(*window, points)
    sweep = harmonic_balance(loaded, grid, excite, force, curve)

    def magnitude(f, i):
        if f == grid[i]:
            return abs(sweep.H[i, point - 1])
        r = harmonic_balance(loaded, [f], excite, force, curve,
                             initial=np.abs(sweep.hole_velocity[i]))
        return abs(r.H[0, point - 1])

    f_p, a_p = refine_peak(magnitude, grid)
    nearest = int(np.argmin(np.abs(grid - f_p)))
    at_peak = harmonic_balance(loaded, [f_p], excite, force, curve,
                               initial=np.abs(sweep.hole_velocity[nearest]))
    return f_p, a_p, np.abs(at_peak.hole_velocity[0])


def mode_peaks(case: Case, point: int, modes: int, runtime=None) -> list:
    """(:class:`Peak`, hole speeds) of the first ``modes`` modes at measurement
    point ``point`` (1-based) for one case: each peak refined, and every hole's
    velocity amplitude [m/s] at the loaded peak."""
    with own(runtime) as r:
        curve = r.damping_curve(case)
        masses = curve.particle_masses.copy()
        empty = assemble(case, "empty")
        loaded = assemble(case, "loaded", curve.rigid_masses)
        fe = empty.natural_frequencies(modes + 1)[0]
        # the loaded modes with the powder riding (a resting bed moves with the beam)
        fl = assemble(case, "loaded", masses).natural_frequencies(modes + 1)[0]
        excite = case.excite_point

        def empty_mag(f, i):
            return abs(harmonic_balance(empty, [f], excite, case.force_amplitude).H[0, point - 1])

        rows = []
        for k in range(modes):
            f_f, a_f = refine_peak(empty_mag, np.linspace(*mode_window(fe, k), 200))
            f_p, a_p, speeds = loaded_peak(loaded, curve, excite, case.force_amplitude, point,
                                           mode_window(fl, k))
            rows.append((Peak(k + 1, point, case.point_names[point - 1], f_f, f_p, a_f, a_p,
                              float(masses.sum())), tuple(float(x) for x in speeds)))
    return rows


def check_study(case: Case, kind: str, values, point=None) -> None:
    """Refuse, before any work, a study that cannot run: an unknown ``kind``,
    ``aspect`` on an imported structure, a ``point`` that is no measurement
    point, no values, a value the case refuses (each raises
    :class:`InputError` naming the parameter), or values none of whose holes
    fit in the beam."""
    if kind not in STUDIES:
        raise InputError("kind", kind, f"one of {', '.join(STUDIES)}")
    if case.imported and kind == "aspect":
        raise InputError("kind", "aspect", "not for an imported structure: it changes the "
                         "holes' drilled volume, which is part of the imported model")
    if point is not None:
        case.point_index(point, "point")
    values = list(values)
    if not values:
        raise InputError("values", values, "one or more values")
    fits = 0
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                or v <= 0:
            raise InputError("values", v, f"numbers > 0 ({LABELS[kind]})")
        try:
            variant, _ = study_case(case, kind, float(v))
        except CaseError as err:
            raise InputError("values", v, f"{LABELS[kind]}: {err.allowed} "
                             f"({err.name})") from None
        fits += variant is not None
    if not fits:
        raise InputError("values", ",".join(f"{v:g}" for v in values),
                         "no value gave a hole that fits in the beam")


def _study_value(runtime, case: Case, kind: str, value: float, point: int,
                 modes: int) -> tuple:
    """(rows, warning) of one value: an independent job."""
    variant, warning = study_case(case, kind, float(value))
    if warning is not None:
        return [], warning
    return [StudyRow(float(value), peak, speeds)
            for peak, speeds in mode_peaks(variant, point, modes, runtime)], None


def run_study(case: Case, kind: str, values, point=None, modes: int = 3, runtime=None,
              progress=None) -> StudyResult:
    """A :class:`StudyResult`: one :class:`StudyRow` per value and mode.

    Each value is an independent job, run where ``runtime`` says (default: serially
    here, on dampers of its own; the backend is the case's); the results are
    gathered in the order of ``values``, so they equal the serial ones. A
    value whose holes do not fit is skipped, its reason in ``skipped``
    (and issued as a Python warning).

    Parameters
    ----------
    case : Case
        The case the study starts from.
    kind : str
        "packing", "density" or "aspect".
    values : list of float
        The studied values: packing ratio [-], particle density [kg/m³] or D/h [-].
    point : int or str, optional
        Measurement point, 1-based, or its name [-] (default: the last one, the
        beam's tip P6).
    modes : int
        Number of first modes [-].
    runtime : Runtime, optional
        The dampers, the FMU and where the values run
        (:class:`beam_host.runtime.Runtime`).
    progress : tqdm-like, optional
        Advanced by one per value.
    """
    check_study(case, kind, values, point)
    point = len(case.point_names) if point is None else case.point_index(point, "point")
    with own(runtime) as r:
        results = r.map(_study_value, [(case, kind, float(v), point, modes) for v in values],
                        progress)
    rows, skipped = [], []
    for value_rows, warning in results:
        rows += value_rows
        if warning is not None:
            skipped.append(warning)
            warnings.warn(warning)
    return StudyResult(kind, point, case.point_names[point - 1], case.imported, tuple(rows),
                       tuple(skipped))
