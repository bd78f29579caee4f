"""Floquet multipliers for many beam modes: the strongly modulated exponents (a core) by a
reduced monodromy, every other one by second-order perturbation around the averaged Jacobian
and the core's own Floquet solutions.

Derivation: docs/continuation.md, section 9b. In the eigenbasis of the averaged Jacobian
``A_c = V diag(lambda_c) V^-1`` the variational equation reads

    y' = (diag(lambda_c) + sum_{k != 0} M_k e^{i k omega t}) y,     M_k = V^-1 J_k V

(floquet_perturbation.py). The exponents split into

* the core K: those coupled to another by a ratio ``>= ratio_tol`` (the perturbation series
  does not converge there: typically the lock-in mode and the wake, strongly modulated along
  the orbit), the one whose copy lambda + i k omega is nearest 0 (it stands for the orbit's
  own direction), closed under conjugation, and any exponent the perturbation below does not
  certify. The core's monodromy, of dimension |K|, comes from the Magnus integrator with the
  propagators ``Phi_K(t)`` kept at the step boundaries; its eigen-decomposition
  ``Phi_K(T) = W diag(mu_K) W^-1``, ``beta = log(mu_K) / T``, gives the core's Floquet
  solutions ``Y(t) = Phi_K(t) W e^{-beta t}`` (periodic: ``Y(T) = Y(0) = W``).
* the others, W. In the coordinates ``(v, y_W)``, ``y_K = Y(t) v``, the core is diagonal and
  constant (``v' = diag(beta) v``) and is coupled to W by the periodic matrices
  ``G(t) = Y(t)^-1 P_KW(t)`` and ``H(t) = P_WK(t) Y(t)`` (P the time-dependent part of the
  equation above; w = omega). Second-order perturbation in these coordinates gives, for c in W,

      lambda_c + sum_{c' in W, k != 0} M_-k[c, c'] M_k[c', c] / (lambda_c - lambda_c' + i k w)
               + sum_{j in K, k} H_-k[c, j] G_k[j, c] / (lambda_c - beta_j + i k w)

  and, for a core exponent, ``beta_j + sum_{c in W} sum_k G_-k[j, c] H_k[c, j] /
  (beta_j - lambda_c + i k omega)`` (G_k, H_k the harmonics of G, H over the Magnus grid;
  k = 0 included: the core's Floquet solutions vary along the orbit).

A plain split is tried first (:func:`_plain_result`): the core of the exponents the plain
second order does not certify to 1e-10; when it has at most PLAIN_MAX_CORE exponents and
its left-out coupling is below 1e-6 (the paper's orbits), its monodromy and the plain values
of the others are the result.

Unlike the plain second order around the averaged Jacobian (``second_order``), the core
enters as its exact Floquet solutions, not as exponents of the average: a weak mode coupled
to the wake through the strongly modulated wake is right to second order in its own coupling
whatever the wake's modulation (a real span's near-harmonic spectrum: docs/performance.md
section 6).

Each perturbed exponent gets the size of its next term, ``estimate = T |second-order term|
ratio`` (ratio its largest coupling / denominator, in |mu| / |mu|). An exponent left
uncertified whose conjugate partner is too is first taken with it as a pair: the 2 x 2
monodromy of ``(c, c-bar)`` with the time-dependent coupling of the two (a parametric
resonance when ``2 Im lambda_c`` is near a multiple of omega: the Mathieu-type coupling of a
beam mode through the stretching) and the second-order terms from outside the pair on its
diagonal; its estimate is then that of the outside terms. A core exponent closer to another
than its own shift (next to a fold or a torus point, where a multiplier is nearly double)
counts the ratio shift / gap too. The trivial multiplier and the core multiplier nearest
it, if within FOLD_PAIR_NEAR (next to a fold), are certified as a block
(:func:`_fold_pair_certificate`: the move of the pair's mean bounded through its spectral
projector, and a stability they decide for certain), each of the two then known to
``pair_error`` (at most PAIR_TOL). An exponent still with ``ratio >= ratio_tol``, or with
``estimate >= estimate_tol`` and |mu| > 0.5, joins the core (a core exponent so: its
strongest partner), and the split is made again (at most ``max_rounds``). ``converged`` is
False (the caller then uses another method) when the core exceeds its limit (``max_core``,
by default MAX_CORE and at most half the exponents) or the rounds end with such exponents
left; multipliers with |mu| <= 0.5 need only the ratio (their error
cannot bring them to the unit circle).

Cost per orbit: the dense eigenproblem of the 2d-square A_c (O(d^3), a small constant), the
second-order pair terms O(H d^2 K), the core's Magnus product O(steps |K|^3) and the
core-coupling harmonics O(steps |K| d).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from conductor_cli.engine.floquet import (
    FloquetResult,
    magnus_factors,
    magnus_propagators,
    ordered_product,
)
from conductor_cli.engine.floquet_perturbation import (
    EigenbasisHarmonics,
    PairTerms,
    eigenbasis_harmonics,
    negligible_terms,
    pair_terms,
)
from conductor_cli.engine.half_wave import is_half_wave_symmetric
from conductor_cli.engine.harmonic_balance import HarmonicBalance
from conductor_cli.engine.hill_floquet import averaged_jacobian

#: a multiplier within this of 1 is a candidate for the trivial one (floquet.py's ``near``)
TRIVIAL_NEAR = 1e-3
#: perturbed multipliers at most this large in modulus need only a convergent series
SMALL_MULTIPLIER = 0.5


@dataclass(frozen=True)
class ReducedFloquetResult(FloquetResult):
    """:class:`FloquetResult` plus what the reduction did.

    core             mask over ``multipliers``: from the core's monodromy (else perturbed)
    converged        every multiplier accounted for to the tolerances (module docstring); the
                     two of a certified fold pair each to ``pair_error`` (<= PAIR_TOL)
    coupling_error   largest estimate of the terms left out of the core multipliers with
                     |mu| > 0.5 (their coupling with the perturbed ones, in |mu| / |mu|)
    predicted_error  largest estimate of the neglected terms of the perturbed multipliers
                     with |mu| > 0.5
    paired           how many perturbed multipliers came from conjugate-pair monodromies
    split            which split made it: 'plain' (the plain split), 'floquet_core' (the
                     Floquet core), 'unresolved' (neither converged: the averaged exponents,
                     ``converged`` False)
    pair_error       0, or for a fold pair certified as a block (the trivial multiplier and
                     a nearly double partner: its trace and the stability it decides are
                     certified to the tolerance) the estimate of each of its two multipliers
    fold_pair        how that pair was certified: '' (none), 'own' (each multiplier from its
                     own estimate) or 'trace' (the trivial multiplier at exactly 1, the
                     partner from the pair's sum; :func:`_fold_pair_certificate`)
    stability_decided  (FloquetResult) False for a 'trace' pair whose partner lies within
                     ``pair_error`` of the unit circle (at a fold)
    trivial_deviation  for a 'trace' pair, how far its product puts the trivial member off 1
                     (the ``trivial_multiplier_error`` reported)
    core_exponents   the averaged exponents of the Floquet core that resolved the orbit
                     (None from the plain split or unresolved): the next orbit's
                     ``core_hint``
    """

    core: np.ndarray | None = None
    converged: bool = True
    coupling_error: float = 0.0
    predicted_error: float = 0.0
    paired: int = 0
    split: str = "plain"
    pair_error: float = 0.0
    fold_pair: str = ""
    trivial_deviation: float = 0.0
    core_exponents: np.ndarray | None = None  # the resolving core's averaged exponents

    @property
    def trivial_multiplier_error(self) -> float:
        """|mu_trivial - 1|; for a 'trace' fold pair (the trivial one reported at 1) how far
        the pair's product puts it off 1 (``trivial_deviation``)."""
        if self.fold_pair == "trace":
            return self.trivial_deviation
        return super().trivial_multiplier_error


def core_set(lam: np.ndarray, ratio: np.ndarray, estimate: np.ndarray, omega: float,
             ratio_tol: float, estimate_tol: float) -> np.ndarray:
    """Mask of the exponents the plain perturbation does not certify (``ratio >= ratio_tol``
    or ``estimate >= estimate_tol``), with the one whose copy lambda + i k omega is nearest
    0 (it stands for the orbit's own direction), closed under conjugation."""
    core = ~((ratio < ratio_tol) & (estimate < estimate_tol))
    k = np.round(lam.imag / omega)
    core[int(np.argmin(np.abs(lam - 1j * k * omega)))] = True
    return conjugate_closure(lam, core)


def conjugate_closure(lam: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """``mask`` with the conjugate partner of each member added."""
    out = mask.copy()
    for c in np.nonzero(mask)[0]:
        out[int(np.argmin(np.abs(lam - np.conj(lam[c]))))] = True
    return out


def _time_parts(M: EigenbasisHarmonics, rows, cols, omega: float, times: np.ndarray
                ) -> np.ndarray:
    """P[rows, cols](t) = sum_{k != 0} M_k[rows, cols] e^{i k omega t} at ``times``:
    (m, |rows|, |cols|)."""
    pos, neg = M.matrices(rows, cols)
    phase = np.exp(1j * omega * np.outer(times, M.harmonic_numbers))
    count, a, b = pos.shape
    # one matrix product over the harmonics (BLAS: np.einsum without a path loops in C,
    # 148.0 s against 107.8 s for the Aster 1..100 fold branch)
    both = np.concatenate([phase, np.conj(phase)], axis=1)
    return (both @ np.concatenate([pos, neg]).reshape(2 * count, a * b)).reshape(
        times.size, a, b)


def core_propagators(lam: np.ndarray, M: EigenbasisHarmonics, core: np.ndarray,
                     omega: float, steps: int) -> np.ndarray:
    """Phi_K(t_k), k = 0..steps, of y_K' = (diag(lam_K) + P_KK(t)) y_K (Magnus)."""
    return _core_propagators_over(lam, M, np.nonzero(core)[0], omega, 2.0 * np.pi / omega,
                                  steps)


def _core_propagators_over(lam, M: EigenbasisHarmonics, K, omega: float, span: float,
                           steps: int) -> np.ndarray:
    """Phi_K(t_k) = the propagators of :func:`core_propagators` at t_k = k span / steps,
    k = 0..steps, over [0, span] (the same Magnus steps as the whole period's when span /
    steps = T / its steps)."""

    def jacobian_at(times):
        out = _time_parts(M, K, K, omega, times)
        out[:, np.arange(K.size), np.arange(K.size)] += lam[K]
        return out

    return magnus_propagators(jacobian_at, span, steps)


def core_monodromy(lam, M: EigenbasisHarmonics, core, omega, steps):
    """Monodromy of y_K' = (diag(lam_K) + sum_k M_k[K, K] e^{i k omega t}) y_K."""
    return core_propagators(lam, M, core, omega, steps)[-1]


@dataclass(frozen=True)
class CoreCoupling:
    """Second-order terms between the core's Floquet exponents and the others (module
    docstring).

    mu, vectors   the core multipliers and eigenvectors of Phi_K(T) (core coordinates)
    beta          log(mu) / T
    effective     second-order coupling of the core exponents through the others,
                  sum_{c, k} G_-k[j, c] H_k[c, j'] / (beta - lambda_c + i k omega) with the
                  mean of the two denominators (beta_j, beta_j') off the diagonal: (|K|, |K|)
    shift_core    its diagonal, the second-order term of each beta_j (|K|,)
    ratio_core    largest coupling / denominator of each beta_j, pair by pair (|K|, |W|)
    weight_core   size of each other exponent's part of each beta_j's second-order term,
                  sum_k |G_-k[j, c] H_k[c, j] / (beta_j - lambda_c + i k omega)| (|K|, |W|)
    shift_other   second-order term of each other exponent from the core (|W|,)
    ratio_other   largest coupling / denominator of each other exponent into the core (|W|,)
    """

    mu: np.ndarray
    vectors: np.ndarray
    beta: np.ndarray
    effective: np.ndarray
    shift_core: np.ndarray
    ratio_core: np.ndarray
    weight_core: np.ndarray
    shift_other: np.ndarray
    ratio_other: np.ndarray


def negligible_grid_harmonics(H: np.ndarray, G: np.ndarray, gap: np.ndarray,
                               k_omega: np.ndarray, size_period: float,
                               negligible: float) -> np.ndarray:
    """Mask over the grid harmonics f (k_f omega = ``k_omega[f]``) whose terms in
    :func:`core_coupling` are provably negligible. With b_f = max |H_-k| max |G_k| and g_f the
    smallest |lambda_c - beta_j + i k omega| (``gap`` = lambda_c - beta_j), every product
    G_k[j, c] H_-k[c, j] / gap at f is at most b_f / g_f, so f changes no second-order term
    (sums of at most 2d of them) by more than 2d b_f / g_f and no ratio beyond
    sqrt(b_f) / g_f; the core's effective matrix at f takes G_-k and H_k, the bound of -k.
    So f is skipped when both it and -k pass ``floquet_perturbation.negligible_terms`` (the
    test of the plain second order's harmonics: 2d b / g times T below ``negligible``,
    sqrt(b) / g below 1e-8; the grid's high harmonics are rounding noise,
    and a half-wave symmetric orbit has no even ones). ``negligible = 0`` keeps all."""
    steps = H.shape[0]
    if negligible <= 0 or H.size == 0:
        return np.zeros(steps, dtype=bool)
    minus = (-np.arange(steps)) % steps
    bound = np.abs(H).max(axis=(1, 2))[minus] * np.abs(G).max(axis=(1, 2))
    gap_min = np.array([np.min(np.abs(gap + 1j * kw)) for kw in k_omega])
    small = negligible_terms(bound, gap_min, size_period, negligible)
    return small & small[minus]


#: largest deviation of Phi(T/2) v_j e^(-beta_j T/2) from +-v_j (relative to v_j) for which
#: core_coupling takes the core's Floquet solutions over the second half period from the
#: first (a larger one: two exponents of the half-period propagator with the same square)
HALF_PERIOD_SIGN_TOL = 1e-8


def _grid_harmonics_of_halves(samples: np.ndarray, signs: np.ndarray) -> np.ndarray:
    """The 2m-point grid harmonics (FFT / 2m, numpy's order) of samples over a whole period
    whose second half is the first, ``samples`` (m, a, b), times ``signs`` (b,) = +-1 per
    column: a column with +1 has only the even harmonics 2g, the m-point DFT's g-th / m; one
    with -1 only the odd ones 2g + 1, the m-point DFT of the samples times e^(-i pi n / m)."""
    m = samples.shape[0]
    out = np.zeros((2 * m,) + samples.shape[1:], dtype=complex)
    for sign, first in ((1.0, 0), (-1.0, 1)):
        sel = signs == sign
        if not sel.any():
            continue
        part = samples[:, :, sel]
        if first:
            part = part * np.exp(-1j * np.pi * np.arange(m) / m)[:, None, None]
        out[first::2][:, :, sel] = np.fft.fft(part, axis=0) / m
    return out


def _half_period_harmonics(lam, M: EigenbasisHarmonics, K, W, omega: float, steps: int):
    """(mu, vectors, beta, H, G) of :func:`core_coupling` from the first half period, or
    None where the coupling does not have period T/2 (a layer of odd harmonic k, odd
    ``steps``) or the core's Floquet solutions are not +-periodic over T/2.

    With only even harmonics, P(t + T/2) = P(t), so Phi(t + T/2) = Phi(t) Phi(T/2) and
    Phi(T) = Phi(T/2)^2: the eigenvectors v_j of Phi(T) are those of Phi(T/2), with
    Phi(T/2) v_j = s_j e^(beta_j T/2) v_j, s_j = +-1 (beta_j = log(mu_j) / T, the principal
    root). So Y(t + T/2) = Y(t) diag(s) and Y^-1(t + T/2) = diag(s) Y^-1(t): the samples
    P_WK Y and Y^-1 P_KW of the second half are those of the first times s (per column,
    per row), and their grid harmonics follow from the first half's
    (:func:`_grid_harmonics_of_halves`).
    Half the Magnus steps, time parts, products, inverses and transforms; the same numbers
    to rounding (a test holds them to the whole period's)."""
    orders = getattr(M, "orders", None)
    if steps % 2 or orders is None or np.any(np.asarray(orders) % 2):
        return None
    m = steps // 2
    period = 2.0 * np.pi / omega
    Phi = _core_propagators_over(lam, M, K, omega, 0.5 * period, m)
    half = Phi[-1]
    mu, vectors = np.linalg.eig(half @ half)
    beta = np.log(mu.astype(complex)) / period
    moved = (half @ vectors) * np.exp(-0.5 * period * beta)[None, :]
    s = np.where(np.real(np.sum(np.conj(vectors) * moved, axis=0)) >= 0.0, 1.0, -1.0)
    scale = np.linalg.norm(vectors, axis=0)
    if np.any(np.linalg.norm(moved - vectors * s, axis=0) > HALF_PERIOD_SIGN_TOL * scale):
        return None
    times = period * np.arange(m) / steps
    Y = (Phi[:-1] @ vectors) * np.exp(-np.outer(times, beta))[:, None, :]  # (m, K, j)
    Y_inv = np.linalg.inv(Y)
    H = _grid_harmonics_of_halves(_time_parts(M, W, K, omega, times) @ Y, s)  # (f, W, j)
    G = _grid_harmonics_of_halves(  # (f, j, W): Y^-1's rows carry the signs
        (Y_inv @ _time_parts(M, K, W, omega, times)).swapaxes(1, 2), s).swapaxes(1, 2)
    return mu, vectors, beta, H, G


def core_coupling(lam: np.ndarray, M: EigenbasisHarmonics, core: np.ndarray, omega: float,
                  steps: int, negligible: float = 1e-15) -> CoreCoupling:
    """The core's Floquet solutions over the Magnus grid and their second-order coupling with
    the other exponents (module docstring); the grid harmonics that
    :func:`negligible_grid_harmonics` proves negligible are skipped."""
    period = 2.0 * np.pi / omega
    K, W = np.nonzero(core)[0], np.nonzero(~core)[0]
    halves = _half_period_harmonics(lam, M, K, W, omega, steps)
    if halves is not None:
        mu, vectors, beta, H, G = halves
    else:
        Phi = core_propagators(lam, M, core, omega, steps)
        mu, vectors = np.linalg.eig(Phi[-1])
        beta = np.log(mu.astype(complex)) / period
        times = period * np.arange(steps) / steps
        Y = (Phi[:-1] @ vectors) * np.exp(-np.outer(times, beta))[:, None, :]  # (m, K, j)
        Y_inv = np.linalg.inv(Y)
        # harmonics over the grid: index f holds e^{i k_f omega t}, k_f = fftfreq
        H = np.fft.fft(_time_parts(M, W, K, omega, times) @ Y, axis=0) / steps  # (f, W, j)
        G = np.fft.fft(Y_inv @ _time_parts(M, K, W, omega, times), axis=0) / steps
    k_of = np.rint(np.fft.fftfreq(steps, d=1.0 / steps)).astype(int)
    minus = (-np.arange(steps)) % steps
    lam_W = lam[W]
    skip = negligible_grid_harmonics(H, G, lam_W[:, None] - beta[None, :], k_of * omega,
                                     lam.size * period, negligible)
    shift_other = np.zeros(W.size, dtype=complex)
    ratio_other = np.zeros(W.size)
    effective = np.zeros((K.size, K.size), dtype=complex)
    ratio_core = np.zeros((K.size, W.size))
    weight_core = np.zeros((K.size, W.size))
    # The core's terms at harmonic k are the others' at -k, transposed: G_-k[j, c] H_k[c, j]
    # is num below at -k, and beta_j - lambda_c + i k omega is minus its gap there. So each
    # harmonic's num, gap and quotient serve both sums (over all k the core's ratios are the
    # same numbers, its weights the same to rounding).
    with np.errstate(divide="ignore", invalid="ignore"):
        for f, k in enumerate(k_of):
            if 2 * abs(k) >= steps or skip[f]:  # the Nyquist harmonic has no partner
                continue
            num = H[minus[f]] * G[f].T  # H_-k[c, j] G_k[j, c]  (W, j)
            gap = lam_W[:, None] - beta[None, :] + 1j * k * omega
            quotient = num / gap
            shift_other += np.sum(quotient, axis=1)
            ratio = np.sqrt(np.abs(num)) / np.abs(gap)
            np.maximum(ratio_other, np.max(ratio, axis=1), out=ratio_other)
            np.maximum(ratio_core, ratio.T, out=ratio_core)  # the core's, at -k
            weight_core += np.abs(quotient).T  # the core's, at -k
            # G_-k[j, c] H_k[c, j'] (1/gap_jc + 1/gap_j'c) / 2, gap_jc = -gap[c, j] at -k
            inv = 1.0 / (beta[:, None] - lam_W[None, :] + 1j * k * omega)  # (j, W)
            effective += 0.5 * ((G[minus[f]] * inv) @ H[f] + G[minus[f]] @ (H[f] * inv.T))
    shift_other[~np.isfinite(shift_other)] = np.inf
    effective[~np.isfinite(effective)] = np.inf
    ratio_other[~np.isfinite(ratio_other)] = np.inf
    ratio_core[~np.isfinite(ratio_core)] = np.inf
    weight_core[~np.isfinite(weight_core)] = np.inf
    return CoreCoupling(mu, vectors, beta, effective, np.diag(effective).copy(), ratio_core,
                        weight_core, shift_other, ratio_other)


def pair_monodromies(lam: np.ndarray, M: EigenbasisHarmonics, pairs: np.ndarray,
                     omega: float, steps: int) -> np.ndarray:
    """Multipliers of each conjugate pair (c, c-bar) alone, y' = (diag(lam_c, lam_c-bar) +
    P_pair(t)) y, for the index pairs (p, 2): (p, 2), matched to the members by nearest
    exp(lam T). The pair's own coupling (c with c-bar: a parametric resonance when
    2 Im lambda_c is near a multiple of omega) to every order; lam may carry the members'
    shifts from outside the pair."""
    period = 2.0 * np.pi / omega
    members = pairs.ravel()
    p = pairs.shape[0]
    idx = np.arange(p)

    def blocks(i, negative):
        full = M.matrix(i, negative, rows=members, cols=members).reshape(p, 2, p, 2)
        return full[idx, :, idx, :]  # (p, 2, 2)

    pos = np.stack([blocks(i, False) for i in range(M.count)])  # (count, p, 2, 2)
    neg = np.stack([blocks(i, True) for i in range(M.count)])
    diag = lam[pairs]  # (p, 2)

    def jacobian_at(times):
        phase = np.exp(1j * omega * np.outer(times, M.harmonic_numbers))
        out = (np.einsum("mk,kpab->mpab", phase, pos)
               + np.einsum("mk,kpab->mpab", np.conj(phase), neg))
        out[:, :, 0, 0] += diag[:, 0]
        out[:, :, 1, 1] += diag[:, 1]
        return out

    mono = ordered_product(magnus_factors(jacobian_at, period, steps))  # (p, 2, 2)
    mu = np.linalg.eigvals(mono)  # (p, 2)
    ref = np.exp(diag * period)
    swap = (np.abs(mu[:, 0] - ref[:, 0]) + np.abs(mu[:, 1] - ref[:, 1])
            > np.abs(mu[:, 1] - ref[:, 0]) + np.abs(mu[:, 0] - ref[:, 1]))
    mu[swap] = mu[swap][:, ::-1]
    return mu


def _trivial_index(mu: np.ndarray, vectors: np.ndarray, flow: np.ndarray) -> int:
    """The multiplier nearest 1, or among several within TRIVIAL_NEAR of 1 the one whose
    eigenvector is most parallel to the flow direction (as floquet_from_monodromy)."""
    near = np.nonzero(np.abs(mu - 1.0) < TRIVIAL_NEAR)[0]
    if near.size <= 1:
        return int(np.argmin(np.abs(mu - 1.0)))
    f = flow / np.linalg.norm(flow)
    align = [abs(np.vdot(vectors[:, k] / np.linalg.norm(vectors[:, k]), f)) for k in near]
    return int(near[int(np.argmax(align))])


@dataclass(frozen=True)
class _Split:
    """One split into core and others: multipliers, estimates and the exponents to add."""

    mu_core: np.ndarray
    core_trivial: int
    mu_other: np.ndarray
    estimate_core: np.ndarray
    estimate_other: np.ndarray
    paired: np.ndarray  # mask over the others: resolved as a conjugate pair
    add: np.ndarray  # mask over all exponents: uncertified others, to join the core
    fold: FoldPair | None = None  # the fold pair's certificate
    loose: bool = False  # everything certified but a 'trace' fold pair that is not tight


def _partners(lam: np.ndarray, W: np.ndarray) -> np.ndarray:
    """For each exponent in W the position in W of its conjugate partner, -1 when it is
    real (its own partner) or the partner is not in W or not mutual."""
    if W.size == 0:
        return np.zeros(0, dtype=int)
    lw = lam[W]
    part = np.argmin(np.abs(lw[:, None] - np.conj(lw)[None, :]), axis=1)
    ok = (part != np.arange(W.size)) & (part[part] == np.arange(W.size))
    return np.where(ok, part, -1)


def _split(lam, M, terms: PairTerms, core, omega, steps, flow, ratio_tol, estimate_tol
           ) -> _Split:
    period = 2.0 * np.pi / omega
    K, W = np.nonzero(core)[0], np.nonzero(~core)[0]
    cc = core_coupling(lam, M, core, omega, steps)
    # the core exponents with their coupling through the others, nearly double ones mixed
    # (quasi-degenerate perturbation: next to a fold the multiplier 1 is nearly double)
    if np.all(np.isfinite(cc.effective)):
        exps, mix = np.linalg.eig(np.diag(cc.beta) + cc.effective)
        vectors = cc.vectors @ mix
    else:
        exps, vectors, mix = cc.beta + cc.shift_core, cc.vectors, np.eye(K.size)
    origin = np.argmax(np.abs(mix), axis=0)  # the unperturbed core exponent of each
    mu_core = np.exp(exps * period)
    trivial = _trivial_index(mu_core, vectors, flow)
    ratio_ww = terms.largest_ratio(W, W)
    shift_w = terms.correction(W, W) + cc.shift_other
    mu_other = np.exp((lam[W] + shift_w) * period)
    ratio_w = np.maximum(ratio_ww, cc.ratio_other)
    est_w = period * np.abs(shift_w) * ratio_w
    big = np.abs(mu_other) > SMALL_MULTIPLIER
    bad_w = (ratio_w >= ratio_tol) | ((est_w >= estimate_tol) & big) | ~np.isfinite(mu_other)
    # conjugate pairs: the coupling of c with c-bar (a parametric resonance) to every order,
    # the rest still to second order
    partner = _partners(lam, W)
    cand = np.nonzero(bad_w & (partner >= 0))[0]
    cand = cand[bad_w[partner[cand]]]
    paired = np.zeros(W.size, dtype=bool)
    if cand.size:
        rows = W[cand]
        total = terms.total[np.ix_(rows, W)].copy()
        ratio = terms.ratio[np.ix_(rows, W)].copy()
        ar = np.arange(cand.size)
        self_ratio = np.maximum(ratio[ar, cand], ratio[ar, partner[cand]])
        for a in (total, ratio):
            a[ar, cand] = 0.0
            a[ar, partner[cand]] = 0.0
        out_shift = total.sum(axis=1) + cc.shift_other[cand]
        out_ratio = np.maximum(ratio.max(axis=1), cc.ratio_other[cand])
        est_pair = period * np.abs(out_shift) * np.maximum(out_ratio, self_ratio)
        ok = (out_ratio < ratio_tol) & ((est_pair < estimate_tol) | ~big[cand])
        ok &= np.isfinite(est_pair)
        pos = {int(c): i for i, c in enumerate(cand)}
        ok &= np.array([bool(ok[pos[int(partner[c])]]) for c in cand])
        first = cand[ok & (cand < partner[cand])]
        if first.size:
            lam_shifted = lam.copy()
            lam_shifted[rows] += out_shift
            couples = np.stack([W[first], W[partner[first]]], axis=1)
            mu_pair = pair_monodromies(lam_shifted, M, couples, omega, steps)
            mu_other[first], mu_other[partner[first]] = mu_pair[:, 0], mu_pair[:, 1]
            done = np.concatenate([first, partner[first]])
            paired[done] = True
            est_w[done] = [est_pair[pos[int(c)]] for c in done]
            bad_w[done] = False
    add = np.zeros(lam.size, dtype=bool)
    add[W[bad_w]] = True
    ratio_k = cc.ratio_core.max(axis=1) if W.size else np.zeros(K.size)
    est_k = period * np.sum(np.abs(cc.effective), axis=1) * ratio_k
    est_k[~np.isfinite(est_k)] = np.inf
    # an error e of the matrix moves eigenvalue i by up to kappa_i e, kappa_i its condition
    # number (of the core's eigenvectors in the averaged Jacobian's eigenbasis, the core's
    # own Floquet basis and the mixing together): large where two core multipliers are
    # nearly double (a fold), where the second order alone is not enough
    est_mixed = est_k[origin] * eigenvalue_condition(vectors)
    fold = _fold_pair_certificate(mu_core, trivial, mix, est_k, est_mixed, estimate_tol)
    est_mixed, mu_core = fold.estimates, fold.multipliers
    # a core multiplier left uncertified: the others that shift it most join the core (half
    # the core's size more per round)
    bad = (ratio_k[origin] >= ratio_tol) | ((est_mixed >= estimate_tol)
                                           & (np.abs(mu_core) > SMALL_MULTIPLIER))
    pair = list(fold.pair)
    loose = (fold.mode == "trace" and not fold.tight and not add.any()
             and not np.delete(bad, pair).any()
             and bool(np.all(ratio_k[origin[pair]] < ratio_tol)))
    if bad.any() and W.size:
        weight = cc.weight_core[np.unique(origin[bad])].sum(axis=0)
        count = min(W.size, max(2, K.size // 2))
        add[W[np.argsort(-weight, kind="stable")[:count]]] = True
    return _Split(mu_core, trivial, mu_other, est_mixed, est_w, paired, add, fold, loose)


#: the largest core by default (at most half of the exponents)
MAX_CORE = 64
#: a core multiplier within this of the trivial one forms a fold pair with it (nearly double:
#: next to a fold; docs/continuation.md section 9b)
FOLD_PAIR_NEAR = 1e-2
#: the largest own estimate of a fold pair's multipliers that is certified (below the
#: monodromy's own accuracy for that pair next to a fold: 256 vs 1024 Magnus steps differ by
#: up to 2.1e-5 there, bench/fold_pair_conditioning.py)
PAIR_TOL = 1e-5


def pair_mean_bound(mix: np.ndarray, pair, row_bounds: np.ndarray) -> float:
    """Bound on the move of the mean of the eigenvalues ``pair`` of a matrix with right
    eigenvectors ``mix`` under a perturbation E with |E_ik| <= row_bounds_i: to first order
    |tr(P E)| / 2 <= sum_i row_bounds_i ||P[:, i]||_1 / 2 with P = X_pair Y_pair^H the pair's
    spectral projector, however close the two eigenvalues are to each other (their own
    moves grow like 1 / gap, or like the square root of E when they meet)."""
    pair = list(pair)
    projector = mix[:, pair] @ np.linalg.inv(mix)[pair, :]
    weight = np.sum(np.abs(projector), axis=0)
    used = weight > 0.0
    return 0.5 * float(np.sum(row_bounds[used] * weight[used]))


@dataclass(frozen=True)
class FoldPair:
    """What :func:`_fold_pair_certificate` made of the fold pair.

    estimates    the core multipliers' estimates, the pair's replaced by its block estimate
                 when certified
    multipliers  the core multipliers; in the 'trace' mode the pair replaced by the trivial
                 multiplier at exactly 1 and the partner from the pair's sum
    error        what each multiplier of the pair is known to (0: no pair certified)
    mode         '' (none certified), 'own' (each from its own estimate) or 'trace' (from
                 the sum)
    decided      the stability the pair decides is certain (False only in the 'trace' mode,
                 with the partner within ``error`` of the unit circle: at a fold)
    tight        the block estimate below the tolerance (a 'trace' pair may be certified
                 with it above, its error at most PAIR_TOL, when the core can grow no more)
    pair         the core positions of the trivial multiplier and its partner
    deviation    ('trace') how far the trivial member lies off 1, from the pair's product
    """

    estimates: np.ndarray
    multipliers: np.ndarray
    error: float = 0.0
    mode: str = ""
    decided: bool = True
    tight: bool = True
    pair: tuple[int, ...] = ()
    deviation: float = 0.0


def _fold_pair_certificate(mu_core, trivial, mix, est_rows, est_mixed, estimate_tol
                           ) -> FoldPair:
    """The fold pair (the trivial multiplier and the core multiplier nearest it, if within
    FOLD_PAIR_NEAR) certified as a block, or the estimates and multipliers unchanged.

    The block estimate bounds the move of the pair's mean by the neglected part E of the
    core's effective matrix diag(beta) + E_eff (whose eigenvectors are ``mix``),
    :func:`pair_mean_bound` with the estimate of each row of E (``est_rows``, in the core's
    Floquet basis). With it below ``estimate_tol`` (``tight``; a 'trace' pair is also given
    with its error at most PAIR_TOL, not tight, for the caller's last resort):

    * 'own', the computed pair kept, when the stability it decides is certain from each
      multiplier: its own estimate ``est_mixed`` (the estimate times its eigenvalue
      condition number, which grows like 1 / gap) at most PAIR_TOL and below half the gap
      (first-order bounds: the two cannot meet); the two real to within their own
      estimates (a pair through 1 of a real monodromy is real until it meets) and the
      trivial one within PAIR_TOL of 1; the partner and the partner the trace gives with the
      trivial multiplier at exactly 1, mu_t + mu_p - 1, on the same side of the unit circle,
      each farther from it than the own estimate plus the block estimate. ``error`` is the
      larger own estimate.
    * else 'trace': the two are too close to be known one by one, their sum is not (the
      mean of a cluster is well-conditioned however close its members). The trivial
      multiplier is set to exactly 1 (the exact orbit's) and the partner to
      Re(mu_t + mu_p) - 1, real (the pair of a real monodromy with one member at 1 is). The
      product (mu_t - 1)(mu_p - 1), symmetric like the sum, says how far the trivial member
      lies off 1: ``deviation`` = |product| / |sigma|, sigma = Re(mu_t + mu_p) - 2 (the
      harmonic-balance orbit's trivial multiplier is off 1 by its truncation, about 1e-6 on
      the Aster 200-mode orbits, and the partner from the sum by as much). Each is known to
      ``error`` = 2 x the block estimate + ``deviation``, which must be at most PAIR_TOL;
      the sum real to within twice the block estimate and sigma within 2 FOLD_PAIR_NEAR.
      ``decided`` is False when the partner lies within ``error`` of the unit circle."""
    unchanged = FoldPair(est_mixed, mu_core)
    others = [k for k in range(mu_core.size) if k != trivial]
    if not others:
        return unchanged
    partner = min(others, key=lambda k: abs(mu_core[k] - mu_core[trivial]))
    mu_t, mu_p = mu_core[trivial], mu_core[partner]
    gap = abs(mu_p - mu_t)
    if not gap < FOLD_PAIR_NEAR:
        return unchanged
    pair = [trivial, partner]
    block = pair_mean_bound(mix, pair, est_rows)
    if not (np.isfinite(block) and 2.0 * block <= PAIR_TOL):
        return unchanged
    tight = bool(block < estimate_tol)
    estimates = est_mixed.copy()
    estimates[pair] = block
    own = float(np.max(est_mixed[pair]))
    margin = own + block
    side = abs(mu_p) - 1.0
    side_trace = abs(mu_t + mu_p - 1.0) - 1.0
    if (tight and np.isfinite(own) and own <= PAIR_TOL and own < 0.5 * gap
            and abs(mu_t.imag) <= own and abs(mu_p.imag) <= own
            and abs(mu_t - 1.0) <= PAIR_TOL
            and side * side_trace > 0.0 and min(abs(side), abs(side_trace)) > margin):
        return FoldPair(estimates, mu_core, own, "own", pair=(trivial, partner))
    total = mu_t + mu_p
    sigma = total.real - 2.0  # (mu_t - 1) + (mu_p - 1)
    # (mu_t - 1)(mu_p - 1), as well-conditioned as the sum: 0 when one member is exactly 1;
    # else the trivial member lies about |that| / |sigma| off 1 (the harmonic-balance orbit's
    # own trivial multiplier, off 1 by its truncation), and so does the partner from the sum
    product = abs((mu_t - 1.0) * (mu_p - 1.0))
    deviation = product / abs(sigma) if sigma != 0.0 else (0.0 if product == 0.0 else np.inf)
    error = 2.0 * block + deviation
    if not (error <= PAIR_TOL and abs(total.imag) <= 2.0 * block
            and abs(sigma) < 2.0 * FOLD_PAIR_NEAR):
        return unchanged
    multipliers = mu_core.astype(complex)
    multipliers[trivial], multipliers[partner] = 1.0, total.real - 1.0
    decided = bool(abs(abs(total.real - 1.0) - 1.0) > error)
    return FoldPair(estimates, multipliers, error, "trace", decided, tight, (trivial, partner),
                    deviation)


def eigenvalue_condition(vectors: np.ndarray) -> np.ndarray:
    """kappa_i = |x_i| |y_i| / |y_i^H x_i| of each eigenvalue of a matrix with right
    eigenvectors ``vectors`` (columns x_i; the left ones y_i^H the rows of its inverse)."""
    left = np.linalg.inv(vectors)
    return (np.linalg.norm(vectors, axis=0) * np.linalg.norm(left, axis=1)
            / np.abs(np.sum(left.T * vectors, axis=0)))


#: the plain split (core by the plain estimate, the rest by the plain second order) is tried
#: first when it leaves at most this many core exponents
PLAIN_MAX_CORE = 8
#: its tolerances (the method before the Floquet core): estimate and left-out coupling
PLAIN_ESTIMATE_TOL = 1e-10
PLAIN_COUPLING_TOL = 1e-6


def _plain_result(lam, M, pairs: PairTerms, omega, steps, flow_all, ratio_tol, max_core
                  ) -> ReducedFloquetResult | None:
    """The cheap split for orbits whose weak exponents barely feel the core (the paper's
    problem): a core of the exponents the plain second order does not certify to
    PLAIN_ESTIMATE_TOL, its monodromy, the others' plain second-order values; None when that
    core exceeds PLAIN_MAX_CORE (or max_core) or its left-out coupling T |sum_{f, k} term| exceeds
    PLAIN_COUPLING_TOL (then the Floquet-core method below)."""
    period = 2.0 * np.pi / omega
    corr = pairs.total.sum(axis=1)
    ratio = np.max(pairs.ratio, axis=1)
    estimate = period * np.abs(corr) * ratio
    core = core_set(lam, ratio, estimate, omega, ratio_tol, PLAIN_ESTIMATE_TOL)
    if core.sum() > min(PLAIN_MAX_CORE, max_core):
        return None
    K, W = np.nonzero(core)[0], np.nonzero(~core)[0]
    coupling = float(np.max(np.abs(pairs.correction(K, W)))) * period if W.size else 0.0
    if not coupling < PLAIN_COUPLING_TOL:
        return None
    mu_core, vectors = np.linalg.eig(core_monodromy(lam, M, core, omega, steps))
    core_trivial = _trivial_index(mu_core, vectors, flow_all[core])
    mu_other = np.exp((lam[W] + corr[W]) * period)
    big = np.abs(mu_other) > SMALL_MULTIPLIER
    predicted = float(np.max(estimate[W][big])) if big.any() else 0.0
    return _assembled(mu_core, core_trivial, mu_other, converged=True,
                      coupling_error=coupling, predicted_error=predicted)


def _assembled(mu_core, core_trivial: int, mu_other, **fields) -> ReducedFloquetResult:
    """The result from the core's and the others' multipliers: sorted by decreasing modulus,
    the core mask and the trivial index carried along, the other ``fields`` as given."""
    mu = np.concatenate([mu_core, mu_other])
    is_core = np.arange(mu.size) < len(mu_core)
    order = np.argsort(-np.abs(mu), kind="stable")
    trivial = int(np.nonzero(order == core_trivial)[0][0])
    return ReducedFloquetResult(multipliers=mu[order], trivial_index=trivial,
                                core=is_core[order], **fields)


def hinted_core(lam: np.ndarray, core: np.ndarray, hint: np.ndarray | None,
                limit: int) -> np.ndarray:
    """The first core ``core`` with, for each exponent of ``hint`` (the core exponents of a
    nearby orbit), the nearest exponent of ``lam`` (each taken once), closed under
    conjugation; ``core`` itself when there is no hint or the result exceeds ``limit``."""
    if hint is None or len(hint) == 0:
        return core
    out = core.copy()
    free = np.ones(lam.size, dtype=bool)
    for h in hint:
        dist = np.where(free, np.abs(lam - h), np.inf)
        k = int(np.argmin(dist))
        out[k], free[k] = True, False
    out = conjugate_closure(lam, out)
    return out if out.sum() <= limit else core


def reduced_floquet(
    hb: HarmonicBalance, z: np.ndarray, omega_s: float, steps: int = 256,
    ratio_tol: float = 1e-2, estimate_tol: float = 1e-7, max_core: int | None = None,
    max_rounds: int = 6, floquet_core: bool = True, half_wave: bool = False,
    core_hint: np.ndarray | None = None,
) -> ReducedFloquetResult:
    """Floquet multipliers of the orbit z at omega_s by the method of the module docstring;
    ``floquet_core=False`` stops after the plain split (unresolved when it does not
    converge: for small systems whose monodromy costs less than the Floquet core's rounds).
    ``half_wave``: at a half-wave symmetric orbit the Jacobian's harmonics are only the even
    ones (engine/half_wave.py), and only those are formed and summed. ``core_hint``: the
    ``core_exponents`` of a nearby orbit's result; the first core holds the exponents
    nearest them (:func:`hinted_core`), so that a core grown over several rounds there is
    not grown again from the start (the certificate is the same for any core)."""
    C, omega = hb.split(z)
    period = 2.0 * np.pi / omega
    lam, V = np.linalg.eig(averaged_jacobian(hb, C, omega_s))
    # the Floquet core's limit: beyond half the exponents the whole monodromy costs about as
    # much (the plain split keeps its own, PLAIN_MAX_CORE)
    core_limit = min(MAX_CORE, lam.size // 2) if max_core is None else max_core
    V_inv = np.linalg.inv(V)
    M = eigenbasis_harmonics(hb, C, omega_s, V, V_inv,
                             even_only=half_wave and is_half_wave_symmetric(hb, z))
    pairs = pair_terms(lam, M, omega, period)
    ratio = np.max(pairs.ratio, axis=1)
    core = core_set(lam, ratio, np.zeros(lam.size), omega, ratio_tol, np.inf)
    # the orbit's direction f(x(0)) in the eigen coordinates picks the trivial multiplier
    # when two lie near 1 (at a fold), as for the full monodromy
    flow_all = V_inv @ hb.model.rhs(hb.evaluate(C, [0.0])[:, 0], omega_s)
    plain = _plain_result(lam, M, pairs, omega, steps, flow_all, ratio_tol,
                          MAX_CORE if max_core is None else max_core)
    if plain is not None:
        return plain
    core = hinted_core(lam, core, core_hint, core_limit)
    tried = loose_core = core
    split = loose = None
    for _ in range(max_rounds if floquet_core else 0):
        if core.sum() > core_limit:
            split = None
            break
        split = _split(lam, M, pairs, core, omega, steps, flow_all[core], ratio_tol,
                       estimate_tol)
        tried = core
        if not split.add.any():
            break
        if split.loose:
            loose, loose_core = split, core
        core = conjugate_closure(lam, core | split.add)
    resolved = split is not None and not split.add.any()
    if not resolved and loose is not None:
        split, resolved = loose, True  # the core can grow no more: the fold pair looser
        tried = loose_core
    if not resolved:
        # not resolved: the averaged exponents, flagged (the caller takes another method)
        mu_core = np.exp(lam[core] * period)
        core_trivial = int(np.argmin(np.abs(mu_core - 1.0)))
        mu_other = np.exp(lam[~core] * period)
        converged, coupling, predicted, paired = False, np.inf, np.inf, 0
        how, fold = "unresolved", FoldPair(np.zeros(0), np.zeros(0))
    else:
        how, fold = "floquet_core", split.fold
        mu_core, core_trivial, mu_other = split.mu_core, split.core_trivial, split.mu_other
        paired = int(split.paired.sum())
        big_k = np.abs(mu_core) > SMALL_MULTIPLIER
        big_w = np.abs(mu_other) > SMALL_MULTIPLIER
        converged = True
        coupling = float(np.max(split.estimate_core[big_k])) if big_k.any() else 0.0
        predicted = float(np.max(split.estimate_other[big_w])) if big_w.any() else 0.0
    return _assembled(mu_core, core_trivial, mu_other, converged=bool(converged),
                      coupling_error=coupling, predicted_error=predicted, paired=paired,
                      split=how, pair_error=fold.error, fold_pair=fold.mode,
                      stability_decided=fold.decided, trivial_deviation=fold.deviation,
                      core_exponents=lam[tried] if resolved else None)
