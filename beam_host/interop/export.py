"""``python -m beam_host export``: the built-in beam in the import formats.

``--kind modal`` writes every mode of the empty beam (all of them, so the
model is exact): frequencies [Hz], damping ratios (the Rayleigh damping is
diagonal in the modes: zeta_k = phi_k^T C0 phi_k / (2 omega_k)) and the
mass-normalised shapes at the holes (H1, H2, ...) and the measurement
points (P1..P6), phi_k(x) = p(x) . phi_k, in ``shapes.csv``.

``--kind matrices`` writes M and K (Matrix Market) in coordinates whose DOFs
include the displacement at every location: the beam's Hermite DOFs u are
changed to q = S u, S the identity with one row per location replaced by
that location's attachment vector p^T (the replaced DOFs chosen, among
those where p is not zero, to keep the condition number of the new K low),
so that q_r = p . u and a point force there acts on q_r alone;
M_q = S^-T M S^-1, K_q = S^-T K S^-1 (exact). No damping matrix: the case
keeps [damping]'s Rayleigh damping, which the import rebuilds from the same
two modes.

Each writes ``case.toml``, the case with ``[structure]`` naming the files
(relative paths): ``--case DIR/case.toml`` gives the built-in results back.

``--kind fmu`` writes ``Structure.fmu`` for any case's structure (built-in or
imported): :mod:`beam_host.interop.structure_fmu`.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import scipy.linalg

from beam_host.files import atomic_path, write_csv

from beam_host.case import case_to_toml
from beam_host.errors import InputError
from beam_host.structures.structure import assemble
from beam_host.interop.structure_fmu import build_structure_fmu

__all__ = ["EXPORT_KINDS", "export_structure", "beam_locations"]

EXPORT_KINDS = ("modal", "matrices", "fmu")


def beam_locations(case) -> tuple:
    """(names, attachment vectors as columns) of the beam's holes and points."""
    empty = assemble(case, "empty")
    names = [f"H{i + 1}" for i in range(len(case.holes))] + list(case.point_names)
    return names, np.column_stack([empty.holes, empty.points]), empty


def _case_table(case, structure: dict) -> str:
    data = tomllib.loads(case_to_toml(case))
    for key in ("beam", "point_masses"):
        data.pop(key, None)
    data["structure"] = structure
    data["measurement"] = {"points": list(case.point_names)}
    data["holes"] = [dict(location=f"H{i + 1}", diameter=h.diameter, depth=h.depth)
                     for i, h in enumerate(case.holes)]
    data["excitation"]["point"] = case.excite_name
    import tomli_w

    return ("# The built-in beam exported by `python -m beam_host export`; the drilled\n"
            "# holes and any point masses are in the exported model.\n" + tomli_w.dumps(data))


def _scaled_condition(A: np.ndarray) -> float:
    d = 1.0 / np.sqrt(np.abs(np.diag(A)))
    return float(np.linalg.cond(A * np.outer(d, d)))


def _location_coordinates(P: np.ndarray, K: np.ndarray) -> tuple:
    """(S, rows): S = I with row r_j replaced by P[:, j]^T, r_j among the DOFs
    where P[:, j] is not zero, chosen location by location to keep the
    (diagonally scaled) condition number of S^-T K S^-1 lowest: its round-off
    is what the exported matrices lose."""
    n, q = P.shape
    rows = []
    for j in range(q):
        best = None
        for r in np.flatnonzero(np.abs(P[:, j]) > 1e-12 * np.abs(P[:, j]).max()):
            if r in rows:
                continue
            S = np.eye(n)
            S[rows + [int(r)]] = P[:, :j + 1].T
            if abs(np.linalg.det(S)) < 1e-12:
                continue
            Si = np.linalg.inv(S)
            c = _scaled_condition(Si.T @ K @ Si)
            if best is None or c < best[0]:
                best = (c, int(r))
        if best is None:
            raise InputError("export", "matrices", f"location {j + 1} has no DOF of its own "
                             "left (locations too close together)")
        rows.append(best[1])
    S = np.eye(n)
    S[rows] = P.T
    return S, rows


def _write_mtx(path: Path, A: np.ndarray) -> Path:
    import scipy.io
    import scipy.sparse

    A = 0.5 * (A + A.T)
    A[np.abs(A) < 1e-15 * np.abs(A).max()] = 0.0
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            scipy.io.mmwrite(fh, scipy.sparse.coo_matrix(A), symmetry="symmetric",
                             precision=17)
    return path


def export_structure(case, kind: str, out) -> list:
    """Write the case's built-in beam as ``kind`` into ``out`` (module docstring)."""
    if kind == "fmu":
        return [build_structure_fmu(case, out)]
    if case.imported:
        raise InputError("export", case.structure.kind, "only the built-in beam is exported")
    if kind not in EXPORT_KINDS:
        raise InputError("--kind", kind, f"one of {', '.join(EXPORT_KINDS)}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    names, P, empty = beam_locations(case)
    if kind == "modal":
        w2, phi = scipy.linalg.eigh(empty.K, empty.M)
        w = np.sqrt(w2)
        zeta = np.einsum("ik,ij,jk->k", phi, empty.C0, phi) / (2 * w)
        shapes = P.T @ phi
        paths = [write_csv(out / "shapes.csv",
                           ["location"] + [f"mode_{k + 1}" for k in range(len(w))],
                           [[n, *row] for n, row in zip(names, shapes)])]
        table = {"kind": "modal", "frequencies": (w / (2 * math.pi)).tolist(),
                 "damping_ratios": zeta.tolist(), "shapes": "shapes.csv"}
    else:
        S, rows = _location_coordinates(P, empty.K)
        Si = np.linalg.inv(S)
        paths = [_write_mtx(out / "M.mtx", Si.T @ empty.M @ Si),
                 _write_mtx(out / "K.mtx", Si.T @ empty.K @ Si),
                 write_csv(out / "locations.csv", ["location", "dof"],
                           [[n, r] for n, r in zip(names, rows)])]
        table = {"kind": "matrices", "mass": "M.mtx", "stiffness": "K.mtx",
                 "locations": "locations.csv", "fmax": 450.0}
    toml = out / "case.toml"
    with atomic_path(toml) as tmp:
        tmp.write_text(_case_table(case, table))
    return paths + [toml]
