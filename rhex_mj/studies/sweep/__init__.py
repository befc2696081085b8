"""Parametric sweeps: many headless mission runs over a design space, in parallel, resumable.

A sweep file (examples in ``missions/sweeps/``) names missions and variables. Every variable is
a dotted override into the mission file (``"gait.period_s"``, ``"design.option"``), given as

- a list: ``"design.battery" = [1, 2, 3]``
- a range: ``{ start = 0.2, stop = 0.3, step = 0.05 }`` (stop included) or ``{ ..., num = 5 }``
- a Latin-hypercube sample: ``{ low = 0.15, high = 0.35 }`` (``integer = true`` for whole
  numbers) or ``{ choices = [5, 6, 7] }``; ``[sweep] samples`` points, ``[sweep] seed``.
Any of them can carry ``missions = ["wall"]`` to apply to those missions only. Lists and ranges
combine as a grid, times the sample. ``[monte_carlo]`` repeats every point over seeded random
disturbances (``rhex_mj.physics.disturbances``) and the summary gives each point's success rate
with a Wilson interval.

Results stream to ``DIR/runs.jsonl``, one JSON line a run, written whole as each run ends: the
run id (a hash of the mission file's values as the run sees them, its length and its
disturbance: the same run has the same id in every sweep), every input, every field of the
mission summary, the catalog facts of its design (cost, mass, fit), the run's wall time and the
error text of a run that raised. At the end: ``table.csv``, ``summary.md`` and plots.

The package, one job a module, in the order a sweep goes through them:

- ``spec``: the sweep file read and checked (``load_sweep`` -> ``SweepSpec``);
- ``plan``: counting the runs (a sweep too large is refused at once), making them lazily, ids;
- ``worker``: one run in a worker process -> its row;
- ``backends``: the local process pool and Dask;
- ``table``: ``runs.jsonl`` (appended whole; a torn last line skipped), the folder lock,
  ``table.csv``;
- ``engine``: a whole sweep (``sweep``), resume and retry, then the report
  (``rhex_mj.studies.figures``).
The command line is ``rhex_mj.sweep``; this package prints nothing.
"""

from rhex_mj.studies.margins import eval_margin, parse_margin
from rhex_mj.studies.sweep.backends import run_dask, run_local
from rhex_mj.studies.sweep.engine import SweepResult, sweep, write_report
from rhex_mj.studies.sweep.plan import (DEFAULT_MAX_RUNS, check_size, count_runs, expand,
                                        iter_tasks, latin_hypercube, run_id)
from rhex_mj.studies.sweep.spec import MonteCarlo, Report, SweepSpec, Variable, load_sweep
from rhex_mj.studies.sweep.table import (LOCK_NAME, TABLE_NAME, TIMING_FIELDS, FolderLock,
                                         TableWriter, columns, comparable, read_table, write_csv)
from rhex_mj.studies.sweep.worker import base_row, design_facts, failed_row, run_one

__all__ = ["DEFAULT_MAX_RUNS", "LOCK_NAME", "TABLE_NAME", "TIMING_FIELDS", "FolderLock",
           "MonteCarlo", "Report", "SweepResult", "SweepSpec", "TableWriter", "Variable",
           "base_row", "check_size", "columns", "comparable", "count_runs", "design_facts",
           "eval_margin", "expand", "failed_row", "iter_tasks", "latin_hypercube", "load_sweep",
           "parse_margin", "read_table", "run_dask", "run_id", "run_local", "run_one", "sweep",
           "write_csv", "write_report"]
