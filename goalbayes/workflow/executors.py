"""Executors: fan the independent cells of an experiment grid out over workers.

An experiment grid is a list of ``(key, args)`` cells and a cell function
``fn(shared, args) -> result``; ``shared`` is one read-only object every cell needs (e.g.
the fitted :class:`~goalbayes.likelihood.DoFLikelihood`), sent to each worker once. Three
executors run the same cells and give the same results (each cell is computed from its
own arguments and seeds only; results are keyed, never ordered by completion):

- :class:`SerialExecutor`: in this process, one cell after another.
- :class:`ProcessExecutor`: a local :class:`concurrent.futures.ProcessPoolExecutor`; the
  shared object is installed in every worker by the pool initializer.
- :class:`DaskExecutor`: a :mod:`dask.distributed` cluster, either a ``LocalCluster`` on
  loopback or a running scheduler at an address; the shared object is scattered
  (broadcast) once per grid.

Workers are limited to one thread each (OpenMP/MKL/OpenBLAS and torch), so ``N`` workers
use ``N`` cores. :func:`progress_bar` draws a progress bar with an ETA on a terminal and is
silent otherwise.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TextIO

from goalbayes._validation import check_int

__all__ = [
    "EXECUTORS",
    "DaskExecutor",
    "Executor",
    "ProcessExecutor",
    "SerialExecutor",
    "limit_threads",
    "make_executor",
    "progress_bar",
]

#: Names accepted by :func:`make_executor` (and ``goalbayes run --executor``).
EXECUTORS = ("serial", "processes", "dask")

_THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS")


def limit_threads(n: int = 1) -> None:
    """Limit this process to ``n`` compute threads (environment variables, so also for
    libraries imported later; torch and numba directly if already loaded)."""
    for var in _THREAD_VARS:
        os.environ[var] = str(n)
    # torch reads OMP_NUM_THREADS when imported; one already imported is told directly
    torch = sys.modules.get("torch")
    if torch is not None:
        try:
            torch.set_num_threads(n)
        except RuntimeError:  # pragma: no cover
            pass
    numba = sys.modules.get("numba")
    if numba is not None:
        try:
            numba.set_num_threads(min(n, numba.config.NUMBA_NUM_THREADS))
        except (ValueError, AttributeError):  # pragma: no cover
            pass


# --------------------------------------------------------------------------- progress
def progress_bar(
    total: int,
    desc: str = "",
    *,
    stream: TextIO | None = None,
    enabled: bool | None = None,
    initial: int = 0,
) -> Any:
    """A :mod:`tqdm` progress bar with elapsed time and ETA, drawn only on a terminal.

    Args:
        total: Number of cells.
        desc: Label in front of the bar.
        stream: Where to draw (default ``sys.stderr``).
        enabled: Force on/off; default: on iff ``stream`` is a terminal.
        initial: Cells already done (resumed); they do not count towards the ETA rate.

    Returns:
        A ``tqdm`` bar (a context manager with ``update(n)``).
    """
    from tqdm import tqdm

    stream = sys.stderr if stream is None else stream
    if enabled is None:
        isatty = getattr(stream, "isatty", None)
        enabled = bool(isatty and isatty())
    return tqdm(
        total=int(total),
        desc=desc or None,
        file=stream,
        disable=not (enabled and total > 0),
        initial=int(initial),
        dynamic_ncols=True,
        mininterval=0.2,
        leave=True,
    )


# --------------------------------------------------------------------------- executors
Cell = tuple[str, Any]
CellFn = Callable[[Any, Any], Any]


class Executor:
    """Base class: ``map_cells(fn, shared, cells)`` yields ``(key, result)`` as cells finish.

    Executors are context managers; :meth:`close` releases workers/clusters.
    """

    name = "base"
    workers = 1

    def map_cells(self, fn: CellFn, shared: Any, cells: Sequence[Cell]) -> Iterator[Cell]:
        raise NotImplementedError

    def close(self) -> None:
        """Release resources (no-op by default)."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def describe(self) -> dict[str, Any]:
        return {"executor": self.name, "workers": self.workers}


class SerialExecutor(Executor):
    """Every cell in this process, in order."""

    name = "serial"

    def map_cells(self, fn: CellFn, shared: Any, cells: Sequence[Cell]) -> Iterator[Cell]:
        for key, args in cells:
            yield key, fn(shared, args)


#: Seconds between a worker's checks that the process that started it is still alive.
PARENT_CHECK_INTERVAL = 0.5


def _alive(pid: int) -> bool:
    """Whether process ``pid`` exists and is not a zombie."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # pragma: no cover - exists, someone else's
        return True
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            state = fh.read().rsplit(b")", 1)[1].split()[0]
        return state not in (b"Z", b"X")
    except (OSError, IndexError):  # pragma: no cover - no /proc
        return True


def _watch_parent(pid: int, interval: float = PARENT_CHECK_INTERVAL) -> None:
    """Exit this process as soon as process ``pid`` is gone (killed, even by SIGKILL)."""

    def watch() -> None:
        while _alive(pid):
            time.sleep(interval)
        os._exit(1)

    threading.Thread(target=watch, name="goalbayes-parent-watch", daemon=True).start()


def _process_init(parent: int | None = None) -> None:
    # Ctrl-C reaches the whole process group: the parent handles it (stops the pool and
    # exits 130), workers must not die half-way through a cell on their own.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    limit_threads(1)
    if parent is not None:
        _watch_parent(parent)


def _process_call(fn: CellFn, shared: Any, key: str, args: Any) -> tuple[str, Any, float]:
    start = time.process_time()
    out = fn(shared, args)
    return key, out, time.process_time() - start


def _start_forkserver() -> None:
    """Start multiprocessing's fork server (if not running) without the working directory
    on its ``sys.path``: Python 3.11's server imports its preloaded modules with ``''``
    first (it ignores the parent's path), so a ``goalbayes`` folder in the working
    directory (another checkout) would shadow the installed package in every worker.
    ``PYTHONSAFEPATH`` (Python >= 3.11) drops that entry; only the server's start sees it.
    """
    from multiprocessing import forkserver

    saved = os.environ.get("PYTHONSAFEPATH")
    os.environ["PYTHONSAFEPATH"] = "1"
    try:
        forkserver.ensure_running()
    finally:
        if saved is None:
            os.environ.pop("PYTHONSAFEPATH", None)
        else:
            os.environ["PYTHONSAFEPATH"] = saved


class ProcessExecutor(Executor):
    """A local process pool, kept for the executor's lifetime (so across grids).

    The shared object of a grid travels with each cell, as multiprocessing sends any
    argument (the grids' shared objects are small: Fig. 10's likelihood is about 50 kB).

    Args:
        workers: Number of processes (default: the usable cores).
        start_method: ``"forkserver"`` (default where available: a clean server process
            imports the cell's module once and forks the workers from it), ``"spawn"`` or
            ``"fork"`` (unsafe once OpenMP threads exist in this process, e.g. after numba
            or torch ran; GNU OpenMP aborts the child).
    """

    name = "processes"

    def __init__(self, workers: int | None = None, start_method: str | None = None) -> None:
        self.workers = _worker_count(workers)
        methods = mp.get_all_start_methods()
        self.start_method = start_method or ("forkserver" if "forkserver" in methods else "spawn")
        self._pool: cf.ProcessPoolExecutor | None = None
        #: CPU seconds the workers spent in finished cells (for the run's manifest).
        self.cpu_s = 0.0

    def _get_pool(self, fn: CellFn) -> cf.ProcessPoolExecutor:
        if self._pool is None:
            ctx = mp.get_context(self.start_method)
            if self.start_method == "forkserver":
                ctx.set_forkserver_preload(["goalbayes.workflow.executors", fn.__module__])
                _start_forkserver()
            self._pool = cf.ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=ctx,
                initializer=_process_init,
                initargs=(os.getpid(),),
            )
        return self._pool

    def map_cells(self, fn: CellFn, shared: Any, cells: Sequence[Cell]) -> Iterator[Cell]:
        if not cells:
            return
        pool = self._get_pool(fn)
        futures = [pool.submit(_process_call, fn, shared, key, args) for key, args in cells]
        try:
            for fut in cf.as_completed(futures):
                key, out, cpu = fut.result()
                self.cpu_s += cpu
                yield key, out
        finally:
            for fut in futures:
                fut.cancel()

    def close(self) -> None:
        """Cancel the cells not started and wait for the running ones (workers ignore
        Ctrl-C, so an interrupted run stops cleanly after at most one cell each)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __exit__(self, exc_type: object, *exc: object) -> None:
        try:
            self.close()
        except KeyboardInterrupt:  # a second Ctrl-C while waiting: stop the workers now
            self.terminate()
            raise

    def terminate(self) -> None:
        """Stop the workers now (running cells are lost; finished ones are stored)."""
        pool, self._pool = self._pool, None
        if pool is None:
            return
        processes = list(getattr(pool, "_processes", {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for proc in processes:
            try:
                proc.kill()
                proc.join(timeout=5)
            except (OSError, AttributeError, ValueError):  # pragma: no cover - already gone
                pass

    def describe(self) -> dict[str, Any]:
        return {**super().describe(), "start_method": self.start_method}


def _dask_call(fn: CellFn, shared: Any, args: Any) -> Any:
    limit_threads(1)
    return fn(shared, args)


class DaskExecutor(Executor):
    """A :mod:`dask.distributed` cluster.

    Args:
        workers: Worker processes of the local cluster (ignored with ``scheduler``).
        scheduler: Address of a running scheduler (``tcp://host:8786``); default: start a
            ``LocalCluster`` bound to 127.0.0.1 with one thread per worker and no dashboard.
    """

    name = "dask"

    def __init__(self, workers: int | None = None, scheduler: str | None = None) -> None:
        try:
            from distributed import Client, LocalCluster
        except ImportError as exc:
            raise ValueError(
                "the dask executor needs dask.distributed (pip install 'goalbayes[dask]')"
            ) from exc
        self.scheduler = scheduler
        self._cluster = None
        if scheduler:
            try:
                self._client = Client(scheduler, timeout=10)
            except (OSError, TimeoutError) as exc:
                raise ValueError(f"cannot connect to dask scheduler {scheduler}: {exc}") from exc
            self.workers = len(self._client.scheduler_info().get("workers", {})) or 1
        else:
            self.workers = _worker_count(workers)
            self._cluster = LocalCluster(
                n_workers=self.workers,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
            )
            self._client = Client(self._cluster)

    @property
    def client(self) -> Any:
        return self._client

    def map_cells(self, fn: CellFn, shared: Any, cells: Sequence[Cell]) -> Iterator[Cell]:
        from distributed import as_completed

        if not cells:
            return
        shared_future = self._client.scatter(shared, broadcast=True, hash=False)
        futures = {}
        for key, args in cells:
            fut = self._client.submit(_dask_call, fn, shared_future, args, pure=False)
            futures[fut] = key
        try:
            for fut in as_completed(list(futures)):
                yield futures[fut], fut.result()
        finally:
            self._client.cancel(list(futures))
            del shared_future

    def close(self) -> None:
        import logging

        # workers busy in C code at shutdown make the nanny log a harmless kill warning
        logger = logging.getLogger("distributed.nanny")
        level = logger.level
        logger.setLevel(logging.ERROR)
        try:
            self._client.close()
            if self._cluster is not None:
                self._cluster.close()
        finally:
            logger.setLevel(level)

    def describe(self) -> dict[str, Any]:
        return {**super().describe(), "scheduler": self.scheduler or "LocalCluster(127.0.0.1)"}


def _worker_count(workers: int | None) -> int:
    """``workers`` checked (an integer >= 1), or the usable cores when None or 0."""
    if workers is None or (workers == 0 and not isinstance(workers, bool)):
        return usable_cores()
    return check_int("--workers", workers, min=1)


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity; ``os.cpu_count`` elsewhere)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def make_executor(
    name: str = "serial", workers: int | None = None, scheduler: str | None = None
) -> Executor:
    """Build an executor by name (``serial``, ``processes`` or ``dask``).

    Raises:
        ValueError: Unknown name, bad worker count, or an unreachable scheduler.
    """
    if name == "serial":
        return SerialExecutor()
    if name == "processes":
        return ProcessExecutor(workers)
    if name == "dask":
        return DaskExecutor(workers, scheduler)
    raise ValueError(f"unknown executor {name!r}; choose one of {', '.join(EXECUTORS)}")
