"""``python -m rt_sim.cli``: the ``rtsim`` command."""
import sys

from rt_sim.cli.main import main

sys.exit(main())
