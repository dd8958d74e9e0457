"""A damper measured on a shaker, into the FMU's table
(:mod:`~damper_fmu.shaker.measured`, damper-model.md section 12)."""
