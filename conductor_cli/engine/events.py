"""Events along a branch as objects: each kind with its test function and its location.

An event lies between two consecutive points a, b of a branch when its test function changes
sign there (:meth:`Event.detected`); it is then located by :func:`locate` (Illinois regula
falsi in the arclength from a) and kept when :meth:`Event.accept` confirms the located point.

=================  ====================================================  ==============
event              test function                                         kind
=================  ====================================================  ==============
:data:`FOLD`       d omega_s / ds, the tangent's last component          bifurcation
:data:`BRANCH_PT`  sign det [dF/du; t^T W^2] (while d omega_s/ds keeps    bifurcation
                   its sign)
:data:`PERIOD_DB`  prod (mu_i + 1) over non-trivial multipliers          bifurcation
:data:`TORUS`      prod_{i<k} (mu_i mu_k - 1) (bialternate product)       bifurcation
:data:`AMP_MAX`    d amplitude / ds (envelope theorem)                    special point
:data:`HOPF_END`   a_1 of w_j (the lock-in first harmonic)               branch end
=================  ====================================================  ==============

The Hopf end is not located here: a sign change of a_1 means the amplitude went through
zero, and the stepper ends the branch at the Hopf point of the trivial state found there
(``hopf.refine_hopf``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from enum import StrEnum

import numpy as np

from conductor_cli.engine.floquet import FloquetResult
from conductor_cli.engine.harmonic_balance import fourier_basis
from conductor_cli.engine.problem import OrbitPoint, PeriodicOrbitProblem


class EventKind(StrEnum):
    """Kinds of located points (the ``bifurcation`` column, or a special-point type)."""

    FOLD = "fold"
    BRANCH_POINT = "branch_point"
    PERIOD_DOUBLING = "period_doubling"
    TORUS = "torus"
    AMPLITUDE_MAX = "amplitude_max"
    HOPF = "hopf"


BIFURCATION_KINDS = (EventKind.FOLD, EventKind.TORUS, EventKind.PERIOD_DOUBLING,
                     EventKind.BRANCH_POINT, EventKind.HOPF)


# -- test functions --------------------------------------------------------------------------
def signed_product(factors: np.ndarray) -> float:
    """The real part of prod(factors) (a product that is real: factors in conjugate pairs
    or real), or, when it overflows or underflows (hundreds of multipliers: the torus test
    of N = 200 beam modes has 80,000 factors), the value with the same sign and zeros
    sign(prod) |prod|^(1 / n), the sign from the sum of the factors' angles; 0.0 only for an
    exact zero factor."""
    factors = np.asarray(factors)
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        value = np.prod(factors)
    if np.isfinite(value) and value != 0:
        return float(np.real(value))
    if factors.size == 0 or np.any(factors == 0):
        return 0.0 if factors.size else 1.0
    sign = np.sign(np.cos(np.sum(np.angle(factors))))
    return float(sign * np.exp(np.mean(np.log(np.abs(factors)))))


def period_doubling_test(fl: FloquetResult) -> float:
    """prod (mu + 1) over non-trivial multipliers: real, changes sign when mu crosses -1
    (:func:`signed_product`)."""
    return signed_product(fl.nontrivial + 1.0)


def torus_test(fl: FloquetResult) -> float:
    """prod_{i<k} (mu_i mu_k - 1) over non-trivial multipliers (bialternate-product test).

    Real; it changes sign when a complex pair crosses the unit circle (|mu|^2 = 1) whatever
    the other multipliers do, and also at neutral saddles (real mu_i mu_k = 1), which
    :func:`is_torus` rejects at the located point. By :func:`signed_product`: with hundreds
    of multipliers the plain product overflows (inf, or nan from inf * 0), which read as a
    sign change at every step and started a location each time.
    """
    mu = fl.nontrivial
    i, k = np.triu_indices(mu.size, 1)
    return signed_product(mu[i] * mu[k] - 1.0)


def is_torus(fl: FloquetResult, tol: float = 1e-3) -> bool:
    """A complex pair (|Im mu| > 1e-6) within ``tol`` of the unit circle."""
    mu = fl.nontrivial
    cplx = mu[np.abs(mu.imag) > 1e-6]
    return bool(cplx.size and np.min(np.abs(np.abs(cplx) - 1.0)) < tol)


def amplitude_slope(problem: PeriodicOrbitProblem, p: OrbitPoint) -> float:
    """d(amplitude)/ds along the tangent. By the envelope theorem the derivative of
    max_theta |w_j(theta)| is sign(w_j(theta*)) * dw_j(theta*)/ds at the maximiser theta*."""
    hb, j = problem.hb, problem.model.lock_in_index
    tC = p.tangent[: hb.n_states * hb.K].reshape(hb.n_states, hb.K)[j]
    basis = fourier_basis(hb.harmonics, [p.observables.amplitude_phase])[0]
    return p.observables.amplitude_sign * float(tC @ basis)


def fold_between(a: OrbitPoint, b: OrbitPoint) -> bool:
    """d omega_s/ds changes sign from a to b."""
    return bool(np.sign(a.tangent[-1]) != np.sign(b.tangent[-1]) and a.tangent[-1] != 0)


# -- the event objects -----------------------------------------------------------------------
@dataclass(frozen=True)
class Event:
    """One kind of event: ``test(problem, point)`` is its test function, ``needs_floquet``
    whether the test needs the multipliers, ``bifurcation`` whether a located point is a
    bifurcation (the ``bifurcation`` column) or a special point."""

    kind: EventKind
    test: Callable[[PeriodicOrbitProblem, OrbitPoint], float]
    needs_floquet: bool
    bifurcation: bool = True
    excluded_by_fold: bool = False
    sign_rise_only: bool = False

    def detected(self, problem: PeriodicOrbitProblem, a: OrbitPoint, b: OrbitPoint,
                 fold: bool) -> bool:
        """The test function changes sign from a to b (``fold``: a fold lies between)."""
        if self.kind == EventKind.FOLD:
            return fold
        if self.excluded_by_fold and fold:
            return False
        fa, fb = self.test(problem, a), self.test(problem, b)
        if self.kind == EventKind.BRANCH_POINT:
            return fa * fb < 0
        if self.sign_rise_only:
            return fa > 0 > fb
        return bool(np.sign(fa) != np.sign(fb))

    def accept(self, point: OrbitPoint) -> bool:
        """Confirm the located point (a torus needs a complex pair on the unit circle)."""
        return self.kind != EventKind.TORUS or is_torus(point.floquet)

    def mark(self, point: OrbitPoint) -> OrbitPoint:
        if self.bifurcation:
            return replace(point, bifurcation=str(self.kind))
        return replace(point, special=str(self.kind))


FOLD = Event(EventKind.FOLD, lambda _pr, p: p.tangent[-1], needs_floquet=False)
BRANCH_PT = Event(EventKind.BRANCH_POINT, lambda _pr, p: p.bordered_sign, needs_floquet=False,
                  excluded_by_fold=True)
PERIOD_DB = Event(EventKind.PERIOD_DOUBLING, lambda _pr, p: period_doubling_test(p.floquet),
                  needs_floquet=True)
TORUS = Event(EventKind.TORUS, lambda _pr, p: torus_test(p.floquet), needs_floquet=True)
AMP_MAX = Event(EventKind.AMPLITUDE_MAX, amplitude_slope, needs_floquet=False,
                bifurcation=False, excluded_by_fold=True, sign_rise_only=True)

DEFAULT_EVENTS: tuple[Event, ...] = (FOLD, BRANCH_PT, PERIOD_DB, TORUS, AMP_MAX)


@dataclass(frozen=True)
class HopfEndEvent:
    """The branch end at zero amplitude: test function a_1 of w_j (the phase condition makes
    the lock-in first harmonic a pure cosine, so a_1 changes sign when the amplitude goes
    through zero). Located by the stepper at a Hopf point of the trivial state."""

    kind: EventKind = EventKind.HOPF

    @staticmethod
    def index(problem: PeriodicOrbitProblem) -> int:
        return problem.model.lock_in_index * problem.hb.K + 1

    def test(self, problem: PeriodicOrbitProblem, u: np.ndarray) -> float:
        return float(u[self.index(problem)])

    def detected(self, problem: PeriodicOrbitProblem, u_a: np.ndarray, u_b: np.ndarray) -> bool:
        return bool(np.sign(self.test(problem, u_b)) != np.sign(self.test(problem, u_a)))


HOPF_END = HopfEndEvent()


# -- location --------------------------------------------------------------------------------
def located_events(problem: PeriodicOrbitProblem, a: OrbitPoint, b: OrbitPoint,
                   events: Sequence[Event] = DEFAULT_EVENTS) -> list[OrbitPoint]:
    """Events strictly between consecutive points a and b, located, in arclength order."""
    if a.tangent is None or b.tangent is None or a.floquet is None or b.floquet is None:
        return []
    fold = fold_between(a, b)
    found = []
    for event in [e for e in events if e.detected(problem, a, b, fold)]:
        point = locate(problem, a, b, event)
        if point is not None and event.accept(point):
            found.append(event.mark(point))
    found.sort(key=lambda p: p.arclength or 0.0)
    return found


def locate(problem: PeriodicOrbitProblem, a: OrbitPoint, b: OrbitPoint, event: Event):
    """Locate the zero of the event's test function between a and b in the arclength from a.

    Illinois regula falsi on the test function's values (superlinear for the continuous
    tests; for a sign-only test, values +-1, it reduces to bisection), trial points kept in
    the inner 96% of the bracket. Stops when the omega_s bracket is within
    ``bifurcation_tol`` relative and the arclength bracket within ``bifurcation_tol`` of the
    step (so the point is pinned along steep parts of a branch too, where omega_s hardly
    moves), or when the trial point stops moving (1e-12 of the step). Returns the last trial
    point with multipliers, full observables, its arclength and omega_s bracket (None when
    the first trial fails). Over 60 lines: one iteration's bracket update is a unit.
    """
    tol = problem.settings.bifurcation_tol
    ua, ub, t = a.u, b.u, a.tangent
    s_b = float(np.dot(problem.weights**2 * t, ub - ua))
    lo_s, hi_s = 0.0, s_b
    f_lo, f_hi = float(event.test(problem, a)), float(event.test(problem, b))
    lo_w, hi_w = a.omega_s, b.omega_s
    best, side, prev_mid = None, 0, None
    for _ in range(80):
        width = hi_s - lo_s
        mid = hi_s - f_hi * width / (f_hi - f_lo) if f_hi != f_lo else 0.5 * (lo_s + hi_s)
        mid = min(max(mid, lo_s + 0.02 * width), hi_s - 0.02 * width)
        res = _correct_on_plane(problem, ua, t, mid, ua + (mid / s_b) * (ub - ua))
        if not res.converged:
            break
        p = problem.make_point(res.u, tangent=res.tangent, bordered_sign=res.bordered_sign,
                               with_floquet=event.needs_floquet, span=False)
        best = replace(p, arclength=mid)
        fm = float(event.test(problem, p))
        if fm == 0.0:
            lo_s = hi_s = mid
            lo_w = hi_w = p.omega_s
            break
        if np.sign(fm) == np.sign(f_lo):
            lo_s, f_lo, lo_w = mid, fm, p.omega_s
            if side == -1:
                f_hi *= 0.5  # Illinois: the retained end's value halved
            side = -1
        else:
            hi_s, f_hi, hi_w = mid, fm, p.omega_s
            if side == 1:
                f_lo *= 0.5
            side = 1
        small_w = abs(hi_w - lo_w) <= tol * abs(p.omega_s)
        if small_w and abs(hi_s - lo_s) <= tol * abs(s_b):
            break
        if prev_mid is not None and abs(mid - prev_mid) <= 1e-12 * abs(s_b):
            break
        prev_mid = mid
    if best is None:
        return None
    best = replace(best, omega_s_bracket=(min(lo_w, hi_w), max(lo_w, hi_w)))
    return problem.completed(best)


def _correct_on_plane(problem, ua, t, arclength, guess):
    """Corrector on the hyperplane t^T W^2 (u - ua) = arclength, starting from guess."""
    u_pred_plane = ua + arclength * t
    return problem.correct_arclength(
        guess + t * float(np.dot(problem.weights**2 * t, u_pred_plane - guess)), t,
        chord=False,  # (the bordered determinant's sign of the orbit itself)
    )
