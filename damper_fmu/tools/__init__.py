"""What both packages share: result files written atomically
(:mod:`~damper_fmu.tools.results`), the one figure saver (:mod:`~damper_fmu.tools.figures`),
the one job runner (:mod:`~damper_fmu.tools.jobs`, with :mod:`~damper_fmu.tools.cluster`),
objects to close (:mod:`~damper_fmu.tools.closing`) and UFF 58 files
(:mod:`~damper_fmu.tools.uff`)."""
