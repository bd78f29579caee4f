"""CPU time of single envelope mode jobs (issue 14 speed), optionally under cProfile.

    nice .venv/bin/python bench/envelope_mode.py configs/aster570_350m_envelope.yaml \
        --modes 27 109 190 [--profile] [--out bench/results/envelope_modes.json]

Selects the study's modes (``envelope_study``), runs ``envelope_compute`` on the Case of each
requested mode j in this process and records its CPU time (``time.process_time``), the
families (label, status, points, stable points) and the starts (kind, status). With
``--profile`` the top functions by cumulative time (``--sort tottime``: own time) are
printed.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import os
import pstats
import time
from pathlib import Path

from threadpoolctl import threadpool_limits

from conductor_cli.study.envelope import envelope_compute, envelope_study
from conductor_cli.study.schema import load_study


def run_mode(case, profile: bool, sort: str = "cumulative") -> dict:
    """CPU and wall time of one mode job and a summary of its result."""
    prof = cProfile.Profile() if profile else None
    t0, c0 = time.perf_counter(), time.process_time()
    if prof:
        prof.enable()
    result = envelope_compute(case)
    if prof:
        prof.disable()
    cpu, wall = time.process_time() - c0, time.perf_counter() - t0
    meta = result.metadata()
    fams = result._families
    out = {"cpu_s": cpu, "wall_s": wall, "status": meta["status"],
           "reasons": meta["reasons"],
           "starts": [(s["kind"], s["status"]) for s in meta["starts"]],
           "branches": [{"family": b.family, "status": str(b.status), "points": len(b.points),
                         "stable": sum(bool(p.floquet is not None and p.floquet.stable)
                                       for p in b.points),
                         "max_amplitude": max((p.observables.amplitude for p in b.points),
                                              default=0.0)}
                        for b in fams]}
    if prof:
        s = io.StringIO()
        pstats.Stats(prof, stream=s).sort_stats(sort).print_stats(35)
        print(s.getvalue())
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("config", type=Path)
    ap.add_argument("--modes", type=int, nargs="+", default=[27, 109, 190])
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--sort", default="cumulative", choices=("cumulative", "tottime"),
                    help="order of the profile's functions")
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--label", default="")
    args = ap.parse_args()
    mode_study, modes = envelope_study(load_study(args.config))
    index = {m.j: n for n, m in enumerate(modes)}
    results = {}
    with threadpool_limits(1):
        for j in args.modes:
            r = run_mode(mode_study.case(index[j]), args.profile, args.sort)
            results[j] = r
            print(f"j = {j}: {r['cpu_s']:.2f} s CPU, {r['wall_s']:.2f} s wall, {r['status']}, "
                  f"branches {r['branches']}, starts {r['starts']}", flush=True)
    if args.out:
        doc = {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
               "label": args.label, "config": args.config.name,
               "load_average": os.getloadavg(), "modes": results}
        old = json.loads(args.out.read_text()) if args.out.exists() else {"runs": []}
        old["runs"].append(doc)
        args.out.write_text(json.dumps(old, indent=1) + "\n")


if __name__ == "__main__":
    main()
