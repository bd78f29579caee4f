"""Checks of switched branches (engine/branch_switching.py) against independent methods.

* :func:`shooting_check`: the harmonic-balance orbit, taken as the guess of Newton shooting
  on x(T) = x(0) (adaptive Runge-Kutta, engine/shooting.py), converges to an orbit with the
  same period and lock-in amplitude to ``tol`` relative: the orbit satisfies the
  periodic-orbit equations of the ODEs, not only their Galerkin projection.
* :func:`time_integration_check`: the ODEs integrated (DOP853, rtol 1e-11) from the orbit's
  state over ``periods`` periods: the lock-in amplitude and every damper's stroke over the
  last period equal the orbit's to ``tol`` relative. Meant for stable orbits (an unstable
  orbit drifts away and fails it); it also confirms the stable verdict.

Amplitudes over a period of a trajectory are computed as for the orbits: the period is
resampled at 16 H' points (H' = 4 H harmonics), Fourier-transformed and maximised by
``harmonic_balance.trig_max_abs`` (Newton on the derivative, accurate to rounding).
Each returns a :class:`~conductor_cli.checks.validation.Check`; a failure is a result.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from conductor_cli.checks.validation import Check
from conductor_cli.engine.harmonic_balance import projection_matrix, trig_max_abs
from conductor_cli.engine.problem import OrbitPoint, PeriodicOrbitProblem
from conductor_cli.engine.shooting import shoot_periodic_orbit
from conductor_cli.engine.time_integration import time_rhs


def _period_amplitudes(problem: PeriodicOrbitProblem, x0: np.ndarray, period: float,
                       omega_s: float, t0: float = 0.0) -> np.ndarray:
    """[max_t |w_j|, strokes max_t |v_p - w(xi_p)| per damper] over [t0, t0 + period] of the
    trajectory from x0 at t0 (module docs)."""
    model = problem.model
    H = 4 * problem.hb.harmonics
    ns = 16 * H
    times = t0 + period * np.arange(ns) / ns
    sol = solve_ivp(time_rhs(model, omega_s), (t0, t0 + period), x0,
                    method="DOP853", rtol=1e-12, atol=1e-14, t_eval=times)
    C = sol.y @ projection_matrix(H, ns).T
    amp = trig_max_abs(C[model.lock_in_index], H)
    strokes = np.atleast_1d(trig_max_abs(C[model.iv] - model.S @ C[model.iw], H))
    return np.concatenate([[amp], strokes])


def _orbit_amplitudes(point: OrbitPoint) -> np.ndarray:
    ob = point.observables
    return np.array([ob.amplitude, *ob.damper_amplitudes])


def shooting_check(problem: PeriodicOrbitProblem, point: OrbitPoint,
                   tol: float = 1e-5) -> Check:
    """Shooting from the orbit (module docs); value = the largest relative difference of
    period, amplitude and strokes."""
    x0 = point.states(np.array([0.0]))[:, 0]
    res = shoot_periodic_orbit(problem.model, x0, point.period, point.omega_s)
    if not res.converged:
        return Check("shooting", False, np.inf, tol, f"shooting did not converge: "
                     f"{res.message} (residual {res.residual:.3g})")
    got = _period_amplitudes(problem, res.x0, res.period, point.omega_s)
    want = _orbit_amplitudes(point)
    errors = np.concatenate([[abs(res.period / point.period - 1.0)],
                             np.abs(got - want) / np.maximum(np.abs(want), 1e-300)])
    worst = float(np.max(errors))
    return Check("shooting", worst <= tol, worst, tol,
                 f"omega_s={point.omega_s:.10g}: period {res.period:.12g} vs "
                 f"{point.period:.12g}, amplitude {got[0]:.10g} vs {want[0]:.10g}; shooting "
                 f"stable={res.floquet.stable} (|mu|max {res.floquet.floquet_max:.6f})",
                 extra={"errors": errors.tolist(), "shooting_stable": res.floquet.stable})


def time_integration_check(problem: PeriodicOrbitProblem, point: OrbitPoint,
                           periods: int = 30, tol: float = 1e-5,
                           perturbation: float = 0.0) -> Check:
    """The ODEs integrated from the orbit over ``periods`` periods (module docs); with
    ``perturbation`` = eps > 0 the start is x_i(0) + eps s_i max_t |x_i(t)| with signs s_i
    alternating +1, -1 over the states (for a stable orbit the trajectory returns)."""
    model, T = problem.model, point.period
    x0 = point.states(np.array([0.0]))[:, 0]
    scale = np.max(np.abs(point.states(T * np.arange(64) / 64)), axis=1)
    signs = np.where(np.arange(x0.size) % 2 == 0, 1.0, -1.0)
    x0 = x0 + perturbation * signs * scale
    t_end = (periods - 1) * T
    sol = solve_ivp(time_rhs(model, point.omega_s), (0.0, t_end), x0,
                    method="DOP853", rtol=1e-11, atol=1e-13)
    got = _period_amplitudes(problem, sol.y[:, -1], T, point.omega_s, t0=t_end)
    want = _orbit_amplitudes(point)
    errors = np.abs(got - want) / np.maximum(np.abs(want), 1e-300)
    worst = float(np.max(errors))
    return Check("time_integration", worst <= tol, worst, tol,
                 f"omega_s={point.omega_s:.10g}: after {periods} periods amplitude "
                 f"{got[0]:.10g} vs {want[0]:.10g}, strokes "
                 + ", ".join(f"{g:.8g}" for g in got[1:]),
                 extra={"errors": errors.tolist()})
