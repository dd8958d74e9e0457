"""The commands: what ``python -m beam_host COMMAND`` runs once its options are a case.

One module per command, each with ``run(args, runtime) -> int``: it computes the
typed result (:mod:`beam_host.experiments`), has its report module write the files
(:mod:`beam_host.reports`) and prints what the user reads. The CLI
(:mod:`beam_host.cli`) parses, checks what must be checked before any work, opens
the runtime and imports only the module of the command it runs.
"""
