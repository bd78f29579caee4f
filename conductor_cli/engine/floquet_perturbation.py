"""Floquet exponents of a periodic orbit by second-order perturbation of the averaged Jacobian.

Derivation: docs/continuation.md, section 9b. Write the variational matrix along the orbit as
``A(theta) = A_c + sum_{k != 0} J_k e^{i k theta}`` (theta = omega t; ``A_c`` the time average,
``J_k`` the Fourier coefficients of the model's Jacobian, a trigonometric polynomial of degree
2H for the quadratic-in-x Jacobian). With ``A_c = V diag(lambda_c) V^-1`` the Floquet problem
``(A(theta) - omega d/dtheta) p = lambda p`` has, for ``J_k = 0``, the eigenvalues
``lambda_c - i k omega`` with eigenfunctions ``v_c e^{i k theta}``. Rayleigh-Schroedinger
perturbation theory (non-Hermitian, left eigenvectors the rows of V^-1) gives the exponent of
the central copy of c to second order::

    lambda_c + sum_{k != 0} sum_c' M_{-k}[c, c'] M_k[c', c] / (lambda_c - lambda_c' + i k omega)

with ``M_k = V^-1 J_k V`` (the first-order term ``M_0[c, c]`` vanishes: ``J_0 = 0``). The
series converges when every coupling is small against its denominator; the module reports

    ratio_c    = max_{k, c'} sqrt(|M_{-k}[c, c'] M_k[c', c]|) / |lambda_c - lambda_c' + i k omega|
    estimate_c = T |second-order term| ratio_c      (size of the next term, in |mu| / |mu|)

so a caller keeps the corrected exponent where both are small and computes the others
another way (hill_floquet.py: shift-invert Arnoldi on the Hill matrix). A near-resonance
(a copy of another exponent, or of the conjugate: a parametric resonance, close to
lambda_c) makes ratio_c large.

Cost: one dense eigenproblem of the 2d-square A_c, and M_k from the structure of the model's
Jacobian (equations.py): its time-dependent part is

* the stretching ``s(t) = (lambda/4) sum (l pi)^2 w_l^2`` times the fixed matrix
  ``-M_ww^-1 diag((i pi)^2)`` (w-acceleration rows, w columns),
* the outer product ``-(lambda/2) M_ww^-1 ((i pi)^2 w)((l pi)^2 w)^T`` with ``w = C_w e(theta)``
  (e the Fourier basis), whose harmonics are ``A_w Q_k B_w^T``, Q_k the harmonics of e e^T,
* per damper, ``kr_p(t) = k_p + 3 gamma_p r_p^2`` times the rank-one ``a_p b_p^T``,
  ``a_p = [-2 M_ww^-1 S_p^T; 1/alpha_2p]`` (w- and v_p-acceleration rows),
  ``b_p = [S_p; -1]`` (w and v_p columns),
* the wake row: ``omega_s G (-6 q q') - omega_s^2`` (q column) and
  ``omega_s G (C_L0^2 - 3 q^2)`` (q' column),

* the conductor self-damping (model/self_damping_term.py), mode by mode:
  ``-M_ww^-1 diag(d(b w')/dw)`` (w columns) and ``-M_ww^-1 diag(d(b w')/dw')`` (w' columns),
  whose harmonics are ``L_sd (diag(dw_k) V_w + diag(dwd_k) V_w')``, L_sd = -V^-1 M_ww^-1
  (w-acceleration columns); the term is not a polynomial, so its harmonics (and its part of
  the average A_c, hill_floquet.averaged_jacobian) are taken from the Ns AFT samples,

so M_k is one fixed dense transform plus products of width K: O(d^3 + H d^2 K) per orbit
(O(H d^2 N) with the self-damping term).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from conductor_cli.engine.harmonic_balance import HarmonicBalance


@dataclass(frozen=True)
class PerturbedExponents:
    """Averaged-Jacobian exponents and their second-order corrections.

    exponents   lambda_c, eigenvalues of the averaged Jacobian (2d,)
    correction  second-order term of each (2d,)
    ratio       largest coupling / denominator of each (2d,): the series' convergence
    estimate    T |correction| ratio: estimated size of the neglected terms in |mu| / |mu|
    """

    exponents: np.ndarray
    correction: np.ndarray
    ratio: np.ndarray
    estimate: np.ndarray

    @property
    def corrected(self) -> np.ndarray:
        return self.exponents + self.correction


def harmonics_of_samples(g: np.ndarray, highest: int) -> np.ndarray:
    """g_k = (1/Ns) sum_s g(theta_s) e^{-i k theta_s} for k = 1..highest, theta_s = 2 pi s/Ns,
    for samples g (..., Ns): shape (..., highest). Exact for a trigonometric polynomial of
    degree <= Ns - highest - 1 (no aliasing)."""
    Ns = g.shape[-1]
    theta = 2.0 * np.pi * np.arange(Ns) / Ns
    k = np.arange(1, highest + 1)
    return g @ np.exp(-1j * np.outer(theta, k)) / Ns


def _basis_product_harmonics(hb: HarmonicBalance, highest: int) -> np.ndarray:
    """Q_k = harmonic k of e(theta) e(theta)^T, k = 1..highest: shape (highest, K, K)."""
    outer = hb.E[:, :, None] * hb.E[:, None, :]  # (Ns, K, K)
    return np.moveaxis(harmonics_of_samples(np.moveaxis(outer, 0, -1), highest), -1, 0)


#: the largest stack of every M_k and M_-k kept formed (EigenbasisHarmonics._full): 54 MB for
#: the 410 states of a 200-mode Aster span with H = 5
FULL_STACK_BYTES = 256 * 2**20


@dataclass(frozen=True)
class EigenbasisHarmonics:
    """The harmonics M_k = V^-1 J_k V (k = 1..2H) in factored form (module docstring):

        M_k = stretch_k G_s + A_w Q_k B_w + sum_r coef_r[k] left_r right_r^T

    M_-k is the same with the conjugate time harmonics (stretch, Q, coef: the Jacobian is
    real). ``matrix(i, negative)`` forms one (2d x 2d) at a time. Layer i holds the harmonic
    k = ``orders[i]`` (:attr:`harmonic_numbers`; by default k = i + 1): at a half-wave
    symmetric orbit the Jacobian has period T/2, its odd harmonics vanish (rounding), and
    only the even ones k = 2, 4, ..., 2H are kept (:func:`eigenbasis_harmonics`,
    ``even_only``)."""

    stretch: np.ndarray  # (2H,)
    G_s: np.ndarray  # (2d, 2d)
    A_w: np.ndarray  # (2d, K)
    Q: np.ndarray  # (2H, K, K)
    B_w: np.ndarray  # (K, 2d)
    coef: np.ndarray  # (r, 2H)
    left: np.ndarray  # (2d, r)
    right: np.ndarray  # (r, 2d)
    sd_left: np.ndarray | None = None  # (2d, N) L_sd, None without self-damping
    sd_coef: np.ndarray | None = None  # (2, N, 2H): harmonics of d(b w')/dw, d(b w')/dw'
    sd_right: np.ndarray | None = None  # (2, N, 2d): V_w, V_w'
    conjugate_of: np.ndarray | None = None  # (2d,) column of V that is each one's conjugate
    orders: np.ndarray | None = None  # (count,) the harmonic k of each layer; None: 1..count

    @property
    def count(self) -> int:
        return self.stretch.size

    @property
    def harmonic_numbers(self) -> np.ndarray:
        """The harmonic k of each layer i (k omega the layer's frequency)."""
        return np.arange(1, self.count + 1) if self.orders is None else self.orders

    def matrix(self, i: int, negative: bool = False, rows=slice(None), cols=slice(None)
               ) -> np.ndarray:
        """M_k (``negative``: M_-k) of layer i (k = harmonic_numbers[i]), optionally only
        some rows and columns."""
        full = self._full
        if full is not None:
            return full[int(negative)][i][rows][:, cols]
        return self._stack(slice(i, i + 1), negative, rows, cols)[0]

    def matrices(self, rows=slice(None), cols=slice(None)) -> tuple[np.ndarray, np.ndarray]:
        """(M_k, M_-k) for every layer at once, only ``rows`` and ``cols``: two stacks
        (count, |rows|, |cols|), layer i equal to :meth:`matrix` (i)."""
        full = self._full
        if full is not None:
            return tuple(m[:, rows][:, :, cols] for m in full)
        every = slice(None)
        return (self._stack(every, False, rows, cols), self._stack(every, True, rows, cols))

    @cached_property
    def _full(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Every M_k and M_-k formed once, (2H, 2d, 2d) each, when the two take at most
        FULL_STACK_BYTES (the reduced method asks for rows and columns of them in every round
        of its core), else None (formed from the factors at each request)."""
        n = self.G_s.shape[0]
        if 2 * self.count * n * n * 16 > FULL_STACK_BYTES:
            return None
        every = slice(None)
        pos = self._stack(every, False, every, every)
        if self.conjugate_of is None:
            neg = self._stack(every, True, every, every)
        else:
            # the Jacobian is real, J_-k = conj(J_k), and conj(V) = V P (P the permutation
            # ``conjugate_of``), so M_-k = P conj(M_k) P^T: half the products
            pi = self.conjugate_of
            neg = np.conj(pos)[:, pi][:, :, pi]
        for m in (pos, neg):  # matrix() and matrices() hand out views of these
            m.setflags(write=False)
        return pos, neg

    def _stack(self, harmonics: slice, negative: bool, rows, cols) -> np.ndarray:
        """M_k (``negative``: M_-k) for the harmonics k - 1 in ``harmonics``, rows and columns
        selected: (count, |rows|, |cols|), from the factored form of the class docstring."""
        conj = np.conj if negative else (lambda x: x)
        Q, stretch = conj(self.Q[harmonics]), conj(self.stretch[harmonics])
        coef = conj(self.coef[:, harmonics])  # (r, count)
        M = (self.A_w[rows][None] @ Q) @ self.B_w[:, cols][None]
        M += stretch[:, None, None] * self.G_s[rows][:, cols][None]
        M += (self.left[rows][None] * coef.T[:, None, :]) @ self.right[:, cols][None]
        if self.sd_left is not None:
            c = conj(self.sd_coef[:, :, harmonics])  # (2, N, count)
            M += self.sd_left[rows][None] @ (
                c[0].T[:, :, None] * self.sd_right[0][:, cols][None]
                + c[1].T[:, :, None] * self.sd_right[1][:, cols][None])
        return M


def conjugate_columns(V: np.ndarray) -> np.ndarray | None:
    """The permutation pi with conj(V[:, j]) == V[:, pi[j]] exactly (the eigenvectors of a
    real matrix by numpy: a real column is its own, a complex pair adjacent), or None when
    the columns are not so paired."""
    n = V.shape[1]
    pi = np.arange(n)
    j = 0
    while j < n:
        if not np.any(V[:, j].imag):
            j += 1
        elif j + 1 < n and np.array_equal(V[:, j + 1], np.conj(V[:, j])):
            pi[j], pi[j + 1] = j + 1, j
            j += 2
        else:
            return None
    return pi


def eigenbasis_harmonics(hb: HarmonicBalance, C: np.ndarray, omega_s: float, V: np.ndarray,
                         V_inv: np.ndarray, even_only: bool = False) -> EigenbasisHarmonics:
    """The factored M_k = V^-1 J_k V, J_k the harmonics (k = 1..2H) of the model's Jacobian
    along the orbit C (structure: module docstring). ``even_only``: for a half-wave
    symmetric orbit (engine/half_wave.py), whose Jacobian J(theta + pi) = J(theta) has no
    odd harmonics, only k = 2, 4, ..., 2H (the odd ones are rounding, 1e-16 of the even)."""
    m, p = hb.model, hb.model.params
    H2 = 2 * hb.harmonics
    orders = np.arange(2, H2 + 1, 2) if even_only else None
    keep = slice(None) if orders is None else orders - 1
    X = hb.samples(C)
    w, q, qd = X[m.iw], X[m.iq], X[m.iqd]
    ks = m.modal_wavenumber_sq
    wdd = slice(m.d, m.d + m.N)
    Minv = m.inv_mass_ww
    kCw = ks[:, None] * C[m.iw]  # (N, K)
    r = m.S @ w - X[m.iv]
    coef = [harmonics_of_samples(3.0 * m.gamma[:, None] * r**2, H2)]  # k_p is constant
    left, right = [], []
    for i in range(m.n):  # dampers: a_p b_p^T
        a = np.zeros(m.n_states)
        a[wdd] = -2.0 * Minv @ m.S[i]
        a[m.ivd.start + i] = 1.0 / m.alpha_2[i]
        b = np.zeros(m.n_states)
        b[m.iw] = m.S[i]
        b[m.iv.start + i] = -1.0
        left.append(V_inv @ a)
        right.append(b @ V)
    coef.append(harmonics_of_samples(omega_s * p.G * (-6.0 * q * qd), H2)[None])
    coef.append(harmonics_of_samples(omega_s * p.G * (-3.0 * q**2), H2)[None])
    left += [V_inv[:, m.iqd]] * 2
    right += [V[m.iq], V[m.iqd]]
    sd = {}
    if m.self_damping is not None:
        d_w, d_wd = m.self_damping.force_derivatives(w, X[m.iwd], m.modal_omega)
        sd = {"sd_left": -V_inv[:, wdd] @ Minv,
              "sd_coef": np.stack([harmonics_of_samples(d_w, H2),
                                   harmonics_of_samples(d_wd, H2)]),
              "sd_right": np.stack([V[m.iw], V[m.iwd]])}
    if "sd_coef" in sd:
        sd["sd_coef"] = sd["sd_coef"][:, :, keep]
    return EigenbasisHarmonics(
        stretch=harmonics_of_samples(0.25 * p.lambda_ * (ks @ w**2), H2)[keep],
        G_s=-V_inv[:, wdd] @ (Minv @ (ks[:, None] * V[m.iw])),
        A_w=V_inv[:, wdd] @ (-0.5 * p.lambda_ * (Minv @ kCw)),
        Q=_basis_product_harmonics(hb, H2)[keep],
        B_w=kCw.T @ V[m.iw],
        coef=np.concatenate(coef)[:, keep],
        left=np.stack(left, axis=1),
        right=np.stack(right),
        **sd,
        conjugate_of=conjugate_columns(V),
        orders=orders,
    )


def _negligible_harmonic(pos: np.ndarray, neg: np.ndarray, diff: np.ndarray, k: float,
                         size_period: float, negligible: float) -> bool:
    """The skip test of :func:`second_order` for the harmonic pair M_k = ``pos``, M_-k =
    ``neg`` (k in rad/time): with m_+- = max |M_+-k| and g the smallest |diff +- i k|, the
    harmonic changes no term by more than (2d T) m_+ m_- / g (``size_period`` = 2d T) and no
    ratio beyond sqrt(m_+ m_-) / g."""
    if negligible <= 0:
        return False
    bound = float(np.max(np.abs(pos)) * np.max(np.abs(neg)))
    gap_min = min(float(np.min(np.abs(diff + 1j * k))), float(np.min(np.abs(diff - 1j * k))))
    return bool(negligible_terms(bound, gap_min, size_period, negligible))


def negligible_terms(bound, gap_min, size_period: float, negligible: float):
    """True (elementwise) where terms of size at most ``bound`` over denominators of at least
    ``gap_min`` change no sum by more than ``negligible`` (``size_period`` = 2d T: at most
    2d of them, in |mu| / |mu|) and no convergence ratio beyond 1e-8."""
    bound, gap_min = np.asarray(bound), np.asarray(gap_min)
    with np.errstate(divide="ignore", invalid="ignore"):
        return ((gap_min > 0) & (bound * size_period / gap_min < negligible)
                & (np.sqrt(bound) / gap_min < 1e-8))


def _harmonics_kept(M: EigenbasisHarmonics, omega: float, diff: np.ndarray,
                    size_period: float, negligible: float):
    """(k omega, M_k, M_-k) for the harmonics k of M, without those
    :func:`_negligible_harmonic` skips."""
    for i, order in enumerate(M.harmonic_numbers):
        k = float(order) * omega
        pos, neg = M.matrix(i), M.matrix(i, True)
        if not _negligible_harmonic(pos, neg, diff, k, size_period, negligible):
            yield k, pos, neg


def second_order(lam: np.ndarray, M: EigenbasisHarmonics, omega: float, period: float,
                 rows: np.ndarray | None = None, chunk: int = 48,
                 negligible: float = 1e-15) -> PerturbedExponents:
    """Second-order corrections, convergence ratios and estimates (module docstring) from
    the exponents lam (2d,) and the eigenbasis harmonics M, for the exponents ``rows``
    (indices; all by default; the others get correction 0 and ratio inf). Rows are taken
    ``chunk`` at a time (the working arrays stay in cache).

    A harmonic k is skipped when its terms are provably negligible: with m_+- = max |M_+-k|
    and g the smallest |lambda_c - lambda_c' +- i k omega|, every term is at most
    m_+ m_- / g, so the harmonic changes no correction by more than 2d m_+ m_- / g and no
    ratio beyond sqrt(m_+ m_-) / g; it is skipped when the first, times T, is below
    ``negligible`` and the second below 1e-8 (a half-wave symmetric orbit has no odd
    harmonics in its Jacobian: their M_k are rounding noise). ``negligible = 0`` keeps all."""
    rows = np.arange(lam.size) if rows is None else np.asarray(rows, dtype=int)
    corr = np.zeros(rows.size, dtype=complex)
    ratio2 = np.zeros(rows.size)
    diff = lam[rows, None] - lam[None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        for k, pos, neg in _harmonics_kept(M, omega, diff, lam.size * period, negligible):
            for start in range(0, rows.size, chunk):
                part = rows[start:start + chunk]
                sl = slice(start, start + part.size)
                # k > 0: M_{-k}[c, c'] M_k[c', c]; k < 0: M_{k}[c, c'] M_{-k}[c', c]
                for num, sign in ((neg[part] * pos[:, part].T, 1.0),
                                  (pos[part] * neg[:, part].T, -1.0)):
                    gap = diff[sl] + 1j * (sign * k)
                    term = num / gap
                    corr[sl] += np.sum(term, axis=1)
                    ratio2[sl] = np.maximum(ratio2[sl], np.max(np.abs(term / gap), axis=1))
    ratio = np.sqrt(ratio2)
    bad = ~np.isfinite(corr) | ~np.isfinite(ratio)
    corr[bad] = 0.0
    ratio[bad] = np.inf
    full_corr = np.zeros(lam.size, dtype=complex)
    full_ratio = np.full(lam.size, np.inf)
    full_corr[rows], full_ratio[rows] = corr, ratio
    estimate = np.full(lam.size, np.inf)
    estimate[rows] = period * np.abs(corr) * ratio
    return PerturbedExponents(lam, full_corr, full_ratio, estimate)


@dataclass(frozen=True)
class PairTerms:
    """The second-order terms of :func:`second_order` pair by pair, summed over harmonics:

        total[c, c']  sum_{k != 0} M_-k[c, c'] M_k[c', c] / (lambda_c - lambda_c' + i k omega)
        ratio[c, c']  max_k sqrt(|M_-k[c, c'] M_k[c', c]|) / |lambda_c - lambda_c' + i k omega|

    (2d, 2d) each, so the correction of c from any subset of intermediates is a row sum."""

    total: np.ndarray
    ratio: np.ndarray

    def correction(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Second-order term of each exponent in ``rows`` from the intermediates ``cols``."""
        return self.total[np.ix_(rows, cols)].sum(axis=1)

    def largest_ratio(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Largest coupling / denominator of each exponent in ``rows`` into ``cols``."""
        if cols.size == 0:
            return np.zeros(rows.size)
        return self.ratio[np.ix_(rows, cols)].max(axis=1)


def pair_terms(lam: np.ndarray, M: EigenbasisHarmonics, omega: float, period: float,
               negligible: float = 1e-15) -> PairTerms:
    """:class:`PairTerms` of the exponents lam (2d,) with the eigenbasis harmonics M; a
    harmonic is skipped by the bound of :func:`second_order`. A pair with a zero gap (an
    exponent and its own copy) gets ratio inf and total 0."""
    n = lam.size
    total = np.zeros((n, n), dtype=complex)
    ratio2 = np.zeros((n, n))
    diff = lam[:, None] - lam[None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        for k, pos, neg in _harmonics_kept(M, omega, diff, lam.size * period, negligible):
            for num, sign in ((neg * pos.T, 1.0), (pos * neg.T, -1.0)):
                gap = diff + 1j * (sign * k)
                term = num / gap
                total += term
                np.maximum(ratio2, np.abs(term / gap), out=ratio2)
    bad = ~np.isfinite(total) | ~np.isfinite(ratio2)
    total[bad] = 0.0
    ratio2[bad] = np.inf
    return PairTerms(total, np.sqrt(ratio2))


def perturbed_exponents(hb: HarmonicBalance, C: np.ndarray, omega: float, omega_s: float,
                        averaged: np.ndarray, above: float = 0.0
                        ) -> tuple[PerturbedExponents, np.ndarray]:
    """Exponents of the averaged Jacobian ``averaged`` with their second-order corrections
    along the orbit C, for those with |exp(lambda T)| > ``above`` (the others: correction 0,
    ratio inf); also returns the right eigenvectors V."""
    lam, V = np.linalg.eig(averaged)
    V_inv = np.linalg.inv(V)
    period = 2.0 * np.pi / omega
    rows = np.nonzero(np.abs(np.exp(lam * period)) > above)[0]
    M = eigenbasis_harmonics(hb, C, omega_s, V, V_inv)
    return second_order(lam, M, omega, period, rows), V
