"""``python -m rhex_mj.design``: the command; its code is in ``rhex_mj.hardware.design``."""

import sys

from rhex_mj.errors import run_cli
from rhex_mj.hardware.design import main

if __name__ == "__main__":
    sys.exit(run_cli(main))
