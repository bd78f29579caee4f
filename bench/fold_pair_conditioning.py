"""How well the full monodromy itself resolves the two multipliers near 1 along a branch
through two folds (issue 13): the Aster 570 lock-in branch in the full basis 1..N over
1.012-1.022 m/s, the fourth-order monodromy of every traced orbit at 256 steps (the default
``floquet_steps`` of conductor before the sixth-order monodromy) and at 1024 steps.

    nice .venv/bin/python bench/fold_pair_conditioning.py [--modes 40]

Per orbit: omega_s, the located special point (fold), the two multipliers nearest 1 at 256
steps (the trivial one and the amplitude's), the largest distance of either from the
1024-step pair, the largest distance of every other band multiplier (0.9 < |mu| < 1.1)
from the 1024-step ones, and the method the branch took (ReducedFloquetResult or the
monodromy's FloquetResult). Fourth-order Magnus: a well-conditioned multiplier moves by
(1 - 4^-4) of its 256-step error between the two. Near a fold the pair is nearly a Jordan
block, and a perturbation e of the matrix moves it by ~ sqrt(e) (docs/continuation.md
section 9b). Results: bench/results/fold_pair_conditioning.json.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

import numpy as np  # noqa: E402
from aster_convergence import study_for  # noqa: E402

SPEEDS = (1.012, 1.022)


def pair_near_one(mu: np.ndarray) -> np.ndarray:
    return mu[np.argsort(np.abs(mu - 1.0), kind="stable")[:2]]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--modes", type=int, default=40)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results"
                                         / "fold_pair_conditioning.json"))
    a = ap.parse_args()

    from conductor_cli.engine.families import compute_families
    from conductor_cli.engine.problem import PeriodicOrbitProblem
    from conductor_cli.model.equations import ConductorModel

    case = study_for(a.modes, SPEEDS).case()
    t0 = time.process_time()
    families = compute_families(case)
    trace_cpu = time.process_time() - t0
    branch = next(b for b in families if b.family == "lock-in")
    model = ConductorModel(case.params)
    problems = {s: PeriodicOrbitProblem(model, replace(case.settings, floquet_steps=s,
                                                        magnus_order=4))  # as recorded
                for s in (256, 1024)}
    rows = []
    for p in branch.points:
        coarse = problems[256].monodromy_floquet(p.z, p.omega_s).multipliers
        fine = problems[1024].monodromy_floquet(p.z, p.omega_s).multipliers
        pair, pair_fine = pair_near_one(coarse), pair_near_one(fine)
        d_pair = max(float(np.min(np.abs(pair_fine - x))) for x in pair)
        band = coarse[(np.abs(coarse) > 0.9) & (np.abs(coarse) < 1.1)]
        rest = [x for x in band if np.min(np.abs(pair - x)) > 0]
        d_rest = max((float(np.min(np.abs(fine - x))) for x in rest), default=0.0)
        row = {"omega_s": float(p.omega_s), "special": p.bifurcation,
               "pair_256": [[float(x.real), float(x.imag)] for x in pair],
               "pair_256_vs_1024": d_pair, "others_256_vs_1024": d_rest,
               "branch_method": type(p.floquet).__name__ if p.floquet is not None else None}
        rows.append(row)
        print(f"{p.omega_s:.6f} {p.bifurcation or '':5s} pair {pair[0]:.8f} {pair[1]:.8f}  "
              f"256 vs 1024: pair {d_pair:.1e}, others {d_rest:.1e}  ({row['branch_method']})",
              flush=True)
    worst_pair = max(r["pair_256_vs_1024"] for r in rows)
    worst_rest = max(r["others_256_vs_1024"] for r in rows)
    over = sum(r["pair_256_vs_1024"] > 1e-6 for r in rows)
    print(f"N = {a.modes}: {len(rows)} orbits (trace {trace_cpu:.0f} s CPU); pair 256 vs 1024 "
          f"steps up to {worst_pair:.1e} ({over} orbits above 1e-6), the other band "
          f"multipliers up to {worst_rest:.1e}")
    Path(a.out).write_text(json.dumps(
        {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "modes": a.modes,
         "speeds_m_s": SPEEDS, "trace_cpu_s": trace_cpu, "largest_pair_difference": worst_pair,
         "largest_other_difference": worst_rest, "orbits_pair_above_1e-6": over,
         "rows": rows}, indent=1) + "\n")
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
