"""Wall time, CPU and memory of one `conductor optimise` run with an envelope objective
(issue 14: one damper position in under 10 minutes, stating how many envelopes it ran).

    nice .venv/bin/python bench/optimise_envelope.py configs/optimise_envelope_aster570_band.yaml \
        --jobs 2 --out /tmp/opt_band --json bench/results/optimise_envelope_aster570_band.json

Runs the CLI in a child process (``--out`` must not hold an earlier run: its envelopes would
be reused), then reads ``optimum.json`` and every envelope's manifest: the optimum, its
status and tolerance, the candidate-mode rounds, each evaluation, and per envelope
directory its modes, its wall time and its slowest mode jobs (the manifest of a directory
is its last run's, so a position evaluated twice lists the second run).
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def envelope_dirs(out: Path) -> list[dict]:
    """Per envelope directory: modes, computed and cached jobs, wall time, slowest jobs."""
    rows = []
    for manifest in sorted((out / "envelopes").glob("*/manifest.json")):
        m = json.loads(manifest.read_text())
        jobs = m.get("jobs", [])
        computed = [j for j in jobs if not j.get("cached")]
        slow = sorted(computed, key=lambda j: -j.get("elapsed_s", 0.0))[:3]
        rows.append({"dir": manifest.parent.name, "modes": len(jobs),
                     "computed": len(computed), "wall_s": m["run"]["elapsed_s"],
                     "job_s": round(sum(j.get("elapsed_s", 0.0) for j in computed), 1),
                     "slowest": [{"j": j["values"]["lock_in_mode"], "s": j["elapsed_s"],
                                  "status": j["status"]} for j in slow]})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", required=True)
    ap.add_argument("--json", help="write the record here")
    args = ap.parse_args()
    out = Path(args.out)
    if out.exists() and any(out.iterdir()):
        sys.exit(f"{out} is not empty: an earlier run's envelopes would be reused")
    cmd = [str(Path(sys.executable).with_name("conductor")), "optimise", args.config,
           "--jobs", str(args.jobs), "--out", str(out), "--quiet"]
    started = datetime.now(UTC)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode not in (0, 1):
        sys.exit(f"conductor optimise failed ({proc.returncode}): {proc.stderr.strip()}")
    optimum = json.loads((out / "optimum.json").read_text())
    evaluations = optimum.get("evaluations", [])
    record = {
        "date": f"{started:%Y-%m-%d %H:%M} UTC",
        "command": " ".join(["conductor", *cmd[1:]]),
        "wall_s": round(wall, 2), "cpu_s_user": round(usage.ru_utime, 2),
        "cpu_s_system": round(usage.ru_stime, 2), "peak_rss_kb": usage.ru_maxrss,
        "exit_code": proc.returncode, "status": optimum.get("status"),
        "optimum": optimum.get("optimum"), "objective_value": optimum.get("objective_value"),
        "tolerance": optimum.get("tolerance"),
        "candidate_modes": optimum.get("optimiser", {}).get("candidate_modes"),
        "evaluations": len(evaluations),
        "whole_envelopes": sum(1 for e in evaluations if e.get("modes") == "all"),
        "envelope_dirs": envelope_dirs(out),
    }
    print(json.dumps({k: record[k] for k in ("wall_s", "cpu_s_user", "peak_rss_kb", "status",
                                             "optimum", "objective_value", "evaluations",
                                             "whole_envelopes")}, indent=1))
    if args.json:
        Path(args.json).write_text(json.dumps(record, indent=1) + "\n")


if __name__ == "__main__":
    main()
