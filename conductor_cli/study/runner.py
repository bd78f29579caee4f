"""The sweep runner: one job per sweep point, then CSVs, plots and a manifest.

Each job computes every family of periodic orbits for one sweep point's
:class:`~conductor_cli.engine.case.Case` with ``compute_families``. The pieces:

- :mod:`~conductor_cli.study.cache`: job hashes and which previous results can be reused
  (verified by content hash and row count);
- :mod:`~conductor_cli.study.backends`: where the jobs run (fork, loky, threading, dask),
  workers that die with the parent, live progress from the workers;
- :mod:`~conductor_cli.study.manifest`: the manifest's content;
- :mod:`~conductor_cli.study.outputs`: per-point CSVs and the output functions
  (``branches.csv``, plots);
- :mod:`~conductor_cli.study.lock`, :mod:`~conductor_cli.study.signals`: one run per output
  directory, SIGTERM handled like Ctrl-C;
- :mod:`~conductor_cli.study.live`, :mod:`~conductor_cli.study.report`: what the command
  shows while it runs and at the end.

Outputs in ``out_dir`` (each written atomically, see :mod:`conductor_cli.study.io`)::

    <key>=<value>[,<key>=<value>...].csv   one per sweep point (written as each job finishes)
    branches.csv                           all points, swept keys in front of BRANCH_COLUMNS
    <study>.png, <study>.svg               frequency-amplitude plot
    manifest.json                          resolved study, version, settings, per-job status,
                                           hashes, timings, bifurcations (updated as jobs
                                           finish, at most every MANIFEST_INTERVAL_S, and at
                                           the end or on an interrupt)

A rerun skips a job whose inputs and CSV are those of a finished entry of the previous
manifest; ``force=True`` recomputes everything. A run killed outright (SIGKILL, power loss)
recomputes the jobs that finished after its manifest's last update. A failing job records
its reason; the others finish.
"""

from __future__ import annotations

import os
import sys
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from conductor_cli import __version__
from conductor_cli.engine.branch import BRANCH_COLUMNS
from conductor_cli.engine.case import Case
from conductor_cli.study import manifest as mf
from conductor_cli.study.backends import (
    check_backend,
    close_pool,
    connect,
    execute,
    warm_pool,
)
from conductor_cli.study.cache import cached_frame, job_hash, previous_jobs
from conductor_cli.study.errors import UserInputError
from conductor_cli.study.io import csv_text, read_json, write_json
from conductor_cli.study.lock import locked_directory, remove_temp_files
from conductor_cli.study.outputs import (
    BRANCHES_CSV,
    OutputContext,
    output_paths,
    point_frame,
    write_outputs,
    write_table,
)
from conductor_cli.study.schema import Study

MANIFEST = mf.MANIFEST
MANIFEST_FORMAT = mf.MANIFEST_FORMAT
#: the manifest is rewritten as jobs finish at most this often [s] (and at the end or on an
#: interrupt). The whole file is written each time: the full Aster 570 envelope's is 2.2 MB
#: (164 jobs with their branches and bifurcations), 144 ms to write, so once per job it cost
#: the main process about 12 s of CPU beside the two workers
MANIFEST_INTERVAL_S = 10.0
__all__ = ["job_hash", "job_spec", "run_job", "run_study", "run_and_report", "RunResult"]


def job_spec(study: Study, index: int) -> dict[str, Any]:
    """The resolved inputs of one job (everything its result depends on): the point's
    :class:`Case` as data, the package version and the engineering-column constants."""
    spec = study.case(index).to_dict() | {"version": __version__}
    if study.engineering:
        spec["engineering"] = dict(study.engineering)
    return spec


def _default_compute(case: Case, progress=None):
    from conductor_cli.engine.families import (
        compute_families,  # lazy: the engine module is optional at import
    )

    return compute_families(case, progress=progress)


def run_job(spec: dict[str, Any], compute: Callable | None = None,
            progress: Callable | None = None) -> dict[str, Any]:
    """Run one job (executed in a worker); ``progress`` receives ProgressEvents. Never raises
    for a failing computation."""
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        branches = (compute or _default_compute)(Case.from_dict(spec), progress=progress)
        frames = [b.data for b in branches if len(b.data)]
        data = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(
            columns=list(BRANCH_COLUMNS))
        if spec.get("engineering"):
            from conductor_cli.study.engineering import add_engineering_columns

            data = add_engineering_columns(data, spec["engineering"])
        meta = [b.metadata() for b in branches]
        # the engine's completeness record (starts tried, status 'complete'/'incomplete')
        families = branches.metadata() if hasattr(branches, "metadata") else None
        from conductor_cli.study.statuses import honest_checks

        return {"status": "ok", "reason": "", "data": data, "branches": meta,
                "families": families, "elapsed_s": time.perf_counter() - t0,
                "cpu_s": time.process_time() - c0,
                "checks": honest_checks(data, families, spec.get("engineering")),
                "pid": os.getpid()}
    except Exception as err:  # noqa: BLE001 - a failing job must not stop the others
        tb = traceback.format_exception(type(err), err, err.__traceback__)
        return {"status": "failed", "reason": f"{type(err).__name__}: {err}",
                "traceback": "".join(tb[-6:]), "data": None, "branches": [],
                "elapsed_s": time.perf_counter() - t0, "pid": os.getpid()}


@dataclass
class RunResult:
    out_dir: Path
    manifest: dict[str, Any]
    frames: dict[int, pd.DataFrame] = field(default_factory=dict)
    outputs: list[Path] = field(default_factory=list)

    @property
    def failed(self) -> list[dict[str, Any]]:
        return [j for j in self.manifest["jobs"] if j["status"] == "failed"]

    @property
    def incomplete(self) -> list[dict[str, Any]]:
        """Finished jobs whose result is not the whole answer (see manifest.py)."""
        from conductor_cli.study.statuses import NOT_OK_STATUSES

        return [j for j in self.manifest["jobs"] if j["status"] in NOT_OK_STATUSES]

    @property
    def exit_code(self) -> int:
        return 1 if self.failed else 0

    def strict_exit_code(self) -> int:
        """``--strict``: incomplete jobs fail the run too."""
        return 1 if self.failed or self.incomplete else 0


def _stderr_warning(message: str) -> None:
    print(f"warning: {message}", file=sys.stderr)


def check_output_paths(study: Study, out_dir: Path) -> None:
    """Refuse to start when a file the run writes is a directory (nothing could be saved)."""
    for path in output_paths(study, out_dir):
        if path.is_dir():
            raise UserInputError(f"{path} is a directory where the run writes a file; "
                                 "remove or rename it", field="--out")


class _Run:
    """The state of one run: its entries, the finished frames, the manifest on disk."""

    def __init__(self, study: Study, out_dir: Path, force: bool, warn) -> None:
        self.study, self.out_dir, self.warn = study, out_dir, warn
        self.path = out_dir / MANIFEST
        self.specs = [job_spec(study, i) for i in range(len(study.points))]
        self.warnings: list[str] = []
        self.frames: dict[int, pd.DataFrame] = {}
        self.texts: dict[int, str] = {}  # each finished point's CSV text, as written
        self.entries, self.todo = self._plan({} if force else previous_jobs(
            read_json(self.path), self.path, self._warn))
        self.done = 0
        self.manifest: dict[str, Any] = {}
        self.written = -float("inf")  # (time.monotonic() of the manifest's last write)

    def _warn(self, message: str) -> None:
        self.warnings.append(message)
        self.warn(message)

    def _plan(self, previous: dict[str, dict[str, Any]]):
        entries, todo = [], []
        for i in range(len(self.study.points)):
            entry = mf.job_entry(self.study, i, job_hash(self.specs[i]), self.specs[i])
            old = previous.get(entry["label"])
            cached = cached_frame(old, entry["hash"], self.out_dir / entry["csv"], self._warn)
            if cached is None:
                todo.append(i)
            else:
                self.frames[i], self.texts[i] = cached
                mf.reuse(entry, old)
            entries.append(entry)
        return entries, todo

    def record(self, index: int, result: dict[str, Any]) -> dict[str, Any]:
        """A job finished: its entry, its CSV (or the removal of a stale one), the manifest."""
        entry = self.entries[index]
        mf.record_result(entry, result)
        csv_path = self.out_dir / entry["csv"]
        if result["status"] == "ok":
            frame = point_frame(self.study, index, result["data"])
            self.frames[index] = frame
            self.texts[index] = csv_text(frame)
            entry["points"] = int(len(frame))
            entry["csv_sha256"] = write_table(csv_path, frame, self.texts[index])["sha256"]
        elif csv_path.is_file():  # a stale result of other inputs must not look current
            csv_path.unlink()
        self.done += 1
        now = time.monotonic()
        if now - self.written >= MANIFEST_INTERVAL_S:
            write_json(self.path, self.manifest)
            self.written = now
        return entry

    def finish(self, plot: bool, started: float) -> list[Path]:
        from conductor_cli.study.statuses import NOT_OK_STATUSES

        ok = [i for i, e in enumerate(self.entries) if e["status"] in ("ok", *NOT_OK_STATUSES)]
        ctx = write_outputs(OutputContext(self.study, self.out_dir,
                                          [self.frames[i] for i in ok], plot=plot,
                                          entries=self.entries,
                                          texts=[self.texts[i] for i in ok]))
        for i in ok:
            entry = self.entries[i]
            ctx.files[entry["csv"]] = {"sha256": entry.get("csv_sha256"),
                                       "rows": entry["points"]}
        self.manifest["outputs"] = {"branches_csv": BRANCHES_CSV,
                                    "point_csvs": [self.entries[i]["csv"] for i in ok],
                                    "plots": [p.name for p in ctx.paths[1:]],
                                    "files": ctx.files}
        mf.finish(self.manifest, self.path, mf.run_status(self.entries),
                  time.perf_counter() - started)
        return ctx.paths + [self.path]


def run_study(
    study: Study,
    out_dir: str | Path,
    *,
    jobs: int = 2,
    backend: str = "fork",
    scheduler: str | None = None,
    force: bool = False,
    progress: Callable[[int, int, dict[str, Any]], None] | None = None,
    compute: Callable | None = None,
    plot: bool = True,
    client=None,
    job_progress: Callable[[int, int, float, float], None] | None = None,
    warn: Callable[[str], None] | None = None,
) -> RunResult:
    """Run every sweep point of ``study``; write CSVs, plots and the manifest into ``out_dir``.

    ``progress(done, total, job_entry)`` is called after each job (cached ones included);
    ``job_progress(index, points, omega_s, elapsed_s)`` while a job runs (fork pool,
    in-process and threading jobs). ``compute(case, progress=None) -> list[Branch]`` replaces
    compute_families (tests; it must be picklable for process backends). ``client``: an
    already connected dask.distributed Client (else one is opened from ``scheduler`` and
    closed at the end). ``warn(message)``: what the run says about previous results
    (default: a line on stderr). Holds the lock of ``out_dir`` throughout (UserInputError if
    another run has it).
    """
    check_backend(backend, scheduler, jobs)
    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise UserInputError(f"cannot create the output directory {out_dir}: "
                             f"{err.strerror}", field="--out") from None
    with locked_directory(out_dir):
        check_output_paths(study, out_dir)
        remove_temp_files(out_dir)
        own_client = backend == "dask" and client is None
        client = connect(scheduler) if own_client else client
        try:
            return _run_locked(study, out_dir, jobs, backend, scheduler, force, progress,
                               compute, plot, client, job_progress, warn or _stderr_warning)
        finally:
            if own_client:
                client.close()
            remove_temp_files(out_dir)


def _run_locked(study, out_dir, jobs, backend, scheduler, force, progress, compute, plot,
                client, job_progress, warn) -> RunResult:
    started = time.perf_counter()
    run = _Run(study, out_dir, force, warn)
    total = len(study.points)
    run.manifest = mf.new_manifest(study, run.entries, {
        "jobs": jobs, "backend": backend, "scheduler": scheduler, "force": force,
        "computed": len(run.todo), "cached": total - len(run.todo)}, run.warnings)
    write_json(run.path, run.manifest)
    run.written = time.monotonic()
    for entry in run.entries:
        if entry["cached"]:
            run.done += 1
            if progress:
                progress(run.done, total, entry)

    def record(index: int, result: dict[str, Any]) -> None:
        entry = run.record(index, result)
        if progress:
            progress(run.done, total, entry)

    try:
        if run.todo:
            execute(run_job, run.todo, run.specs, jobs, backend, client, compute, record,
                    idle=_prepare_plotting if plot else None, on_progress=job_progress)
        outputs = run.finish(plot, started)
    except KeyboardInterrupt:
        mf.finish(run.manifest, run.path, "interrupted", None)
        raise
    except BaseException:  # every job recorded so far (the writes are MANIFEST_INTERVAL_S apart)
        write_json(run.path, run.manifest)
        raise
    return RunResult(out_dir=out_dir, manifest=run.manifest, frames=run.frames,
                     outputs=outputs)


def _prepare_plotting() -> None:
    """Import matplotlib and build its one-off state (called while a core is idle). SIGINT
    and SIGTERM are held back until it is done (:func:`signals.interrupts_deferred`): an
    interrupt inside ``import matplotlib`` leaves its submodules bound to a half-made
    package, and the output stage's import then fails with an AttributeError traceback
    instead of the interrupt (seen once in CI, a SIGTERM during the warm-up)."""
    from conductor_cli.study.signals import interrupts_deferred

    try:
        with interrupts_deferred():
            from conductor_cli.study.plotting import warm_up

            warm_up()
    except Exception:  # noqa: BLE001 - the real plotting call reports any problem
        pass


def run_and_report(
    study: Study,
    out_dir: str | Path | None = None,
    *,
    jobs: int = 2,
    backend: str = "fork",
    scheduler: str | None = None,
    force: bool = False,
    quiet: bool = False,
    compute: Callable | None = None,
    strict: bool = False,
    live: bool | None = None,
) -> int:
    """Run with a progress display (stderr) and print the summary table; return exit code.

    ``quiet`` hides the progress display and the table; failures, incomplete jobs and cache
    warnings are still reported on stderr. ``live``: show each running job's points, omega_s
    and elapsed time (default: when stderr is a terminal). ``strict``: incomplete jobs make
    the exit code 1. Ctrl-C and SIGTERM stop the run with a message: exit 130 / 143.
    """
    from conductor_cli.study.signals import exit_code, signal_name, terminate_as_interrupt

    out_dir = Path(out_dir) if out_dir is not None else Path("results") / study.name
    check_backend(backend, scheduler, jobs)
    with terminate_as_interrupt():
        client = connect(scheduler) if backend == "dask" else None
        try:
            return _run_and_report(study, out_dir, jobs=jobs, backend=backend,
                                   scheduler=scheduler, force=force, quiet=quiet,
                                   compute=compute, client=client, strict=strict, live=live)
        except KeyboardInterrupt as err:
            close_pool(kill=True)
            print(f"{signal_name(err)}: finished jobs are kept in {out_dir}; rerun to resume",
                  file=sys.stderr)
            return exit_code(err)
        finally:
            close_pool(kill=True)  # only left running if the run stopped early
            if client is not None:
                client.close()


def _run_and_report(study, out_dir, *, jobs, backend, scheduler, force, quiet, compute,
                    client, strict, live) -> int:
    from rich.console import Console

    from conductor_cli.study.live import SweepProgress
    from conductor_cli.study.report import print_run_summary, report_problems

    err_console = Console(stderr=True)
    warm_pool(backend, jobs, len(study.points))
    kwargs = dict(jobs=jobs, backend=backend, scheduler=scheduler, force=force,
                  compute=compute, client=client)
    if quiet:
        result = run_study(study, out_dir, **kwargs)
    else:
        live_jobs = err_console.is_terminal if live is None else live
        labels = [p.label for p in study.points]
        with SweepProgress(study.name, labels, err_console, live_jobs) as display:
            result = run_study(study, out_dir, progress=display.done,
                               job_progress=display.job, **kwargs)
        print_run_summary(study, result, out_dir)
    report_problems(result, out_dir, err_console, strict=strict)
    return result.strict_exit_code() if strict else result.exit_code


def replot(csv_path, x=None, out_dir=None, y=None):
    """Re-plot a branches CSV written by the runner (see :func:`outputs.replot`)."""
    from conductor_cli.study.outputs import replot as _replot

    return _replot(csv_path, x=x, out_dir=out_dir, y=y)
