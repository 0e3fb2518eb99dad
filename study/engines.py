"""Where a sweep's designs are computed: this process, a local process pool, or Dask.

A sweep is cut into *tasks* (batches of designs) of about :data:`TASK_TARGET_S` seconds each,
so that the per-task cost of a scheduler (a pickled call, a result sent back; ~1-5 ms on
Dask) stays a small share.  Every engine runs the same function, :func:`evaluate_batch`, on the
same batches, and every design is computed on its own from the base document and its overrides:
the results do not depend on the engine, the batching or the worker.

Engines (:data:`ENGINES`):

- ``inline``: this process, batch after batch (tiny sweeps, debugging);
- ``pool``: a :class:`~concurrent.futures.ProcessPoolExecutor` of forked workers on Linux
  (they inherit the loaded kernels), spawned elsewhere;
- ``dask``: a Dask distributed cluster, an existing one (``scheduler="tcp://HOST:PORT"``) or a
  :class:`distributed.LocalCluster` of ``workers`` processes started for the sweep.  A task
  whose worker is lost is rescheduled by the scheduler and retried (:data:`DASK_RETRIES`), so
  no result is lost.
"""

from __future__ import annotations

import contextlib
import logging
import math
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from typing import Any

from hoverkit.arguments import count
from hoverkit.errors import OptionError, VehicleFileError
from hoverkit.formats.vehicle_file import parse_vehicle
from hoverkit.model.requirements import FlightRequirements

from .design import design_document, design_requirements
from .row import design_row, empty_row
from .vocabulary import ENGINES, TASK_TARGET_S

#: the most designs in one task, whatever the calibration says
MAX_BATCH = 2000
#: tasks per worker at least, when the sweep is large enough (keeps the workers busy to the end)
TASKS_PER_WORKER = 4
#: how often Dask retries a task whose worker raised (a lost worker is rescheduled anyway)
DASK_RETRIES = 3
#: what a LocalCluster started here logs while it runs (its ``distributed`` loggers); when it
#: closes, nothing below CRITICAL (:func:`local_cluster`)
DASK_LOG_LEVEL = logging.ERROR


@dataclass(frozen=True, kw_only=True)
class SweepJob:
    """What every task needs: the base vehicle document and the audit's options;
    ``requirements`` the spec's (:attr:`hoverkit.study.spec.SweepSpec.requirements`: each
    design's are :func:`~hoverkit.study.design.design_requirements`)."""

    base: dict[str, Any]
    source: str
    max_failures: int = 1
    force_sets: bool = False
    relaxed: bool = False
    authority: bool = True
    requirements: bool | FlightRequirements = True


Batch = list[tuple[int, dict[str, Any]]]


def evaluate_batch(job: SweepJob, batch: Batch) -> list[dict[str, Any]]:
    """The rows of ``batch`` (``(design number, overrides)`` pairs): ``design``, the override
    values under their keys, then :data:`hoverkit.study.row.COLUMNS`."""
    rows = []
    for number, overrides in batch:
        try:
            document = design_document(job.base, overrides)
            requirements = design_requirements(document, job.requirements, job.source)
        except VehicleFileError as exc:
            summary = empty_row("invalid_input", str(exc))
        except Exception as exc:  # noqa: BLE001 - one design's failure is its row
            summary = empty_row("solver_error", f"{exc.__class__.__name__}: {exc}")
        else:
            summary = design_row(
                lambda d=document: parse_vehicle(d, job.source),
                max_failures=job.max_failures,
                force_sets=job.force_sets,
                relaxed=job.relaxed,
                authority=job.authority,
                requirements=requirements,
            )
        rows.append({"design": number, **overrides, **summary})
    return rows


def batch_size(seconds_per_design: float, designs: int, workers: int) -> int:
    """Designs per task: about :data:`TASK_TARGET_S` of work, at most :data:`MAX_BATCH`, and
    small enough that each worker gets :data:`TASKS_PER_WORKER` tasks of the sweep."""
    by_time = TASK_TARGET_S / max(seconds_per_design, TASK_TARGET_S / MAX_BATCH)
    by_share = math.ceil(designs / (workers * TASKS_PER_WORKER)) if designs else 1
    return max(1, min(int(by_time), by_share, MAX_BATCH))


def batches(todo: Batch, size: int) -> list[Batch]:
    """``todo`` cut into consecutive batches of ``size`` designs."""
    return [todo[i : i + size] for i in range(0, len(todo), size)]


def check_engine(engine: str, workers: int | None, scheduler: str | None) -> None:
    """:class:`OptionError` for an unknown engine, a bad worker count or an address that is
    not ``tcp://HOST:PORT`` (or ``tls://``)."""
    if engine not in ENGINES:
        raise OptionError(f"engine {engine!r} must be one of {', '.join(ENGINES)}")
    if workers is not None:
        count("workers", workers, low=1)
    if scheduler is not None:
        scheme, _, rest = scheduler.partition("://")
        host, _, port = rest.rpartition(":")
        if scheme not in ("tcp", "tls") or not host or not port.isdigit():
            raise OptionError(
                f"--scheduler {scheduler!r} is not a scheduler address; give tcp://HOST:PORT, "
                "e.g. tcp://10.0.0.5:8786"
            )


def run_batches(
    job: SweepJob,
    tasks: list[Batch],
    *,
    engine: str = "pool",
    workers: int | None = None,
    scheduler: str | None = None,
) -> Iterator[list[dict[str, Any]]]:
    """The rows of each task as it completes (any order).  Closing the iterator (or an
    exception in the consumer, Ctrl-C included) stops the workers."""
    with Engine(job, engine=engine, workers=workers, scheduler=scheduler) as started:
        yield from started.run(tasks)


def _init_worker(parent: int) -> None:
    """A pool worker ignores SIGINT (the parent stops it) and ends with its parent (Linux)."""
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            import ctypes

            ctypes.CDLL(None).prctl(1, int(signal.SIGTERM), 0, 0, 0)  # PR_SET_PDEATHSIG
    if os.getppid() != parent:
        os._exit(1)


def _pool_context() -> multiprocessing.context.BaseContext:
    """fork on Linux with no other Python thread (the workers inherit the loaded kernels),
    else spawn."""
    linux = sys.platform.startswith("linux")
    fork = linux and threading.active_count() == 1
    return multiprocessing.get_context("fork" if fork else "spawn")


class Engine:
    """An engine started once for several rounds of tasks (an optimiser's generations): the
    pool's processes, or the Dask cluster with ``job`` sent to its workers, are started by the
    first :meth:`run` and live until :meth:`close` (a context manager closes it on the way
    out).  A round interrupted by its consumer (an exception, Ctrl-C, the iterator closed
    before its end) stops the workers at once, as :func:`run_batches` does."""

    def __init__(
        self,
        job: SweepJob,
        *,
        engine: str = "pool",
        workers: int | None = None,
        scheduler: str | None = None,
    ):
        check_engine(engine, workers, scheduler)
        self.job, self.engine, self.workers, self.scheduler = job, engine, workers, scheduler
        self._pool: ProcessPoolExecutor | None = None
        self._stack: contextlib.ExitStack | None = None
        self._client: Any = None
        self._shared: Any = None

    def __enter__(self) -> Engine:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def run(self, tasks: list[Batch]) -> Iterator[list[dict[str, Any]]]:
        """The rows of each of ``tasks`` as it completes (any order)."""
        if self.engine == "inline":
            for task in tasks:
                yield evaluate_batch(self.job, task)
        elif self.engine == "pool":
            yield from self._run_pool(tasks)
        else:
            yield from self._run_dask(tasks)

    def _run_pool(self, tasks: list[Batch]) -> Iterator[list[dict[str, Any]]]:
        """Tasks in the process pool, at most ``2 * workers`` in flight (results stream back)."""
        workers = self.workers or os.cpu_count() or 1
        if self._pool is None:
            self._pool = ProcessPoolExecutor(
                max_workers=workers,
                mp_context=_pool_context(),
                initializer=_init_worker,
                initargs=(os.getpid(),),
            )
        pending: set = set()
        queue = list(reversed(tasks))
        finished = False
        try:
            while queue or pending:
                while queue and len(pending) < 2 * workers:
                    pending.add(self._pool.submit(evaluate_batch, self.job, queue.pop()))
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    yield future.result()
            finished = True
        finally:
            if not finished:
                self._stop_pool(wait_for=not pending)

    def _stop_pool(self, *, wait_for: bool) -> None:
        pool, self._pool = self._pool, None
        if pool is None:
            return
        processes = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=wait_for, cancel_futures=True)
        for process in processes:
            if process.is_alive():
                process.terminate()

    def _start_dask(self) -> None:
        """The client (a local cluster's or the scheduler's) and ``job`` on every worker."""
        try:
            from distributed import Client
        except ImportError:
            raise OptionError(
                "the Dask engine needs dask[distributed]; install it with "
                "pip install 'hoverkit[cluster]'"
            ) from None
        stack = contextlib.ExitStack()
        try:
            if self.scheduler is None:
                workers = self.workers or os.cpu_count() or 1
                client = stack.enter_context(local_cluster(workers))
            else:
                try:
                    client = stack.enter_context(Client(self.scheduler, timeout=10))
                except OSError as exc:
                    raise OptionError(
                        f"--scheduler {self.scheduler}: no Dask scheduler answers there ({exc}); "
                        "start one with 'dask scheduler' or check the address"
                    ) from None
            self._shared = client.scatter(self.job, broadcast=True)
        except BaseException:
            stack.close()
            raise
        self._stack, self._client = stack, client

    def _run_dask(self, tasks: list[Batch]) -> Iterator[list[dict[str, Any]]]:
        """Tasks on the Dask cluster: ``scheduler``'s, or a local one of ``workers`` processes."""
        if self._client is None:
            self._start_dask()
        from distributed import as_completed

        client = self._client
        futures = [
            client.submit(evaluate_batch, self._shared, task, retries=DASK_RETRIES, pure=False)
            for task in tasks
        ]
        finished = False
        try:
            for future in as_completed(futures):
                yield future.result()
                future.release()
            finished = True
        finally:
            if not finished:
                client.cancel(futures)
                self.close()

    def close(self) -> None:
        """Stop the workers (the pool's processes, or the local cluster; a scheduler's client
        disconnects)."""
        self._stop_pool(wait_for=True)
        stack, self._stack, self._client, self._shared = self._stack, None, None, None
        if stack is not None:
            stack.close()


@contextlib.contextmanager
def local_cluster(workers: int) -> Iterator[Any]:
    """A client on a Dask ``LocalCluster`` of ``workers`` single-threaded processes, started
    here and closed on the way out, quietly.

    Its normal end is a race inside Dask: a worker whose heartbeat finds the scheduler already
    closed logs a ``CommClosedError`` traceback at ERROR, and so may the client.  So the
    workers' and this process's ``distributed`` logs are raised to CRITICAL first (a task's
    own error has come back through its future by then), the futures are released, and the
    client closes before the cluster.  While it runs it logs at :data:`DASK_LOG_LEVEL`; it
    serves no dashboard, and its scheduler's HTTP endpoint takes a free port (two sweeps at
    once never contend for 8787)."""
    from distributed import Client, LocalCluster
    from distributed.utils import silence_logging_cmgr

    cluster = LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        dashboard_address=":0",
        scheduler_kwargs={"dashboard": False},
        silence_logs=DASK_LOG_LEVEL,
    )
    client = None
    try:
        client = Client(cluster)
        yield client
    finally:
        with silence_logging_cmgr(logging.CRITICAL):
            if client is not None:
                with contextlib.suppress(Exception):  # a lost worker has nothing to say
                    client.run(quiet_dask_logs, on_error="ignore")
                client.close()
            cluster.close()


def quiet_dask_logs() -> None:
    """Nothing below CRITICAL from this process's ``distributed`` loggers (run on a worker
    before its cluster closes)."""
    logger = logging.getLogger("distributed")
    logger.setLevel(logging.CRITICAL)
    for handler in logger.handlers:
        handler.setLevel(logging.CRITICAL)


def time_one(job: SweepJob, design: tuple[int, dict[str, Any]]) -> tuple[list, float]:
    """The row of one design, computed here, and its wall time [s] (the calibration of
    :func:`batch_size`; it also loads the compiled kernels that forked workers inherit)."""
    start = time.perf_counter()
    rows = evaluate_batch(job, [design])
    return rows, time.perf_counter() - start
