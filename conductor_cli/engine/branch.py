"""A traced branch of periodic orbits: its orbits, typed special points and the metadata that
made them. A :class:`Branch` is never changed after it is built.

Table columns (:attr:`Branch.data`, the contract the sweep runner and users rely on)::

    branch                    integer id of the branch within one parameter point
    family                    'lock-in' or 'wake' (see families.py)
    omega_s                   nondimensional shedding frequency (continuation parameter)
    omega                     response angular frequency 2*pi/T (nondimensional)
    period                    T (nondimensional time)
    amplitude                 max over one period of |w_j|, the lock-in modal coordinate
    displacement_max          max over span and period of |w(xi, t)|
    damper_amplitude          max over dampers and period of |v_p - w(xi_p, t)|
    stable                    the computed multipliers' verdict: all non-trivial Floquet
                              multipliers inside the unit circle (at a boundary row this is
                              decided by rounding; read ``stability``)
    stability                 'stable', 'unstable', or 'boundary' at located bifurcations
                              (fold, torus, period doubling, branch point, Hopf), where a
                              multiplier sits on the unit circle, and where the multipliers
                              cannot decide (a fold pair within its error of the circle)
    floquet_max               largest non-trivial multiplier modulus
    trivial_multiplier_error  |mu_trivial - 1|, a confidence measure (where the reduced method
                              set it to 1 from a fold pair's sum: how far the pair's
                              product puts it off 1)
    bifurcation               '' or fold, torus, period_doubling, branch_point, hopf
    frequency_hz              omega / (2*pi*time_scale) (kept here so that the CSV columns
                              stay in their order; the only unit-bearing column)
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any, TypeVar

import numpy as np
import pandas as pd

from conductor_cli.engine.events import BIFURCATION_KINDS
from conductor_cli.engine.hopf import HopfPoint
from conductor_cli.engine.problem import OrbitPoint, PeriodicOrbitProblem
from conductor_cli.engine.progress import Progress
from conductor_cli.engine.stepper import (
    BRANCH_STATUS_DESCRIPTIONS,
    BranchStatus,
    ProgressReporter,
    continue_periodic_orbits,
)

BRANCH_COLUMNS = (
    "branch",
    "family",
    "omega_s",
    "omega",
    "period",
    "amplitude",
    "displacement_max",
    "damper_amplitude",
    "stable",
    "stability",
    "floquet_max",
    "trivial_multiplier_error",
    "bifurcation",
    "frequency_hz",
)

BIFURCATION_TYPES = tuple(str(k) for k in BIFURCATION_KINDS)

BRANCH_STATUSES = {str(k): v for k, v in BRANCH_STATUS_DESCRIPTIONS.items()}


def stability_of(point: OrbitPoint) -> str:
    """'boundary' at a located bifurcation or where the multipliers do not decide it (a fold
    pair within its error of the unit circle), else 'stable'/'unstable' from them."""
    if point.bifurcation or (point.floquet is not None
                             and not point.floquet.stability_decided):
        return "boundary"
    return "stable" if point.floquet is not None and point.floquet.stable else "unstable"


@dataclass(frozen=True)
class SpecialPoint:
    """A located point: a bifurcation (``type`` in BIFURCATION_TYPES) or a special point
    (``amplitude_max``). ``omega_s_bracket``: the final bracket of its location (None for a
    Hopf point, located on the trivial state)."""

    type: str
    omega_s: float
    omega: float
    amplitude: float
    multipliers: tuple[complex, ...] | None
    omega_s_bracket: tuple[float, float] | None

    @classmethod
    def of(cls, p: OrbitPoint, kind: str) -> SpecialPoint:
        mult = None if p.floquet is None else tuple(complex(m) for m in p.floquet.multipliers)
        return cls(kind, p.omega_s, p.observables.omega, p.observables.amplitude, mult,
                   p.omega_s_bracket)

    def to_dict(self, time_scale: float) -> dict[str, Any]:
        rec: dict[str, Any] = {
            "type": self.type,
            "omega_s": self.omega_s,
            "omega": self.omega,
            "amplitude": self.amplitude,
            "frequency_hz": self.omega / (2.0 * np.pi * time_scale),
        }
        if self.multipliers is not None:
            rec["multipliers"] = [[float(m.real), float(m.imag)] for m in self.multipliers]
        if self.omega_s_bracket is not None:
            rec["omega_s_bracket"] = [float(v) for v in self.omega_s_bracket]
        return rec


@dataclass(frozen=True)
class Branch:
    """One continuation branch.

    points         the OrbitPoints in continuation order (orbits themselves: Fourier
                   coefficients, multipliers); :attr:`data` is their table
    family         'lock-in' or 'wake' ('' before labelling)
    branch_id      integer id (the ``branch`` column)
    status         a :class:`BranchStatus`
    reason         human-readable reason the branch ended
    time_scale     the model's time scale (s), for the frequency_hz column
    settings       solver settings used (SolverSettings.to_dict())
    discretisation e.g. {'method': 'harmonic_balance', 'harmonics': 10, 'samples': 44}
    start          how the branch was started, e.g. {'kind': 'hopf', 'omega_s': ...}
    elapsed        seconds spent tracing it
    hopf_end       the Hopf point a ``hopf_end`` branch returned to (None otherwise)
    axis           the continuation parameter: 'omega_s', or a model key continued at the
                   fixed shedding frequency ``fixed_omega_s`` (engine/axis.py); then the
                   table has a column ``<axis>`` before ``omega_s`` (which holds the fixed
                   value) and the points' ``omega_s`` attribute is the axis value
    """

    points: tuple[OrbitPoint, ...]
    family: str
    branch_id: int
    status: BranchStatus
    reason: str
    time_scale: float = 1.0
    settings: dict[str, Any] = field(default_factory=dict)
    discretisation: dict[str, Any] = field(default_factory=dict)
    start: dict[str, Any] = field(default_factory=dict)
    elapsed: float = 0.0
    hopf_end: HopfPoint | None = field(default=None, repr=False, compare=False)
    axis: str = "omega_s"
    fixed_omega_s: float | None = None

    @cached_property
    def data(self) -> pd.DataFrame:
        """The branch's rows (BRANCH_COLUMNS, plus ``damper_amplitude.P`` per damper when
        there are several, and ``parent_branch`` for a branch switched at a BP or PD of
        another, engine/branch_switching.py), in continuation order. Do not modify it in
        place."""
        df = points_to_frame(self.points, self.branch_id, self.family, self.time_scale)
        if self.axis != "omega_s":
            df.insert(int(df.columns.get_loc("omega_s")), self.axis, df["omega_s"])
            df["omega_s"] = self.fixed_omega_s
        if self.start.get("parent") is not None and len(df):
            df["parent_branch"] = int(self.start["parent"])
        return df

    @property
    def bifurcations(self) -> tuple[SpecialPoint, ...]:
        return tuple(SpecialPoint.of(p, p.bifurcation) for p in self.points if p.bifurcation)

    @property
    def special_points(self) -> tuple[SpecialPoint, ...]:
        return tuple(SpecialPoint.of(p, p.special) for p in self.points if p.special)

    def metadata(self) -> dict[str, Any]:
        """Everything but the data, JSON-serialisable."""
        return {
            "branch": self.branch_id,
            "family": self.family,
            "status": str(self.status),
            "reason": self.reason,
            "points": len(self.points),
            "bifurcations": [b.to_dict(self.time_scale) for b in self.bifurcations],
            "settings": self.settings,
            "discretisation": self.discretisation,
            "start": self.start,
            "elapsed_s": self.elapsed,
            "special_points": [b.to_dict(self.time_scale) for b in self.special_points],
        } | self._axis_metadata()

    def _axis_metadata(self) -> dict[str, Any]:
        """For a parameter axis: the axis, the fixed omega_s, and the located points with
        their axis value under the axis key (the points' omega_s attribute holds it)."""
        if self.axis == "omega_s":
            return {}

        def keyed(rec: dict[str, Any]) -> dict[str, Any]:
            rec = dict(rec)
            rec[self.axis] = rec.pop("omega_s")
            if "omega_s_bracket" in rec:
                rec[f"{self.axis}_bracket"] = rec.pop("omega_s_bracket")
            return rec

        return {"axis": self.axis, "omega_s": self.fixed_omega_s,
                "bifurcations": [keyed(b.to_dict(self.time_scale)) for b in self.bifurcations],
                "special_points": [keyed(b.to_dict(self.time_scale))
                                   for b in self.special_points]}


def _row(p: OrbitPoint, branch_id: int, family: str, time_scale: float) -> dict[str, Any]:
    ob = p.observables
    strokes = ob.damper_amplitudes
    fl = p.floquet
    row = {
        "branch": branch_id,
        "family": family,
        "omega_s": p.omega_s,
        "omega": ob.omega,
        "period": ob.period,
        "amplitude": ob.amplitude,
        "displacement_max": ob.displacement_max,
        "damper_amplitude": float(np.max(strokes)),
        "stable": bool(fl.stable) if fl is not None else False,
        "stability": stability_of(p),
        "floquet_max": fl.floquet_max if fl is not None else np.nan,
        "trivial_multiplier_error": fl.trivial_multiplier_error if fl is not None else np.nan,
        "bifurcation": p.bifurcation,
        "frequency_hz": ob.omega / (2.0 * np.pi * time_scale),
    }
    if len(strokes) > 1:
        for k, v in enumerate(strokes, start=1):
            row[f"damper_amplitude.{k}"] = float(v)
    return row


def points_to_frame(points, branch_id: int, family: str, time_scale: float) -> pd.DataFrame:
    """The table of ``points`` (see the module docs for the columns)."""
    df = pd.DataFrame([_row(p, branch_id, family, time_scale) for p in points])
    extra = [c for c in df.columns if c not in BRANCH_COLUMNS]
    return df[list(BRANCH_COLUMNS) + extra] if len(df) else pd.DataFrame(columns=BRANCH_COLUMNS)


# -- assembly --------------------------------------------------------------------------------
def discretisation_of(problem: PeriodicOrbitProblem) -> dict[str, Any]:
    """How the branch was computed: discretisation, Floquet method and linear solver."""
    st = problem.settings
    magnus = f"magnus{st.magnus_order}, {st.floquet_steps} steps/period"
    return {
        "method": "harmonic_balance_aft",
        "harmonics": problem.hb.harmonics,
        "samples": problem.hb.n_samples,
        "floquet": {
            "monodromy": magnus,
            "hill": f"hill (structured shift-invert Arnoldi), fallback {magnus}",
            "reduced": ("reduced (second-order perturbation + reduced monodromy, magnus4, "
                        f"{st.core_steps} core steps/period), fallback "
                        f"hill or {magnus}"),
        }[problem.stability],
        "linear_solver": problem.linear_solver.name,
        "half_wave": st.half_wave,
    }


def trace_branch(
    problem: PeriodicOrbitProblem,
    start: OrbitPoint,
    direction: np.ndarray,
    omega_s_range,
    branch_id: int = 0,
    family: str = "",
    start_info=None,
    stop_at_zero_amplitude: bool = True,
    prepend: list[OrbitPoint] | None = None,
    progress: Progress | None = None,
    job_start: float | None = None,
    search_range=None,
    counted: int = 0,
) -> tuple[Branch, list[OrbitPoint]]:
    """Run :func:`stepper.continue_periodic_orbits` to its end and build the :class:`Branch`
    (``prepend``: points put in front, e.g. the Hopf row). ``progress`` receives a
    :class:`ProgressEvent` per point from the stepper (elapsed time from ``job_start``, a
    ``time.perf_counter()`` value, default: now), counting on from ``counted`` points already
    reported for this branch (the first trace of a two-sided branch). Returns the branch and
    its points."""
    t0 = time.perf_counter()
    points = list(prepend or [])
    reporter = ProgressReporter(progress, branch_id, t0 if job_start is None else job_start,
                                offset=counted + len(points))
    gen = continue_periodic_orbits(problem, start, direction, omega_s_range,
                                   stop_at_zero_amplitude=stop_at_zero_amplitude,
                                   search_range=search_range, reporter=reporter)
    while True:
        try:
            points.append(next(gen))
        except StopIteration as stop:
            end = stop.value
            break
    branch = Branch(
        points=tuple(points), family=family, branch_id=branch_id, status=end.status,
        reason=end.reason, time_scale=problem.model.params.time_scale,
        settings=problem.settings.to_dict(), discretisation=discretisation_of(problem),
        start=dict(start_info or {}), elapsed=time.perf_counter() - t0, hopf_end=end.hopf,
        axis=problem.axis_name,
        fixed_omega_s=None if problem.axis is None else problem.axis.omega_s,
    )
    return branch, points


#: a trace of :func:`trace_two_sided` (a Branch, a codim-2 TracedCurve, ...)
T = TypeVar("T")

_CLEAN_ENDS = (BranchStatus.RANGE_END, BranchStatus.HOPF_END, BranchStatus.LOOP_CLOSED)


def trace_two_sided(trace: Callable[[Any, int], T], direction, *,
                    backward_first: bool = False,
                    one_sided: Callable[[T], bool] | None = None,
                    size: Callable[[T], int] = lambda traced: len(traced.points),
                    ) -> tuple[T | None, T | None]:
    """The two traces out of one start point, (forward, backward).

    ``trace(d, counted)`` traces from the start along ``d`` (``direction`` or
    ``-direction``); ``counted`` is the number of points the first trace reported beyond
    the shared start (0 for the first; progress counting of a two-sided branch). The
    backward trace runs first when ``backward_first``; the second is skipped (None) when
    ``one_sided(first)`` (a closed loop, the one side of a period doubling). ``size(traced)``
    is the number of points of a trace (``len(traced.points)``). Used for the branches
    (families, parameter families, branch switching) and the curves of engine/codim2; join
    the points with :func:`joined_points` (:func:`join_two_sided` for branches)."""
    sign = -1.0 if backward_first else 1.0
    first = trace(sign * direction, 0)
    second = None
    if one_sided is None or not one_sided(first):
        second = trace(-sign * direction, size(first) - 1)
    return (second, first) if backward_first else (first, second)


def joined_points(forward: Sequence, backward: Sequence) -> tuple:
    """The points of a two-sided trace in order: the backward ones reversed (without the
    shared start), then the forward ones."""
    return tuple(reversed(tuple(backward)[1:])) + tuple(forward)


def join_two_sided(forward: Branch, backward: Branch) -> Branch:
    """One branch from two traces out of the same start point: the backward points reversed
    (without the shared start), then the forward ones. Its status is the end that needs
    attention (a failure or a cap) over a clean one."""
    status = forward.status if backward.status in _CLEAN_ENDS else backward.status
    return replace(
        forward,
        points=joined_points(forward.points, backward.points),
        status=status,
        reason=f"backward: {backward.reason}; forward: {forward.reason}",
        elapsed=forward.elapsed + backward.elapsed,
    )
