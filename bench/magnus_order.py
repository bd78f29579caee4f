"""Accuracy and cost of the monodromy by Magnus order and step count (the sixth-order
monodromy, docs/performance.md).

    nice .venv/bin/python bench/magnus_order.py configs/aster570_350m_envelope.yaml \
        --modes 40 106 150 188 [--every 3] [--out bench/results/magnus_order.json]

Traces the envelope job of each mode (``envelope_compute``), takes every ``--every``-th
orbit of its branches and computes the monodromy (``PeriodicOrbitProblem.monodromy``) at
order 4 with 256 and 1024 steps and at order 6 with 32 ... 128 steps, against order 6 with
1024 steps. Per method: the largest
distance of a multiplier with |mu| > 0.5 from the nearest reference multiplier (median and
maximum over the orbits) and the CPU time of one monodromy (median).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from conductor_cli.engine.families import lock_in_natural_frequency
from conductor_cli.engine.problem import PeriodicOrbitProblem
from conductor_cli.model.equations import ConductorModel
from conductor_cli.study.envelope import envelope_compute, envelope_study
from conductor_cli.study.schema import load_study

METHODS = [(4, 256), (4, 1024), (6, 32), (6, 48), (6, 64), (6, 96), (6, 128)]
REFERENCE = (6, 1024)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("config", type=Path)
    ap.add_argument("--modes", type=int, nargs="+", default=[40, 106, 150, 188])
    ap.add_argument("--every", type=int, default=3)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    study, modes = envelope_study(load_study(args.config))
    index = {m.j: n for n, m in enumerate(modes)}
    errors = {m: [] for m in METHODS}
    times = {m: [] for m in METHODS}
    states = []
    with threadpool_limits(1):
        for j in args.modes:
            case = study.case(index[j])
            families = envelope_compute(case)._families
            problem = PeriodicOrbitProblem(ConductorModel(families.params), case.settings,
                                           omega_ref=lock_in_natural_frequency(families.params))
            points = [p for b in families for p in b.points if p.observables.amplitude > 0]
            for p in points[:: args.every]:
                ref = np.linalg.eigvals(problem.monodromy(p.z, p.omega_s, REFERENCE[1],
                                                          REFERENCE[0]))
                for order, steps in METHODS:
                    t0 = time.process_time()
                    M = problem.monodromy(p.z, p.omega_s, steps, order)
                    times[(order, steps)].append(time.process_time() - t0)
                    mu = np.linalg.eigvals(M)
                    errors[(order, steps)].append(max(float(np.min(np.abs(m - ref)))
                                                      for m in mu if abs(m) > 0.5))
                states.append(problem.model.n_states)
            print(f"j = {j}: {len(states)} orbits so far", flush=True)
    rows = [{"order": o, "steps": s, "error_median": float(np.median(errors[(o, s)])),
             "error_max": float(np.max(errors[(o, s)])),
             "cpu_s_median": float(np.median(times[(o, s)]))} for o, s in METHODS]
    for r in rows:
        print(f"order {r['order']} steps {r['steps']:5d}: error median {r['error_median']:.2e} "
              f"max {r['error_max']:.2e}, {1e3 * r['cpu_s_median']:.2f} ms")
    if args.out:
        doc = {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
               "config": args.config.name, "modes": args.modes, "every": args.every,
               "orbits": len(states), "states": sorted(set(states)),
               "reference": {"order": REFERENCE[0], "steps": REFERENCE[1]},
               "load_average": os.getloadavg(), "methods": rows}
        args.out.write_text(json.dumps(doc, indent=1) + "\n")


if __name__ == "__main__":
    main()
