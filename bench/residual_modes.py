"""Residual-flexibility modes against the full basis: the Aster 570 lock-in orbit at 1 m/s.

    nice .venv/bin/python bench/residual_modes.py
    nice .venv/bin/python bench/residual_modes.py --bases 27 25-29 1-60 1-100

configs/aster570_350m_damper.yaml (the published four-mode damper at 1 m of 350 m, the
calibrated wake, Kraus self-damping) is traced in its one-mode window [27]; the largest
stable lock-in orbit at exactly 1 m/s is carried to each basis (mode windows a-b and full
bases 1-N, each without and with residual modes: ``model.residual_modes``), corrected by
Newton at the fixed shedding frequency of 1 m/s, with its stability. Printed: antinode
amplitude (span maximum, mm), frequency (Hz), stability, the residual modes' frequencies
over the reference frequency, CPU. The full basis without residual modes up to N = 2048 is
in bench/results/aster_convergence_point*.json (bench/aster_convergence_point.py); its
Richardson limit is printed beside. Results: bench/results/residual_modes.json.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

import numpy as np  # noqa: E402

BASES = ("27", "26-28", "25-29", "23-31", "1-27", "1-60", "1-100")


def cpu_seconds() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    return own.ru_utime + own.ru_stime


def parse_basis(text: str):
    """'27' -> [27]; '25-29' -> [25..29]; '1-N' -> N (the full basis)."""
    if "-" not in text:
        return [int(text)]
    a, b = (int(v) for v in text.split("-"))
    return b if a == 1 else list(range(a, b + 1))


def window_orbit():
    """The one-mode window's largest stable lock-in orbit at 1 m/s (see
    aster_convergence_point.window_orbit): (model, C, omega, omega_s, study)."""
    from aster_convergence_point import window_orbit as start

    return start()


def embed(C_small: np.ndarray, small, model) -> np.ndarray:
    """``small``'s orbit in ``model``'s states: sine modes matched by number, ``small``'s
    residual modes expanded in the sine modes of ``model`` that they contain
    (ResidualModes.sine_coefficients; ``model``'s own residual modes start at zero), dampers
    and wake as they are."""
    C = np.zeros((model.n_states, C_small.shape[1]))
    index = {int(m): k for k, m in enumerate(model.mode_numbers)}
    for k, m in enumerate(small.mode_numbers):
        C[index[int(m)]] = C_small[k]
        C[model.d + index[int(m)]] = C_small[small.d + k]
    if small.residual is not None:
        ns = len(small.mode_numbers)
        a = small.residual.sine_coefficients(model.mode_numbers)  # (r, N_model sines)
        n_sines = len(model.mode_numbers)
        C[:n_sines] += a.T @ C_small[ns:small.N]
        C[model.d:model.d + n_sines] += a.T @ C_small[small.d + ns:small.d + small.N]
    for big, one in ((model.iv, small.iv), (model.iq, small.iq), (model.ivd, small.ivd),
                     (model.iqd, small.iqd)):
        C[big] = C_small[one]
    return C


def orbit_in_basis(start, basis, residual: bool) -> dict:
    """The start orbit corrected in ``basis`` (with or without residual modes)."""
    from aster_convergence_point import study_for

    from conductor_cli.engine.problem import PeriodicOrbitProblem
    from conductor_cli.model.equations import ConductorModel

    small, C, omega, ws, study = start
    c = study.physical.conductor
    base = study_for(27).case()
    case = replace(base, params=base.params.with_values(beam_modes=basis,
                                                        residual_modes=residual))
    model = ConductorModel(case.params)
    problem = PeriodicOrbitProblem(model, case.settings)
    c0 = cpu_seconds()
    z, ok, iters = problem.correct_fixed(problem.hb.join(embed(C, small, model), omega), ws,
                                         max_iter=40)
    row = {"basis": basis if isinstance(basis, int) else list(basis), "residual": residual,
           "converged": bool(ok), "newton_iterations": int(iters)}
    if ok:
        floquet = problem.floquet(z, ws)
        obs = problem.observables(z, ws)
        _, om = problem.hb.split(z)
        row.update(amplitude_mm=float(obs.displacement_max * c.r * 1e3),
                   frequency_hz=float(om / (2 * np.pi * c.time_scale)),
                   stable=bool(floquet.stable))
        if model.residual is not None:
            row["residual_frequency_ratios"] = [
                float(v) for v in np.sqrt(model.residual.stiffness) / model.residual.omega_r]
    row["cpu_s"] = cpu_seconds() - c0
    return row


def lock_in_damping(config: str, j: int, basis, residual: bool) -> tuple[float, float]:
    """(frequency [Hz], damping ratio) of the linear mode near mode j of the conductor with
    its dampers (no wind, no self-damping, no viscous mu): the eigenvalue of the rest
    Jacobian nearest 2 pi f_j i, in ``basis`` with or without residual modes."""
    import scipy.linalg as sl

    from conductor_cli.model.equations import ConductorModel
    from conductor_cli.study.schema import parse_study, read_yaml

    path = ROOT / "configs" / f"{config}.yaml"
    data, _ = read_yaml(path)
    data["model"]["beam_modes"] = [j]
    study = parse_study(data, file=path.name)
    p = study.case().params.with_values(beam_modes=basis, lock_in_mode=j, residual_modes=residual,
                                        f_L=0.0, F=0.0, self_damping=None, mu=0.0)
    c = study.physical.conductor
    lam = sl.eigvals(ConductorModel(p).jacobian(np.zeros(p.n_states), 1.0))
    k = j * np.pi
    target = 1j * k * np.sqrt(k * k + 2.0 * p.s**2)
    near = lam[np.argmin(np.abs(lam - target))]
    return float(near.imag / (2 * np.pi * c.time_scale)), float(-near.real / abs(near))


def full_basis_limit() -> dict | None:
    """Richardson limit of the full basis without residual modes from its largest N's
    (bench/results/aster_convergence_point_huge.json: N = 1024, 1400, 2048), the order
    fitted from the three."""
    path = ROOT / "bench" / "results" / "aster_convergence_point_huge.json"
    if not path.exists():
        return None
    rows = {r["N"]: r for r in json.loads(path.read_text())["rows"] if r.get("converged")}
    if not all(n in rows for n in (1024, 1400, 2048)):
        return None
    out = {}
    for key in ("amplitude_mm", "frequency_hz"):
        q = [rows[n][key] for n in (1024, 1400, 2048)]
        # q(N) = L + c N^-p through three points: solve for p by bisection, then L
        def gap(p, q=q):
            r = [n ** -p for n in (1024, 1400, 2048)]
            return (q[0] - q[2]) * (r[1] - r[2]) - (q[1] - q[2]) * (r[0] - r[2])
        lo, hi = 0.05, 6.0
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if gap(lo) * gap(mid) <= 0:
                hi = mid
            else:
                lo = mid
        p = 0.5 * (lo + hi)
        r = [n ** -p for n in (1024, 1400, 2048)]
        cc = (q[0] - q[2]) / (r[0] - r[2])
        out[key] = {"N2048": q[2], "order": p, "limit": q[2] - cc * r[2]}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bases", nargs="*", default=list(BASES))
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "residual_modes.json"))
    ap.add_argument("--linear", action="store_true",
                    help="also the lock-in mode's linear damping ratio at 1 and 2 m/s (j = 27, "
                         "54) in [j], [j] + residual and 1..N for N = 400, 1024, 2048")
    a = ap.parse_args()
    linear = []
    if a.linear:
        for config, j in (("aster570_350m_damper", 27), ("aster570_350m_damper_2ms", 54)):
            for basis, res in (([j], False), ([j], True), (400, False), (1024, False),
                               (2048, False)):
                f, zeta = lock_in_damping(config, j, basis, res)
                linear.append({"config": config, "j": j, "basis": basis, "residual": res,
                               "frequency_hz": f, "damping_ratio": zeta})
                print(f"{config} j = {j}: {str(basis):>6s}{' + residual' if res else ''}: "
                      f"{f:.6f} Hz, damping ratio {zeta:.4e}", flush=True)
    start = window_orbit()
    limit = full_basis_limit()
    if limit:
        for key, v in limit.items():
            print(f"full basis {key}: N = 2048 {v['N2048']:.6f}, Richardson limit "
                  f"{v['limit']:.6f} (order {v['order']:.2f})")
    rows = []
    for text in a.bases:
        basis = parse_basis(text)
        for residual in (False, True):
            row = orbit_in_basis(start, basis, residual)
            rows.append(row)
            label = f"{text:>6s}{' + residual' if residual else '           '}"
            if not row["converged"]:
                print(f"{label}: not converged")
                continue
            rel = ""
            if limit:
                rel = (f" ({row['amplitude_mm'] / limit['amplitude_mm']['limit'] - 1:+.2%} "
                       "of the limit)")
            ratios = row.get("residual_frequency_ratios")
            print(f"{label}: {row['amplitude_mm']:.4f} mm{rel}, {row['frequency_hz']:.7f} Hz, "
                  f"{'stable' if row['stable'] else 'unstable'}, CPU {row['cpu_s']:.1f} s"
                  + (f", residual f/f_r {np.round(ratios, 3).tolist()}" if ratios else ""),
                  flush=True)
    Path(a.out).write_text(json.dumps({"full_basis_limit": limit, "rows": rows,
                                       "linear": linear}, indent=1) + "\n")
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
