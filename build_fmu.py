"""Build the particle-damper FMU: ``python build_fmu.py [--out DIR]``.

A thin wrapper of ``python -m damper_fmu build [--out DIR]``.
"""

import sys

from damper_fmu.__main__ import main

if __name__ == "__main__":
    sys.exit(main(["build", *sys.argv[1:]]))
