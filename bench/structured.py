"""Benchmarks of the structured harmonic-balance solver and the Hill stability method (issue
13), run by hand (not part of the test suite); docs/performance.md section 6 quotes them.

    .venv/bin/python bench/structured.py solve      # linear algebra per Newton step vs N
    .venv/bin/python bench/structured.py point      # corrector+tangent and stability per point
    .venv/bin/python bench/structured.py branches   # dense vs structured families, N = 16, 32
        [--stability auto] [--bifurcation-tol 1e-9]  # (located points to a finer tolerance)
    .venv/bin/python bench/structured.py baseline --ref COMMIT   # N = 1 families vs COMMIT
    .venv/bin/python bench/structured.py studies --ref COMMIT    # the paper studies vs COMMIT
    .venv/bin/python bench/structured.py branch     # default families, stability auto, N 16..200
    .venv/bin/python bench/structured.py ti         # reduced multipliers vs time integration
    .venv/bin/python bench/structured.py pointwise  # reduced vs monodromy along 2-damper families

Medians (min..max) over repeats in the same run, OPENBLAS_NUM_THREADS=1 (set below before
numpy is imported); results in bench/results/structured_*.json with the load average.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from functools import partial
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))
sys.path.insert(0, str(ROOT))

from run import fmt, machine_info, save, stats  # noqa: E402


def _orbit_state(hb, rng):
    """Lock-in-like state (as tests/test_structured_solver.py)."""
    import numpy as np

    m = hb.model
    C = 1e-3 * rng.normal(size=(hb.n_states, hb.K)) / (1.0 + np.arange(hb.K))
    C[m.j, 1] = 0.2
    C[m.iq, 2] = 0.3
    C[m.d:] *= 357.0
    return hb.join(C, 357.0)


def cmd_solve(a):
    """Build + factor + solve of the bordered Newton system, structured vs dense."""
    import numpy as np

    from conductor_cli.engine.harmonic_balance import HarmonicBalance
    from conductor_cli.engine.linear_solver import StructuredSchur
    from conductor_cli.engine.problem import DenseLU
    from conductor_cli.model.equations import ConductorModel
    from conductor_cli.model.params import ModelParams

    rows = []
    for N in a.modes:
        rng = np.random.default_rng(N)
        hb = HarmonicBalance(ConductorModel(ModelParams(beam_modes=N)), 10, 44)
        z = _orbit_state(hb, rng)
        row = rng.normal(size=hb.n_unknowns + 1)
        rhs = rng.normal(size=hb.n_unknowns + 1)
        out = {"N": N, "unknowns": hb.n_unknowns + 1}
        for kind, solver in (("structured", StructuredSchur()), ("dense", DenseLU())):
            if kind == "dense" and N > a.dense_max:
                continue
            times = []
            for _ in range(a.repeats):
                t0 = time.perf_counter()
                M = solver.bordered(solver.jacobian(hb, z, 400.0)[1], row)
                x = solver.factor(M).solve(rhs)
                times.append(time.perf_counter() - t0)
            out[kind] = stats(times)
            out[kind + "_x_norm"] = float(np.linalg.norm(x))
            print(f"[solve] N={N:3d} {kind:10s} {fmt(out[kind], 'ms', 1e3)}", flush=True)
        rows.append(out)
    N = np.array([r["N"] for r in rows if r["N"] >= 16], float)
    t = np.array([r["structured"]["median"] for r in rows if r["N"] >= 16])
    fit = float(np.polyfit(np.log(N), np.log(t), 1)[0]) if N.size >= 2 else None
    if fit is not None:
        print(f"[solve] structured time ~ N^{fit:.2f} over N = {int(N.min())}..{int(N.max())}")
    save("structured_solve", {"machine": machine_info(), "rows": rows, "fit_N_ge16": fit})


def _embedded(N, ws_targets, base_modes=4):
    """Orbits of the base lock-in family carried to N modes (tests/test_hill_floquet.py)."""
    sys.path.insert(0, str(ROOT / "tests"))
    from test_hill_floquet import _embedded_orbits

    return _embedded_orbits(N, ws_targets)


def cmd_point(a):
    """Per point: arclength corrector + tangent (structured), and stability by both methods."""
    import tracemalloc

    import numpy as np

    from conductor_cli.engine.hill_floquet import hill_floquet
    from conductor_cli.engine.reduced_floquet import reduced_floquet

    rows = []
    for N in a.modes:
        problem, orbits = _embedded(N, [("lock-in", 400.0, True), ("wake", 380.0, False)])
        out = {"N": N, "unknowns": problem.n}
        times, iters = [], []
        for z, ws in orbits:
            u = np.concatenate([z, [ws]])
            t, _ = problem.tangent(u, np.eye(u.size)[-1])
            for _ in range(a.repeats):
                t0 = time.perf_counter()
                result = problem.correct_arclength(u + 0.01 * t, t)
                times.append(time.perf_counter() - t0)
                iters.append(result.iterations)
        out["corrector"] = stats(times)
        out["newton_iterations"] = iters
        tracemalloc.start()
        problem.correct_arclength(u + 0.01 * t, t)
        out["corrector_tracemalloc_peak_MiB"] = tracemalloc.get_traced_memory()[1] / 2**20
        tracemalloc.stop()
        print(f"[point] N={N:3d} corrector+tangent {fmt(out['corrector'], 'ms', 1e3)} "
              f"iterations {iters}, peak {out['corrector_tracemalloc_peak_MiB']:.1f} MiB",
              flush=True)
        methods = {"monodromy": (a.monodromy_max, problem.monodromy_floquet),
                   "hill": (a.hill_max, partial(hill_floquet, problem.hb)),
                   "reduced": (a.reduced_max, partial(reduced_floquet, problem.hb))}
        for method, (limit, floquet) in methods.items():
            if N > limit:
                continue
            ts, res = [], []
            for z, ws in orbits:
                for _ in range(a.repeats if method == "reduced" else 1):
                    t0 = time.perf_counter()
                    r = floquet(z, ws)
                    ts.append(time.perf_counter() - t0)
                res.append(r)
            out[method] = stats(ts)
            out[method + "_floquet_max"] = [r.floquet_max for r in res]
            out[method + "_multipliers_band"] = [
                [[float(m.real), float(m.imag)] for m in r.nontrivial
                 if 0.9 < abs(m) < 1.1] for r in res]
            if method == "hill":
                out["hill_converged"] = [r.converged for r in res]
                out["hill_refined"] = [int(r.refined.sum()) for r in res]
            if method == "reduced":
                out["reduced_converged"] = [r.converged for r in res]
                out["reduced_core"] = [int(r.core.sum()) for r in res]
                out["reduced_coupling_error"] = [r.coupling_error for r in res]
                out["point_with_stability_s"] = out["corrector"]["median"] + out[method][
                    "median"]
            print(f"[point] N={N:3d} stability {method:9s} {fmt(out[method], 's')} "
                  f"floquet_max {out[method + '_floquet_max']}", flush=True)
        for method in ("hill", "reduced"):
            if "monodromy" in out and method in out:
                out[method + "_vs_monodromy_max_error"] = _band_error(
                    out["monodromy_multipliers_band"], out[method + "_multipliers_band"])
                print(f"[point] N={N:3d} {method} vs monodromy, band multipliers: max error "
                      f"{out[method + '_vs_monodromy_max_error']:.2e}", flush=True)
        rows.append(out)
    N = np.array([r["N"] for r in rows], float)
    t = np.array([r["corrector"]["median"] for r in rows])
    fit = float(np.polyfit(np.log(N), np.log(t), 1)[0]) if N.size >= 2 else None
    print(f"[point] corrector+tangent ~ N^{fit:.2f} over N = {int(N.min())}..{int(N.max())}")
    with_stab = [(r["N"], r["point_with_stability_s"]) for r in rows
                 if "point_with_stability_s" in r and r["N"] >= 16]
    fit_total = None
    if len(with_stab) >= 2:
        Ns, ts = np.array(with_stab, float).T
        fit_total = float(np.polyfit(np.log(Ns), np.log(ts), 1)[0])
        print(f"[point] corrector+tangent+reduced stability ~ N^{fit_total:.2f} over N = "
              f"{int(Ns.min())}..{int(Ns.max())}")
    save("structured_point", {"machine": machine_info(), "rows": rows, "fit_corrector": fit,
                              "fit_with_reduced_stability": fit_total})


def _band_error(reference, other):
    """Largest distance from a band multiplier of ``reference`` to the nearest of ``other``
    and back (lists per orbit of [re, im] pairs)."""
    import numpy as np

    errs = []
    for ref, oth in zip(reference, other, strict=True):
        a = np.array([complex(*m) for m in ref])
        b = np.array([complex(*m) for m in oth])
        if a.size == 0 and b.size == 0:
            continue
        if a.size == 0 or b.size == 0:
            return float("inf")
        errs += [float(np.min(np.abs(b - m))) for m in a]
        errs += [float(np.min(np.abs(a - m))) for m in b]
    return max(errs) if errs else 0.0


def cmd_branches(a):
    """Both families with the dense solver and the monodromy, and with the structured solver
    and ``--stability`` (default monodromy)."""
    import numpy as np

    from conductor_cli.engine.case import Case
    from conductor_cli.engine.families import compute_families
    from conductor_cli.engine.settings import SolverSettings
    from conductor_cli.model.params import ModelParams

    rows = []
    for N in a.modes:
        runs, secs = {}, {}
        for name, stability in (("dense", "monodromy"), ("structured", a.stability)):
            t0 = time.perf_counter()
            extra = {} if a.bifurcation_tol is None else {"bifurcation_tol": a.bifurcation_tol}
            runs[name] = compute_families(Case(ModelParams(beam_modes=N), (300.0, 450.0),
                                               SolverSettings(linear_solver=name,
                                                              stability=stability, **extra)))
            secs[name] = time.perf_counter() - t0
        out = {"N": N, "seconds": secs, "structured_stability": a.stability,
               "bifurcation_tol": a.bifurcation_tol, "branches": []}
        for d, s in zip(runs["dense"], runs["structured"], strict=True):
            b = {"family": d.family, "points": [len(d.data), len(s.data)],
                 "bifurcations_equal": list(d.data["bifurcation"]) == list(s.data["bifurcation"]),
                 "stable_equal": list(d.data["stable"]) == list(s.data["stable"])}
            if len(d.data) == len(s.data):
                for col in ("amplitude", "period", "omega_s"):
                    x, y = d.data[col].to_numpy(), s.data[col].to_numpy()
                    b[col + "_max_rel"] = float(np.max(np.abs(x - y) / np.maximum(np.abs(x),
                                                                                  1e-12)))
                b["floquet_max_max_abs"] = float(np.max(np.abs(
                    d.data["floquet_max"].to_numpy() - s.data["floquet_max"].to_numpy())))
            loc = [(r.type, r.omega_s) for r in d.bifurcations]
            loc_s = [(r.type, r.omega_s) for r in s.bifurcations]
            b["located"] = [[t, w, ws2] for (t, w), (_, ws2) in zip(loc, loc_s, strict=False)]
            out["branches"].append(b)
            print(f"[branches] N={N} {json.dumps(b)}", flush=True)
        print(f"[branches] N={N} seconds {secs}", flush=True)
        rows.append(out)
    suffix = "" if a.stability == "monodromy" else f"_{a.stability}"
    if a.bifurcation_tol is not None:
        suffix += f"_tol{a.bifurcation_tol:g}"
    save("structured_branches" + suffix, {"machine": machine_info(), "rows": rows})


def cmd_baseline(a):
    """compute_families of the default model (N = 1, auto = dense path) here and at --ref,
    interleaved, each in a fresh interpreter (a Case where the engine takes one, the
    ModelParams at an older --ref)."""
    code = ("import time,sys\nsys.path.insert(0,sys.argv[1])\n"
            "from conductor_cli.engine.families import compute_families as c\n"
            "from conductor_cli.model.params import ModelParams as P\n"
            "try:\n    from conductor_cli.engine.case import Case\n    job=Case(P())\n"
            "except ImportError:\n    job=P()\n"
            "c(job)\nt=time.perf_counter()\nu=time.process_time()\nb=c(job)\n"
            "print(time.perf_counter()-t,time.process_time()-u,sum(len(x.data) for x in b))")
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run(f"git -C {ROOT} archive {a.ref} conductor_cli | tar -x -C {tmp}",
                       shell=True, check=True)
        res = {"here": [], "ref": [], "here_cpu": [], "ref_cpu": []}
        for _ in range(a.repeats):
            for key, path in (("here", str(ROOT)), ("ref", tmp)):
                out = subprocess.run(["nice", sys.executable, "-c", code, path],
                                     capture_output=True, text=True, check=True, cwd=tmp)
                sec, cpu, pts = out.stdout.split()
                res[key].append(float(sec))
                res[key + "_cpu"].append(float(cpu))
        summary = {k: stats(v) for k, v in res.items()}
    for k, v in summary.items():
        print(f"[baseline] N=1 default families {k:8s}: {fmt(v, 's')}")
    save("structured_baseline", {"machine": machine_info(), "ref": a.ref, "points": int(pts),
                                 "times": summary})


PAPER_STUDIES = ("damper_position", "inspan_mass", "hanging_mass", "dashpot")


def cmd_studies(a):
    """The paper's four sweep studies end to end (``conductor sweep --force --quiet``, fresh
    processes, jobs 2) with this tree and with the whole package at --ref (git archive),
    interleaved; medians of wall time per study, and whether the branches CSVs are
    byte-identical."""
    code = "import sys; sys.path.insert(0, sys.argv[1]); from conductor_cli.cli import main; " \
           "sys.argv = ['conductor'] + sys.argv[2:]; main()"
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        ref = Path(tmp) / "ref"
        ref.mkdir()
        subprocess.run(f"git -C {ROOT} archive {a.ref} conductor_cli | tar -x -C {ref}",
                       shell=True, check=True)
        times = {(k, s): [] for k in ("here", "ref") for s in PAPER_STUDIES}
        for _ in range(a.repeats):
            for s in PAPER_STUDIES:
                for key, path in (("here", str(ROOT)), ("ref", str(ref))):
                    dest = Path(tmp) / f"{key}_{s}"
                    t0 = time.perf_counter()
                    subprocess.run([sys.executable, "-c", code, path, "sweep",
                                    str(ROOT / "configs" / f"{s}.yaml"), "--out", str(dest),
                                    "--force", "--quiet"], check=True, cwd=tmp,
                                   capture_output=True)
                    times[(key, s)].append(time.perf_counter() - t0)
        for s in PAPER_STUDIES:
            here, old = stats(times[("here", s)]), stats(times[("ref", s)])
            same, diff = _csv_agreement(Path(tmp) / f"here_{s}" / "branches.csv",
                                        Path(tmp) / f"ref_{s}" / "branches.csv")
            out[s] = {"here": here, "ref": old, "csv_identical": same,
                      "common_columns_max_abs_diff": diff}
            print(f"[studies] {s:16s}: here {fmt(here, 's')}; at {a.ref}: {fmt(old, 's')}; "
                  f"branches.csv identical: {same}, common columns max |diff| {diff}",
                  flush=True)
    save("structured_studies", {"machine": machine_info(), "ref": a.ref, "studies": out})


def _csv_agreement(a: Path, b: Path):
    """(byte-identical, max |difference| over the numeric columns both have, None when the
    row counts differ)."""
    import pandas as pd

    if a.read_bytes() == b.read_bytes():
        return True, 0.0
    x, y = pd.read_csv(a), pd.read_csv(b)
    if len(x) != len(y):
        return False, None
    cols = [c for c in x.columns if c in y.columns and x[c].dtype.kind in "fi"
            and y[c].dtype.kind in "fi"]
    return False, float(max((abs(x[c] - y[c]).max() for c in cols), default=0.0))


def _branch_run(N, stability):
    """One compute_families of the default model with N modes (in this process): seconds,
    per-branch points and seconds (from the progress events), methods used per point."""
    import resource

    from conductor_cli.engine.case import Case
    from conductor_cli.engine.families import compute_families
    from conductor_cli.engine.settings import SolverSettings
    from conductor_cli.model.params import ModelParams

    events = []
    t0, cpu0 = time.perf_counter(), time.process_time()
    fam = compute_families(Case(ModelParams(beam_modes=N), (300.0, 450.0),
                                SolverSettings(stability=stability)),
                           progress=lambda e: events.append((e, time.process_time() - cpu0)))
    total, cpu = time.perf_counter() - t0, time.process_time() - cpu0
    ends, cpu_ends = {}, {}
    for e, c in events:
        ends[e.branch], cpu_ends[e.branch] = e.elapsed_s, c
    order = sorted(ends)
    branches = []
    for i, b in enumerate(fam):
        start = ends[order[i - 1]] if i else 0.0
        cpu_start = cpu_ends[order[i - 1]] if i else 0.0
        kinds = {}
        for p in b.points:
            name = type(p.floquet).__name__ if p.floquet is not None else "none"
            kinds[name] = kinds.get(name, 0) + 1
        branches.append({"family": b.family, "points": len(b.data), "status": str(b.status),
                         "seconds": ends.get(order[i], total) - start if i < len(order)
                         else None,
                         "cpu_seconds": cpu_ends.get(order[i], cpu) - cpu_start
                         if i < len(order) else None, "floquet_types": kinds,
                         "bifurcations": [[r.type, r.omega_s] for r in b.bifurcations],
                         "amplitude_max": float(b.data["amplitude"].max()),
                         "amplitude_max_omega_s": float(
                             b.data["omega_s"].iloc[int(b.data["amplitude"].argmax())]),
                         "stable": [bool(x) for x in b.data["stable"]]})
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return {"N": N, "stability": stability, "seconds": total, "cpu_seconds": cpu,
            "branches": branches,
            "max_rss_MiB": rss, "status": str(fam.status)}


def cmd_branch(a):
    """Both default families with N modes, each N in a fresh process (max RSS per run)."""
    rows = []
    for N in a.modes:
        out = subprocess.run([sys.executable, __file__, "_branch", str(N), a.stability],
                             capture_output=True, text=True, check=True)
        row = json.loads(out.stdout.strip().splitlines()[-1])
        rows.append(row)
        for b in row["branches"]:
            print(f"[branch] N={N:3d} {b['family']:8s} {b['points']:4d} points "
                  f"{b['seconds']:.1f} s ({b['seconds'] / b['points']:.3f} s/point), CPU "
                  f"{b.get('cpu_seconds', float('nan')):.1f} s "
                  f"{b['floquet_types']} {b['status']}", flush=True)
        print(f"[branch] N={N:3d} total {row['seconds']:.1f} s (CPU "
              f"{row.get('cpu_seconds', float('nan')):.1f} s), max RSS "
              f"{row['max_rss_MiB']:.0f} MiB", flush=True)
    save(f"structured_branch_{a.stability}", {"machine": machine_info(), "rows": rows})


def _floquet_vectors(hb, z, omega_s):
    """(mu, x0-direction) pairs: the largest non-trivial multiplier of the reduced core
    (eigenvector of the reduced monodromy, in state coordinates) and the largest perturbed
    one (eigenvector of the averaged Jacobian)."""
    import numpy as np

    from conductor_cli.engine.floquet_perturbation import eigenbasis_harmonics, second_order
    from conductor_cli.engine.hill_floquet import averaged_jacobian
    from conductor_cli.engine.reduced_floquet import core_monodromy, core_set

    C, omega = hb.split(z)
    period = 2.0 * np.pi / omega
    lam, V = np.linalg.eig(averaged_jacobian(hb, C, omega_s))
    M = eigenbasis_harmonics(hb, C, omega_s, V, np.linalg.inv(V))
    pert = second_order(lam, M, omega, period)
    core = core_set(lam, pert.ratio, pert.estimate, omega, 1e-2, 1e-10)
    mu_s, y = np.linalg.eig(core_monodromy(lam, M, core, omega, 256))
    nontrivial = np.argsort(np.abs(mu_s - 1.0))[1:]
    c = nontrivial[np.argmax(np.abs(mu_s[nontrivial]))]
    out = [("core", complex(mu_s[c]), V[:, core] @ y[:, c])]
    far = np.nonzero(~core)[0]
    mu_f = np.exp(pert.corrected[far] * period)
    f = far[np.argmax(np.abs(mu_f))]
    out.append(("perturbed", complex(np.exp(pert.corrected[f] * period)), V[:, f]))
    return out


def _integrate(model, omega_s, t_eval, rtol, x):
    """States at t_eval from x by DOP853 (atol = rtol 1e-3)."""
    from scipy.integrate import solve_ivp

    sol = solve_ivp(lambda t, y: model.rhs(y, omega_s), (0.0, t_eval[-1]), x, method="DOP853",
                    t_eval=t_eval, rtol=rtol, atol=rtol * 1e-3)
    return sol.y


def _variational_image(model, hb, C, omega, omega_s, v, rtol):
    """Phi(T) v: the variational equation dv/dt = df/dx(x(t)) v along the harmonic-balance
    orbit over one period, by DOP853 (real and imaginary parts)."""
    import numpy as np
    from scipy.integrate import solve_ivp

    n = model.n_states

    def rhs(t, y):
        A = model.jacobian(hb.evaluate(C, [omega * t])[:, 0], omega_s)
        return np.concatenate([A @ y[:n], A @ y[n:]])

    sol = solve_ivp(rhs, (0.0, 2.0 * np.pi / omega), np.concatenate([v.real, v.imag]),
                    method="DOP853", rtol=rtol, atol=rtol * 1e-3 * np.linalg.norm(v))
    return sol.y[:n, -1] + 1j * sol.y[n:, -1]


def cmd_ti(a):
    """Multipliers against time integration. (1) The variational equation along the orbit
    over one period from the multiplier's Floquet vector v (DOP853): |Phi v| / |v| = |mu|.
    (2) For the core multiplier, the nonlinear flow: x0 + eps Re(v), x0 + eps Im(v) and x0
    over n periods; the deviations D_k = d_re + i d_im at t = k T grow by |mu| per period
    (linear regime)."""
    import numpy as np

    rows = []
    for N in a.modes:
        problem, orbits = _embedded(N, [("lock-in", 400.0, True), ("wake", 380.0, False)])
        model, hb = problem.model, problem.hb
        for (z, ws), label in zip(orbits, ("stable lock-in", "unstable wake"), strict=True):
            C, omega = hb.split(z)
            period = 2.0 * np.pi / omega
            x0 = hb.evaluate(C, [0.0])[:, 0]
            t_eval = period * np.arange(a.periods + 1)

            run = partial(_integrate, model, ws, t_eval, a.rtol)
            t0 = time.perf_counter()
            ref = run(x0)
            for kind, mu, v in _floquet_vectors(hb, z, ws):
                row = {"N": N, "orbit": label, "omega_s": ws, "kind": kind,
                       "mu": [mu.real, mu.imag], "abs_mu": abs(mu), "periods": a.periods}
                image = _variational_image(model, hb, C, omega, ws, v, a.rtol)
                row["variational_ratio"] = float(np.linalg.norm(image) / np.linalg.norm(v))
                row["variational_residual"] = float(np.linalg.norm(image - mu * v)
                                                    / np.linalg.norm(v))
                print(f"[ti] N={N} {label:15s} {kind:9s} |mu| {abs(mu):.8f} variational "
                      f"|Phi v|/|v| {row['variational_ratio']:.8f}, |Phi v - mu v|/|v| "
                      f"{row['variational_residual']:.1e}", flush=True)
                if kind == "core":  # the nonlinear flow: deviations from the orbit
                    v = v / np.linalg.norm(v) * a.eps * np.linalg.norm(x0)
                    dev = run(x0 + v.real) - ref
                    if np.linalg.norm(v.imag) > 1e-3 * np.linalg.norm(v.real):
                        dev = dev + 1j * (run(x0 + v.imag) - ref)
                    size = np.linalg.norm(dev, axis=0)
                    rates = size[1:] / size[:-1]
                    row["ti_rate_median"] = float(np.median(rates))
                    row["ti_rate_min_max"] = [float(rates.min()), float(rates.max())]
                    row["rel_diff"] = abs(row["ti_rate_median"] - abs(mu)) / abs(mu)
                    print(f"[ti] N={N} {label:15s} {kind:9s} |mu| {abs(mu):.8f} nonlinear "
                          f"time integration {row['ti_rate_median']:.8f} ({rates.min():.8f}.."
                          f"{rates.max():.8f}) rel. diff {row['rel_diff']:.1e}", flush=True)
                rows.append(row)
            print(f"[ti] N={N} {label}: {time.perf_counter() - t0:.0f} s", flush=True)
    save("structured_ti", {"machine": machine_info(), "rows": rows,
                           "rtol": a.rtol, "eps": a.eps})


def cmd_pointwise(a):
    """Reduced multipliers against the monodromy at every ``--every``-th point of both
    families of a two-damper model (dense solver, monodromy stability)."""
    import numpy as np

    from conductor_cli.engine.case import Case
    from conductor_cli.engine.families import compute_families
    from conductor_cli.engine.problem import PeriodicOrbitProblem
    from conductor_cli.engine.reduced_floquet import reduced_floquet
    from conductor_cli.engine.settings import SolverSettings
    from conductor_cli.model.equations import ConductorModel
    from conductor_cli.model.params import ModelParams

    params = ModelParams.from_dict({"beam_modes": a.modes, "dampers": [
        {"xi_s": 0.05}, {"xi_s": 0.93, "gamma": 30.0}]})
    fam = compute_families(Case(params, (300.0, 450.0), SolverSettings(stability="monodromy",
                                                                       linear_solver="dense")))
    problem = PeriodicOrbitProblem(ConductorModel(params))
    rows = []
    for b in fam:
        for p in b.points[1::a.every]:
            if p.observables.amplitude == 0:
                continue
            r = reduced_floquet(problem.hb, p.z, p.omega_s)
            ref = p.floquet
            band = ref.nontrivial[(np.abs(ref.nontrivial) > 0.9) & (np.abs(ref.nontrivial)
                                                                     < 1.1)]
            err = max([float(np.min(np.abs(r.nontrivial - m))) for m in band] + [0.0])
            rows.append({"family": b.family, "omega_s": p.omega_s, "converged": r.converged,
                         "core": int(r.core.sum()), "coupling_error": r.coupling_error,
                         "band_error": err, "stable": r.stable, "stable_ref": ref.stable})
            print(f"[pointwise] {b.family:8s} {p.omega_s:9.3f} core {rows[-1]['core']} "
                  f"coupling {r.coupling_error:.1e} band error {err:.1e} stable {r.stable} "
                  f"(monodromy {ref.stable})", flush=True)
    worst = max(r["band_error"] for r in rows)
    mismatches = sum(r["stable"] != r["stable_ref"] for r in rows)
    print(f"[pointwise] {len(rows)} points, worst band error {worst:.1e}, "
          f"flag mismatches {mismatches}")
    save("structured_pointwise", {"machine": machine_info(), "modes": a.modes, "rows": rows,
                                  "worst_band_error": worst, "flag_mismatches": mismatches})


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("solve")
    p.add_argument("--modes", type=int, nargs="+", default=[8, 16, 32, 50, 100, 150, 200])
    p.add_argument("--dense-max", type=int, default=50)
    p.add_argument("--repeats", type=int, default=3)
    p = sub.add_parser("point")
    p.add_argument("--modes", type=int, nargs="+", default=[16, 32, 64, 100, 200])
    p.add_argument("--repeats", type=int, default=2)
    p.add_argument("--monodromy-max", type=int, default=64)
    p.add_argument("--hill-max", type=int, default=64)
    p.add_argument("--reduced-max", type=int, default=200)
    p = sub.add_parser("branches")
    p.add_argument("--modes", type=int, nargs="+", default=[16, 32])
    p.add_argument("--stability", default="monodromy")
    p.add_argument("--bifurcation-tol", type=float, default=None,
                   help="both runs' bifurcation_tol (default: the settings' default)")
    p = sub.add_parser("baseline")
    p.add_argument("--ref", required=True)
    p.add_argument("--repeats", type=int, default=5)
    p = sub.add_parser("studies")
    p.add_argument("--ref", required=True)
    p.add_argument("--repeats", type=int, default=3)
    p = sub.add_parser("branch")
    p.add_argument("--modes", type=int, nargs="+", default=[16, 32, 64, 100, 200])
    p.add_argument("--stability", default="auto")
    p = sub.add_parser("_branch")
    p.add_argument("N", type=int)
    p.add_argument("stability")
    p = sub.add_parser("ti")
    p.add_argument("--modes", type=int, nargs="+", default=[100])
    p.add_argument("--periods", type=int, default=20)
    p.add_argument("--rtol", type=float, default=1e-11)
    p.add_argument("--eps", type=float, default=1e-6)
    p = sub.add_parser("pointwise")
    p.add_argument("--modes", type=int, default=10)
    p.add_argument("--every", type=int, default=6)
    a = ap.parse_args(argv)
    if a.cmd == "_branch":
        print(json.dumps(_branch_run(a.N, a.stability)))
        return
    {"solve": cmd_solve, "point": cmd_point, "branches": cmd_branches,
     "baseline": cmd_baseline, "studies": cmd_studies, "branch": cmd_branch, "ti": cmd_ti,
     "pointwise": cmd_pointwise}[a.cmd](a)


if __name__ == "__main__":
    main()
