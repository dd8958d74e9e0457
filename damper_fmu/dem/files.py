"""The files of a DEM table's folder that a rerun continues from: the pours'
restarts (``pours/``) and the runs in ``dem.json``, kept when they were made for the
same hole, powder and settings (or a compatible earlier version of them)."""

from __future__ import annotations

import csv
import hashlib
import json
from dataclasses import asdict
from pathlib import Path

from damper_fmu.dem.run import DemError, DemPoint, Pour
from damper_fmu.dem.engine import engine_version
from damper_fmu.component.model import DamperParameters
from damper_fmu.tools.results import atomic_path, write_json

#: The header lines of a table.csv that say how it was made ("# key: value").
_MADE_BY, _SETUP, PARTIAL = "made by", "setup", "partial"

__all__ = ["read_setup", "read_done", "header", "PARTIAL", "compatible", "previous_runs",
           "load_pours", "save_pour", "as_point", "run_key", "unreadable", "previous",
           "read_dem_json"]


def unreadable(path: Path, err: Exception, flag: str = "--out") -> DemError:
    """The error for a file of the folder given as ``flag`` that cannot be read."""
    why = (err.strerror if isinstance(err, OSError) and err.strerror
           else "not UTF-8 text" if isinstance(err, UnicodeDecodeError)
           else f"not what dem writes: {err}")
    then = ("move it away, or give another --out" if flag == "--out"
            else f"give {flag} a folder that a finished dem run wrote")
    return DemError(f"{flag} {str(path.parent)!r}: its {path.name} cannot be read ({why}); "
                    f"{then}")


def run_key(f: float, v: float, d: float, seed: int, modulus: float) -> tuple:
    """A run's key: (f [Hz], V [m/s], d [m], seed, E [Pa]).

    Parameters
    ----------
    f : float
        [Hz].
    v : float
        The wall's V [m/s].
    d : float
        The grain size [m].
    seed : int
        The pour's seed.
    modulus : float
        E [Pa].
    """
    return (float(f), float(v), float(d), int(seed), float(modulus))


#: Settings added since a table's runs may have been made, with the value that
#: reproduces how they were run then (max_warmup: an unsteady old run is redone).
_ANY = object()
_NEW_SETTINGS = {"filling": "poured", "pour_modulus": None, "max_warmup": _ANY}


def compatible(found: dict, wanted: dict) -> list:
    """The setup entries in which a table made earlier (``found``) differs from the
    one asked now: [] when its runs are runs of this table. Its grain sizes and
    moduli may differ (a run keeps its own). Parameters added since count as equal
    at their defaults; a table from before the modulus ladder ran at its
    ``settings.modulus``, one rung of the ladder."""
    defaults = asdict(DamperParameters())
    differ = [f"parameters.{k}" for k, v in wanted["parameters"].items()
              if found.get("parameters", {}).get(k, defaults[k] if k in _NEW_PARAMETERS
                                                 else None) != v]
    settings = found.get("settings", {})
    for k, v in wanted["settings"].items():
        if k in settings:
            same = settings[k] == v
        else:
            same = k in _NEW_SETTINGS and (_NEW_SETTINGS[k] is _ANY or _NEW_SETTINGS[k] == v)
        if not same:
            differ.append(f"settings.{k}")
    return differ


#: Parameters added since a table's runs may have been made (they did not change them).
_NEW_PARAMETERS = ("particle_modulus", "particle_poisson")


def _run_modulus(found: dict) -> float | None:
    """The modulus of a pre-ladder table's runs (its ``settings.modulus``)."""
    return found.get("settings", {}).get("modulus")


def header(command: str, setup: dict) -> list:
    return [f"{_MADE_BY}: {command or '(the Python API)'}",
            f"engine: {engine_version()}",
            f"{_SETUP}: {json.dumps(setup, sort_keys=True)}"]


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
        raise unreadable(path, err) from None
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
        raise unreadable(path, err) from None
    return rows, setup


def _pour_files(out: Path, d: float, seed: int) -> tuple:
    """(the pour's details, its restart) in ``out/pours``."""
    base = f"d{d!r}-seed{seed}"
    return out / "pours" / f"{base}.json", out / "pours" / f"{base}.restart"


def load_pours(out: Path, diameters, seeds, settled: float | None = None) -> dict:
    """The pours kept in ``out/pours`` {(d, seed): Pour}; one written before pours
    recorded their modulus is taken as settled at ``settled`` [Pa] (the modulus it
    was poured at: the setup's ``pour_modulus``, else its softest modulus)."""
    found = {}
    for d in diameters:
        for seed in seeds:
            meta, data = _pour_files(out, d, seed)
            if meta.exists() and data.exists():
                try:            # a damaged pour is poured again (each is written atomically)
                    info = json.loads(meta.read_text())
                    restart = data.read_bytes()
                    if hashlib.sha256(restart).hexdigest() == info.pop("sha256", None):
                        info.setdefault("modulus", settled)
                        found[(d, seed)] = Pour(restart=restart, **info)
                except (OSError, ValueError, TypeError, AttributeError):
                    continue
    return found


def save_pour(out: Path, bed: Pour) -> None:
    meta, data = _pour_files(out, bed.grain_diameter, bed.seed)
    with atomic_path(data) as tmp:
        tmp.write_bytes(bed.restart)
    info = {k: v for k, v in asdict(bed).items() if k != "restart"}
    info["sha256"] = hashlib.sha256(bed.restart).hexdigest()
    write_json(meta, info)


def read_dem_json(path: Path, flag: str = "--out") -> dict | None:
    """A dem.json's object (None if there is none); one that cannot be read, or is
    not a JSON object, is a DemError naming it by the folder's ``flag`` (its runs
    are never overwritten)."""
    if not Path(path).exists():
        return None
    try:
        info = json.loads(Path(path).read_text(encoding="utf-8"))
        if not isinstance(info, dict):
            raise ValueError("not a JSON object")
    except (OSError, ValueError) as err:
        raise unreadable(Path(path), err, flag) from None
    return info


def previous(path: Path, setup: dict) -> tuple:
    """(runs, pours) that a dem.json of a compatible setup holds: the runs {(f, V, d,
    seed, E): details}, and the pours' records {(d, seed): details} (without their
    restarts, which are in ``pours/``), so that a rerun without ``pours/``, which is
    not kept in git, still records them and their cost. A run that was not steady
    and has no record of its warm-up (made before the warm-up ran until steady) is
    left out, to be run again."""
    info = read_dem_json(path)
    if info is None:
        return {}, {}
    found = info.get("setup") or {}
    if found != setup and compatible(found, setup):
        return {}, {}
    runs = {}
    for r in info.get("runs", []):
        modulus = r.get("modulus") or _run_modulus(found)
        if modulus is None:
            continue
        r = dict(r, modulus=modulus)
        if r.get("warmup_cycles") is None and not as_point(r).steady:
            continue
        runs[run_key(r["frequency"], r["velocity_amplitude"], r["grain_diameter"], r["seed"],
                  modulus)] = r
    pours = {(float(b["grain_diameter"]), int(b["seed"])): b for b in info.get("pours", [])
             if isinstance(b, dict) and "grain_diameter" in b and "seed" in b}
    return runs, pours


def previous_runs(path: Path, setup: dict) -> dict:
    """The runs of :func:`previous`: {(f, V, d, seed, E): details}."""
    return previous(path, setup)[0]


def as_point(details: dict) -> DemPoint:
    names = DemPoint.__dataclass_fields__
    return DemPoint(**{k: v for k, v in details.items() if k in names})

