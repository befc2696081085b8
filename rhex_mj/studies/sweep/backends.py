"""Where a sweep's runs run: a local pool of worker processes, or a dask.distributed cluster.

Both take tasks and yield rows as runs finish (in any order; the table is sorted at the end), and
neither lets one run take the sweep down: a run that raises is an error row (``worker``), one
that hangs past the timeout is killed with its worker (``timeout``), a worker that dies is
replaced and its run tried again, then written as ``crashed``.

Locally each worker is a process forked from a forkserver that has imported the missions once
(spawned where there is none), one run at a time: MuJoCo's callbacks are global to a process,
so runs never share one. ``--scheduler tcp://HOST:PORT`` sends the same tasks to a Dask cluster
(workers need rhex_mj installed; ``run_one``'s lock keeps one run at a time per worker process
even when a worker has several threads); ``local`` starts a LocalCluster. Same seeds, same
numbers, whichever backend.
"""

from __future__ import annotations

import multiprocessing
import time
from collections import deque
from collections.abc import Iterable, Iterator
from multiprocessing.connection import wait

from rhex_mj.errors import RhexError
from rhex_mj.missions.registry import MISSIONS
from rhex_mj.studies.sweep.worker import failed_row, run_one


def _worker_main(conn) -> None:
    """A pool worker: run the tasks that come down the pipe until it closes."""
    try:
        while True:
            try:
                task = conn.recv()
            except EOFError:
                return
            if task is None:
                return
            conn.send(run_one(task))
    except (KeyboardInterrupt, BrokenPipeError, EOFError, OSError):
        return  # interrupted, or the sweep that fed this worker is gone


class _PoolWorker:
    def __init__(self, ctx):
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_worker_main, args=(child,), daemon=True)
        self.proc.start()
        child.close()
        self.task: dict | None = None
        self.since = 0.0

    def give(self, task: dict) -> None:
        self.task, self.since = task, time.perf_counter()
        self.conn.send(task)

    def stop(self, kill: bool = False) -> None:
        if kill and self.proc.is_alive():
            self.proc.kill()
        else:
            try:
                self.conn.send(None)
            except (BrokenPipeError, OSError):
                pass
        self.proc.join(timeout=5)
        if self.proc.is_alive():
            self.proc.kill()
            self.proc.join()
        self.conn.close()


def _context():
    """'forkserver' where there is one: a server process imports numpy, MuJoCo and the mission
    modules once and forks every worker from it (a worker starts in milliseconds, not the
    half second an import takes); else 'spawn'. Never plain 'fork' of this process, which may
    hold threads (tqdm, Dask) or a callback of its own."""
    if "forkserver" in multiprocessing.get_all_start_methods():
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(sorted(set(MISSIONS.values())) + [__name__])
        return ctx
    return multiprocessing.get_context("spawn")


def run_local(tasks: Iterable[dict], workers: int, timeout_s: float | None = None,
              retries: int = 1, total: int | None = None) -> Iterator[dict]:
    """Rows of ``tasks`` as they finish, from a pool of worker processes, one run each at a time.

    ``tasks`` is taken one at a time as workers free up (an iterator is never listed); ``total``,
    where known, keeps the pool from starting more workers than there are runs.

    A worker that dies (a crash in native code, a kill) is replaced and its run tried again
    ``retries`` times, then written as a ``crashed`` row; a run past ``timeout_s`` is killed
    with its worker and written as ``timeout``.
    """
    ctx = _context()
    if total is None and hasattr(tasks, "__len__"):
        total = len(tasks)
    source = iter(tasks)
    retry: deque[dict] = deque()  # runs whose worker died, to give again first
    crashes: dict[str, int] = {}

    def next_task() -> dict | None:
        return retry.popleft() if retry else next(source, None)

    pool = [_PoolWorker(ctx) for _ in range(max(1, min(workers, total if total is not None else workers)))]
    try:
        while True:
            for i, w in enumerate(pool):
                if w.task is None:
                    task = next_task()
                    if task is None:
                        continue
                    try:
                        w.give(task)
                    except OSError:  # it died while idle (BrokenPipeError): a new one takes it
                        w.task = None
                        w.stop(kill=True)
                        pool[i] = _PoolWorker(ctx)
                        pool[i].give(task)
            busy = [w for w in pool if w.task is not None]
            if not busy:
                return
            wait_s = None
            if timeout_s is not None:
                now = time.perf_counter()
                wait_s = max(0.0, min(w.since + timeout_s - now for w in busy))
            ready = set(wait([w.conn for w in busy] + [w.proc.sentinel for w in busy], wait_s))
            for i, w in enumerate(pool):
                if w.task is None:
                    continue
                task = w.task
                row = None
                if w.conn in ready or w.conn.poll():
                    try:
                        row = w.conn.recv()
                    except (EOFError, OSError):
                        row = None
                    if row is not None:
                        w.task = None
                        yield row
                        continue
                if w.proc.sentinel in ready or not w.proc.is_alive():
                    code = w.proc.exitcode
                    w.stop(kill=True)
                    pool[i] = _PoolWorker(ctx)
                    crashes[task["run_id"]] = crashes.get(task["run_id"], 0) + 1
                    if crashes[task["run_id"]] > retries:
                        what = f"signal {-code}" if code is not None and code < 0 else f"exit status {code}"
                        yield failed_row(task, "crashed",
                                         f"worker process died ({what}), {crashes[task['run_id']]} times")
                    else:
                        retry.append(task)
                elif timeout_s is not None and time.perf_counter() - w.since > timeout_s:
                    w.stop(kill=True)
                    pool[i] = _PoolWorker(ctx)
                    yield failed_row(task, "timeout", f"run took longer than {timeout_s:g} s",
                                     time.perf_counter() - w.since)
    finally:
        for w in pool:
            w.stop(kill=w.task is not None)


def run_dask(tasks: Iterable[dict], scheduler: str, workers: int) -> Iterator[dict]:
    """Rows of ``tasks`` from a dask.distributed cluster (``local``: a LocalCluster of
    ``workers`` single-threaded processes)."""
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise RhexError("--scheduler needs dask.distributed: pip install 'rhex-mj[distributed]'") from None
    cluster = None
    try:
        if scheduler == "local":
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None, silence_logs=40)
            client = Client(cluster)
        else:
            try:
                client = Client(scheduler, timeout="10s")
            except (OSError, TimeoutError) as exc:
                raise RhexError(f"cannot reach the Dask scheduler {scheduler}: {exc}") from None
        with client:
            run = run_one  # by reference: workers import it, nothing is pickled
            futures = {client.submit(run, t, key=f"rhex-run-{t['run_id']}", pure=False): t
                       for t in tasks}
            for fut in as_completed(futures):
                try:
                    yield fut.result()
                except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker: a failed row
                    yield failed_row(futures[fut], "crashed", f"{type(exc).__name__}: {exc}")
                fut.release()
    finally:
        if cluster is not None:
            cluster.close()
