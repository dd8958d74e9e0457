"""Whole commands of two checkouts, timed pair by pair: ``python benchmarks/versions.py
--before DIR [--before DIR2 ...]``.

DIR is another checkout of this repository (``git worktree add DIR COMMIT``).
Each command runs as a process in each checkout in turn (A B A B ...), after
one warm-up each (which also builds that checkout's FMU into its ``dist/``);
the table gives the median wall time and the median CPU time (user + system
of the process and its children, from ``resource.getrusage``) of each, and
the median of the pairwise ratios after / before, which holds when the
machine's speed drifts. One BLAS thread everywhere, as the CLI has.

``--only run,hb`` runs a subset; ``--pairs N`` sets the pairs per command.
These are measurements, not tests.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]

#: name -> (command arguments after ``python -m``, pairs by default, what it is)
COMMANDS = {
    "run": (["beam_host", "run", "--quick"], 2, "`run --quick`, 2 processes"),
    "hb": (["beam_host", "frf", "--method", "hb"], 5,
           "`frf --method hb` 1–450 Hz, as a whole process"),
    "cosim8-40": (["beam_host", "frf", "--method", "cosim", "--fmin", "8", "--fmax", "40"], 2,
                  "`frf --method cosim` 8–40 Hz, 2 processes"),
    "cosim20-24": (["beam_host", "frf", "--method", "cosim", "--fmin", "20", "--fmax", "24",
                    "--workers", "1"], 3, "`frf --method cosim` 20–24 Hz, 1 process"),
    "cosim": (["beam_host", "frf", "--method", "cosim"], 1,
              "`frf --method cosim` 1–450 Hz, 2 processes"),
}


def _timed(checkout: Path, args: list) -> tuple:
    """(wall [s], CPU [s]) of ``python -m ARGS`` run in ``checkout``."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1",
               MKL_NUM_THREADS="1", PYTHONPATH=str(checkout))
    with tempfile.TemporaryDirectory() as out:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        done = subprocess.run([sys.executable, "-m", *args, "--out", out], cwd=checkout,
                              env=env, capture_output=True, text=True)
        wall = time.perf_counter() - start
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise SystemExit(f"{checkout}: {' '.join(args)} failed:\n{done.stderr[-2000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def _commit(checkout: Path) -> str:
    return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=checkout,
                          capture_output=True, text=True).stdout.strip() or str(checkout)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", type=Path, action="append", required=True,
                        help="another checkout to compare with (repeatable)")
    parser.add_argument("--only", help=f"comma list out of {', '.join(COMMANDS)}")
    parser.add_argument("--pairs", type=int, help="pairs per command (default: per command)")
    parser.add_argument("--write", type=Path, help="also write the table to this file")
    args = parser.parse_args(argv)
    names = args.only.split(",") if args.only else list(COMMANDS)
    after = HERE
    lines = [f"after = {_commit(after)}; {os.cpu_count()} cores; medians of pairs run "
             "alternately, after a warm-up each", "",
             "| command | before | before: wall / CPU [s] | after: wall / CPU [s] | "
             "after / before: wall, CPU |", "|---|---|---|---|---|"]
    for name in names:
        cmd, pairs, what = COMMANDS[name]
        pairs = args.pairs or pairs
        for before in args.before:
            for checkout in (before, after):              # warm-up, builds the FMU
                _timed(checkout, cmd)
            a, b = [], []
            for _ in range(pairs):
                b.append(_timed(before, cmd))
                a.append(_timed(after, cmd))
            med = lambda xs, k: statistics.median(x[k] for x in xs)  # noqa: E731
            ratio = lambda k: statistics.median(x[k] / y[k] for x, y in zip(a, b))  # noqa: E731
            lines.append(f"| {what} | {_commit(before)} | {med(b, 0):.1f} / {med(b, 1):.1f} | "
                         f"{med(a, 0):.1f} / {med(a, 1):.1f} | {ratio(0):.2f}, {ratio(1):.2f} |")
            print(lines[-1], flush=True)
    table = "\n".join(lines) + "\n"
    print(table)
    if args.write:
        args.write.write_text(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
