"""Hopf bifurcations of the trivial state x = 0 along omega_s, and periodic orbits started there.

The trivial state w = v = q = 0 is an equilibrium for every omega_s. Its linearisation
A(omega_s) = df/dx(0; omega_s) has complex pairs lambda = sigma +- i omega; a Hopf point is an
omega_s where sigma of one pair changes sign. Scanned on a grid, then located by Brent's
method on sigma of the pair nearest the crossing (|sigma| tolerance ~1e-12 relative).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from conductor_cli.model.equations import ConductorModel


@dataclass(frozen=True)
class HopfPoint:
    """omega_s at the crossing, the pair's frequency omega, eigenvector (complex, state-length)
    and the crossing direction d sigma / d omega_s (> 0: the pair becomes unstable)."""

    omega_s: float
    omega: float
    eigenvector: np.ndarray
    crossing_slope: float


def trivial_eigenvalues(model: ConductorModel, omega_s: float) -> np.ndarray:
    """Eigenvalues of df/dx at x = 0, sorted by imaginary part."""
    return _sorted_eigenvalues(model.trivial_jacobians([omega_s])[0])


def _sorted_eigenvalues(A: np.ndarray) -> np.ndarray:
    """Eigenvalues of A (n, n) or of each matrix of a stack (m, n, n) (one batched LAPACK
    call, the same numbers as one call per matrix), sorted by imaginary part."""
    lam = np.linalg.eigvals(A)
    return np.take_along_axis(lam, np.argsort(lam.imag, axis=-1), axis=-1)


def find_hopf_points(
    model: ConductorModel, omega_s_range: tuple[float, float], grid: int = 301
) -> list[HopfPoint]:
    """All Hopf points of the trivial state with omega_s in the range, in increasing omega_s."""
    from scipy.optimize import brentq  # lazily: scipy.optimize costs ~0.1 s to import

    lo, hi = omega_s_range
    grid_ws = np.linspace(lo, hi, grid)
    pairs = [_upper(row) for row in _sorted_eigenvalues(model.trivial_jacobians(grid_ws))]
    found = []
    for k in range(grid - 1):
        a, b = pairs[k], pairs[k + 1]
        if len(a) == 0 or len(b) == 0:
            continue
        # match pairs between grid points one to one by nearest eigenvalue; a pair without a
        # mutual partner (born from, or dying into, two real eigenvalues) is not a crossing
        dist = np.abs(b[None, :] - a[:, None])
        nearest = np.argmin(dist, axis=1)
        partner = b[nearest]
        mutual = a[np.argmin(dist, axis=0)[nearest]] == a
        crossing = mutual & (np.sign(a.real) != np.sign(partner.real)) & (a.real != 0)
        for lam_a in a[crossing]:

            def sigma(ws, target=lam_a):
                up = _upper_pairs(model, ws)
                return float(up[np.argmin(np.abs(up - target))].real)

            # bracket the tracked pair's real part
            ws_star = brentq(sigma, grid_ws[k], grid_ws[k + 1], xtol=1e-13, rtol=1e-14)
            found.append(_hopf_at(model, ws_star, lam_a, grid_ws[k + 1] - grid_ws[k]))
    found.sort(key=lambda h: h.omega_s)
    return found


def refine_hopf(model: ConductorModel, omega_s: float, omega: float,
                width: float | None = None) -> HopfPoint | None:
    """The Hopf point of the pair nearest i*omega, searched within omega_s +- width (default
    1% of omega_s). Used where a branch returns to zero amplitude."""
    from scipy.optimize import brentq

    width = width or 0.01 * abs(omega_s)
    target = complex(0.0, omega)

    def sigma(ws):
        up = _upper_pairs(model, ws)
        return float(up[np.argmin(np.abs(up - target))].real) if up.size else np.nan

    grid = np.linspace(omega_s - width, omega_s + width, 41)
    vals = np.array([sigma(ws) for ws in grid])
    ok = np.isfinite(vals)
    idx = np.nonzero(ok[:-1] & ok[1:] & (np.sign(vals[:-1]) != np.sign(vals[1:])))[0]
    if idx.size == 0:
        return None
    k = idx[np.argmin(np.abs(grid[idx] - omega_s))]
    ws_star = brentq(sigma, grid[k], grid[k + 1], xtol=1e-13, rtol=1e-14)
    return _hopf_at(model, ws_star, target, grid[1] - grid[0])


def _upper_pairs(model, omega_s):
    return _upper(trivial_eigenvalues(model, omega_s))


def _upper(lam: np.ndarray) -> np.ndarray:
    """The eigenvalues of positive imaginary part (one of each conjugate pair)."""
    scale = max(1.0, float(np.max(np.abs(lam))))
    return lam[lam.imag > 1e-9 * scale]


def _hopf_at(model, omega_s, near, dws) -> HopfPoint:
    A = model.jacobian(np.zeros(model.n_states), omega_s)
    lam, vec = np.linalg.eig(A)
    k = int(np.argmin(np.abs(lam - complex(0.0, abs(near.imag)))))
    h = 1e-6 * max(1.0, abs(omega_s))
    up_p = _upper_pairs(model, omega_s + h)
    up_m = _upper_pairs(model, omega_s - h)
    sp = up_p[np.argmin(np.abs(up_p - lam[k]))].real
    sm = up_m[np.argmin(np.abs(up_m - lam[k]))].real
    return HopfPoint(
        omega_s=float(omega_s),
        omega=float(abs(lam[k].imag)),
        eigenvector=vec[:, k],
        crossing_slope=float((sp - sm) / (2 * h)),
    )


def hopf_initial_coefficients(
    hopf: HopfPoint, lock_in_index: int, harmonics: int, amplitude: float
) -> np.ndarray:
    """Fourier coefficients (n_states, 2H+1) of eps*Re(phi e^{i theta}), scaled so that the
    lock-in coordinate is amplitude*cos(theta) (the harmonic-balance phase condition)."""
    phi = hopf.eigenvector
    phi = phi * np.exp(-1j * np.angle(phi[lock_in_index])) / abs(phi[lock_in_index])
    C = np.zeros((phi.size, 2 * harmonics + 1))
    C[:, 1] = amplitude * phi.real
    C[:, 2] = -amplitude * phi.imag
    return C
