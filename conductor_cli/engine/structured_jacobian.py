"""The harmonic-balance Jacobian in structured form: block diagonal per beam mode + low rank.

Derivation: docs/continuation.md, section 8. Unknowns and equations are those of
:meth:`HarmonicBalance.residual_and_jacobian` (``z = [vec C, omega]``, parameter ``omega_s``),
grouped as

* modal: for each beam mode i the 2K coefficients ``[c_{w_i}, c_{w_i'}]`` (rows: the position
  and velocity equations of mode i), and
* rest: the damper and wake coefficients ``c_v, c_q, c_v', c_q'`` (K each), ``omega``,
  ``omega_s`` (rows: their equations, the phase condition and an optional bordering row).

The w-velocity equations are multiplied by the mass matrix ``M_ww = I + 2 S^T diag(alpha_1) S``
(a row operation with det > 0: solutions and the sign of the determinant are unchanged), which
turns ``-M_ww^-1 force_w`` into ``force_w`` itself. The modal-modal part is then
``A0 + U W^T`` with ``A0`` block diagonal, block i::

    [[omega D + sigma I,              -I                    ],
     [K_i I + (i pi)^2 T[stretch],    omega D + sigma I + c0 I]]

(``T[g] = P diag(g(theta_s)) E``, ``c0 = 2 mu + 2 alpha f_L/omega_s``, ``sigma`` an optional
shift of the coefficient part, 0 for Newton) and the rank-(Ns + 2nK) correction

* mid-plane stretching, one rank-one term per time sample:
  ``(lambda/2) (i pi)^2 w_i(theta_s) (l pi)^2 w_l(theta_s)``,
* damper springs ``2 S_pi S_pl T[k_p + 3 gamma_p r_p^2]`` (rank K per damper),
* damper dashpots and in-span masses ``S_pi S_pl (2 c_p I + 2 alpha_1p (omega D + sigma I))``
  (rank K per damper).

The conductor self-damping ``b_i(a_i) w_i'`` (model/self_damping_term.py) acts mode by mode, so
it is block diagonal: block i gets ``T[d(b_i w_i')/dw_i]`` in its w columns and
``T[d(b_i w_i')/dw_i']`` in its w' columns (velocity rows), sampled at the AFT phases.

Everything is built from the time samples in O(N K (Ns + nK)) operations and memory; nothing
of size N^2 is formed.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from conductor_cli.engine.harmonic_balance import HarmonicBalance


@dataclass(frozen=True)
class StructuredJacobian:
    """Row-scaled, permuted harmonic-balance Jacobian (shapes for N modes, n dampers).

    blocks     (N, 2K, 2K)   A0, one block per beam mode
    low_left   (N, 2K, r)    U, r = Ns + 2 n K
    low_right  (N, 2K, r)    W (the correction is U W^T)
    modal_rest (N, 2K, mc)   modal rows, rest columns
    rest_modal (mr, N, 2K)   rest rows, modal columns
    rest_rest  (mr, mc)      rest rows, rest columns
    modal_index (N, 2K), rest_index (mc,) positions of the groups in the dense ordering
    mass_left (n, N): S; mass_weight (n,): 2 alpha_1 (M_ww = I + S^T diag(mass_weight) S)
    velocity_rows (N, K) dense positions of the w-velocity equations (scaled by M_ww)
    Rest rows sit at the dense positions of the first mr rest columns (the phase condition at
    omega's, a bordering row at omega_s's).
    """

    blocks: np.ndarray
    low_left: np.ndarray
    low_right: np.ndarray
    modal_rest: np.ndarray
    rest_modal: np.ndarray
    rest_rest: np.ndarray
    modal_index: np.ndarray
    rest_index: np.ndarray
    mass_left: np.ndarray
    mass_weight: np.ndarray
    velocity_rows: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        nm = self.modal_index.size
        return nm + self.rest_rest.shape[0], nm + self.rest_rest.shape[1]

    def scale_rows(self, rhs: np.ndarray) -> np.ndarray:
        """The row operation applied to a right-hand side in the dense ordering:
        w-velocity rows b -> M_ww b (per harmonic)."""
        out = np.array(rhs, dtype=np.result_type(rhs, self.blocks))
        b = out[self.velocity_rows]  # (N, K)
        out[self.velocity_rows] = b + self.mass_left.T @ (
            self.mass_weight[:, None] * (self.mass_left @ b)
        )
        return out


def _sample_operator(hb: HarmonicBalance, g: np.ndarray) -> np.ndarray:
    """T[g] = P diag(g) E for time series g (..., Ns): shape (..., K, K). As (P diag(g)) E, one
    (batched) matrix product: np.einsum with a path spent 0.1 ms per call finding it
    (docs/performance.md Sec. 8j)."""
    return (hb.P * g[..., None, :]) @ hb.E


def _samples(hb: HarmonicBalance, X: np.ndarray):
    m = hb.model
    w, v, q = X[m.iw], X[m.iv], X[m.iq]
    wd, qd = X[m.iwd], X[m.iqd]
    r = m.S @ w - v
    return w, wd, q, qd, m.k[:, None] + 3.0 * m.gamma[:, None] * r**2


def _self_damping_blocks(hb, X):
    """(T[d(b w')/dw], T[d(b w')/dw']) per beam mode (N, K, K) each, or None without the
    self-damping term: the derivatives of model/self_damping_term.py at the AFT samples X."""
    m = hb.model
    if m.self_damping is None:
        return None
    d_w, d_wd = m.self_damping.force_derivatives(X[m.iw], X[m.iwd], m.modal_omega)
    return _sample_operator(hb, d_w), _sample_operator(hb, d_wd)


def _modal_blocks(hb, w, omega, omega_s, shift, self_damping=None):
    m, p = hb.model, hb.model.params
    K = hb.K
    f_L = m.lift(omega_s)[0]
    c0 = 2.0 * p.mu + f_L * 2.0 * p.alpha / omega_s
    eye = np.eye(K)
    stretch = 0.25 * p.lambda_ * (m.modal_wavenumber_sq @ w**2)
    T_str = _sample_operator(hb, stretch)
    dtype = np.result_type(float, shift)
    blocks = np.zeros((m.N, 2 * K, 2 * K), dtype=dtype)
    blocks[:, :K, :K] = omega * hb.D + shift * eye
    blocks[:, :K, K:] = -eye
    blocks[:, K:, :K] = (
        m.modal_stiffness[:, None, None] * eye + m.modal_wavenumber_sq[:, None, None] * T_str
    )
    blocks[:, K:, K:] = omega * hb.D + (shift + c0) * eye
    if self_damping is not None:
        blocks[:, K:, :K] += self_damping[0]
        blocks[:, K:, K:] += self_damping[1]
    return blocks


def _low_rank(hb, w, T_kr, omega, shift):
    """U, W of the rank-(Ns + 2nK) modal-modal correction (module docstring)."""
    m, p = hb.model, hb.model.params
    N, n, K, Ns = m.N, m.n, hb.K, hb.n_samples
    ks = m.modal_wavenumber_sq
    r = Ns + 2 * n * K
    dtype = np.result_type(float, shift)
    U = np.zeros((N, 2 * K, r), dtype=dtype)
    W = np.zeros((N, 2 * K, r))
    a = 0.5 * p.lambda_ * ks[:, None] * w  # (N, Ns)
    U[:, K:, :Ns] = hb.P[None, :, :] * a[:, None, :]
    W[:, :K, :Ns] = ((ks[:, None] * w)[:, :, None] * hb.E[None, :, :]).transpose(0, 2, 1)
    eye = np.eye(K)
    for q in range(n):
        spring = slice(Ns + q * K, Ns + (q + 1) * K)
        dash = slice(Ns + (n + q) * K, Ns + (n + q + 1) * K)
        S_q = m.S[q][:, None, None]
        U[:, K:, spring] = 2.0 * S_q * T_kr[q][None]
        W[:, :K, spring] = S_q * eye
        mass = 2.0 * m.c_d[q] * eye + 2.0 * m.alpha_1[q] * (omega * hb.D + shift * eye)
        U[:, K:, dash] = S_q * mass[None]
        W[:, K:, dash] = S_q * eye
    return U, W


def _rest_layout(hb):
    """Offsets of c_v, c_q, c_v', c_q', omega, omega_s in the rest group."""
    n, K = hb.model.n, hb.K
    return {"v": 0, "q": n * K, "vd": (n + 1) * K, "qd": (2 * n + 1) * K,
            "omega": (2 * n + 2) * K, "omega_s": (2 * n + 2) * K + 1}


def _modal_rest(hb, C, T_kr, omega_s):
    """Modal rows, rest columns (N, 2K, mc): damper and wake forces on the modes, d/d omega
    (D C, with M_ww on the velocity rows) and d/d omega_s."""
    m, p = hb.model, hb.model.params
    N, n, K = m.N, m.n, hb.K
    o = _rest_layout(hb)
    f_L, df_L = m.lift(omega_s)
    out = np.zeros((N, 2 * K, o["omega_s"] + 1))
    eye = np.eye(K)
    for q in range(n):
        S_q = m.S[q][:, None, None]
        out[:, K:, o["v"] + q * K: o["v"] + (q + 1) * K] = -2.0 * S_q * T_kr[q][None]
        out[:, K:, o["vd"] + q * K: o["vd"] + (q + 1) * K] = -2.0 * S_q * m.c_d[q] * eye
    out[m.j, K:, o["q"]: o["q"] + K] = -f_L * eye
    Cw, Cwd = C[m.iw], C[m.iwd]
    MCwd = Cwd + m.S.T @ (2.0 * m.alpha_1[:, None] * (m.S @ Cwd))
    out[:, :K, o["omega"]] = Cw @ hb.D.T
    out[:, K:, o["omega"]] = MCwd @ hb.D.T
    dc0 = 2.0 * p.alpha * (df_L / omega_s - f_L / omega_s**2)
    out[:, K:, o["omega_s"]] = dc0 * Cwd
    out[m.j, K:, o["omega_s"]] -= df_L * C[m.iq]
    return out


def _rest_modal(hb, T_kr, omega_s):
    """Rest rows (damper, wake, phase; no bordering row), modal columns (mr, N, 2K)."""
    m, p = hb.model, hb.model.params
    N, n, K = m.N, m.n, hb.K
    o = _rest_layout(hb)
    out = np.zeros((o["omega"] + 1, N, 2 * K))
    eye = np.eye(K)
    for q in range(n):
        rows = slice(o["vd"] + q * K, o["vd"] + (q + 1) * K)
        S_q = (m.S[q] / m.alpha_2[q])[None, :, None]
        out[rows, :, :K] = -S_q * T_kr[q][:, None, :]
        out[rows, :, K:] = -S_q * m.c_d[q] * eye[:, None, :]
    out[o["qd"]: o["qd"] + K, m.j, K:] = -omega_s * p.F * eye
    out[o["omega"], m.j, hb.phase_index % K] = 1.0  # phase condition b_1(w_j) = 0
    return out


def _rest_rest(hb, C, X, q, qd, T_kr, omega, omega_s, shift):
    """Rest rows (no bordering row), rest columns (mr, mc)."""
    m, p = hb.model, hb.model.params
    n, K = m.n, hb.K
    o = _rest_layout(hb)
    dtype = np.result_type(float, shift)
    out = np.zeros((o["omega"] + 1, o["omega_s"] + 1), dtype=dtype)
    eye = np.eye(K)
    Cv, Cvd = C[m.iv], C[m.ivd]
    for q_ in range(n):
        v = slice(o["v"] + q_ * K, o["v"] + (q_ + 1) * K)
        vd = slice(o["vd"] + q_ * K, o["vd"] + (q_ + 1) * K)
        out[v, v] = omega * hb.D + shift * eye
        out[v, vd] = -eye
        out[v, o["omega"]] = hb.D @ Cv[q_]
        out[vd, v] = T_kr[q_] / m.alpha_2[q_]
        out[vd, vd] = omega * hb.D + (shift + m.c_d[q_] / m.alpha_2[q_]) * eye
        out[vd, o["omega"]] = hb.D @ Cvd[q_]
    cq, cqd = slice(o["q"], o["q"] + K), slice(o["qd"], o["qd"] + K)
    out[cq, cq] = omega * hb.D + shift * eye
    out[cq, cqd] = -eye
    out[cq, o["omega"]] = hb.D @ C[m.iq]
    damping = p.G * (p.C_L0**2 - 3.0 * q**2)
    out[cqd, cq] = -_sample_operator(hb, omega_s * p.G * (-6.0 * q * qd) - omega_s**2)
    out[cqd, cqd] = omega * hb.D + shift * eye - _sample_operator(hb, omega_s * damping)
    out[cqd, o["omega"]] = hb.D @ C[m.iqd]
    wd_j = X[m.iwd.start + m.j]
    out[cqd, o["omega_s"]] = -hb.P @ (damping * qd - 2.0 * omega_s * q + p.F * wd_j)
    return out


def _index_maps(hb):
    m, K = hb.model, hb.K
    k = np.arange(K)
    modal = np.empty((m.N, 2 * K), dtype=int)
    modal[:, :K] = (np.arange(m.N)[:, None]) * K + k
    modal[:, K:] = (m.d + np.arange(m.N)[:, None]) * K + k
    states = np.concatenate([np.arange(m.N, m.d), np.arange(m.d + m.N, 2 * m.d)])
    rest = np.concatenate([(states[:, None] * K + k).ravel(),
                           [hb.n_states * K, hb.n_states * K + 1]])
    return modal, rest


def structured_jacobian(
    hb: HarmonicBalance, z: np.ndarray, omega_s: float, shift: complex = 0.0
) -> StructuredJacobian:
    """dF/d[z, omega_s] of the harmonic balance at (z, omega_s), structured (see module
    docstring); with ``shift`` sigma, of F + sigma [vec C; 0] (sigma on the coefficient
    unknowns only), the shifted Hill matrix of a Floquet eigenproblem."""
    C, omega = hb.split(z)
    return structured_from_samples(hb, C, omega, hb.samples(C), omega_s, shift)


def structured_from_samples(hb, C: np.ndarray, omega, X: np.ndarray, omega_s: float,
                            shift: complex = 0.0) -> StructuredJacobian:
    """:func:`structured_jacobian` from the coefficients C (n_states, hb.K), omega and the
    orbit's samples X at hb's sample phases (n_states, hb.n_samples): ``hb`` may be a
    parity's operators (engine/half_wave.py, ``ParityBalance``), whose samples are the first
    half of the orbit's and whose C holds that parity's coefficients."""
    m = hb.model
    w, _, q, qd, kr = _samples(hb, X)
    T_kr = _sample_operator(hb, kr)  # (n, K, K): the dampers' spring stiffness operators
    U, W = _low_rank(hb, w, T_kr, omega, shift)
    modal, rest = _index_maps(hb)
    return StructuredJacobian(
        blocks=_modal_blocks(hb, w, omega, omega_s, shift, _self_damping_blocks(hb, X)),
        low_left=U,
        low_right=W,
        modal_rest=_modal_rest(hb, C, T_kr, omega_s),
        rest_modal=_rest_modal(hb, T_kr, omega_s),
        rest_rest=_rest_rest(hb, C, X, q, qd, T_kr, omega, omega_s, shift),
        modal_index=modal,
        rest_index=rest,
        mass_left=m.S,
        mass_weight=2.0 * m.alpha_1,
        velocity_rows=modal[:, hb.K:],
    )


def without_parameter(J: StructuredJacobian) -> StructuredJacobian:
    """dF/dz: the omega_s column dropped (a square system at fixed omega_s)."""
    return replace(J, modal_rest=J.modal_rest[:, :, :-1], rest_rest=J.rest_rest[:, :-1],
                   rest_index=J.rest_index[:-1])


def without_frequency(J: StructuredJacobian) -> StructuredJacobian:
    """dR/dC: the omega and omega_s columns and the phase row dropped (the Hill matrix)."""
    return replace(J, modal_rest=J.modal_rest[:, :, :-2], rest_rest=J.rest_rest[:-1, :-2],
                   rest_modal=J.rest_modal[:-1], rest_index=J.rest_index[:-2])


def bordered(J: StructuredJacobian, row: np.ndarray) -> StructuredJacobian:
    """[J; row]: one dense row (dense ordering, length of the columns) appended to the rest
    rows. The row is not scaled (it is not a w-velocity equation)."""
    row = np.asarray(row)
    return replace(
        J,
        rest_modal=np.concatenate([J.rest_modal, row[J.modal_index][None]]),
        rest_rest=np.concatenate([J.rest_rest, row[J.rest_index][None]]),
    )
