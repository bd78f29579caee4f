"""The result cache of a sweep: which jobs of a previous run can be reused, and proof of it.

A job is identified by the sha256 of its inputs (:func:`job_hash` of the job spec: the
point's :class:`~conductor_cli.engine.case.Case`, the package version and the engineering
constants). Its result is reused only when the previous manifest has an ``ok`` (or
``incomplete``) entry of the same label and hash, and the CSV on disk is the file that entry
describes: the same sha256 of its bytes and the same row count. Anything else (a missing,
cut, edited or swapped CSV, a path that is not a file, an older manifest without content
hashes) is recomputed; every case but "no previous result" comes with a warning naming the
file. A manifest that is not what the runner writes (not JSON, a list, a string, jobs that
are not a list of mappings) counts as no cache, with a warning.
"""

from __future__ import annotations

import hashlib
import io
import json
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import pandas as pd

from conductor_cli.study.io import read_branches_csv

# finished jobs; "incomplete" and the honest statuses (study/statuses.py) are deterministic too
REUSABLE_STATUSES = ("ok", "incomplete", "no_stable_orbit", "lock_in_not_found",
                     "basis_unconverged", "outside_law_range")

Warn = Callable[[str], None]


def job_hash(spec: Mapping[str, Any]) -> str:
    """16 hex digits of the sha256 of the job spec as canonical JSON."""
    text = json.dumps(spec, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def content_record(data: bytes, rows: int | None = None) -> dict[str, Any]:
    """What the manifest stores about one output file: sha256 of its bytes (and rows)."""
    out: dict[str, Any] = {"sha256": hashlib.sha256(data).hexdigest()}
    if rows is not None:
        out["rows"] = int(rows)
    return out


def previous_jobs(manifest: Any, path: Path, warn: Warn) -> dict[str, dict[str, Any]]:
    """The previous manifest's job entries by label; {} (with a warning) if it is not one."""
    if manifest is None:
        if path.exists():
            warn(f"{path}: not a readable manifest; ignoring the previous results")
        return {}
    jobs = manifest.get("jobs") if isinstance(manifest, dict) else None
    if not isinstance(jobs, list):
        warn(f"{path}: not a conductor manifest (no list of jobs); ignoring the previous "
             "results")
        return {}
    out = {}
    for job in jobs:
        if isinstance(job, dict) and isinstance(job.get("label"), str):
            out[job["label"]] = job
    if len(out) != len(jobs):
        warn(f"{path}: {len(jobs) - len(out)} malformed job entr(y/ies) ignored")
    return out


def cached_frame(old: Mapping[str, Any] | None, digest: str, csv_path: Path,
                 warn: Warn) -> tuple[pd.DataFrame, str] | None:
    """The previous result of a job if it can be trusted (see the module docs): its frame
    and the CSV's text; else None."""
    if not old or old.get("hash") != digest or old.get("status") not in REUSABLE_STATUSES:
        return None
    name = csv_path.name
    if not csv_path.exists():
        warn(f"{name}: listed in the manifest but missing; recomputing")
        return None
    if not csv_path.is_file():
        warn(f"{name}: not a file; not used as a cached result")
        return None
    expected = old.get("csv_sha256")
    if not isinstance(expected, str):
        warn(f"{name}: the manifest has no content hash (older run); recomputing")
        return None
    try:
        data = csv_path.read_bytes()
    except OSError as err:
        warn(f"{name}: unreadable ({err.strerror}); recomputing")
        return None
    record = content_record(data)
    if record["sha256"] != expected:
        warn(f"{name}: content differs from the manifest (sha256 {record['sha256'][:12]}, "
             f"expected {expected[:12]}); recomputing")
        return None
    try:
        frame = read_branches_csv(io.BytesIO(data))
    except (ValueError, pd.errors.ParserError, UnicodeDecodeError) as err:
        warn(f"{name}: unreadable CSV ({err}); recomputing")
        return None
    if len(frame) != old.get("points"):
        warn(f"{name}: {len(frame)} rows, the manifest says {old.get('points')}; recomputing")
        return None
    return frame, data.decode("utf-8")
