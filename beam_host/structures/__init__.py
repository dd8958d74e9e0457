"""The structures: what vibrates and where the holes and points sit.

The built-in beam (Euler-Bernoulli Hermite elements, ``beam``), a case's
assembled M, K, C0 with the attachment vectors of holes and points
(``structure``), an imported modal model or FE matrices and their reduction
(``imported``, ``reduction``), the beam exported in those forms (``export``),
and the structure as an FMI model: its exact modal step (``modal_step``), the
Structure.fmu built around it (``structure_fmu``, ``structure_slave``) and the
whole rig as an SSP (``ssp``). Nothing here steps a damper.
"""
