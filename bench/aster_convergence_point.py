"""Convergence in N of the Aster 570 lock-in orbit at 1 m/s up to N = 200 (issue 13), one
corrected orbit per basis instead of a traced branch.

    nice .venv/bin/python bench/aster_convergence_point.py               # N = 27 ... 200
    nice .venv/bin/python bench/aster_convergence_point.py --modes 27 32 40

The shipped study configs/aster570_350m_damper.yaml (the published four-mode damper, the
calibrated wake, Kraus self-damping) is traced in its one-mode window [27]; the largest
stable lock-in orbit at exactly 1 m/s (families.orbits_at) is then carried to the full
bases 1..N in increasing N: embedded (mode 27's coefficients in place, the other modes zero,
the dampers and the wake as they are, or the previous basis's modes), corrected by Newton at
the fixed shedding frequency of 1 m/s, and its stability computed by the study's method
(`auto`: the reduced method, falling back to the monodromy). Printed per N: the antinode
amplitude (span maximum, mm), the response frequency (Hz), the stability, Newton iterations,
CPU (stability only up to --stability-max). Then the differences to the largest N and the
fitted rate p of |q(N) - q(N_max)| ~ N^-p.
bench/aster_convergence.py traces whole branches (folds too) but costs ~100x more per basis;
its amplitudes at 1 m/s for N = 27, 32, 40 are a check of these (interpolated on the branch,
so equal only to the interpolation error). Results: bench/results/aster_convergence_point.json.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import time
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

CONFIG = ROOT / "configs" / "aster570_350m_damper.yaml"
FULL = (27, 32, 40, 50, 64, 80, 100, 128, 160, 200)
SPEED = 1.0


def cpu_seconds() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def study_for(basis):
    from conductor_cli.study.schema import parse_study, read_yaml

    data, _ = read_yaml(CONFIG)
    data["model"]["beam_modes"] = basis
    return parse_study(data, file=str(CONFIG.name))


def embed(C_small: np.ndarray, small, model) -> np.ndarray:
    """Fourier coefficients of ``small``'s orbit in ``model``'s states, matched by mode
    number (modes absent from ``small`` start at zero; modes absent from ``model`` are
    dropped)."""
    C = np.zeros((model.n_states, C_small.shape[1]))
    index = {int(m): k for k, m in enumerate(model.mode_numbers)}
    for k, m in enumerate(small.mode_numbers):
        if int(m) not in index:
            continue
        C[index[int(m)]] = C_small[k]
        C[model.d + index[int(m)]] = C_small[small.d + k]
    for big, one in ((model.iv, small.iv), (model.iq, small.iq), (model.ivd, small.ivd),
                     (model.iqd, small.iqd)):
        C[big] = C_small[one]
    return C


def window_orbit():
    """The one-mode window's largest stable lock-in orbit at 1 m/s: (model, C, omega,
    omega_s, study)."""
    from conductor_cli.engine.families import compute_families, orbits_at
    from conductor_cli.engine.problem import PeriodicOrbitProblem
    from conductor_cli.model.equations import ConductorModel
    from conductor_cli.model.physical import omega_s_from_speed

    study = study_for([27])
    case = study.case()
    families = compute_families(case)
    model = ConductorModel(case.params)
    problem = PeriodicOrbitProblem(model, case.settings)
    ws = omega_s_from_speed(SPEED, study.physical.conductor, study.physical.wind.strouhal)
    locked = [b for b in families if b.family == "lock-in"]
    stable = [p for _, p in orbits_at(problem, locked, ws) if p.floquet.stable]
    best = max(stable, key=lambda p: p.observables.displacement_max)
    return model, best.coefficients, best.omega, ws, study


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--modes", type=int, nargs="*", default=list(FULL))
    ap.add_argument("--stability-max", type=int, default=200,
                    help="stability only up to this N (above it the amplitude alone)")
    ap.add_argument("--compare-monodromy", type=int, default=0, metavar="N_MAX",
                    help="also the full monodromy up to this N: its CPU and the largest "
                         "distance of a band multiplier (0.9 < |mu| < 1.1) of either "
                         "method from the other's")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results"
                                         / "aster_convergence_point.json"))
    a = ap.parse_args()

    from conductor_cli.engine.problem import PeriodicOrbitProblem
    from conductor_cli.model.equations import ConductorModel

    small, C, omega, ws, study = window_orbit()
    c = study.physical.conductor
    rows = []
    base = study_for(27).case()
    for N in sorted(a.modes):
        # the study's own size limit (10,000 unknowns, schema) is for the dense solver; the
        # structured one is linear in N, so larger bases are built from the parsed case
        case = replace(base, params=base.params.with_values(beam_modes=N))
        model = ConductorModel(case.params)
        problem = PeriodicOrbitProblem(model, case.settings)
        c0, t0 = cpu_seconds(), time.perf_counter()
        z0 = problem.hb.join(embed(C, small, model), omega)
        z, ok, iters = problem.correct_fixed(z0, ws, max_iter=40)
        c1 = cpu_seconds()
        floquet = problem.floquet(z, ws) if ok and N <= a.stability_max else None
        obs = problem.observables(z, ws) if ok else None
        c2 = cpu_seconds()
        row = {"N": N, "converged": bool(ok), "newton_iterations": int(iters),
               "correct_cpu_s": c1 - c0, "stability_cpu_s": c2 - c1,
               "wall_s": time.perf_counter() - t0,
               "maxrss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0}
        if ok:
            _, omega_new = problem.hb.split(z)
            row.update(amplitude_mm=float(obs.displacement_max * c.r * 1e3),
                       frequency_hz=float(omega_new / (2 * np.pi * c.time_scale)))
            if floquet is not None:
                row.update(stable=bool(floquet.stable), floquet=type(floquet).__name__,
                           max_multiplier=float(np.max(np.abs(floquet.nontrivial))))
                if hasattr(floquet, "core"):
                    row.update(core=int(np.sum(floquet.core)), paired=int(floquet.paired),
                               predicted_error=float(floquet.predicted_error),
                               coupling_error=float(floquet.coupling_error))
            if floquet is not None and N <= a.compare_monodromy:
                c3 = cpu_seconds()
                mono = problem.monodromy_floquet(z, ws)
                row["monodromy_cpu_s"] = cpu_seconds() - c3
                row["monodromy_stable"] = bool(mono.stable)
                worst = 0.0
                for x, y in ((floquet, mono), (mono, floquet)):
                    nt = x.nontrivial
                    for mu in nt[(np.abs(nt) > 0.9) & (np.abs(nt) < 1.1)]:
                        worst = max(worst, float(np.min(np.abs(y.nontrivial - mu))))
                row["band_difference"] = worst
            small, (C, omega) = model, problem.hb.split(z)
        rows.append(row)
        stability = ("stability not computed, " if "stable" not in row else
                     f"{'stable' if row['stable'] else 'unstable'} ({row['floquet']}"
                     + (f", core {row['core']}, pairs {row['paired'] // 2}" if "core" in row
                        else "")
                     + f", max |mu| {row['max_multiplier']:.6f}), ")
        if "band_difference" in row:
            stability += (f"monodromy {row['monodromy_cpu_s']:.1f} s CPU, band multipliers "
                          f"within {row['band_difference']:.1e}, ")
        print(f"1..{N:3d}: " + (f"{row['amplitude_mm']:.4f} mm, {row['frequency_hz']:.6f} Hz, "
                                + stability if ok else "not converged, ")
              + f"{iters} Newton steps, CPU {row['correct_cpu_s']:.1f} + "
                f"{row['stability_cpu_s']:.1f} s, RSS {row['maxrss_mb']:.0f} MB", flush=True)
    good = [r for r in rows if r["converged"]]
    if len(good) >= 3:
        ref = good[-1]
        ns = np.array([r["N"] for r in good[:-1]], float)
        for key in ("amplitude_mm", "frequency_hz"):
            diff = np.array([r[key] - ref[key] for r in good[:-1]])
            print(f"{key}: ref (N = {ref['N']}) {ref[key]:.6f}; differences "
                  + ", ".join(f"{int(n)}: {d:+.3e}" for n, d in zip(ns, diff, strict=True)))
            nz = np.abs(diff) > 0
            if nz.sum() >= 2:
                p = -np.polyfit(np.log(ns[nz]), np.log(np.abs(diff[nz])), 1)[0]
                print(f"  fitted rate p = {p:.2f} (|q(N) - q({ref['N']})| ~ N^-p)")
    Path(a.out).write_text(json.dumps({"speed_m_s": SPEED, "omega_s": ws, "rows": rows},
                                      indent=1) + "\n")
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
