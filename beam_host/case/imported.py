"""An imported structure's [structure] table and its files, read and checked once.

A case's ``[structure]`` table (``kind = "modal"`` or ``"matrices"``,
``docs/host.md``) names the files; :func:`parse_structure` reads and checks
them (every bad value raises :class:`beam_host.errors.DataFileError` or
:class:`beam_host.errors.CaseError` naming the file, row and column, or the
field) and returns a :class:`StructureSpec`. The readers keep what they read per
file fingerprint, for :func:`beam_host.structures.imported.modal_model`, which
makes the model in modal coordinates from the spec.
"""

from __future__ import annotations

import functools
import math
import os
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from beam_host.case.fe_files import DIRECTIONS, UNITS, file_units, read_full, read_modes, \
    unit_scales
from beam_host.errors import CaseError, DataFileError, no_extra, read_csv

__all__ = ["KINDS", "StructureSpec", "parse_structure", "read_shapes", "read_locations",
           "read_matrix", "fingerprint"]

KINDS = ("beam", "modal", "matrices", "nastran", "ansys", "uff")
#: The kinds read from an FE program's or a modal analyser's file (beam_host.case.fe_files).
FILE_KINDS = ("nastran", "ansys", "uff")
SYMMETRY_TOL = 1e-10


@dataclass(frozen=True)
class StructureSpec:
    """An imported structure: its files (absolute paths) and their fingerprints
    (size, mtime: a changed file is read again), the location names in file
    order; ``frequencies`` [Hz] and ``damping_ratios`` of a modal model,
    ``fmax`` [Hz] of a matrix model (the highest frequency it must be accurate
    to)."""

    kind: str
    files: tuple                     # ((key, absolute path), ...)
    fingerprint: tuple
    location_names: tuple
    frequencies: tuple = ()
    damping_ratios: tuple | None = None
    fmax: float = 450.0
    #: a file kind's locations as (node id, direction 1..3 = X..Z), in name order
    nodes: tuple = ()
    #: a file kind's unit system (a UNITS name, or ((length|mass|time, scale), ...))
    units: object = None
    #: a file kind's rigid-body modes: "refuse" (the default) or "keep" (at 0 Hz)
    rigid_modes: str = "refuse"
    #: "mass" where the file's shapes are mass-normalised and it gives no masses
    normalisation: str | None = None

    def file(self, key: str) -> str | None:
        return dict(self.files).get(key)

    def uff_node(self, name: str) -> tuple:
        """(node, direction) of location ``name`` (:meth:`Case.uff_node`)."""
        i = self.location_names.index(name)
        return self.nodes[i] if self.nodes else (i + 1, 3)

    @property
    def locations_file(self) -> str:
        if self.kind in FILE_KINDS or (self.kind == "matrices" and self.nodes):
            return "[structure.locations]"
        return Path(self.file("shapes" if self.kind == "modal" else "locations")).name

    def file_modes(self):
        """A file kind's :class:`beam_host.case.fe_files.FileModes` (read once)."""
        return read_modes(self.kind, self.file("file"), self.units,
                          tuple((n, node, d) for n, (node, d) in zip(self.location_names,
                                                                     self.nodes)),
                          self.fmax, self.rigid_modes, self.normalisation, self.fingerprint,
                          self.file("full"))

    def full_matrices(self) -> tuple:
        """A .full matrices structure's (M [kg], K [N/m], dof table) in SI."""
        return read_full(self.file("full"), self.units, self.fingerprint)

    def full_dofs(self) -> np.ndarray:
        """A .full structure's locations as indices of its free DOFs (a CaseError
        naming a location whose node and direction is not one of them)."""
        _, K, dofs = self.full_matrices()
        index = {(int(n), int(c)): i for i, (n, c) in enumerate(dofs)}
        out = []
        for name, (node, d) in zip(self.location_names, self.nodes):
            if (node, d - 1) not in index:
                raise CaseError(f"structure.locations.{name}", [node, "XYZ"[d - 1]],
                                f"not a free DOF of {Path(self.file('full')).name} (a node "
                                f"it lacks, or one constrained in {'XYZ'[d - 1]}; it has "
                                f"{len(dofs)} free DOFs)")
            out.append(index[(node, d - 1)])
        return np.array(out)

    def to_table(self) -> dict:
        """The [structure] table (absolute paths) that gives this spec back."""
        table = {"kind": self.kind, **dict(self.files)}
        if self.nodes:
            table["locations"] = {n: [node, "XYZ"[d - 1]]
                                  for n, (node, d) in zip(self.location_names, self.nodes)}
        if self.units is not None:
            table["units"] = dict(self.units) if isinstance(self.units, tuple) else self.units
        if self.kind in FILE_KINDS:
            table["fmax"] = self.fmax
            if self.rigid_modes != "refuse":
                table["rigid_modes"] = self.rigid_modes
            if self.normalisation is not None:
                table["normalisation"] = self.normalisation
            if self.damping_ratios is not None:
                table["damping_ratios"] = list(self.damping_ratios)
            return table
        if self.file("full"):
            table["fmax"] = self.fmax
            return table
        if self.kind == "modal":
            table["frequencies"] = list(self.frequencies)
            if self.damping_ratios is not None:
                table["damping_ratios"] = list(self.damping_ratios)
        else:
            table["fmax"] = self.fmax
        return table


# ---------------------------------------------------------------------------
# Reading and checking
# ---------------------------------------------------------------------------

def _path(table: dict, key: str, base_dir: Path, required: bool = True) -> str | None:
    value = table.get(key)
    if value is None and not required:
        return None
    if not isinstance(value, str) or not value:
        raise CaseError(f"structure.{key}", value, "a file name (relative to the case file)")
    path = (base_dir / value).resolve()
    if not path.is_file():
        raise CaseError(f"structure.{key}", value, f"no such file ({path})")
    return str(path)


def fingerprint(paths) -> tuple:
    return tuple((p, os.stat(p).st_size, os.stat(p).st_mtime_ns) for p in paths if p)


def _real_list(table: dict, key: str, ok, allowed: str, required: bool = True):
    values = table.get(key)
    if values is None and not required:
        return None
    if not isinstance(values, list) or not values:
        raise CaseError(f"structure.{key}", values, f"a non-empty list; {allowed}")
    for i, v in enumerate(values):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                or not ok(float(v), i, values):
            raise CaseError(f"structure.{key}[{i}]", v, allowed)
    return tuple(float(v) for v in values)


def _short_header(header: list) -> str:
    """``header`` as the user would write it, shortened in the middle when long."""
    shown = header if len(header) <= 4 else header[:2] + ["…"] + header[-1:]
    return repr(",".join(shown))


def _csv_rows(path: str, header: list) -> list:
    """Rows of a CSV file whose header must be ``header``; distinct location names
    in its first column."""
    def check_header(got: list) -> None:
        if got == header:
            return
        if not got:
            raise DataFileError(path, 1, None, "an empty file: expected the header "
                                + _short_header(header))
        missing = [c for c in header if c not in got]
        extra = [c for c in got if c not in header]
        problems = ([f"missing column{'s' if len(missing) > 1 else ''} "
                     + ", ".join(missing)] if missing else []) \
            + ([f"unexpected column{'s' if len(extra) > 1 else ''} " + ", ".join(extra)]
               if extra else [])
        if not problems:
            problems = ["the columns are out of order"]
        raise DataFileError(path, 1, None, f"header: {'; '.join(problems)} (expected "
                            f"{_short_header(header)})")

    rows = list(read_csv(path, check_header)[1])
    names = set()
    for i, r in rows:
        if not r[0] or r[0] in names:
            raise DataFileError(path, i, header[0], f"{r[0]!r}: location names must be "
                                "non-empty and distinct")
        names.add(r[0])
    return rows


@functools.lru_cache(maxsize=8)
def read_shapes(path: str, modes: int, fingerprint) -> tuple:
    header = ["location"] + [f"mode_{k}" for k in range(1, modes + 1)]
    rows = _csv_rows(path, header)
    names, values = [], []
    for i, r in rows:
        row = []
        for column, text in zip(header[1:], r[1:]):
            try:
                v = float(text)
            except ValueError:
                raise DataFileError(path, i, column, f"{text!r} is not a number") from None
            if not math.isfinite(v):
                raise DataFileError(path, i, column, f"{text!r}: shapes must be finite "
                                    "[1/sqrt(kg)]")
            row.append(v)
        names.append(r[0])
        values.append(row)
    return tuple(names), np.array(values)


@functools.lru_cache(maxsize=8)
def read_locations(path: str, size: int, fingerprint) -> tuple:
    rows = _csv_rows(path, ["location", "dof"])
    names, dofs = [], []
    for i, (name, text) in rows:
        try:
            dof = int(text)
        except ValueError:
            raise DataFileError(path, i, "dof", f"{text!r} is not an integer") from None
        if not 0 <= dof < size:
            raise DataFileError(path, i, "dof", f"{dof} is out of range: the matrices have "
                                f"{size} DOFs (0-based, 0..{size - 1})")
        names.append(name)
        dofs.append(dof)
    return tuple(names), np.array(dofs)


@functools.lru_cache(maxsize=8)
def read_matrix(path: str, fingerprint):
    """A Matrix Market file as a symmetric CSR matrix (checked)."""
    import scipy.io
    import scipy.sparse

    try:
        rows, cols, _, form, field, symmetry = scipy.io.mminfo(path)
    except (OSError, ValueError) as err:
        raise DataFileError(path, None, None, f"not a Matrix Market file ({err})") from None
    if form != "coordinate":
        raise DataFileError(path, None, None, f"{form} format: a sparse (coordinate) Matrix "
                            "Market file is needed")
    if field not in ("real", "integer"):
        raise DataFileError(path, None, None, f"field {field!r}: real entries are needed")
    if rows != cols:
        raise DataFileError(path, None, None, f"{rows} x {cols}: must be square")
    A = scipy.sparse.csr_matrix(scipy.io.mmread(path))
    if not np.all(np.isfinite(A.data)):
        k = int(np.flatnonzero(~np.isfinite(A.data))[0])
        r = int(np.searchsorted(A.indptr, k, side="right") - 1)
        raise DataFileError(path, r + 1, str(int(A.indices[k]) + 1), "entry is not finite")
    if symmetry == "general":
        D = (A - A.T).tocoo()
        scale = abs(A).max() if A.nnz else 1.0
        if D.nnz and abs(D).max() > SYMMETRY_TOL * scale:
            k = int(np.argmax(np.abs(D.data)))
            raise DataFileError(path, int(D.row[k]) + 1, str(int(D.col[k]) + 1),
                                f"not symmetric: A[i, j] - A[j, i] = {D.data[k]:.6g} "
                                f"(rows and columns 1-based as in the file; allowed "
                                f"{SYMMETRY_TOL:g} x max|A|)")
    return A


def _locations(table: dict) -> tuple:
    """([structure.locations] names, ((node, direction 1..3), ...))."""
    locs = table.get("locations")
    if not isinstance(locs, dict) or not locs:
        raise CaseError("structure.locations", locs, 'a table of name = [node id, "X" | "Y" '
                        '| "Z"] (e.g. H1 = [1042, "Z"])')
    names, nodes = [], []
    for name, value in locs.items():
        ok = isinstance(value, list) and len(value) == 2 and isinstance(value[0], int) \
            and not isinstance(value[0], bool) and value[0] > 0 \
            and isinstance(value[1], str) and value[1].upper() in DIRECTIONS
        if not ok:
            raise CaseError(f"structure.locations.{name}", value, '[node id > 0, "X" | "Y" | '
                            '"Z"] (a direction of the model\'s global frame)')
        names.append(name)
        nodes.append((value[0], DIRECTIONS[value[1].upper()]))
    return tuple(names), tuple(nodes)


def _fmax(table: dict) -> float:
    fmax = table.get("fmax", 450.0)
    if isinstance(fmax, bool) or not isinstance(fmax, (int, float)) or not fmax > 0 \
            or not math.isfinite(fmax):
        raise CaseError("structure.fmax", fmax, "> 0 [Hz]: the highest frequency of interest")
    return float(fmax)


def _file_structure(kind: str, table: dict, base_dir: Path) -> StructureSpec:
    """A [structure] of an FE program's file (beam_host.case.fe_files)."""
    no_extra(table, "structure", ("kind", "file", "units", "fmax", "locations",
                                   "rigid_modes", "normalisation", "damping_ratios", "full"))
    path = _path(table, "file", base_dir)
    full = _path(table, "full", base_dir, required=False) if kind == "ansys" else None
    if kind != "ansys" and "full" in table:
        raise CaseError("structure.full", table["full"], "only with kind = \"ansys\" (the "
                        ".full of the .rst's run, for its generalised masses)")
    units = table.get("units")
    if units is None:
        units = _file_units(kind, path)
    else:
        unit_scales(units, "structure.units")
    rigid = table.get("rigid_modes", "refuse")
    if rigid not in ("refuse", "keep"):
        raise CaseError("structure.rigid_modes", rigid, '"refuse" (the default) or "keep" '
                        "(rigid-body modes at 0 Hz)")
    norm = table.get("normalisation")
    if norm not in (None, "mass"):
        raise CaseError("structure.normalisation", norm, '"mass": the shapes are '
                        "mass-normalised (where the file gives no generalised masses)")
    names, nodes = _locations(table)
    fmax = _fmax(table)
    files = (("file", path),) + ((("full", full),) if full else ())
    units = _hashable(units)
    spec = StructureSpec(kind, files, fingerprint([path, full]), names, fmax=fmax,
                         nodes=nodes, units=units, rigid_modes=rigid, normalisation=norm)
    modes = spec.file_modes()                  # read and checked now, once
    ratios = _real_list(table, "damping_ratios", lambda v, i, vs: v >= 0,
                        "a damping ratio >= 0", required=False)
    if ratios is not None and len(ratios) != len(modes.frequencies):
        raise CaseError("structure.damping_ratios", list(ratios), f"one per kept mode: "
                        f"{len(modes.frequencies)} values (the modes below 2 fmax)")
    return replace(spec, frequencies=modes.frequencies, damping_ratios=ratios)


def _full_structure(table: dict, base_dir: Path) -> StructureSpec:
    """kind = "matrices" from an MAPDL .full (its M and K), locations by node."""
    no_extra(table, "structure", ("kind", "full", "units", "locations", "fmax"))
    path = _path(table, "full", base_dir)
    units = table.get("units")
    if units is None:
        raise CaseError("structure.units", None, f"{Path(path).name}: a .full does not say "
                        f"its units: give them, one of {', '.join(UNITS)}, or {{length, mass, "
                        "time}} in m, kg, s")
    unit_scales(units, "structure.units")
    names, nodes = _locations(table)
    spec = StructureSpec("matrices", (("full", path),), fingerprint([path]), names,
                         fmax=_fmax(table), nodes=nodes, units=_hashable(units))
    spec.full_dofs()                           # read and checked now, once
    return spec


def _hashable(units):
    """A units table as sorted (name, scale) pairs (a spec is a cache key)."""
    return tuple(sorted(units.items())) if isinstance(units, dict) else units


def _file_units(kind: str, path: str):
    """The units a file states itself (UFF 164, an .rst's header), else a CaseError:
    Nastran files have none."""
    found = file_units(kind, path)
    if found is None:
        raise CaseError("structure.units", None, f"{Path(path).name} does not say its units"
                        f"{' (Nastran files never do)' if kind == 'nastran' else ''}: give "
                        f"them, one of {', '.join(UNITS)}, or {{length, mass, time}} in m, "
                        "kg, s")
    return found


def parse_structure(table: dict, base_dir: Path) -> StructureSpec:
    """Read and check the files of a [structure] table (module docstring)."""
    kind = table.get("kind")
    if kind not in KINDS:
        raise CaseError("structure.kind", kind, f"one of {', '.join(KINDS)}")
    if kind in FILE_KINDS:
        return _file_structure(kind, table, base_dir)
    if kind == "modal":
        no_extra(table, "structure", ("kind", "frequencies", "damping_ratios", "shapes"))
        freqs = _real_list(table, "frequencies",
                           lambda v, i, vs: v > 0 and (i == 0 or v >= vs[i - 1]),
                           "> 0 [Hz] and ascending (each >= the one before)")
        # >= 1 allowed: a Rayleigh-damped model's stiffest modes are overdamped
        ratios = _real_list(table, "damping_ratios", lambda v, i, vs: v >= 0,
                            "a damping ratio >= 0", required=False)
        if ratios is not None and len(ratios) != len(freqs):
            raise CaseError("structure.damping_ratios", list(ratios),
                            f"one per mode: {len(freqs)} values")
        shapes = _path(table, "shapes", base_dir)
        fp = fingerprint([shapes])
        names, _ = read_shapes(shapes, len(freqs), fp)
        return StructureSpec("modal", (("shapes", shapes),), fp, names, freqs, ratios)
    if "full" in table:
        return _full_structure(table, base_dir)
    no_extra(table, "structure", ("kind", "mass", "stiffness", "damping", "locations",
                                   "fmax"))
    files = {key: _path(table, key, base_dir, key != "damping")
             for key in ("mass", "stiffness", "damping", "locations")}
    fmax = table.get("fmax", 450.0)
    if isinstance(fmax, bool) or not isinstance(fmax, (int, float)) or not fmax > 0:
        raise CaseError("structure.fmax", fmax, "> 0 [Hz]: the highest frequency of interest")
    fp = fingerprint(files.values())
    sizes = {}
    for key in ("mass", "stiffness", "damping"):
        if files[key]:
            sizes[key] = read_matrix(files[key], fingerprint([files[key]])).shape[0]
    n_k = sizes["stiffness"]           # the reference: locations.csv indexes its DOFs
    for key in ("mass", "damping"):
        if key in sizes and sizes[key] != n_k:
            raise DataFileError(files[key], None, None, f"{sizes[key]} x {sizes[key]}, but "
                                f"the stiffness {Path(files['stiffness']).name} is {n_k} x "
                                f"{n_k}: the matrices must have the same size")
    names, _ = read_locations(files["locations"], sizes["stiffness"], fingerprint(
        [files["locations"]]))
    return StructureSpec("matrices", tuple((k, v) for k, v in files.items() if v), fp, names,
                         fmax=float(fmax))
