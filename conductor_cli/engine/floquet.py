"""Floquet multipliers of a periodic orbit from its monodromy matrix.

The monodromy Phi(T) solves the variational equation Phi' = A(t) Phi, Phi(0) = I, with
A(t) = df/dx(x(t)) along the orbit. Here it is built with a Magnus integrator of order 4 or 6
(Gauss-Legendre nodes per step, h = T/M, A_i = A(t_k + c_i h))::

    Phi(T) = prod_k expm(Omega_k)

    order 4 (c = 1/2 -+ sqrt(3)/6):
        Omega = h/2 (A_1 + A_2) + (sqrt(3)/12) h^2 [A_2, A_1]
    order 6 (c = 1/2 - sqrt(15)/10, 1/2, 1/2 + sqrt(15)/10; Blanes, Casas and Ros, BIT 40
    (2000) 434-450, the sixth-order scheme with three Gauss nodes):
        a_1 = h A_2,  a_2 = (sqrt(15) h / 3)(A_3 - A_1),  a_3 = (10 h / 3)(A_3 - 2 A_2 + A_1)
        C_1 = [a_1, a_2],  C_2 = -(1/60) [a_1, 2 a_3 + C_1]
        Omega = a_1 + a_3 / 12 + (1/240) [-20 a_1 - a_3 + C_1, a_2 + C_2]

The global error is O(h^order) (tests/test_continuation.py fits both orders); the product is
formed by pairwise (tree) reduction of batched matrix products. On the Aster 570 envelope
windows (stiff damper modes) order 6 with 64 steps is as accurate as order 4 with 256 at a
quarter of the cost, and 96 steps (the default) ten times more accurate (docs/performance.md,
"The sixth-order monodromy"). An independent check is
``shooting.monodromy_by_variational_equations`` (adaptive Runge-Kutta on the variational
equations).

Because the system is autonomous one multiplier is exactly 1 (the trivial multiplier, the
orbit's own direction); its computed distance from 1 is reported as a confidence measure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: the orders of the Magnus integrators and their Gauss-Legendre nodes on [0, 1]
GAUSS_NODES = {
    4: np.array([0.5 - np.sqrt(3.0) / 6.0, 0.5 + np.sqrt(3.0) / 6.0]),
    6: np.array([0.5 - np.sqrt(15.0) / 10.0, 0.5, 0.5 + np.sqrt(15.0) / 10.0]),
}
MAGNUS_ORDERS = tuple(GAUSS_NODES)


#: float64 unit roundoff: the Taylor remainder bound of :func:`taylor_degree`
UNIT_ROUNDOFF = 2.0**-53
#: the most Taylor terms of :func:`batched_expm` (enough at the scaled norm 1/2)
MAX_TAYLOR_TERMS = 14
#: the Jacobian samples of :func:`magnus_monodromy` are taken in chunks of at most this many
#: bytes (a whole period at once below it: 2 x 256 x n^2 doubles is 32 MB at n = 125, 2.7 GB
#: at n = 820, a 200-mode Aster span; 3 x 96 x n^2 at order 6)
MONODROMY_CHUNK_BYTES = 64 * 2**20


def taylor_degree(norm: float, max_terms: int = MAX_TAYLOR_TERMS) -> int:
    """The smallest degree m (at most ``max_terms``) whose Taylor remainder of exp(X),
    ||X||^(m+1) / (m+1)! / (1 - ||X|| / (m+2)) (a geometric bound on the tail), is below the
    unit roundoff for ||X|| = ``norm`` <= 1/2: 14 at 1/2, 10 at 0.17, 8 at 0.07 (the Magnus
    steps of a lock-in orbit have 1-norms 0.06-0.2)."""
    for m in range(1, max_terms + 1):
        tail = norm ** (m + 1) / math.factorial(m + 1) / (1.0 - norm / (m + 2))
        if tail <= UNIT_ROUNDOFF:
            return m
    return max_terms


def taylor_polynomial(X: np.ndarray, m: int) -> np.ndarray:
    """sum_{k <= m} X^k / k! for a stack (..., n, n) by Paterson-Stockmeyer: with
    s = ceil(sqrt(m)) and B_i = sum_{k < s} X^k / (i s + k)!, p = sum_i B_i (X^s)^i by
    Horner in X^s; s - 1 + floor(m / s) matrix products instead of m - 1 (6 instead of 13 at
    m = 14)."""
    s = max(1, math.ceil(math.sqrt(m)))
    powers = [None, X]  # X^0 = I is added on the diagonal only
    for _ in range(2, s + 1):
        powers.append(powers[-1] @ X)
    coef = [1.0 / math.factorial(k) for k in range(m + 1)]

    def block(i: int) -> np.ndarray:
        terms = range(1, min(s, m - i * s + 1))
        out = (sum(coef[i * s + k] * powers[k] for k in terms) if len(terms)
               else np.zeros_like(X))
        np.einsum("...ii->...i", out)[...] += coef[i * s]
        return out

    r = m // s
    result = block(r)
    for i in range(r - 1, -1, -1):
        result = result @ powers[s] + block(i)
    return result


def batched_expm(mats: np.ndarray, terms: int = MAX_TAYLOR_TERMS) -> np.ndarray:
    """exp(M) for a stack (m, n, n): scaling and squaring with a Taylor polynomial.

    The common scaling 2^-k brings the largest 1-norm below 1/2; the polynomial's degree is
    the smallest whose remainder bound is below the unit roundoff at that norm
    (:func:`taylor_degree`, at most ``terms``; 14 terms at 1/2 leave 0.5^15/15! ~ 2e-17
    relative), evaluated by :func:`taylor_polynomial`.
    """
    norm = float(np.max(np.sum(np.abs(mats), axis=-2))) if mats.size else 0.0
    k = max(0, int(np.ceil(np.log2(norm / 0.5)))) if norm > 0.5 else 0
    X = mats / (2.0**k)
    result = taylor_polynomial(X, taylor_degree(norm / 2.0**k, terms))
    for _ in range(k):
        result = result @ result
    return result


def _commutator(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    return X @ Y - Y @ X


def gauss_nodes(order: int) -> np.ndarray:
    """The Gauss-Legendre nodes on [0, 1] of the Magnus integrator of ``order``; ValueError
    for an order that has none."""
    if order not in GAUSS_NODES:
        raise ValueError(f"Magnus order must be one of {MAGNUS_ORDERS}, not {order}")
    return GAUSS_NODES[order]


def magnus_exponents(A: np.ndarray, h: float, order: int) -> np.ndarray:
    """Omega_k of the module docstring from the Jacobian samples A (m, nodes, ..., n, n) at the
    Gauss nodes of each of m steps of length h."""
    gauss_nodes(order)
    if order == 4:
        A1, A2 = A[:, 0], A[:, 1]
        return 0.5 * h * (A1 + A2) + (np.sqrt(3.0) / 12.0) * h * h * _commutator(A2, A1)
    A1, A2, A3 = A[:, 0], A[:, 1], A[:, 2]
    a1 = h * A2
    a2 = (np.sqrt(15.0) * h / 3.0) * (A3 - A1)
    a3 = (10.0 * h / 3.0) * (A3 - 2.0 * A2 + A1)
    c1 = _commutator(a1, a2)
    c2 = (-1.0 / 60.0) * _commutator(a1, 2.0 * a3 + c1)
    return a1 + a3 / 12.0 + (1.0 / 240.0) * _commutator(-20.0 * a1 - a3 + c1, a2 + c2)


def _node_times(period: float, steps: int, order: int) -> tuple[float, np.ndarray]:
    """(h, the times of the Gauss nodes of every step, step by step: (steps * nodes,))."""
    h = period / steps
    return h, (h * np.arange(steps)[:, None] + h * gauss_nodes(order)[None, :]).ravel()


def magnus_monodromy(
    jacobian_at, period: float, steps: int, scaling: np.ndarray | None = None,
    order: int = 4,
) -> np.ndarray:
    """Monodromy matrix of Phi' = A(t) Phi over [0, period] by the Magnus integrator of
    ``order`` (4 or 6) with ``steps`` steps.

    ``jacobian_at(t)`` takes an array of times (m,) and returns A at those times (m, n, n).
    ``scaling`` (n,) optionally balances the matrices, A -> S A S^-1 with S = diag(scaling),
    before exponentiation (the monodromy is transformed back; multipliers are unchanged).
    """
    h, times = _node_times(period, steps, order)
    q = gauss_nodes(order).size
    n = (scaling.size if scaling is not None  # else one extra sample for the size
         else int(np.asarray(jacobian_at(times[:1])).shape[-1]))
    chunk = max(1, min(steps, MONODROMY_CHUNK_BYTES // (q * 8 * n * n)))
    product = None
    for start in range(0, steps, chunk):  # one chunk of steps at a time (memory)
        stop = min(steps, start + chunk)
        A = jacobian_at(times[q * start: q * stop])
        A = A.reshape(stop - start, q, n, n)
        if scaling is not None:
            A = A * scaling[:, None] / scaling[None, :]
        part = ordered_product(batched_expm(magnus_exponents(A, h, order)))
        product = part if product is None else part @ product
    if scaling is not None:
        product = product / scaling[:, None] * scaling[None, :]
    return product


def magnus_factors(jacobian_at, period: float, steps: int, order: int = 4) -> np.ndarray:
    """The step propagators expm(Omega_k), k = 0..steps-1, of the Magnus integrator of
    ``order`` (module docstring): a stack (steps, ..., n, n). ``jacobian_at`` may return a
    batch of systems, (m, ..., n, n) for m times."""
    h, times = _node_times(period, steps, order)
    A = jacobian_at(times)
    A = A.reshape((steps, gauss_nodes(order).size) + A.shape[1:])
    return batched_expm(magnus_exponents(A, h, order))


def magnus_propagators(jacobian_at, period: float, steps: int, order: int = 4) -> np.ndarray:
    """Phi(t_k) at the step boundaries t_k = k period / steps, k = 0..steps (Phi(0) = I,
    Phi(period) the monodromy), by the Magnus integrator of ``order``: a stack
    (steps + 1, n, n). For small n (a reduced core) the sequential prefix products cost
    little; the monodromy alone is :func:`magnus_monodromy`."""
    factors = magnus_factors(jacobian_at, period, steps, order)
    out = np.empty((steps + 1,) + factors.shape[1:], dtype=factors.dtype)
    out[0] = np.eye(factors.shape[-1])
    for k in range(steps):
        out[k + 1] = factors[k] @ out[k]
    return out


def ordered_product(factors: np.ndarray) -> np.ndarray:
    """F_{m-1} @ ... @ F_1 @ F_0 for a stack (m, n, n), by pairwise reduction."""
    mats = factors
    while mats.shape[0] > 1:
        if mats.shape[0] % 2:
            last = mats[-1:]
            mats = np.concatenate([mats[1:-1:2] @ mats[0:-1:2], last])
        else:
            mats = mats[1::2] @ mats[0::2]
    return mats[0]


@dataclass(frozen=True)
class FloquetResult:
    """Multipliers sorted by decreasing modulus, with the trivial one identified.

    multipliers             all eigenvalues of the monodromy matrix
    trivial_index           index of the multiplier nearest to 1
    floquet_max             largest modulus among the non-trivial multipliers
    trivial_multiplier_error |mu_trivial - 1|
    stability_decided       False where the method knows its multipliers too poorly to decide
                            the stability (a fold pair within its error of the unit circle,
                            reduced_floquet.py); ``stable`` is then the nearest guess
    """

    multipliers: np.ndarray
    trivial_index: int
    stability_decided: bool = True

    @property
    def nontrivial(self) -> np.ndarray:
        return np.delete(self.multipliers, self.trivial_index)

    @property
    def floquet_max(self) -> float:
        nt = self.nontrivial
        return float(np.max(np.abs(nt))) if nt.size else 0.0

    @property
    def trivial_multiplier_error(self) -> float:
        return float(abs(self.multipliers[self.trivial_index] - 1.0))

    @property
    def stable(self) -> bool:
        return self.floquet_max < 1.0

    def crossing_counts(self, imag_tol: float = 1e-9) -> tuple[int, int, int]:
        """Numbers of non-trivial multipliers outside the unit circle that are
        (real and > 1, real and < -1, complex): a diagnostic summary. Bifurcations are
        detected by continuous test functions instead (continuation.py), which a collision of
        two multipliers outside the circle cannot fool."""
        nt = self.nontrivial
        out = np.abs(nt) > 1.0
        real = np.abs(nt.imag) <= imag_tol * np.maximum(1.0, np.abs(nt))
        return (
            int(np.sum(out & real & (nt.real > 0))),
            int(np.sum(out & real & (nt.real < 0))),
            int(np.sum(out & ~real)),
        )


def floquet_from_monodromy(
    monodromy: np.ndarray, flow_direction: np.ndarray | None = None, near: float = 1e-3
) -> FloquetResult:
    """Multipliers of a monodromy matrix; the trivial one is the multiplier nearest 1, or,
    when several lie within ``near`` of 1 (at a fold, next to a Hopf point) and the flow
    direction f(x(0)) is given, the one whose eigenvector is most parallel to it (the trivial
    eigenvector is f(x(0)) itself)."""
    mu = np.linalg.eigvals(monodromy)
    candidates = np.nonzero(np.abs(mu - 1.0) < near)[0]
    if flow_direction is not None and candidates.size > 1:
        mu, vecs = np.linalg.eig(monodromy)
        order = np.argsort(-np.abs(mu), kind="stable")
        mu, vecs = mu[order], vecs[:, order]
        f = np.asarray(flow_direction)  # real, or complex coordinates (reduced_floquet.py)
        f = f / np.linalg.norm(f)
        candidates = np.nonzero(np.abs(mu - 1.0) < near)[0]
        align = [abs(np.vdot(vecs[:, k] / np.linalg.norm(vecs[:, k]), f)) for k in candidates]
        return FloquetResult(multipliers=mu, trivial_index=int(candidates[np.argmax(align)]))
    order = np.argsort(-np.abs(mu), kind="stable")
    mu = mu[order]
    trivial = int(np.argmin(np.abs(mu - 1.0)))
    return FloquetResult(multipliers=mu, trivial_index=trivial)
