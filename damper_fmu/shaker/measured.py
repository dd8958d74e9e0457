"""``python -m damper_fmu measured``: a describing-function table from a damper
measured on a shaker (damper-model.md section 12).

The container with its powder is driven through an impedance head in sine
dwells over (f, amplitude). Per dwell the complex effective mass is

    M = F / A                                                          (12.1)

F the force driving the container and A its acceleration, both complex
amplitudes of the fundamental (x(t) = Re(X e^{iωt})). A rigid mass m gives
M = m; a dashpot c between the container and a fixed point gives M = -i c/ω
(its force c v = c A/(iω)). The empty container's M_0 at the same frequency
is subtracted (it is a rigid body: one value a frequency, whatever the
amplitude), and

    m_eff = Re(M - M_0),    c = -ω Im(M - M_0),    η = c / (m_p ω)      (12.2)

are the table's ``added_mass`` [kg] and ``damping`` [N·s/m], at the velocity
amplitude V = |A|/ω [m/s]. The input is either M per dwell (:func:`read_masses`:
a CSV, or UFF 58 records of F/A over frequency) or the force and acceleration
time histories of each dwell (:func:`read_dwell`: a CSV ``time,force,
acceleration`` or UFF 58 time records), reduced by :func:`fundamental`, a
least-squares fit of the fundamental over the whole cycles after a settling
time, which reports the harmonics' share of the force. Dwells repeated at one
(f, V) (up and down sweeps, repeats) make one row; their spread gives the row's
``std_error`` (the standard error of the mean; empty for a single dwell).

Bad measurements raise :class:`MeasurementError` naming the file and what is
wrong: a dwell shorter than two whole cycles after settling, a time base that is
not uniform, a force without an acceleration, an empty container measured at
other frequencies, a file with no usable record.
"""

from __future__ import annotations

import csv
import datetime
import hashlib
import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from damper_fmu.component.model import DamperParameters, particle_mass
from damper_fmu.dem.table import TABLE_COLUMNS
from damper_fmu.tools.results import output_lock, write_csv, write_json
from damper_fmu.tools.uff import UffError, is_uff, read_58

__all__ = ["MeasurementError", "Dwell", "fundamental", "read_dwell", "read_masses",
           "read_dwells", "reduce_table", "write_measured", "MEASURED_COLUMNS",
           "FREQUENCY_TOLERANCE", "AMPLITUDE_TOLERANCE"]

#: table.csv's columns: dem's, then the dwells a row averages and the largest
#: harmonics' share of the force among them (blank for effective masses given).
MEASURED_COLUMNS = TABLE_COLUMNS + ("dwells", "harmonic_share")
#: Dwells within this relative difference in frequency are at one frequency [-].
FREQUENCY_TOLERANCE = 2e-3
#: ... and within this one in velocity amplitude at one amplitude [-].
AMPLITUDE_TOLERANCE = 0.05
#: The relative spread of the time steps a uniform time base may have [-].
UNIFORM_TOLERANCE = 1e-6

# UFF 58 codes (the Universal File Format's data types and function types)
_UFF_TIME_RESPONSE, _UFF_FRF = 1, 4
_UFF_ACCELERATION, _UFF_FORCE, _UFF_VELOCITY, _UFF_TIME, _UFF_FREQUENCY = 12, 13, 11, 17, 18


class MeasurementError(ValueError):
    """A measurement that cannot be reduced: names the file (and record or row)."""


@dataclass(frozen=True)
class Dwell:
    """One sine dwell reduced to its fundamental.

    Parameters
    ----------
    frequency : float
        f [Hz].
    velocity_amplitude : float
        V = |A| / ω [m/s].
    mass : complex
        M = F / A [kg] (eq. 12.1).
    harmonic_share : float or None
        The force's RMS beside its fundamental over the fundamental's RMS [-]
        (None where M was given, not reduced).
    source : str
        The file (and record) it came from.
    """

    frequency: float
    velocity_amplitude: float
    mass: complex
    harmonic_share: float | None
    source: str


def fundamental(t, x, frequency: float) -> tuple:
    """(X, the residual's RMS [x's unit]): the least-squares fit x ≈ x0 + Re(X e^{iωt})
    of samples ``x`` at times ``t`` [s] at ``frequency`` [Hz]. Over whole cycles of
    a uniform time base, cos and sin are orthogonal: X is the first Fourier
    coefficient, and a noise of RMS σ moves it by about σ √(2/N)."""
    t, x = np.asarray(t, float), np.asarray(x, float)
    w = 2.0 * math.pi * frequency
    basis = np.column_stack([np.ones_like(t), np.cos(w * t), np.sin(w * t)])
    coef, *_ = np.linalg.lstsq(basis, x, rcond=None)
    residual = x - basis @ coef
    return complex(coef[1], -coef[2]), float(np.sqrt(np.mean(residual ** 2)))


def _estimate_frequency(t, a) -> float:
    """The acceleration's frequency [Hz]: the largest line of its spectrum, refined
    to the least residual of the sine fit (the least-squares frequency of a sine in
    noise; the fitted amplitude itself is no guide: off the true frequency it can
    exceed the true one)."""
    from scipy.optimize import minimize_scalar

    t, a = np.asarray(t, float), np.asarray(a, float)
    h = (t[-1] - t[0]) / (len(t) - 1)
    spectrum = np.abs(np.fft.rfft((a - a.mean()) * np.hanning(len(a))))
    spectrum[0] = 0.0
    k = int(np.argmax(spectrum))
    df = 1.0 / (len(t) * h)
    result = minimize_scalar(lambda f: fundamental(t, a, f)[1],
                             bounds=(max((k - 1) * df, 0.5 * df), (k + 1) * df),
                             method="bounded", options={"xatol": 1e-10 * k * df})
    return float(result.x)


def reduce_dwell(t, force, acceleration, source: str, frequency: float | None = None,
                 settle: float | None = None) -> Dwell:
    """A dwell of time histories reduced to (f, V, M) (eq. 12.1).

    Parameters
    ----------
    t : array
        Times [s], uniform.
    force, acceleration : array
        F [N] driving the container, A [m/s²] of the container.
    source : str
        The file, for messages.
    frequency : float, optional
        f [Hz]; default: estimated from the acceleration.
    settle : float, optional
        The settling time skipped at the start [s]; default a quarter of the
        record. The fit uses the whole cycles after it (at least two).
    """
    t = np.asarray(t, float)
    steps = np.diff(t)
    if len(t) < 8 or not np.all(np.isfinite(t)) or steps.min() <= 0.0:
        raise MeasurementError(f"{source}: the time column must increase, with 8 samples "
                               "or more")
    mean = steps.mean()
    worst = int(np.argmax(np.abs(steps - mean)))
    if abs(steps[worst] - mean) > UNIFORM_TOLERANCE * mean:
        raise MeasurementError(f"{source}: the time base is not uniform (a step of "
                               f"{steps[worst]:.6g} s after t = {t[worst]:.6g} s, the mean "
                               f"step {mean:.6g} s); resample it onto a uniform base")
    for name, x in (("force", force), ("acceleration", acceleration)):
        if not np.all(np.isfinite(x)):
            raise MeasurementError(f"{source}: the {name} column has a value that is not a "
                                   "finite number")
    f = _estimate_frequency(t, acceleration) if frequency is None else float(frequency)
    start = t[0] + ((t[-1] - t[0]) / 4.0 if settle is None else settle)
    cycles = math.floor((t[-1] + mean - start) * f + 1e-9)
    if cycles < 2:
        raise MeasurementError(f"{source}: {max(cycles, 0)} whole cycle(s) of {f:.6g} Hz after "
                               f"the settling time {start - t[0]:.6g} s: a dwell needs two "
                               "or more")
    n = int(round(cycles / (f * mean)))
    first = int(np.searchsorted(t, start - 0.5 * mean))
    window = slice(len(t) - n, len(t)) if first + n > len(t) else slice(first, first + n)
    F, force_residual = fundamental(t[window], np.asarray(force, float)[window], f)
    A, _ = fundamental(t[window], np.asarray(acceleration, float)[window], f)
    if abs(A) == 0.0:
        raise MeasurementError(f"{source}: the acceleration has no component at {f:.6g} Hz")
    w = 2.0 * math.pi * f
    share = force_residual / (abs(F) / math.sqrt(2.0)) if abs(F) > 0.0 else None
    return Dwell(f, abs(A) / w, F / A, share, source)


def _comment_value(lines, key: str) -> float | None:
    for line in lines:
        text = line.strip()
        if not text.startswith("#"):
            break
        name, _, value = text[1:].partition(":")
        if name.strip() == key:
            try:
                return float(value)
            except ValueError:
                return None
    return None


def _read_text(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise MeasurementError(f"{path}: not a UTF-8 text file (a CSV), nor UFF 58") from None
    except OSError as err:
        raise MeasurementError(f"{path}: cannot be read ({err.strerror})") from None


def _columns(path: Path, text: str, wanted: tuple, alternatives: dict) -> dict:
    """The CSV's numeric columns by name (``#`` lines are comments)."""
    lines = [line for line in text.splitlines()
             if line.strip() and not line.lstrip().startswith("#")]
    rows = list(csv.reader(lines))
    if not rows:
        raise MeasurementError(f"{path}: no header row and no data (no usable record)")
    header = [c.strip() for c in rows[0]]
    for name in wanted:
        if name not in header and not any(a in header for a in alternatives.get(name, ())):
            choices = " or ".join(repr(x) for x in (name,) + alternatives.get(name, ()))
            raise MeasurementError(f"{path}: no column {choices} (the header is "
                                   f"{','.join(header)})")
    data = {}
    for n, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise MeasurementError(f"{path}, data row {n - 1}: {len(row)} fields, the header "
                                   f"has {len(header)}")
        for name, cell in zip(header, row):
            try:
                value = float(cell)
            except ValueError:
                raise MeasurementError(f"{path}, data row {n - 1}, column {name!r}: "
                                       f"{cell.strip()!r} is not a number") from None
            if not math.isfinite(value):
                raise MeasurementError(f"{path}, data row {n - 1}, column {name!r}: "
                                       f"{cell.strip()!r} is not finite")
            data.setdefault(name, []).append(value)
    if len(rows) < 2:
        raise MeasurementError(f"{path}: a header and no data rows (no usable record)")
    return {k: np.array(v) for k, v in data.items()}


def _uff_sets(path: Path) -> list:
    """The file's dataset-58 records (:func:`damper_fmu.tools.uff.read_58`)."""
    try:
        return read_58(path)
    except UffError as err:
        raise MeasurementError(str(err)) from None


def read_dwell(path, settle: float | None = None) -> Dwell:
    """One dwell's time histories: a CSV ``time,force,acceleration`` [s, N, m/s²]
    (an optional ``# frequency: F`` comment line gives f [Hz]; else it is
    estimated), or a UFF 58 file with a time record of the force (ordinate data
    type 13) and one of the acceleration (12); ``settle`` is the time [s] left
    out at its start."""
    path = Path(path)
    if is_uff(path):
        records = [s for s in _uff_sets(path) if s.get("func_type") == _UFF_TIME_RESPONSE]
        by_type = {}
        for s in records:
            by_type.setdefault(s.get("ordinate_spec_data_type"), s)
        if _UFF_FORCE in by_type and _UFF_ACCELERATION not in by_type:
            raise MeasurementError(f"{path}: a force record (UFF 58, data type 13) without "
                                   "an acceleration record (12)")
        if _UFF_FORCE not in by_type or _UFF_ACCELERATION not in by_type:
            raise MeasurementError(f"{path}: no usable record: a dwell needs UFF 58 time "
                                   "records (function type 1) of the force (ordinate data "
                                   "type 13) and the acceleration (12)")
        force, acc = by_type[_UFF_FORCE], by_type[_UFF_ACCELERATION]
        t = np.asarray(acc["x"], float)
        if len(force["x"]) != len(t) or not np.allclose(force["x"], t, rtol=0, atol=1e-12):
            raise MeasurementError(f"{path}: the force and acceleration records are on "
                                   "different time bases")
        return reduce_dwell(t, np.real(force["data"]), np.real(acc["data"]), str(path),
                            settle=settle)
    text = _read_text(path)
    header = next((line for line in text.splitlines()
                   if line.strip() and not line.lstrip().startswith("#")), "")
    names = [c.strip() for c in header.split(",")]
    if "force" in names and "acceleration" not in names:
        raise MeasurementError(f"{path}: a force without an acceleration (a dwell needs "
                               "the columns time, force, acceleration)")
    cols = _columns(path, text, ("time", "force", "acceleration"), {})
    return reduce_dwell(cols["time"], cols["force"], cols["acceleration"], str(path),
                        _comment_value(text.splitlines(), "frequency"), settle)


def read_masses(path) -> list:
    """Dwells given as effective masses: a CSV of ``frequency`` [Hz], the amplitude
    as ``velocity_amplitude`` [m/s] or ``acceleration_amplitude`` [m/s²], and M as
    ``mass_real``, ``mass_imag`` [kg] or ``mass_magnitude`` [kg], ``mass_phase``
    [deg]; or UFF 58 records of F/A over frequency (function type 4, ordinate data
    type 13 over 12), each with either a record of the amplitude over the same
    frequencies after it (ordinate data type 11: velocity [m/s], or 12:
    acceleration [m/s²]) or the amplitude as its z-axis value (z-axis data type
    11 or 12)."""
    path = Path(path)
    out = []
    if is_uff(path):
        sets = _uff_sets(path)
        records = [s for s in sets if s.get("func_type") == _UFF_FRF
                   and s.get("ordinate_spec_data_type") == _UFF_FORCE
                   and s.get("orddenom_spec_data_type") == _UFF_ACCELERATION]
        amplitudes = [s for s in sets if s.get("func_type") != _UFF_FRF
                      and s.get("abscissa_spec_data_type") == _UFF_FREQUENCY
                      and s.get("ordinate_spec_data_type") in (_UFF_VELOCITY,
                                                               _UFF_ACCELERATION)]
        if not records:
            raise MeasurementError(f"{path}: no usable record: effective masses are UFF 58 "
                                   "records of function type 4 (FRF), force (13) over "
                                   "acceleration (12)")
        if amplitudes and len(amplitudes) != len(records):
            raise MeasurementError(f"{path}: {len(records)} effective-mass records and "
                                   f"{len(amplitudes)} amplitude records: one each")
        for k, s in enumerate(records, start=1):
            f = np.asarray(s["x"], float)
            m = np.asarray(s["data"], complex)
            w = 2.0 * math.pi * f
            if amplitudes:
                a = amplitudes[k - 1]
                if len(a["x"]) != len(f) or not np.array_equal(np.asarray(a["x"], float), f):
                    raise MeasurementError(f"{path}, record {k}: its amplitude record is "
                                           "over other frequencies")
                kind, amp = a["ordinate_spec_data_type"], np.real(np.asarray(a["data"]))
            else:
                kind, amp = s.get("z_axis_spec_data_type"), s.get("z_axis_value")
                if kind not in (_UFF_VELOCITY, _UFF_ACCELERATION) or not amp:
                    raise MeasurementError(
                        f"{path}, record {k}: no amplitude: give a record of the velocity "
                        "(data type 11, m/s) or acceleration (12, m/s²) amplitude over the "
                        "same frequencies, or the amplitude as its z-axis value")
                amp = np.full(len(f), float(amp))
            v = amp if kind == _UFF_VELOCITY else amp / w
            out += [Dwell(float(fi), float(vi), complex(mi), None, f"{path} record {k}")
                    for fi, vi, mi in zip(f, v, m)]
        return _checked(path, out)
    text = _read_text(path)
    cols = _columns(path, text, ("frequency", "velocity_amplitude", "mass_real", "mass_imag"),
                    {"velocity_amplitude": ("acceleration_amplitude",),
                     "mass_real": ("mass_magnitude",), "mass_imag": ("mass_phase",)})
    f = cols["frequency"]
    w = 2.0 * math.pi * f
    v = cols["velocity_amplitude"] if "velocity_amplitude" in cols \
        else cols["acceleration_amplitude"] / w
    if "mass_real" in cols and "mass_imag" in cols:
        m = cols["mass_real"] + 1j * cols["mass_imag"]
    elif "mass_magnitude" in cols and "mass_phase" in cols:
        m = cols["mass_magnitude"] * np.exp(1j * np.radians(cols["mass_phase"]))
    else:
        raise MeasurementError(f"{path}: give M as mass_real and mass_imag, or as "
                               "mass_magnitude and mass_phase [deg]")
    out = [Dwell(float(a), float(b), complex(c), None, f"{path} data row {n}")
           for n, (a, b, c) in enumerate(zip(f, v, m), start=1)]
    return _checked(path, out)


def _checked(path: Path, dwells: list) -> list:
    for d in dwells:
        if not (d.frequency > 0 and d.velocity_amplitude > 0):
            raise MeasurementError(f"{d.source}: frequency {d.frequency!r} Hz and amplitude "
                                   f"{d.velocity_amplitude!r} m/s must be > 0")
    if not dwells:
        raise MeasurementError(f"{path}: no usable record (no data rows)")
    return dwells


def read_dwells(path, settle: float | None = None, flag: str = "--dwells") -> list:
    """The dwells of ``path``: a folder of time-history files (one dwell each,
    ``*.csv``, ``*.uff``, ``*.unv``, by name), or a file of effective masses
    (``flag`` names the option in messages); ``settle`` is the time [s] left out
    at each dwell's start."""
    path = Path(path)
    if path.is_dir():
        files = sorted(p for p in path.iterdir()
                       if p.is_file() and p.suffix.lower() in (".csv", ".uff", ".unv"))
        if not files:
            raise MeasurementError(f"{path}: a folder with no dwell file (*.csv, *.uff, "
                                   "*.unv) in it")
        return [read_dwell(p, settle) for p in files]
    if not path.exists():
        raise MeasurementError(f"{flag} = '{path}': no such file or folder")
    return read_masses(path)


def _groups(values, tolerance: float) -> list:
    """Indices of ``values`` in groups whose neighbours differ by less than
    ``tolerance`` relatively (sorted)."""
    order = sorted(range(len(values)), key=lambda k: values[k])
    groups = []
    for k in order:
        if groups and values[k] - values[groups[-1][-1]] <= tolerance * values[k]:
            groups[-1].append(k)
        else:
            groups.append([k])
    return groups


def reduce_table(p: DamperParameters, dwells: list, empty: list | None = None) -> list:
    """The table's rows (:data:`MEASURED_COLUMNS`) from the dwells (eq. 12.2).

    Parameters
    ----------
    p : DamperParameters
        The hole and powder measured (m_p for η, g for Γ).
    dwells : list of Dwell
        The container with its powder.
    empty : list of Dwell, optional
        The empty container, at every frequency of ``dwells`` (its M averaged per
        frequency, any amplitude); None: M is the powder's alone (already
        subtracted).
    """
    freqs = [d.frequency for d in dwells]
    empty_at = []
    if empty:
        for group in _groups([d.frequency for d in empty], FREQUENCY_TOLERANCE):
            empty_at.append((float(np.mean([empty[k].frequency for k in group])),
                             complex(np.mean([empty[k].mass for k in group]))))
    rows = []
    for fgroup in _groups(freqs, FREQUENCY_TOLERANCE):
        f = float(np.mean([freqs[k] for k in fgroup]))
        m0 = 0j
        if empty is not None:
            near = [m for fe, m in empty_at if abs(fe - f) <= FREQUENCY_TOLERANCE * f]
            if not near:
                have = ", ".join(f"{fe:.6g}" for fe, _ in empty_at)
                raise MeasurementError(f"--empty: the empty container was not measured at "
                                       f"{f:.6g} Hz (the powder's dwells are there; it has "
                                       f"{have} Hz); measure it at every frequency")
            m0 = near[0]
        w = 2.0 * math.pi * f
        amps = [dwells[k].velocity_amplitude for k in fgroup]
        for vgroup in _groups(amps, AMPLITUDE_TOLERANCE):
            members = [dwells[fgroup[k]] for k in vgroup]
            v = float(np.mean([d.velocity_amplitude for d in members]))
            powder = [d.mass - m0 for d in members]
            c = [-w * m.imag for m in powder]
            damping, added = float(np.mean(c)), float(np.mean([m.real for m in powder]))
            std = float(np.std(c, ddof=1) / math.sqrt(len(c))) if len(c) > 1 else None
            shares = [d.harmonic_share for d in members if d.harmonic_share is not None]
            rows.append([f, v, v * w / p.gravity, damping, added, math.pi * damping * v * v / w,
                         # dem's other columns (coarse_error ... steady) are blank here
                         std, *[None] * (len(TABLE_COLUMNS) - 7), len(members),
                         max(shares) if shares else None])
    return sorted(rows, key=lambda r: (r[0], r[1]))


def _digest(path: Path) -> str:
    if path.is_dir():
        h = hashlib.sha256()
        for p in sorted(path.iterdir()):
            if p.is_file():
                h.update(p.name.encode() + b"\0" + p.read_bytes())
        return h.hexdigest()[:16]
    return hashlib.sha256(path.read_bytes()).hexdigest()[:16]


def write_measured(out, params: dict, dwells_path, empty_path=None, settle=None,
                   command: str = "") -> list:
    """Reduce the measurement and write ``out/table.csv`` (and ``measured.json``,
    every dwell's f, V, M and harmonics' share); return the paths.

    Parameters
    ----------
    out : path
        The output folder (made if missing).
    params : dict
        The hole's and powder's damper parameters (FMU names, SI) over the
        defaults: the table is bound to them as a DEM table is.
    dwells_path, empty_path : path
        :func:`read_dwells`'s inputs for the powder and for the empty container.
    settle : float, optional
        The settling time skipped in each time history [s].
    command : str
        The command line, for the header.
    """
    p = DamperParameters(**params)
    dwells = read_dwells(dwells_path, settle)
    empty = read_dwells(empty_path, settle, "--empty") if empty_path is not None else None
    rows = reduce_table(p, dwells, empty)
    files = {"dwells": str(dwells_path), "dwells_sha256": _digest(Path(dwells_path))}
    if empty_path is not None:
        files.update(empty=str(empty_path), empty_sha256=_digest(Path(empty_path)))
    setup = dict(source="measured", parameters=asdict(p), files=files,
                 powder_mass=particle_mass(p))
    comments = [f"made by: {command or '(the Python API)'}",
                f"measured: {len(dwells)} dwells reduced on "
                f"{datetime.date.today().isoformat()}; container: "
                + (f"{empty_path} subtracted ({len(empty)} dwells)" if empty is not None
                   else "not subtracted (M given as the powder's)"),
                f"setup: {json.dumps(setup, sort_keys=True)}"]
    details = [dict(frequency=d.frequency, velocity_amplitude=d.velocity_amplitude,
                    mass_real=d.mass.real, mass_imag=d.mass.imag,
                    harmonic_share=d.harmonic_share, source=d.source, empty=is_empty)
               for group, is_empty in ((dwells, False), (empty or [], True)) for d in group]
    with output_lock(out):
        return [write_csv(Path(out) / "table.csv", list(MEASURED_COLUMNS), rows, comments),
                write_json(Path(out) / "measured.json", dict(command=command, setup=setup,
                                                             dwells=details))]
