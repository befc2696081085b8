"""``python -m rhex_mj.report``: write ``renders/REPORT.md``, the thesis's figures beside ours.

    python -m rhex_mj.report [--out DIR]

The report itself is ``rhex_mj.studies.report``'s; this module is the command line. The design
pictures render offscreen without any environment variable: ``rhex_mj.media`` builds its
renderer on headless EGL itself where no display backend was chosen, so nothing here (or in
``studies.report``) sets ``MUJOCO_GL``.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from rhex_mj.errors import ArgumentParser, RhexError, run_cli
from rhex_mj.paths import RENDERS_DIR
from rhex_mj.studies.report import build_report


def main(argv: Sequence[str] | None = None) -> int:
    parser = ArgumentParser(prog="python -m rhex_mj.report",
                            description="Write REPORT.md: the thesis's figures beside ours.")
    parser.add_argument("--out", default=str(RENDERS_DIR),
                        help="folder for REPORT.md (plots go to its report/ subfolder)")
    args = parser.parse_args(argv)
    try:
        path = build_report(args.out)
    except OSError as exc:
        raise RhexError(f"cannot write the report under {args.out}: {exc.strerror or exc}") from None
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(main))
