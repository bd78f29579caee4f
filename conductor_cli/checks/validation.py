"""``conductor validate``: the paper's validation section, reproduced and checked.

1. Table 1: the five lowest natural frequencies (Hz) of the Table 1 case, with the beam-mode
   count raised until they are converged, beside the paper's three rows. Pass: every one within
   0.3% of "Multiple scales" and 1.2% of "FEA".
2. Fig. 2: the periodic orbit from continuation at omega_s = 390 (default parameters, stable
   lock-in) against direct time integration run to steady state from a small initial
   perturbation of the trivial state (as a user of ode45 would). Phase portraits (w_j, w_j')
   are aligned at the upward zero crossing of w_j and compared over one period. Pass: max
   deviation / amplitude below 1e-4 (and periods within 1e-7: the comparison rescales time
   by the period ratio, so a period mismatch must not be absorbed silently).
3. Floquet cross-check at that point: Magnus monodromy multipliers against the variational
   equations (DOP853) on the shooting orbit; pass below 1e-6. Jacobian check: analytic against
   complex-step derivatives at random states, entry by entry; pass below 1e-10 relative.

Each check is a pure function returning a :class:`Check` (a failed check is a result, never
an exception or a CLI error); the study layer writes the files
(:mod:`conductor_cli.study.validation_output`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from conductor_cli.engine.case import Case
from conductor_cli.engine.floquet import floquet_from_monodromy
from conductor_cli.engine.problem import OrbitPoint, PeriodicOrbitProblem
from conductor_cli.engine.settings import SolverSettings
from conductor_cli.engine.shooting import monodromy_by_variational_equations, shoot_periodic_orbit
from conductor_cli.model.equations import ConductorModel
from conductor_cli.model.modal import TABLE1_PAPER, natural_frequencies
from conductor_cli.model.params import ModelParams, table1_params

TABLE1_TOL_MULTIPLE_SCALES = 0.003
TABLE1_TOL_FEA = 0.012
PHASE_PORTRAIT_TOL = 1e-4
FLOQUET_TOL = 1e-6
JACOBIAN_TOL = 1e-10
PERIOD_TOL = 1e-7


@dataclass
class Check:
    """One validation check: name, pass/fail, the measured figure against its limit."""

    name: str
    passed: bool
    value: float
    limit: float
    detail: str
    data: pd.DataFrame | None = None
    extra: dict = field(default_factory=dict)


def converged_table1(
    params: ModelParams | None = None, tol: float = 1e-6, start: int = 50, max_modes: int = 3200
):
    """Natural frequencies with N doubled from ``start`` until the five lowest change by less
    than ``tol`` relative. Returns (ModalResult, N, last relative change)."""
    params = params or table1_params()
    N = start
    prev = natural_frequencies(params, modes=N, count=5)
    while True:
        N2 = 2 * N
        cur = natural_frequencies(params, modes=N2, count=5)
        change = float(np.max(np.abs(cur.frequency_hz - prev.frequency_hz) / cur.frequency_hz))
        if change < tol or N2 >= max_modes:
            return cur, N2, change
        N, prev = N2, cur


def check_table1(
    tol_ms: float = TABLE1_TOL_MULTIPLE_SCALES, tol_fea: float = TABLE1_TOL_FEA
) -> Check:
    modal, N, change = converged_table1()
    hz = modal.frequency_hz[:5]
    ms = np.array(TABLE1_PAPER["multiple_scales"])
    fea = np.array(TABLE1_PAPER["fea"])
    df = pd.DataFrame(
        {
            "mode": np.arange(1, 6),
            "computed_hz": hz,
            "present_hz": TABLE1_PAPER["present"],
            "multiple_scales_hz": ms,
            "fea_hz": fea,
            "rel_error_multiple_scales": (hz - ms) / ms,
            "rel_error_fea": (hz - fea) / fea,
        }
    )
    worst_ms = float(np.max(np.abs(df["rel_error_multiple_scales"])))
    worst_fea = float(np.max(np.abs(df["rel_error_fea"])))
    passed = worst_ms <= tol_ms and worst_fea <= tol_fea
    return Check(
        "Table 1 natural frequencies",
        passed,
        max(worst_ms / tol_ms, worst_fea / tol_fea),
        1.0,
        f"N={N} beam modes (last doubling changed them by {change:.1e}); worst |error| "
        f"{worst_ms:.3%} vs Multiple scales (limit {tol_ms:.1%}), {worst_fea:.3%} vs FEA "
        f"(limit {tol_fea:.1%})",
        data=df,
        extra={"beam_modes": N},
    )


@dataclass(frozen=True)
class OrbitAt:
    """The stable orbit found at one omega_s: ``point`` and ``family``, or None with
    ``reason`` saying why not (status ``found`` or ``no_stable_orbit``)."""

    status: str
    point: OrbitPoint | None = None
    family: str | None = None
    reason: str = ""


def orbit_at(params: ModelParams, omega_s: float,
             settings: SolverSettings | None = None) -> OrbitAt:
    """The continuation's stable orbit at omega_s (lock-in family first): the default
    families are traced and their orbits at omega_s corrected there."""
    from conductor_cli.engine.families import compute_families, orbits_at

    settings = settings or SolverSettings()
    branches = compute_families(Case(params, (300.0, 450.0), settings))
    problem = PeriodicOrbitProblem(ConductorModel(params), settings, omega_ref=356.0)
    ordered = sorted(branches, key=lambda b: b.family != "lock-in")
    for b, point in orbits_at(problem, ordered, omega_s):
        if point.floquet.stable:  # the corrected orbit itself, not its neighbour
            return OrbitAt("found", point, b.family)
    return OrbitAt("no_stable_orbit", reason=f"no stable periodic orbit at omega_s="
                   f"{omega_s:g} (stable lock-in points lie in [300, 424.9], e.g. 390)")


def _steady_period(model: ConductorModel, x0: np.ndarray, omega_s: float,
                   t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(w_j, w_j') over one period from the time integration's final state, which sits at an
    upward zero crossing of w_j (DOP853, rtol 1e-12)."""
    from scipy.integrate import solve_ivp

    from conductor_cli.engine.time_integration import time_rhs

    sol = solve_ivp(time_rhs(model, omega_s), (0.0, float(t[-1])), x0,
                    method="DOP853", rtol=1e-12, atol=1e-14, t_eval=t)
    j, jd = model.lock_in_index, model.d + model.lock_in_index
    return sol.y[j], sol.y[jd]


def _orbit_from_zero_crossing(point: OrbitPoint, j: int, jd: int,
                              t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(w_j, w_j') of the continuation orbit at times ``t`` after its own upward zero
    crossing of w_j (located by brentq to 1e-15 of the period)."""
    from scipy.optimize import brentq

    T = point.period
    grid = np.linspace(0.0, T, 257)
    vals = point.states(grid)[j]
    k = int(np.nonzero((vals[:-1] < 0) & (vals[1:] >= 0))[0][0])
    t0 = brentq(lambda time: float(point.states([time])[j, 0]), grid[k], grid[k + 1],
                xtol=1e-15 * T)
    X = point.states(t0 + t)
    return X[j], X[jd]


def check_phase_portrait(
    omega_s: float = 390.0, quick: bool = False, tol: float = PHASE_PORTRAIT_TOL, samples: int = 400
) -> Check:
    """Continuation orbit vs time integration at omega_s (default parameters).

    ``quick`` starts the integration from the orbit perturbed by 1% instead of from the
    trivial state plus q = 0.01 (same check, shorter transient)."""
    from conductor_cli.engine.time_integration import (
        default_initial_state,
        simulate_to_steady_state,
    )

    params = ModelParams()
    model = ConductorModel(params)
    found = orbit_at(params, omega_s)
    if found.point is None:
        return Check(f"Fig. 2 phase portrait at omega_s={omega_s:g}", False, float("inf"), tol,
                     found.reason)
    point, family = found.point, found.family
    j, jd = model.lock_in_index, model.d + model.lock_in_index
    if quick:
        x0 = 1.01 * point.states([0.0])[:, 0]
    else:
        x0 = default_initial_state(params)
    steady = simulate_to_steady_state(
        params, omega_s, x0=x0, tol=1e-10, max_time=400.0, keep_periods=0
    )
    T_ti = steady.period
    t = np.linspace(0.0, T_ti, samples + 1)
    w_ti, wd_ti = _steady_period(model, steady.final_state, omega_s, t)
    w_c, wd_c = _orbit_from_zero_crossing(point, j, jd, t * (point.period / T_ti))
    T = point.period
    amp = point.observables.amplitude
    dev_w = float(np.max(np.abs(w_c - w_ti)) / amp)
    dev_wd = float(np.max(np.abs(wd_c - wd_ti)) / (amp * point.omega))
    dev = max(dev_w, dev_wd)
    df = pd.DataFrame(
        {
            "t": t,
            "w_continuation": w_c,
            "dw_continuation": wd_c,
            "w_time_integration": w_ti,
            "dw_time_integration": wd_ti,
        }
    )
    period_error = abs(T_ti - T) / T
    passed = steady.converged and dev < tol and period_error < PERIOD_TOL
    return Check(
        f"Fig. 2 phase portrait at omega_s={omega_s:g}",
        passed,
        dev,
        tol,
        f"{family} orbit, amplitude {amp:.8g} (continuation) vs {steady.amplitude:.8g} (time "
        f"integration, {steady.status}, t_final={steady.t_final:.4g}); period rel. diff "
        f"{period_error:.1e} (limit {PERIOD_TOL:g}); max deviation / amplitude: w {dev_w:.1e}, "
        f"w' {dev_wd:.1e}",
        data=df,
        extra={"point": point, "steady": steady, "family": family},
    )


def check_floquet(
    point: OrbitPoint, params: ModelParams | None = None, tol: float = FLOQUET_TOL
) -> Check:
    """Magnus multipliers of ``point`` against the variational equations on the shooting orbit."""
    params = params or ModelParams()
    model = ConductorModel(params)
    shot = shoot_periodic_orbit(model, point.states([0.0])[:, 0], point.period, point.omega_s)
    if not shot.converged:
        return Check("Floquet multipliers", False, np.inf, tol, f"shooting failed: {shot.message}")
    reference = list(
        floquet_from_monodromy(
            monodromy_by_variational_equations(model, shot.x0, shot.period, point.omega_s)
        ).multipliers
    )
    worst = 0.0
    for mu in point.floquet.multipliers:
        k = int(np.argmin([abs(mu - r) for r in reference]))
        worst = max(worst, abs(mu - reference.pop(k)))
    return Check(
        "Floquet multipliers (Magnus vs variational equations)",
        worst < tol,
        worst,
        tol,
        f"max |mu_magnus - mu_variational| = {worst:.1e}; floquet_max "
        f"{point.floquet.floquet_max:.6f}; trivial multiplier error "
        f"{point.floquet.trivial_multiplier_error:.1e}",
    )


def check_jacobian(tol: float = JACOBIAN_TOL, seed: int = 0) -> Check:
    """Analytic Jacobian against complex-step derivatives Im f(x + i h e_k)/h (h = 1e-30:
    no subtractive cancellation, exact to rounding), entry by entry, for the default and a
    3-mode, 2-damper model: each entry's error relative to its own size, floored at 1e-12 of
    its row's largest entry, so a wrong small coupling term is caught, not hidden behind the
    omega_s^2 entries."""
    worst = 0.0
    rng = np.random.default_rng(seed)
    for params in (
        ModelParams(),
        ModelParams.from_dict(
            beam_modes=3, lock_in_mode=2, dampers=[{"xi_s": 0.05}, {"xi_s": 0.93}]
        ),
    ):
        model = ConductorModel(params)
        for _ in range(3):
            x = rng.normal(size=model.n_states)
            J = model.jacobian(x, 390.0)
            h = 1e-30
            cs = np.empty_like(J)
            for k in range(model.n_states):
                xc = x.astype(complex)
                xc[k] += 1j * h
                cs[:, k] = model.rhs(xc, 390.0).imag / h
            floor = 1e-12 * np.max(np.abs(J), axis=1, keepdims=True)
            err = np.abs(J - cs) / np.maximum(np.abs(J), np.maximum(floor, 1e-300))
            worst = max(worst, float(np.max(err)))
    return Check(
        "Jacobian (analytic vs complex step)",
        worst < tol,
        worst,
        tol,
        f"max entry-wise relative error {worst:.1e} over 6 random states, 2 models",
    )


def run_validation(omega_s: float = 390.0, quick: bool = False) -> list[Check]:
    """All checks, in the order of the paper's validation section."""
    table = check_table1()
    portrait = check_phase_portrait(omega_s, quick=quick)
    if "point" in portrait.extra:
        floquet = check_floquet(portrait.extra["point"])
    else:
        floquet = Check("Floquet multipliers (Magnus vs variational equations)", False,
                        float("inf"), FLOQUET_TOL, "no orbit to check: " + portrait.detail)
    return [table, portrait, floquet, check_jacobian()]


def cross_check_point(case: Case, omega_s: float) -> pd.DataFrame:
    """Every continuation orbit at ``omega_s`` beside the same orbit found by shooting.

    The families of ``case`` are traced over its omega_s range; on every branch segment that
    brackets omega_s the nearer orbit is corrected there (harmonic balance) and then, independently,
    by single shooting with the variational equations. One row per orbit: family, amplitude,
    period and largest non-trivial multiplier modulus by both methods, and their differences.
    """
    from conductor_cli.engine.families import compute_families, orbits_at

    model = ConductorModel(case.params)
    problem = PeriodicOrbitProblem(model, case.settings, omega_ref=356.0)
    rows = []
    branches = compute_families(case)
    for b, p in orbits_at(problem, branches, omega_s):
        shot = shoot_periodic_orbit(model, p.states([0.0])[:, 0], p.period, omega_s)
        row = {
            "family": b.family,
            "branch": b.branch_id,
            "amplitude_hb": p.observables.amplitude,
            "period_hb": p.period,
            "floquet_max_hb": p.floquet.floquet_max,
            "stable_hb": p.floquet.stable,
            "shooting": shot.message,
        }
        if shot.converged:
            from scipy.integrate import solve_ivp

            from conductor_cli.engine.time_integration import time_rhs

            t = np.linspace(0.0, shot.period, 4001)
            sol = solve_ivp(time_rhs(model, omega_s), (0.0, shot.period),
                            shot.x0, method="DOP853", rtol=1e-12, atol=1e-14, t_eval=t)
            amp = float(np.max(np.abs(sol.y[model.lock_in_index])))
            row.update({
                "amplitude_shooting": amp,
                "period_shooting": shot.period,
                "floquet_max_shooting": shot.floquet.floquet_max,
                "amplitude_rel_diff": abs(amp - row["amplitude_hb"]) / row["amplitude_hb"],
                "period_rel_diff": abs(shot.period - p.period) / p.period,
            })
        rows.append(row)
    return pd.DataFrame(rows)
