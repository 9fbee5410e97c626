"""Seeded campaigns on a local process pool, a Dask ``LocalCluster`` or an existing Dask cluster.

A campaign is a list of :class:`Task` (index, seed, parameters) and a :class:`Kernel`: ``setup(shared)``
builds the worker-side context once per worker (the controller, the plant, anything expensive) from the
heavy shared data (tubes, config), and ``run(context, task)`` turns one task into one row. The runner:

1. seeds each task from ``numpy.random.SeedSequence(seed).spawn(n)`` (:func:`spawn_seeds`), so a run's
   random draws depend only on the campaign seed and its own index, never on the scheduler, the number of
   workers or the order in which workers pick tasks;
2. ships the shared data to each worker once: as the initializer argument of the process pool, or as one
   broadcast ``scatter`` on Dask; each worker builds its context once and keeps it in a module-level
   cache keyed by the campaign's token (:func:`_context`), so nothing is redesigned per run;
3. runs the tasks in chunks, with the controller's and the pilot's per-step messages held back
   (:data:`QUIET_LOGGERS`; the rows count fallback steps and go-arounds); an exception inside ``run``
   is caught in the worker and recorded (:class:`RunRecord` with ``ok=False`` and the exception text):
   a failed run never ends the campaign.
   A worker that dies (e.g. killed) fails only the tasks of the chunks it held;
4. returns the records ordered by task index, with a tqdm bar on a terminal and plain periodic
   ``logging`` lines otherwise (no carriage returns in logs).

Schedulers (``--scheduler`` of ``rvhmpc experiment``):

- ``"processes"`` (default): a local ``ProcessPoolExecutor`` (forked processes where the platform has
  fork); ``workers=1`` runs in the calling process;
- ``"dask"``: a ``distributed.LocalCluster`` with ``workers`` single-threaded worker processes on this
  machine, closed at the end;
- ``"tcp://HOST:PORT"`` (or ``tls://``): an existing Dask scheduler; its workers must have rvhmpc
  installed (``pip install rvhmpc[dist]``).
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import sys
import time
import traceback
import uuid
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

import numpy as np

from rvhmpc.errors import ConfigError

__all__ = [
    "SCHEDULERS",
    "Kernel",
    "RunRecord",
    "Task",
    "make_tasks",
    "parse_scheduler",
    "run_tasks",
    "spawn_seeds",
]

log = logging.getLogger(__name__)

P = TypeVar("P")
#: Named schedulers; any "tcp://" or "tls://" address is an existing Dask cluster.
SCHEDULERS = ("processes", "dask")
#: Chunks per worker (load balance vs. per-chunk overhead).
CHUNKS_PER_WORKER = 8
#: Seconds between progress log lines when stderr is not a terminal.
LOG_EVERY_S = 10.0


@dataclass(frozen=True)
class Task(Generic[P]):
    """One run of a campaign.

    Attributes
    ----------
    index : int
        Position in the campaign; results are ordered by it.
    seed : int
        The run's seed, drawn from ``SeedSequence(campaign_seed).spawn`` (:func:`spawn_seeds`).
    params : frozen dataclass
        The experiment's parameters of this run (start, dN, delay mode, ...).
    """

    index: int
    seed: int
    params: P

    def rng(self) -> np.random.Generator:
        """A generator seeded by this task's seed."""
        return np.random.default_rng(self.seed)


@dataclass(frozen=True)
class RunRecord:
    """What came back from one task.

    Attributes
    ----------
    index, seed : int
        As in the task.
    ok : bool
        False when ``run`` raised (or the worker died).
    row : frozen dataclass or None
        The experiment's row for this run (None when not ok).
    error : str
        Exception type and message, with the last traceback line ("" when ok).
    wall_time : float  [s]
        Wall time of the run in its worker.
    """

    index: int
    seed: int
    ok: bool
    row: Any
    error: str = ""
    wall_time: float = 0.0


@dataclass(frozen=True)
class Kernel:
    """The worker side of a campaign: module-level functions, so both pickle by reference.

    Attributes
    ----------
    setup : callable shared -> context
        Builds the worker's context once per worker (controllers, plants, references).
    run : callable (context, Task) -> row
        One run; may reuse (and must reset) what the context holds.
    """

    setup: Callable[[Any], Any]
    run: Callable[[Any, Task], Any]


def spawn_seeds(seed: int, n: int) -> list[int]:
    """``n`` independent run seeds from ``SeedSequence(seed).spawn(n)`` (63-bit integers).

    Run ``i``'s seed depends only on ``seed`` and ``i``: the first ``n`` seeds of a longer campaign are
    the seeds of a shorter one.
    """
    if not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigError(f"--seed: must be an integer >= 0, got {seed!r}")
    children = np.random.SeedSequence(int(seed)).spawn(n)
    return [int(c.generate_state(1, np.uint64)[0] >> np.uint64(1)) for c in children]


def make_tasks(params: Sequence[P], seeds: Sequence[int]) -> list[Task[P]]:
    """Tasks numbered in order; ``seeds[i]`` goes with ``params[i]``."""
    if len(params) != len(seeds):
        raise ValueError(f"make_tasks: {len(params)} parameter sets but {len(seeds)} seeds")
    return [Task(i, int(s), p) for i, (p, s) in enumerate(zip(params, seeds))]


def parse_scheduler(spec: str) -> str:
    """Validate a scheduler spec ("processes", "dask" or a Dask address) and return it."""
    if spec in SCHEDULERS or spec.startswith(("tcp://", "tls://")):
        return spec
    raise ConfigError(
        f"--scheduler: expected 'processes', 'dask' or a Dask scheduler address such as "
        f"'tcp://10.0.0.5:8786', got {spec!r}"
    )


# ----------------------------------------------------------------------------- worker side

_CONTEXTS: dict[str, Any] = {}


def _context(token: str, kernel: Kernel, shared: Any) -> Any:
    """The worker's context of campaign ``token``, built on first use (once per worker process)."""
    if token not in _CONTEXTS:
        _CONTEXTS.clear()  # one campaign at a time per worker: drop the previous one's controllers
        _CONTEXTS[token] = kernel.setup(shared)
    return _CONTEXTS[token]


#: Loggers whose per-step and per-run messages (fallback, safe input, commit, go-around) are held back
#: inside a campaign: the rows count those events per run, and a campaign of thousands of runs would
#: print them thousands of times.
QUIET_LOGGERS = ("rvhmpc.mpc", "rvhmpc.mission")


@contextlib.contextmanager
def _quiet_steps() -> Iterator[None]:
    loggers = [logging.getLogger(n) for n in QUIET_LOGGERS]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.ERROR)
    try:
        yield
    finally:
        for lg, lev in zip(loggers, levels):
            lg.setLevel(lev)


def _run_one(kernel: Kernel, ctx: Any, task: Task) -> RunRecord:
    t0 = time.perf_counter()
    try:
        row = kernel.run(ctx, task)
    except Exception as exc:  # a failed run is data: record it and go on
        tb = traceback.extract_tb(exc.__traceback__)
        where = f" (at {tb[-1].filename.rsplit(os.sep, 1)[-1]}:{tb[-1].lineno})" if tb else ""
        log.debug("task %d failed", task.index, exc_info=True)
        return RunRecord(
            task.index,
            task.seed,
            False,
            None,
            f"{type(exc).__name__}: {exc}{where}",
            time.perf_counter() - t0,
        )
    return RunRecord(task.index, task.seed, True, row, "", time.perf_counter() - t0)


def _run_chunk(token: str, kernel: Kernel, shared: Any, tasks: Sequence[Task]) -> list[RunRecord]:
    """Run a chunk of tasks with the worker's cached context (Dask entry point)."""
    with _quiet_steps():
        try:
            ctx = _context(token, kernel, shared)
        except Exception as exc:  # noqa: BLE001 - a worker that cannot set up fails its tasks, not the campaign
            msg = f"worker setup failed: {type(exc).__name__}: {exc}"
            return [RunRecord(t.index, t.seed, False, None, msg) for t in tasks]
        return [_run_one(kernel, ctx, t) for t in tasks]


_POOL_STATE: dict[str, Any] = {}


def _pool_init(token: str, kernel: Kernel, shared: Any) -> None:
    """Process-pool initializer: receives the shared data once per worker process."""
    _POOL_STATE.update(token=token, kernel=kernel, shared=shared)


def _pool_chunk(tasks: Sequence[Task]) -> list[RunRecord]:
    s = _POOL_STATE
    return _run_chunk(s["token"], s["kernel"], s["shared"], tasks)


# ----------------------------------------------------------------------------- driver side


class _Progress:
    """tqdm on a terminal, periodic log lines otherwise."""

    def __init__(self, total: int, label: str, enabled: bool) -> None:
        self.total, self.label, self.done, self.failed = total, label, 0, 0
        self.t0 = self._last = time.perf_counter()
        self.bar = None
        self.enabled = enabled
        if enabled and sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=label, unit="run", leave=False)

    def update(self, records: Sequence[RunRecord]) -> None:
        self.done += len(records)
        self.failed += sum(not r.ok for r in records)
        if self.bar is not None:
            self.bar.update(len(records))
            self.bar.set_postfix(failed=self.failed)
            return
        now = time.perf_counter()
        if self.enabled and (now - self._last >= LOG_EVERY_S or self.done == self.total):
            self._last = now
            log.info(
                "%s: %d/%d runs (%d failed), %.0f s",
                self.label,
                self.done,
                self.total,
                self.failed,
                now - self.t0,
            )

    def close(self) -> None:
        if self.bar is not None:  # the bar is erased; one summary line stays
            self.bar.close()
            log.info(
                "%s: %d/%d runs (%d failed), %.0f s",
                self.label,
                self.done,
                self.total,
                self.failed,
                time.perf_counter() - self.t0,
            )


def _chunks(tasks: Sequence[Task], workers: int) -> list[list[Task]]:
    size = max(1, math.ceil(len(tasks) / max(1, workers * CHUNKS_PER_WORKER)))
    return [list(tasks[i : i + size]) for i in range(0, len(tasks), size)]


def _failed(chunk: Sequence[Task], exc: BaseException) -> list[RunRecord]:
    msg = f"worker lost: {type(exc).__name__}: {exc}"
    return [RunRecord(t.index, t.seed, False, None, msg) for t in chunk]


def _run_processes(token, kernel, shared, chunks, workers, progress) -> Iterator[list[RunRecord]]:
    import multiprocessing

    # fork where the platform has it (no re-import of the caller's __main__, the worker inherits the
    # numba kernels already loaded); spawn elsewhere.
    method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
    ctx = multiprocessing.get_context(method)
    with ProcessPoolExecutor(
        workers, mp_context=ctx, initializer=_pool_init, initargs=(token, kernel, shared)
    ) as ex:
        futures = {ex.submit(_pool_chunk, c): c for c in chunks}
        pending = set(futures)
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for f in done:
                exc = f.exception()
                yield _failed(futures[f], exc) if exc is not None else f.result()


def _run_dask(token, kernel, shared, chunks, scheduler, workers) -> Iterator[list[RunRecord]]:
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:  # pragma: no cover - depends on the installed extras
        raise ConfigError(
            "--scheduler: the Dask schedulers need dask.distributed; install it with "
            "pip install 'rvhmpc[dist]' or use --scheduler processes"
        ) from None
    cluster = None
    if scheduler == "dask":
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",
            silence_logs=logging.WARNING,
        )
        client = Client(cluster)
    else:
        try:
            client = Client(scheduler, timeout="20s")
        except OSError as exc:
            raise ConfigError(f"--scheduler: cannot reach the Dask scheduler at {scheduler}: {exc}") from None
    try:
        shared_f = client.scatter(shared, broadcast=True)  # once per worker, not per task
        futures = {client.submit(_run_chunk, token, kernel, shared_f, c, pure=False): c for c in chunks}
        for f in as_completed(list(futures)):
            try:
                yield f.result()
            except Exception as exc:  # noqa: BLE001 - a worker that died: its chunk fails, the campaign goes on
                yield _failed(futures[f], exc)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run_tasks(
    kernel: Kernel,
    tasks: Sequence[Task],
    shared: Any,
    *,
    scheduler: str = "processes",
    workers: int | None = None,
    progress: bool = True,
    label: str = "campaign",
) -> tuple[RunRecord, ...]:
    """Run ``tasks`` through ``kernel`` on ``scheduler`` (module docstring) and return the records.

    Parameters
    ----------
    kernel : Kernel
        ``setup(shared)`` once per worker, then ``run(context, task)`` per task.
    tasks : sequence of Task
    shared : picklable
        Heavy data every worker needs (tubes, config); shipped once per worker.
    scheduler : str
        "processes", "dask" or a Dask address "tcp://HOST:PORT".
    workers : int, optional
        Worker processes (default: the machine's cores); ignored for an existing Dask cluster.
    progress : bool
        Show a progress bar (terminal) or log progress lines.
    label : str
        Name shown with the progress.

    Returns
    -------
    tuple of RunRecord
        One per task, ordered by task index; failed runs have ``ok=False`` and their exception text.
    """
    scheduler = parse_scheduler(scheduler)
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise ConfigError(f"--workers: must be an integer >= 1, got {workers!r}")
    indices = [t.index for t in tasks]
    if len(set(indices)) != len(indices):
        raise ValueError("run_tasks: task indices must be unique")
    n_workers = workers or os.cpu_count() or 1
    token = uuid.uuid4().hex
    prog = _Progress(len(tasks), label, progress)
    records: list[RunRecord] = []
    try:
        if not tasks:
            return ()
        if scheduler == "processes" and n_workers == 1:
            batches: Iterator[list[RunRecord]] = (_run_chunk(token, kernel, shared, [t]) for t in tasks)
        elif scheduler == "processes":
            batches = _run_processes(token, kernel, shared, _chunks(tasks, n_workers), n_workers, progress)
        else:
            batches = _run_dask(token, kernel, shared, _chunks(tasks, n_workers), scheduler, n_workers)
        for batch in batches:
            records.extend(batch)
            prog.update(batch)
    finally:
        prog.close()
        _CONTEXTS.pop(token, None)  # the in-process (workers=1) context is not kept after the campaign
    records.sort(key=lambda r: r.index)
    n_failed = sum(not r.ok for r in records)
    if n_failed:
        first = next(r for r in records if not r.ok)
        log.warning(
            "%s: %d of %d runs raised; first (task %d): %s",
            label,
            n_failed,
            len(records),
            first.index,
            first.error,
        )
    return tuple(records)
