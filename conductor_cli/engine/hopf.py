"""Hopf bifurcations of the trivial state x = 0 along omega_s, and periodic orbits started there.

The trivial state w = v = q = 0 is an equilibrium for every omega_s. Its linearisation
A(omega_s) = df/dx(0; omega_s) has complex pairs lambda = sigma +- i omega; a Hopf point is an
omega_s where sigma of one pair changes sign. Scanned on a grid, then located by Brent's
method on sigma of the pair nearest the crossing (|sigma| tolerance ~1e-12 relative).

From CERTIFIED_SCAN_STATES states the grid intervals where no eigenvalue can reach the
imaginary axis are excluded first (:func:`crossing_free_intervals`, Gershgorin discs of
A(omega_s) in the eigenbasis of A at a reference omega_s; docs/continuation.md, "The Hopf
scan"), and the eigenvalues are computed only at the ends of the other intervals: the same
crossings as the scan of every grid point, for a few eigendecompositions instead of one
eigenvalue problem per grid point.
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


#: states from which find_hopf_points excludes intervals by crossing_free_intervals (below,
#: one batched eigenvalue call for the whole grid is cheaper than the eigendecompositions)
CERTIFIED_SCAN_STATES = 64
#: a block of interval parts (crossing_free_intervals) this short, or one where a reference
#: excluded fewer parts, gets the eigenvalues at its grid points instead of another reference
CERTIFIED_MIN_BLOCK = 6
#: a block of at least this many grid intervals whose reference excluded nothing is split
#: in two halves with references of their own (a half that excluded nothing too is not
#: split again); a shorter block's runs left on either side of its reference get references
#: of their own only when it excluded CERTIFIED_MIN_GAIN parts (a reference costs about two
#: and a half eigenvalue problems at 410 states)
CERTIFIED_SPLIT_BLOCK = 48
CERTIFIED_MIN_GAIN = 8
#: the eigenvalues crossing_free_intervals diagonalises exactly per part (the wake pair
#: and the pair it mixes with most)
HOPF_BLOCK = 4
#: the largest scaling t (and 1 / t) between that block and the other eigenvalues
CERTIFIED_MAX_SCALE = 1e6
#: each grid interval is tested as n_states // CERTIFIED_STATES_PER_PART parts (at least 2,
#: at most CERTIFIED_MAX_PARTS): the block's discs grow with the change of the coefficients
#: over one part, and a part costs O(n) where a reference costs O(n^3)
CERTIFIED_STATES_PER_PART = 32
CERTIFIED_MAX_PARTS = 8


def crossing_free_intervals(model: ConductorModel, grid_ws: np.ndarray) -> np.ndarray:
    """Per interval [grid_ws[k], grid_ws[k+1]], True where no eigenvalue of the trivial
    Jacobian A(omega_s) lies on the imaginary axis for any omega_s in it (so no Hopf point).

    In the eigenbasis A(w_r) X = X Lambda of a reference w_r (A balanced, D^-1 A D by powers
    of 2, as every B_m), Y ~ X^-1, Y A(w) X = Lambda + F_0 + sum_m dc_m(w) Y B_m X
    (ConductorModel.trivial_jacobian_terms), dc_m = c_m(w) - c_m(w_r), F_0 = Y A(w_r) X -
    Lambda the decomposition's rounding. Gershgorin: each eigenvalue of A(w) lies in a disc
    about lambda_i + sum_m dc_m (Y B_m X)_ii of radius R_i = sum_k |F_0|_ik + sum_m |dc_m|
    sum_(k != i) |Y B_m X|_ik (+ the inverse's error, d/(1-d) ||Y A X||_inf with d = ||Y X -
    I||_inf). On an interval dc_m lies between its values at the ends (c_m monotone), which
    bounds the centre's real part and the radius; the interval is free where every disc
    stays off the axis. Each grid interval is tested as q equal parts (q from
    CERTIFIED_STATES_PER_PART, the block of :func:`_free_about` diagonalised at each part's
    left end) and is free when all its parts are. A reference at the middle of a block of
    parts; the blocks left on either side get references of their own, down to
    CERTIFIED_MIN_BLOCK parts, while the references pay (CERTIFIED_MIN_GAIN parts and
    CERTIFIED_SPLIT_BLOCK intervals). False everywhere where this cannot apply (omega_s <= 0,
    complex parameters, a defective reference)."""
    grid_ws = np.asarray(grid_ws, dtype=float)
    n_intervals = max(grid_ws.size - 1, 0)
    if n_intervals == 0 or grid_ws.min() <= 0.0 or model.dtype is complex:
        return np.zeros(n_intervals, dtype=bool)
    q = int(np.clip(model.n_states // CERTIFIED_STATES_PER_PART, 2, CERTIFIED_MAX_PARTS))
    fine = np.append((grid_ws[:-1, None] + np.diff(grid_ws)[:, None]
                      * (np.arange(q) / q)[None, :]).ravel(), grid_ws[-1])
    free = np.zeros(fine.size - 1, dtype=bool)
    coeffs, terms = model.trivial_jacobian_terms(fine)
    blocks = [(0, free.size, False)]  # (first part, end, a half of a block that gained 0)
    while blocks:
        a, b, halved = blocks.pop()
        if b - a < CERTIFIED_MIN_BLOCK:
            continue
        r = (a + b) // 2
        ok = _free_about(model, fine[r], coeffs[a:b + 1] - coeffs[r], terms)
        gained = 0 if ok is None else int(ok.sum())
        if gained == 0:
            # (an eigenvalue near the axis at w_r): the halves get references of their own,
            # but not the halves of a half that gained nothing either (no interval of the
            # window may be excludable: the default model's at N = 200)
            if b - a >= CERTIFIED_SPLIT_BLOCK * q and not halved:
                blocks += [(a, r, True), (r, b, True)]
            continue
        free[a:b] |= ok
        if gained < CERTIFIED_MIN_GAIN and b - a < CERTIFIED_SPLIT_BLOCK * q:
            continue  # the spectrum moves too fast here for a reference to pay
        # the runs of intervals left on either side of the reference
        edges = np.flatnonzero(np.diff(np.concatenate([[False], ~ok, [False]]).astype(int)))
        blocks += [(a + s, a + e, False) for s, e in zip(edges[::2], edges[1::2], strict=True)]
    return free.reshape(n_intervals, q).all(axis=1)


def _free_about(model, omega_r, dc, terms) -> np.ndarray | None:
    """crossing_free_intervals over one block: ``dc`` (n_points, 4) the coefficient changes
    from the reference at the block's grid points; per interval True if free, None when the
    reference's eigenvector matrix is too ill-conditioned to say anything.

    The HOPF_BLOCK eigenvalues whose discs grow fastest relative to their distance from the
    axis (the wake pair and the pairs it mixes with, which move with omega_s at first order)
    are treated as a block S: at each interval's left end the block T_SS of the matrix in
    the reference eigenbasis is diagonalised exactly (T_SS = V Lambda' V^-1, a 4 x 4), and
    the discs are those of D^-1 diag(V^-1, I) T diag(V, I) D, D = diag(t on S, 1 on the
    others) for some t > 0 (the block's many small couplings to the others weigh 1/t, the
    others' to the block t)."""
    from scipy.linalg import matrix_balance

    A = model.trivial_jacobians([omega_r])[0]
    # a diagonal similarity D^-1 A D by powers of 2 (exact; LAPACK gebal): the states'
    # scales differ by ~1e12 (w against w', q against q'), and the rounding bound below
    # is only as tight as the matrix is balanced
    _, (scale, _) = matrix_balance(A, permute=False, separate=True)
    A = A * scale[None, :] / scale[:, None]
    lam, X = np.linalg.eig(A)
    try:
        Y = np.linalg.inv(X)
    except np.linalg.LinAlgError:
        return None
    n = lam.size
    eps = np.finfo(float).eps
    absY, absX = np.abs(Y), np.abs(X)
    F0 = Y @ (A @ X)
    F0[np.diag_indices(n)] -= lam
    # the products' own rounding, n eps |Y| |A| |X|, on top of F_0's rows
    R0 = np.abs(F0).sum(axis=1) + n * eps * (absY @ (np.abs(A) @ absX)).sum(axis=1)
    delta = float(np.abs(Y @ X - np.eye(n)).sum(axis=1).max()) + n * eps * float(
        (absY @ absX).sum(axis=1).max())
    if not delta < 0.1:
        return None
    grow = 1.0 + 4.0 * n * eps
    full = []  # Y B_m X (n, n) of each term, balanced as A (D^-1 B_m D)
    for term in terms:
        if isinstance(term, tuple):  # a rank-one term: (Y col) (row X)
            col, row = term
            full.append(np.outer(Y @ (col / scale), (row * scale) @ X))
        else:  # the (w', w') block
            s_w = scale[model.iwd]
            full.append(Y[:, model.iwd] @ ((term * s_w[None, :] / s_w[:, None])
                                           @ X[model.iwd, :]))
    absF = [np.abs(F) * grow for F in full]
    shift = np.stack([np.diagonal(F).real for F in full], axis=1)  # (n, 4)
    diag_abs = np.stack([np.abs(np.diagonal(F)) for F in full], axis=1)
    # the block S: the fastest-growing discs against their distance from the axis
    step = np.abs(dc[1:] - dc[:-1]).max(axis=0)  # the largest change over one interval
    rate = sum(step[m] * (absF[m].sum(axis=1) - diag_abs[:, m]) for m in range(4))
    k_block = min(HOPF_BLOCK, n)
    S = np.sort(np.argsort(-rate / np.maximum(np.abs(lam.real), 1e-300),
                           kind="stable")[:k_block])
    in_S = np.zeros(n, dtype=bool)
    in_S[S] = True
    Rm = ~in_S
    # per term: the others' rows over the others' columns (off the diagonal) and over S;
    # the block's rows over the others
    off_R = np.stack([(a[:, Rm].sum(axis=1) - np.where(Rm, np.diagonal(a), 0.0))
                      for a in absF], axis=1)  # (n, 4)
    col_S = np.stack([a[:, S].sum(axis=1) for a in absF], axis=1)  # (n, 4)
    row_SR = np.stack([a[np.ix_(S, Rm)].sum(axis=1) for a in absF], axis=1)  # (|S|, 4)
    row_SR0 = np.abs(F0[np.ix_(S, Rm)]).sum(axis=1) + (R0 - np.abs(F0).sum(axis=1))[S]
    F_SS = np.stack([F[np.ix_(S, S)] for F in full])  # (4, |S|, |S|)
    # per interval: the coefficient changes from the reference at its two ends (the
    # extremes: c_m monotone) and over the interval itself
    ends = np.stack([dc[:-1], dc[1:]], axis=1)  # (n_intervals, 2, 4)
    C = np.abs(ends).max(axis=1)  # (n_intervals, 4)
    E = np.abs(dc[1:] - dc[:-1])  # (n_intervals, 4)
    # the block at each interval's left end, diagonalised
    T_SS = (np.diag(lam[S]) + F0[np.ix_(S, S)])[None] + np.einsum("km,mab->kab", dc[:-1],
                                                                 F_SS)
    lam_S, V = np.linalg.eig(T_SS)
    try:
        W = np.linalg.inv(V)
    except np.linalg.LinAlgError:
        return None
    resid = W @ T_SS @ V
    resid[:, np.arange(S.size), np.arange(S.size)] -= lam_S
    G = np.abs(np.einsum("kab,mbc,kcd->kmad", W, F_SS, V))  # (n_intervals, 4, |S|, |S|)
    v_rows = np.abs(V).sum(axis=2).max(axis=1)  # (n_intervals,)
    kappa = (np.maximum(1.0, np.abs(W).sum(axis=2).max(axis=1))
             * np.maximum(1.0, v_rows))
    # the others' rows: centre from the reference; radius over the others, and over S
    # (through V) times t
    # (the least and largest of dc_m (Y B_m X)_ii over the two ends, summed over m)
    e_min, e_max = ends.min(axis=1), ends.max(axis=1)  # (n_intervals, 4)
    s_pos, s_neg = np.maximum(shift, 0.0).T, np.minimum(shift, 0.0).T  # (4, n)
    low = lam.real + e_min @ s_pos + e_max @ s_neg  # (n_intervals, n)
    high = lam.real + e_max @ s_pos + e_min @ s_neg
    fixed_other = (R0[None, :] * np.maximum(1.0, v_rows)[:, None] + C @ off_R.T
                   + 4.0 * n * eps * (C @ np.abs(shift).T))  # (n_intervals, n)
    col_S0 = np.abs(F0[:, S]).sum(axis=1)  # F_0's part in the block's columns, scaled by t
    to_S = v_rows[:, None] * (col_S0[None, :] + C @ col_S.T)  # (n_intervals, n)
    # the block's rows: centre from its own eigenvalues at the left end; radius within the
    # block, and over the others divided by t
    G_diag = np.einsum("kmaa->kma", G)  # (n_intervals, 4, |S|)
    G_off = G.sum(axis=3) - G_diag
    move_S = np.einsum("km,kma->ka", E, G_diag)
    fixed_S = np.einsum("km,kma->ka", E, G_off) + np.abs(resid).sum(axis=2)
    from_S = np.einsum("kab,kb->ka", np.abs(W), row_SR0[None, :] + C @ row_SR.T)
    low_S, high_S = lam_S.real - move_S, lam_S.real + move_S
    norm = (float(np.abs(lam).max()) + (C @ np.abs(shift).T).max(axis=1)
            + (fixed_other + to_S).max(axis=1) + (fixed_S + from_S).max(axis=1))
    # the inverse's error through both similarities, diag(V, I) and D (t within
    # [1 / CERTIFIED_MAX_SCALE, CERTIFIED_MAX_SCALE])
    margin = CERTIFIED_MAX_SCALE * kappa * delta / (1.0 - delta) * norm  # (n_intervals,)
    # Gershgorin after the similarity diag(t on S, 1): the others' discs need
    # t < (d_r - fixed_r) / to_S_r, the block's t > from_S_s / (d_s - fixed_s), d the
    # distance of each centre's range from the axis; free where such a t exists
    d_other = np.maximum(low, -high)[:, Rm] - fixed_other[:, Rm] - margin[:, None]
    d_S = np.maximum(low_S, -high_S) - fixed_S - margin[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        t_high = np.where(to_S[:, Rm] > 0, d_other / to_S[:, Rm], np.inf).min(axis=1)
        t_low = np.where(from_S > 0, from_S / d_S, 0.0).max(axis=1)
    t_low = np.maximum(t_low, 1.0 / CERTIFIED_MAX_SCALE)
    t_high = np.minimum(t_high, CERTIFIED_MAX_SCALE)
    ok = (np.all(d_other > 0, axis=1) & np.all(d_S > 0, axis=1) & (t_low < t_high)
          & np.isfinite(t_low) & np.all(np.isfinite(fixed_S + from_S), axis=1))
    return ok


def find_hopf_points(
    model: ConductorModel, omega_s_range: tuple[float, float], grid: int = 301,
    certify: bool | None = None,
) -> list[HopfPoint]:
    """All Hopf points of the trivial state with omega_s in the range, in increasing omega_s:
    a sign change of the real part of a pair between grid points, matched one to one by
    nearest eigenvalue. ``certify`` (default: from CERTIFIED_SCAN_STATES states) skips the
    intervals :func:`crossing_free_intervals` excludes; False computes every grid point."""
    if certify is None:
        certify = model.n_states >= CERTIFIED_SCAN_STATES
    from scipy.optimize import brentq  # lazily: scipy.optimize costs ~0.1 s to import

    lo, hi = omega_s_range
    grid_ws = np.linspace(lo, hi, grid)
    check = ~crossing_free_intervals(model, grid_ws) if certify else np.ones(grid - 1, bool)
    at = np.union1d(np.nonzero(check)[0], np.nonzero(check)[0] + 1)
    pairs = dict(zip(at.tolist(), (_upper(row) for row in
                                   _sorted_eigenvalues(model.trivial_jacobians(grid_ws[at]))),
                     strict=True)) if at.size else {}
    found = []
    for k in np.nonzero(check)[0].tolist():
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
