"""Time integration of the Galerkin model and a steady-state (limit-cycle) detector.

``simulate`` integrates x' = f(x; omega_s) with :func:`scipy.integrate.solve_ivp` and returns
all states as a DataFrame. ``simulate_to_steady_state`` integrates cycle by cycle until the
periodic response has settled and reports amplitude and period to high precision; it is the
independent cross-check of the continuation (harmonic balance) results.

Time is nondimensional (tau = t/time_scale). Columns of the trajectory DataFrames::

    t, w1..wN, v1..vn, q, dw1..dwN, dv1..dvn, dq

(``d`` = derivative with respect to tau).

Cycles are delimited by upward zero crossings of the lock-in modal coordinate w_j, located by
Brent's method on the integrator's dense output; the amplitude of a cycle is max |w_j| over
it, taken at the roots of w_j' (again by Brent's method on the dense output), so both are as
accurate as the integration itself (relative ~1e-10 at rtol = 1e-11).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from conductor_cli.model.equations import ConductorModel
from conductor_cli.model.params import ModelParams, ParameterError

IMPLICIT_METHODS = ("Radau", "BDF", "LSODA")
STEADY_STATUSES = {
    "converged": "amplitude and period settled to the tolerance",
    "max_time": "amplitude or period still changing at max_time",
    "no_oscillation": "too few upward zero crossings of w_j (no sustained oscillation)",
    "integration_failed": "the integrator stopped with an error",
}


def state_columns(params: ModelParams) -> list[str]:
    """Names of the state components: w1..wN, v1..vn, q, dw1..dwN, dv1..dvn, dq."""
    pos = [f"w{i}" for i in params.mode_numbers]
    pos += [f"wr{r}" for r in range(1, params.n_residual_modes + 1)]
    pos += [f"v{p}" for p in range(1, params.n_dampers + 1)]
    pos += ["q"]
    return pos + ["d" + c for c in pos]


def default_initial_state(params: ModelParams, q0: float = 0.01) -> np.ndarray:
    """A small perturbation of the (unstable) trivial state: q = q0, everything else zero."""
    x0 = np.zeros(params.n_states)
    x0[params.n_beam_modes + params.n_dampers] = q0
    return x0


def _check_common(params: ModelParams, omega_s: float, x0) -> np.ndarray:
    """Validated initial state; ParameterError naming omega_s or x0 when invalid."""
    if not isinstance(params, ModelParams):
        raise TypeError("params must be a ModelParams")
    if not (isinstance(omega_s, (int, float)) and math.isfinite(omega_s) and omega_s > 0):
        raise ParameterError("omega_s", f"must be a finite number > 0, got {omega_s!r}")
    if x0 is None:
        return default_initial_state(params)
    x0 = np.asarray(x0, dtype=float).reshape(-1)
    if x0.shape != (params.n_states,):
        raise ParameterError(
            "x0", f"must have {params.n_states} entries ({', '.join(state_columns(params))}), "
            f"got {x0.size}")
    if not np.all(np.isfinite(x0)):
        raise ParameterError("x0", "must be finite")
    return x0


def time_rhs(model: ConductorModel, omega_s: float):
    """(t, x) -> f(x; omega_s) for solve_ivp: :meth:`ConductorModel.rhs_function`, the
    right-hand side to rounding, its linear part one matrix evaluated once."""
    f = model.rhs_function(omega_s)
    return lambda _t, x: f(x)


def _ivp_kwargs(model: ConductorModel, omega_s: float, method: str) -> dict:
    kw: dict = {"method": method}
    if method in IMPLICIT_METHODS:
        kw["jac"] = lambda t, x: model.jacobian(x, omega_s)
    return kw


def trajectory_frame(params: ModelParams, t: np.ndarray, x: np.ndarray) -> pd.DataFrame:
    """DataFrame with column ``t`` and the state columns from states x of shape (2d, m)."""
    data = {"t": np.asarray(t)}
    for name, row in zip(state_columns(params), np.asarray(x), strict=True):
        data[name] = row
    return pd.DataFrame(data)


def simulate(
    params: ModelParams,
    omega_s: float,
    t_end: float,
    x0: np.ndarray | None = None,
    method: str = "DOP853",
    rtol: float = 1e-10,
    atol: float = 1e-12,
    t_eval: np.ndarray | None = None,
    samples_per_period: int = 40,
    max_step: float = np.inf,
) -> pd.DataFrame:
    """Integrate from ``x0`` (default :func:`default_initial_state`) over [0, t_end].

    Output times: ``t_eval`` if given, else a uniform grid with ``samples_per_period`` points
    per nominal shedding period 2*pi/omega_s. ``method`` is any solve_ivp method; the implicit
    ones (Radau, BDF, LSODA) get the analytic Jacobian. Raises RuntimeError if the integrator
    fails, ParameterError on invalid omega_s, t_end or x0. ``df.attrs`` holds omega_s, method,
    rtol, atol, nfev, njev and status message.
    """
    x0 = _check_common(params, omega_s, x0)
    if not (isinstance(t_end, (int, float)) and math.isfinite(t_end) and t_end > 0):
        raise ParameterError("t_end", f"must be a finite number > 0, got {t_end!r}")
    model = ConductorModel(params)
    if t_eval is None:
        dt = 2.0 * np.pi / omega_s / max(int(samples_per_period), 2)
        n_out = int(math.ceil(t_end / dt)) + 1
        t_eval = np.linspace(0.0, t_end, n_out)
    sol = solve_ivp(
        time_rhs(model, omega_s),
        (0.0, float(t_end)),
        x0,
        t_eval=t_eval,
        rtol=rtol,
        atol=atol,
        max_step=max_step,
        **_ivp_kwargs(model, omega_s, method),
    )
    if not sol.success:
        raise RuntimeError(f"integration failed at t={sol.t[-1] if sol.t.size else 0}: "
                           f"{sol.message}")
    df = trajectory_frame(params, sol.t, sol.y)
    df.attrs.update(
        omega_s=float(omega_s), method=method, rtol=rtol, atol=atol,
        nfev=int(sol.nfev), njev=int(sol.njev), message=str(sol.message),
    )
    return df


@dataclass
class SteadyState:
    """Outcome of :func:`simulate_to_steady_state` (it never raises on non-convergence).

    status           one of STEADY_STATUSES ('converged', 'max_time', 'no_oscillation',
                     'integration_failed')
    reason           human-readable explanation
    amplitude        max |w_j| over the last complete cycle (nan if none)
    period           length of the last complete cycle (nondimensional; nan if none)
    omega            2*pi/period
    amplitude_error  estimated remaining relative change of the amplitude (geometric
                     extrapolation of the cycle-to-cycle changes)
    period_error     same for the period
    final_state      state at the last upward zero crossing of w_j (w_j = 0, w_j' > 0)
    t_final          time of that crossing
    cycles           per-cycle DataFrame: t_start, period, amplitude
    trajectory       the ``keep_periods`` periods following final_state, integrated afresh
                     (columns t (starting at 0), w1.., see module doc)
    """

    status: str
    reason: str
    amplitude: float
    period: float
    omega: float
    amplitude_error: float
    period_error: float
    final_state: np.ndarray
    t_final: float
    cycles: pd.DataFrame
    trajectory: pd.DataFrame | None = None
    omega_s: float = float("nan")
    info: dict = field(default_factory=dict)

    @property
    def converged(self) -> bool:
        return self.status == "converged"


def _roots_on(sol, comp: int, grid: np.ndarray, upward_only: bool) -> np.ndarray:
    """Roots of component ``comp`` of the dense output within the grid (sign changes)."""
    vals = sol(grid)[comp]
    s0, s1 = vals[:-1], vals[1:]
    if upward_only:
        idx = np.nonzero((s0 < 0.0) & (s1 >= 0.0))[0]
    else:
        idx = np.nonzero(((s0 < 0.0) & (s1 >= 0.0)) | ((s0 > 0.0) & (s1 <= 0.0)))[0]
    roots = []
    for i in idx:
        a, b = grid[i], grid[i + 1]
        if vals[i + 1] == 0.0:
            roots.append(b)
            continue
        roots.append(brentq(lambda t: sol(t)[comp], a, b, xtol=1e-14, rtol=1e-15, maxiter=200))
    return np.asarray(roots)


def _remaining_change(values: list[float], window: int, noise: float) -> float:
    """Estimated remaining relative change of a geometrically settling sequence.

    Uses the changes over the last two blocks of ``window`` cycles: D1 = x[-1-w] - x[-1-2w],
    D2 = x[-1] - x[-1-w]; with R = D2/D1 the tail is |D2| R/(1-R) (if 0 <= R < 1). When R is
    not in [0, 1) the sequence is not (yet) settling geometrically and |D2| is used alone if it
    is below ``noise`` (the integration's noise level), else the result is inf.
    """
    if len(values) < 2 * window + 1:
        return math.inf
    x = np.asarray(values)
    scale = max(abs(x[-1]), 1e-300)
    d1 = (x[-1 - window] - x[-1 - 2 * window]) / scale
    d2 = (x[-1] - x[-1 - window]) / scale
    ratio = d2 / d1 if d1 != 0.0 else math.inf
    if 0.0 <= ratio < 1.0:
        return abs(d2) * max(ratio / (1.0 - ratio), 1.0)
    # not settling geometrically: accept only changes at the round-off level
    return abs(d2) if abs(d2) <= noise else math.inf


@dataclass
class _CycleTracker:
    """Cycles of w_j found so far: upward zero crossings, extrema, per-cycle period and
    amplitude, and the last integrator mesh states before the crossings."""

    j: int
    jd: int
    crossings: list = field(default_factory=list)
    crossing_states: list = field(default_factory=list)
    extrema_t: list = field(default_factory=list)
    extrema_a: list = field(default_factory=list)
    periods: list = field(default_factory=list)
    amplitudes: list = field(default_factory=list)
    starts: list = field(default_factory=list)

    def add_extrema(self, dense, grid) -> None:
        for te in _roots_on(dense, self.jd, grid, upward_only=False):
            self.extrema_t.append(te)
            self.extrema_a.append(abs(dense(te)[self.j]))

    def add_crossing(self, tc: float, ts: np.ndarray, ys: np.ndarray) -> None:
        """Close the cycle ending at the upward crossing tc (amplitude: the largest extremum
        inside it) and keep the mesh state before tc."""
        if self.crossings:
            ta = self.crossings[-1]
            ea = np.asarray(self.extrema_t)
            sel = (ea > ta) & (ea < tc)
            amp = max(np.asarray(self.extrema_a)[sel]) if np.any(sel) else 0.0
            self.periods.append(tc - ta)
            self.amplitudes.append(amp)
            self.starts.append(ta)
            keep = ea >= tc  # keep the extrema lists short
            self.extrema_t[:] = list(ea[keep])
            self.extrema_a[:] = list(np.asarray(self.extrema_a)[keep])
        self.crossings.append(tc)
        # the state at the crossing, integrated to tc from the last mesh point before it:
        # the dense-output interpolant is less accurate than the steps and its error
        # would seed slow transients in a restart from final_state
        m = max(int(np.searchsorted(ts, tc)) - 1, 0)
        self.crossing_states.append((ts[m], ys[:, m]))
        if len(self.crossings) > 3:
            self.crossings.pop(0)
            self.crossing_states.pop(0)


def _evaluation_grid(ts: np.ndarray, nominal: float, samples_per_period: int) -> np.ndarray:
    """Every integrator step subdivided, at least samples_per_period points per period."""
    sub = max(2, int(math.ceil(np.max(np.diff(ts)) / (nominal / samples_per_period))) + 1)
    frac = np.arange(sub) / sub
    return np.append((ts[:-1, None] + np.diff(ts)[:, None] * frac[None, :]).ravel(), ts[-1])


def _max_time_outcome(cyc: _CycleTracker, j: int, max_time: float, window: int,
                      noise: float, tol: float):
    """(status, reason, amplitude error, period error) when max_time was reached."""
    amp_err = per_err = math.inf
    if len(cyc.periods) < 2 * window + 1:
        status = "no_oscillation" if len(cyc.periods) < 2 else "max_time"
        reason = (f"only {len(cyc.periods)} complete cycles of w{j + 1} by t={max_time:g}"
                  + ("" if status == "no_oscillation" else
                     f"; need {2 * window + 1} to judge convergence"))
        return status, reason, amp_err, per_err
    amp_err = _remaining_change(cyc.amplitudes, window, noise)
    per_err = _remaining_change(cyc.periods, window, noise)
    reason = (f"at t={max_time:g} after {len(cyc.periods)} cycles: remaining relative "
              f"change amplitude {amp_err:.2g}, period {per_err:.2g} (tol {tol:g}); "
              "the transient may be slow (near a fold) or the response not periodic")
    return "max_time", reason, amp_err, per_err


def simulate_to_steady_state(
    params: ModelParams,
    omega_s: float,
    x0: np.ndarray | None = None,
    rtol: float = 1e-11,
    atol: float = 1e-13,
    max_time: float = 200.0,
    tol: float = 1e-9,
    window: int = 10,
    chunk_periods: int = 50,
    keep_periods: int = 4,
    samples_per_period: int = 64,
    method: str = "DOP853",
    min_time: float = 0.0,
) -> SteadyState:
    """Integrate cycle by cycle until amplitude and period of w_j settle.

    A cycle runs from one upward zero crossing of the lock-in coordinate w_j to the next.
    Converged when the estimated remaining relative change (see :func:`_remaining_change`, on
    blocks of ``window`` cycles) of both amplitude and period is below ``tol``, and at least
    ``min_time`` has elapsed. Never raises for non-convergence: see :class:`SteadyState`.
    """
    x0 = _check_common(params, omega_s, x0)
    model = ConductorModel(params)
    nominal = 2.0 * np.pi / omega_s
    noise = 10.0 * rtol
    ivp_kw = _ivp_kwargs(model, omega_s, method)
    cyc = _CycleTracker(model.j, model.d + model.j)
    t0, x = 0.0, x0.copy()
    status, reason = "max_time", ""
    amp_err = per_err = math.inf
    nfev = 0
    while t0 < max_time and status == "max_time":
        t1 = min(t0 + chunk_periods * nominal, max_time)
        sol = solve_ivp(time_rhs(model, omega_s), (t0, t1), x, rtol=rtol, atol=atol,
                        dense_output=True, **ivp_kw)
        nfev += int(sol.nfev)
        if not sol.success:
            status, reason = "integration_failed", f"at t={sol.t[-1]:.6g}: {sol.message}"
            break
        grid = _evaluation_grid(sol.t, nominal, samples_per_period)
        up = _roots_on(sol.sol, model.j, grid, upward_only=True)
        cyc.add_extrema(sol.sol, grid)
        for tc in up:
            cyc.add_crossing(tc, sol.t, sol.y)
            if len(cyc.periods) >= 2 * window + 1 and tc >= min_time:
                amp_err = _remaining_change(cyc.amplitudes, window, noise)
                per_err = _remaining_change(cyc.periods, window, noise)
                if amp_err < tol and per_err < tol:
                    status = "converged"
                    reason = (f"after {len(cyc.periods)} cycles: remaining relative change "
                              f"amplitude {amp_err:.2g}, period {per_err:.2g} < {tol:g}")
                    break
        t0, x = t1, sol.y[:, -1]
    if status == "max_time":
        status, reason, amp_err, per_err = _max_time_outcome(cyc, model.j, max_time, window,
                                                             noise, tol)
    return _steady_result(model, params, omega_s, cyc, status, reason, (amp_err, per_err),
                          (x, t0), keep_periods, samples_per_period,
                          {"nfev": nfev, "rtol": rtol, "atol": atol, "method": method,
                           "tol": tol, "window": window}, ivp_kw)


def _steady_result(model, params, omega_s, cyc: _CycleTracker, status, reason, errors,
                   last, keep_periods, samples_per_period, info, ivp_kw) -> SteadyState:
    """The SteadyState: the state at the last crossing (integrated from the mesh point
    before it), the last cycle's amplitude and period, and ``keep_periods`` periods
    integrated afresh from that state."""
    rtol, atol = info["rtol"], info["atol"]
    if cyc.crossing_states:
        t_final = cyc.crossings[-1]
        t_mesh, final_state = cyc.crossing_states[-1]
        if t_final > t_mesh:
            fsol = solve_ivp(time_rhs(model, omega_s), (t_mesh, t_final),
                             final_state, rtol=rtol, atol=atol, **ivp_kw)
            final_state = fsol.y[:, -1]
    else:
        final_state, t_final = np.asarray(last[0], dtype=float), float(last[1])
    amplitude = cyc.amplitudes[-1] if cyc.amplitudes else float("nan")
    period = cyc.periods[-1] if cyc.periods else float("nan")
    trajectory = None
    if status != "integration_failed" and math.isfinite(period) and keep_periods > 0:
        tt = np.linspace(0.0, keep_periods * period, keep_periods * samples_per_period + 1)
        tsol = solve_ivp(time_rhs(model, omega_s), (0.0, tt[-1]), final_state,
                         t_eval=tt, rtol=rtol, atol=atol, **ivp_kw)
        if tsol.success:
            trajectory = trajectory_frame(params, tsol.t, tsol.y)
    cycles = pd.DataFrame({"t_start": cyc.starts, "period": cyc.periods,
                           "amplitude": cyc.amplitudes})
    return SteadyState(
        status=status, reason=reason, amplitude=float(amplitude), period=float(period),
        omega=2.0 * np.pi / period if math.isfinite(period) else float("nan"),
        amplitude_error=float(errors[0]), period_error=float(errors[1]),
        final_state=np.asarray(final_state, dtype=float), t_final=float(t_final),
        cycles=cycles, trajectory=trajectory, omega_s=float(omega_s), info=info,
    )


__all__ = [
    "time_rhs",
    "STEADY_STATUSES",
    "SteadyState",
    "default_initial_state",
    "simulate",
    "simulate_to_steady_state",
    "state_columns",
    "trajectory_frame",
]
