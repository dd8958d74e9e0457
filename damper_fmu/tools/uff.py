"""Universal File Format dataset 58 (functions of frequency or time), through
pyuff: the records read with their meaning checked, and FRFs written.

UFF 58 says what a function is by codes: the function type (1 time response,
2 auto-spectrum, 4 FRF, ...), and per axis a data type (8 displacement, 11
velocity, 12 acceleration, 13 excitation force, 17 time, 18 frequency) with an
optional units label. An FRF of a response over a force (ordinate data type 8,
11 or 12 over 13) is a receptance X/F, a mobility V/F or an accelerance A/F;
:func:`accelerance` turns each into A/F [(m/s²)/N] (A = iω V = −ω² X), after
the units its labels name (:data:`LENGTH_UNITS`, :data:`FORCE_UNITS`; no label:
SI). The records are written binary (58b, doubles: read back exactly).
"""

from __future__ import annotations

import gc
import math
import re
import warnings
from pathlib import Path

import numpy as np

from damper_fmu.tools.results import atomic_path

__all__ = ["UffError", "is_uff", "read_58", "accelerance", "force_level", "write_frf_uff",
           "LENGTH_UNITS", "FORCE_UNITS", "DATA_TYPES"]

#: UFF data types this tool reads or writes.
DATA_TYPES = {8: "displacement", 11: "velocity", 12: "acceleration", 13: "excitation force",
              17: "time", 18: "frequency"}
#: A length in these units, in metres (a label's length part).
LENGTH_UNITS = {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "in": 0.0254, "ft": 0.3048, "um": 1e-6}
#: A force in these units, in newtons.
FORCE_UNITS = {"n": 1.0, "kn": 1e3, "mn": 1e-3, "lbf": 4.4482216152605, "lb": 4.4482216152605}
G0 = 9.80665                    # m/s²: a "g" in an acceleration label


class UffError(ValueError):
    """A UFF file or record that cannot be used: names the file and the record."""


def is_uff(path) -> bool:
    """Whether ``path`` names a UFF file by its suffix (.uff, .unv)."""
    return Path(path).suffix.lower() in (".uff", ".unv")


def read_58(path) -> list:
    """The dataset 58 records of a UFF file (ASCII or binary), in file order."""
    import pyuff

    path = Path(path)
    if not path.is_file():
        raise UffError(f"{path}: no such file")
    try:
        sets = pyuff.UFF(str(path)).read_sets()
    except Exception as err:            # pyuff raises whatever its parsing meets
        raise UffError(f"{path}: not a readable UFF file ({type(err).__name__}: "
                       f"{err})") from None
    sets = [sets] if isinstance(sets, dict) else list(sets)
    return [s for s in sets if s.get("type") == 58]


def _label_scale(label: str, kind: int, where: str) -> float:
    """The SI value of one unit of a response label (e.g. 'm/s^2', 'g', 'mm/s',
    'in') for data type ``kind``; '' is SI."""
    text = (label or "").strip().lower().replace(" ", "").replace("**", "^")
    if not text or text in ("none", "ndef"):
        return 1.0
    if kind == 12 and text in ("g", "gn"):
        return G0
    m = re.fullmatch(r"([a-z]+)(?:/s(\^?2)?)?", text.replace("s2", "s^2"))
    if m and m.group(1) in LENGTH_UNITS:
        return LENGTH_UNITS[m.group(1)]
    raise UffError(f"{where}: units label {label!r} of a {DATA_TYPES.get(kind, kind)} is "
                   f"not one this tool converts ({', '.join(LENGTH_UNITS)}, per s or s^2, "
                   "or g)")


def _force_scale(label: str, where: str) -> float:
    text = (label or "").strip().lower().replace(" ", "")
    if not text or text in ("none", "ndef"):
        return 1.0
    if text in FORCE_UNITS:
        return FORCE_UNITS[text]
    raise UffError(f"{where}: force units label {label!r} is not one this tool converts "
                   f"({', '.join(FORCE_UNITS)})")


def _frequencies(record: dict, where: str) -> np.ndarray:
    f = np.asarray(record.get("x", ()), float)
    axis = record.get("abscissa_spec_data_type")
    if axis not in (18, 0, None):
        raise UffError(f"{where}: its abscissa is {DATA_TYPES.get(axis, axis)}, not "
                       "frequency (data type 18)")
    if f.size < 1 or not np.all(np.isfinite(f)):
        raise UffError(f"{where}: a frequency that is not a finite number")
    if f.size > 1 and np.any(np.diff(f) <= 0):
        k = int(np.flatnonzero(np.diff(f) <= 0)[0])
        raise UffError(f"{where}: the frequencies do not ascend ({float(f[k])!r} then "
                       f"{float(f[k + 1])!r} Hz)")
    if f[0] < 0:
        raise UffError(f"{where}: a negative frequency {float(f[0])!r} Hz")
    return f


def accelerance(record: dict, where: str) -> tuple:
    """(f [Hz], A/F [(m/s²)/N] complex) of an FRF record (function type 4) of a
    displacement, velocity or acceleration over a force, in its labels' units."""
    if record.get("func_type") != 4:
        raise UffError(f"{where}: function type {record.get('func_type')}, not an FRF (4)")
    kind, over = record.get("ordinate_spec_data_type"), record.get("orddenom_spec_data_type")
    if kind not in (8, 11, 12) or over not in (13, 0, None):
        raise UffError(f"{where}: an FRF of {DATA_TYPES.get(kind, f'data type {kind}')} over "
                       f"{DATA_TYPES.get(over, f'data type {over}')}: this tool takes a "
                       "receptance (8), mobility (11) or accelerance (12) over a force (13)")
    f = _frequencies(record, where)
    h = np.asarray(record.get("data", ()), complex)
    if h.size != f.size or not np.all(np.isfinite(h)):
        raise UffError(f"{where}: {h.size} values for {f.size} frequencies, or a value that "
                       "is not a finite number")
    scale = _label_scale(record.get("ordinate_axis_units_lab", ""), kind, where) \
        / _force_scale(record.get("orddenom_axis_units_lab", ""), where)
    iw = 2j * math.pi * f
    factor = {8: iw ** 2, 11: iw, 12: np.ones_like(iw)}[kind]
    return f, h * scale * factor


def force_level(record: dict, where: str) -> float:
    """The force amplitude [N] a measured FRF was taken at: the record's z-axis value
    with z-axis data type 13 (excitation force), else ``force = X`` in its ID lines."""
    if record.get("z_axis_spec_data_type") == 13 and record.get("z_axis_value"):
        value = float(record["z_axis_value"]) * _force_scale(
            record.get("z_axis_axis_units_lab", ""), where)
    else:
        text = " ".join(str(record.get(f"id{k}", "")) for k in range(1, 6))
        m = re.search(r"force\s*=\s*([-+0-9.eE]+)\s*(\w*)", text, re.IGNORECASE)
        if not m:
            raise UffError(f"{where}: no force level: give it as the record's z-axis value "
                           "(z-axis data type 13, N) or as 'force = X N' in an ID line")
        value = float(m.group(1)) * _force_scale(m.group(2) or "N", where)
    if not (math.isfinite(value) and value > 0):
        raise UffError(f"{where}: force level {value!r} N: must be > 0")
    return value


def write_frf_uff(path, frequency, records: list, description: str = "") -> Path:
    """FRFs as UFF 58 binary records, atomically; returns the path.

    Parameters
    ----------
    path : path
        The file.
    frequency : array (k,)
        f [Hz], ascending.
    records : list of dict
        One per function: ``name`` (ID line 1, e.g. "loaded P6"), ``data`` (k,)
        complex accelerance [(m/s²)/N], ``node``, ``direction`` (1..3 = +X..+Z,
        negative for −), ``ref_node``, ``ref_direction``.
    description : str
        ID line 2 (the case).
    """
    import pyuff

    frequency = np.asarray(frequency, float)
    sets = []
    for r in records:
        sets.append(pyuff.prepare_58(
            binary=1, id1=r["name"][:80], id2=description[:80], id3="", id4="accelerance",
            id5="NONE", func_type=4, ver_num=0, load_case_id=0, rsp_ent_name="NONE",
            rsp_node=int(r["node"]), rsp_dir=int(r["direction"]), ref_ent_name="NONE",
            ref_node=int(r["ref_node"]), ref_dir=int(r["ref_direction"]), ord_data_type=6,
            abscissa_spacing=0, abscissa_spec_data_type=18, abscissa_axis_units_lab="Hz",
            ordinate_spec_data_type=12, ordinate_axis_units_lab="m/s^2",
            orddenom_spec_data_type=13, orddenom_axis_units_lab="N",
            z_axis_spec_data_type=0, data=np.asarray(r["data"], complex), x=frequency))
    path = Path(path)
    with atomic_path(path) as tmp, warnings.catch_warnings():
        # pyuff 2.5 leaves its text handle of a binary record to the collector
        warnings.simplefilter("ignore", ResourceWarning)
        tmp.unlink()                    # pyuff appends to an existing file
        uff = pyuff.UFF(str(tmp))
        for s in sets:                  # one at a time: pyuff 2.5 writes a list over itself
            uff.write_sets(s, mode="add")
        gc.collect()
    return path
