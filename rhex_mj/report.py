"""``python -m rhex_mj.report``: the command; its code is in ``rhex_mj.studies.report``."""

import sys

from rhex_mj.errors import run_cli
from rhex_mj.studies.report import main

if __name__ == "__main__":
    sys.exit(run_cli(main))
