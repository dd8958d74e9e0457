"""Write a modal model as a Nastran OP2 with pyNastran's own writer (a test
helper, run as a child process: ``python tests/op2_writer.py TEMPLATE.op2
MODES.npz OUT.op2``).

pyNastran (1.4.1) writes an OP2 from an OP2 object it has read; it builds none
from scratch. So a real OP2 of a SOL 103 run is read (``TEMPLATE``: its grids
1..n become the locations), its eigenvectors are replaced by the model's
(``MODES``: ``frequencies`` [Hz] (k,), ``shapes`` (locations, k) mass-normalised
in the T3 direction), and it is written back. Its writer leaves the eigenvalue
table (LAMA) out: the frequencies travel in the eigenvectors' headers (in
single precision, as the vectors), and the shapes are said mass-normalised.
"""

from __future__ import annotations

import sys

import numpy as np


def main(template: str, modes: str, out: str) -> None:
    from beam_host.case.op2_reader import restore_numpy1_names

    restore_numpy1_names()
    from pyNastran.op2.op2 import read_op2

    op2 = read_op2(template, debug=None, build_dataframe=False, log=None)
    ev = next(iter(op2.eigenvectors.values()))
    with np.load(modes) as data:
        freqs, shapes = data["frequencies"], data["shapes"]
    k, nodes = freqs.size, ev.data.shape[1]
    if shapes.shape[0] > nodes:
        sys.exit(f"{shapes.shape[0]} locations, the template has {nodes} grids")
    vectors = np.zeros((k, nodes, 6), dtype=ev.data.dtype)
    vectors[:, :shapes.shape[0], 2] = shapes.T
    w2 = (2 * np.pi * freqs) ** 2
    ev.data, ev.ntimes = vectors, k
    ev.modes = ev._times = np.arange(1, k + 1, dtype=ev.modes.dtype)
    ev.eigns, ev.mode_cycles = list(w2), list(freqs)
    op2.eigenvalues.clear()
    op2.write_op2(out, post=-1, endian=b"<")


if __name__ == "__main__":
    main(*sys.argv[1:4])
