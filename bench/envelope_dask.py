"""The envelope on a dask.distributed LocalCluster against the fork pool (issue 14): wall
time, and byte-identical CSVs.

    nice .venv/bin/python bench/envelope_dask.py configs/aster570_350m_envelope.yaml \
        --compare DIR [--workers 2] [--out bench/results/envelope_dask.json]

Starts a LocalCluster of ``--workers`` single-threaded worker processes on this machine,
runs ``conductor envelope CONFIG --backend dask --scheduler ADDRESS --force --quiet`` into
a fresh directory and compares every CSV (envelope.csv, fatigue.csv, branches.csv,
modes/<j>.csv) byte for byte with those of ``--compare``, a finished fork-pool run of the
same study and code (e.g. ``bench/envelope.py --keep``).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def csv_files(root: Path) -> dict[str, bytes]:
    """Every CSV under ``root``, by its path relative to it."""
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*.csv"))}


def main() -> None:
    from distributed import LocalCluster

    ap = argparse.ArgumentParser()
    ap.add_argument("config", type=Path)
    ap.add_argument("--compare", type=Path, required=True)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    conductor = str(Path(sys.executable).with_name("conductor"))
    with tempfile.TemporaryDirectory() as tmp, LocalCluster(
            n_workers=args.workers, threads_per_worker=1, processes=True,
            dashboard_address=None) as cluster:
        out = Path(tmp) / "dask"
        t = time.perf_counter()
        res = subprocess.run([conductor, "envelope", str(args.config), "--out", str(out),
                              "--backend", "dask", "--scheduler", cluster.scheduler_address,
                              "--force", "--quiet"], capture_output=True, text=True,
                             cwd=ROOT)
        wall = time.perf_counter() - t
        ours, theirs = csv_files(out), csv_files(args.compare)
    differ = sorted(k for k in set(ours) | set(theirs) if ours.get(k) != theirs.get(k))
    doc = {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
           "config": args.config.name, "workers": args.workers, "exit_code": res.returncode,
           "wall_s": wall, "load_average": os.getloadavg(), "csv_files": len(ours),
           "csv_files_compared": len(theirs), "differing": differ,
           "byte_identical": not differ and len(ours) == len(theirs) > 0,
           "stderr_tail": res.stderr[-400:]}
    print(json.dumps({k: v for k, v in doc.items() if k != "differing"}, indent=1),
          "differing:", differ[:10])
    if args.out:
        args.out.write_text(json.dumps(doc, indent=1) + "\n")


if __name__ == "__main__":
    main()
