"""The FMU's packaging: its build with the portable binary (:mod:`~damper_fmu.packaging.build`)
and where the built FMU lives (:mod:`~damper_fmu.packaging.fmu_file`). Structure.fmu's
build uses the same public names."""
