"""The reports: each command's files and figures, from its typed result.

One module per command (``frf_report``, ``free_report``, ``study_report``,
``calibration_report``, ``transient_report``, ``design_report``,
``paper_report`` for ``run``'s report.md) and the figures they share
(``plots``). They compute nothing the result does not hold, and every file
is written atomically.
"""
