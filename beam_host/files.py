"""The host's result files: CSV with a header row and full-precision numbers, JSON and
(through :func:`atomic_path`) figures, each written atomically (a temporary name, then a rename: an interrupted
run never leaves a truncated file that looks complete) with the mode the umask
gives; and the output folder checked before any work (:func:`check_output_dir`).

The atomic writing itself is the damper package's tooling
(:mod:`damper_fmu.tools.results`), which its own commands (``build``, ``characterize``,
``dem``) use too; every host module writes through this one. UFF 58 (FRFs out,
measured FRFs and PSDs in) is :mod:`damper_fmu.tools.uff`'s, through pyuff.
"""

from __future__ import annotations

from damper_fmu.tools.results import OutputError, atomic_path, check_output_dir, file_mode, \
    write_csv, write_json
from damper_fmu.tools.uff import G0, UffError, accelerance, force_level, is_uff, read_58, \
    write_frf_uff

__all__ = ["OutputError", "atomic_path", "check_output_dir", "file_mode", "write_csv",
           "write_json", "write_frf_uff", "read_58", "accelerance", "force_level",
           "UffError", "G0", "is_uff"]
