import sys

from beam_host.cli import main

sys.exit(main())
