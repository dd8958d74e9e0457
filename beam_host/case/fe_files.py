"""Modal models straight from an FE program's or a modal analyser's file: a Nastran
OP2 (SOL 103; pyNastran), an MAPDL modal result ``.rst`` (ansys-mapdl-reader),
a UFF of mode shapes (dataset 55 or 2414, nodes 15 or 2411; pyuff); and MAPDL's
``.full`` mass and stiffness matrices (host-and-cosim.md section 11).

Every reader gives the same thing, :class:`FileModes`: per mode its frequency
and, at each named location (a node and a direction X, Y or Z of the model's
global frame), its shape mass-normalised in SI [1/sqrt(kg)]. The traps are
handled here, once:

- **normalisation**: a shape ψ with generalised mass μ = ψᵀMψ (Nastran's
  LAMA table, UFF 55's modal mass; NORM=MAX gives μ ≠ 1) becomes ψ/√μ;
- **units**: the model's (:data:`UNITS`, or ``{length, mass, time}`` scale
  factors to m, kg, s) are declared in the case where the file has none; a
  frequency in 1/time unit is f/T [Hz]; a shape normalised to unit modal mass
  in the model's mass unit is ψ/√(M) in SI (lengths cancel: ψ is a ratio);
- **frames**: an OP2's grid output frames (CD) are rotated to basic; a UFF
  node whose displacement frame is not the global one is refused;
- **rigid-body modes** (below :data:`RIGID_HZ`): refused in one line, or with
  ``rigid_modes = "keep"`` kept at exactly 0 Hz;
- **fmax**: the modes below 2 fmax are kept (as the matrices' reduction), with a
  warning where the file's modes stop below fmax.
"""

from __future__ import annotations

import functools
import math
import subprocess
import sys
import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from beam_host.errors import CaseError, DataFileError

__all__ = ["UNITS", "DIRECTIONS", "RIGID_HZ", "FileModes", "unit_scales", "read_modes",
           "read_full", "file_units", "READERS"]

#: Unit systems: (length [m], mass [kg], time [s]) of one model unit.
UNITS = {"SI": (1.0, 1.0, 1.0), "mm-t-s": (1e-3, 1e3, 1.0), "mm-kg-ms": (1e-3, 1.0, 1e-3),
         "in-lbf-s": (0.0254, 4.4482216152605 / 0.0254, 1.0),
         "m-kg-s": (1.0, 1.0, 1.0), "mm-g-ms": (1e-3, 1e-3, 1e-3)}
#: A location's direction in the model's global frame: X, Y, Z (1, 2, 3).
DIRECTIONS = {"X": 1, "Y": 2, "Z": 3}
#: A mode below this is a rigid-body mode [Hz] (numerically zero: 1e-10..1e-3 Hz).
RIGID_HZ = 0.1
#: The readers per structure kind: (the Python package, how to install it).
READERS = {"nastran": ("pyNastran", 'python -m pip install --no-deps "pyNastran==1.4.1" '
                       "cpylog docopt-ng"),
           "ansys": ("ansys.mapdl.reader", 'python -m pip install -e ".[ansys]" (or pip '
                     "install ansys-mapdl-reader)"),
           "uff": ("pyuff", "python -m pip install pyuff")}


@dataclass(frozen=True)
class FileModes:
    """A file's modes at the case's locations.

    Parameters
    ----------
    frequencies : tuple of float
        The kept modes' frequencies [Hz] (rigid-body ones at 0 when kept).
    file_frequencies : tuple of float
        The same modes' frequencies as the file gives them [1/time unit].
    shapes : dict
        Location name -> (modes,) mass-normalised shape [1/sqrt(kg)].
    rigid : int
        Rigid-body modes kept [-].
    dropped : int
        Modes of the file above 2 fmax, not kept [-].
    warning : str or None
        Said when the model is used (not while the case is checked): the file's
        modes stop below fmax.
    """

    frequencies: tuple
    file_frequencies: tuple
    shapes: dict
    rigid: int
    dropped: int
    warning: str | None = None


def unit_scales(units, where: str) -> tuple:
    """(length [m], mass [kg], time [s]) of ``units``: a :data:`UNITS` name or a
    table ``{length = .., mass = .., time = ..}`` of scale factors (or that table
    as its sorted (name, scale) pairs, as a spec keeps it)."""
    if isinstance(units, tuple):
        units = dict(units)
    if isinstance(units, str) and units in UNITS:
        return UNITS[units]
    if isinstance(units, dict):
        try:
            scales = tuple(float(units[k]) for k in ("length", "mass", "time"))
        except (KeyError, TypeError, ValueError):
            scales = ()
        if len(scales) == 3 and all(math.isfinite(s) and s > 0 for s in scales) \
                and set(units) <= {"length", "mass", "time"}:
            return scales
    raise CaseError(where, units, f"one of {', '.join(UNITS)}, or a table {{length, mass, "
                    "time} of the model unit's size in m, kg and s")


def _modal(path: str, cycles, gm, nodes: dict, locations: dict, scales, fmax: float,
           rigid_modes: str) -> FileModes:
    """FileModes from the file's frequencies [1/time unit], generalised masses
    [mass unit] and translations ``nodes`` node id -> (modes, 3) in the global
    frame; ``locations`` name -> (node, direction)."""
    _, mass, time = scales
    cycles, gm = np.asarray(cycles, float), np.asarray(gm, float)
    if cycles.size == 0:
        raise DataFileError(path, None, None, "no modes in it")
    hz = cycles / time
    bad = np.flatnonzero(~(np.isfinite(gm) & (gm > 0)))
    if bad.size:
        raise DataFileError(path, None, None, f"mode {bad[0] + 1}: generalised mass "
                            f"{gm[bad[0]]!r}: the shapes cannot be mass-normalised")
    rigid = np.abs(hz) < RIGID_HZ
    if rigid.any() and rigid_modes != "keep":
        raise DataFileError(path, None, None, f"{int(rigid.sum())} rigid-body mode(s) "
                            f"(below {RIGID_HZ:g} Hz: {', '.join(f'{x:.3g}' for x in hz[rigid])}"
                            " Hz), a free-free model: constrain it, or keep them at 0 Hz with "
                            '[structure] rigid_modes = "keep"')
    keep = hz <= 2.0 * fmax
    short = (f"{Path(path).name}: its modes stop at {hz.max():.6g} Hz, below fmax = {fmax:g} "
             "Hz: the response above misses the modes not computed") if hz.max() < fmax else None
    if not keep.any():
        raise DataFileError(path, None, None, f"no mode below 2 fmax = {2 * fmax:g} Hz (the "
                            f"first is {hz.min():.6g} Hz)")
    scale = 1.0 / np.sqrt(gm[keep] * mass)
    shapes = {}
    for name, (node, direction) in locations.items():
        if node not in nodes:
            some = ", ".join(map(str, sorted(nodes)[:8]))
            raise CaseError(f"structure.locations.{name}", [node, "XYZ"[direction - 1]],
                            f"node {node} is not in {Path(path).name} (it has "
                            f"{len(nodes)} nodes: {some}{', ...' if len(nodes) > 8 else ''})")
        shapes[name] = np.asarray(nodes[node], float)[keep, direction - 1] * scale
    freqs = np.where(rigid[keep], 0.0, hz[keep])
    return FileModes(tuple(map(float, freqs)), tuple(map(float, cycles[keep])), shapes,
                     int(rigid[keep].sum()), int((~keep).sum()), short)


def _need(kind: str):
    package, install = READERS[kind]
    try:
        return __import__(package, fromlist=["_"])
    except ImportError:
        raise CaseError("structure.kind", kind, f"reading it needs {package.split('.')[0]}, "
                        f"not installed here: {install}") from None


# ---------------------------------------------------------------------------
# The readers
# ---------------------------------------------------------------------------

def _nastran(path: str, normalisation: str | None) -> tuple:
    """(cycles, generalised masses, nodes) of an OP2, read in a child process
    (:mod:`beam_host.case.op2_reader`)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "modes.npz"
        done = subprocess.run([sys.executable, "-m", "beam_host.case.op2_reader", path,
                               str(out)], capture_output=True, text=True)
        if done.returncode != 0:
            lines = done.stderr.strip().splitlines() or [f"status {done.returncode}"]
            if "is not installed" in lines[-1]:
                raise CaseError("structure.kind", "nastran", lines[-1])
            raise DataFileError(path, None, None, lines[-1])
        with np.load(out) as data:
            d = {k: data[k] for k in data.files}
    if not int(d["has_geometry"]):
        warnings.warn(f"{Path(path).name} holds no geometry (PARAM,POST wrote none): its grids' "
                      "output frames (CD) cannot be checked, the shapes are taken as given, in "
                      "the basic frame")
    gm = d["generalized_mass"]
    if not int(d["has_lama"]):
        if normalisation != "mass":
            raise DataFileError(path, None, None, "no eigenvalue table (LAMA) in it, so no "
                                "generalised masses: say normalisation = \"mass\" if its "
                                "shapes are mass-normalised (EIGRL's default NORM=MASS)")
        gm = np.ones(gm.size)
    nodes = {int(n): d["shapes"][:, i, :] for i, n in enumerate(d["nids"])}
    return d["cycles"], gm, nodes


def _ansys(path: str, full: str | None, normalisation: str | None) -> tuple:
    """(frequencies, generalised masses, nodes) of an MAPDL modal .rst. The .rst
    keeps no generalised masses: they are φᵀMφ with the M of the run's ``full``
    file, or 1 with ``normalisation = "mass"`` (MAPDL's default, MODOPT Nrmkey
    OFF); with neither, a CaseError."""
    reader = _need("ansys")
    if full is None and normalisation != "mass":
        raise CaseError("structure.full", None, f"{Path(path).name} holds no generalised "
                        "masses: give the run's .full (full = \"file.full\") to compute "
                        'them, or normalisation = "mass" if MAPDL mass-normalised the modes '
                        "(its default)")
    try:
        rst = reader.read_binary(path)
        freqs = np.asarray(rst.time_values, float)
        nodes = {}
        for k in range(rst.nsets):
            nnum, disp = rst.nodal_displacement(k)
            for n, row in zip(nnum, disp):
                nodes.setdefault(int(n), []).append(np.asarray(row[:3], float))
    except Exception as err:            # the reader raises what its parsing meets
        raise DataFileError(path, None, None, f"not an MAPDL result ansys-mapdl-reader can "
                            f"read ({type(err).__name__}: {err})") from None
    if rst.nsets == 0:
        raise DataFileError(path, None, None, "no modes in it (no result sets)")
    nodes = {n: np.array(v) for n, v in nodes.items()}
    gm = np.ones(freqs.size)
    if full is not None:
        M, _, dofs = _full_matrices(full)
        index = {(int(n), int(c)): i for i, (n, c) in enumerate(dofs)}
        phi = np.zeros((freqs.size, M.shape[0]))
        for n, v in nodes.items():
            for c in range(3):
                if (n, c) in index:
                    phi[:, index[(n, c)]] = v[:, c]
        gm = np.einsum("ki,ki->k", phi, (M @ phi.T).T)
    return freqs, gm, nodes


def _uff(path: str, normalisation: str | None) -> tuple:
    """(frequencies, generalised masses, nodes) of UFF 55 (or 2414) mode shapes."""
    _need("uff")
    import pyuff

    try:
        sets = pyuff.UFF(path).read_sets()
    except Exception as err:
        raise DataFileError(path, None, None, f"not a readable UFF file ({type(err).__name__}: "
                            f"{err})") from None
    sets = [sets] if isinstance(sets, dict) else list(sets)
    modes = [s for s in sets if s.get("type") == 55 and s.get("analysis_type") == 2]
    modes += [s for s in sets if s.get("type") == 2414 and s.get("analysis_type") == 2]
    if not modes:
        have = ", ".join(str(s.get("type")) for s in sets) or "none"
        raise DataFileError(path, None, None, f"no mode shapes in it (no dataset 55 or 2414 "
                            f"of a normal-mode analysis; its datasets: {have})")
    frames = [s for s in sets if s.get("type") in (15, 2411)]
    for s in frames:
        off = np.flatnonzero(np.asarray(s.get("disp_cs", []), float) != 0)
        if off.size:
            raise DataFileError(path, None, None, f"node {int(s['node_nums'][off[0]])}: its "
                                f"displacements are in frame {int(s['disp_cs'][off[0]])}, not "
                                "the global one (dataset 2420 frames are not read): export "
                                "them in the global frame")
    freqs, gm, nodes = [], [], {}
    for k, s in enumerate(modes):
        freqs.append(float(s.get("freq", s.get("eig", 0.0))))
        m = float(s.get("modal_m", 0.0) or 0.0)
        if m <= 0.0:
            if normalisation != "mass":
                raise DataFileError(path, None, None, f"mode {k + 1} has no modal mass (0): "
                                    "say how its shapes are normalised, [structure] "
                                    'normalisation = "mass" if they are mass-normalised')
            m = 1.0
        gm.append(m)
        if s["type"] == 55:
            triple = np.column_stack([np.real(s["r1"]), np.real(s["r2"]), np.real(s["r3"])])
        else:
            triple = np.real(np.asarray(s["data_at_node"]))[:, :3]
        for n, row in zip(np.asarray(s["node_nums"], int), triple):
            nodes.setdefault(int(n), [None] * len(modes))[k] = row
    full = {n: np.array(v) for n, v in nodes.items() if all(r is not None for r in v)}
    return np.array(freqs), np.array(gm), full


@functools.lru_cache(maxsize=8)
def read_modes(kind: str, path: str, units, locations: tuple, fmax: float,
               rigid_modes: str = "refuse", normalisation: str | None = None,
               fingerprint=None, full: str | None = None) -> FileModes:
    """The :class:`FileModes` of an FE file (module docstring).

    Parameters
    ----------
    kind : str
        "nastran", "ansys" or "uff".
    path : str
        The file.
    units : str or tuple
        A :data:`UNITS` name, or ((name, scale), ...) of a scale table.
    locations : tuple
        ((name, node, direction 1..3), ...).
    fmax : float
        The highest frequency of interest [Hz]: modes below 2 fmax are kept.
    rigid_modes : str
        "refuse" or "keep".
    normalisation : str, optional
        "mass" where a UFF file gives no modal masses and its shapes are
        mass-normalised.
    fingerprint : tuple
        The file's (size, mtime): a changed file is read again.
    full : str, optional
        An MAPDL .rst's .full of the same run (its M gives the generalised masses).
    """
    scales = unit_scales(units, "structure.units")
    if kind == "nastran":
        cycles, gm, nodes = _nastran(path, normalisation)
    elif kind == "ansys":
        cycles, gm, nodes = _ansys(path, full, normalisation)
    else:
        cycles, gm, nodes = _uff(path, normalisation)
    order = np.argsort(cycles, kind="stable")
    nodes = {n: v[order] for n, v in nodes.items()}
    return _modal(path, np.asarray(cycles)[order], np.asarray(gm)[order], nodes,
                  {n: (node, d) for n, node, d in locations}, scales, fmax, rigid_modes)


@functools.lru_cache(maxsize=4)
def read_full(path: str, units, fingerprint=None) -> tuple:
    """(M [kg], K [N/m], dof table (node, component 0..2)) of an MAPDL ``.full``:
    the free DOFs (the constrained ones, with zero rows, dropped), symmetric (the
    file keeps one triangle), in SI."""
    length, mass, time = unit_scales(units, "structure.units")
    M, K, dofs = _full_matrices(path)
    # a translation's stiffness is force/length = mass/time²; M in the mass unit
    return M * mass, K * (mass / time ** 2), dofs


@functools.lru_cache(maxsize=4)
def _full_matrices(path: str) -> tuple:
    """(M, K, dofs) of a .full in its own units, free DOFs only, symmetric."""
    reader = _need("ansys")
    import scipy.sparse

    try:
        full = reader.read_binary(path)
        dofs, k, m = full.load_km(as_sparse=True, sort=True)
    except Exception as err:
        raise DataFileError(path, None, None, f"not an MAPDL .full file ansys-mapdl-reader "
                            f"can read ({type(err).__name__}: {err})") from None
    K, M = scipy.sparse.csr_matrix(k), scipy.sparse.csr_matrix(m)
    K = K + scipy.sparse.triu(K, 1).T if scipy.sparse.tril(K, -1).nnz == 0 else K
    M = M + scipy.sparse.triu(M, 1).T if scipy.sparse.tril(M, -1).nnz == 0 else M
    free = np.flatnonzero(K.diagonal() != 0)
    return M[free][:, free].tocsr(), K[free][:, free].tocsr(), np.asarray(dofs)[free]


#: MAPDL's /UNITS systems (the .rst header's name) as this module's.
_MAPDL_UNITS = {"SI": "SI", "MKS": "SI", "SI (MKS)": "SI", "MPA": "mm-t-s", "BIN": "in-lbf-s",
                "CGS": {"length": 0.01, "mass": 1e-3, "time": 1.0}}


def file_units(kind: str, path: str):
    """The unit system a file states (UFF dataset 164; an .rst header's /UNITS),
    as :func:`unit_scales` takes it; None where it states none (Nastran never does;
    an MAPDL run without /UNITS is "User Defined")."""
    if kind == "uff":
        _need("uff")
        import pyuff

        try:
            sets = pyuff.UFF(path).read_sets()
        except Exception:
            return None
        sets = [sets] if isinstance(sets, dict) else list(sets)
        found = [s for s in sets if s.get("type") == 164]
        if not found:
            return None
        lf, ff = float(found[0]["length"]), float(found[0]["force"])
        # UFF: a file value is the SI one times the factor; time is in seconds
        return {"length": 1.0 / lf, "mass": lf / ff, "time": 1.0}
    if kind == "ansys":
        reader = _need("ansys")
        try:
            name = str(reader.read_binary(path)._resultheader.get("units", "")).strip()
        except Exception:
            return None
        return _MAPDL_UNITS.get(name.upper() if name.upper() in _MAPDL_UNITS else name)
    return None
