"""Conductor self-damping as an amplitude-dependent modal damping of the Galerkin model.

A self-damping law gives the power dissipated per unit length by a conductor vibrating in a
single mode at frequency f with antinode amplitude y (single peak)::

    P / L = k y^l f^m / T^n          [W/m; y in m, f in Hz, T in N]

(the power-law family of the energy-balance method, :class:`conductor_cli.model.self_damping.
SelfDampingLaw`; :meth:`SelfDampingTerm.from_law` turns one into the term). The
term added to beam equation i of the model (docs/model.md, Sec. 10) is

    b_i(a_i) w_i',     b_i = c_sd Omega_i^(m-2) a_i^(l-2),     a_i^2 = w_i^2 + w_i'^2/Omega_i^2

with Omega_i^2 = (i pi)^4 + 2 s^2 (i pi)^2 the bare mode's nondimensional angular frequency
and the nondimensional group

    c_sd = 4 k L^4 t_s^(1-m) r^(l-2) / ((2 pi)^m EI T^n)        (t_s = L^2 sqrt(m/EI)).

On the harmonic single-mode orbit w_i = A sin(Omega_i tau), a_i = A is constant and the mean
dissipated power is exactly the law with y = r A and f = Omega_i/(2 pi t_s). The term is C^1
for l >= 2 (its derivative ~ a^(l-2) -> 0 at rest for l > 2; l = 2 is a constant viscous
damping), which is why l < 2 is refused.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # model.self_damping imports params, which imports this module
    from conductor_cli.model.self_damping import SelfDampingLaw


_ALLOWED = "null or a mapping {coefficient, exponent_y, exponent_f}"


def _error(field: str, message: str, value=None):
    from conductor_cli.model.params import ParameterError, _short  # params imports this module

    got = "" if value is None else f", got {_short(value)}"
    return ParameterError(field, message + got, value=value, allowed=_ALLOWED)


@dataclass(frozen=True)
class SelfDampingTerm:
    """The nondimensional self-damping term: coefficient c_sd >= 0, exponents l >= 2
    (amplitude) and m (frequency) of the law P/L = k y^l f^m / T^n (T enters c_sd)."""

    coefficient: float
    exponent_y: float
    exponent_f: float

    def __post_init__(self):
        for name in ("coefficient", "exponent_y", "exponent_f"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise _error(f"self_damping.{name}", "must be a finite number", v)
            object.__setattr__(self, name, float(v))
        if self.coefficient < 0:
            raise _error("self_damping.coefficient", "must be >= 0", self.coefficient)
        if self.exponent_y < 2:
            raise _error(
                "self_damping.exponent_y",
                "must be >= 2 (the term is not differentiable at rest for l < 2)",
                self.exponent_y,
            )

    @classmethod
    def coerce(cls, value) -> SelfDampingTerm | None:
        """None, a SelfDampingTerm, or a mapping with the three keys."""
        if value is None or isinstance(value, SelfDampingTerm):
            return value
        if not isinstance(value, Mapping):
            raise _error("self_damping", "must be " + _ALLOWED, value)
        keys = ("coefficient", "exponent_y", "exponent_f")
        bad = sorted(set(value) - set(keys))
        if bad:
            raise _error(f"self_damping.{bad[0]}", "unknown key; valid keys: " + ", ".join(keys))
        missing = [k for k in keys if k not in value]
        if missing:
            raise _error(f"self_damping.{missing[0]}", "required")
        return cls(**{k: value[k] for k in keys})

    @classmethod
    def from_law(cls, law: SelfDampingLaw, *, L: float, EI: float, mass: float, EA: float,
                 T: float) -> SelfDampingTerm:
        """The term of a power law P/L = k y^l f^m / T^n of :mod:`conductor_cli.model.
        self_damping` (SI k, l, m, n) for a span L [m], EI [N m^2], mass per length [kg/m],
        EA [N] (r = sqrt(EI/EA)) and tension T [N]."""
        k, l, m, n = law.k, law.l, law.m, law.n
        t_s = L**2 * math.sqrt(mass / EI)
        r = math.sqrt(EI / EA)
        c = 4.0 * k * L**4 * t_s ** (1.0 - m) * r ** (l - 2.0) / ((2.0 * math.pi) ** m * EI * T**n)
        return cls(coefficient=c, exponent_y=l, exponent_f=m)

    # -- the term and its derivatives (vectorised over trailing axes) ------------------------
    def damping(self, w, wd, omega):
        """b(a) for modal coordinates w, velocities wd (shape (N, ...)) and Omega_i (N,)."""
        om = omega.reshape((-1,) + (1,) * (np.ndim(w) - 1))
        return self.damping_function(om)(w, wd)

    def damping_function(self, omega):
        """(w, wd) -> b(a) = c_sd Omega^(m-2) (w^2 + wd^2/Omega^2)^((l-2)/2) at the modal
        frequencies ``omega`` (shaped to broadcast with w), with everything that does not
        depend on the state evaluated once (time integration calls it millions of times)."""
        om2 = omega**2
        c = self.coefficient * omega ** (self.exponent_f - 2.0)
        e = 0.5 * (self.exponent_y - 2.0)
        return lambda w, wd: c * (w**2 + wd**2 / om2) ** e

    def force_derivatives(self, w, wd, omega):
        """d(b w')/dw and d(b w')/dw' (each shape of w): the term acts mode by mode."""
        om = omega.reshape((-1,) + (1,) * (np.ndim(w) - 1))
        s = w**2 + wd**2 / om**2
        e = 0.5 * (self.exponent_y - 2.0)
        c = self.coefficient * om ** (self.exponent_f - 2.0)
        b = c * s**e
        positive = s > 0
        safe = np.where(positive, s, 1.0)
        db_ds = np.where(positive, c * e * safe ** (e - 1.0), 0.0) if e != 0 else 0.0 * s
        return db_ds * 2.0 * w * wd, b + db_ds * 2.0 * wd**2 / om**2


def mean_power_on_harmonic_orbit(term: SelfDampingTerm, amplitude: float, omega: float,
                                 samples: int = 64) -> float:
    """Mean of (1/2) b(a) w'^2 over w = A sin(Omega tau) (energy normalisation of the model,
    docs/model.md Sec. 7), by the trapezoidal rule on a period (exact for this orbit: a = A)."""
    th = 2.0 * np.pi * np.arange(samples) / samples
    w = amplitude * np.sin(th)[None, :]
    wd = amplitude * omega * np.cos(th)[None, :]
    b = term.damping(w, wd, np.array([omega]))
    return float(np.mean(0.5 * b * wd**2))


__all__ = ["SelfDampingTerm", "mean_power_on_harmonic_orbit"]
