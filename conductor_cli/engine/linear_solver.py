"""Linear solves of the continuation's (bordered) harmonic-balance systems: dense LU or the
block-diagonal + low-rank structure of :mod:`structured_jacobian` (Schur complement).

Structured solve (derivation: docs/continuation.md, section 8). With the modal unknowns x_m,
the rest x_r and the auxiliary y = W^T x_m, the system

    [[A0 + U W^T, B], [Cr, Arr]] [x_m; x_r] = [b_m; b_r]

is equivalent to the augmented system [[A0, L], [-R^T, diag(I, Arr)]] with L = [U, B],
R = [-W, Cr^T]; eliminating x_m = A0^-1 (b_m - L xi), xi = [y; x_r], leaves the capacitance
system

    (diag(I, Arr) - R^T A0^-1 L) xi = [0; b_r] - R^T A0^-1 b_m

of size Ns + 2nK + (2n + 2)K + 2, independent of N, and det = det(A0) det(capacitance).
Cost per factorisation O(N K^2 (K + r) + N K r^2 + r^3), r the capacitance size: linear in N.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.linalg import lu_solve
from scipy.linalg.lapack import get_lapack_funcs

from conductor_cli.engine.harmonic_balance import HarmonicBalance
from conductor_cli.engine.settings import LINEAR_SOLVERS
from conductor_cli.engine.structured_jacobian import (
    StructuredJacobian,
    bordered,
    structured_jacobian,
    without_parameter,
)

STRUCTURED_MIN_MODES = 6  # auto: structured from this many beam modes (bench/run.py solver)


def dense_factor_flops(beam_modes: int, damper_masses: int, K: int) -> float:
    """(2/3) n^3: the LU of the dense bordered system, n = (2N + 2n + 2) K + 2 unknowns."""
    return (2.0 / 3.0) * ((2 * beam_modes + 2 * damper_masses + 2) * K + 2) ** 3


def structured_factor_flops(beam_modes: int, damper_masses: int, K: int,
                            n_samples: int) -> float:
    """The structured factorisation's leading flops (module docstring), r the capacitance
    width Ns + 2nK + (2n + 2)K + 2: (2/3) r^3 for its LU, 2 r^2 (2NK) to form it from
    A0^-1 L, 2 N (2K)^2 r for A0^-1 L and 2 N (2K)^3 for the block inverses."""
    r = n_samples + 2 * damper_masses * K + (2 * damper_masses + 2) * K + 2
    b = 2 * K
    return ((2.0 / 3.0) * r**3 + 2.0 * r * r * beam_modes * b
            + 2.0 * beam_modes * b * b * r + 2.0 * beam_modes * b**3)


def resolve_linear_solver(setting: str, beam_modes: int, damper_masses: int = 1,
                          K: int = 21, n_samples: int = 44) -> str:
    """'dense' or 'structured' for the solver setting and the model's size. 'auto' is
    structured from STRUCTURED_MIN_MODES beam modes where its factorisation takes fewer
    flops than the dense LU (:func:`structured_factor_flops`, :func:`dense_factor_flops`):
    each damper mass widens the capacitance by 4K, so with the four masses of a
    Stockbridge damper's modal model the dense LU stays cheaper up to about 12 modes at
    H = 5 (measured, docs/performance.md Sec. 8j)."""
    if setting not in LINEAR_SOLVERS:
        raise ValueError(f"linear solver {setting!r} not in {LINEAR_SOLVERS}")
    if setting == "auto":
        cheaper = (structured_factor_flops(beam_modes, damper_masses, K, n_samples)
                   < dense_factor_flops(beam_modes, damper_masses, K))
        return "structured" if beam_modes >= STRUCTURED_MIN_MODES and cheaper else "dense"
    return setting


@dataclass(frozen=True)
class StructuredFactors:
    """Factorisation of a square :class:`StructuredJacobian`: block inverses of A0, A0^-1 L,
    the capacitance LU and sign(det) of the dense matrix the system stands for."""

    system: StructuredJacobian
    block_inverse: np.ndarray
    left_solved: np.ndarray
    right_t: np.ndarray
    capacitance_lu: tuple
    sign: float

    @property
    def det_sign(self) -> float:
        """sign(det) of the dense matrix the system stands for (the factor interface of
        :class:`conductor_cli.engine.problem.LUFactors`)."""
        return self.sign

    def solve(self, rhs: np.ndarray) -> np.ndarray | None:
        """x with J x = rhs (dense ordering); None when the result is not finite."""
        return solve_structured(self, rhs)

    def solve_symmetric(self, rhs: np.ndarray) -> np.ndarray | None:
        """:meth:`solve` (a whole structured system, not split by the half-wave symmetry: the
        interface of :class:`conductor_cli.engine.half_wave.HalfWaveFactors`)."""
        return solve_structured(self, rhs)


def lu_with_sign(M: np.ndarray):
    """(lu, piv, sign(det M)) by LAPACK's LU (getrf: the factors of scipy's lu_factor, bit
    for bit), or None when M is numerically singular (a zero or non-finite pivot). The sign
    is diag/|diag|, so complex matrices work too. getrf is called directly: lu_factor's
    singular-matrix warning, silenced here by warnings.catch_warnings, cost twice the LU
    itself on the 100-200 unknowns of an envelope window (Python's warning filters)."""
    getrf, = get_lapack_funcs(("getrf",), (M,))
    lu, piv, info = getrf(M)
    if info < 0:
        raise ValueError(f"getrf: argument {-info} is illegal")
    if info > 0 or not np.isfinite(lu).all():  # an exactly zero pivot, or overflow
        return None
    diag = lu.diagonal()
    swaps = int(np.count_nonzero(piv != np.arange(piv.size)))
    sign = np.prod(diag / np.abs(diag)) * (-1.0) ** swaps
    return lu, piv, sign


def solve_lu(lu: np.ndarray, piv: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """x with M x = rhs from M's factors (lu, piv) of :func:`lu_with_sign`: LAPACK's getrs
    (what scipy's lu_solve calls, the same bits, without its wrapper: 6 instead of 25 us on
    122 unknowns); a complex right-hand side with real factors through lu_solve."""
    if np.iscomplexobj(rhs) and not np.iscomplexobj(lu):
        return lu_solve((lu, piv), rhs, check_finite=False)
    getrs, = get_lapack_funcs(("getrs",), (lu, rhs))
    x, info = getrs(lu, piv, rhs)
    if info < 0:
        raise ValueError(f"getrs: argument {-info} is illegal")
    return x


def factor_structured(J: StructuredJacobian) -> StructuredFactors | None:
    """Factor a square structured system; None when it is numerically singular."""
    if J.shape[0] != J.shape[1]:
        raise ValueError(f"structured system is not square: {J.shape}")
    if not np.all(np.isfinite(J.blocks)):  # a diverged Newton iterate: no factorisation
        return None
    sign_blocks, _ = np.linalg.slogdet(J.blocks)
    if np.any(sign_blocks == 0):
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        inv = np.linalg.inv(J.blocks)
    if not np.all(np.isfinite(inv)):
        return None
    nb, k2 = J.blocks.shape[:2]
    r = J.low_left.shape[2]
    left = np.concatenate([J.low_left, J.modal_rest], axis=2)
    right = np.concatenate([-J.low_right, J.rest_modal.transpose(1, 2, 0)], axis=2)
    left_solved = inv @ left
    width = left.shape[2]
    cap = np.zeros((width, width), dtype=np.result_type(inv, J.rest_rest))
    cap[:r, :r] = np.eye(r)
    cap[r:, r:] = J.rest_rest
    cap -= right.reshape(nb * k2, width).T @ left_solved.reshape(nb * k2, width)
    f = lu_with_sign(cap)
    if f is None:
        return None
    sign = complex(np.prod(sign_blocks)) * f[2]
    sign = float(np.real(sign)) if abs(np.imag(sign)) < 1e-12 else sign
    right_t = np.ascontiguousarray(right.reshape(nb * k2, width).T, dtype=cap.dtype)
    left_2d = left_solved.reshape(nb * k2, width)
    return StructuredFactors(J, inv, left_2d, right_t, f[:2], sign)


def solve_structured(f: StructuredFactors, rhs: np.ndarray) -> np.ndarray | None:
    """x with J x = rhs (both in the dense ordering); None when not finite."""
    J = f.system
    b = J.scale_rows(rhs)
    r = J.low_left.shape[2]
    b_m = b[J.modal_index]  # (N, 2K)
    y0 = (f.block_inverse @ b_m[:, :, None])[:, :, 0]
    nb, k2 = y0.shape
    g = np.zeros(f.right_t.shape[0], dtype=np.result_type(b, f.right_t, y0))
    g[r:] = b[J.rest_index]
    g -= f.right_t @ y0.ravel().astype(f.right_t.dtype, copy=False)
    xi = lu_solve(f.capacitance_lu, g, check_finite=False)
    x_m = y0 - (f.left_solved @ xi).reshape(nb, k2)
    x = np.empty(J.shape[1], dtype=x_m.dtype)
    x[J.modal_index] = x_m
    x[J.rest_index] = xi[r:]
    return x if np.all(np.isfinite(x)) else None


def dense_matrix(J: StructuredJacobian) -> np.ndarray:
    """The dense matrix (dense ordering, rows not scaled) a structured system stands for:
    for tests and small systems only (memory N^2)."""
    nr, nc = J.shape
    A = np.zeros((nr, nc), dtype=np.result_type(J.blocks, J.rest_rest))
    mi, ri = J.modal_index, J.rest_index
    rows_r = ri[: J.rest_rest.shape[0]]  # rest rows share the columns' positions
    low = np.einsum("nir,mjr->nimj", J.low_left, J.low_right)
    for i in range(mi.shape[0]):
        A[np.ix_(mi[i], mi.ravel())] = low[i].reshape(mi.shape[1], -1)
        A[np.ix_(mi[i], mi[i])] += J.blocks[i]
        A[np.ix_(mi[i], ri)] = J.modal_rest[i]
    A[np.ix_(rows_r, mi.ravel())] = J.rest_modal.reshape(len(rows_r), -1)
    A[np.ix_(rows_r, ri)] = J.rest_rest
    # undo the row scaling: velocity rows hold M_ww times the dense rows
    M = np.eye(mi.shape[0]) + J.mass_left.T @ (J.mass_weight[:, None] * J.mass_left)
    vel = J.velocity_rows  # (N, K)
    K = vel.shape[1]
    block = A[vel.ravel()].reshape(mi.shape[0], K, nc)
    A[vel.ravel()] = np.linalg.solve(M, block.reshape(mi.shape[0], -1)).reshape(-1, nc)
    return A


@dataclass(frozen=True)
class StructuredSchur:
    """The structured linear solver of :class:`conductor_cli.engine.problem.PeriodicOrbitProblem`
    (its ``linear_solver`` hook, same interface as ``DenseLU``): the harmonic-balance Jacobian
    as a :class:`StructuredJacobian`, bordered by dense rows, factored by the Schur
    complement above (cost linear in the number of beam modes). With ``half_wave``, at a
    half-wave symmetric orbit the systems are split by harmonic parity into two structured
    systems (engine/half_wave.py, ``structured_half_wave_jacobian``), as ``DenseLU`` splits
    the dense ones."""

    name: str = "structured"
    half_wave: bool = False

    def jacobian(self, hb: HarmonicBalance, z: np.ndarray, omega_s: float):
        """F(z; omega_s) and dF/d[z, omega_s] (structured; as its parity blocks with
        ``half_wave`` at a symmetric orbit)."""
        if self.half_wave:
            from conductor_cli.engine.half_wave import (
                is_half_wave_symmetric,
                structured_half_wave_jacobian,
            )
            if is_half_wave_symmetric(hb, z):
                return structured_half_wave_jacobian(hb, z, omega_s)
        return hb.residual(z, omega_s), structured_jacobian(hb, z, omega_s)

    def without_parameter(self, A):
        """dF/dz from dF/d[z, omega_s] (the omega_s column dropped)."""
        return without_parameter(A) if isinstance(A, StructuredJacobian) else (
            A.without_parameter())

    def bordered(self, A, row: np.ndarray):
        """[A; row] for one dense row (length of A's columns)."""
        return bordered(A, np.ravel(row)) if isinstance(A, StructuredJacobian) else (
            A.bordered(row))

    def factor(self, M):
        """Factors of M; None when M is numerically singular."""
        return factor_structured(M) if isinstance(M, StructuredJacobian) else M.factor()

    def symmetric_start(self, hb: HarmonicBalance, z: np.ndarray) -> np.ndarray:
        """The start of a Newton iteration (half_wave.symmetric_start with ``half_wave``)."""
        if not self.half_wave:
            return z
        from conductor_cli.engine.half_wave import symmetric_start
        return symmetric_start(hb, z)
