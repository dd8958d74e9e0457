"""The importer's side, through fmpy: FMU instances by variable name
(:mod:`~damper_fmu.importer.fmi`), the FMU characterised alone
(:mod:`~damper_fmu.importer.characterize`), and the describing functions that harmonic
balance needs (:mod:`~damper_fmu.importer.describing`)."""
