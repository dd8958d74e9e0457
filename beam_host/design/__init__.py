"""The design search: a Pareto front of hole layouts, peaks of the target modes
against the powder's added mass (docs/design.md).

- :mod:`~beam_host.design.space`: the ``[design]`` table, its variables and constraints;
- :mod:`~beam_host.design.optimise`: NSGA-II with an archive that resumes;
- :mod:`~beam_host.design.search`: the search itself, each layout evaluated by
  harmonic balance.
"""
