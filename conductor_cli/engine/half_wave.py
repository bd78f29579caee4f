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
(twice their sum). The residual is the full one. The even block is solved too (its
right-hand side is rounding-sized at a symmetric orbit), so an iteration is the dense one
up to the rounding of the blocks left out; det M_even changes sign at a symmetry-breaking
branch point, as det M does. A matrix of this kind is :class:`HalfWaveJacobian`;
``toarray()`` gives the dense one.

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
from conductor_cli.engine.linear_solver import lu_with_sign, solve_lu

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
    blocks: tuple  # per parity: (columns, the half-period weights, the flat positions of
    #                the omega D entries in the block, their D values)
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
        width = m + 2 if cols is odd else m  # (omega, omega_s columns)
        Db = D[np.ix_(cols, cols)]
        r, c = np.nonzero(Db)
        a = np.arange(n_states)[:, None]
        flat = ((a * k + r[None, :]) * width + a * k + c[None, :]).ravel()
        blocks.append((cols, G, flat, np.tile(Db[r, c], n_states)))
        if cols is odd:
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


@dataclass(frozen=True)
class HalfWaveJacobian:
    """dF/d[z, omega_s] at a half-wave symmetric orbit as its parity blocks (module docs), or
    a system made of it: without the omega_s column (``parameter`` False) or with a border
    row (``border``, dense ordering). ``odd`` holds the odd coefficients' rows, the phase
    row (and the border) by the odd coefficients' columns, omega (and omega_s); ``even`` the
    even coefficients'. ``hb``, ``z`` and ``omega_s`` give :meth:`toarray`."""

    odd: np.ndarray
    even: np.ndarray
    hb: HarmonicBalance
    z: np.ndarray
    omega_s: float
    parameter: bool = True
    border: np.ndarray | None = None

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
        return HalfWaveJacobian(self.odd[:, :-1], self.even, self.hb, self.z, self.omega_s,
                                parameter=False)

    def bordered(self, row: np.ndarray) -> HalfWaveJacobian | np.ndarray:
        """[A; row]: the row's odd part bordering the odd block, or the dense bordered matrix
        when its even part is above SYMMETRY_TOL of it (a direction that breaks the
        symmetry)."""
        r = np.asarray(row, dtype=float).reshape(-1)
        odd_pos, even_pos = dense_positions(self.hb)
        if float(np.linalg.norm(r[even_pos])) > SYMMETRY_TOL * float(np.linalg.norm(r)):
            return np.vstack([self.toarray(), r])
        return HalfWaveJacobian(np.vstack([self.odd, r[odd_pos]]), self.even, self.hb,
                                self.z, self.omega_s, border=r[None, :].copy())

    def factor(self) -> HalfWaveFactors | None:
        """LU factors of a square system (None when a block is numerically singular)."""
        lo, le = lu_with_sign(self.odd), lu_with_sign(self.even)
        if lo is None or le is None:
            return None
        odd_pos, even_pos = dense_positions(self.hb)
        size = self.odd.shape[0] + self.even.shape[0]
        return HalfWaveFactors(lo[:2], le[:2], float(lo[2] * le[2]), odd_pos[:self.odd.shape[0]],
                               even_pos, size)


@dataclass(frozen=True)
class HalfWaveFactors:
    """The two blocks' LU factors; ``det_sign`` = sign(det M_odd det M_even) = sign(det M)."""

    odd_lu: tuple
    even_lu: tuple
    det_sign: float
    odd_positions: np.ndarray
    even_positions: np.ndarray
    size: int

    def solve(self, rhs: np.ndarray) -> np.ndarray | None:
        """x with M x = rhs (dense ordering); None when the result is not finite."""
        x = np.empty(self.size, dtype=np.result_type(rhs, float))
        x[self.odd_positions] = solve_lu(*self.odd_lu, rhs[self.odd_positions])
        x[self.even_positions] = solve_lu(*self.even_lu, rhs[self.even_positions])
        return x if np.all(np.isfinite(x)) else None


def half_wave_jacobian(hb: HarmonicBalance, z: np.ndarray, omega_s: float
                       ) -> tuple[np.ndarray, HalfWaveJacobian]:
    """(F, dF/d[z, omega_s] as parity blocks) at a half-wave symmetric z (module docs): the
    same F as :meth:`HarmonicBalance.residual`, the blocks from the Jacobian at the first
    half of the samples."""
    C, omega = hb.split(z)
    ns, half = hb.n_states, hb.n_samples // 2
    layout = _layout_of(hb)
    X = hb.samples(C)
    dCdtheta = C @ hb.D.T
    R = omega * dCdtheta - hb.model.rhs(X, omega_s) @ hb.P.T
    F = np.concatenate([R.ravel(), [C[hb.model.lock_in_index, 2]]])
    J = hb.model.jacobian(X[:, :half], omega_s).reshape(half, ns * ns).T
    blocks = []
    for cols, G, flat, dvals in layout.blocks:
        k = cols.size
        T = (J @ G).reshape(ns, ns, k, k)
        m = ns * k
        odd = cols is layout.blocks[0][0]
        A = np.zeros((m + 1, m + 2) if odd else (m, m))
        block = A[:m, :m].reshape(ns, k, ns, k)
        np.negative(T.transpose(0, 2, 1, 3), out=block)
        A.reshape(-1)[flat] += omega * dvals  # + omega D on the diagonal blocks
        if odd:
            A[:m, m] = dCdtheta[:, cols].ravel()
            A[:m, m + 1] = -(hb.model.rhs_omega_s_derivative(X, omega_s) @ hb.P[cols].T).ravel()
            A.reshape(-1)[layout.phase] = 1.0
        blocks.append(A)
    return F, HalfWaveJacobian(blocks[0], blocks[1], hb, z, float(omega_s))


def half_period_monodromy(monodromy, period: float, steps: int) -> np.ndarray:
    """Phi(T) = Phi(T/2)^2 from ``monodromy(period, steps)`` (the propagator over [0, period]
    in ``steps`` steps) over the first half period with steps / 2 steps: the same Magnus steps
    as the whole period's (module docs; ``steps`` even)."""
    phi = monodromy(0.5 * period, steps // 2)
    return phi @ phi


__all__ = ["SYMMETRY_TOL", "HalfWaveFactors", "HalfWaveJacobian", "dense_positions",
           "half_period_monodromy", "half_wave_jacobian", "is_half_wave_symmetric",
           "parity_columns", "splits"]
