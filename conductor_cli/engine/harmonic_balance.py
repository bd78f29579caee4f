"""Harmonic balance with the alternating frequency-time (AFT) scheme for periodic orbits.

A T-periodic solution of the autonomous system x' = f(x; omega_s), written in the phase
theta = omega*t (omega = 2*pi/T), is approximated by the truncated real Fourier series::

    x(theta) = a_0 + sum_{h=1..H} a_h cos(h theta) + b_h sin(h theta)

with coefficients C (n_states x K, K = 2H+1, columns ordered a_0, a_1, b_1, a_2, b_2, ...).
Galerkin projection of omega dx/dtheta = f(x) on the Fourier basis gives the residual::

    R(C, omega; omega_s) = omega C D^T - P f(C E^T)^T            (n_states x K)

where E (Ns x K) evaluates the basis at Ns equispaced phases, P (K x Ns) is the discrete
projection (P E = I) and D (K x K) is d/dtheta on the coefficients. f is evaluated in time
(AFT); with Ns >= 4H+1 the cubic nonlinearities of the model are projected without aliasing.
The autonomous phase is fixed by b_1(w_j) = 0, i.e. the lock-in coordinate's first harmonic is a
pure cosine. Derivation and the Jacobian: docs/continuation.md.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from conductor_cli.model.equations import ConductorModel


def fourier_basis(harmonics: int, phases: np.ndarray) -> np.ndarray:
    """E[s, :] = [1, cos(theta_s), sin(theta_s), cos(2 theta_s), ...] of shape (len, 2H+1)."""
    phases = np.atleast_1d(np.asarray(phases, dtype=float))
    h = np.arange(1, harmonics + 1)
    out = np.empty((phases.size, 2 * harmonics + 1))
    out[:, 0] = 1.0
    out[:, 1::2] = np.cos(np.outer(phases, h))
    out[:, 2::2] = np.sin(np.outer(phases, h))
    return out


def derivative_matrix(harmonics: int) -> np.ndarray:
    """D (K x K) with (D c) the coefficients of d/dtheta of the series with coefficients c."""
    K = 2 * harmonics + 1
    D = np.zeros((K, K))
    for h in range(1, harmonics + 1):
        D[2 * h - 1, 2 * h] = h  # new a_h = h b_h
        D[2 * h, 2 * h - 1] = -h  # new b_h = -h a_h
    return D


def projection_matrix(harmonics: int, n_samples: int) -> np.ndarray:
    """P (K x Ns), the discrete Fourier projection at equispaced phases: P E = I."""
    phases = 2.0 * np.pi * np.arange(n_samples) / n_samples
    E = fourier_basis(harmonics, phases)
    P = (2.0 / n_samples) * E.T
    P[0] *= 0.5
    return P


def trig_grid(harmonics: int, grid: int = 0) -> int:
    """The number of phases on which :func:`trig_max_abs` samples: ``grid`` or
    max(64, 16 H)."""
    return grid or max(64, 16 * harmonics)


@functools.lru_cache(maxsize=64)
def _sample_basis(harmonics: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(theta_k = 2 pi k / n, the Fourier basis at them (n, K)), read-only."""
    theta = 2.0 * np.pi * np.arange(n) / n
    E = fourier_basis(harmonics, theta)
    theta.flags.writeable = False
    E.flags.writeable = False
    return theta, E


def trig_sampled_max_abs(coeffs: np.ndarray, harmonics: int, grid: int = 0) -> np.ndarray:
    """max over the sample phases of :func:`trig_max_abs` of |sum_k c_k phi_k(theta)|, per
    coefficient row (m, K) -> (m,): within the factor :func:`sampled_fraction` below the
    true maximum."""
    _, E = _sample_basis(harmonics, trig_grid(harmonics, grid))
    return np.max(np.abs(np.atleast_2d(coeffs) @ E.T), axis=1)


def sampled_fraction(harmonics: int, grid: int = 0) -> float:
    """1 - (H pi / n)^2 / 2: a lower bound of (sampled maximum) / (maximum) of |f| for a
    trigonometric polynomial f of degree H sampled at n equispaced phases. The maximum M
    lies within pi / n of a sample, and |f''| <= H^2 M (Bernstein's inequality), so the
    sample there is at least M - (pi / n)^2 H^2 M / 2."""
    return 1.0 - 0.5 * (harmonics * np.pi / trig_grid(harmonics, grid)) ** 2


def trig_max_abs(
    coeffs: np.ndarray, harmonics: int, grid: int = 0, return_phase: bool = False
) -> np.ndarray:
    """max over theta of |f(theta)| = |sum_k c_k phi_k(theta)| for coefficient rows (..., K).

    Sampled on a fine grid (:func:`trig_grid`); every sample that is a local maximum of |f|
    and at least :func:`sampled_fraction` of the largest sample is refined (the maximum lies
    within a spacing of one of them: Bernstein's inequality; a near-sinusoid has two, at its
    positive and its negative peak, within a few per cent of each other) by Newton
    iterations on f' from the vertex of the parabola through the three samples around it;
    the largest is returned, or the largest sample's own peak unless another is larger by
    more than 1e-12 relative (a symmetric orbit keeps one phase). With z_h = a_h - i b_h,
    f' = -Im sum h z_h e^{i h theta} and f'' = -Re sum h^2 z_h e^{i h theta}. Accurate to
    rounding for smooth series. ``return_phase`` also returns the maximising phase.
    """
    c = np.atleast_2d(coeffs)
    K = 2 * harmonics + 1
    n = trig_grid(harmonics, grid)
    theta, E = _sample_basis(harmonics, n)
    vals = c @ E.T  # (m, n)
    mag = np.abs(vals)
    rows = np.arange(vals.shape[0])
    top = np.argmax(mag, axis=1)
    sampled = mag[rows, top]
    peak = ((mag >= np.roll(mag, 1, axis=1)) & (mag >= np.roll(mag, -1, axis=1))
            & (mag >= sampled_fraction(harmonics, grid) * (1.0 - 1e-12) * sampled[:, None]))
    peak[rows, top] = True
    r, k = np.nonzero(peak)  # (row-major: by row, then phase)
    # the vertex of the parabola through f at k - 1, k, k + 1 (cyclic), within a spacing
    fm, f0, fp = vals[r, k - 1], vals[r, k], vals[r, (k + 1) % n]
    curv = fm - 2.0 * f0 + fp
    safe = curv != 0
    shift = np.where(safe, 0.5 * (fm - fp) / np.where(safe, curv, 1.0), 0.0)
    th = theta[k] + (2.0 * np.pi / n) * np.clip(shift, -1.0, 1.0)
    h = np.arange(1, harmonics + 1)
    z = c[r, 1:K:2] - 1j * c[r, 2:K:2]
    hz, h2z = h * z, (h * h) * z
    limit = np.pi / n
    for _ in range(8):
        e = np.exp(1j * (th[:, None] * h))
        d2 = np.sum((h2z * e).real, axis=1)
        step = np.clip(np.sum((hz * e).imag, axis=1) / np.where(d2 != 0, d2, np.inf),
                       -limit, limit)  # d1 / d2 (0 where d2 = 0)
        th = th - step
        if np.all(np.abs(step) < 1e-15):
            break
    e = np.exp(1j * (th[:, None] * h))
    val = np.abs(c[r, 0] + np.sum((z * e).real, axis=1))
    worse = ~(val >= mag[r, k])  # Newton wandered (flat maximum): keep the sample
    if np.any(worse):
        th = np.where(worse, theta[k], th)
        val = np.where(worse, mag[r, k], val)
    if r.size > rows.size:  # a row with more than one candidate: its largest
        own = np.flatnonzero(k == top[r])  # one per row, in row order
        order = np.lexsort((-val, r))
        largest = order[np.r_[True, r[order][1:] != r[order][:-1]]]  # one per row
        pick = np.where(val[largest] > val[own] * (1.0 + 1e-12), largest, own)
        val, th = val[pick], th[pick]
    best = val
    if return_phase:
        return (best, th) if coeffs.ndim > 1 else (best[0], th[0])
    return best if coeffs.ndim > 1 else best[0]


@dataclass(frozen=True)
class HarmonicBalance:
    """Harmonic-balance discretisation of a :class:`ConductorModel`.

    Unknown vector z = [vec(C) (row-major, state-major), omega]; parameter omega_s.
    """

    model: ConductorModel
    harmonics: int
    n_samples: int

    def __post_init__(self):
        H, Ns = self.harmonics, self.n_samples
        if Ns < 2 * H + 1:
            raise ValueError("n_samples must be >= 2H+1")
        phases = 2.0 * np.pi * np.arange(Ns) / Ns
        E = fourier_basis(H, phases)
        P = projection_matrix(H, Ns)
        object.__setattr__(self, "E", E)
        object.__setattr__(self, "P", P)
        object.__setattr__(self, "D", derivative_matrix(H))
        K = 2 * H + 1
        # G[s, k, l] = P[k, s] E[s, l], for the Jacobian sum_s P[k,s] J_s[a,b] E[s,l]
        G = P.T[:, :, None] * E[:, None, :]
        object.__setattr__(self, "G", G.reshape(Ns, K * K))
        object.__setattr__(self, "phase_index", self.model.lock_in_index * K + 2)

    @property
    def K(self) -> int:
        return 2 * self.harmonics + 1

    @property
    def n_states(self) -> int:
        return self.model.n_states

    @property
    def n_unknowns(self) -> int:
        """Length of z = [vec(C), omega]."""
        return self.n_states * self.K + 1

    def split(self, z: np.ndarray) -> tuple[np.ndarray, float]:
        """(C, omega); omega complex for a complex z (complex-step derivatives)."""
        omega = complex(z[-1]) if np.iscomplexobj(z) else float(z[-1])
        return z[:-1].reshape(self.n_states, self.K), omega

    def join(self, C: np.ndarray, omega: float) -> np.ndarray:
        return np.concatenate([C.ravel(), [omega]])

    def samples(self, C: np.ndarray) -> np.ndarray:
        """States at the Ns AFT phases, shape (n_states, Ns)."""
        return C @ self.E.T

    def residual(self, z: np.ndarray, omega_s: float) -> np.ndarray:
        """[vec(R), phase condition] of length n_unknowns."""
        C, omega = self.split(z)
        X = self.samples(C)
        R = omega * (C @ self.D.T) - self.model.rhs(X, omega_s) @ self.P.T
        return np.concatenate([R.ravel(), [C[self.model.lock_in_index, 2]]])

    def residual_and_jacobian(self, z: np.ndarray, omega_s: float):
        """Residual F (n_unknowns,) and Jacobian dF/d[z, omega_s] (n_unknowns, n_unknowns+1)."""
        C, omega = self.split(z)
        ns, K = self.n_states, self.K
        X = self.samples(C)
        f = self.model.rhs(X, omega_s)
        dCdtheta = C @ self.D.T
        R = omega * dCdtheta - f @ self.P.T
        J = self.model.jacobian(X, omega_s)  # (Ns, ns, ns)
        T = (J.reshape(self.n_samples, ns * ns).T @ self.G).reshape(ns, ns, K, K)
        n = ns * K
        A = np.zeros((n + 1, n + 2), dtype=np.result_type(T, f, omega))
        # the state-major block -T[a, b, k, l] at row a K + k, column b K + l, written in
        # place (a view of A), then omega D on its diagonal blocks (= + kron(I, omega D))
        block = A[:n, :n].reshape(ns, K, ns, K)
        assert block.base is A  # splitting the axes of a slice is a view, never a copy
        np.negative(T.transpose(0, 2, 1, 3), out=block)
        diag = np.arange(ns)
        block[diag, :, diag, :] += omega * self.D
        A[:n, n] = dCdtheta.ravel()
        A[:n, n + 1] = -(self.model.rhs_omega_s_derivative(X, omega_s) @ self.P.T).ravel()
        A[n, self.phase_index] = 1.0
        F = np.concatenate([R.ravel(), [C[self.model.lock_in_index, 2]]])
        return F, A

    # -- conversions ---------------------------------------------------------------------
    def coefficients_from_samples(self, X: np.ndarray) -> np.ndarray:
        """Fourier coefficients (n_states, K) of states sampled at Ns equispaced phases."""
        return X @ self.P.T

    def evaluate(self, C: np.ndarray, phases: np.ndarray) -> np.ndarray:
        """States at arbitrary phases, shape (n_states, len(phases))."""
        return C @ fourier_basis(self.harmonics, phases).T

    def shift_phase(self, C: np.ndarray, delta: float) -> np.ndarray:
        """Coefficients of x(theta + delta)."""
        out = C.copy()
        for h in range(1, self.harmonics + 1):
            a, b = C[:, 2 * h - 1], C[:, 2 * h]
            ch, sh = np.cos(h * delta), np.sin(h * delta)
            out[:, 2 * h - 1] = a * ch + b * sh
            out[:, 2 * h] = b * ch - a * sh
        return out

    def fix_phase(self, C: np.ndarray) -> np.ndarray:
        """Shift so that w_j's first harmonic is a pure cosine with positive amplitude."""
        j = self.model.lock_in_index
        delta = np.arctan2(C[j, 2], C[j, 1])
        return self.shift_phase(C, delta)

    def resample(self, C: np.ndarray, harmonics: int) -> np.ndarray:
        """Coefficients truncated or zero-padded to another harmonic count."""
        K_new = 2 * harmonics + 1
        out = np.zeros((C.shape[0], K_new))
        k = min(K_new, C.shape[1])
        out[:, :k] = C[:, :k]
        return out
