"""Where the jobs of a sweep run: the local fork pool, joblib's loky/threading pools, or dask.

- ``fork`` (default on Linux): ``jobs`` worker processes forked from this one, so they
  inherit the imported engine (joblib's loky starts fresh interpreters that re-import numpy,
  scipy, pandas and the engine, ~1-1.7 s each; its reusable executor refuses fork, and its
  ``multiprocessing`` backend returns no results until all are done, which would lose the
  progress bar and the per-job files). Elsewhere it falls back to loky.
- ``loky`` and ``threading``: joblib's own pools.
- ``dask``: an existing dask.distributed cluster through joblib's dask backend.

Forked workers die with the parent: on Linux each one asks the kernel for SIGKILL when its
parent exits (``prctl(PR_SET_PDEATHSIG)``), and a watchdog thread ends it when its parent
process id changes (other systems, or a parent that died before the ``prctl``). They ignore
SIGINT (Ctrl-C reaches the whole process group; the parent stops them) and take SIGTERM's
default action.

Live progress from forked workers travels through one pipe created before the fork: each
worker writes fixed-size records (job index, points, omega_s, elapsed seconds) without
blocking (a full pipe drops the update), and a reader thread in the parent hands them to the
display. In-process and threading jobs call the display directly; loky and dask jobs report
no live progress.
"""

from __future__ import annotations

import os
import struct
import sys
import threading
import time
from collections.abc import Callable, Iterable
from typing import Any

from conductor_cli.study.errors import UserInputError
from conductor_cli.study.signals import signals_blocked, unblock

BACKENDS = ("fork", "loky", "threading", "dask")
PROGRESS_INTERVAL_S = 0.25  # a job reports at most this often (a few updates per second)
_RECORD = struct.Struct("<iidd")  # job index, points, omega_s, elapsed_s (< PIPE_BUF: atomic)
_STOP = -1  # job index of the record that ends the parent's reader thread
_WATCHDOG_S = 0.5

JobProgress = Callable[[int, int, float, float], None]  # (index, points, omega_s, elapsed_s)


def check_backend(backend: str, scheduler: str | None, jobs: int = 1) -> None:
    """Validate --jobs/--backend/--scheduler (UserInputError, before anything is written)."""
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise UserInputError(f"must be an integer >= 1; got {jobs}", field="--jobs")
    if backend not in BACKENDS:
        raise UserInputError(f"must be one of {', '.join(BACKENDS)}; got {backend!r}",
                             field="--backend")
    if backend == "dask":
        if not scheduler:
            raise UserInputError("the dask backend needs --scheduler ADDRESS "
                                 "(e.g. tcp://127.0.0.1:8786)", field="--scheduler")
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise UserInputError("the dask backend needs the optional extra: "
                                 "pip install 'conductor-vibration[dask]'",
                                 field="--backend") from None
    elif scheduler:
        raise UserInputError("only used with --backend dask", field="--scheduler")


def connect(scheduler: str):
    """A dask.distributed Client for ``scheduler`` (UserInputError if none answers)."""
    from distributed import Client

    try:
        return Client(scheduler, timeout="10s", set_as_default=False)
    except (OSError, TimeoutError, ValueError) as err:
        raise UserInputError(f"cannot connect to dask scheduler {scheduler!r}: {err}",
                             field="--scheduler") from None


def pool_size(jobs: int, total: int) -> int:
    return max(1, min(jobs, total))


def _fork_context():
    """The stdlib 'fork' start method where available (Linux), else None.

    Forked workers start in milliseconds and inherit the engine the parent has imported;
    loky's default context starts fresh interpreters, and each one re-imports numpy, scipy,
    pandas and the engine on its first job (~1-1.7 s per worker on this machine). (joblib's
    reusable loky executor refuses a fork context, so the local pool below is a
    ``concurrent.futures.ProcessPoolExecutor``.)"""
    import multiprocessing as mp

    if not sys.platform.startswith("linux") or "fork" not in mp.get_all_start_methods():
        return None
    return mp.get_context("fork")


def preload_engine() -> None:
    """Import everything a job needs, so that forked workers inherit it (and the in-process
    path pays it once, before the progress bar)."""
    try:
        import conductor_cli.engine.families  # noqa: F401
    except Exception:  # noqa: BLE001 - a broken engine is reported per job instead
        pass


# -- dying with the parent -------------------------------------------------------------------
def die_with_parent(parent_pid: int) -> None:
    """Make this (forked) process end when ``parent_pid`` does: PR_SET_PDEATHSIG (Linux) and a
    watchdog thread polling the parent pid every 0.5 s (everywhere, and for a parent that died
    before the prctl took effect)."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes
            import signal

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # 1 = PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent_pid:
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(_WATCHDOG_S)
            if os.getppid() != parent_pid:
                os._exit(1)

    threading.Thread(target=watch, name="conductor-parent-watchdog", daemon=True).start()


def become_child(parent_pid: int) -> None:
    """Signal set-up of a process forked by the sweep (pool worker, plot writer): the parent
    handles Ctrl-C and stops it; SIGTERM ends it; it dies with ``parent_pid``."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # not the parent's interrupt handler
    unblock()  # the parent forks with SIGINT/SIGTERM held back
    die_with_parent(parent_pid)


# -- live progress through a pipe --------------------------------------------------------------
class ProgressPipe:
    """A pipe from forked workers to the parent for :data:`_RECORD` progress records."""

    def __init__(self) -> None:
        self.read_fd, self.write_fd = os.pipe()
        os.set_blocking(self.write_fd, False)  # a worker never waits for the display
        self._thread: threading.Thread | None = None

    def send(self, index: int, points: int, omega_s: float, elapsed_s: float) -> None:
        try:
            os.write(self.write_fd, _RECORD.pack(index, points, omega_s, elapsed_s))
        except (BlockingIOError, OSError):
            pass  # full or closed: drop this update

    def start(self, callback: JobProgress) -> None:
        """Hand every record to ``callback`` from a reader thread until :meth:`stop`."""
        self.stop()

        def read() -> None:
            buf = b""
            while True:
                try:
                    chunk = os.read(self.read_fd, 64 * _RECORD.size)
                except OSError:
                    return
                if not chunk:
                    return
                buf += chunk
                while len(buf) >= _RECORD.size:
                    rec, buf = _RECORD.unpack(buf[:_RECORD.size]), buf[_RECORD.size:]
                    if rec[0] == _STOP:
                        return
                    try:
                        callback(*rec)
                    except Exception:  # noqa: BLE001 - the display must not stop the run
                        pass

        self._thread = threading.Thread(target=read, name="conductor-progress", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """End the reader thread (after it has handed on the records before this one)."""
        if self._thread is None:
            return
        deadline = time.monotonic() + 2.0
        while self._thread.is_alive() and time.monotonic() < deadline:
            try:
                os.write(self.write_fd, _RECORD.pack(_STOP, 0, 0.0, 0.0))
                break
            except BlockingIOError:  # full: the reader is behind, let it catch up
                time.sleep(0.01)
        self._thread.join(timeout=max(0.0, deadline - time.monotonic()))
        self._thread = None

    def close(self) -> None:
        self.stop()
        for fd in (self.read_fd, self.write_fd):
            try:
                os.close(fd)
            except OSError:
                pass


class Throttled:
    """The ``compute_families`` progress callback of job ``index``: forwards a
    ProgressEvent to ``emit(index, points, omega_s, elapsed_s)`` at most every
    :data:`PROGRESS_INTERVAL_S` seconds. ``points`` counts the job's points over all its
    branches so far (each branch's count restarts at 1)."""

    def __init__(self, index: int, emit: JobProgress) -> None:
        self.index, self.emit = index, emit
        self.last = 0.0
        self.done_points = 0  # points of the branches already finished
        self.branch, self.branch_points = None, 0

    def __call__(self, event) -> None:
        if event.branch != self.branch or event.points < self.branch_points:
            self.done_points += self.branch_points
            self.branch = event.branch
        self.branch_points = event.points
        now = time.monotonic()
        if now - self.last >= PROGRESS_INTERVAL_S:
            self.last = now
            self.emit(self.index, self.done_points + event.points, float(event.omega_s),
                      float(event.elapsed_s))


_PIPE: ProgressPipe | None = None  # inherited by the forked workers


def _dumps(obj) -> bytes:
    """Pickle ``obj`` by reference, or by value with cloudpickle (closures, lambdas, as loky
    does) where plain pickle cannot."""
    import pickle

    try:
        return pickle.dumps(obj)
    except (pickle.PicklingError, AttributeError, TypeError):
        try:
            import cloudpickle  # a dependency of joblib >= 1.5
        except ImportError:  # older joblib vendors it
            from joblib.externals import cloudpickle

        return cloudpickle.dumps(obj)


def _pool_job(job: Callable, index: int, spec: dict[str, Any], compute, live: bool):
    """Run ``job(spec, compute, progress)`` in a forked worker (``compute`` may come as
    cloudpickle bytes); progress goes through the inherited pipe when ``live``."""
    if isinstance(compute, bytes):
        import pickle

        compute = pickle.loads(compute)
    progress = Throttled(index, _PIPE.send) if live and _PIPE is not None else None
    return index, job(spec, compute, progress)


def _failed_result(reason: str) -> dict[str, Any]:
    return {"status": "failed", "reason": reason, "traceback": "", "data": None,
            "branches": [], "elapsed_s": 0.0, "pid": None}


class ForkPool:
    """``n`` worker processes forked from this process, all at start-up (so the fork happens
    while the parent is single-threaded, before any progress-bar thread exists)."""

    def __init__(self, n: int, ctx) -> None:
        from concurrent.futures import ProcessPoolExecutor, wait

        global _PIPE
        self.n = n
        _PIPE = self.pipe = ProgressPipe()
        self.executor = ProcessPoolExecutor(max_workers=n, mp_context=ctx,
                                            initializer=become_child,
                                            initargs=(os.getpid(),))
        # with the fork method every worker is started on the first submit, in this thread
        # (Ctrl-C during the forks is held back until they are done: signals.signals_blocked)
        with signals_blocked():
            wait([self.executor.submit(os.getpid) for _ in range(n)])

    def map_unordered(self, job, todo, specs, compute, started=None,
                      on_progress: JobProgress | None = None):
        from concurrent.futures import as_completed
        from concurrent.futures.process import BrokenProcessPool

        if compute is not None:
            compute = _dumps(compute)
        if on_progress is not None:
            self.pipe.start(on_progress)
        live = on_progress is not None
        futures = {self.executor.submit(_pool_job, job, i, specs[i], compute, live): i
                   for i in todo}
        if started is not None:
            started()
        try:
            for fut in as_completed(futures):
                index = futures[fut]
                try:
                    yield fut.result()
                except BrokenProcessPool as err:
                    yield index, _failed_result(f"worker process died: {err}")
        finally:
            self.pipe.stop()

    def close(self, kill: bool = False) -> None:
        global _PIPE
        procs = list(getattr(self.executor, "_processes", {}).values())
        manager = getattr(self.executor, "_executor_manager_thread", None)
        if kill:
            for p in procs:
                p.terminate()
        self.executor.shutdown(wait=not kill, cancel_futures=True)
        if manager is not None:
            # let the executor's manager thread finish closing its wake-up pipe: otherwise
            # the interpreter's exit hook of concurrent.futures may write to it as it closes
            # ("OSError: Bad file descriptor" printed at exit, seen after a refused run)
            manager.join(timeout=2.0)
        self.pipe.close()
        if _PIPE is self.pipe:
            _PIPE = None


_POOL: ForkPool | None = None


def get_pool(n: int) -> ForkPool | None:
    """The warmed fork pool of ``n`` workers (started now if needed); None without fork."""
    global _POOL
    if _POOL is not None and _POOL.n == n:
        return _POOL
    close_pool()
    ctx = _fork_context()
    if ctx is None:
        return None
    preload_engine()
    _POOL = ForkPool(n, ctx)
    return _POOL


def close_pool(kill: bool = False) -> None:
    global _POOL
    if _POOL is not None:
        pool, _POOL = _POOL, None
        pool.close(kill=kill)


def warm_pool(backend: str, jobs: int, total: int) -> None:
    """Import the engine and start the local worker pool now, before any progress-bar
    thread exists (so the fork happens in a single-threaded parent); the run uses it."""
    n = pool_size(jobs, total)
    if backend == "dask":
        return
    preload_engine()
    if backend == "fork" and n >= 2:
        get_pool(n)


def _local_job(job, index, spec, compute, on_progress):
    """One job in this process (in-process, joblib's pools, a dask worker), the C heap set
    for numerics first (study/heap.py; a dask worker starts with a fixed small trim
    threshold)."""
    from conductor_cli.study.heap import set_heap_for_numerics

    set_heap_for_numerics()
    progress = Throttled(index, on_progress) if on_progress is not None else None
    return index, job(spec, compute, progress)


def execute(job: Callable, todo: list[int], specs: list[dict[str, Any]], jobs: int,
            backend: str, client, compute, record: Callable, idle: Callable | None = None,
            on_progress: JobProgress | None = None) -> None:
    """Run ``job(specs[i], compute, progress)`` for every i in ``todo``; ``record(i, result)``
    for each as it finishes. ``idle()`` is called once as soon as a local worker has nothing
    left to do (so the parent can use that core, e.g. to import the plotting, while the last
    jobs run). ``on_progress(i, points, omega_s, elapsed_s)``: live progress (fork pool,
    in-process and threading jobs)."""
    if backend == "dask":
        _execute_joblib(job, todo, specs, record, dict(backend="dask", client=client), -1,
                        compute=compute)
        return
    n = pool_size(jobs, len(specs))
    if n == 1 or len(todo) == 1:
        for i in todo:
            record(*_local_job(job, i, specs[i], compute, on_progress))
        return
    pool = get_pool(n) if backend == "fork" else None
    if pool is None:  # joblib's own pools: loky, threading, or loky where fork is missing
        name = "loky" if backend == "fork" else backend
        live = on_progress if name == "threading" else None
        _execute_joblib(job, todo, specs, record, dict(backend=name, n_jobs=n), None,
                        compute=compute, on_progress=live)
        return
    _execute_fork(pool, job, todo, specs, compute, record, idle, on_progress)


def _execute_fork(pool: ForkPool, job, todo, specs, compute, record, idle, on_progress):
    n = pool.n
    remaining = len(todo)
    early = None
    if idle is not None and len(todo) % n == 0:
        # full rounds of (roughly equal) jobs leave no worker idle before the end: use
        # the parent's share of the CPU right away rather than after the last job
        early, idle = idle, None
    try:
        for index, result in pool.map_unordered(job, todo, specs, compute, started=early,
                                                on_progress=on_progress):
            record(index, result)
            remaining -= 1
            if idle is not None and 0 < remaining < n:
                idle()
                idle = None
    except BaseException:
        close_pool(kill=True)
        raise
    close_pool()


def _execute_joblib(job, todo: Iterable[int], specs, record, config: dict[str, Any],
                    n_jobs, compute=None, on_progress=None) -> None:
    from joblib import Parallel, delayed, parallel_config

    calls = [delayed(_local_job)(job, i, specs[i], compute, on_progress) for i in todo]
    with parallel_config(**config):
        kwargs = {} if n_jobs is None else {"n_jobs": n_jobs}
        for index, result in Parallel(return_as="generator_unordered", **kwargs)(calls):
            record(index, result)
