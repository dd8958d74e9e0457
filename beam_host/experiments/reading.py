"""Reading the results: the drop in % and dB, which model to trust, why the peak moves.

Plain functions of the numbers a result already holds, so that the report,
the docs and the tests state one rule each.

- The drop of a resonance peak from a_f (no powder) to a_p (with it):
  100 (1 - a_p/a_f) % and 20 log10(a_f/a_p) dB.
- The verdict on a predicted peak, from Γ = Vω/g (the wall's acceleration
  over gravity at the hole that moves most) and η_bed = c/(m_p ω), by the
  rules of docs/validation.md ("How far to trust a prediction"):

  ============  ==========================  ==========================
  verdict       paper's model (bed_model 0)  bouncing bed (bed_model 1)
  ============  ==========================  ==========================
  locked bed    Γ < 1: a real bed rests,     Γ < 1, or η_bed = 0 (no
                the model still damps        headspace): the bed moves
                                             with the wall
  outside the   η_bed > 0.5: more than any   η_bed > 4/π: more than a
  bound         dashpot on a free mass       plastic bed can take
  trusted       otherwise                    otherwise (a bounded lower
                                             estimate)
  ============  ==========================  ==========================

- Why a heavily damped peak moves *up*: for one mode with viscous damping
  ratio ζ the accelerance |a/F| = ω² |φ|² / |ω_n² - ω² + 2iζω_nω| peaks at
  ω_n / sqrt(1 - 2ζ²) (and has no peak for ζ ≥ 1/√2), above the natural
  frequency, while a free decay oscillates at ω_n sqrt(1 - ζ²), below it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from damper_fmu.component import acceleration_ratio
from damper_fmu.importer.describing import inertia_ratio
from damper_fmu.component import ETA_FREE_MASS, ETA_PLASTIC_IMPACT, evaluate

__all__ = ["drop_percent", "drop_db", "eta_against_bounds", "gas_percent", "verdict", "dem_verdict", "dem_reason", "verdict_text", "VERDICTS", "MODEL_NAMES",
           "verdict_sentence", "DEM_AGREEMENT_DB", "dem_support", "outside_table", "accelerance_peak_ratio", "zeta_from_peaks", "validity_at_peak", "Validity",
           "table_making", "FILLING_WORDS"]

#: The verdicts, in the order the report explains them (the closed forms' first,
#: then a DEM table's: :func:`dem_verdict`).
VERDICTS = ("trusted", "outside the bound", "locked bed", "reference", "measured",
            "extrapolated", "not converged")
#: bed_model -> the model's name in the report.
MODEL_NAMES = {0: "paper's model", 1: "bouncing bed", 2: "DEM table"}


def drop_percent(a_f: float, a_p: float) -> float:
    """The peak's drop [%]: 100 (1 - a_p / a_f), a_f the peak without powder and
    a_p with it (any one unit, e.g. (m/s²)/N).

    Parameters
    ----------
    a_f, a_p : float
        The empty and loaded peaks [(m/s²)/N].
    """
    return 100.0 * (1.0 - a_p / a_f)


def eta_against_bounds(eta: float) -> str:
    """η_bed as the report prints it, with the bound it breaks: 0.5 (a free mass on
    any dashpot), 4/π (a perfectly plastic bed striking twice a cycle).

    Parameters
    ----------
    eta : float
        η_bed [-].
    """
    if eta > ETA_PLASTIC_IMPACT:
        return f"{eta:.2f} (> 4/π)"
    if eta > ETA_FREE_MASS:
        return f"{eta:.2f} (> 0.5)"
    return f"{eta:.2f}"


def gas_percent(share) -> str:
    """The gas's share of a peak's bed damping as the report prints it [%] ("–"
    where no gas acts: ``None``)."""
    return "–" if share is None else f"{100 * share:.0f}"


def drop_db(a_f: float, a_p: float) -> float:
    """The peak's drop [dB]: 20 log10(a_f / a_p) (positive when the powder lowers it).

    Parameters
    ----------
    a_f, a_p : float
        The empty and loaded peaks [(m/s²)/N].
    """
    return 20.0 * math.log10(a_f / a_p)


def verdict(bed_model: int, gamma: float, eta_bed: float) -> str:
    """The verdict on one predicted peak (module docstring's table).

    Parameters
    ----------
    bed_model : int
        0 the paper's model, 1 the bouncing bed, 2 a describing-function table
        (DEM or measured: the reference itself, always "trusted").
    gamma : float
        Γ = V ω / g at the peak [-].
    eta_bed : float
        η_bed = c / (m_p ω) at the peak [-].
    """
    if bed_model == 0:
        if gamma < 1.0:
            return "locked bed"
        return "outside the bound" if eta_bed > ETA_FREE_MASS else "trusted"
    if bed_model == 1:
        if gamma < 1.0 or eta_bed == 0.0:
            return "locked bed"
        return "outside the bound" if eta_bed > ETA_PLASTIC_IMPACT else "trusted"
    if bed_model == 2:          # a DEM or measured table is the reference itself
        return "trusted"
    raise ValueError(f"bed_model = {bed_model!r}: 0, 1 or 2")


def dem_verdict(table, gamma: float, frequency: float, gravity: float = 9.81) -> str:
    """A DEM table's verdict on one predicted peak (damper-model.md section 10.1).

    "reference" where the peak lies inside the table (its frequencies and that
    frequency's Γ range), its rows there were steady, and the table's total
    error there, std_error + coarse_error + modulus_error, moves the peak by less
    than :data:`DEM_AGREEMENT_DB` (the peak scales at most as 1/c, so the bound
    is 20 log10(1 + error/c)); "extrapolated" outside the table; "not converged"
    where a row is unsteady or the error is larger or unknown (no
    ``coarse_error``: a single grain size; no ``modulus_error``: one modulus,
    not the powder's): :func:`dem_reason` says which. A table measured on a shaker
    (``python -m damper_fmu measured``: its setup says ``"source": "measured"``)
    is "measured" inside it, where its statistical error (the repeated dwells'
    ``std_error``, if any) is below the same bound: it has no coarse-graining.

    Parameters
    ----------
    table : DescribingTable
    gamma : float
        Γ at the peak [-] (V = Γ g / ω).
    frequency : float
        The loaded peak's frequency [Hz].
    gravity : float
        g [m/s²].
    """
    v = gamma * gravity / (2.0 * math.pi * frequency)
    if table.lookup(v, frequency)[2]:
        return "extrapolated"
    if (table.setup or {}).get("source") == "measured":
        error = table.statistical_error(v, frequency)
        if error is not None and 20.0 * math.log10(1.0 + error) >= DEM_AGREEMENT_DB:
            return "not converged"
        return "measured"
    return "not converged" if dem_reason(table, gamma, frequency, gravity) else "reference"


def dem_reason(table, gamma: float, frequency: float, gravity: float = 9.81) -> str:
    """Why a DEM table is not the reference at a peak inside it ("" where it is):
    the rows there not steady, or the error that dominates (the largest of the
    statistical, grain-size and modulus errors, or the first unknown), with its
    size as a share of c, e.g. "modulus error 18 % of c".

    Parameters
    ----------
    table : DescribingTable
    gamma : float
        Γ at the peak [-].
    frequency : float
        The loaded peak's frequency [Hz].
    gravity : float
        g [m/s²].
    """
    v = gamma * gravity / (2.0 * math.pi * frequency)
    if table.steady_at(v, frequency) is False:
        return "not steady at the warm-up cap"
    if table.lookup(v, frequency)[0] <= 0.0:
        return "c is 0 within its errors (a resting bed, or sizes extrapolated below 0)"
    parts = table.error_parts(v, frequency)
    unknown = [name for name, x in parts.items() if x is None]
    if unknown:
        return f"{unknown[-1]} error unknown"
    total = sum(parts.values())
    if 20.0 * math.log10(1.0 + total) < DEM_AGREEMENT_DB:
        return ""
    name = max(parts, key=parts.get)
    return f"{name} error {100 * parts[name]:.0f} % of c (total {100 * total:.0f} %)"


def verdict_text(row: dict) -> str:
    """A headline row's verdict as the report prints it: with the DEM's reason
    (:func:`dem_reason`) where it is not the reference inside its table."""
    reason = row.get("reason") or ""
    return f"{row['verdict']} ({reason})" if reason and row["verdict"] == "not converged" \
        else row["verdict"]


def verdict_sentence(bed_model: int, verdicts) -> str:
    """One sentence on a model's peaks: how many are trusted, and what to do."""
    verdicts = list(verdicts)
    n, trusted = len(verdicts), verdicts.count("trusted")
    locked, outside = verdicts.count("locked bed"), verdicts.count("outside the bound")
    name = MODEL_NAMES[bed_model][0].upper() + MODEL_NAMES[bed_model][1:]
    if bed_model == 2:
        if "trusted" in verdicts:       # no table to judge by
            return f"{name}: taken as the reference at all {n} peaks."
        if "measured" in verdicts:
            return (f"{name}: measured on a shaker at {verdicts.count('measured')} of {n} "
                    f"peaks (inside the table, its repeat spread below {DEM_AGREEMENT_DB:g} "
                    f"dB of effect on the peak); {verdicts.count('extrapolated')} "
                    f"extrapolated (outside the table), {verdicts.count('not converged')} "
                    "with a larger spread.")
        ref = verdicts.count("reference")
        return (f"{name}: the reference at {ref} of {n} peaks (inside the table, steady, "
                f"its statistical, grain-size and modulus errors together below "
                f"{DEM_AGREEMENT_DB:g} dB of effect on the peak); "
                f"{verdicts.count('extrapolated')} extrapolated (outside the table), "
                f"{verdicts.count('not converged')} not converged (the reason beside each). "
                "A many-body DEM of this hole's powder, docs/validation.md.")
    if bed_model == 0:
        tail = ("; where it is not trusted it claims more damping than the powder's inertia "
                "allows (η_bed > 0.5) or damping where a real bed rests (Γ < 1): calibrate "
                "it on a measured FRF (`calibrate`) before using those peaks"
                if trusted < n else "")
        return (f"{name}: trusted at {trusted} of {n} peaks ({outside} outside the bound, "
                f"{locked} at a locked bed){tail}.")
    tail = ("; at a locked bed it predicts no damping, where a real powder still "
            "dissipates some by internal friction" if locked else "")
    return (f"{name}: trusted at {trusted} of {n} peaks, as a physically bounded lower "
            f"estimate that assumes the powder moves as one body ({locked} at a locked "
            f"bed){tail}.")


def accelerance_peak_ratio(zeta: float) -> float:
    """ω_peak / ω_n of the accelerance |a/F| of one mode with viscous damping ratio
    ``zeta`` [-]: 1 / sqrt(1 - 2 ζ²); ``inf`` for ζ ≥ 1/√2 (no peak: |a/F| then
    rises monotonically to its high-frequency limit)."""
    if not zeta >= 0:
        raise ValueError(f"zeta = {zeta!r}: >= 0")
    return 1.0 / math.sqrt(1.0 - 2.0 * zeta ** 2) if zeta < 1.0 / math.sqrt(2.0) else math.inf


def zeta_from_peaks(zeta_empty: float, a_f: float, a_p: float) -> float:
    """The damping ratio [-] of one mode whose accelerance peak fell from ``a_f``
    (at damping ratio ``zeta_empty``) to ``a_p``, the mode shape and mass
    unchanged: the peak of one mode is |φ|² / (2 ζ sqrt(1 - ζ²)), so
    ζ sqrt(1 - ζ²) scales as a_f / a_p. ``inf`` where no ζ < 1/√2 gives so low a
    peak (the mode has no peak left). An estimate: the powder's mass also
    changes the mode.

    Parameters
    ----------
    zeta_empty : float
        ζ of the empty mode [-].
    a_f, a_p : float
        The empty and loaded peaks [(m/s²)/N].
    """
    y = zeta_empty * math.sqrt(1.0 - zeta_empty ** 2) * a_f / a_p
    if y >= 0.5:
        return math.inf
    return math.sqrt(0.5 * (1.0 - math.sqrt(1.0 - 4.0 * y * y)))


@dataclass(frozen=True)
class Validity:
    """The paper's model at one loaded peak, for the hole that moves most.

    Attributes
    ----------
    hole : int
        The hole, 1-based [-].
    V : float
        Its velocity amplitude [m/s].
    x_c, x_f : float
        The collision and friction series parameters [-] (accurate to ~5 % for x <= 1).
    clamped : bool
        Whether either damping was clamped at zero (erratum E4).
    gamma : float
        Γ = V ω / g [-].
    eta_bed : float
        η_bed = c / (m_p ω) [-].
    valid : bool
        Both series within validity and nothing clamped.
    """

    hole: int
    V: float
    x_c: float
    x_f: float
    clamped: bool
    gamma: float
    eta_bed: float
    valid: bool


def validity_at_peak(case, hole_speeds, frequency: float) -> Validity:
    """Series parameters, clamping, Gamma and eta_bed at a loaded peak at
    ``frequency`` [Hz], for the hole that moves most there (``hole_speeds``: every
    hole's velocity amplitude [m/s], a :class:`~beam_host.experiments.studies.StudyRow`'s)."""
    j = int(np.argmax(hole_speeds))
    V, f = float(hole_speeds[j]), float(frequency)
    p = case.dampers[j]
    ev = evaluate(p, V, f)
    return Validity(j + 1, V, ev.series_x_collision, ev.series_x_friction,
                    ev.collision_clamped or ev.friction_clamped,
                    acceleration_ratio(V, f, p.gravity), inertia_ratio(p, V, f), ev.in_validity)


#: Within this many dB of the DEM table's loaded peak, a closed form agrees with
#: the DEM: about the spread of a coarse-grained table (grain size, modulus).
DEM_AGREEMENT_DB = 3.0


def dem_support(rows) -> str:
    """Which closed form the DEM table supports, from the first screen's rows
    (dicts with ``mode``, ``point``, ``model`` (a :data:`MODEL_NAMES` value) and
    ``a_p``): per peak, a model agrees when its loaded peak is within
    :data:`DEM_AGREEMENT_DB` of the DEM table's. The DEM supports the model
    that agrees at the most peaks (on a tie, the one whose worst peak is
    nearer). Only the DEM's peaks whose verdict (when the rows have one) is
    "reference" count: an extrapolated or unconverged table decides nothing. One
    sentence."""
    tabled = [r for r in rows if r["model"] == MODEL_NAMES[2]]
    if not tabled:
        return ""
    dem = {(r["mode"], r["point"]): r["a_p"] for r in tabled
           if r.get("verdict", "reference") in ("reference", "measured", "trusted")}
    if not dem:
        return ("Against the DEM table: none of its peaks is inside the table with a small "
                "enough error, so the DEM decides nothing here.")
    parts, agrees, worst_of = [], {}, {}
    for model in (0, 1):
        name = MODEL_NAMES[model]
        gaps = [20.0 * math.log10(r["a_p"] / dem[(r["mode"], r["point"])]) for r in rows
                if r["model"] == name and (r["mode"], r["point"]) in dem]
        if not gaps:
            continue
        agrees[model] = sum(abs(g) <= DEM_AGREEMENT_DB for g in gaps)
        worst = worst_of[model] = max(gaps, key=abs)
        parts.append(f"the {name} agrees at {agrees[model]} of {len(gaps)} peaks (within "
                     f"{DEM_AGREEMENT_DB:g} dB; its worst peak {worst:+.1f} dB from the DEM's)")
    ranked = sorted(agrees, key=lambda m: (-agrees[m], abs(worst_of[m])))
    verdict_text = (f"the DEM supports the {MODEL_NAMES[ranked[0]]}"
                    if ranked and agrees[ranked[0]] > 0 else "the DEM supports neither closed form")
    return "Against the DEM table: " + "; ".join(parts) + f". So {verdict_text}."


def outside_table(rows, table, gravity: float = 9.81) -> str:
    """A sentence on the DEM table's peaks that lie outside it (where its η and
    m_eff are held at the nearest edge), from the first screen's rows (``mode``,
    ``point``, ``model``, ``frequency_loaded`` [Hz], ``gamma``); "" if none.
    V at a peak is Γ g / ω; ``table`` a :class:`damper_fmu.component.table.DescribingTable`.

    Parameters
    ----------
    gravity : float
        g [m/s²].
    """
    out = []
    for r in rows:
        if r["model"] != MODEL_NAMES[2]:
            continue
        f = r["frequency_loaded"]
        v = r["gamma"] * gravity / (2.0 * math.pi * f)
        if table.lookup(v, f)[2]:
            out.append(f"mode {r['mode']} at {r['point']} ({f:.0f} Hz, V = {v:.3g} m/s)")
    if not out:
        return ""
    return (f"Outside the DEM table ({table.describe()}), where its η and m_eff are held at "
            "the nearest edge: " + ", ".join(out)
            + ". Those peaks are an extrapolation; extend the table there to trust them.")


#: The fillings (damper_fmu.dem.settings.FILLINGS) in a report's words.
FILLING_WORDS = {"poured": "the powder poured in with its friction",
                 "settled": "the powder settled dense (poured without friction, as if tapped)"}


def table_making(setup: dict | None) -> str:
    """How a DEM table was made, in words, from its ``# setup:`` header: the filling,
    the grain sizes, the contact moduli and the anchor folders (``dem --anchor``;
    "" for what the header does not say)."""
    setup = setup or {}
    settings = setup.get("settings") or {}
    parts = []
    if settings.get("filling"):
        parts.append(FILLING_WORDS.get(settings["filling"], str(settings["filling"])))
    sizes = setup.get("grain_diameters") or []
    if sizes:
        parts.append("grains of " + ", ".join(f"{1e3 * d:g}" for d in sizes) + " mm"
                     + (", extrapolated to the powder's size" if len(sizes) > 1 else ""))
    moduli = setup.get("moduli") or []
    if moduli:
        parts.append("contact moduli " + ", ".join(f"{e:.3g}" for e in moduli) + " Pa"
                     + (" (per point, the softest that agrees with the stiffer ones)"
                        if len(moduli) > 1 else ""))
    anchors = setup.get("anchors") or []
    if anchors:
        parts.append("with the runs of " + ", ".join(Path(str(a)).name for a in anchors)
                     + " at other grain sizes (anchors)")
    return "; ".join(parts)

