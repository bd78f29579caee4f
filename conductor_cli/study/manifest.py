"""The manifest of a sweep (``manifest.json``): what was run, with what, and what came out.

Top level::

    format      MANIFEST_FORMAT
    study       the resolved study (Study.resolved())
    package     name and version
    solver      solver settings;  continuation: the omega_s range
    run         started, finished, elapsed_s, jobs, backend, scheduler, force, computed, cached
    status      running | ok | incomplete | failed | interrupted
    warnings    what the run said about the previous results (cache verification)
    jobs        one entry per sweep point (below)
    outputs     branches_csv, point_csvs, plots, and files: {name: {sha256, rows}}

A job entry: index, label, values (as swept), hash (of the job's inputs), model, csv,
status (pending | ok | incomplete | failed), cached, reason, elapsed_s, points, csv_sha256
(of the CSV's bytes), branches (each branch's metadata, status included), bifurcations,
finished, worker_pid (and a traceback for a failed job).

A job is ``incomplete`` when it finished but the engine's result says ``incomplete`` (a
start failed, a branch ended abnormally: ``families`` in the entry keeps every start tried)
or some branch did not end cleanly (its status is not one of :data:`CLEAN_BRANCH_ENDS`, e.g.
``max_points``, ``step_min``, ``end_failed``): its result is kept and shown, but it is not
the whole answer.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from conductor_cli import __version__
from conductor_cli.study.io import write_json
from conductor_cli.study.schema import Study

MANIFEST = "manifest.json"
MANIFEST_FORMAT = 2  # 2: content hashes of the outputs, job status "incomplete"
CLEAN_BRANCH_ENDS = ("range_end", "hopf_end", "loop_closed")


def now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def job_entry(study: Study, index: int, digest: str, spec: Mapping[str, Any]) -> dict[str, Any]:
    """A new (pending) job entry for sweep point ``index``."""
    point = study.points[index]
    return {"index": index, "label": point.label, "values": point.values, "hash": digest,
            "model": spec["model"], "csv": point.csv_name, "status": "pending",
            "cached": False, "reason": "", "elapsed_s": None, "points": 0, "branches": [],
            "bifurcations": []}


CACHED_KEYS = ("elapsed_s", "cpu_s", "points", "branches", "bifurcations", "finished", "csv_sha256",
               "status", "reason", "families")


def reuse(entry: dict[str, Any], old: Mapping[str, Any]) -> None:
    """Fill ``entry`` from the verified previous entry ``old`` (a cached job)."""
    entry.update({k: old[k] for k in CACHED_KEYS if k in old})
    entry["cached"] = True


def flat_bifurcations(branches: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    out = []
    for b in branches:
        for bif in b.get("bifurcations", []):
            out.append({"branch": b.get("branch"), "family": b.get("family"), **bif})
    return out


def incomplete_reason(branches: Sequence[Mapping[str, Any]],
                      families: Mapping[str, Any] | None = None) -> str:
    """Why a finished job is not the whole answer ('' if it is): the engine's reasons when
    it says ``incomplete`` (failed starts, abnormal branch ends), and any branch that did
    not end cleanly (the only check for a compute that returns a plain list of branches)."""
    parts = []
    if families is not None and families.get("status") == "incomplete":
        parts += [str(r) for r in families.get("reasons", ())] or ["the engine says incomplete"]
    for b in branches:
        if b.get("status") not in CLEAN_BRANCH_ENDS:
            text = f"branch {b.get('branch')} ({b.get('family')}) ended with {b.get('status')}"
            if not any(text.split(" (")[0] in p and str(b.get("status")) in p for p in parts):
                parts.append(text)
    return "; ".join(parts)


def record_result(entry: dict[str, Any], result: Mapping[str, Any]) -> None:
    """Copy a worker's result (run_job) into its job entry (the data go to the CSV)."""
    entry["status"] = result["status"]
    entry["reason"] = result["reason"]
    entry["elapsed_s"] = round(float(result["elapsed_s"]), 6)
    if "cpu_s" in result:  # the worker's CPU time (the wall time on a loaded machine is not)
        entry["cpu_s"] = round(float(result["cpu_s"]), 6)
    entry["worker_pid"] = result.get("pid")
    entry["finished"] = now()
    entry["branches"] = result["branches"]
    entry["bifurcations"] = flat_bifurcations(result["branches"])
    families = result.get("families")
    if families is not None:  # the engine's record: every start tried, complete or not
        entry["families"] = families
    if result["status"] == "ok":
        why = incomplete_reason(result["branches"], families)
        checks = [tuple(c) for c in result.get("checks") or ()]
        if why:
            entry["status"], entry["reason"] = "incomplete", why
        elif checks:  # the honest statuses of a physical study (study/statuses.py)
            entry["status"] = checks[0][0]
            entry["reason"] = "; ".join(f"{s}: {r}" for s, r in checks)
        if checks:
            entry["checks"] = [{"status": s, "reason": r} for s, r in checks]
    else:
        entry["traceback"] = result.get("traceback", "")


def new_manifest(study: Study, entries: list[dict[str, Any]], run: dict[str, Any],
                 warnings: list[str]) -> dict[str, Any]:
    return {
        "format": MANIFEST_FORMAT,
        "study": study.resolved(),
        "package": {"name": "conductor-vibration", "version": __version__},
        "solver": study.solver.to_dict(),
        "continuation": study.continuation_block(),
        "run": {"started": now(), "finished": None, "elapsed_s": None, **run},
        "status": "running",
        "warnings": warnings,
        "jobs": entries,
        "outputs": {},
    }


def run_status(entries: Sequence[Mapping[str, Any]]) -> str:
    statuses = {e["status"] for e in entries}
    if "failed" in statuses:
        return "failed"
    from conductor_cli.study.statuses import NOT_OK_STATUSES

    return "incomplete" if statuses & set(NOT_OK_STATUSES) else "ok"


def finish(manifest: dict[str, Any], path: Path, status: str, elapsed_s: float | None) -> None:
    """Mark the run ``status`` (ok, incomplete, failed, interrupted) and write it."""
    manifest["status"] = status
    manifest["run"]["finished"] = now()
    if elapsed_s is not None:
        manifest["run"]["elapsed_s"] = round(elapsed_s, 6)
    write_json(path, manifest)
