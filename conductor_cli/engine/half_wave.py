"""The half-wave symmetry x(t + T/2) = -x(t) of an orbit: split harmonic-balance systems and a
half-period monodromy (derivation: docs/continuation.md, section 8b).

The model's vector field is odd, f(-x; omega_s) = -f(x; omega_s): every term of
model/equations.py is linear or cubic in the state, and the self-damping factor b(a) is even.
So with x(t) an orbit, -x(t + T/2) is one too, and the families the envelope traces (from
the Hopf points of the trivial state and from the lock-in seeds) are the orbits equal to
it: their Fourier coefficients of even harmonics h = 0, 2, 4, ... vanish. Such an orbit is
*half-wave symmetric* here when those coefficients are below SYMMETRY_TOL of the orbit (in
the norm with velocities divided by omega; on the Aster 570 envelope they are 2e-16).

**The harmonic-balance Jacobian splits by harmonic parity.** J(theta) = Df(x(theta)) is even
in x, so J(theta + pi) = J(theta); the Jacobian entry sum_s P[k, s] J_s E[s, l] of harmonics
h_k, h_l gets the factor (-1)^(h_k + h_l) over the second half period, and vanishes unless h_k
and h_l have the same parity. The omega column (D C), the omega_s column (df/d omega_s is odd
in x) and the phase row (b_1 of w_j) are odd. With the unknowns and equations of each
system ordered by parity (the same permutation of rows and columns, which keeps the
determinant) the system is diag(M_odd, M_even), so

    det M = det M_odd det M_even,     M x = r  <=>  M_odd x_odd = r_odd, M_even x_even = r_even.

M_odd has n_states 2 ceil(H/2) + 1 or + 2 rows (omega; and omega_s with a border), M_even
n_states (2 floor(H/2) + 1): at H = 5 and 20 states 122 and 100 instead of 222, a quarter of
the LU flops; the same-parity sums need the Jacobian at the first half of the samples only
(twice their sum). The residual is the full one. A matrix of this kind is
:class:`HalfWaveJacobian`; ``toarray()`` gives the dense one.

**Newton in the symmetric subspace.** The symmetric orbits form an invariant subspace of
the Newton map (its residual's even part vanishes there, and M_even only maps even parts),
so the Newton iterations, chord steps and tangents of a symmetric family are solved with
M_odd alone (:meth:`HalfWaveFactors.solve_symmetric`), from a start whose even
coefficients are set to zero (:func:`symmetric_part`; they were below SYMMETRY_TOL of it):
the iterates stay exactly symmetric, where the whole system's solve would add
rounding-sized even parts. M_even is then formed and factored only where its determinant's
sign is asked for (once per continuation step: the branch-point test, det M_even changes
sign at a symmetry-breaking branch point as det M does) or a solve with a right-hand side of
either parity (:meth:`HalfWaveFactors.solve`) needs it.

**The monodromy is the square of the half-period one**: A(t + T/2) = Df(-x(t)) = A(t), so
Phi(T) = Phi(T/2)^2 (:func:`half_period_monodromy`), with the same Magnus steps over the
first half period.

Where the orbit is not symmetric (a family switched at a symmetry-breaking branch point, a
start from time integration before its first correction), or the phase condition or the
samples do not allow the split, the dense systems and the full monodromy are used.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from conductor_cli.engine.harmonic_balance import HarmonicBalance
from conductor_cli.engine.linear_solver import factor_structured, lu_with_sign, solve_lu
from conductor_cli.engine.structured_jacobian import (
    StructuredJacobian,
    structured_from_samples,
    structured_jacobian,
    without_frequency,
)
from conductor_cli.engine.structured_jacobian import bordered as structured_bordered
from conductor_cli.engine.structured_jacobian import (
    without_parameter as structured_without_parameter,
)

#: largest even-harmonic part of a half-wave symmetric orbit, relative to the orbit (the
#: coefficients' Frobenius norm with velocity rows divided by omega)
SYMMETRY_TOL = 1e-12


@functools.lru_cache(maxsize=32)
def parity_columns(harmonics: int) -> tuple[np.ndarray, np.ndarray]:
    """(the coefficient columns of odd harmonics, those of even ones incl. the mean) in the
    layout [a_0, a_1, b_1, ..., a_H, b_H]: column 2h - 1 and 2h hold harmonic h."""
    h = np.arange(1, harmonics + 1)
    odd = np.sort(np.concatenate([2 * h[h % 2 == 1] - 1, 2 * h[h % 2 == 1]]))
    even = np.sort(np.concatenate([[0], 2 * h[h % 2 == 0] - 1, 2 * h[h % 2 == 0]]))
    odd.flags.writeable = even.flags.writeable = False
    return odd, even


def splits(hb: HarmonicBalance) -> bool:
    """Whether ``hb``'s systems can split by parity: an even number of samples (sample
    s + Ns/2 at theta + pi) and the phase condition on an odd-harmonic coefficient."""
    return _splits(hb.harmonics, hb.n_samples, int(hb.phase_index % hb.K))


@functools.lru_cache(maxsize=64)
def _splits(harmonics: int, n_samples: int, phase_column: int) -> bool:
    return n_samples % 2 == 0 and phase_column in set(parity_columns(harmonics)[0].tolist())


@dataclass(frozen=True)
class _Layout:
    """The index sets and weights of one balance's split (cached by :func:`_layout`)."""

    odd_positions: np.ndarray  # the odd block's dense rows / columns (then n, n + 1)
    even_positions: np.ndarray
    even_per_state: int  # even-harmonic coefficients of a state (the mean included)
    blocks: tuple  # per parity: (columns, the half-period weights, the rows and columns
    #                of the omega D entries in the block, their D values)
    phase: int  # the phase row's 1 in the odd block (flat position)


@functools.lru_cache(maxsize=32)
def _layout(harmonics: int, n_samples: int, n_states: int, phase_index: int) -> _Layout:
    from conductor_cli.engine.harmonic_balance import (
        derivative_matrix,
        fourier_basis,
        projection_matrix,
    )

    K, half = 2 * harmonics + 1, n_samples // 2
    E = fourier_basis(harmonics, 2.0 * np.pi * np.arange(n_samples) / n_samples)[:half]
    P = projection_matrix(harmonics, n_samples)[:, :half]
    D = derivative_matrix(harmonics)
    base = K * np.arange(n_states)[:, None]
    odd, even = parity_columns(harmonics)
    blocks, phase = [], 0
    for cols in (odd, even):
        k = cols.size
        G = (2.0 * P.T[:, cols, None] * E[:, None, cols]).reshape(half, k * k)
        m = n_states * k
        Db = D[np.ix_(cols, cols)]
        r, c = np.nonzero(Db)
        a = np.arange(n_states)[:, None]
        rows, columns = (a * k + r[None, :]).ravel(), (a * k + c[None, :]).ravel()
        blocks.append((cols, G, rows, columns, np.tile(Db[r, c], n_states)))
        if cols is odd:
            width = m + 2  # (the omega and omega_s columns)
            j, col = divmod(phase_index, K)
            phase = m * width + j * k + int(np.flatnonzero(cols == col)[0])
    n = n_states * K
    out = _Layout(np.concatenate([(base + odd[None, :]).ravel(), [n, n + 1]]),
                  (base + even[None, :]).ravel(), int(even.size), tuple(blocks), phase)
    for a in (out.odd_positions, out.even_positions):
        a.flags.writeable = False
    return out


def _layout_of(hb: HarmonicBalance) -> _Layout:
    return _layout(hb.harmonics, hb.n_samples, hb.n_states, int(hb.phase_index))


def is_half_wave_symmetric(hb: HarmonicBalance, z: np.ndarray) -> bool:
    """True for a real z whose even-harmonic coefficients are below SYMMETRY_TOL of the orbit
    (velocity rows divided by omega), in a harmonic balance that :func:`splits`."""
    if np.iscomplexobj(z) or not splits(hb):
        return False
    layout, omega, d = _layout_of(hb), float(z[-1]), hb.model.d
    split, even_split = d * hb.K, d * layout.even_per_state
    pos, vel = z[:split], z[split:-1]  # positions, then velocities (state-major)
    e = z[layout.even_positions]
    ep, ev = e[:even_split], e[even_split:]
    scale = 1.0 / (omega * omega) if omega > 0 else 1.0
    size = float(pos @ pos + scale * (vel @ vel))
    even = float(ep @ ep + scale * (ev @ ev))
    return bool(np.isfinite(size)) and even <= SYMMETRY_TOL**2 * size


def dense_positions(hb: HarmonicBalance) -> tuple[np.ndarray, np.ndarray]:
    """(the odd block's positions among the dense rows / columns: its coefficients, state
    by state, then omega (the phase row) and omega_s (a border row), the even block's)."""
    layout = _layout_of(hb)
    return layout.odd_positions, layout.even_positions


class _EvenBlock:
    """The even block of one Jacobian (dense, or structured), formed by ``build()`` and
    factored on first use only (:class:`HalfWaveJacobian`): a Newton iteration in the
    symmetric subspace never needs it, a continuation step's determinant sign once."""

    def __init__(self, build):
        self._build = build

    @functools.cached_property
    def matrix(self) -> np.ndarray | StructuredJacobian:
        """M_even."""
        return self._build()

    @functools.cached_property
    def factors(self):
        """(factors with ``solve``, sign(det M_even)), None when it is numerically singular."""
        return _factor_block(self.matrix)


@dataclass(frozen=True)
class _DenseBlockFactors:
    lu: np.ndarray
    piv: np.ndarray

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        return solve_lu(self.lu, self.piv, rhs)


def _factor_block(M):
    """(factors with ``solve(rhs)``, sign(det M)) of a dense block (LAPACK LU) or a
    structured one (the Schur complement of linear_solver.py); None when singular."""
    if isinstance(M, np.ndarray):
        f = lu_with_sign(M)
        return None if f is None else (_DenseBlockFactors(f[0], f[1]), f[2])
    f = factor_structured(M)
    return None if f is None else (f, f.det_sign)


def _block_without_parameter(M):
    return M[:, :-1] if isinstance(M, np.ndarray) else structured_without_parameter(M)


def _block_bordered(M, row: np.ndarray):
    return (np.vstack([M, row]) if isinstance(M, np.ndarray)
            else structured_bordered(M, row))


def _parity_block(hb: HarmonicBalance, J: np.ndarray, omega: float, block,
                  out: np.ndarray | None = None) -> np.ndarray:
    """-sum_s 2 P_b[:, s] J_s E_b[s, :] over the first half of the samples (the parity's
    coefficients; J (n_states^2, half) the Jacobian there, the weights in ``block``) + omega
    D on the diagonal blocks: shape (m, m), m = n_states times the parity's coefficients,
    written into ``out`` (an (m, m) view) when given."""
    cols, G, rows, columns, dvals = block
    ns, k = hb.n_states, cols.size
    m = ns * k
    T = (J @ G).reshape(ns, ns, k, k)
    A = np.empty((m, m)) if out is None else out
    np.negative(T.transpose(0, 2, 1, 3), out=A.reshape(ns, k, ns, k))
    A[rows, columns] += omega * dvals
    return A


@dataclass(frozen=True)
class HalfWaveJacobian:
    """dF/d[z, omega_s] at a half-wave symmetric orbit as its parity blocks (module docs), or
    a system made of it: without the omega_s column (``parameter`` False) or with a border
    row (``border``, dense ordering). ``odd`` holds the odd coefficients' rows, the phase
    row (and the border) by the odd coefficients' columns, omega (and omega_s); the even
    coefficients' block (:attr:`even`) is formed when first needed, from the Jacobian at
    the samples kept in ``even_block`` (shared by the systems made of this one). ``hb``,
    ``z`` and ``omega_s`` give :meth:`toarray`. The blocks are dense arrays
    (:func:`half_wave_jacobian`) or structured systems (:func:`structured_half_wave_jacobian`,
    the structured solver's)."""

    odd: np.ndarray | StructuredJacobian
    even_block: _EvenBlock
    hb: HarmonicBalance
    z: np.ndarray
    omega_s: float
    parameter: bool = True
    border: np.ndarray | None = None

    @property
    def even(self) -> np.ndarray:
        """M_even (formed on first use)."""
        return self.even_block.matrix

    @property
    def shape(self) -> tuple[int, int]:
        n = self.hb.n_unknowns
        return (n + (self.border is not None), n + self.parameter)

    def toarray(self) -> np.ndarray:
        """The dense matrix this stands for (its off-parity blocks included)."""
        _, A = self.hb.residual_and_jacobian(self.z, self.omega_s)
        if not self.parameter:
            A = A[:, :-1]
        return A if self.border is None else np.vstack([A, self.border])

    def without_parameter(self) -> HalfWaveJacobian:
        """dF/dz: the odd block without its omega_s column."""
        return HalfWaveJacobian(_block_without_parameter(self.odd), self.even_block, self.hb,
                                self.z, self.omega_s, parameter=False)

    def bordered(self, row: np.ndarray):
        """[A; row]: the row's odd part bordering the odd block, or the whole bordered system
        (dense, or structured for structured blocks) when its even part is above
        SYMMETRY_TOL of it (a direction that breaks the symmetry)."""
        r = np.asarray(row, dtype=float).reshape(-1)
        odd_pos, even_pos = dense_positions(self.hb)
        if float(np.linalg.norm(r[even_pos])) > SYMMETRY_TOL * float(np.linalg.norm(r)):
            if isinstance(self.odd, np.ndarray):
                return np.vstack([self.toarray(), r])
            whole = structured_jacobian(self.hb, self.z, self.omega_s)
            return structured_bordered(whole if self.parameter
                                       else structured_without_parameter(whole), r)
        columns = odd_pos[:self.odd.shape[1]]  # (omega_s's only with the parameter column)
        return HalfWaveJacobian(_block_bordered(self.odd, r[columns]), self.even_block,
                                self.hb, self.z, self.omega_s, self.parameter,
                                border=r[None, :].copy())

    def factor(self) -> HalfWaveFactors | None:
        """Factors of a square system (None when the odd block is numerically singular; the
        even block is factored when a solve or the determinant's sign first needs it)."""
        lo = _factor_block(self.odd)
        if lo is None:
            return None
        odd_pos, even_pos = dense_positions(self.hb)
        size = self.odd.shape[0] + even_pos.size
        return HalfWaveFactors(lo[0], complex(lo[1]) if np.iscomplexobj(lo[1])
                               else float(lo[1]), self.even_block,
                               odd_pos[:self.odd.shape[0]], even_pos, size)


@dataclass(frozen=True)
class HalfWaveFactors:
    """The odd block's factors and the even block (factored on first use)."""

    odd: object  # factors with solve(rhs): a dense LU or structured factors
    odd_sign: float
    even_block: _EvenBlock
    odd_positions: np.ndarray
    even_positions: np.ndarray
    size: int

    @property
    def det_sign(self) -> float:
        """sign(det M_odd det M_even) = sign(det M); 0.0 when M_even is numerically
        singular (det M = 0 to the LU's precision)."""
        even = self.even_block.factors
        if even is None:
            return 0.0
        sign = self.odd_sign * even[1]
        return float(np.real(sign)) if abs(np.imag(sign)) < 1e-12 else sign

    def solve(self, rhs: np.ndarray) -> np.ndarray | None:
        """x with M x = rhs (dense ordering); None when the result is not finite or M_even
        is numerically singular."""
        even = self.even_block.factors
        if even is None:
            return None
        xo = self.odd.solve(rhs[self.odd_positions])
        xe = even[0].solve(rhs[self.even_positions])
        if xo is None or xe is None:
            return None
        x = np.empty(self.size, dtype=np.result_type(rhs, xo, xe))
        x[self.odd_positions], x[self.even_positions] = xo, xe
        return x if np.all(np.isfinite(x)) else None

    def solve_symmetric(self, rhs: np.ndarray) -> np.ndarray | None:
        """The solution in the symmetric subspace: the odd block's solve, the even part zero
        (module docs). Only for right-hand sides of that subspace, whose even part is zero or
        rounding: a Newton update, chord step or tangent of a symmetric orbit (the callers
        in engine/problem.py); the even part is dropped unexamined (near convergence it is
        not small relative to the odd part, only to the terms of the residual), so any other
        right-hand side takes :meth:`solve`. The even block is not formed. None when the
        result is not finite."""
        xo = self.odd.solve(rhs[self.odd_positions])
        if xo is None:
            return None
        x = np.zeros(self.size, dtype=np.result_type(rhs, xo))
        x[self.odd_positions] = xo
        return x if np.all(np.isfinite(x)) else None


def symmetric_part(hb: HarmonicBalance, z: np.ndarray) -> np.ndarray:
    """z with its even-harmonic coefficients set to zero (a copy): the symmetric orbit a
    Newton iteration in the symmetric subspace starts from."""
    out = np.array(z, dtype=float)
    out[_layout_of(hb).even_positions] = 0.0
    return out


def symmetric_start(hb: HarmonicBalance, z: np.ndarray) -> np.ndarray:
    """The start of a Newton iteration in the symmetric subspace (module docs): the
    symmetric part of a half-wave symmetric z (:func:`symmetric_part`), else z itself."""
    return symmetric_part(hb, z) if is_half_wave_symmetric(hb, z) else z


def half_wave_jacobian(hb: HarmonicBalance, z: np.ndarray, omega_s: float
                       ) -> tuple[np.ndarray, HalfWaveJacobian]:
    """(F, dF/d[z, omega_s] as parity blocks) at a half-wave symmetric z (module docs): the
    same F as :meth:`HarmonicBalance.residual`, the blocks from the Jacobian at the first
    half of the samples (the even one formed when first needed)."""
    C, omega = hb.split(z)
    ns, half = hb.n_states, hb.n_samples // 2
    layout = _layout_of(hb)
    X = hb.samples(C)
    dCdtheta = C @ hb.D.T
    R = omega * dCdtheta - hb.model.rhs(X, omega_s) @ hb.P.T
    F = np.concatenate([R.ravel(), [C[hb.model.lock_in_index, 2]]])
    J = hb.model.jacobian(X[:, :half], omega_s).reshape(half, ns * ns).T
    cols = layout.blocks[0][0]
    m = ns * cols.size
    A = np.zeros((m + 1, m + 2))
    _parity_block(hb, J, omega, layout.blocks[0], out=A[:m, :m])
    A[:m, m] = dCdtheta[:, cols].ravel()
    A[:m, m + 1] = -(hb.model.rhs_omega_s_derivative(X, omega_s) @ hb.P[cols].T).ravel()
    A.reshape(-1)[layout.phase] = 1.0
    even = functools.partial(_parity_block, hb, J, float(omega), layout.blocks[1])
    return F, HalfWaveJacobian(A, _EvenBlock(even), hb, z, float(omega_s))


@dataclass(frozen=True, eq=False)
class ParityBalance:
    """The harmonic-balance operators of one parity at a half-wave symmetric orbit, for the
    structured Jacobian (structured_jacobian.structured_from_samples): the parity's
    coefficients (``columns`` of the layout [a_0, a_1, b_1, ...]), the first half of the
    samples with the projection doubled (P_b = 2 P[columns, :Ns/2], E_b = E[:Ns/2, columns]:
    the same-parity sums of the module docs), D restricted to the parity, the phase row on
    b_1 (its position among the odd columns; the even system drops it)."""

    hb: HarmonicBalance
    odd: bool

    def __post_init__(self):
        hb = self.hb
        half = hb.n_samples // 2
        cols = parity_columns(hb.harmonics)[0 if self.odd else 1]
        object.__setattr__(self, "columns", cols)
        object.__setattr__(self, "P", 2.0 * hb.P[cols, :half])
        object.__setattr__(self, "E", hb.E[:half][:, cols])
        object.__setattr__(self, "D", hb.D[np.ix_(cols, cols)])
        phase = int(np.flatnonzero(cols == hb.phase_index % hb.K)[0]) if self.odd else 0
        object.__setattr__(self, "phase_index", hb.model.lock_in_index * cols.size + phase)

    @property
    def model(self):
        return self.hb.model

    @property
    def K(self) -> int:
        return int(self.columns.size)

    @property
    def n_samples(self) -> int:
        return self.hb.n_samples // 2

    @property
    def n_states(self) -> int:
        return self.hb.n_states


@functools.lru_cache(maxsize=16)
def parity_balance(hb: HarmonicBalance, odd: bool) -> ParityBalance:
    """The :class:`ParityBalance` of ``hb`` (one per balance and parity)."""
    return ParityBalance(hb, odd)


def structured_half_wave_jacobian(hb: HarmonicBalance, z: np.ndarray, omega_s: float
                                  ) -> tuple[np.ndarray, HalfWaveJacobian]:
    """(F, dF/d[z, omega_s] as parity blocks in structured form) at a half-wave symmetric z:
    the structured solver's systems split as :func:`half_wave_jacobian` splits the dense
    ones. Each block is the structured Jacobian of its parity's operators
    (:class:`ParityBalance`) at the first half of the orbit's samples; the even one without
    the omega and omega_s columns and the phase row, formed when first needed."""
    C, omega = hb.split(z)
    F = hb.residual(z, omega_s)
    X = hb.samples(C)[:, :hb.n_samples // 2]
    view = parity_balance(hb, True)
    odd = structured_from_samples(view, C[:, view.columns], omega, X, omega_s)

    def even():
        ev = parity_balance(hb, False)
        return without_frequency(structured_from_samples(ev, C[:, ev.columns], omega, X,
                                                         omega_s))

    return F, HalfWaveJacobian(odd, _EvenBlock(even), hb, z, float(omega_s))


def half_period_monodromy(monodromy, period: float, steps: int) -> np.ndarray:
    """Phi(T) = Phi(T/2)^2 from ``monodromy(period, steps)`` (the propagator over [0, period]
    in ``steps`` steps) over the first half period with steps / 2 steps: the same Magnus steps
    as the whole period's (module docs; ``steps`` even)."""
    phi = monodromy(0.5 * period, steps // 2)
    return phi @ phi


__all__ = ["SYMMETRY_TOL", "HalfWaveFactors", "HalfWaveJacobian", "ParityBalance",
           "dense_positions",
           "half_period_monodromy", "half_wave_jacobian", "is_half_wave_symmetric",
           "parity_balance", "parity_columns", "splits", "structured_half_wave_jacobian",
           "symmetric_part", "symmetric_start"]
