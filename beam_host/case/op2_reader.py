"""Read a Nastran OP2's normal modes with pyNastran, in a child process:
``python -m beam_host.case.op2_reader FILE.op2 OUT.npz``.

pyNastran 1.4.1 (the current release) was written for numpy 1 and uses names
numpy 2 removed (``np.in1d``, ``np.product``, ...); installed without its
``numpy < 2`` pin it reads OP2 files correctly once those names are back. This
module puts them back in its own process only, never in the host's, reads the
file and writes what the host needs to ``OUT.npz``:

- ``nids`` the grids, ``shapes`` (modes, grids, 3) their translations in the
  basic frame (each grid's output frame CD rotated to basic with the file's own
  coordinate systems; ``transformed`` says whether the file had the geometry to
  do so, 0 when every CD is basic);
- ``cycles`` the frequencies [1/time unit] and ``generalized_mass`` per mode,
  from the eigenvalue table (LAMA), in the model's units; an OP2 without one
  (``has_lama`` 0; pyNastran's own writer leaves it out) gives the frequencies
  of the eigenvectors' headers and generalised masses 0 (unknown);
- ``format`` (msc / nx / optistruct), ``wtmass`` (PARAM,WTMASS, already applied
  by Nastran to the masses and the eigenvalues).

Exit status 4 with a one-line message on stderr: pyNastran missing (the
message says how to install it), a file pyNastran cannot read, or one without
normal modes (a SOL 101 static run, say).
"""

from __future__ import annotations

import sys

import numpy as np

#: numpy 1 names pyNastran 1.4.1 uses, as numpy 2 spells them.
_NUMPY1_NAMES = {"in1d": "isin", "product": "prod", "cumproduct": "cumprod",
                 "alltrue": "all", "sometrue": "any", "NaN": "nan", "Inf": "inf",
                 "float_": "float64", "complex_": "complex128", "string_": "bytes_",
                 "unicode_": "str_", "row_stack": "vstack"}
#: How to install the reader (pyNastran pins numpy < 2, which this project's
#: numpy 2 does not meet: installed without its dependencies, its own are few).
INSTALL = 'python -m pip install --no-deps "pyNastran==1.4.1" cpylog docopt-ng'


def _fail(message: str) -> None:
    print(message, file=sys.stderr)
    sys.exit(4)


def restore_numpy1_names() -> None:
    """Put back, in this process, the numpy 1 names pyNastran 1.4.1 uses."""
    for old, new in _NUMPY1_NAMES.items():
        if not hasattr(np, old):
            setattr(np, old, getattr(np, new))


def read(path: str) -> dict:
    restore_numpy1_names()
    try:
        from pyNastran.op2.op2_geom import read_op2_geom
    except ImportError:
        _fail(f"the OP2 reader pyNastran is not installed: {INSTALL}")
    import os
    import warnings

    warnings.simplefilter("ignore")
    saved = os.dup(1), os.dup(2)          # pyNastran prints as it reads: not ours to show
    quiet = os.open(os.devnull, os.O_WRONLY)
    os.dup2(quiet, 1)
    os.dup2(quiet, 2)
    try:
        op2 = read_op2_geom(path, debug=None, build_dataframe=False, log=None)
    except Exception as err:              # pyNastran raises what its parsing meets
        op2 = None
        problem = f"not an OP2 file pyNastran can read ({type(err).__name__}: {err})"
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
    if op2 is None:
        _fail(problem)
    vectors = [v for v in op2.eigenvectors.values()]
    tables = [e for e in op2.eigenvalues.values() if hasattr(e, "generalized_mass")]
    if not vectors:
        what = ", ".join(sorted({type(r).__name__ for r in op2.displacements.values()})) \
            if getattr(op2, "displacements", None) else "no displacement results"
        _fail(f"no normal modes in it (no eigenvectors: a static or other solution; it "
              f"holds {what}); give the OP2 of a SOL 103 run")
    ev = vectors[0]
    if tables:              # the eigenvalue table (LAMA): frequencies and generalised masses
        cycles = np.asarray(tables[0].cycles, dtype=float)
        masses = np.asarray(tables[0].generalized_mass, dtype=float)
    else:                   # none (an OP2 a program wrote without it): the vectors' headers
        cycles = np.sqrt(np.abs(np.asarray(ev.eigns, dtype=float))) / (2.0 * np.pi)
        masses = np.zeros(cycles.size)
    transformed = 0
    cds = {int(n.cd) for n in op2.nodes.values()} if op2.nodes else set()
    if cds - {0}:
        icd, icp, xyz_cp, nid_cp_cd = op2.get_displacement_index_xyz_cp_cd()
        xyz_cid0 = op2.transform_xyzcp_to_xyz_cid(xyz_cp, nid_cp_cd[:, 0], icp, cid=0)
        op2.transform_displacements_to_global(icd, op2.coords, xyz_cid0=xyz_cid0)
        transformed = 1
    grid = ev.node_gridtype[:, 1] == 1               # grids, not scalar or extra points
    return dict(nids=np.asarray(ev.node_gridtype[grid, 0], dtype=np.int64),
                shapes=np.asarray(ev.data[:, grid, :3], dtype=float),
                modes=np.asarray(ev.modes, dtype=np.int64),
                cycles=cycles, generalized_mass=masses, has_lama=np.int64(bool(tables)),
                transformed=np.int64(transformed),
                has_geometry=np.int64(bool(op2.nodes)),
                format=np.str_(getattr(op2, "_nastran_format", "") or ""),
                wtmass=np.float64(float(op2.params["WTMASS"].values[0])
                                  if "WTMASS" in op2.params else 1.0))


def main(argv=None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    np.savez(argv[1], **read(argv[0]))


if __name__ == "__main__":
    main()
