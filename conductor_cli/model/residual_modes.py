"""Residual-flexibility modes: the sine modes left out of a basis, condensed at the dampers.

A point damper near a clamp (xi_p << 1) moves with sum_i w_i sin(i pi xi_p), whose terms grow
like i pi xi_p up to i ~ 1/xi_p, so a mode window around the lock-in mode j misses most of
the compliance of the damper's attachment (docs/model.md Sec. 11). Here the omitted modes C
(every sine mode i >= 1 not in the basis) are condensed into one extra basis function per
damper position, the response of the omitted modes to a unit point force at xi_p at the
reference frequency omega_r (a "modal truncation augmentation" vector)::

    b_p(xi) = sum_{i in C} 2 sin(i pi xi_p) sin(i pi xi) / (K_i - omega_r^2),
    K_i = (i pi)^4 + 2 s^2 (i pi)^2

and a Rayleigh-Ritz step in span{b_p}: with the sine coefficients B[p, i] = 2 S_pi /
(K_i - omega_r^2) (i in C), the projected mass and stiffness (the model's normalisation: a
sine mode has unit mass)::

    M_r = B B^T,   K_r = B diag(K) B^T = 2 R + omega_r^2 M_r,
    R[p, q] = sum_{i in C} 2 S_pi S_qi / (K_i - omega_r^2)   (the omitted modes' compliance)

are diagonalised, K_r V = M_r V Lambda, V^T M_r V = I. Each column of V is a residual mode
psi_r = sum_p V[p, r] b_p: unit mass, stiffness Lambda_r, mass- and stiffness-orthogonal to
every sine mode of the basis (it is made of the others), value at damper q
(R V)[q, r]. Because the exact response of the omitted modes to the damper forces at
omega_r lies in the span of the b_p, the Galerkin projection reproduces it exactly there:
the residual modes' compliance at the damper points equals R at omega_r (tested), and near
omega_r it is off by the change of R with frequency. Mid-plane stretching sees a residual
mode through kappa_r = (V^T B diag((i pi)^2) B^T V)[r, r] (exact for one damper position;
for several the off-diagonal terms, small, are left out).

The sums run to i = I (``n_terms``); R uses the closed-form static Green function of the
pinned tensioned beam (below) so that only terms decaying like i^-4 are summed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: sine modes summed for the mass and stretching sums and R's dynamic correction
RESIDUAL_TERMS_MIN = 100_000
#: sine modes summed for the shapes psi_r(xi) (the static part is in closed form; 1024
#: terms are within 2.4e-6 of 4096 on the Aster 570 studies, relative to the largest value)
SHAPE_TERMS = 1024
#: most sine modes in :func:`dynamic_terms` (omega ~ 1e9, far beyond any span's band)
MAX_DYNAMIC_TERMS = 10_000_000


def _real(x):
    return np.real(x)


def static_green(x, y, s):
    """G_0(x, y) = sum_{i >= 1} 2 sin(i pi x) sin(i pi y) / K_i, K_i = (i pi)^4 + 2 s^2 (i pi)^2:
    the static deflection at x of the pinned tensioned beam under a unit point force at y
    (nondimensional, model normalisation). Closed form by partial fractions, with a^2 = 2 s^2::

        1 / (k^2 (k^2 + a^2)) = (1/k^2 - 1/(k^2 + a^2)) / a^2,
        sum 2 sin sin / k^2 = x_< (1 - x_>),
        sum 2 sin sin / (k^2 + a^2) = sinh(a x_<) sinh(a (1 - x_>)) / (a sinh a)

    (the sinh ratio in exponentials of non-positive real part, so that a ~ 1e4 does not
    overflow); for a < 1e-3 the pure-bending form x_< (1 - x_>) (2 x_> - x_>^2 - x_<^2) / 6.
    Broadcasts over x and y; complex-safe (ordered by real part)."""
    x, y = np.asarray(x), np.asarray(y)
    lo = np.where(_real(x) <= _real(y), x, y)
    hi = np.where(_real(x) <= _real(y), y, x)
    a = np.sqrt(2.0) * s
    if abs(a) < 1e-3:
        return lo * (1.0 - hi) * (2.0 * hi - hi**2 - lo**2) / 6.0
    A, B = a * lo, a * (1.0 - hi)
    ratio = (np.exp(A + B - a) - np.exp(A - B - a) - np.exp(-A + B - a)
             + np.exp(-A - B - a)) / (2.0 * (1.0 - np.exp(-2.0 * a)))
    return (lo * (1.0 - hi) - ratio / a) / a**2


def modal_stiffness(i, s):
    """K_i = (i pi)^4 + 2 s^2 (i pi)^2 for sine-mode numbers i."""
    k = np.asarray(i, dtype=float) * np.pi
    return k**4 + 2.0 * s**2 * k**2


@dataclass(frozen=True)
class ResidualModes:
    """The residual modes of a basis (see the module docstring).

    stiffness       Lambda_r (r,): nondimensional K of each unit-mass residual mode
    wavenumber_sq   kappa_r (r,): its weight in the mid-plane stretching
    at_dampers      (n, r): psi_r(xi_q) for each damper q
    position_weights W (2m, r): psi_r = sum_p W[p, r] b_p^low + W[m + p, r] b_p^up over the
                    m distinct positions (the two groups of omitted modes)
    positions       the distinct damper positions xi_p (m,)
    omega_r         the reference frequency (nondimensional)
    compliance      R (m, m): the omitted modes' compliance at omega_r
    """

    stiffness: np.ndarray
    wavenumber_sq: np.ndarray
    at_dampers: np.ndarray
    position_weights: np.ndarray
    positions: np.ndarray
    omega_r: float
    compliance: np.ndarray
    mode_numbers: tuple[int, ...]
    s: float

    @property
    def count(self) -> int:
        return len(self.stiffness)

    def sine_coefficients(self, modes) -> np.ndarray:
        """a[r, k]: the coefficient of sin(i_k pi xi) in psi_r for the sine-mode numbers
        ``modes`` (0 for the basis's own modes), shape (r, len(modes)): b_p's coefficient
        2 S_pi / (K_i - omega_r^2) in its group, weighted by position_weights."""
        i = np.asarray(modes, dtype=int)
        K = modal_stiffness(i, self.s)
        w2 = self.omega_r**2
        omitted = ~np.isin(i, np.asarray(self.mode_numbers))
        low = omitted & (_real(K) < _real(w2))
        up = omitted & ~low
        m = len(self.positions)
        den = np.where(omitted, K - w2, 1.0)
        out = np.zeros((self.count, i.size), dtype=np.result_type(self.position_weights, K))
        for p, x in enumerate(self.positions):
            b = 2.0 * np.sin(i * np.pi * x) / den
            out += np.outer(self.position_weights[p], np.where(low, b, 0.0))
            out += np.outer(self.position_weights[m + p], np.where(up, b, 0.0))
        return out

    def shapes(self, xi) -> np.ndarray:
        """psi_r(xi), shape (len(xi), r), from the position functions of the two groups:
        b_p(xi) = G_0(xi, xi_p) - sum_{basis} 2 S_pi sin(i pi xi)/K_i + sum_{i in C,
        i <= SHAPE_TERMS} 2 S_pi sin(i pi xi) omega_r^2 / (K_i (K_i - omega_r^2)) (the last
        sum's terms decay like i^-4), its lower part b_p^low the finite sum over the omitted
        modes below omega_r, and b_p^up = b_p - b_p^low."""
        xi = np.atleast_1d(np.asarray(xi))
        basis = np.asarray(self.mode_numbers)
        n_sum = max(SHAPE_TERMS, 4 * int(basis.max()))
        i = np.arange(1, n_sum + 1)
        K_all = modal_stiffness(i, self.s)
        w2 = self.omega_r**2
        omitted = np.ones(n_sum, dtype=bool)
        omitted[basis - 1] = False
        den = np.where(omitted, K_all - w2, 1.0)
        corr = np.where(omitted, w2 / (K_all * den), 0.0)
        low = np.where(omitted & (_real(K_all) < _real(w2)), 1.0 / den, 0.0)
        sx = np.sin(np.outer(xi, i * np.pi))  # (len xi, I)
        m = len(self.positions)
        b = np.empty((len(xi), 2 * m), dtype=np.result_type(xi, self.positions, w2, float))
        Kb = modal_stiffness(basis, self.s)
        for p, xp in enumerate(self.positions):
            Sp = np.sin(i * np.pi * xp)
            full = (static_green(xi, xp, self.s)
                    - np.sin(np.outer(xi, basis * np.pi)) @ (2.0 * np.sin(basis * np.pi * xp)
                                                             / Kb)
                    + sx @ (2.0 * Sp * corr))
            b[:, p] = sx @ (2.0 * Sp * low)
            b[:, m + p] = full - b[:, p]
        return b @ self.position_weights


def residual_modes(mode_numbers, s, positions, omega_r, n_terms=None) -> ResidualModes:
    """The residual modes of the sine basis ``mode_numbers`` for dampers at ``positions``
    (xi_q, one per damper; co-located dampers share their residual modes) at the reference
    frequency ``omega_r`` (nondimensional; not a natural frequency of an omitted mode).

    The omitted modes are condensed in two groups, those below omega_r (K_i < omega_r^2) and
    those above, each with its own Ritz step: a Ritz value of a group lies within the group's
    own frequencies, so the residual modes stay off the reference frequency (a single group
    mixing both sides can put a residual mode next to omega_r, where no mode exists)."""
    basis = np.asarray(sorted(int(m) for m in mode_numbers))
    positions = np.asarray(positions)
    distinct: list = []
    index = []
    for x in positions:
        for k, y in enumerate(distinct):
            if abs(x - y) <= 1e-12:
                index.append(k)
                break
        else:
            index.append(len(distinct))
            distinct.append(x)
    xs = np.asarray(distinct)
    xmin = float(np.min(np.minimum(_real(xs), 1.0 - _real(xs))))
    if not 0.0 < xmin:
        raise ValueError("residual modes need dampers strictly inside the span")
    I = n_terms or max(RESIDUAL_TERMS_MIN, int(200.0 / xmin), 8 * int(basis.max()))
    i = np.arange(1, I + 1)
    keep = np.ones(I, dtype=bool)
    keep[basis[basis <= I] - 1] = False
    ic = i[keep].astype(float)
    K = modal_stiffness(ic, s)
    w2 = omega_r**2
    Sc = np.sin(np.outer(xs, ic * np.pi))  # (m, |C|)
    # R = sum_C 2 S S / K + sum_C 2 S S w2 / (K (K - w2)); the first from the closed form
    Kb = modal_stiffness(basis, s)
    Sb = np.sin(np.outer(xs, basis * np.pi))
    G0 = static_green(xs[:, None], xs[None, :], s)
    R_all = G0 - (Sb * (2.0 / Kb)) @ Sb.T + (Sc * (2.0 * w2 / (K * (K - w2)))) @ Sc.T
    below = _real(K) < _real(w2)
    lams, kaps, Vs, at = [], [], [], []
    R_low = np.zeros_like(R_all)
    for group in (below, ~below):
        if not group.any():
            continue
        S_g, K_g, i_g = Sc[:, group], K[group], ic[group]
        B = 2.0 * S_g / (K_g - w2)
        if group is below:
            R = (S_g * (2.0 / (K_g - w2))) @ S_g.T  # a finite sum: exact
            R_low = R
        else:
            R = R_all - R_low
        lam, V = _ritz(B @ B.T, 2.0 * R + w2 * (B @ B.T))
        # a fixed sign per mode (positive at the first position where it is not ~0), so that
        # nearby parameter values give the same coordinates (continuation, derivatives)
        vals = _real(R @ V)
        first = np.argmax(np.abs(vals) > 1e-9 * np.abs(vals).max(axis=0), axis=0)
        V = V * np.where(vals[first, np.arange(V.shape[1])] < 0.0, -1.0, 1.0)
        lams.append(lam)
        kaps.append(np.einsum("pr,pq,qr->r", V, (B * (i_g * np.pi) ** 2) @ B.T, V))
        at.append(R @ V)  # psi_r(xi_p)
        Vs.append((V, group is below))
    # position weights over (lower b_p, upper b_p): psi_r = sum_p V_low b_p^low + V_up b_p^up
    m = len(xs)
    count = sum(len(v) for v in lams)
    W = np.zeros((2 * m, count), dtype=np.result_type(*[v for v, _ in Vs]))
    col = 0
    for V, low in Vs:
        rows = slice(0, m) if low else slice(m, 2 * m)
        W[rows, col:col + V.shape[1]] = V
        col += V.shape[1]
    at_positions = np.concatenate(at, axis=1)
    return ResidualModes(stiffness=np.concatenate(lams), wavenumber_sq=np.concatenate(kaps),
                         at_dampers=at_positions[np.asarray(index)], position_weights=W,
                         positions=xs, omega_r=omega_r, compliance=R_all,
                         mode_numbers=tuple(int(b) for b in basis), s=s)


def _ritz(Mr, Kr):
    """Ritz values and M_r-orthonormal vectors of the pencil (K_r, M_r) (directions of M_r
    below 1e-12 of its largest eigenvalue dropped: dampers at nearly the same point)."""
    eigh = _eigh_c if np.iscomplexobj(Mr) or np.iscomplexobj(Kr) else np.linalg.eigh
    m_eig, Q = eigh(Mr)
    good = _real(m_eig) > 1e-12 * np.max(_real(m_eig))
    T = Q[:, good] / np.sqrt(m_eig[good])
    lam, U = eigh(T.T @ Kr @ T)
    return lam, T @ U


def _eigh_c(A):
    """Eigen-decomposition of a complex-symmetric matrix (complex-step parameters): the
    eigenvectors of its real part, perturbed to first order (exact to O(h^2) in the step)."""
    Ar, Ai = np.real(A), np.imag(A)
    lam, Q = np.linalg.eigh(Ar)
    dlam = np.einsum("ir,ij,jr->r", Q, Ai, Q)
    gap = lam[None, :] - lam[:, None]
    np.fill_diagonal(gap, np.inf)
    C = (Q.T @ Ai @ Q) / gap
    np.fill_diagonal(C, 0.0)
    return lam + 1j * dlam, Q + 1j * (Q @ C)


def dynamic_terms(omega_max, G0, basis_max, rel_tol=1e-10):
    """The number of sine modes I after which the dynamic tail of the omitted compliance,
    sum_{i > I} 2 sin^2(i pi xi) omega^2 / (K_i (K_i - omega^2)), is below ``rel_tol`` G0
    for every omega <= omega_max. For (i pi)^4 >= 2 omega^2 a term is at most
    4 omega^2 / (i pi)^8 (K_i >= (i pi)^4, K_i - omega^2 >= K_i / 2), so the tail is at most
    the integral 4 omega^2 / (7 pi^8 I^7). At least 8 max(basis) and 64 terms."""
    w2 = float(omega_max) ** 2
    need = (4.0 * w2 / (7.0 * np.pi**8 * rel_tol * abs(G0))) ** (1.0 / 7.0) if w2 > 0 else 0.0
    edge = (2.0 * w2) ** 0.25 / np.pi  # (i pi)^4 >= 2 omega^2 from here on
    return int(min(max(64, 8 * int(basis_max), math.ceil(need), math.ceil(edge) + 1),
                   MAX_DYNAMIC_TERMS))


def omitted_compliance(mode_numbers, s, xi, omegas, n_terms=None):
    """(G_0(xi, xi), R_C(omega) for each omega): the full static compliance at the point xi
    and the omitted sine modes' compliance there, sum_{i not in basis} 2 sin^2(i pi xi) /
    (K_i - omega^2) = G_0 - sum_basis 2 sin^2/K_i + sum_{i not in basis} 2 sin^2 omega^2 /
    (K_i (K_i - omega^2)) (the last to i = :func:`dynamic_terms`, terms ~ omega^2 i^-8:
    its tail below 1e-10 G_0)."""
    basis = np.asarray(mode_numbers, dtype=int)
    omegas = np.atleast_1d(np.asarray(omegas, dtype=float))
    G0 = float(static_green(xi, xi, s))
    I = n_terms or dynamic_terms(np.max(np.abs(omegas)) if omegas.size else 0.0, G0,
                                 basis.max())
    i = np.arange(1, I + 1)
    omitted = np.ones(I, dtype=bool)
    omitted[basis[basis <= I] - 1] = False
    K = modal_stiffness(i[omitted], s)
    S2 = np.sin(i[omitted] * np.pi * xi) ** 2
    Kb = modal_stiffness(basis, s)
    static = G0 - float(np.sum(2.0 * np.sin(basis * np.pi * xi) ** 2 / Kb))
    w2 = omegas[:, None] ** 2
    return G0, static + (2.0 * S2 * w2 / (K * (K - w2))).sum(axis=1)


def reference_frequency(params) -> float:
    """omega_r of a model: the bare natural frequency sqrt(K_c) of its
    ``residual_reference_mode`` c (a mode of the basis), by default the lock-in mode j."""
    c = params.residual_reference_mode
    return np.sqrt(modal_stiffness(params.lock_in_mode if c is None else c, params.s))


_CACHE: dict = {}


def residual_modes_of(params) -> ResidualModes:
    """The residual modes of ``params`` (its sine basis, tension, damper positions, lock-in
    mode), cached by those values (a continuation builds many models with the same ones)."""
    xs = tuple(d.xi_s for d in params.dampers)
    key = (params.mode_numbers, params.s, xs, params.lock_in_mode,
           params.residual_reference_mode)
    try:
        hit = _CACHE.get(key)
        hashable = True
    except TypeError:  # an unhashable value (an array): computed, not cached
        hit, hashable = None, False
    if hit is None:
        hit = residual_modes(params.mode_numbers, params.s, xs, reference_frequency(params))
        if hashable:
            if len(_CACHE) > 64:
                _CACHE.clear()
            _CACHE[key] = hit
    return hit


__all__ = ["ResidualModes", "modal_stiffness", "omitted_compliance", "reference_frequency",
           "residual_modes",
           "residual_modes_of", "static_green"]
