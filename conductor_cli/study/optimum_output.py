"""Files and summary of ``conductor optimise`` (study/optimise.py), written atomically.

``optimum.json``           the optimal value of each key, ``amplitude`` (amplitude max_t |w_j| at
                           the objective's orbit), ``stress_mpa`` and ``amplitude_mm`` where
                           physical, the objective and its status, the tolerance (objective
                           change at +-1 % of each range), the structure changes, every
                           evaluation, the optimiser's record, the package version
``optimum_branches.csv``   the branches at the optimum (the sweep CSV's columns, with the
                           optimised keys in front and the engineering columns of a physical
                           study)
``objective.csv``          every evaluation (key values, objective, status, stage, modes:
                           'all' or 'candidates', the candidate modes' lower bound), sorted by
                           the keys: the objective's curve around the optimum
``objective.png/.svg``     that curve (one key) or the evaluated points (two keys), optimum
                           marked
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pandas as pd

from conductor_cli.study.engineering import add_engineering_columns
from conductor_cli.study.io import write_csv, write_json
from conductor_cli.study.objectives import OBJECTIVES
from conductor_cli.study.optimise import OptimumResult
from conductor_cli.study.schema import Study

OPTIMUM_JSON = "optimum.json"
OPTIMUM_BRANCHES_CSV = "optimum_branches.csv"
OBJECTIVE_CSV = "objective.csv"


def optimum_record(study: Study, result: OptimumResult) -> dict[str, Any]:
    """The content of optimum.json (module docs)."""
    from conductor_cli import __version__

    best = result.best.result
    rec: dict[str, Any] = {
        "study": study.name,
        "objective": result.spec.objective,
        "objective_unit": OBJECTIVES[result.spec.objective].unit,
        "bounds": {k: list(v) for k, v in result.spec.bounds.items()},
        **{k: v for k, v in result.values.items()},
        "optimum": dict(result.values),
        "objective_value": best.value,
        "amplitude": best.amplitude,
        "omega_s": best.omega_s,
        "omega": best.omega,
        "value_status": str(best.status),
        "status": str(result.status),
        "notes": list(result.notes),
    }
    if best.stress_mpa is not None:
        rec["stress_mpa"] = best.stress_mpa
    if best.amplitude_mm is not None:
        rec["amplitude_mm"] = best.amplitude_mm
    rec |= {
        "tolerance": result.tolerance,
        "structure_changes": list(result.structure_changes),
        "optimiser": result.optimiser,
        "peak_curve": result.peak_curve,
        "branches_csv": OPTIMUM_BRANCHES_CSV,
        "evaluations": [e.to_dict() for e in result.evaluations],
        "omega_s_range": list(study.omega_s_range),
        "model": result.spec.params_at(study.case(0).params, result.values).to_dict(),
        "package_version": __version__,
    }
    return rec


def branches_frame(study: Study, result: OptimumResult) -> pd.DataFrame:
    """The branches at the optimum with the optimised keys in front."""
    frames = [b.data for b in result.families if len(b.points)]
    if not frames:
        return pd.DataFrame(columns=list(result.values))
    df = add_engineering_columns(pd.concat(frames, ignore_index=True), study.engineering)
    for pos, (key, value) in enumerate(result.values.items()):
        df.insert(pos, key, [value] * len(df))
    return df


def evaluations_frame(result: OptimumResult) -> pd.DataFrame:
    rows = []
    for e in result.evaluations:
        r = e.result
        rows.append({**e.values, "objective": r.value, "amplitude": r.amplitude,
                     "omega_s": r.omega_s, "omega": r.omega,
                     "stress_mpa": r.stress_mpa, "status": str(r.status),
                     "complete": r.complete, "stage": e.stage, "modes": e.modes,
                     "signature": " ".join(str(s) for s in r.signature)})
    df = pd.DataFrame(rows)
    if df["stress_mpa"].isna().all():
        df = df.drop(columns="stress_mpa")
    return df.sort_values(list(result.values), kind="stable").reset_index(drop=True)


def write_optimum(study: Study, result: OptimumResult, out_dir: Path) -> list[Path]:
    """optimum.json, optimum_branches.csv, objective.csv and the plot; the paths written."""
    from conductor_cli.study.optimum_plot import write_objective_plot

    out_dir.mkdir(parents=True, exist_ok=True)
    evals = evaluations_frame(result)
    written = [write_json(out_dir / OPTIMUM_JSON, optimum_record(study, result)),
               write_csv(out_dir / OPTIMUM_BRANCHES_CSV, branches_frame(study, result)),
               write_csv(out_dir / OBJECTIVE_CSV, evals)]
    curve = (result.peak_curve or {}).get("curve")
    written += write_objective_plot(evals, result.values, result.spec.objective,
                                    out_dir / "objective", title=study.name, curve=curve,
                                    best_value=result.best.result.value)
    return written


def summary_lines(study: Study, result: OptimumResult) -> list[str]:
    """What ``conductor optimise`` prints."""
    best = result.best.result
    unit = OBJECTIVES[result.spec.objective].unit
    where = ", ".join(f"{k} = {v:.6g}" for k, v in result.values.items())
    lines = [f"optimise {study.name}: {result.spec.objective} over "
             + ", ".join(f"{k} in [{lo:g}, {hi:g}]" for k, (lo, hi) in
                         result.spec.bounds.items()),
             f"optimum: {where}   objective = {best.value:.6g} {unit}   (status "
             f"{result.status})"]
    if str(best.status) == "band_maximum":
        whole = sum(e.modes == "all" for e in result.evaluations)
        partial = len(result.evaluations) - whole
        cand = result.optimiser.get("candidate_modes") or {}
        what = f"{whole} whole envelopes" + (f" and {partial} on candidate modes"
                                              if partial else "")
        lines.append(f"  over the envelope's band ({what} evaluated): "
                     f"largest strain in mode {best.branch}, largest amplitude "
                     f"{best.amplitude_mm if best.amplitude_mm is not None else math.nan:.4g}"
                     f" mm; envelope {'ok' if best.complete else 'not ok'}")
        if cand.get("used"):
            rounds = cand["rounds"]
            lines.append(f"  candidate modes: {len(rounds[-1]['candidates'])} (within "
                         f"{cand['margin']:.0%} of a whole envelope's largest strain), "
                         f"{len(rounds)} round(s), "
                         + ("certified by the whole envelope at the optimum"
                            if cand["certified"] else "NOT certified"))
    else:
        lines.append(f"  amplitude {best.amplitude:.6g} at omega_s = {best.omega_s:.6g}, "
                     f"omega = {best.omega:.6g} ({best.status}, branch {best.branch}, "
                     f"{best.family})")
    if best.stress_mpa is not None:
        lines.append(f"  stress {best.stress_mpa:.4g} MPa, antinode amplitude "
                     f"{best.amplitude_mm:.4g} mm")
    for key, tol in result.tolerance.items():
        sides = [f"{name} {s['change']:+.3g}" for name in ("minus", "plus")
                 if (s := tol.get(name)) is not None]
        lines.append(f"  tolerance: objective change at {key} -+ {tol['step']:.4g}: "
                     + (", ".join(sides) or "none"))
    curve = result.peak_curve
    if curve and "lowest" in curve:
        key = result.spec.keys[0]
        lines.append(f"  peak curve ({curve['status']}, {curve['points']} points): lowest "
                     f"{curve['lowest']['amplitude']:.6g} at {key} = "
                     f"{curve['lowest'][key]:.6g} ({curve['relative_difference']:+.2e} "
                     "relative to the optimum)")
    elif curve:
        lines.append(f"  peak curve: {curve['status']}")
    lines.append(f"  {result.optimiser['evaluations']} evaluations; "
                 f"{len(result.structure_changes)} structure change(s) between neighbours")
    lines += [f"  note: {n}" for n in result.notes]
    return lines
