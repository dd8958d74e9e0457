"""The rig for other FMI tools: the structure as an FMU
(:mod:`~beam_host.interop.structure_fmu`), the rig as an SSP archive
(:mod:`~beam_host.interop.ssp`), the structure as a modal model or FE matrices
(:mod:`~beam_host.interop.export`), and the SSP run in the FMI masters installed
(:mod:`~beam_host.interop.masters`)."""
