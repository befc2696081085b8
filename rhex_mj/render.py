"""``python -m rhex_mj.render``: the command; its code is in ``rhex_mj.media.video``."""

import sys

from rhex_mj.errors import run_cli
from rhex_mj.media.video import main

if __name__ == "__main__":
    sys.exit(run_cli(main))
