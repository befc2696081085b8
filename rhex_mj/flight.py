"""``python -m rhex_mj.flight``: the command; its code is in ``rhex_mj.missions.flight_test``."""

import sys

from rhex_mj.errors import run_cli
from rhex_mj.missions.flight_test import main

if __name__ == "__main__":
    sys.exit(run_cli(main))
