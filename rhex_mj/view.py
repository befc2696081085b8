"""``python -m rhex_mj.view``: the command; its code is in ``rhex_mj.live.viewer``."""

import sys

from rhex_mj.errors import run_cli
from rhex_mj.live.viewer import main

if __name__ == "__main__":
    sys.exit(run_cli(main))
