"""Physical continuation keys: the scalar quantities of the ``conductor:`` and ``wind:`` blocks.

A *physical key* is a quantity of the ``conductor:`` or ``wind:`` block that a study may
continue, map or optimise in its own units, mapped to the nondimensional groups by the
conversion of the study parser (model/physical.py, docs/engineering.md sections 2 and 3b):

    conductor.dampers.P.x_s  [m]       xi_s(P)    = x_s / L
    conductor.dampers.x_s    [m]       xi_s(P)    = x_s / L for every damper P: the position
                                       of a damper modelled by several modal masses at one
                                       point (the study's dampers must share one x_s)
    conductor.dampers.P.M_c  [kg]      alpha_1(P) = M_c / (m L)
    conductor.dampers.P.M_d  [kg]      alpha_2(P) = M_d / (m L)
    conductor.dampers.P.K    [N/m]     k(P)       = K L**3 / EI
    conductor.dampers.P.K3   [N/m^3]   gamma(P)   = K3 L**3 r**2 / EI
    conductor.dampers.P.C_d  [N s/m]   c_d(P)     = C_d L / sqrt(m EI)
    conductor.T              [N]       s = sqrt(T L**2 / (2 EI)),  lambda = 1 - T/EA
    conductor.tension_rts    [-]       T = tension_rts * rts, then as conductor.T
    conductor.mu             [N s/m^2] mu = mu L**2 / sqrt(m EI)
    wind.alpha               [1/m]     alpha = alpha r
    wind.F                   [1/m]     F = F r
    wind.air_density         [kg/m^3]  f_L = rho V_L**2 D L**4 / (2 EI r)
    wind.speed               [m/s]     f_L = rho V**2 D L**4 / (2 EI r)  (fixed lift only)

(r = sqrt(EI/EA); P a 1-based damper index). V_L is the speed at which the study's f_L
applies (``wind.speed``, or the lowest speed of a wind-speed continuation): the two lift keys
need the lift set physically. ``wind.speed`` is refused in a wind-speed continuation, where
it is only the reference of the lift law f_L ~ V**2 and does not change the model;
``wind.strouhal`` converts speeds to shedding frequencies and is not in the equations at a
fixed omega_s. The time scale t_s = L**2 sqrt(m/EI) and every other group do not contain
these quantities, so that a fixed nondimensional omega_s is a fixed shedding frequency in Hz
along every physical axis. Every map is analytic in the key (linear, quadratic, or a square
root of a positive number), so that :func:`PhysicalLens.groups` evaluated at ``value + i h``
gives the complex-step derivative of every group at once (model/complex_step.py); the
conversions are those of model/physical.py, called with the complex value.
"""

from __future__ import annotations

import cmath
import math
import re
from dataclasses import dataclass
from typing import Any

from conductor_cli.model import physical as ph
from conductor_cli.model.params import ParameterError

#: physical damper quantity -> (unit, lowest value, whether the lowest value is allowed)
DAMPER_QUANTITIES = {"x_s": ("m", 0.0, False), "M_c": ("kg", 0.0, True),
                     "M_d": ("kg", 0.0, False), "K": ("N/m", 0.0, False),
                     "K3": ("N/m^3", 0.0, True), "C_d": ("N s/m", 0.0, True)}
#: the scalar keys of the conductor and wind blocks -> (unit, the model key they set, lowest
#: value, whether it is allowed); None: any finite number
GLOBAL_QUANTITIES = {"conductor.T": ("N", "s", 0.0, False),
                     "conductor.tension_rts": ("-", "s", 0.0, False),
                     "conductor.mu": ("N s/m^2", "mu", 0.0, True),
                     "wind.alpha": ("1/m", "alpha", 0.0, True),
                     "wind.F": ("1/m", "F", None, False),
                     "wind.air_density": ("kg/m^3", "f_L", 0.0, False),
                     "wind.speed": ("m/s", "f_L", 0.0, False)}
#: the position of every damper mass at once (one damper of several modal masses)
ALL_DAMPERS_X_S = "conductor.dampers.x_s"
#: the physical keys (P a 1-based damper index)
PHYSICAL_AXIS_KEYS = tuple(f"conductor.dampers.P.{q}" for q in DAMPER_QUANTITIES) + (
    ALL_DAMPERS_X_S,) + tuple(GLOBAL_QUANTITIES)
_DAMPER_KEY = re.compile(r"conductor\.dampers\.([1-9][0-9]*)\.(x_s|M_c|M_d|K|K3|C_d)")
_DAMPER_GROUP = {"x_s": "xi_s", "M_c": "alpha_1", "M_d": "alpha_2", "K": "k", "K3": "gamma",
                 "C_d": "c_d"}


def physical_axis_keys_text() -> str:
    return ", ".join(PHYSICAL_AXIS_KEYS) + " (P a 1-based damper index)"


def is_damper_position_key(key: Any) -> bool:
    """Whether ``key`` is a physical damper position, ``conductor.dampers.P.x_s`` or
    ``conductor.dampers.x_s`` (in m)."""
    if key == ALL_DAMPERS_X_S:
        return True
    m = _DAMPER_KEY.fullmatch(key) if isinstance(key, str) else None
    return m is not None and m.group(2) == "x_s"


def is_physical_key(key: Any) -> bool:
    """Whether ``key`` names a physical quantity (starts with ``conductor.`` or ``wind.``)."""
    return isinstance(key, str) and key.startswith(("conductor.", "wind."))


def tension_groups(T, L: float, EI: float, EA: float) -> dict[str, Any]:
    """The groups of the tension T [N] (paper Eq. 18; docs/engineering.md section 2):

        s = sqrt(T L**2 / (2 EI)),    lambda = 1 - T / EA.

    The one implementation of this conversion: model/physical.conductor_groups calls it.
    Real T gives floats, complex T (the complex step) complex numbers."""
    if isinstance(T, complex):
        s = cmath.sqrt(T * L**2 / (2.0 * EI))
    else:
        s = math.sqrt(T * L**2 / (2.0 * EI))
    return {"s": s, "lambda": 1.0 - T / EA}


@dataclass(frozen=True)
class PhysicalLens:
    """The map from a physical key's value to the model groups it sets.

    key        the physical key as written in the study (``conductor.T``, ...)
    L, EI, EA  the span [m], bending stiffness [N m^2] and axial stiffness [N] of the study
    rts        the rated tensile strength [N] (needed by ``conductor.tension_rts`` only)
    n_dampers  the number of dampers of the model (bounds P)
    m, D       mass per length [kg/m] and diameter [m] (damper masses, dashpot, mu, lift)
    lift_speed the speed [m/s] at which the study's f_L applies, None when f_L is not set
               physically (the lift keys need it)
    air_density  [kg/m^3] of the study (wind.speed)
    wind_axis  the study continues in wind speed (wind.speed is then refused)
    """

    key: str
    L: float
    EI: float
    EA: float
    rts: float | None = None
    n_dampers: int = 1
    m: float | None = None
    D: float | None = None
    lift_speed: float | None = None
    air_density: float | None = None
    wind_axis: bool = False

    def __post_init__(self):
        allowed = physical_axis_keys_text()

        def refuse(detail: str):
            raise ParameterError(str(self.key), detail, value=self.key, allowed=allowed)

        m = _DAMPER_KEY.fullmatch(self.key) if isinstance(self.key, str) else None
        if m is not None:
            if int(m.group(1)) > self.n_dampers:
                refuse(f"damper {m.group(1)} does not exist (the study has "
                       f"{self.n_dampers}); physical keys: {allowed}")
        elif self.key == ALL_DAMPERS_X_S:
            if self.n_dampers < 1:
                refuse("moves the study's dampers, and it has none")
        elif self.key not in GLOBAL_QUANTITIES:
            refuse(f"not a physical continuation key; physical keys: {allowed}")
        elif self.key == "conductor.tension_rts" and self.rts is None:
            refuse("needs conductor.rts (T = tension_rts * rts); give conductor.rts or "
                   "continue in conductor.T")
        elif self.key in ("wind.speed", "wind.air_density") and self.lift_speed is None:
            refuse("sets f_L = rho V**2 D L**4/(2 EI r), which this study takes from the "
                   "model block: give wind.speed (or continue in wind speed)")
        elif self.key == "wind.speed" and self.wind_axis:
            refuse("the study continues in wind speed: wind.speed is only the reference of "
                   "its lift law f_L ~ V**2 and does not change the model; continue or map "
                   "wind.air_density or another key")
        lift = self.key in ("wind.speed", "wind.air_density")
        if (m is not None and m.group(2) != "x_s" or self.key == "conductor.mu" or lift) and (
                self.m is None or (lift and self.D is None)
                or (self.key == "wind.speed" and self.air_density is None)):
            refuse("needs the conductor's m (and D and the air density for the lift)")

    @property
    def damper(self) -> int | None:
        m = _DAMPER_KEY.fullmatch(self.key)
        return int(m.group(1)) if m else None

    @property
    def quantity(self) -> str:
        """The field of the block: x_s, M_c, ... for a damper key, else the key's last part."""
        return self.key.rsplit(".", 1)[-1]

    @property
    def unit(self) -> str:
        if self.damper is not None or self.key == ALL_DAMPERS_X_S:
            return DAMPER_QUANTITIES[self.quantity][0]
        return GLOBAL_QUANTITIES[self.key][0]

    @property
    def r(self) -> float:
        return math.sqrt(self.EI / self.EA)

    @property
    def model_keys(self) -> tuple[str, ...]:
        """The model keys the physical key sets."""
        if self.damper is not None:
            return (f"dampers.{self.damper}.{_DAMPER_GROUP[self.quantity]}",)
        if self.key == ALL_DAMPERS_X_S:
            return tuple(f"dampers.{p}.xi_s" for p in range(1, self.n_dampers + 1))
        if self.key in ("conductor.T", "conductor.tension_rts"):
            return ("s", "lambda")
        return (GLOBAL_QUANTITIES[self.key][1],)

    def tension(self, value):
        """T [N] of a tension key's value."""
        return value * self.rts if self.key == "conductor.tension_rts" else value

    def groups(self, value) -> dict[str, Any]:
        """{model key: group value} of the physical value (float or complex), by the
        conversions of model/physical.py."""
        if self.damper is not None:
            return {self.model_keys[0]: ph.damper_group(self.quantity, value, self.L, self.m,
                                                        self.EI, self.r)}
        if self.key == ALL_DAMPERS_X_S:
            xi_s = ph.damper_group("x_s", value, self.L, self.m, self.EI, self.r)
            return dict.fromkeys(self.model_keys, xi_s)
        if self.key in ("conductor.T", "conductor.tension_rts"):
            return tension_groups(self.tension(value), self.L, self.EI, self.EA)
        if self.key == "conductor.mu":
            group = ph.internal_damping_group(value, self.L, self.m, self.EI)
        elif self.key in ("wind.alpha", "wind.F"):
            group = value * self.r
        elif self.key == "wind.air_density":
            group = ph.lift_group_of(value, self.lift_speed, self.D, self.L, self.EI, self.r)
        else:  # wind.speed
            group = ph.lift_group_of(self.air_density, value, self.D, self.L, self.EI, self.r)
        return {self.model_keys[0]: group}

    def value_of(self, params) -> float:
        """The physical value of the model ``params`` (the inverse of :meth:`groups`):
        x_s = L xi_s; T = 2 EI s**2 / L**2; the other maps are linear in the value (group /
        group of 1), the speed quadratic (sqrt(f_L / f_L of 1 m/s))."""
        if self.quantity == "x_s":
            return float(params.value(self.model_keys[0])) * self.L
        if self.key in ("conductor.T", "conductor.tension_rts"):
            T = 2.0 * self.EI * float(params.s) ** 2 / self.L**2
            return T / self.rts if self.key == "conductor.tension_rts" else T
        group = float(params.value(self.model_keys[0]))
        unit = self.groups(1.0)[self.model_keys[0]]
        return math.sqrt(group / unit) if self.key == "wind.speed" else group / unit

    def check_value(self, value: float) -> None:
        """ParameterError unless ``value`` is a valid value of the key (the bounds of the
        study parser, model/physical.py)."""
        value = float(value)
        if self.damper is not None or self.key == ALL_DAMPERS_X_S:
            _, low, closed = DAMPER_QUANTITIES[self.quantity]
        else:
            _, _, low, closed = GLOBAL_QUANTITIES[self.key]
        high = math.inf
        if self.quantity == "x_s":
            high, what = self.L, f"lie inside the span (0, L = {self.L:g} m)"
        elif self.key == "conductor.tension_rts":
            high, what = 1.0, "lie in (0, 1) (a fraction of the rated tensile strength)"
        elif self.key == "conductor.T":
            high, what = self.EA, f"lie below EA (lambda = 1 - T/EA > 0), EA = {self.EA:g} N"
        elif low is not None:
            what = "be >= 0" if closed else "be > 0"
        else:
            what = "be a finite number"
        ok = math.isfinite(value) and value < high and (
            low is None or value > low or (closed and value == low))
        if self.key in ("conductor.T", "conductor.tension_rts"):
            ok = ok and self.tension(value) < self.EA
        if not ok:
            raise ParameterError(self.key, f"must {what}; got {value:g} {self.unit}",
                                 value=value)

    def params_at(self, base, value: float):
        """``base`` with the groups of ``value`` (validated as the study parser validates
        the block, then the groups' own bounds), else ParameterError naming the key. The
        key moving every damper refuses a ``base`` whose dampers lie at different positions
        (it would merge them)."""
        self.check_value(value)
        if self.key == ALL_DAMPERS_X_S:
            at = sorted({float(base.value(k)) * self.L for k in self.model_keys})
            if at[-1] - at[0] > 1e-12 * self.L:
                raise ParameterError(self.key, "moves every damper mass to one position, but "
                                     "the study's dampers lie at x_s = "
                                     + ", ".join(f"{x:g}" for x in at) + " m: move one with "
                                     "conductor.dampers.P.x_s", value=value)
        try:
            return base.with_values(self.groups(float(value)))
        except ParameterError as err:
            raise ParameterError(self.key, f"{value:g} {self.unit} gives {err.field}: "
                                 f"{err.detail}", value=value) from None


def lens_from_conductor(key: str, conductor, n_dampers: int, wind=None,
                        lift_speed: float | None = None, wind_axis: bool = False
                        ) -> PhysicalLens:
    """The lens of ``key`` for a parsed model/physical.Conductor (and Wind): ``lift_speed``
    the speed at which the study's f_L applies (None when f_L is not physical),
    ``wind_axis`` whether the study continues in wind speed. The lens holds only the data
    its map uses (so that two lenses of one map compare equal)."""
    lift = key in ("wind.speed", "wind.air_density")
    needs_m = lift or key == "conductor.mu" or (
        isinstance(key, str) and _DAMPER_KEY.fullmatch(key) is not None
        and not key.endswith(".x_s"))
    return PhysicalLens(key, conductor.L, conductor.EI, conductor.EA, conductor.rts, n_dampers,
                        conductor.m if needs_m else None, conductor.D if lift else None,
                        lift_speed if lift else None,
                        wind.air_density if key == "wind.speed" and wind else None,
                        wind_axis if key == "wind.speed" else False)


def params_with(base, values: dict[str, float], lenses: dict[str, PhysicalLens]):
    """``base`` with ``values`` set: model keys directly, physical keys (those in ``lenses``)
    through their lens; validated (ParameterError naming the key)."""
    params = base.with_values({k: v for k, v in values.items() if k not in lenses})
    for key, lens in lenses.items():
        if key in values:
            params = lens.params_at(params, values[key])
    return params
