"""Pseudo-arclength continuation of periodic orbits in the shedding frequency omega_s.

:func:`continue_periodic_orbits` is a generator: it yields :class:`OrbitPoint` objects in
continuation order (events located between two regular points are yielded in between) and
never prints or writes. Its return value (``StopIteration.value``) is a :class:`StepperEnd`
``(status, reason, hopf)`` with ``status`` a :class:`BranchStatus`.

Each step (u = [z, omega_s], t the unit tangent in the weighted norm):

1. predictor u_pred = u + ds t,
2. Newton corrector on [F(u); t^T W^2 (u - u_pred)] = 0 (``PeriodicOrbitProblem``),
3. step control: grow by 1.5 after at most 3 iterations, shrink by 0.6 after 5 or more;
   reject and halve when Newton fails or the tangent turns by more than
   ``max_turn_degrees``; below ``step_min`` the branch ends with status ``step_min``,
4. multipliers at the new point and the events of :mod:`conductor_cli.engine.events`
   located between it and the previous point.

Range and search window. Only orbits with omega_s in the range [lo, hi] are yielded. A start
outside the range (a Hopf point beyond its edges) is traced within ``search_range`` without
yielding until the branch enters the range; the entry is a located point at the range edge
(the orbit corrected at omega_s = edge), the events of the entering segment that lie in the
range are kept. The branch ends where it leaves the range (the crossing corrected exactly
and kept: ``range_end``), or with ``outside_range`` when it leaves the search window (or
returns to zero amplitude, or closes) before it met the range.
"""

from __future__ import annotations

import time
from collections.abc import Generator
from dataclasses import dataclass, replace
from enum import StrEnum
from typing import NamedTuple

import numpy as np

from conductor_cli.engine.events import HOPF_END, located_events
from conductor_cli.engine.hopf import HopfPoint, refine_hopf
from conductor_cli.engine.problem import NewtonResult, OrbitPoint, PeriodicOrbitProblem
from conductor_cli.engine.progress import Progress, ProgressEvent


class BranchStatus(StrEnum):
    """Why a branch ended."""

    RANGE_END = "range_end"
    HOPF_END = "hopf_end"
    MAX_POINTS = "max_points"
    STEP_MIN = "step_min"
    END_FAILED = "end_failed"
    LOOP_CLOSED = "loop_closed"
    OUTSIDE_RANGE = "outside_range"

    @property
    def description(self) -> str:
        return BRANCH_STATUS_DESCRIPTIONS[self]

    @property
    def abnormal(self) -> bool:
        """An end that leaves the family possibly incomplete in the range."""
        return self in (BranchStatus.MAX_POINTS, BranchStatus.STEP_MIN,
                        BranchStatus.END_FAILED)


BRANCH_STATUS_DESCRIPTIONS = {
    BranchStatus.RANGE_END: "reached an end of the omega_s range",
    BranchStatus.HOPF_END: "amplitude returned to zero at a Hopf point",
    BranchStatus.MAX_POINTS: "reached the maximum point count",
    BranchStatus.STEP_MIN: "corrector failed with the step at its minimum",
    BranchStatus.END_FAILED: "the orbit at a range end did not converge",
    BranchStatus.LOOP_CLOSED: "the branch closed on itself (isola)",
    BranchStatus.OUTSIDE_RANGE: "the branch never met the omega_s range",
}


class StepperEnd(NamedTuple):
    """Return value of :func:`continue_periodic_orbits`; ``hopf`` is the Hopf point of a
    ``hopf_end`` (None otherwise or when none was found)."""

    status: BranchStatus
    reason: str
    hopf: HopfPoint | None = None


@dataclass(frozen=True)
class ProgressReporter:
    """Sends a :class:`ProgressEvent` per yielded point: ``offset`` points already counted
    (e.g. a prepended Hopf row), elapsed time from ``job_start`` (``time.perf_counter()``)."""

    progress: Progress | None = None
    branch_id: int = 0
    job_start: float = 0.0
    offset: int = 0

    def __call__(self, yielded: int, omega_s: float) -> None:
        if self.progress is not None:
            self.progress(ProgressEvent(self.branch_id, self.offset + yielded, omega_s,
                                        time.perf_counter() - self.job_start))


@dataclass(frozen=True)
class _Step:
    result: NewtonResult
    ds: float
    rejected: bool


def predictor_guess(problem: PeriodicOrbitProblem, u: np.ndarray, t: np.ndarray,
                    before: tuple[np.ndarray, ...], ds: float) -> np.ndarray:
    """The corrector's first iterate on the step's hyperplane t^T W^2 (v - u) = ds: the
    polynomial through the previous points ``before`` (the last one nearest), u and its unit
    tangent t (weighted norm W),

        v(s) = u + s t + sum_{k=2}^{m+1} c_k s^k,    v(-s_i) = before_i,
        s_i = t^T W^2 (u - before_i)      (the previous points' distances along t),

    with m = len(before) (at most two: a cubic), at s = ds, moved along t back onto the
    hyperplane. The tangent predictor u + ds t errs by O(ds^2), this guess by O(ds^(m+2)):
    on the Aster 570 envelope's branches (j = 30, 60, 100, 140) the cubic's median error is
    77-600 times below the tangent predictor's, 1.6e-7 to 8.4e-6 of the orbit (docs/
    performance.md Sec. 8l). The hyperplane, and so the corrected point, is the tangent
    predictor's; only Newton's start differs. The previous points are used while each lies
    further behind u along t than the one before (a sharp turn ends the list); none, or a
    polynomial that leaves the tangent predictor by more than ds / 2 (weighted norm; the
    turn limit keeps it near ds theta / 2, theta <= max_turn_degrees): the tangent
    predictor."""
    v = u + ds * t
    w2t = problem.weights**2 * t
    back, last = [], 0.0
    for b in before:
        sb = float(w2t @ (u - b))
        if not sb > last:
            break
        back.append((b, sb))
        last = sb
    if not back:
        return v
    m = len(back)
    powers = np.arange(2, m + 2)
    lhs = np.array([(-sb) ** powers for _, sb in back])  # (m, m)
    rhs = np.stack([b - u + sb * t for b, sb in back])  # (m, n)
    try:
        coef = np.linalg.solve(lhs, rhs)
    except np.linalg.LinAlgError:
        return v
    guess = v + (ds ** powers) @ coef
    guess = guess + t * (ds - float(w2t @ (guess - u)))
    if not np.linalg.norm(problem.weights * (guess - v)) <= 0.5 * ds:
        return v
    return guess


def _step(problem: PeriodicOrbitProblem, prev: OrbitPoint, ds: float,
          before: tuple[np.ndarray, ...] = ()) -> _Step | None:
    """One predictor-corrector step from ``prev`` (Newton from :func:`predictor_guess` with
    the points ``before`` it, and from the tangent predictor when that fails), halving ds on
    failure or on a tangent turning by more than ``max_turn_degrees``; None when ds reached
    ``step_min``."""
    s = problem.settings
    max_turn = np.cos(np.deg2rad(s.max_turn_degrees))
    rejected = False
    while True:
        tangent_guess = prev.u + ds * prev.tangent
        guess = predictor_guess(problem, prev.u, prev.tangent, before, ds)
        res = problem.correct_arclength(guess, prev.tangent)
        if not res.converged and not np.array_equal(guess, tangent_guess):
            res = problem.correct_arclength(tangent_guess, prev.tangent)  # (same hyperplane)
        if res.converged:
            turn = float(np.dot(problem.weights**2 * res.tangent, prev.tangent))
            if turn >= max_turn or ds <= s.step_min * 1.0001:
                return _Step(res, ds, rejected)
        if ds <= s.step_min * 1.0001:
            return None
        ds = max(ds * 0.5, s.step_min)
        rejected = True


def _next_step_size(problem: PeriodicOrbitProblem, step: _Step, inside: bool = True) -> float:
    """Grow by 1.5 after <= 3 iterations (not right after a rejection), shrink by 0.6 after
    >= 5; at most step_max, or step_max_outside (when set) while the branch has not met the
    range (``inside`` False)."""
    s = problem.settings
    cap = s.step_max if inside or s.step_max_outside is None else s.step_max_outside
    if step.result.iterations <= 3 and not step.rejected:
        return min(step.ds * 1.5, cap)
    if step.result.iterations >= 5:
        return min(max(step.ds * 0.6, s.step_min), cap)
    return min(step.ds, cap)


def _hopf_end(problem: PeriodicOrbitProblem, u_prev: np.ndarray, u_new: np.ndarray):
    """The Hopf point of the trivial state where the amplitude went through zero between
    u_prev and u_new (a_1 of w_j interpolated to zero), and the reason text."""
    jw = HOPF_END.index(problem)
    lam = u_prev[jw] / (u_prev[jw] - u_new[jw])
    ws0 = u_prev[-1] + lam * (u_new[-1] - u_prev[-1])
    om0 = u_prev[-2] + lam * (u_new[-2] - u_prev[-2])
    if problem.axis is not None:  # a Hopf point in a model parameter: not refined
        return None, (f"amplitude returned to zero near {problem.axis_name}={ws0:.8g}, "
                      f"omega={om0:.8g} (a Hopf point of the trivial state)")
    hopf = refine_hopf(problem.model, ws0, om0)
    if hopf is None:
        return None, (f"amplitude returned to zero near omega_s={ws0:.8g}, omega={om0:.8g}; "
                      "no Hopf point of the trivial state found there")
    return hopf, f"amplitude returned to zero at the Hopf point omega_s={hopf.omega_s:.10g}"


def _closed_loop(problem, start: OrbitPoint, u_prev, u_new, ds: float) -> bool:
    """Back at the start and passing it (an isola)."""
    w2t = problem.weights**2 * start.tangent
    u0 = start.u
    before, after = float(w2t @ (u_prev - u0)), float(w2t @ (u_new - u0))
    return before < 0.0 <= after and problem.wnorm(u_new - u0) < 2.0 * ds


def _in(omega_s: float, rng) -> bool:
    return rng[0] <= omega_s <= rng[1]


def continue_periodic_orbits(
    problem: PeriodicOrbitProblem,
    start: OrbitPoint,
    direction: np.ndarray,
    omega_s_range: tuple[float, float],
    max_points: int | None = None,
    stop_at_zero_amplitude: bool = True,
    search_range: tuple[float, float] | None = None,
    reporter: ProgressReporter | None = None,
) -> Generator[OrbitPoint, None, StepperEnd]:
    """Trace the branch through ``start`` (a corrected point) along ``direction``.

    Yields the start point (when in the range), then every accepted and every located point
    in the range; see the module docs. ``max_points`` counts every accepted step, outside
    the range too. Over 60 lines: the loop's cases (leave, enter, Hopf end, loop, regular)
    share the step state and read best together.
    """
    s = problem.settings
    rng = (float(omega_s_range[0]), float(omega_s_range[1]))
    window = search_range or rng
    max_points = max_points or s.max_points
    report = reporter or ProgressReporter()
    t, sign = problem.tangent(start.u, direction / problem.wnorm(direction))
    start = replace(start, tangent=t, bordered_sign=sign)
    inside = _in(start.omega_s, rng)
    yielded = 0
    if inside:
        yield start
        yielded += 1
        report(yielded, start.omega_s)
    prev, count, ds = start, 1, s.step_initial
    before: tuple[np.ndarray, ...] = ()  # the regular points before prev, the last first
    while True:
        if count >= max_points:
            return StepperEnd(BranchStatus.MAX_POINTS, f"reached max_points={max_points}")
        step = _step(problem, prev, ds, before)
        if step is None:
            return StepperEnd(BranchStatus.STEP_MIN, (
                f"corrector failed at omega_s={prev.omega_s:.8g} with step at its minimum "
                f"{s.step_min:g}"))
        ds, res = step.ds, step.result
        u_prev, u_new = prev.u, res.u
        if inside and not _in(u_new[-1], rng):
            # range end: correct the crossing of omega_s = bound, locate what lies before it
            bound = rng[1] if u_new[-1] > rng[1] else rng[0]
            for p in _range_exit(problem, prev, u_new, bound):
                if p is None:
                    return _end_failed(bound, prev)
                yield p
                yielded += 1
                report(yielded, p.omega_s)
            return StepperEnd(BranchStatus.RANGE_END,
                              f"reached {problem.axis_name}={bound:g}, an end of the range")
        if not inside and not _in(u_new[-1], window):
            return StepperEnd(BranchStatus.OUTSIDE_RANGE, (
                f"left the search window [{window[0]:g}, {window[1]:g}] at omega_s="
                f"{u_new[-1]:.8g} without meeting the range"))
        enters = not inside and (_in(u_new[-1], rng) or _straddles(u_prev[-1], u_new[-1], rng))
        # (a point outside the range is not reported: no multipliers, no span maximum; the
        # entry completes the last one, _range_entry)
        new = problem.make_point(u_new, tangent=res.tangent, bordered_sign=res.bordered_sign,
                                 iterations=res.iterations, with_floquet=inside or enters,
                                 span=inside or enters)
        # Hopf end: the lock-in first harmonic changes sign (amplitude through zero). The point
        # beyond is the same orbit family shifted by half a period, so events located on the
        # segment are real; they are kept if they lie before the zero crossing
        if stop_at_zero_amplitude and count > 2 and HOPF_END.detected(problem, u_prev, u_new):
            hopf, reason = _hopf_end(problem, u_prev, u_new)
            if not inside:
                return StepperEnd(BranchStatus.OUTSIDE_RANGE,
                                  f"{reason}, before the branch met the range", hopf)
            # (a fold there is the vertex omega_s ~ omega_H + c a^2 at the Hopf point itself)
            jw = HOPF_END.index(problem)
            ends = [b for b in located_events(problem, prev, new)
                    if np.sign(b.z[jw]) == np.sign(u_prev[jw]) and b.bifurcation != "fold"]
            if hopf is not None:
                ends.append(problem.hopf_orbit(hopf))
            for p in ends:
                yield p
                yielded += 1
                report(yielded, p.omega_s)
            return StepperEnd(BranchStatus.HOPF_END, reason, hopf)
        if count > 10 and _closed_loop(problem, start, u_prev, u_new, ds):
            status = BranchStatus.LOOP_CLOSED if inside else BranchStatus.OUTSIDE_RANGE
            return StepperEnd(status, f"the branch closed on itself after {count} points")
        if enters:
            entered = _range_entry(problem, problem.completed(prev), new, rng)
            for p in entered:
                if p is None:
                    return _end_failed(rng[0] if prev.omega_s < rng[0] else rng[1], prev)
                yield p
                yielded += 1
                report(yielded, p.omega_s)
            if not _in(u_new[-1], rng):  # jumped over the whole range in one step
                return StepperEnd(BranchStatus.RANGE_END, "crossed the whole range in one step")
            inside = True
            count += len(entered)
        elif inside:
            for b in located_events(problem, prev, new):
                yield b
                yielded += 1
                report(yielded, b.omega_s)
                count += 1
            yield new
            yielded += 1
            report(yielded, new.omega_s)
            count += 1
        else:
            count += 1
        before, prev = (prev.u, *before[:1]), new
        ds = _next_step_size(problem, step, inside)


def _straddles(ws_a: float, ws_b: float, rng) -> bool:
    return min(ws_a, ws_b) < rng[0] and max(ws_a, ws_b) > rng[1]


def _range_exit(problem, prev: OrbitPoint, u_new: np.ndarray, bound: float) -> list:
    """Located events between ``prev`` and the exit point at the range edge ``bound``, then
    the exit point; [None] when the orbit at the edge does not converge."""
    end = problem.point_at_omega_s(prev.u, u_new, bound, prev.tangent)
    if end is None:
        return [None]
    return [*located_events(problem, prev, end), end]


def _range_entry(problem, prev: OrbitPoint, new: OrbitPoint, rng) -> list:
    """Entering the range between ``prev`` (outside) and ``new``: the entry point at the
    edge, the located events of the segment inside the range, then ``new`` (or, when the
    segment crosses the whole range, the exit point at the other edge)."""
    edge = rng[0] if prev.omega_s < rng[0] else rng[1]
    entry = problem.point_at_omega_s(prev.u, new.u, edge, prev.tangent)
    if entry is None:
        return [None]
    events = [p for p in located_events(problem, prev, new) if _in(p.omega_s, rng)]
    if _in(new.omega_s, rng):
        return [entry, *events, new]
    other = rng[1] if edge == rng[0] else rng[0]
    exit_point = problem.point_at_omega_s(prev.u, new.u, other, prev.tangent)
    return [entry, *events, exit_point]


def _end_failed(bound: float, prev: OrbitPoint) -> StepperEnd:
    return StepperEnd(BranchStatus.END_FAILED, (
        f"the orbit at the range end omega_s={bound:g} did not converge; last point at "
        f"omega_s={prev.omega_s:.8g}"))
