"""Fold (limit-point) curves of periodic orbits in the plane (omega_s, p).

A fold of the one-parameter family is a point where F_z (the harmonic-balance Jacobian in z,
phase condition included) is singular while [F_z, F_omega_s] has full rank. Minimally
augmented system (Govaerts, Numerical Methods for Bifurcations of Dynamical Equilibria,
SIAM 2000, ch. 4): with bordering vectors b, c and

    [[F_z, b], [c^T, 0]] [v; g] = [0; 1],        [[F_z^T, c], [b^T, 0]] [w; h] = [0; 1],

g(U) vanishes exactly where F_z is singular (g = h), and dg/du_k = -w^T (d F_z/du_k) v.
The curve is [F; g] = 0 in U = [z, omega_s, p] (n + 1 equations, n + 2 unknowns), continued
by curve.CurveTracer; the second derivatives come from ParameterPlane.hessian_row
(complex step). b, c are set to the normalised w, v at each accepted point.

Test functions on the curve (codimension-two points):

* ``cusp``: the fold's quadratic coefficient w^T F_zz[v, v]; it vanishes where two fold
  curves meet and the hysteresis loop closes (Kuznetsov, Elements of Applied Bifurcation
  Theory, 3rd ed., Sec. 8.2);
* ``fold_torus``: the bialternate product prod_{i<k}(mu_i mu_k - 1) over the multipliers
  other than the two at 1 (events.torus_test on them); it vanishes where a complex pair
  crosses the unit circle on the fold curve (a fold-Neimark-Sacker point), confirmed by a
  complex pair on the unit circle (events.is_torus).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import lu_factor, lu_solve

from conductor_cli.engine.codim2.plane import ParameterPlane
from conductor_cli.engine.events import signed_product
from conductor_cli.engine.floquet import FloquetResult
from conductor_cli.engine.problem import PeriodicOrbitProblem


def _bordered(Fz: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    n = Fz.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = Fz
    M[:n, n] = b
    M[n, :n] = c
    return M


def null_vectors(Fz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(right, left) singular vectors of the smallest singular value of Fz."""
    U, _, Vt = np.linalg.svd(Fz)
    return Vt[-1].copy(), U[:, -1].copy()


def without_fold_pair(fl: FloquetResult) -> np.ndarray:
    """The multipliers other than the two nearest 1 (the trivial one and the fold's)."""
    mu = np.asarray(fl.multipliers)
    keep = np.argsort(np.abs(mu - 1.0))[2:]
    return mu[keep]


def is_torus_pair(fl: FloquetResult, tol: float = 1e-3) -> bool:
    """A complex pair of :func:`without_fold_pair` within ``tol`` of the unit circle."""
    mu = without_fold_pair(fl)
    cplx = mu[np.abs(mu.imag) > 1e-6]
    return bool(cplx.size and np.min(np.abs(np.abs(cplx) - 1.0)) < tol)


def fold_torus_test(fl: FloquetResult) -> float:
    """prod_{i<k} (mu_i mu_k - 1) over :func:`without_fold_pair` (real; finite with hundreds
    of multipliers by :func:`conductor_cli.engine.events.signed_product`)."""
    mu = without_fold_pair(fl)
    i, k = np.triu_indices(mu.size, 1)
    return signed_product(mu[i] * mu[k] - 1.0)


@dataclass
class FoldSystem:
    """The minimally augmented fold system of the module docs; ``with_floquet`` adds the
    fold-torus test (a monodromy matrix per tested point)."""

    plane: ParameterPlane
    test_names = ("cusp", "fold_torus")
    b: np.ndarray | None = None
    c: np.ndarray | None = None
    with_floquet: bool = True
    _last: dict = field(default_factory=dict)

    def _vectors(self, Fz: np.ndarray):
        if self.b is None or self.c is None:
            self.c, self.b = null_vectors(Fz)
        lu = lu_factor(_bordered(Fz, self.b, self.c), check_finite=False)
        n = Fz.shape[0]
        rhs = np.zeros(n + 1)
        rhs[-1] = 1.0
        vg = lu_solve(lu, rhs, check_finite=False)
        wh = lu_solve(lu, rhs, trans=1, check_finite=False)
        return vg[:n], float(vg[n]), wh[:n]

    def evaluate(self, U: np.ndarray):
        plane, n = self.plane, self.plane.n
        F, A, A_p = plane.jacobian(U)
        v, g, w = self._vectors(A[:, :n])
        row = plane.hessian_row(U, w, np.concatenate([v, [0.0]]), A_p)
        self._last = {"U": U.copy(), "v": v, "w": w, "row": row}
        return np.concatenate([F, [g]]), np.vstack([A, -row])

    def snapshot(self):
        """The state a trace changes (the bordering vectors), for :meth:`restore`."""
        return (self.b, self.c)

    def restore(self, state) -> None:
        self.b, self.c = state

    def accept(self, U: np.ndarray) -> None:
        if not (self._last and np.array_equal(self._last["U"], U)):
            self.evaluate(U)
        v, w = self._last["v"], self._last["w"]
        self.c = v / np.linalg.norm(v)
        self.b = w / np.linalg.norm(w)

    def tests(self, U: np.ndarray) -> dict[str, float]:
        if not (self._last and np.array_equal(self._last["U"], U)):
            self.evaluate(U)
        v, w, row = self._last["v"], self._last["w"], self._last["row"]
        scale = np.linalg.norm(w) * np.linalg.norm(v) ** 2
        out = {"cusp": float(row[: self.plane.n] @ v) / scale}
        if self.with_floquet:
            fl = self.floquet(U)
            out["fold_torus"] = fold_torus_test(fl)
            out["floquet_max"] = float(fl.floquet_max)
            out["torus_pair"] = float(is_torus_pair(fl))
        return out

    def floquet(self, U: np.ndarray) -> FloquetResult:
        hb = self.plane.hb_at(float(U[-1]))
        return PeriodicOrbitProblem(hb.model, self.plane.settings).monodromy_floquet(
            U[:-2], float(U[-2]))
