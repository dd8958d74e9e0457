"""The experiments: each command's computation, returning typed results.

The stepped sine (``stepped``), the FRF by either method (``frf``), free
vibration (``free``), the parameter studies (``studies``), calibration to a
measured FRF (``calibration``), the layout search (``design``, ``optimise``),
a run from rest (``time_history``), the SSP in every FMI master
(``ssp_masters``), the paper's whole set (``paper``), the rules that read
its results (``reading``) and how much a DEM table hangs on the filling
(``filling``). They write no files: :mod:`beam_host.reports` does.
"""
