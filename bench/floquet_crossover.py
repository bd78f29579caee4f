"""Where the reduced stability's Floquet core starts to pay (issue 13/14): the CPU of the
reduced method (plain split, else the Floquet core) and of the full monodromy on the same
Aster 570 lock-in orbit in bases of growing size.

    nice .venv/bin/python bench/floquet_crossover.py [--repeat 3]

The 1 m/s lock-in orbit of configs/aster570_350m_damper.yaml (bench/aster_convergence_point.py:
the one-mode window's largest stable orbit) is carried to contiguous windows around mode 27
of 3 ... 19 modes, with residual modes as in the envelope, and to the full bases 1..27 ...
1..40 (corrected by Newton at the fixed shedding frequency). Per basis: the state count, the
split the reduced method took ('plain', 'floquet_core', 'unresolved'), the median CPU of the
reduced method with the Floquet core, of the plain split alone, and of the monodromy, and
the largest distance of a band multiplier (0.9 < |mu| < 1.1) between the reduced result
and the monodromy. The crossover sets problem.FLOQUET_CORE_MIN_STATES.
Results: bench/results/floquet_crossover.json.
"""

from __future__ import annotations

import argparse
import functools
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
from aster_convergence_point import embed, study_for, window_orbit  # noqa: E402

BASES = ([tuple(range(27 - h, 27 + h + 1)) for h in (1, 2, 3, 4, 5, 6, 7, 9)]
         + [tuple(range(1, n + 1)) for n in (27, 32, 40)])


def median_cpu(fn, repeat: int):
    times, out = [], None
    for _ in range(repeat):
        c0 = time.process_time()
        out = fn()
        times.append(time.process_time() - c0)
    return float(np.median(times)), out


def band_difference(a, b) -> float:
    worst = 0.0
    for x, y in ((a, b), (b, a)):
        nt = x.nontrivial
        for mu in nt[(np.abs(nt) > 0.9) & (np.abs(nt) < 1.1)]:
            worst = max(worst, float(np.min(np.abs(y.nontrivial - mu))))
    return worst


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "floquet_crossover.json"))
    a = ap.parse_args()

    from conductor_cli.engine.problem import PeriodicOrbitProblem
    from conductor_cli.engine.reduced_floquet import reduced_floquet
    from conductor_cli.model.equations import ConductorModel

    small, C, omega, ws, study = window_orbit()
    base = study_for([27]).case()
    rows = []
    for basis in BASES:
        case = replace(base, params=base.params.with_values(beam_modes=list(basis)))
        model = ConductorModel(case.params)
        problem = PeriodicOrbitProblem(model, case.settings)
        z0 = problem.hb.join(embed(C, small, model), omega)
        z, ok, _ = problem.correct_fixed(z0, ws, max_iter=40)
        if not ok:
            print(f"{basis[0]}..{basis[-1]}: not converged", flush=True)
            continue
        hb, w, steps = problem._hb(ws), problem._omega_s(ws), case.settings.core_steps
        args = (hb, z, w)
        t_core, core = median_cpu(
            functools.partial(reduced_floquet, *args, steps=steps), a.repeat)
        t_plain, _ = median_cpu(
            functools.partial(reduced_floquet, *args, steps=steps, floquet_core=False),
            a.repeat)
        t_mono, mono = median_cpu(
            functools.partial(problem.monodromy_floquet, z, ws), a.repeat)
        row = {"basis": [basis[0], basis[-1]], "N": len(basis), "states": model.n_states,
               "split": core.split, "converged": bool(core.converged),
               "reduced_cpu_s": t_core, "plain_only_cpu_s": t_plain,
               "monodromy_cpu_s": t_mono,
               "band_difference": band_difference(core, mono) if core.converged else None}
        rows.append(row)
        print(f"{basis[0]:2d}..{basis[-1]:2d} (N {len(basis):2d}, {model.n_states:3d} states): "
              f"{core.split:12s} reduced {t_core:.4f} s, plain alone {t_plain:.4f} s, "
              f"monodromy {t_mono:.4f} s"
              + (f", band within {row['band_difference']:.1e}" if core.converged else ""),
              flush=True)
        small, (C, omega) = model, problem.hb.split(z)
    Path(a.out).write_text(json.dumps(
        {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
         "load_average": os.getloadavg(), "speed_m_s": 1.0, "rows": rows}, indent=1) + "\n")
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
