"""Galerkin reduced-order model of the conductor-damper-wake system (derivation: docs/model.md).

State vector (length 2*d, d = N + n + 1, N beam modes, n dampers)::

    x = [w_1..w_N, v_1..v_n, q, w_1'..w_N', v_1'..v_n', q']

with w_i the modal coordinates of ``w(xi, tau) = sum_i w_i sin(i*pi*xi)``, v_p the suspended
masses and q the wake variable of the lock-in mode j. Primes are derivatives in nondimensional
time tau = t/time_scale. The equations (all nondimensional)::

    M_ww w'' + (K_i + (lambda/4) (sum_l (l pi)^2 w_l^2) (i pi)^2) w_i
        + (2 mu + f_L 2 alpha / omega_s) w_i' - f_L q delta_ij + 2 sum_p S_pi fd_p = 0
    alpha_2p v_p'' - fd_p = 0
    q'' - omega_s G (C_L0^2 - 3 q^2) q' + omega_s^2 q - omega_s F w_j' = 0

(the sum over modes runs over ``params.mode_numbers``: 1..N or a chosen window; with
``params.self_damping`` the beam rows get + b_i(a_i) w_i' of
:mod:`conductor_cli.model.self_damping_term`)

with S_pi = sin(i pi xi_p), r_p = S_p.w - v_p, fd_p = c_dp r_p' + k_p r_p + gamma_p r_p^3,
K_i = (i pi)^4 + 2 s^2 (i pi)^2 and M_ww = I + 2 sum_p alpha_1p S_p S_p^T.

The right-hand side and its analytic Jacobian are vectorised over trailing sample axes:
``x`` of shape (2d,) or (2d, m).
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from conductor_cli.model.params import ModelParams


class ConductorModel:
    """First-order form x' = f(x; omega_s) of the Galerkin equations for given parameters."""

    def __init__(self, params: ModelParams):
        """``params.lift_reference_omega_s`` switches on wind-speed scaling of the lift: with
        the shedding frequency proportional to the wind speed V and the lift to V**2,
        f_L(omega_s) = f_L * (omega_s / lift_reference_omega_s)**2 (f_L given at the reference).
        Without it f_L is constant, as in the paper's omega_s continuation."""
        self.params = params
        self.lift_reference_omega_s = params.lift_reference_omega_s
        p = params
        self.mode_numbers = np.array(p.mode_numbers)
        self.N = p.n_beam_modes
        self.n = p.n_dampers
        self.d = p.n_dof
        self.j = p.lock_in_index  # 0-based position of the lock-in mode in the basis
        i = self.mode_numbers
        self.modal_wavenumber_sq = (i * np.pi) ** 2  # (i pi)^2
        self.modal_stiffness = (i * np.pi) ** 4 + 2.0 * p.s**2 * (i * np.pi) ** 2
        xi = np.array([dm.xi_s for dm in p.dampers])
        self.S = np.sin(np.outer(xi, i * np.pi))  # (n, N): S[p, i] = sin(i pi xi_p)
        self.alpha_1 = np.array([dm.alpha_1 for dm in p.dampers])
        self.alpha_2 = np.array([dm.alpha_2 for dm in p.dampers])
        self.c_d = np.array([dm.c_d for dm in p.dampers])
        self.k = np.array([dm.k for dm in p.dampers])
        self.gamma = np.array([dm.gamma for dm in p.dampers])
        self.self_damping = p.self_damping
        self.residual = None
        if p.residual_modes:  # residual-flexibility modes after the sine modes
            from conductor_cli.model.residual_modes import residual_modes_of

            self.residual = res = residual_modes_of(p)
            self.modal_wavenumber_sq = np.concatenate([self.modal_wavenumber_sq,
                                                       res.wavenumber_sq])
            self.modal_stiffness = np.concatenate([self.modal_stiffness, res.stiffness])
            self.S = np.concatenate([self.S, res.at_dampers], axis=1)
        self.modal_omega = np.sqrt(self.modal_stiffness)  # Omega_i of the bare mode
        self.mass_ww = np.eye(self.N) + 2.0 * (self.S.T * self.alpha_1) @ self.S
        self.inv_mass_ww = np.linalg.inv(self.mass_ww)
        # index slices into the state
        d = self.d
        self.iw = slice(0, self.N)
        self.iv = slice(self.N, self.N + self.n)
        self.iq = self.N + self.n
        self.iwd = slice(d, d + self.N)
        self.ivd = slice(d + self.N, d + self.N + self.n)
        self.iqd = d + self.N + self.n
        # complex parameters (model/complex_step.py) make every array complex: complex-step
        # derivatives in a parameter; real parameters keep the float arrays of before
        self.dtype = complex if getattr(params, "complex_step", False) else float

    def _dtype(self, x, omega_s):
        """float for real state, omega_s and parameters, else complex."""
        complex_in = np.iscomplexobj(x) or np.iscomplexobj(omega_s)
        return complex if complex_in or self.dtype is complex else float

    @property
    def n_states(self) -> int:
        return 2 * self.d

    def lift(self, omega_s: float) -> tuple[float, float]:
        """(f_L, d f_L / d omega_s) at the shedding frequency omega_s."""
        f_L = self.params.f_L
        ref = self.lift_reference_omega_s
        if ref is None:
            return f_L, 0.0
        return f_L * (omega_s / ref) ** 2, 2.0 * f_L * omega_s / ref**2

    @cached_property
    def lock_in_index(self) -> int:
        """Index in the state vector of the lock-in modal coordinate w_j."""
        return self.j

    # -- right-hand side ---------------------------------------------------------------
    def _damper_force(self, x):
        w, v = x[self.iw], x[self.iv]
        wd, vd = x[self.iwd], x[self.ivd]
        r = self.S @ w - v
        rd = self.S @ wd - vd
        kk = self.k.reshape((-1,) + (1,) * (x.ndim - 1))
        gg = self.gamma.reshape(kk.shape)
        cc = self.c_d.reshape(kk.shape)
        return cc * rd + kk * r + gg * r**3, r

    def rhs(self, x: np.ndarray, omega_s: float) -> np.ndarray:
        """f(x; omega_s) for x of shape (2d,) or (2d, m); returns the same shape.

        Complex x is kept complex (the right-hand side is a polynomial in x), which allows
        complex-step derivatives: Im f(x + i h e_k) / h = df/dx_k to rounding."""
        p = self.params
        x = np.asarray(x)
        if x.dtype.kind != "c":
            x = x.astype(float)
        f_L = self.lift(omega_s)[0]
        shape = (-1,) + (1,) * (x.ndim - 1)
        if self._dtype(x, omega_s) is complex:
            x = x.astype(complex)
        w, q = x[self.iw], x[self.iq]
        wd, qd = x[self.iwd], x[self.iqd]
        fd, _ = self._damper_force(x)
        stretch = 0.25 * p.lambda_ * (self.modal_wavenumber_sq @ w**2)
        force_w = (
            (
                self.modal_stiffness.reshape(shape)
                + stretch * self.modal_wavenumber_sq.reshape(shape)
            )
            * w
            + (2.0 * p.mu + f_L * 2.0 * p.alpha / omega_s) * wd
            + 2.0 * (self.S.T @ fd)
        )
        if self.self_damping is not None:
            force_w = force_w + self.self_damping.damping(w, wd, self.modal_omega) * wd
        force_w[self.j] -= f_L * q
        out = np.empty_like(x)
        out[: self.d] = x[self.d :]
        out[self.iwd] = -(self.inv_mass_ww @ force_w)
        out[self.ivd] = fd / self.alpha_2.reshape(shape)
        out[self.iqd] = (
            omega_s * p.G * (p.C_L0**2 - 3.0 * q**2) * qd
            - omega_s**2 * q
            + omega_s * p.F * wd[self.j]
        )
        return out

    def rhs_function(self, omega_s: float):
        """x -> f(x; omega_s) for one real state x of shape (2d,), for time integration:
        f(x) = A x + n(x) with A = df/dx(0; omega_s) (:meth:`trivial_jacobians`, every
        linear term) and n(x) the nonlinear rest of :meth:`rhs`,

            n_w'(x) = -M^-1 [(lambda/4) (sum_l (l pi)^2 w_l^2) (i pi)^2 w_i
                             + 2 S^T (gamma r^3) + (b(a) - b(0)) w_i'],
            n_v'(x) = gamma r^3 / alpha_2,   n_q'(x) = -3 omega_s G q^2 q',

        (b the self-damping term; b(0) = 0 for an amplitude exponent l > 2, and for l = 2
        the term is linear, all in A). The same function as :meth:`rhs` to rounding (the
        linear terms summed in another order), in a third of the operations: millions of
        calls on a state of a few modes spend most of their time in the per-call overhead
        of small-array operations (docs/performance.md Sec. 8o). Complex parameters or
        omega_s get :meth:`rhs` itself."""
        if self.dtype is complex or np.iscomplexobj(omega_s):
            return lambda x: self.rhs(x, omega_s)
        p = self.params
        N, n, d = self.N, self.n, self.d
        iq, iqd = self.iq, self.iqd
        A = np.array(self._rest_jacobian(omega_s))
        S, ST2, alpha_2 = self.S, 2.0 * self.S.T, self.alpha_2
        gamma = self.gamma if np.any(self.gamma != 0.0) else None
        ks, Minv, lambda_4 = self.modal_wavenumber_sq, self.inv_mass_ww, 0.25 * p.lambda_
        term = self.self_damping  # linear (in A) for the amplitude exponent l = 2
        damping = (term.damping_function(self.modal_omega)
                   if term is not None and term.exponent_y != 2.0 else None)
        wake = -3.0 * omega_s * p.G

        def f(x: np.ndarray) -> np.ndarray:
            w, wd, q = x[:N], x[d:d + N], x[iq]
            out = A @ x
            force = lambda_4 * (ks @ (w * w)) * (ks * w)
            if damping is not None:
                force += damping(w, wd) * wd
            if gamma is not None:
                cubic = gamma * (S @ w - x[N:N + n]) ** 3
                force += ST2 @ cubic
                out[d + N:d + N + n] += cubic / alpha_2
            out[d:d + N] -= Minv @ force
            out[iqd] += wake * q * q * x[iqd]
            return out

        return f

    def jacobian(self, x: np.ndarray, omega_s: float) -> np.ndarray:
        """df/dx: shape (2d, 2d) for x of shape (2d,), or (m, 2d, 2d) for x of shape (2d, m).

        The Jacobian at rest (:meth:`trivial_jacobians`: every entry that does not depend on
        the state) plus the state's terms: in the w' rows -M^-1 times the stretching
        (lambda/4) (sum_l (l pi)^2 w_l^2) (i pi)^2 delta_il + (lambda/2) (i pi)^2 w_i
        (l pi)^2 w_l, the cubic springs' 2 S^T diag(3 gamma r^2) S (and -2 S^T diag(3 gamma
        r^2) on the v columns) and the self-damping term's change from rest; the springs'
        3 gamma r^2 in the damper rows; -6 omega_s G q q' and -3 omega_s G q^2 in the wake
        row. The same derivatives as :meth:`jacobian_direct` (which forms every entry, and
        gives the rest Jacobian) to rounding; faster where the states are many (measured at
        24 states: 417 against 647 us at the 144 Gauss nodes of a half-period monodromy,
        the same at 12 samples). Complex x, omega_s or parameters give a complex result
        (complex-step derivatives)."""
        p = self.params
        dt = self._dtype(x, omega_s)
        x = np.asarray(x, dtype=dt)
        single = x.ndim == 1
        X = x[:, None] if single else x
        m = X.shape[1]
        N, n, d = self.N, self.n, self.d
        Minv, MS, Mks, d_wd_rest = self._state_parts
        J = np.empty((m, 2 * d, 2 * d), dtype=dt)
        J[:] = self._rest_jacobian(omega_s)
        w, q, qd = X[self.iw], X[self.iq], X[self.iqd]
        wt = w.T  # (m, N)
        r = (self.S @ w - X[self.iv]).T  # (m, n)
        g = 3.0 * self.gamma[None, :] * r**2  # the springs' stiffness increments (m, n)
        ks = self.modal_wavenumber_sq
        stretch = 0.25 * p.lambda_ * (wt**2 @ ks)  # (m,)
        u = ks[None, :] * wt  # (l pi)^2 w_l
        rows = slice(d, d + N)
        Bw = J[:, rows, :N]
        Bw += stretch[:, None, None] * Mks[None]
        Bw -= (0.5 * p.lambda_) * (u @ Minv.T)[:, :, None] * u[:, None, :]
        MSg = MS[None, :, :] * g[:, None, :]  # (m, N, n)
        Bw += MSg @ self.S
        J[:, rows, N:N + n] -= MSg
        if self.self_damping is not None:
            d_w, d_wd = self.self_damping.force_derivatives(w, X[self.iwd], self.modal_omega)
            Bw -= Minv[None, :, :] * d_w.T[:, None, :]
            change = d_wd.T if d_wd_rest is None else d_wd.T - d_wd_rest.T
            J[:, rows, d:d + N] -= Minv[None, :, :] * change[:, None, :]
        ga = g / self.alpha_2[None, :]
        vrows = np.arange(d + N, d + N + n)
        J[:, d + N:d + N + n, :N] += ga[:, :, None] * self.S[None, :, :]
        J[:, vrows, N + np.arange(n)] -= ga
        ws_G = omega_s * p.G
        J[:, self.iqd, self.iq] += ws_G * (-6.0 * q * qd)
        J[:, self.iqd, self.iqd] += ws_G * (-3.0 * q**2)
        return J[0] if single else J

    @cached_property
    def _state_parts(self):
        """(M^-1, -2 M^-1 S^T, -M^-1 diag((i pi)^2), the self-damping d(b w')/dw' at rest or
        None) for :meth:`jacobian`."""
        Minv = self.inv_mass_ww
        _, (_, d_wd) = self._rest_parts
        return Minv, -2.0 * (Minv @ self.S.T), -(Minv * self.modal_wavenumber_sq[None, :]), d_wd

    def _rest_jacobian(self, omega_s) -> np.ndarray:
        """:meth:`trivial_jacobians` at one omega_s (the last one kept: a Newton solve at a
        fixed omega_s and a monodromy ask for the same one)."""
        real = not np.iscomplexobj(omega_s) and self.dtype is float
        cached = getattr(self, "_rest_cache", None)
        if real and cached is not None and cached[0] == omega_s:
            return cached[1]
        J = self.trivial_jacobians([omega_s])[0]
        if real:
            J.flags.writeable = False
            self._rest_cache = (float(omega_s), J)
        return J

    def jacobian_direct(self, x: np.ndarray, omega_s: float) -> np.ndarray:
        """df/dx with every entry formed from the equations (the reference of
        :meth:`jacobian`, and the rest Jacobian of :meth:`trivial_jacobians`); shapes and
        complex inputs as :meth:`jacobian`."""
        p = self.params
        dt = self._dtype(x, omega_s)
        x = np.asarray(x, dtype=dt)
        f_L = self.lift(omega_s)[0]
        single = x.ndim == 1
        X = x[:, None] if single else x
        m = X.shape[1]
        N, n, d = self.N, self.n, self.d
        w, q, qd = X[self.iw], X[self.iq], X[self.iqd]
        _, r = self._damper_force(X)
        J = np.zeros((m, 2 * d, 2 * d), dtype=dt)
        J[:, np.arange(d), d + np.arange(d)] = 1.0
        # derivatives of fd_p (m, n, .)
        kr = self.k[None, :] + 3.0 * self.gamma[None, :] * (r.T**2)  # (m, n)
        dfd_dw = kr[:, :, None] * self.S[None, :, :]  # (m, n, N)
        dfd_dv = -kr  # diagonal (m, n)
        dfd_dwd = np.broadcast_to(self.c_d[None, :, None] * self.S[None, :, :], (m, n, N))
        dfd_dvd = -np.broadcast_to(self.c_d[None, :], (m, n))
        # derivatives of force_w (m, N, .)
        ks = self.modal_wavenumber_sq
        wt = w.T  # (m, N)
        stretch = 0.25 * p.lambda_ * (wt**2 @ ks)  # (m,)
        dF_dw = np.zeros((m, N, N), dtype=dt)
        dF_dw[:, np.arange(N), np.arange(N)] = self.modal_stiffness[None, :] + stretch[:, None] * ks
        dF_dw += (
            0.5
            * p.lambda_
            * (ks[None, :, None] * wt[:, :, None])
            * (ks[None, None, :] * wt[:, None, :])
        )
        dF_dw += 2.0 * np.einsum("pi,mpl->mil", self.S, dfd_dw)
        dF_dv = 2.0 * self.S.T[None, :, :] * dfd_dv[:, None, :]  # (m, N, n)
        dF_dq = np.zeros((m, N), dtype=dt)
        dF_dq[:, self.j] = -f_L
        dF_dwd = np.broadcast_to(
            (2.0 * p.mu + f_L * 2.0 * p.alpha / omega_s) * np.eye(N), (m, N, N)
        ) + 2.0 * np.einsum("pi,mpl->mil", self.S, dfd_dwd)
        dF_dvd = 2.0 * self.S.T[None, :, :] * dfd_dvd[:, None, :]
        if self.self_damping is not None:
            d_w, d_wd = self.self_damping.force_derivatives(w, X[self.iwd], self.modal_omega)
            diag = np.arange(N)
            dF_dw[:, diag, diag] += d_w.T
            dF_dwd = dF_dwd.copy()
            dF_dwd[:, diag, diag] += d_wd.T
        Minv = self.inv_mass_ww
        rows = slice(d, d + N)
        J[:, rows, self.iw] = -Minv @ dF_dw
        J[:, rows, self.iv] = -Minv @ dF_dv
        J[:, rows, self.iq] = -(dF_dq @ Minv.T)
        J[:, rows, self.iwd] = -Minv @ dF_dwd
        J[:, rows, self.ivd] = -Minv @ dF_dvd
        # damper rows
        inv_a2 = 1.0 / self.alpha_2
        vrows = np.arange(d + N, d + N + n)
        J[:, vrows, :N] = dfd_dw * inv_a2[None, :, None]
        J[:, vrows, N + np.arange(n)] = dfd_dv * inv_a2[None, :]
        J[:, vrows, d : d + N] = dfd_dwd * inv_a2[None, :, None]
        J[:, vrows, d + N + np.arange(n)] = dfd_dvd * inv_a2[None, :]
        # wake row
        qrow = self.iqd
        J[:, qrow, self.iq] = omega_s * p.G * (-6.0 * q * qd) - omega_s**2
        J[:, qrow, self.iqd] = omega_s * p.G * (p.C_L0**2 - 3.0 * q**2)
        J[:, qrow, d + self.j] = omega_s * p.F
        return J[0] if single else J

    @cached_property
    def _rest_parts(self) -> tuple[np.ndarray, np.ndarray]:
        """(df/dx at x = 0 and omega_s = 1, the omega_s-free part of d(force_w)/dw' at rest:
        the dampers' dashpots and the self-damping term), for :meth:`trivial_jacobians`."""
        x = np.zeros(self.n_states, dtype=self._dtype(np.zeros(1), 1.0))
        X = x[:, None]
        N, n = self.N, self.n
        dfd_dwd = np.broadcast_to(self.c_d[None, :, None] * self.S[None, :, :], (1, n, N))
        dashpots = 2.0 * np.einsum("pi,mpl->mil", self.S, dfd_dwd)
        d_wd = None
        if self.self_damping is not None:
            _, d_wd = self.self_damping.force_derivatives(X[self.iw], X[self.iwd],
                                                          self.modal_omega)
        return self.jacobian_direct(x, 1.0), (dashpots, d_wd)

    def trivial_jacobians(self, omega_s) -> np.ndarray:
        """df/dx at the trivial state x = 0 for each shedding frequency in ``omega_s``:
        shape (len(omega_s), 2d, 2d), bit for bit equal to ``jacobian_direct(0, w)`` (and
        ``jacobian(0, w)``, which adds zeros to it) for each w.

        At x = 0 only three blocks depend on omega_s (the rest, including the self-damping
        term's derivative at rest, does not): the lift column M^-1 e_j f_L(omega_s) of the
        w' rows, their damping -M^-1 ((2 mu + 2 alpha f_L/omega_s) I + dashpots), and the wake
        row's -omega_s^2 (q), omega_s G C_L0^2 (q') and omega_s F (w_j'). Those are set with
        the operations of :meth:`jacobian_direct`, elementwise over the omega_s (so a Hopf
        scan, hundreds of rest Jacobians, gives the same numbers); the rest is copied from
        one rest Jacobian."""
        p = self.params
        base, (dashpots, d_wd) = self._rest_parts
        ws_all = np.atleast_1d(np.asarray(omega_s))
        d, N = self.d, self.N
        rows = slice(d, d + N)
        Minv = self.inv_mass_ww
        diag = np.arange(N)
        out = np.empty((ws_all.size, *base.shape),
                       dtype=np.result_type(base.dtype, ws_all.dtype, float))
        out[...] = base
        ws = ws_all
        f_L = np.broadcast_to(self.lift(ws)[0], ws.shape)  # (elementwise: one w at a time)
        out[:, rows, self.iq] = f_L[:, None] * Minv[:, self.j]
        damping = 2.0 * p.mu + f_L * 2.0 * p.alpha / ws
        dF_dwd = damping[:, None, None] * np.eye(N)[None, :, :] + dashpots
        if d_wd is not None:
            dF_dwd[:, diag, diag] += d_wd.T
        out[:, rows, self.iwd] = -Minv @ dF_dwd
        out[:, self.iqd, self.iq] = -ws**2
        out[:, self.iqd, self.iqd] = ws * p.G * p.C_L0**2
        out[:, self.iqd, d + self.j] = ws * p.F
        return out

    def trivial_jacobian_terms(self, omega_s) -> tuple[np.ndarray, tuple]:
        """The omega_s-dependence of :meth:`trivial_jacobians` as four scalar coefficients
        times constant matrices, A(omega_s) = A_0 + sum_m c_m(omega_s) B_m: the
        coefficients c (len(omega_s), 4) = (f_L, 2 mu + 2 alpha f_L / omega_s, omega_s^2,
        omega_s) and B_m as (column, row) rank-one factors or a (w', w') block: B_0 = M^-1
        e_j in the w' rows of the q column (the lift), B_1 = -M^-1 (the damping of the w'
        rows), B_2 = -e_q' e_q^T, B_3 = e_q' (G C_L0^2 e_q' + F e_w'j)^T (the wake row).
        Each c_m is monotone in omega_s > 0 (f_L constant or ~ omega_s^2, :meth:`lift`).
        For the Hopf scan's exclusion test (engine/hopf.py); a test holds it to
        :meth:`trivial_jacobians`."""
        p = self.params
        ws = np.asarray(omega_s, dtype=float)
        f_L = np.broadcast_to(self.lift(ws)[0], ws.shape)
        coeffs = np.stack([f_L, 2.0 * p.mu + f_L * 2.0 * p.alpha / ws, ws**2, ws], axis=-1)
        n = self.n_states
        col_q, row_q, e_qd, row_w = (np.zeros(n) for _ in range(4))
        col_q[self.iwd] = self.inv_mass_ww[:, self.j]
        row_q[self.iq] = 1.0
        e_qd[self.iqd] = 1.0
        row_w[self.iqd] = p.G * p.C_L0**2
        row_w[self.d + self.j] = p.F
        return coeffs, ((col_q, row_q), -self.inv_mass_ww, (-e_qd, row_q), (e_qd, row_w))

    def rhs_omega_s_derivative(self, x: np.ndarray, omega_s: float) -> np.ndarray:
        """df/d(omega_s) at fixed x, same shape as x (complex for complex input)."""
        p = self.params
        x = np.asarray(x, dtype=self._dtype(x, omega_s))
        out = np.zeros_like(x)
        wd, q, qd = x[self.iwd], x[self.iq], x[self.iqd]
        f_L, df_L = self.lift(omega_s)
        # d(force_w)/d omega_s, force_w = (2 mu + f_L 2 alpha/omega_s) w' - f_L q e_j + ...
        dforce = (df_L * 2.0 * p.alpha / omega_s - f_L * 2.0 * p.alpha / omega_s**2) * wd
        dforce[self.j] -= df_L * q
        out[self.iwd] = -np.tensordot(self.inv_mass_ww, dforce, axes=(1, 0))
        out[self.iqd] = p.G * (p.C_L0**2 - 3.0 * q**2) * qd - 2.0 * omega_s * q + p.F * wd[self.j]
        return out

    # -- observables -------------------------------------------------------------------
    def basis_shapes(self, xi) -> np.ndarray:
        """The basis functions at the points ``xi``, shape (len(xi), N): sin(i pi xi) for the
        sine modes, then the residual modes' shapes (:mod:`residual_modes`)."""
        xi = np.atleast_1d(np.asarray(xi))
        out = np.sin(np.outer(xi, self.mode_numbers * np.pi))
        if self.residual is not None:
            out = np.concatenate([out, self.residual.shapes(xi)], axis=1)
        return out

    @cached_property
    def span_grid(self) -> tuple[np.ndarray, np.ndarray]:
        """(401 points evenly over [0, 1], the basis functions there): the span maximum's grid."""
        xi = np.linspace(0.0, 1.0, 401)
        return xi, self.basis_shapes(xi)

    def displacement(self, x: np.ndarray, xi: np.ndarray) -> np.ndarray:
        """w(xi, tau) = sum_i w_i phi_i(xi) for states x (2d, m): returns (len(xi), m)
        (phi_i = sin(i pi xi), and the residual modes' shapes)."""
        return self.basis_shapes(xi) @ np.atleast_2d(x.T).T[self.iw]

    def damper_stroke(self, x: np.ndarray) -> np.ndarray:
        """Relative stroke v_p - w(xi_p) of each damper, shape (n, m) (or (n,))."""
        return x[self.iv] - np.tensordot(self.S, x[self.iw], axes=(1, 0))

    def energy(self, x: np.ndarray) -> np.ndarray:
        """Mechanical energy of the conservative part (no damping, no wake), in the beam's
        normalisation (beam equations multiplied by 1/2, damper equations as they stand)::

            E = 1/4 w'.M_ww w' + 1/2 sum alpha_2p v_p'^2 + 1/4 sum K_i w_i^2
                + (lambda/32) (sum (i pi)^2 w_i^2)^2 + sum (k_p r_p^2/2 + gamma_p r_p^4/4)
        """
        p = self.params
        w, wd, vd = x[self.iw], x[self.iwd], x[self.ivd]
        r = np.tensordot(self.S, w, axes=(1, 0)) - x[self.iv]
        shape = (-1,) + (1,) * (x.ndim - 1)
        kin = 0.25 * np.sum(wd * np.tensordot(self.mass_ww, wd, axes=(1, 0)), axis=0)
        kin = kin + 0.5 * np.sum(self.alpha_2.reshape(shape) * vd**2, axis=0)
        pot = 0.25 * np.sum(self.modal_stiffness.reshape(shape) * w**2, axis=0)
        pot = (
            pot + p.lambda_ / 32.0 * np.tensordot(self.modal_wavenumber_sq, w**2, axes=(0, 0)) ** 2
        )
        pot = pot + np.sum(
            0.5 * self.k.reshape(shape) * r**2 + 0.25 * self.gamma.reshape(shape) * r**4, axis=0
        )
        return kin + pot
