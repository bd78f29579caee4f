"""Convergence in the number of beam modes N of the Aster 570 case (issue 13): the shipped
study configs/aster570_350m_damper.yaml (350 m, T = 20 % RTS, one damper at 1 m, the
calibrated wake, the Kraus self-damping law) at the lock-in mode j = 27, with the full basis
1..N instead of its one-mode window, and with windows of 1, 3, 5, 9 modes centred on j;
``--residual on`` adds the residual modes (docs/model.md Sec. 12) to every basis.

    nice .venv/bin/python bench/aster_convergence.py                 # N = 27 ... 200
    nice .venv/bin/python bench/aster_convergence.py --modes 27 32 40 --windows 1 3

For each basis the lock-in family is traced over 0.99..1.045 m/s (``--speeds``; the study's
range is 0.95..1.05, the folds lie near 1.020 and 1.036 m/s) as ``conductor sweep`` does
(Case from the study file, compute_families, the study's engineering columns), and the
script prints the largest antinode amplitude on the branch (mm) and its wind speed, the
amplitude at 1 m/s (interpolated between the two stable branch points around it on the
upper, lock-in part), the fold wind speeds, the points, the CPU (incl. children) and wall
time. Then, against the largest full basis: the differences of each quantity and the fitted
rate p of |q(N) - q(N_max)| ~ N^-p (least squares in log-log over the full bases below
N_max), and which windows are within 1 % of it. Results: bench/results/aster_convergence.json.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

CONFIG = ROOT / "configs" / "aster570_350m_damper.yaml"
J = 27
FULL = (27, 32, 40, 50, 64, 80, 100, 128, 160, 200)


def cpu_seconds() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


RESIDUAL = {"value": False}  # --residual on|off: model.residual_modes of every basis


def study_for(basis, speeds=None):
    """The shipped study with the beam basis replaced (an int N: 1..N; a list: a window) and
    optionally the wind-speed range (low, high) in m/s."""
    from conductor_cli.study.schema import parse_study, read_yaml

    data, _ = read_yaml(CONFIG)
    data["model"]["beam_modes"] = basis
    data["model"]["residual_modes"] = RESIDUAL["value"]
    if speeds is not None:
        data["continuation"]["wind_speed"] = list(speeds)
    return parse_study(data, file=str(CONFIG.name))


def amplitude_at(df, speed: float) -> float:
    """Amplitude (mm) at ``speed`` on the stable part of the branch: linear interpolation
    between the two consecutive stable points that bracket it with the largest amplitude
    (the upper, lock-in part). nan when no stable pair brackets it."""
    v, a, s = (df[c].to_numpy() for c in ("wind_speed", "amplitude_mm", "stable"))
    best = np.nan
    for i in range(len(v) - 1):
        if s[i] and s[i + 1] and (v[i] - speed) * (v[i + 1] - speed) <= 0 and v[i] != v[i + 1]:
            x = a[i] + (a[i + 1] - a[i]) * (speed - v[i]) / (v[i + 1] - v[i])
            best = x if not np.isfinite(best) else max(best, x)
    return float(best)


def measure(basis, speeds=None) -> dict:
    from conductor_cli.engine.families import compute_families
    from conductor_cli.study.engineering import add_engineering_columns

    study = study_for(basis, speeds)
    case = study.case()
    c0, t0 = cpu_seconds(), time.perf_counter()
    branches = compute_families(case)
    cpu, wall = cpu_seconds() - c0, time.perf_counter() - t0
    lock = [b for b in branches if b.family == "lock-in"]
    out = {"basis": basis if isinstance(basis, int) else list(basis), "cpu_s": cpu,
           "wall_s": wall, "maxrss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
           / 1024.0, "families": [b.family for b in branches]}
    if not lock:
        return dict(out, status="no lock-in family")
    b = lock[0]
    df = add_engineering_columns(b.data, study.engineering)
    k = int(np.nanargmax(df["amplitude_mm"].to_numpy()))
    folds = df[df["bifurcation"].fillna("").astype(str).str.contains("fold")]
    methods: dict[str, int] = {}
    for p in b.points:  # which method gave each point's multipliers (fallbacks included)
        if p.floquet is not None:
            name = type(p.floquet).__name__
            methods[name] = methods.get(name, 0) + 1
    return dict(out, status=str(b.status.value), points=len(df),
                linear_solver=b.discretisation["linear_solver"],
                floquet=b.discretisation["floquet"].split(" ")[0],
                floquet_results=methods,
                peak_mm=float(df["amplitude_mm"].iloc[k]),
                peak_speed=float(df["wind_speed"].iloc[k]),
                amplitude_1ms_mm=amplitude_at(df, 1.0),
                fold_speeds=[float(x) for x in folds["wind_speed"]],
                fold_mm=[float(x) for x in folds["amplitude_mm"]])


def label(basis) -> str:
    return f"1..{basis}" if isinstance(basis, int) else f"{basis[0]}..{basis[-1]}"


def print_row(r: dict) -> None:
    if "peak_mm" not in r:
        print(f"{label(r['basis']):>8}: {r['status']}", flush=True)
        return
    folds = ", ".join(f"{v:.6f}" for v in r["fold_speeds"]) or "-"
    print(f"{label(r['basis']):>8}: peak {r['peak_mm']:.4f} mm at {r['peak_speed']:.6f} m/s; "
          f"at 1 m/s {r['amplitude_1ms_mm']:.4f} mm; folds at {folds} m/s; {r['points']} "
          f"points, {r['status']}, {r['linear_solver']}/{r['floquet']}; CPU {r['cpu_s']:.1f} s,"
          f" wall {r['wall_s']:.1f} s, RSS {r['maxrss_mb']:.0f} MB; multipliers by "
          f"{r.get('floquet_results', {})}", flush=True)


def main_folds(r: dict) -> tuple[float, float]:
    """(upper, lower) fold wind speeds: the fold of the largest amplitude (where the
    lock-in orbit ends) and the fold of the lowest wind speed (the lower knee); nan without
    folds. A basis may have further, small fold pairs (window 26..28 has one at 1.032 m/s)."""
    if not r["fold_speeds"]:
        return float("nan"), float("nan")
    v, a = np.array(r["fold_speeds"]), np.array(r["fold_mm"])
    return float(v[np.argmax(a)]), float(np.min(v))


def fitted_rate(Ns, values, ref) -> float:
    """p of |q(N) - q_ref| ~ N^-p by least squares in log-log (nan with < 2 usable)."""
    d = np.abs(np.asarray(values) - ref)
    ok = d > 0
    if ok.sum() < 2:
        return float("nan")
    return float(-np.polyfit(np.log(np.asarray(Ns, float)[ok]), np.log(d[ok]), 1)[0])


def summary(full: list[dict], windows: list[dict]) -> dict:
    """Differences to the largest full basis, fitted rates, windows within 1 %."""
    full = [r for r in full if "peak_mm" in r]
    if len(full) < 2:
        return {}
    ref = max(full, key=lambda r: r["basis"])
    rest = [r for r in full if r is not ref]
    Ns = [r["basis"] for r in rest]
    out = {"reference_N": ref["basis"], "rates": {}, "windows_within_1pct": {}}
    print(f"\nagainst N = {ref['basis']}:")
    quantities = {"peak_mm": lambda r: r["peak_mm"],
                  "amplitude_1ms_mm": lambda r: r["amplitude_1ms_mm"]}
    quantities["upper_fold_speed"] = lambda r: main_folds(r)[0]
    quantities["lower_fold_speed"] = lambda r: main_folds(r)[1]
    for name, get in quantities.items():
        q_ref = get(ref)
        vals = [get(r) for r in rest]
        diffs = ", ".join(f"{label(n)} {v - q_ref:+.3e}" for n, v in zip(Ns, vals, strict=True))
        finite = [(n, v) for n, v in zip(Ns, vals, strict=True) if np.isfinite(v)]
        p = fitted_rate([n for n, _ in finite], [v for _, v in finite], q_ref)
        out["rates"][name] = p
        print(f"  {name}: ref {q_ref:.6f}; differences {diffs}; fitted rate p = {p:.2f}")
    for w in windows:
        if "peak_mm" not in w:
            continue
        rel = {"peak_mm": w["peak_mm"] / ref["peak_mm"] - 1.0,
               "amplitude_1ms_mm": w["amplitude_1ms_mm"] / ref["amplitude_1ms_mm"] - 1.0,
               "upper_fold_mm": (max(w["fold_mm"]) / max(ref["fold_mm"]) - 1.0
                                 if w["fold_mm"] and ref["fold_mm"] else float("nan"))}
        ok = all(abs(v) < 0.01 for v in rel.values())  # nan: not within
        out["windows_within_1pct"][label(w["basis"])] = {"relative": rel, "within": ok}
        print(f"  window {label(w['basis'])}: peak {rel['peak_mm']:+.3%}, at 1 m/s "
              f"{rel['amplitude_1ms_mm']:+.3%}, upper fold amplitude "
              f"{rel['upper_fold_mm']:+.3%}: {'within' if ok else 'NOT within'} 1 %")
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--modes", type=int, nargs="*", default=list(FULL))
    ap.add_argument("--windows", type=int, nargs="*", default=[1, 3, 5, 9])
    ap.add_argument("--speeds", type=float, nargs=2, default=(0.99, 1.045),
                    help="wind-speed range (m/s); the study's is 0.95 1.05, the folds lie "
                    "near 1.02 and 1.036")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "aster_convergence.json"))
    ap.add_argument("--residual", choices=("on", "off"), default="off",
                    help="residual modes (model.residual_modes) in every basis; the shipped "
                    "study has them on, the earlier results of this bench are without")
    ap.add_argument("--summary-only", action="store_true",
                    help="print the table and the summary of the results file, compute nothing")
    args = ap.parse_args()
    from conductor_cli.study.heap import set_heap_for_numerics

    set_heap_for_numerics()  # the C heap as the CLI and its jobs have it (study/heap.py)
    RESIDUAL["value"] = args.residual == "on"
    if args.summary_only:
        saved = json.loads(Path(args.out).read_text())
        for r in saved["windows"] + saved["full"]:
            print_row(r)
        summary(saved["full"], saved["windows"])
        return
    windows = []
    for w in args.windows:
        r = measure(list(range(J - w // 2, J + w // 2 + 1)), args.speeds)
        windows.append(r)
        print_row(r)
    full = []
    for N in args.modes:
        r = measure(N, args.speeds)
        full.append(r)
        print_row(r)
        Path(args.out).write_text(json.dumps({"full": full, "windows": windows}, indent=1))
    result = {"full": full, "windows": windows, "summary": summary(full, windows),
              "loadavg": os.getloadavg()}
    Path(args.out).write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
