"""The harmonic-balance periodic-orbit problem: its unknowns, correctors, tangent and orbits.

Unknowns u = [z, omega_s] with z = [vec(C), omega] the harmonic-balance unknowns (Fourier
coefficients C of the state in the phase omega*t, and the response frequency omega). Norms use
diagonal weights W (positions 1, velocities and frequencies 1/omega_ref) so that a step mixes
amplitude and frequency changes on comparable scales.

Every linear solve goes through one hook, :attr:`PeriodicOrbitProblem.linear_solver`:
:class:`DenseLU` (scipy's LAPACK LU) or
:class:`conductor_cli.engine.linear_solver.StructuredSchur` (block diagonal per beam mode + low
rank, Schur complement), chosen by ``settings.linear_solver`` (:func:`linear_solver_for`). A
solver provides ``jacobian(hb, z, omega_s)`` (F and dF/d[z, omega_s] in its own matrix type),
``without_parameter(A)``, ``bordered(A, row)``, ``factor(M)`` returning factors with
``solve(rhs)``, ``solve_symmetric(rhs)`` and ``det_sign``, and ``symmetric_start(hb, z)``.
The Newton iterations, chord steps and tangents start from ``symmetric_start`` and solve by
``solve_symmetric``: with the half-wave split (engine/half_wave.py) a symmetric orbit's
iteration stays in the symmetric subspace and needs the odd block only; elsewhere both are
the plain ones.

Floquet multipliers come from the monodromy matrix (Magnus), from the reduced method
(reduced_floquet.py: a monodromy of the few strongly modulated exponents, the others by
second-order perturbation around that core's Floquet solutions; the default from
REDUCED_MIN_MODES beam modes) or from the Hill matrix
(hill_floquet.py); each falls back to the next (reduced, hill, monodromy) at a point where it
does not account for every multiplier to its tolerance.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from conductor_cli.engine.floquet import FloquetResult, floquet_from_monodromy, magnus_monodromy
from conductor_cli.engine.half_wave import (
    HalfWaveJacobian,
    half_period_monodromy,
    half_wave_jacobian,
    is_half_wave_symmetric,
    splits,
    symmetric_start,
)
from conductor_cli.engine.harmonic_balance import (
    HarmonicBalance,
    fourier_basis,
    sampled_fraction,
    trig_max_abs,
    trig_sampled_max_abs,
)
from conductor_cli.engine.hill_floquet import hill_floquet
from conductor_cli.engine.linear_solver import (
    StructuredSchur,
    lu_with_sign,
    resolve_linear_solver,
    solve_lu,
)
from conductor_cli.engine.reduced_floquet import reduced_floquet
from conductor_cli.engine.settings import SolverSettings
from conductor_cli.model.equations import ConductorModel


@dataclass(frozen=True)
class Observables:
    """Amplitudes and frequency of one orbit (nondimensional).

    omega              response angular frequency 2*pi/T
    period             T
    amplitude          max over one period of |w_j| (lock-in modal coordinate)
    displacement_max   max over span and period of |w(xi, t)| (nan when not computed)
    damper_amplitudes  per damper, max over one period of |v_p - w(xi_p, t)|
    amplitude_phase    phase theta* = omega t of the amplitude maximum
    amplitude_sign     sign of w_j(theta*)
    """

    omega: float
    period: float
    amplitude: float
    displacement_max: float
    damper_amplitudes: tuple[float, ...]
    amplitude_phase: float
    amplitude_sign: float


@dataclass(frozen=True)
class OrbitPoint:
    """One periodic orbit on a branch (never changed after it is made).

    z, omega_s       harmonic-balance unknowns and the continuation parameter
    floquet          multipliers (None for a trial point that did not need them)
    observables      :class:`Observables`
    tangent          unit tangent (weighted norm) in the continuation direction
    bifurcation      '' or the event kind of a located bifurcation ('fold', 'torus', ...,
                     'hopf' for the zero-amplitude Hopf row)
    special          '' or the kind of a located special point ('amplitude_max')
    arclength        for a located point: arclength from the segment's first point
    omega_s_bracket  for a located point: final omega_s bracket of the location
    """

    z: np.ndarray
    omega_s: float
    floquet: FloquetResult | None
    observables: Observables
    tangent: np.ndarray | None = None
    bifurcation: str = ""
    newton_iterations: int = 0
    bordered_sign: float = 0.0
    n_states: int = 0
    special: str = ""
    arclength: float | None = None
    omega_s_bracket: tuple[float, float] | None = None

    @property
    def omega(self) -> float:
        return float(self.z[-1])

    @property
    def period(self) -> float:
        return 2.0 * np.pi / self.omega

    @property
    def u(self) -> np.ndarray:
        """Continuation unknowns [z, omega_s]."""
        return np.concatenate([self.z, [self.omega_s]])

    @property
    def is_located(self) -> bool:
        """True for a point placed by event location (bifurcation or special point)."""
        return self.arclength is not None

    @property
    def regular(self) -> bool:
        """An accepted continuation step: neither located nor a Hopf row."""
        return not self.bifurcation and not self.is_located

    @property
    def coefficients(self) -> np.ndarray:
        """Fourier coefficients C (n_states, 2H+1) of the orbit in the phase omega*t."""
        return self.z[:-1].reshape(self.n_states, -1)

    def states(self, times: np.ndarray) -> np.ndarray:
        """States x(t) at times t (nondimensional), shape (n_states, len(times))."""
        C = self.coefficients
        H = (C.shape[1] - 1) // 2
        return C @ fourier_basis(H, self.omega * np.atleast_1d(times)).T


@dataclass(frozen=True)
class LUFactors:
    """An LU factorisation with sign(det M)."""

    lu: np.ndarray
    piv: np.ndarray
    det_sign: float

    def solve(self, rhs: np.ndarray) -> np.ndarray | None:
        """x with M x = rhs; None when the result is not finite."""
        x = solve_lu(self.lu, self.piv, rhs)
        return x if np.all(np.isfinite(x)) else None

    def solve_symmetric(self, rhs: np.ndarray) -> np.ndarray | None:
        """:meth:`solve` (a dense system is not split: the interface of
        :class:`conductor_cli.engine.half_wave.HalfWaveFactors`)."""
        return self.solve(rhs)


@dataclass(frozen=True)
class DenseLU:
    """Dense LU by scipy's LAPACK (fast for the small dense systems here). With
    ``half_wave``, at a half-wave symmetric orbit the systems are split by harmonic parity
    into two smaller LUs (engine/half_wave.py: the same solves up to rounding)."""

    name: str = "dense"
    half_wave: bool = False

    def jacobian(self, hb: HarmonicBalance, z: np.ndarray, omega_s: float):
        """F(z; omega_s) and dF/d[z, omega_s]: dense, or as its parity blocks
        (:class:`HalfWaveJacobian`) with ``half_wave`` at a symmetric orbit."""
        if self.half_wave and is_half_wave_symmetric(hb, z):
            return half_wave_jacobian(hb, z, omega_s)
        return hb.residual_and_jacobian(z, omega_s)

    def without_parameter(self, A):
        """dF/dz from dF/d[z, omega_s] (the omega_s column dropped)."""
        return A.without_parameter() if isinstance(A, HalfWaveJacobian) else A[:, :-1]

    def bordered(self, A, row: np.ndarray):
        """[A; row]."""
        return A.bordered(row) if isinstance(A, HalfWaveJacobian) else np.vstack([A, row])

    def factor(self, M):
        """Factors of M; None when M is numerically singular."""
        if isinstance(M, HalfWaveJacobian):
            return M.factor()
        f = lu_with_sign(M)
        return None if f is None else LUFactors(f[0], f[1], float(f[2]))

    def symmetric_start(self, hb: HarmonicBalance, z: np.ndarray) -> np.ndarray:
        """The start of a Newton iteration (half_wave.symmetric_start with ``half_wave``)."""
        return symmetric_start(hb, z) if self.half_wave else z


def linear_solver_for(setting: str, hb: HarmonicBalance,
                      half_wave: bool = False) -> DenseLU | StructuredSchur:
    """The solver of ``settings.linear_solver`` for the harmonic balance ``hb`` ('auto':
    dense below linear_solver.STRUCTURED_MIN_MODES beam modes, so small models are solved as
    before, and wherever the dense LU takes fewer flops: :func:`resolve_linear_solver`).
    Both contain the self-damping term (model/self_damping_term.py). ``half_wave``: either
    solver splits the systems of half-wave symmetric orbits (engine/half_wave.py)."""
    m = hb.model
    if resolve_linear_solver(setting, m.N, m.n, hb.K, hb.n_samples) == "structured":
        return StructuredSchur(half_wave=half_wave and splits(hb))
    return DenseLU(half_wave=half_wave and splits(hb))


REDUCED_MIN_MODES = 8  # stability 'auto': reduced from this many beam modes (bench/structured.py)


def stability_method_for(setting: str, model: ConductorModel) -> str:
    """'monodromy', 'hill' or 'reduced' for ``settings.stability`` ('auto': the monodromy
    below REDUCED_MIN_MODES beam modes, where it is as fast, else reduced). All three
    contain the self-damping term (docs/continuation.md, section 9b)."""
    if setting == "auto":
        return "reduced" if model.N >= REDUCED_MIN_MODES else "monodromy"
    return setting


#: the reduced method's Floquet core (after the plain split failed) from this many states; below
#: it the monodromy costs less than the core's rounds (bench/floquet_crossover.py, the Aster
#: 1 m/s orbit, with the sixth-order monodromy of 96 steps: core 0.024 s vs monodromy 0.021 s
#: at 44 states, 0.026 vs 0.031 s at 52, 0.030 vs 0.052 s at 66; with the fourth-order one of
#: 256 steps before: 0.034 vs 0.047 s at 44, 0.043 vs 0.133 s at 66)
FLOQUET_CORE_MIN_STATES = 48

#: a Newton iteration ends with a chord step (the factors at hand) where its next update is
#: predicted below this fraction of newton_tol (PeriodicOrbitProblem._chord_ends; the chord
#: update is then accepted by the same test as any update, or the iteration goes on)
CHORD_MARGIN = 1.0

#: 'reduced' without the core: after the plain split failed at this many orbits in a row, a
#: problem takes the monodromy (their fallback) at once, trying the split again at every
#: SPLIT_RETRY-th orbit. Measured on the Aster 570 envelope's widened windows (6 modes, 26
#: states): the split converged at none of 820 orbits (j = 106, 108, 110, 115) and cost
#: 3.6 ms each before the monodromy
SPLIT_SKIP_AFTER = 4
SPLIT_RETRY = 16

HILL_MAX_REFINED = 8  # reduced fallback: Hill below this many uncertified exponents > 0.5


def _hill_would_refine_many(result) -> bool:
    """True when a reduced result that did not converge left more than HILL_MAX_REFINED
    uncertified multipliers above 0.5: the Hill method would refine each (one shift-invert
    Arnoldi run per cluster, docs/continuation.md section 9), slower than the monodromy (a
    real span's near-harmonic spectrum: 50 such at N = 27, Hill 9.3 s, monodromy 0.16 s CPU)."""
    core = result.core
    return core is not None and int(np.sum(core & (np.abs(result.multipliers) > 0.5))) > (
        HILL_MAX_REFINED)


@dataclass(frozen=True)
class NewtonResult:
    """Outcome of an arclength correction: the point, whether it converged, the iterations,
    and (when converged) the new unit tangent and the bordered-determinant sign."""

    u: np.ndarray
    converged: bool
    iterations: int
    tangent: np.ndarray | None = None
    bordered_sign: float = 0.0


@dataclass
class PeriodicOrbitProblem:
    """Harmonic-balance periodic-orbit problem for one model and solver settings.

    ``axis``: None continues in omega_s (u = [z, omega_s]); an
    :class:`conductor_cli.engine.axis.ParameterAxis` continues in a model parameter at a
    fixed omega_s (u = [z, p]; dense LU, the model rebuilt at each p). Methods taking
    ``omega_s`` take the axis value. ``defer_span``: :meth:`observables` leaves the span
    maximum out (nan) for :meth:`with_span_maximum` to add later, for a pass whose result
    may be discarded (an orbit window's first pass, engine/orbit_window.py)."""

    model: ConductorModel
    settings: SolverSettings = field(default_factory=SolverSettings)
    omega_ref: float | None = None
    linear_solver: DenseLU | StructuredSchur | None = None
    axis: Any = None
    defer_span: bool = False

    def __post_init__(self):
        self.settings = self.settings or SolverSettings()
        if self.axis is not None and self.linear_solver is None:
            self.linear_solver = DenseLU()  # the axis's Jacobian is dense
        self.hb = HarmonicBalance(self.model, self.settings.harmonics, self.settings.n_samples)
        if self.linear_solver is None:
            self.linear_solver = linear_solver_for(self.settings.linear_solver, self.hb,
                                                   self.settings.half_wave)
        self.stability = stability_method_for(self.settings.stability, self.model)
        self._split_failures = self._split_skipped = 0  # (floquet: _tries_plain_split)
        self._core_hint = None  # the last resolving Floquet core (floquet: reduced_floquet)
        ns, K = self.hb.n_states, self.hb.K
        ref = self.omega_ref or 2.0 * np.pi
        w_state = np.ones(ns)
        w_state[self.model.d :] = 1.0 / ref
        self.weights = np.concatenate([np.repeat(w_state, K), [1.0 / ref, 1.0 / ref]])
        if self.axis is not None:
            self.weights[-1] = self.axis.weight
        self.n = self.hb.n_unknowns + 1

    @property
    def axis_name(self) -> str:
        """The continuation parameter's key ('omega_s' by default)."""
        return "omega_s" if self.axis is None else self.axis.name

    def _model(self, value: float) -> ConductorModel:
        return self.model if self.axis is None else self.axis.model_at(value)

    def _hb(self, value: float) -> HarmonicBalance:
        return self.hb if self.axis is None else self.axis.hb_at(value)

    def _omega_s(self, value: float) -> float:
        return value if self.axis is None else self.axis.omega_s

    # -- elementary solves ---------------------------------------------------------------
    def residual_and_jacobian(self, z: np.ndarray, omega_s: float):
        """F and dF/d[z, omega_s] in the matrix type of :attr:`linear_solver` (dF/d[z, p] for a
        parameter axis)."""
        if self.axis is not None:
            return self.axis.jacobian(z, omega_s)
        return self.linear_solver.jacobian(self.hb, z, omega_s)

    def wnorm(self, v: np.ndarray) -> float:
        return float(np.linalg.norm(self.weights * v))

    def converged(self, du: np.ndarray, u: np.ndarray) -> bool:
        """Newton update small relative to the orbit (Fourier part) and to omega, omega_s.

        The orbit part is judged relative to its own size, so a small-amplitude orbit near a
        Hopf point is resolved to the same relative accuracy as a large one.
        """
        tol = self.settings.newton_tol
        nC = self.hb.n_states * self.hb.K
        w = self.weights[: u.size]
        orbit = np.linalg.norm(w[:nC] * u[:nC])
        if np.linalg.norm(w[:nC] * du[:nC]) > tol * max(orbit, 1e-300):
            return False
        return bool(np.all(np.abs(du[nC:]) <= tol * np.maximum(np.abs(u[nC:]), 1.0)))

    def correct_fixed(self, z0: np.ndarray, omega_s: float, max_iter: int | None = None,
                      abandon=None):
        """Newton on F(z; omega_s) = 0 at fixed omega_s. Returns (z, converged, iterations).
        ``abandon(z, dz)``, called after each update that has not converged, stops the
        iteration (not converged) when it returns True: a caller's test that the iterate is
        diverging or heading for an orbit it already has. The last update may be a chord step
        (:meth:`_chord_ends`); a converged one counts as an iteration."""
        z = np.array(self.linear_solver.symmetric_start(self.hb, z0))
        limit = max_iter or self.settings.newton_max_iter
        it, prev = 0, np.inf
        while it < limit:
            it += 1
            F, A = self.residual_and_jacobian(z, omega_s)
            factors = self.linear_solver.factor(self.linear_solver.without_parameter(A))
            dz = None if factors is None else factors.solve_symmetric(-F)
            if dz is None:
                return z, False, it
            z = z + dz
            if self.converged(dz, z):
                return z, True, it
            if abandon is not None and abandon(z, dz):
                return z, False, it
            size = float(np.linalg.norm(self.weights[:dz.size] * dz))
            if it < limit and self._chord_ends(size, prev, z):
                dz = factors.solve_symmetric(-self.hb.residual(z, omega_s))
                z = z + dz  # (kept when not converged; only a converged one is counted)
                if self.converged(dz, z):
                    return z, True, it + 1
                if abandon is not None and abandon(z, dz):
                    return z, False, it
            prev = size
        return z, False, it

    def _chord_ends(self, size: float, prev: float, z: np.ndarray) -> bool:
        """True when Newton's next update is predicted below CHORD_MARGIN times the
        tolerance: with quadratic convergence e_{k+1} ~ e_k^2 / e_{k-1} * (e_k / e_{k-1}),
        from the last two update sizes (weighted norm); after the first update (``prev``
        infinite) e_2 ~ e_1^2 / |z|, the constant of that quadratic convergence measured
        0.8-1.25 relative to the orbit on the Aster 570 envelope's steps. The last update
        is then done with the factors already at hand (a chord step: the residual at the new
        iterate, no new Jacobian or factorisation), and accepted only by :meth:`converged`
        like any update; it differs from the Newton update by O(e_k e_{k+1}), below the
        rounding of the iterate. Not for a parameter axis (its residual comes with its
        Jacobian)."""
        if self.axis is not None or not size < prev:
            return False
        orbit = self.orbit_norm(z)
        if prev == np.inf:
            return size**2 <= CHORD_MARGIN * self.settings.newton_tol * orbit**2
        return size**3 / prev**2 <= CHORD_MARGIN * self.settings.newton_tol * orbit

    def orbit_norm(self, z: np.ndarray) -> float:
        """The weighted norm of the Fourier part of z (the size :meth:`converged` judges an
        update against)."""
        nC = self.hb.n_states * self.hb.K
        return float(np.linalg.norm(self.weights[:nC] * z[:nC]))

    def correct_fixed_amplitude(self, z0, omega_s0, index: int, value: float):
        """Newton with coefficient z[index] fixed to ``value`` and omega_s free."""
        u = np.concatenate([self.linear_solver.symmetric_start(self.hb, z0), [omega_s0]])
        u[index] = value
        row = np.zeros(self.n)
        row[index] = 1.0
        for _ in range(self.settings.newton_max_iter * 2):
            F, A = self.residual_and_jacobian(u[:-1], u[-1])
            factors = self.linear_solver.factor(self.linear_solver.bordered(A, row))
            du = None if factors is None else factors.solve_symmetric(
                -np.concatenate([F, [u[index] - value]]))
            if du is None:
                return u, False
            u = u + du
            if self.converged(du, u):
                return u, True
        return u, False

    def tangent(self, u: np.ndarray, t_prev: np.ndarray):
        """Unit tangent (weighted norm) oriented along t_prev, and the sign of the bordered
        determinant (branch-point test function)."""
        _, A = self.residual_and_jacobian(u[:-1], u[-1])
        B = self.linear_solver.bordered(A, (self.weights**2 * t_prev)[None, :])
        rhs = np.zeros(self.n)
        rhs[-1] = 1.0
        # det[A; r] is linear in r and proportional to r.t, so the sign with t_prev equals
        # the sign with the new t (oriented so that t_prev W^2 t > 0)
        factors = self.linear_solver.factor(B)
        t = None if factors is None else factors.solve_symmetric(rhs)
        if t is None or factors.det_sign == 0:  # (0: a split system's even block singular)
            raise np.linalg.LinAlgError("singular bordered Jacobian")
        return t / self.wnorm(t), factors.det_sign

    def correct_arclength(self, u_pred: np.ndarray, t: np.ndarray,
                          chord: bool = True) -> NewtonResult:
        """Newton on [F(u); t^T W^2 (u - u_pred)] = 0, plus the new unit tangent and the
        bordered-determinant sign, from the last Newton factorisation: its matrix [A; W^2 t]
        is the tangent system's at the iterate before the last update, which differs from
        the converged point by less than the Newton tolerance, or, when that update was a
        chord step (:meth:`_chord_ends`), by the update before it: the tangent is then
        refined at the converged point (:meth:`_refined_tangent`); the determinant's sign
        is then the one O(|du|) before it, so ``chord=False`` (the trial points of a located
        event, whose test functions include that sign) always ends with a Newton update."""
        u, ok, it, factors, chord = self._arclength_newton(u_pred, t, chord)
        if not ok:
            return NewtonResult(u, False, it)
        rhs = np.zeros(self.n)
        rhs[-1] = 1.0
        t_new = factors.solve_symmetric(rhs)
        if t_new is not None and chord:
            t_new = self._refined_tangent(u, t_new, factors)
        sign = factors.det_sign  # (0: a split system's even block is singular: a failure,
        if t_new is None or sign == 0:  # as a singular factorisation was before the split)
            return NewtonResult(u, False, it)
        return NewtonResult(u, True, it, t_new / self.wnorm(t_new), sign)

    def _refined_tangent(self, u: np.ndarray, t0: np.ndarray, factors) -> np.ndarray | None:
        """The tangent at u from t0, the solution of [A(u'); r] t0 = e_n with the factors of
        the iterate u' before the last (chord) update: one correction t0 - [A(u'); r]^-1
        [A(u) t0; 0], A(u) t0 by a complex step of the residual (exact to rounding:
        Im F(u + i h t0) / h). The error goes from O(|u - u'|) (1e-6 of the orbit, enough to
        move a located fold by as much) to O(|u - u'|^2)."""
        h = 1e-20 / max(float(np.max(np.abs(t0))), 1e-300)
        v = u + 1j * h * t0
        At = np.imag(self.hb.residual(v[:-1], v[-1])) / h
        dt = factors.solve_symmetric(np.concatenate([At, [0.0]]))
        return None if dt is None else t0 - dt

    def _arclength_newton(self, u_pred: np.ndarray, t: np.ndarray, chord: bool = True):
        u = np.concatenate([self.linear_solver.symmetric_start(self.hb, u_pred[:-1]),
                            u_pred[-1:]])
        row = (self.weights**2 * t)[None, :]
        prev_norm = np.inf
        it = 0
        while it < self.settings.newton_max_iter:
            it += 1
            F, A = self.residual_and_jacobian(u[:-1], u[-1])
            rhs = -np.concatenate([F, [float(row[0] @ (u - u_pred))]])
            factors = self.linear_solver.factor(self.linear_solver.bordered(A, row))
            du = None if factors is None else factors.solve_symmetric(rhs)
            if du is None:
                return u, False, it, None, False
            u = u + du
            norm = self.wnorm(du)
            if self.converged(du, u):
                return u, True, it, factors, False
            if it > 2 and norm > prev_norm:  # diverging
                return u, False, it, None, False
            if (chord and it < self.settings.newton_max_iter
                    and self._chord_ends(norm, prev_norm, u)):
                # the last update by the factors at hand (_chord_ends); kept when it does not
                # converge, and then not counted
                F = self.hb.residual(u[:-1], u[-1])
                du = factors.solve_symmetric(
                    -np.concatenate([F, [float(row[0] @ (u - u_pred))]]))
                u = u + du
                if self.converged(du, u):
                    return u, True, it + 1, factors, True
            prev_norm = norm
        return u, False, it, None, False

    # -- orbit quantities ----------------------------------------------------------------
    def floquet(self, z: np.ndarray, omega_s: float) -> FloquetResult:
        """Floquet multipliers of the orbit z at omega_s by the resolved ``settings.stability``:
        'reduced' (reduced_floquet.py; its Floquet core from FLOQUET_CORE_MIN_STATES states,
        below them the monodromy when the plain split does not converge) when it accounts
        for every multiplier to its tolerance, else 'hill' (hill_floquet.py) when it does,
        else the monodromy. Without the core, a problem whose plain split failed at
        SPLIT_SKIP_AFTER orbits in a row takes the monodromy (their fallback) at once, and
        tries the split again at every SPLIT_RETRY-th orbit (:meth:`_tries_plain_split`).
        With the core, each orbit's first core holds the exponents nearest the core that
        resolved the last orbit (``core_hint``; along a branch the core a fold needs grows
        over several rounds, and would again at each point)."""
        if self.stability == "reduced":
            core = self.model.n_states >= FLOQUET_CORE_MIN_STATES
            if not core and not self._tries_plain_split():
                return self.monodromy_floquet(z, omega_s)
            result = reduced_floquet(self._hb(omega_s), z, self._omega_s(omega_s),
                                     steps=self.settings.core_steps, floquet_core=core,
                                     half_wave=self.settings.half_wave and self.axis is None,
                                     core_hint=self._core_hint)
            if core:
                self._core_hint = result.core_exponents
            else:
                self._split_failures = 0 if result.converged else self._split_failures + 1
            if result.converged:
                return result
            if not core or _hill_would_refine_many(result):
                return self.monodromy_floquet(z, omega_s)
        if self.stability in ("reduced", "hill"):
            result = hill_floquet(self._hb(omega_s), z, self._omega_s(omega_s))
            if result.converged:
                return result
        return self.monodromy_floquet(z, omega_s)

    def _tries_plain_split(self) -> bool:
        """Whether this orbit tries the reduced method's plain split (no core): always while
        it failed at fewer than SPLIT_SKIP_AFTER orbits in a row, then at every
        SPLIT_RETRY-th orbit (one that converges resets the count)."""
        if self._split_failures < SPLIT_SKIP_AFTER:
            return True
        self._split_skipped += 1
        if self._split_skipped < SPLIT_RETRY:
            return False
        self._split_skipped = 0
        return True

    def monodromy(self, z: np.ndarray, omega_s: float, steps: int | None = None,
                  order: int | None = None) -> np.ndarray:
        """The monodromy matrix of the orbit z at omega_s by the Magnus integrator of
        ``order`` with ``steps`` steps (by default the settings' magnus_order and
        floquet_steps), on matrices balanced by diag(omega, ..., 1, ...). With
        ``settings.half_wave`` at a half-wave symmetric orbit and even ``steps``: the square
        of the half period's, from the same steps (engine/half_wave.py)."""
        model, hb, ws = self._model(omega_s), self._hb(omega_s), self._omega_s(omega_s)
        C, omega = hb.split(z)

        def jac(times):
            return model.jacobian(hb.evaluate(C, omega * times), ws)

        scaling = np.ones(model.n_states)
        scaling[: model.d] = omega  # positions ~ velocities / omega
        steps, order = steps or self.settings.floquet_steps, order or self.settings.magnus_order

        def over(period: float, m: int) -> np.ndarray:
            return magnus_monodromy(jac, period, m, scaling=scaling, order=order)

        if self.settings.half_wave and steps % 2 == 0 and is_half_wave_symmetric(hb, z):
            return half_period_monodromy(over, 2.0 * np.pi / omega, steps)
        return over(2.0 * np.pi / omega, steps)

    def monodromy_floquet(self, z: np.ndarray, omega_s: float) -> FloquetResult:
        """Multipliers from the monodromy matrix (:meth:`monodromy` with the settings')."""
        model, hb, ws = self._model(omega_s), self._hb(omega_s), self._omega_s(omega_s)
        C, _ = hb.split(z)
        x0 = hb.evaluate(C, [0.0])[:, 0]
        return floquet_from_monodromy(self.monodromy(z, omega_s),
                                      flow_direction=model.rhs(x0, ws))

    def observables(self, z: np.ndarray, omega_s: float, span: bool = True) -> Observables:
        """Amplitudes of the orbit: lock-in coordinate, span maximum, damper strokes.

        ``span=False`` skips the span maximum for N > 1 (nan; a search over the span), for
        trial points of a bifurcation location that only need the lock-in amplitude."""
        C, omega = self.hb.split(z)
        H = self.hb.harmonics
        m = self._model(omega_s)
        # the lock-in coordinate and the strokes in one call (the cost is per call)
        rows = np.vstack([C[m.lock_in_index][None, :], C[m.iv] - m.S @ C[m.iw]])
        maxima, phases = trig_max_abs(rows, H, return_phase=True)
        amp, phase, strokes = float(maxima[0]), float(phases[0]), maxima[1:]
        w_at_max = fourier_basis(H, [phase])[0] @ C[m.lock_in_index]
        if m.N == 1:
            disp = amp * 1.0  # w(xi) = w_i sin(i pi xi), one mode: max |w_i| at an antinode
        elif not span or self.defer_span:
            disp = float("nan")
        else:
            disp = _span_maximum(C[m.iw], H, m)
        return Observables(
            omega=omega,
            period=2.0 * np.pi / omega,
            amplitude=amp,
            displacement_max=disp,
            damper_amplitudes=tuple(float(v) for v in np.atleast_1d(strokes)),
            amplitude_phase=float(phase),
            amplitude_sign=float(np.sign(w_at_max)),
        )

    def with_span_maximum(self, p: OrbitPoint) -> OrbitPoint:
        """``p`` with its span maximum where it was left out (nan, N > 1): the value
        :meth:`observables` gives with ``span`` (the same function of the orbit)."""
        return self.with_span_maxima([p])[0]

    def with_span_maxima(self, points) -> list[OrbitPoint]:
        """:meth:`with_span_maximum` of each point, the span grid's stage for all of them
        at once (:func:`_span_maxima`; the same function of each orbit)."""
        points = list(points)
        todo = [k for k, p in enumerate(points)
                if p.observables is not None and np.isnan(p.observables.displacement_max)
                and self._model(p.omega_s).N > 1]
        if not todo:
            return points
        H = self.hb.harmonics
        groups: dict[int, list[int]] = {}
        for k in todo:  # (one model per point: the axis's at its value, else one)
            groups.setdefault(id(self._model(points[k].omega_s)), []).append(k)
        for ks in groups.values():
            m = self._model(points[ks[0]].omega_s)
            values = _span_maxima([self.hb.split(points[k].z)[0][m.iw] for k in ks], H, m)
            for k, value in zip(ks, values, strict=True):
                points[k] = replace(points[k], observables=replace(
                    points[k].observables, displacement_max=value))
        return points

    def hopf_orbit(self, hopf) -> OrbitPoint:
        """The zero-amplitude 'orbit' at a Hopf point (hopf.HopfPoint), with multipliers
        exp(lambda_i T) of the trivial state's linearisation (two are 1: the cycle's trivial
        multiplier and the critical amplitude direction, so it is never 'stable')."""
        model = self.model
        lam = np.linalg.eigvals(model.jacobian(np.zeros(model.n_states), hopf.omega_s))
        period = 2.0 * np.pi / hopf.omega
        mu = np.exp(lam * period)
        mu = mu[np.argsort(-np.abs(mu), kind="stable")]
        fl = FloquetResult(multipliers=mu, trivial_index=int(np.argmin(np.abs(mu - 1.0))))
        obs = Observables(omega=hopf.omega, period=period, amplitude=0.0, displacement_max=0.0,
                          damper_amplitudes=(0.0,) * model.n, amplitude_phase=0.0,
                          amplitude_sign=0.0)
        z = self.hb.join(np.zeros((model.n_states, self.hb.K)), hopf.omega)
        return OrbitPoint(z=z, omega_s=hopf.omega_s, floquet=fl, observables=obs,
                          bifurcation="hopf", n_states=model.n_states)

    def make_point(
        self, u: np.ndarray, tangent=None, bordered_sign=0.0, iterations=0, bifurcation="",
        with_floquet: bool = True,
        span: bool = True,
    ) -> OrbitPoint:
        z, omega_s = u[:-1], float(u[-1])
        return OrbitPoint(
            z=z.copy(),
            omega_s=omega_s,
            floquet=self.floquet(z, omega_s) if with_floquet else None,
            observables=self.observables(z, omega_s, span=span),
            tangent=tangent,
            bifurcation=bifurcation,
            newton_iterations=iterations,
            bordered_sign=bordered_sign,
            n_states=self.hb.n_states,
        )

    def completed(self, p: OrbitPoint) -> OrbitPoint:
        """``p`` with multipliers and full observables (the span maximum) when missing."""
        floquet = p.floquet if p.floquet is not None else self.floquet(p.z, p.omega_s)
        return replace(p, floquet=floquet, observables=self.observables(p.z, p.omega_s))

    def point_at_omega_s(self, u_a: np.ndarray, u_b: np.ndarray, omega_s: float,
                         t_prev: np.ndarray):
        """The orbit at ``omega_s`` between u_a and u_b (linear guess, corrected at fixed
        omega_s), with its tangent oriented along t_prev; None when the corrector fails."""
        lam = (omega_s - u_a[-1]) / (u_b[-1] - u_a[-1])
        z, ok, iters = self.correct_fixed((u_a + lam * (u_b - u_a))[:-1], omega_s)
        if not ok:
            return None
        u = np.concatenate([z, [omega_s]])
        t, sign = self.tangent(u, t_prev)
        return self.make_point(u, tangent=t, bordered_sign=sign, iterations=iters)


def _span_maximum(Cw: np.ndarray, H: int, model) -> float:
    """max over xi in [0, 1] and one period of |w(xi, t)| = |sum_i w_i(t) phi_i(xi)| for
    N > 1 (phi_i = sin(i pi xi) over ``model.mode_numbers``, 1..N or a mode window, and the
    residual modes' shapes): :func:`_span_maxima` of one orbit."""
    return _span_maxima([Cw], H, model)[0]


def _span_maxima(Cws: list[np.ndarray], H: int, model) -> list[float]:
    """The span maximum (:func:`_span_maximum`) of each of ``Cws``: a 401-point grid in xi,
    then, in the bracket of two spacings around its best point, a 33-point grid and
    Newton's method in (xi, theta) from that grid's best point (:func:`_newton_span_point`)
    with a global check in theta at its end, or, where that does not apply (no derivatives
    of the shapes, Newton leaving the bracket, the time maximum moving to another phase),
    five more nested 33-point grids (:func:`_nested_grids`; final bracket ~1e-10 of the
    span). Residual modes (model/residual_modes.py) enter through their Chebyshev
    interpolant on 17 nodes over the bracket (within 1e-9 of their largest value on the
    Aster 570 envelope, j = 27..190), unless a damper point, where they have a kink, lies in
    it. Every stage that takes time maxima does so for all the orbits in one call
    (:func:`trig_max_abs` costs per call, not per row)."""
    xi, shapes = model.span_grid
    first = _largest_time_maxima(np.matmul(shapes[None, :, :], np.stack(Cws)), H)
    out = [disp for _, disp, _ in first]
    inner = [p for p, (k, _, _) in enumerate(first) if 0 < k < len(xi) - 1]
    if not inner:
        return out
    grids = []
    for p in inner:
        k = first[p][0]
        grids.append((_bracket_shapes(model, xi[k - 1], xi[k + 1]),
                      np.linspace(xi[k - 1], xi[k + 1], 33)))
    second = _largest_time_maxima(np.stack([sh.values(g) @ Cws[p] for p, (sh, g)
                                            in zip(inner, grids, strict=True)]), H)
    pending = []  # (orbit, shapes, bracket, best so far, Newton's point or None)
    for p, (sh, g), (k, value, phase) in zip(inner, grids, second, strict=True):
        h = g[1] - g[0]
        lo, hi = g[k] - h, g[k] + h
        point = (None if sh.derivatives is None
                 else _newton_span_point(Cws[p], H, float(g[k]), phase, lo, hi, sh))
        pending.append((p, sh, lo, hi, max(out[p], value), point))
    checked = [i for i, entry in enumerate(pending) if entry[5] is not None]
    glob = trig_max_abs(np.vstack([pending[i][1].values(np.array([pending[i][5][0]]))
                                   @ Cws[pending[i][0]] for i in checked]), H) if checked else ()
    found = {i: float(g) for i, g in zip(checked, glob, strict=True)
             if g <= pending[i][5][2] * (1.0 + 1e-12)}
    for i, (p, sh, lo, hi, best, _) in enumerate(pending):
        if i in found and found[i] >= best * (1.0 - 1e-13):
            out[p] = max(best, found[i])
        else:
            out[p] = _nested_grids(Cws[p], H, lo, hi, best, sh, 5)
    return out


def _largest_time_maxima(rows: np.ndarray, H: int) -> list[tuple[int, float, float]]:
    """:func:`_largest_time_maximum` of each stack rows[p] (P, m, K), the candidates of all
    in one :func:`trig_max_abs` call (its cost is per call)."""
    P, m, K = rows.shape
    sampled = trig_sampled_max_abs(rows.reshape(P * m, K), H).reshape(P, m)
    keep = ~(sampled < sampled_fraction(H) * (1.0 - 1e-12) * sampled.max(axis=1)[:, None])
    owner, index = np.nonzero(keep)
    vals, phases = trig_max_abs(rows[owner, index], H, return_phase=True)
    out = []
    for p in range(P):
        sel = np.flatnonzero(owner == p)
        best = sel[int(np.argmax(vals[sel]))]
        out.append((int(index[best]), float(vals[best]), float(phases[best])))
    return out


def _largest_time_maximum(rows: np.ndarray, H: int) -> tuple[int, float, float]:
    """(k, max over theta of |rows[k] e(theta)|, its phase) for the row k with the largest
    time maximum (:func:`trig_max_abs`). Refined only at the rows whose sampled time maximum
    is at least the largest one times :func:`sampled_fraction`: the others' maxima are
    below that (on the span's 401-point grid a few rows instead of all). One stack of
    :func:`_largest_time_maxima`."""
    return _largest_time_maxima(rows[None], H)[0]


def _nested_grids(Cw: np.ndarray, H: int, lo: float, hi: float, best: float,
                  shapes: BracketShapes, levels: int) -> float:
    """The largest of ``best`` and the time maxima on ``levels`` nested 33-point grids over
    [lo, hi], each two spacings around the best point of the one before."""
    for _ in range(levels):
        xi = np.linspace(lo, hi, 33)
        k, value, _ = _largest_time_maximum(shapes.values(xi) @ Cw, H)
        best = max(best, value)
        h = xi[1] - xi[0]
        lo, hi = xi[k] - h, xi[k] + h
    return best


def _newton_span_point(Cw: np.ndarray, H: int, xi: float, theta: float, lo: float,
                       hi: float, shapes: BracketShapes, iterations: int = 12):
    """The local maximum of |w(xi, theta)| = |phi(xi)^T Cw e(theta)| near (xi, theta) by
    Newton's method on its gradient (phi and its xi-derivatives from ``shapes``, e and its
    theta-derivatives in closed form): (xi, theta, |w| there). None when an iterate leaves
    [lo, hi] or is not a maximum (sign(w) times the Hessian not negative definite), or when
    the steps do not fall below 1e-13 within ``iterations``. The caller then checks the
    global time maximum at that xi (:func:`_span_maxima`): where it exceeds |w| by more than
    1e-12 the time maximum has moved to another phase (a kink the grids handle)."""
    h = np.arange(1, H + 1, dtype=float)
    h2 = h * h
    for _ in range(iterations):
        c = np.stack(shapes.derivatives(xi)) @ Cw  # rows: phi, phi', phi'' (xi) . Cw
        ch, sh = np.cos(h * theta), np.sin(h * theta)
        a, b = c[:, 1::2], c[:, 2::2]  # cosine and sine coefficients
        w0 = c[:, 0] + a @ ch + b @ sh  # w, w_xi, w_xixi at (xi, theta)
        w1 = b[:2] @ (h * ch) - a[:2] @ (h * sh)  # w_theta, w_xitheta
        w_tt = -(a[0] @ (h2 * ch) + b[0] @ (h2 * sh))
        sign = np.sign(w0[0])
        g0, g1 = float(w0[1]), float(w1[0])  # the gradient
        h00, h01, h11 = float(w0[2]), float(w1[1]), float(w_tt)  # the Hessian
        det = h00 * h11 - h01 * h01
        if not (sign * h00 < 0 and sign * h11 < 0 and det > 0):
            return None
        step0, step1 = (h11 * g0 - h01 * g1) / det, (h00 * g1 - h01 * g0) / det
        xi, theta = xi - step0, theta - step1
        if not lo <= xi <= hi:
            return None
        if abs(step0) <= 1e-13 and abs(step1) <= 1e-13:
            row = shapes.values(np.array([xi])) @ Cw  # (1, K): w(xi, .) in theta
            return xi, theta, abs(float(row[0] @ fourier_basis(H, [theta])[0]))
    return None


CHEBYSHEV_NODES = 17


@dataclass(frozen=True)
class BracketShapes:
    """The basis functions near a bracket of the span (:func:`_bracket_shapes`): ``values``
    xi -> (len(xi), N) and ``derivatives`` xi (a float) -> (phi, phi', phi'') at xi, each
    (N,), or None where they are not available (a damper point's kink in the bracket)."""

    values: Any
    derivatives: Any = None


#: the residual modes' Chebyshev interpolants of :func:`_bracket_shapes`, per model and
#: bracket: a bracket is two spacings of the span's fixed 401-point grid around its largest
#: point, so the orbits of a branch share a few of them (model -> {(lo, hi): BracketShapes})
_RESIDUAL_BRACKETS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _bracket_shapes(model, lo: float, hi: float) -> BracketShapes:
    """The basis functions at xi for xi in (about) [lo, hi] (see _span_maxima)."""
    res = getattr(model, "residual", None)
    pad = (hi - lo) / 16.0
    a, b = lo - pad, hi + pad
    modes = np.asarray(model.mode_numbers) * np.pi
    if res is None:
        return BracketShapes(model.basis_shapes, _sine_derivatives(modes))
    if np.any((np.real(res.positions) >= a) & (np.real(res.positions) <= b)):
        return BracketShapes(model.basis_shapes)
    brackets = _RESIDUAL_BRACKETS.setdefault(model, {})
    if (lo, hi) not in brackets:
        brackets[lo, hi] = _residual_bracket(res, modes, a, b)
    return brackets[lo, hi]


def _sine_derivatives(modes: np.ndarray):
    """xi -> (phi, phi', phi'') of the sine modes sin(i pi xi) (``modes`` = i pi)."""

    def sines(xi):
        arg = modes * xi
        return np.sin(arg), modes * np.cos(arg), -(modes**2) * np.sin(arg)

    return sines


def _residual_bracket(res, modes: np.ndarray, a: float, b: float) -> BracketShapes:
    """The sine modes and the residual modes' Chebyshev interpolant on CHEBYSHEV_NODES nodes
    over [a, b] (no damper point in it), with their xi-derivatives."""
    from numpy.polynomial import chebyshev

    n = CHEBYSHEV_NODES
    t_nodes = np.cos(np.pi * (np.arange(n) + 0.5) / n)
    values = res.shapes(0.5 * (a + b) + 0.5 * (b - a) * t_nodes)  # (n, r)
    coef = chebyshev.chebfit(t_nodes, values, n - 1)  # (n, r)
    d1, d2 = chebyshev.chebder(coef, 1), chebyshev.chebder(coef, 2)
    scale = 2.0 / (b - a)  # dt / dxi
    sines = _sine_derivatives(modes)

    def shapes(xi):
        t = (2.0 * xi - (a + b)) / (b - a)
        return np.concatenate([np.sin(np.outer(xi, modes)), chebyshev.chebval(t, coef).T],
                              axis=1)

    def derivatives(xi):
        t = (2.0 * xi - (a + b)) / (b - a)
        s0, s1, s2 = sines(xi)
        return (np.concatenate([s0, chebyshev.chebval(t, coef)]),
                np.concatenate([s1, scale * chebyshev.chebval(t, d1)]),
                np.concatenate([s2, scale**2 * chebyshev.chebval(t, d2)]))

    return BracketShapes(shapes, derivatives)
