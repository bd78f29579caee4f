"""Mean power of the wake oscillator's lift on a prescribed harmonic motion (reduced power).

The conductor's lock-in mode j moves harmonically, W_j(t) = Y sin(omega t) (Y the antinode
amplitude, single peak, m). The wake variable of the model (docs/model.md, Sec. 2) obeys,
projected on sin(j pi xi) and written in the phase theta = omega t with nu = omega_s/omega
(omega_s the shedding angular frequency of the wind, omega the vibration's)::

    q'' - nu G (C_L0^2 - 3 q^2) q' + nu^2 q = nu B cos(theta),      B = F_phys Y = F_D eta

(primes d/dtheta, eta = Y/D, F_D = F_phys D with F_phys the wake coupling of paper Eq. 9 in
1/m). Its periodic (locked) response q(theta) is found by harmonic balance. The lift per
unit length is 1/2 rho V^2 D (Q - (2 alpha/omega_s) dW/dt) (paper Eqs. 7-8), so the mean power
into the span of length L is, with V = nu f D / St (Strouhal) and f = omega/(2 pi)::

    P / (f^3 D^4 L) = p(eta, nu) = (pi rho nu^2 / (2 St^2)) eta [c_1 - alpha_D eta / nu]

with c_1 = <q cos(theta)> (mean over a period) and alpha_D = alpha_phys D. The derivation and
the mapping to the nondimensional groups F = F_phys r, alpha = alpha_phys r, f_L, omega_s is in
docs/model.md, Sec. 9. The reduced power at lock-in, :func:`lock_in_reduced_power`, is taken
at nu = 1 (shedding frequency St V/D = vibration frequency), the energy-balance method's
assumption. There, to first order in G C_L0^2 (averaging), q is in phase with the
displacement and feeds no power; the power comes from the Van der Pol nonlinearity (higher
harmonics) and its sign is the sign of -F. :func:`best_tuned_response` is a diagnostic: the
largest power over detuned locked responses, nu <= nu_max.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from conductor_cli.model.params import ParameterError, check_number


@dataclass(frozen=True)
class WakeCoefficients:
    """The wake-oscillator coefficients in the diameter-normalised form of the reduced power.

    C_L0    lift coefficient of the fixed cylinder (paper Eq. 9), > 0
    G       Van der Pol coefficient (paper Eq. 9), > 0
    F_D     F_phys * D, coupling of paper Eq. 9 times the diameter (F_phys in 1/m), nonzero
            (its sign decides whether the wake feeds or drains the motion at nu = 1)
    alpha_D alpha_phys * D, stall coefficient of paper Eq. 8 times D, >= 0
    """

    C_L0: float
    G: float
    F_D: float
    alpha_D: float = 0.0

    def __post_init__(self):
        for name in ("C_L0", "G"):
            if check_number(name, getattr(self, name)) <= 0:
                raise ParameterError(name, f"must be > 0, got {getattr(self, name)!r}")
        if check_number("F_D", self.F_D) == 0:
            raise ParameterError("F_D", "must be nonzero (no coupling, no lift power)")
        if check_number("alpha_D", self.alpha_D) < 0:
            raise ParameterError("alpha_D", f"must be >= 0, got {self.alpha_D!r}")

    def model_groups(self, D: float, r: float) -> dict[str, float]:
        """The nondimensional groups of ModelParams: F = F_phys r = F_D r/D, alpha = alpha_D r/D
        (docs/engineering.md, Sec. 2), G and C_L0 unchanged."""
        return {"F": self.F_D * r / D, "alpha": self.alpha_D * r / D,
                "G": self.G, "C_L0": self.C_L0}


@dataclass(frozen=True)
class WakeResponse:
    """A locked periodic wake response: Fourier coefficients [a_0, a_1..a_H, b_1..b_H] of
    q(theta), the tuning nu, residual norm, Newton status and the reduced power."""

    coefficients: np.ndarray
    nu: float
    residual: float
    converged: bool

    @property
    def c1(self) -> float:
        """<q cos theta> = a_1 / 2."""
        return 0.5 * float(self.coefficients[1])

    @property
    def phase(self) -> float:
        """Phase of the first harmonic, atan2(b_1, a_1) (0: q in phase with the velocity)."""
        H = (len(self.coefficients) - 1) // 2
        return math.atan2(self.coefficients[H + 1], self.coefficients[1])


class WakeHarmonicBalance:
    """Harmonic balance of the forced wake equation with H harmonics and Ns >= 4H+1 samples
    (the cubic term is projected without aliasing)."""

    def __init__(self, harmonics: int = 9, samples: int | None = None):
        H = int(harmonics)
        Ns = int(samples or 4 * H + 8)
        if Ns < 4 * H + 1:
            raise ValueError("samples must be >= 4H+1 (cubic nonlinearity)")
        self.H, self.Ns = H, Ns
        th = 2.0 * np.pi * np.arange(Ns) / Ns
        h = np.arange(1, H + 1)
        c, s = np.cos(np.outer(th, h)), np.sin(np.outer(th, h))
        one = np.ones((Ns, 1))
        self.theta = th
        self.E = np.hstack([one, c, s])
        self.Ed = np.hstack([0 * one, -h * s, h * c])
        self.Edd = np.hstack([0 * one, -(h**2) * c, -(h**2) * s])
        self.P = np.linalg.pinv(self.E)
        self.cos1 = np.cos(th)

    def residual(self, c, nu, G, C_L0, B):
        """R(c, nu) = P [q'' - nu G (C_L0^2 - 3q^2) q' + nu^2 q - nu B cos theta], with
        dR/dc and dR/dnu (analytic)."""
        q, qd, qdd = self.E @ c, self.Ed @ c, self.Edd @ c
        damp = G * (C_L0**2 - 3.0 * q**2)
        R = self.P @ (qdd - nu * damp * qd + nu**2 * q - nu * B * self.cos1)
        J = self.P @ (
            self.Edd
            - nu * damp[:, None] * self.Ed
            + (nu * G * 6.0 * q * qd)[:, None] * self.E
            + nu**2 * self.E
        )
        dnu = self.P @ (-damp * qd + 2.0 * nu * q - B * self.cos1)
        return R, J, dnu

    def solve_at_phase(self, phase, G, C_L0, B, guess: WakeResponse | None = None,
                       max_iter: int = 40) -> WakeResponse:
        """Locked response whose first harmonic has the phase ``phase`` (a_1 sin(phase) =
        b_1 cos(phase)); nu is an unknown. Newton from ``guess`` (default: the free limit cycle
        amplitude 2 C_L0/sqrt(3) at nu = 1)."""
        H = self.H
        if guess is None:
            c = np.zeros(2 * H + 1)
            amp = 2.0 * C_L0 / math.sqrt(3.0)
            c[1], c[H + 1] = amp * math.cos(phase), amp * math.sin(phase)
            nu = 1.0
        else:
            c, nu = guess.coefficients.copy(), guess.nu
        sp, cp = math.sin(phase), math.cos(phase)
        norm = np.inf
        for _ in range(max_iter):
            R, J, dnu = self.residual(c, nu, G, C_L0, B)
            F = np.concatenate([R, [c[1] * sp - c[H + 1] * cp]])
            A = np.zeros((2 * H + 2, 2 * H + 2))
            A[:-1, :-1], A[:-1, -1] = J, dnu
            A[-1, 1], A[-1, H + 1] = sp, -cp
            try:
                step = np.linalg.solve(A, -F)
            except np.linalg.LinAlgError:
                break
            c, nu = c + step[:-1], nu + step[-1]
            if np.max(np.abs(step)) < 1e-13 * max(1.0, np.max(np.abs(c))):
                R, _, _ = self.residual(c, nu, G, C_L0, B)
                norm = float(np.max(np.abs(R)))
                break
        ok = bool(np.isfinite(norm) and norm < 1e-10 and nu > 0)
        return WakeResponse(coefficients=c, nu=float(nu), residual=norm, converged=ok)

    def solve_at_nu(self, nu, G, C_L0, B, guess: WakeResponse,
                    max_iter: int = 40) -> WakeResponse:
        """Locked response at a fixed tuning nu (Newton on the coefficients from ``guess``)."""
        c = guess.coefficients.copy()
        norm = np.inf
        for _ in range(max_iter):
            R, J, _ = self.residual(c, nu, G, C_L0, B)
            try:  # J is square (2H+1): LU, the least-squares step only where it is singular
                step = np.linalg.solve(J, -R)
            except np.linalg.LinAlgError:
                step = np.linalg.lstsq(J, -R, rcond=None)[0]
            c = c + step
            if np.max(np.abs(step)) < 1e-13 * max(1.0, np.max(np.abs(c))):
                norm = float(np.max(np.abs(self.residual(c, nu, G, C_L0, B)[0])))
                break
        ok = bool(np.isfinite(norm) and norm < 1e-10)
        return WakeResponse(coefficients=c, nu=float(nu), residual=norm, converged=ok)


def power_prefactor(air_density: float, strouhal: float) -> float:
    """pi rho / (2 St^2) [kg/m^3]: p = prefactor * nu^2 * eta * (c_1 - alpha_D eta / nu)."""
    return math.pi * air_density / (2.0 * strouhal**2)


def reduced_power_of(response: WakeResponse, eta: float, coeffs: WakeCoefficients,
                     air_density: float, strouhal: float) -> float:
    """p = P/(f^3 D^4 L) [W/(m Hz^3 m^4)] of a locked response at amplitude eta = Y/D."""
    nu = response.nu
    return power_prefactor(air_density, strouhal) * nu**2 * eta * (
        response.c1 - coeffs.alpha_D * eta / nu
    )


@dataclass(frozen=True)
class LockInPower:
    """Best-tuned lock-in power at eta = Y/D: reduced power p, tuning nu = omega_s/omega,
    phase of q's first harmonic, Floquet multiplier modulus of the forced wake response
    (stable < 1), harmonic-truncation change (|p_H - p_H+4| / |p|) and status."""

    eta: float
    p: float
    nu: float
    phase: float
    multiplier: float
    truncation_change: float
    status: str  # "ok" | "unstable" | "not_converged"


def _power_at_phase(hb, phase, eta, coeffs, rho, st, guess):
    resp = hb.solve_at_phase(phase, coeffs.G, coeffs.C_L0, coeffs.F_D * eta, guess)
    if not resp.converged:
        return -np.inf, resp
    return reduced_power_of(resp, eta, coeffs, rho, st), resp


def _scan_branch(hb, eta, coeffs, rho, st, nu_max, scan_step):
    """Locked responses from phase pi/2 (nu ~ 1) downwards while Newton converges, nu grows
    (no fold) and nu <= nu_max; the branch's end at nu = nu_max is added when reached.
    Returns lists (phases, powers, responses)."""
    phases, vals, resps, guess = [], [], [], None
    for ph in np.arange(0.5 * np.pi - 0.02, -0.6, -scan_step):
        val, resp = _power_at_phase(hb, ph, eta, coeffs, rho, st, guess)
        if not resp.converged or (resps and resp.nu <= resps[-1].nu):
            break
        if resp.nu > nu_max:
            if resps:
                end = hb.solve_at_nu(nu_max, coeffs.G, coeffs.C_L0, coeffs.F_D * eta, resps[-1])
                if end.converged:
                    phases.append(end.phase)
                    vals.append(reduced_power_of(end, eta, coeffs, rho, st))
                    resps.append(end)
            break
        phases.append(ph)
        vals.append(val)
        resps.append(resp)
        guess = resp
    return phases, vals, resps


def best_tuned_response(eta, coeffs, air_density, strouhal, hb: WakeHarmonicBalance,
                        nu_max: float = 1.2, scan_step: float = 0.08):
    """Maximise p over the locked responses with tuning 1 <~ nu <= nu_max, along the branch
    parametrised by the phase of q's first harmonic (see :func:`_scan_branch`), then refine
    an interior maximum by golden-section search in the phase. Returns (p, WakeResponse)."""
    phases, vals, resps = _scan_branch(hb, eta, coeffs, air_density, strouhal, nu_max,
                                       scan_step)
    if not vals:
        return -np.inf, None
    k = int(np.argmax(vals))
    if k == 0 or k == len(vals) - 1:
        return vals[k], resps[k]
    a, b = phases[k + 1], phases[k - 1]
    g = (math.sqrt(5.0) - 1.0) / 2.0
    x1, x2 = b - g * (b - a), a + g * (b - a)
    args = (eta, coeffs, air_density, strouhal)
    f1 = _power_at_phase(hb, x1, *args, resps[k])
    f2 = _power_at_phase(hb, x2, *args, resps[k])
    while b - a > 1e-7:
        if f1[0] > f2[0]:
            b, x2, f2 = x2, x1, f1
            x1 = b - g * (b - a)
            f1 = _power_at_phase(hb, x1, *args, f2[1])
        else:
            a, x1, f1 = x1, x2, f2
            x2 = a + g * (b - a)
            f2 = _power_at_phase(hb, x2, *args, f1[1])
    best = f1 if f1[0] > f2[0] else f2
    if best[0] < vals[k] or best[1].nu > nu_max:
        return vals[k], resps[k]
    return best


#: the phase of q's first harmonic at which :func:`response_at_tuning` starts its branch
BRANCH_START_PHASE = 0.5 * np.pi - 0.02
#: the tuning step of the continuation in nu of :func:`response_at_tuning` and WakeBranch
NU_STEP = 0.005


def response_at_tuning(eta, nu, coeffs, hb: WakeHarmonicBalance) -> WakeResponse:
    """The locked response at a fixed tuning nu (e.g. nu = 1, shedding = vibration
    frequency), continued in nu from the branch start at phase BRANCH_START_PHASE."""
    B = coeffs.F_D * eta
    resp = hb.solve_at_phase(BRANCH_START_PHASE, coeffs.G, coeffs.C_L0, B)
    steps = max(2, int(abs(nu - resp.nu) / NU_STEP) + 1)
    for target in np.linspace(resp.nu, nu, steps)[1:]:
        resp = hb.solve_at_nu(target, coeffs.G, coeffs.C_L0, B, resp)
        if not resp.converged:
            break
    return resp


class WakeBranch:
    """The locked responses of one forcing B on the fixed tuning grid nu_k = nu_0 + k NU_STEP
    (k of either sign), nu_0 the tuning of the branch start at phase BRANCH_START_PHASE:
    each grid response is continued (Newton, :meth:`WakeHarmonicBalance.solve_at_nu`) from
    its neighbour towards nu_0 and kept, so that they depend on (H, G, C_L0, B) alone and a
    response at any tuning costs one step from the grid point before it. As in
    :func:`response_at_tuning`, the steps start from the branch start even where its own
    Newton did not converge, and the path ends at the first grid response after it that does
    not converge: tunings beyond give that response."""

    def __init__(self, hb: WakeHarmonicBalance, G: float, C_L0: float, B: float):
        self.hb, self.G, self.C_L0, self.B = hb, G, C_L0, B
        self.start = _read_only(hb.solve_at_phase(BRANCH_START_PHASE, G, C_L0, B))
        self._grid = {0: self.start}  # k -> response at nu_0 + k NU_STEP

    def _grid_response(self, k: int) -> WakeResponse:
        step = 1 if k > 0 else -1
        last = 0
        while last != k and (last + step) in self._grid:
            last += step
        resp = self._grid[last]
        while last != k and (resp.converged or last == 0):  # (from the start in any case)
            last += step
            resp = _read_only(self.hb.solve_at_nu(self.start.nu + last * NU_STEP, self.G,
                                                  self.C_L0, self.B, resp))
            self._grid[last] = resp
        return resp

    def at(self, nu: float) -> WakeResponse:
        """The locked response at tuning ``nu``: from the grid response nearest to it on the
        side of nu_0 (within NU_STEP), one Newton solve; unconverged when the path ended
        before it."""
        k = int((nu - self.start.nu) / NU_STEP)  # (towards zero: the grid point before nu)
        resp = self._grid_response(k)
        if resp.converged and nu == self.start.nu + k * NU_STEP:
            return resp
        if not resp.converged and k != 0:
            return resp
        return self.hb.solve_at_nu(nu, self.G, self.C_L0, self.B, resp)


def _read_only(resp: WakeResponse) -> WakeResponse:
    """``resp`` with its coefficients read-only (kept responses are shared)."""
    resp.coefficients.flags.writeable = False
    return resp


def floquet_multiplier(response: WakeResponse, coeffs: WakeCoefficients, eta: float,
                       hb: WakeHarmonicBalance) -> float:
    """Largest |multiplier| of the forced wake response over one period (2x2 monodromy of
    the variational equation, by time integration; < 1 is stable)."""
    from scipy.integrate import solve_ivp

    nu, G, C, B = response.nu, coeffs.G, coeffs.C_L0, coeffs.F_D * eta
    c = response.coefficients

    def f(t, y):
        q, qd = y[0], y[1]
        X = y[2:].reshape(2, 2)
        A = np.array([[0.0, 1.0], [-(nu**2) - nu * G * 6.0 * q * qd, nu * G * (C**2 - 3 * q**2)]])
        rhs = nu * G * (C**2 - 3.0 * q**2) * qd - nu**2 * q + nu * B * math.cos(t)
        return np.concatenate([[qd, rhs], (A @ X).ravel()])

    y0 = np.concatenate([[hb.E[0] @ c, hb.Ed[0] @ c], np.eye(2).ravel()])
    sol = solve_ivp(f, (0.0, 2.0 * np.pi), y0, rtol=1e-10, atol=1e-12)
    return float(np.max(np.abs(np.linalg.eigvals(sol.y[2:, -1].reshape(2, 2)))))


def power_curve_at_tuning(etas, coeffs: WakeCoefficients, air_density: float,
                          strouhal: float, nu: float = 1.0,
                          harmonics: int = 9) -> tuple[np.ndarray, list]:
    """p(eta) at the fixed tuning nu for increasing etas, continued in eta (each response
    the Newton start of the next). Returns (p array, nan where not converged; responses)."""
    hb = WakeHarmonicBalance(harmonics)
    etas = np.atleast_1d(np.asarray(etas, dtype=float))
    out = np.full(etas.size, np.nan)
    resps: list = []
    prev = None
    for k, eta in enumerate(etas):
        B = coeffs.F_D * eta
        resp = None
        if prev is not None:
            resp = hb.solve_at_nu(nu, coeffs.G, coeffs.C_L0, B, prev)
        if resp is None or not resp.converged:
            resp = response_at_tuning(eta, nu, coeffs, hb)
        resps.append(resp)
        if resp.converged:
            out[k] = reduced_power_of(resp, eta, coeffs, air_density, strouhal)
            prev = resp
    return out, resps


def detuning_sensitivity(eta: float, coeffs: WakeCoefficients, air_density: float,
                         strouhal: float, dnu: float = 0.01, harmonics: int = 15) -> float:
    """d ln p / d nu at nu = 1: (p(eta, 1 + dnu) - p(eta, 1 - dnu)) / (2 dnu p(eta, 1)), the
    relative change of the locked power per unit detuning nu = omega_s/omega (docs/model.md
    Sec. 9). The wind power laws fix p at nu = 1 only; a lock-in orbit whose frequency is not
    the shedding frequency receives p(eta, nu), and this number says how far that is from the
    calibrated value (nan if a response is not found)."""
    p = [power_curve_at_tuning([eta], coeffs, air_density, strouhal, nu=nu,
                               harmonics=harmonics)[0][0] for nu in (1.0 - dnu, 1.0, 1.0 + dnu)]
    return float((p[2] - p[0]) / (2.0 * dnu * p[1]))


def lock_in_reduced_power(eta: float, coeffs: WakeCoefficients, air_density: float,
                          strouhal: float, nu: float = 1.0, harmonics: int = 9) -> LockInPower:
    """The reduced power at lock-in, p(eta) at the tuning nu = omega_s/omega (default 1: the
    shedding frequency St V/D equals the vibration frequency, the energy-balance method's
    assumption), with two checks: the change of p from H to H+4 harmonics (status
    ``not_converged`` above 1e-6 relative) and the Floquet multiplier of the wake response
    (``unstable`` when >= 1: the locked response would not be observed)."""
    hb = WakeHarmonicBalance(harmonics)
    resp = response_at_tuning(eta, nu, coeffs, hb)
    nan = float("nan")
    if not resp.converged:
        return LockInPower(float(eta), nan, nu, nan, nan, nan, "not_converged")
    p = reduced_power_of(resp, eta, coeffs, air_density, strouhal)
    hb2 = WakeHarmonicBalance(harmonics + 4)
    H = hb.H
    pad = np.zeros(2 * hb2.H + 1)
    pad[: H + 1] = resp.coefficients[: H + 1]
    pad[hb2.H + 1: hb2.H + 1 + H] = resp.coefficients[H + 1:]
    r2 = hb2.solve_at_nu(nu, coeffs.G, coeffs.C_L0, coeffs.F_D * eta,
                         WakeResponse(pad, nu, resp.residual, True))
    p2 = reduced_power_of(r2, eta, coeffs, air_density, strouhal)
    change = abs(p2 - p) / max(abs(p), 1e-300)
    mult = floquet_multiplier(resp, coeffs, eta, hb)
    status = "ok"
    if not r2.converged or change > 1e-6:
        status = "not_converged"
    elif mult >= 1.0:
        status = "unstable"
    return LockInPower(eta=float(eta), p=float(p), nu=float(nu), phase=resp.phase,
                       multiplier=mult, truncation_change=change, status=status)


def reduced_power_by_time_integration(eta: float, nu: float, coeffs: WakeCoefficients,
                                      air_density: float, strouhal: float,
                                      q0: float = 0.0, periods: int = 400,
                                      average_periods: int = 20) -> float:
    """Independent check: integrate the forced wake equation (in theta) from q = q0, q' = 0
    for ``periods`` periods, then average (c_1 = <q cos theta>) over the last
    ``average_periods`` and return p(eta, nu). Valid where the response locks."""
    from scipy.integrate import solve_ivp

    G, C, B = coeffs.G, coeffs.C_L0, coeffs.F_D * eta

    def f(t, y):
        q, qd = y[0], y[1]
        return [qd, nu * G * (C**2 - 3 * q**2) * qd - nu**2 * q + nu * B * np.cos(t),
                q * np.cos(t)]

    t_start = 2.0 * np.pi * (periods - average_periods)
    first = solve_ivp(lambda t, y: f(t, y)[:2], (0.0, t_start), [q0, 0.0],
                      rtol=1e-11, atol=1e-13, method="DOP853")
    y1 = [first.y[0, -1], first.y[1, -1], 0.0]
    second = solve_ivp(f, (t_start, 2.0 * np.pi * periods), y1, rtol=1e-11, atol=1e-13,
                       method="DOP853")
    c1 = second.y[2, -1] / (2.0 * np.pi * average_periods)
    return power_prefactor(air_density, strouhal) * nu**2 * eta * (c1 - coeffs.alpha_D * eta / nu)


__all__ = [
    "LockInPower",
    "WakeCoefficients",
    "WakeHarmonicBalance",
    "WakeResponse",
    "best_tuned_response",
    "detuning_sensitivity",
    "floquet_multiplier",
    "power_curve_at_tuning",
    "lock_in_reduced_power",
    "power_prefactor",
    "reduced_power_by_time_integration",
    "reduced_power_of",
    "response_at_tuning",
]
