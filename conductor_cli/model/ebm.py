"""Energy balance method (EBM): the steady aeolian vibration amplitude of a span.

At each vibration frequency f [Hz] (wind speed V = f D / St) the span vibrates in a standing
wave y(x, t) = y_max sin(kappa x) cos(2 pi f t), and y_max is the amplitude at which the power
the wind puts in equals the power taken out (docs/ebm.md §4)::

    L * Pw(y_max, f)  =  L * Psd(y_max, f, T)  +  sum_dampers Pd(y_max, f)        [W]

    Pw/L  = f^3 D^4 p(y_max/D)                    wind power law (wind_power.py)
    Psd/L = law.power_per_length(y_max, f, T)     self-damping law (self_damping.py)
    Pd    = 1/2 Re Z(omega) |omega y_max sin(kappa x_d)|^2     each damper at x_d

with kappa the wavenumber of the tensioned Euler-Bernoulli beam, EI kappa^4 + T kappa^2 =
m omega^2 (taut string + bending dispersion), lambda = 2 pi / kappa, and Z the mechanical
impedance (force / velocity) of the project's damper model at its attachment point: clamp
mass M_c, suspended mass M_d on a spring K (+ cubic K3, equivalent-linearised at the stroke)
and a dashpot C_d (docs/model.md; the same damper as the nonlinear model).

The damper is assumed not to change the standing wave (the usual EBM assumption,
``attachment="free_wave"``, the default). ``attachment="compliant"`` keeps the free wave's
amplitude but lets the damper's own force move its attachment point through the span end's
reactive receptance (:func:`attachment_receptance`)::

    W_p = y_max sin(kappa x_p) - sum_q H_pq i omega Z_q W_q,
    H_pq = sin(kappa x_<) cos(kappa x_>) / (T kappa)   (taut string; dampers at one end)

the real part of the Green function sin(kappa x_<) exp(-i kappa x_>) / (T kappa) of a
semi-infinite taut string fixed at the end, with the bending correction of
:func:`attachment_receptance` (its imaginary part is the power radiated into the span, which
the balance itself accounts for); for kappa x << 1 it is the spring T/x of the segment
between the clamp and the damper. Pd = 1/2 Re Z_p |omega W_p|^2. The nonlinear
model holds the same physics in its residual modes (docs/model.md Sec. 12); the free-wave
EBM does not, which matters when the damper's mass resonates on that segment
(docs/engineering.md Sec. 7). The
balance is the first amplitude, going up from zero, where the net input L Pw - L Psd - sum Pd
changes sign from positive to negative (a stable balance). Statuses per frequency:
``ok``; ``outside_law_range`` (a balance, but y_max/D outside the wind law's fitted range);
``no_balance`` (no + to - crossing for 1e-5 <= y/D <= ``y_over_d_search_max``: y_max = nan;
the net input stays positive up to the bound, or, not reachable with the shipped laws whose
wind input dominates at small amplitude, is already negative at y/D = 1e-5).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum
from typing import Protocol

import numpy as np
from scipy.optimize import brentq

from conductor_cli.model.params import ParameterError
from conductor_cli.model.wind_power import WindPowerLaw


class SelfDamping(Protocol):
    name: str

    def power_per_length(self, y, f, T): ...


class EbmStatus(StrEnum):
    OK = "ok"
    NO_BALANCE = "no_balance"
    OUTSIDE_LAW_RANGE = "outside_law_range"


def _require_positive(name: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ParameterError(name, f"must be a finite number > 0, got {value!r}")


@dataclass(frozen=True)
class EbmSpan:
    """The span: L [m], tension T [N], mass m [kg/m], bending stiffness EI [N m^2], D [m]."""

    L: float
    T: float
    m: float
    EI: float
    D: float

    def __post_init__(self):
        for key in ("L", "T", "m", "EI", "D"):
            _require_positive(f"span.{key}", getattr(self, key))


@dataclass(frozen=True)
class EbmDamper:
    """A Stockbridge damper in SI: position x_d [m] from the span end, clamp mass M_c [kg],
    suspended mass M_d [kg], spring K [N/m], cubic spring K3 [N/m^3], dashpot C_d [N s/m]."""

    x_d: float
    M_c: float
    M_d: float
    K: float
    C_d: float
    K3: float = 0.0

    def __post_init__(self):
        for key in ("x_d", "M_d", "K"):
            _require_positive(f"damper.{key}", getattr(self, key))
        for key in ("M_c", "C_d", "K3"):
            value = getattr(self, key)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ParameterError(f"damper.{key}",
                                     f"must be a finite number >= 0, got {value!r}")


def wavenumber(f, span: EbmSpan):
    """kappa [1/m] of EI kappa^4 + T kappa^2 = m (2 pi f)^2 (positive root), in the form
    kappa^2 = 2 m omega^2 / (T + sqrt(T^2 + 4 EI m omega^2)) (no cancellation when EI is small)."""
    omega = 2.0 * math.pi * np.asarray(f, dtype=float)
    T, EI, m = span.T, span.EI, span.m
    return np.sqrt(2.0 * m * omega**2 / (T + np.sqrt(T * T + 4.0 * EI * m * omega**2)))


def _transfer(omega: float, d: EbmDamper, K_eq: float) -> complex:
    """Stroke / attachment displacement R/W = -omega^2 M_d / (K_eq + i omega C_d - omega^2 M_d)
    (suspended mass: M_d V'' = K_eq R + C_d R', R = W - V)."""
    return -(omega**2) * d.M_d / (K_eq + 1j * omega * d.C_d - omega**2 * d.M_d)


def damper_stroke(omega: float, d: EbmDamper, attachment_amplitude):
    """Stroke amplitude |R| [m] for attachment amplitude |W| [m] (vectorised over |W|, and
    over omega broadcast with it).

    The cubic spring is equivalent-linearised, K_eq = K + 3/4 K3 |R|^2 (first harmonic of
    K3 R^3), so |R| = |W| |H(K_eq)| with H the transfer of :func:`_transfer`. With s = |R|^2,
    a = K - omega^2 M_d, b = 3/4 K3, c = omega C_d, q = omega^4 M_d^2 this is the cubic

        b^2 s^3 + 2 a b s^2 + (a^2 + c^2) s - q |W|^2 = 0,

    negative at s = 0 and increasing to +inf: the smallest positive real root is taken (the
    lower branch when the hardening spring gives three), found as an eigenvalue of the
    companion matrix and polished by two Newton steps.
    """
    w = np.abs(np.asarray(attachment_amplitude, dtype=float))
    if d.K3 == 0.0:
        return w * abs(_transfer(omega, d, d.K))
    omega_b, w_b = np.broadcast_arrays(np.asarray(omega, dtype=float), w)  # (omega may be
    omega_f = np.atleast_1d(omega_b).ravel()                               # an array too)
    a = d.K - omega_f**2 * d.M_d
    b = 0.75 * d.K3
    c = omega_f * d.C_d
    q = omega_f**4 * d.M_d**2
    flat = np.atleast_1d(w_b).ravel()
    p2, p1 = 2.0 * a / b, (a * a + c * c) / (b * b)
    p0 = -q * flat**2 / (b * b)
    companion = np.zeros((flat.size, 3, 3))  # of the monic s^3 + p2 s^2 + p1 s + p0
    companion[:, 0, 0] = -p2
    companion[:, 0, 1] = -p1
    companion[:, 0, 2] = -p0
    companion[:, 1, 0] = 1.0
    companion[:, 2, 1] = 1.0
    roots = np.linalg.eigvals(companion)
    scale = np.maximum(np.abs(roots).max(axis=1, keepdims=True), 1e-300)
    usable = (np.abs(roots.imag) <= 1e-7 * scale) & (roots.real > 0)
    s_root = np.where(usable, roots.real, np.inf).min(axis=1)
    s_root = np.where(flat == 0.0, 0.0, s_root)
    for _ in range(2):  # Newton polish on the cubic
        h = ((s_root + p2) * s_root + p1) * s_root + p0
        dh = (3.0 * s_root + 2.0 * p2) * s_root + p1
        s_root = np.where(dh > 0, s_root - h / np.where(dh > 0, dh, 1.0), s_root)
    out = np.sqrt(np.maximum(s_root, 0.0)).reshape(np.shape(w_b))
    return out if np.ndim(out) else float(out)


def damper_impedance(omega: float, d: EbmDamper, stroke=None):
    """Z = F / (i omega W) [N s/m] at the attachment point: F = -omega^2 M_c W + (K_eq +
    i omega C_d) R, R = H W. ``stroke`` |R| [m] sets K_eq (None: the linear spring K);
    vectorised over ``stroke``."""
    K_eq = d.K if stroke is None else d.K + 0.75 * d.K3 * np.asarray(stroke, dtype=float) ** 2
    H = _transfer(omega, d, K_eq)
    return (-(omega**2) * d.M_c + (K_eq + 1j * omega * d.C_d) * H) / (1j * omega)


#: how the damper's attachment moves: with the free standing wave, or also under the damper's
#: own force through the span end's receptance (module docstring)
ATTACHMENTS = ("free_wave", "compliant")


def attachment_receptance(f: float, span: EbmSpan, x_a: float, x_b: float) -> float:
    """H [m/N]: the reactive displacement at the distance x_a from a pinned span end per unit
    force at x_b from the same end, for the semi-infinite tensioned beam
    EI y_xxxx - T y_xx - m omega^2 y = delta (image of the infinite beam's Green function)::

        H = [sin(kappa x_<) cos(kappa x_>) / kappa
             - (exp(-beta (x_> - x_<)) - exp(-beta (x_> + x_<))) / (2 beta)] / (T + 2 EI kappa^2)

    with kappa of :func:`wavenumber` and beta^2 = kappa^2 + T/EI (the evanescent bending
    wave). The real part only: the imaginary part is the power radiated into the span, which
    the balance itself accounts for. For kappa x << 1 and EI -> 0 it is x/T, the spring of
    the segment between the end and the damper. Tested against the finite span's modal sum
    without the resonant mode (model/residual_modes.py), within 0.5 % for the Aster 570
    span at 1 m from the clamp, j <= 100."""
    k = float(wavenumber(f, span))
    beta = math.sqrt(k * k + span.T / span.EI)
    lo, hi = min(x_a, x_b), max(x_a, x_b)
    wave = math.sin(k * lo) * math.cos(k * hi) / k
    bend = (math.exp(-beta * (hi - lo)) - math.exp(-beta * (hi + lo))) / (2.0 * beta)
    return (wave - bend) / (span.T + 2.0 * span.EI * k * k)


def _attachment_amplitudes(y_max, f: float, span: EbmSpan, dampers) -> np.ndarray:
    """|W_p| [m] of each damper (rows) at each y_max (columns) with the compliant attachment:
    (I + H diag(i omega Z)) W = y_max sin(kappa x) (module docstring), Z at the stroke of
    the cubic spring by fixed-point iteration (50 at most, to 1e-12 relative)."""
    omega = 2.0 * math.pi * f
    k = float(wavenumber(f, span))
    y = np.atleast_1d(np.asarray(y_max, dtype=float))
    dist = [min(d.x_d, span.L - d.x_d) for d in dampers]
    end = [d.x_d <= 0.5 * span.L for d in dampers]
    n = len(dampers)
    H = np.array([[attachment_receptance(f, span, dist[p], dist[q]) if end[p] == end[q]
                   else 0.0 for q in range(n)] for p in range(n)])
    # the free wave at x_d as in :func:`damper_power` (from the end x = 0); the receptance
    # from the damper's nearer end
    free = np.outer([math.sin(k * d.x_d) for d in dampers], y)  # (n, len y)
    W = free.astype(complex)
    for _ in range(50):
        Z = np.array([damper_impedance(omega, d, damper_stroke(omega, d, np.abs(W[p]))
                                       if d.K3 > 0 else None) * np.ones(y.size)
                      for p, d in enumerate(dampers)])  # (n, len y)
        new = np.empty_like(W)
        for c in range(y.size):
            new[:, c] = np.linalg.solve(np.eye(n) + H * (1j * omega * Z[:, c])[None, :],
                                        free[:, c])
        done = np.max(np.abs(new - W)) <= 1e-12 * max(np.max(np.abs(new)), 1e-300)
        W = new
        if done or not any(d.K3 > 0 for d in dampers):
            break
    return np.abs(W)


def damper_power(y_max, f: float, span: EbmSpan, d: EbmDamper):
    """Pd = 1/2 Re Z |omega W|^2 [W], W = y_max |sin(kappa x_d)| (vectorised over y_max)."""
    omega = 2.0 * math.pi * f
    shape = abs(math.sin(float(wavenumber(f, span)) * d.x_d))
    w = np.asarray(y_max, dtype=float) * shape
    stroke = damper_stroke(omega, d, w) if d.K3 > 0 else None
    out = 0.5 * np.real(damper_impedance(omega, d, stroke)) * (omega * w) ** 2
    return out if np.ndim(y_max) else float(out)


def _damper_power_grid(y_max, f, span: EbmSpan, d: EbmDamper) -> np.ndarray:
    """:func:`damper_power` at amplitudes ``y_max`` [m] and frequencies ``f`` [Hz] broadcast
    together (:func:`balance_amplitudes`): the same formula, vectorised over f as well."""
    f = np.asarray(f, dtype=float)
    omega = 2.0 * math.pi * f
    w = np.asarray(y_max, dtype=float) * np.abs(np.sin(wavenumber(f, span) * d.x_d))
    stroke = damper_stroke(omega, d, w) if d.K3 > 0 else None
    return 0.5 * np.real(damper_impedance(omega, d, stroke)) * (omega * w) ** 2


@dataclass(frozen=True)
class EbmResult:
    """The balance at each frequency (arrays of equal length; powers in W for the span)."""

    frequency_hz: np.ndarray
    wind_speed: np.ndarray
    y_max: np.ndarray
    y_over_d: np.ndarray
    wind_power: np.ndarray
    self_damping_power: np.ndarray
    damper_power: np.ndarray
    status: tuple[EbmStatus, ...]
    wind_law: str
    damping_law: str

    def columns(self) -> dict[str, np.ndarray]:
        return {
            "frequency_hz": self.frequency_hz,
            "wind_speed": self.wind_speed,
            "y_max_mm": 1e3 * self.y_max,
            "y_over_D": self.y_over_d,
            "wind_power_w": self.wind_power,
            "self_damping_power_w": self.self_damping_power,
            "damper_power_w": self.damper_power,
            "status": np.array([s.value for s in self.status]),
        }


def _powers(y, f, span, wind_law, damping, dampers, attachment="free_wave"):
    """(wind, self-damping, dampers) power [W] of the span at amplitudes y [m]."""
    pw = span.L * wind_law.power_per_length(y, f, span.D)
    psd = span.L * np.asarray(damping.power_per_length(y, f, span.T), dtype=float)
    pd = np.zeros_like(np.asarray(y, dtype=float))
    if attachment == "compliant" and dampers:
        omega = 2.0 * math.pi * f
        W = _attachment_amplitudes(y, f, span, dampers)
        for p, d in enumerate(dampers):
            stroke = damper_stroke(omega, d, W[p]) if d.K3 > 0 else None
            pd = pd + (0.5 * np.real(damper_impedance(omega, d, stroke))
                       * (omega * W[p]) ** 2).reshape(pd.shape)
        return pw, psd, pd
    for d in dampers:
        pd = pd + damper_power(y, f, span, d)
    return pw, psd, pd


def _check_attachment(attachment: str) -> None:
    if attachment not in ATTACHMENTS:
        raise ParameterError("ebm.attachment", f"unknown attachment {attachment!r}; valid: "
                             + ", ".join(ATTACHMENTS))


def balance_amplitude(f, span, wind_law, damping, dampers=(), y_over_d_search_max=2.0,
                      grid_points=400, attachment="free_wave") -> float:
    """y_max [m] of the first + to - sign change of the net input (nan: none up to the
    search bound). The grid is logarithmic in y/D from 1e-5; brentq refines."""
    y = span.D * np.geomspace(1e-5, y_over_d_search_max, grid_points)

    _check_attachment(attachment)

    def net(yy):
        pw, psd, pd = _powers(yy, f, span, wind_law, damping, dampers, attachment)
        return pw - psd - pd

    g = net(y)
    change = np.nonzero((g[:-1] > 0) & (g[1:] <= 0))[0]
    if change.size == 0:
        return math.nan
    i = change[0]
    return brentq(lambda v: float(net(np.array([v]))[0]), y[i], y[i + 1], xtol=BALANCE_XTOL,
                  rtol=BALANCE_RTOL)


#: the tolerances of the balance's root (brentq's in :func:`balance_amplitude`, the bracket's
#: half width in :func:`balance_amplitudes`): [m] and relative
BALANCE_XTOL, BALANCE_RTOL = 1e-14, 1e-12


def balance_amplitudes(frequencies, span, wind_law, damping, dampers=(),
                       y_over_d_search_max=2.0, grid_points=400) -> np.ndarray:
    """:func:`balance_amplitude` with the free-wave attachment at every frequency at once:
    the same logarithmic grid and first + to - sign change of the net input, all brackets
    then refined together by Illinois regula falsi (the end kept twice in a row has its value
    halved; bisection where the secant leaves the bracket; a secant point kept at least
    delta = BALANCE_RTOL y inside it, as brentq keeps its steps, so that an end already at
    the root closes the bracket) until the bracket is within 2 delta: the root to 1e-12
    relative at every amplitude (brentq's absolute BALANCE_XTOL is not used: at y ~ 1e-6 m
    it would be 1e-8 relative; the two agree within brentq's tolerance, tests/test_ebm.py).
    nan where there is no balance, and where the net input is not finite inside the
    bracket."""
    f = np.atleast_1d(np.asarray(frequencies, dtype=float))
    y = span.D * np.geomspace(1e-5, y_over_d_search_max, grid_points)

    def net(yy, ff):
        out = span.L * wind_law.power_per_length(yy, ff, span.D) - span.L * np.asarray(
            damping.power_per_length(yy, ff, span.T), dtype=float)
        for d in dampers:
            out = out - _damper_power_grid(yy, ff, span, d)
        return out

    g = net(y[None, :], f[:, None])
    change = (g[:, :-1] > 0) & (g[:, 1:] <= 0)
    rows = np.nonzero(change.any(axis=1))[0]
    out = np.full(f.size, np.nan)
    i = np.argmax(change[rows], axis=1)
    lo, hi, f_lo, f_hi = y[i], y[i + 1], g[rows, i], g[rows, i + 1]
    x, ff, side = hi.copy(), f[rows], np.zeros(rows.size)
    active = f_hi != 0.0  # (an exact zero at the grid point is the root)
    for _ in range(200):
        if not active.any():
            break
        a = np.nonzero(active)[0]
        width = hi[a] - lo[a]
        xa = hi[a] - f_hi[a] * width / (f_hi[a] - f_lo[a])
        inside = np.isfinite(xa) & (xa > lo[a]) & (xa < hi[a])
        xa = np.where(inside, xa, lo[a] + 0.5 * width)
        delta = np.minimum(BALANCE_RTOL * np.abs(xa), 0.5 * width)
        xa = np.clip(xa, lo[a] + delta, hi[a] - delta)
        fx = net(xa, ff[a])
        bad = ~np.isfinite(fx)
        if bad.any():
            x[a[bad]], active[a[bad]] = np.nan, False
            a, xa, fx = a[~bad], xa[~bad], fx[~bad]
        up = fx > 0.0
        lo[a], f_lo[a] = np.where(up, xa, lo[a]), np.where(up, fx, f_lo[a])
        hi[a], f_hi[a] = np.where(up, hi[a], xa), np.where(up, f_hi[a], fx)
        f_hi[a] = np.where(up & (side[a] > 0), 0.5 * f_hi[a], f_hi[a])
        f_lo[a] = np.where(~up & (side[a] < 0), 0.5 * f_lo[a], f_lo[a])
        side[a] = np.where(up, 1.0, -1.0)
        x[a] = xa
        done = (fx == 0.0) | (hi[a] - lo[a] <= 2.0 * BALANCE_RTOL * xa)
        active[a[done]] = False
    x[active] = np.nan  # (not closed within the iterations: not reported as a balance)
    out[rows] = x
    return out


def solve_ebm(frequencies, span: EbmSpan, wind_law: WindPowerLaw, damping: SelfDamping,
              dampers: tuple[EbmDamper, ...] = (), strouhal: float = 0.185,
              y_over_d_search_max: float = 2.0, attachment: str = "free_wave") -> EbmResult:
    """The energy balance at each frequency [Hz] (module docs; ``attachment``: one of
    :data:`ATTACHMENTS`)."""
    _check_attachment(attachment)
    f = np.atleast_1d(np.asarray(frequencies, dtype=float))
    if np.any(~np.isfinite(f)) or np.any(f <= 0):
        raise ParameterError("frequencies", "must be finite and > 0 Hz")
    if attachment == "free_wave":  # every frequency at once (the same balance)
        y_max = balance_amplitudes(f, span, wind_law, damping, dampers, y_over_d_search_max)
    else:
        y_max = np.array([balance_amplitude(fi, span, wind_law, damping, dampers,
                                            y_over_d_search_max, attachment=attachment)
                          for fi in f])
    pw, psd, pd = (np.full_like(f, np.nan) for _ in range(3))
    statuses = []
    for i, (fi, yi) in enumerate(zip(f, y_max, strict=True)):
        if not math.isfinite(yi):
            statuses.append(EbmStatus.NO_BALANCE)
            continue
        pw[i], psd[i], pd[i] = (float(np.asarray(p).ravel()[0]) for p in
                                _powers(np.array([yi]), fi, span, wind_law, damping, dampers,
                                        attachment))
        statuses.append(EbmStatus.OK if wind_law.in_range(yi / span.D)
                        else EbmStatus.OUTSIDE_LAW_RANGE)
    return EbmResult(
        frequency_hz=f,
        wind_speed=f * span.D / strouhal,
        y_max=y_max,
        y_over_d=y_max / span.D,
        wind_power=pw,
        self_damping_power=psd,
        damper_power=pd,
        status=tuple(statuses),
        wind_law=wind_law.name,
        damping_law=damping.name,
    )


__all__ = [
    "ATTACHMENTS",
    "EbmDamper",
    "EbmResult",
    "EbmSpan",
    "EbmStatus",
    "attachment_receptance",
    "balance_amplitude",
    "balance_amplitudes",
    "damper_impedance",
    "damper_power",
    "damper_stroke",
    "solve_ebm",
    "wavenumber",
]
