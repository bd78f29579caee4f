"""Nondimensional model parameters (the groups of the seed paper's Eq. 18).

Every quantity here is nondimensional except ``time_scale`` (seconds), the paper's
``L**2*sqrt(m/EI)``, which turns nondimensional angular frequencies into Hz:
``f_Hz = omega / (2*pi*time_scale)``.

Each parameter is declared once, as a dataclass field whose metadata is a :class:`Spec`
(public key, bounds, unit, doc). That one declaration drives the validation at construction
(:meth:`Spec.check`, the only validator), the parameter lens (:meth:`ModelParams.value`,
:meth:`ModelParams.with_values`), the study file's model/sweep/``--set`` keys and the key
table of the README (:func:`key_table`). A new parameter is a new field with a ``Spec``.

Keys (used identically in YAML, CSV and the API): per damper ``xi_s, alpha_1, alpha_2, c_d,
k, gamma``; conductor and wake ``s, mu, f_L, alpha, F, G, C_L0, lambda, beam_modes,
lock_in_mode``; ``time_scale``; the lift law ``lift_reference_omega_s`` (None: f_L fixed, the
paper's omega_s continuation; a value: f_L scales with the wind speed,
``f_L(omega_s) = f_L (omega_s/ref)**2``); the conductor self-damping ``self_damping``. One
damper of several is addressed by a 1-based dotted key, ``dampers.P.key`` (:func:`parse_key`,
the only parser of such keys).

``beam_modes`` is either N (the modes 1..N) or a list of distinct mode numbers in increasing
order (a mode window such as [25, 26, 27, 28, 29]); ``lock_in_mode`` must be one of them.
``self_damping`` (default None: off) is the amplitude-dependent modal damping term of
:mod:`conductor_cli.model.self_damping_term`, a mapping {coefficient, exponent_y, exponent_f}
(a study with a conductor block may name a power law of :mod:`conductor_cli.model.self_damping`
instead; the schema converts it).

``c_d`` follows the equations, ``c_d = C_d*L/sqrt(m*EI)`` (see docs/model.md: the paper's
Eq. 18 divides by M_d, which would put a factor alpha_2 in front of c_d in Eqs. 16, 24, 25).
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field, fields
from typing import Any, NamedTuple

from conductor_cli.model.self_damping_term import SelfDampingTerm

#: most beam modes of a model: the modal problem is dense in N (``conductor validate``
#: converges Table 1 with up to 3200 modes)
MAX_BEAM_MODES = 4000
class ParameterError(ValueError):
    """An invalid parameter. ``field`` names it (dotted path ``dampers.P.key`` for one damper
    of several), ``value`` is what was given, ``allowed`` says what is allowed and ``detail``
    is the message without the field; ``str(err)`` is ``"field: detail"``."""

    def __init__(self, field_name: str, message: str, *, value: Any = None,
                 allowed: str | None = None):
        self.field = field_name
        self.detail = message
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field_name}: {message}")


def _short(value: Any) -> str:
    """repr of a value, cut to 60 characters (a 400-digit integer stays readable)."""
    text = repr(value)
    return text if len(text) <= 60 else text[:40] + f"... ({len(text)} characters)"


@dataclass(frozen=True)
class Spec:
    """The declaration of one parameter: its public key, bounds, unit and meaning.

    ``low``/``high`` are bounds (None: unbounded), ``open_low``/``open_high`` make them
    strict; ``integer`` requires an integral value; ``optional`` allows None; ``key`` is the
    public name when it differs from the field name (``lambda`` for ``lambda_``). A value that
    is not a plain number (a list of mode numbers, a self-damping mapping) is passed to
    ``parser(spec, name, value)``, the field's own converter, and ``allowed_text`` then says
    what is allowed.
    """

    doc: str
    unit: str = "-"
    low: float | None = None
    high: float | None = None
    open_low: bool = False
    open_high: bool = False
    integer: bool = False
    optional: bool = False
    key: str | None = None
    parser: Callable[[Spec, str, Any], Any] | None = None
    allowed_text: str | None = None

    def bounds(self) -> str:
        """The bounds in words: 'in (0, 1)', '> 0', '>= 1 and <= 4000', '' (none)."""
        fmt = "{:d}" if self.integer else "{:g}"
        lo = None if self.low is None else fmt.format(int(self.low) if self.integer else self.low)
        hi = None if self.high is None else fmt.format(
            int(self.high) if self.integer else self.high)
        if lo is not None and hi is not None and self.integer:
            return f">= {lo} and <= {hi}"
        if lo is not None and hi is not None:
            left, right = "(" if self.open_low else "[", ")" if self.open_high else "]"
            return f"in {left}{lo}, {hi}{right}"
        if lo is not None:
            return f"{'>' if self.open_low else '>='} {lo}"
        if hi is not None:
            return f"{'<' if self.open_high else '<='} {hi}"
        return ""

    def allowed(self) -> str:
        """What is allowed, in words: 'a number in (0, 1)', 'an integer >= 1', ..."""
        if self.allowed_text is not None:
            return self.allowed_text
        text = " ".join(filter(None, ("an integer" if self.integer else "a number",
                                      self.bounds())))
        return text + (" or null" if self.optional else "")

    def check(self, name: str, value: Any) -> Any:
        """``value`` converted (float or int) if allowed, else ParameterError naming ``name``.

        bool, strings, NaN, infinities and integers too large for a float are refused."""
        if value is None and self.optional:
            return None
        if self.parser is not None:
            return self.parser(self, name, value)
        return self.check_number(name, value)

    def check_number(self, name: str, value: Any) -> Any:
        """The plain-number part of :meth:`check` (bounds, integrality), without ``parser``."""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self._error(name, value, "must be " + self.allowed())
        if isinstance(value, int) and abs(value) > 1e300:
            raise ParameterError(name, f"must be {self.allowed()}, got an integer of "
                                 f"{len(str(abs(value)))} digits", value=value,
                                 allowed=self.allowed())
        if not math.isfinite(value):
            raise self._error(name, value, f"must be finite, {self.allowed()}")
        if self.integer and value != int(value):
            raise self._error(name, value, f"must be {self.allowed()}")
        converted = int(value) if self.integer else float(value)
        if not self._within(converted):
            bounds = self.bounds()
            message = (f"must lie {bounds}" if bounds.startswith("in ") else
                       f"must be {'an integer ' if self.integer else ''}{bounds}")
            raise self._error(name, value, message)
        return converted

    def _within(self, value: float) -> bool:
        if self.low is not None and (value <= self.low if self.open_low else value < self.low):
            return False
        return not (self.high is not None
                    and (value >= self.high if self.open_high else value > self.high))

    def _error(self, name: str, value: Any, message: str) -> ParameterError:
        return ParameterError(name, f"{message}, got {_short(value)}", value=value,
                              allowed=self.allowed())


def param(default: Any, doc: str, unit: str = "-", **bounds: Any):
    """A dataclass field declared with its :class:`Spec` (the one declaration of a key)."""
    return field(default=default, metadata={"spec": Spec(doc, unit, **bounds)})


def _mode_numbers(spec: Spec, name: str, value: Any) -> int | tuple[int, ...]:
    """``beam_modes``: N (an integer within the spec's bounds), or a non-empty list of mode
    numbers, each within the same bounds, distinct and increasing (a mode window)."""
    if not isinstance(value, (list, tuple)):
        return spec.check_number(name, value)
    if len(value) == 0 or len(value) > MAX_BEAM_MODES:
        raise ParameterError(name, f"must be {spec.allowed()}, got a list of {len(value)}",
                             value=value, allowed=spec.allowed())
    modes = tuple(spec.check_number(name, v) for v in value)
    if any(b <= a for a, b in zip(modes[:-1], modes[1:], strict=False)):
        raise ParameterError(name, f"mode numbers must be distinct and increasing, got "
                             f"{_short(list(value))}", value=value, allowed=spec.allowed())
    return modes


def parse_flag(spec: Spec, name: str, value: Any) -> bool:
    """A yes/no key: true or false (YAML booleans), nothing else."""
    if not isinstance(value, bool):
        raise ParameterError(name, f"must be true or false, got {_short(value)}", value=value,
                             allowed="true or false")
    return value


def _self_damping_term(spec: Spec, name: str, value: Any) -> SelfDampingTerm:
    """``self_damping``: a SelfDampingTerm or a mapping {coefficient, exponent_y, exponent_f}."""
    return SelfDampingTerm.coerce(value)


def check_number(name: str, value: Any) -> float:
    """A finite real number (bool excluded), else ParameterError naming ``name``."""
    return _ANY_NUMBER.check(name, value)


_ANY_NUMBER = Spec("a finite number")
_POSITIVE = Spec("a positive number", low=0.0, open_low=True)


def check_positive(name: str, value: Any) -> float:
    """A finite real number > 0, else ParameterError naming ``name``."""
    return _POSITIVE.check(name, value)


def specs(cls) -> dict[str, tuple[str, Spec]]:
    """Public key -> (field name, Spec) of a dataclass declared with :func:`param`."""
    out = {}
    for f in fields(cls):
        spec = f.metadata.get("spec")
        if spec is not None:
            out[spec.key or f.name] = (f.name, spec)
    return out


def validate_fields(obj: Any, prefix: str = "") -> None:
    """Check and convert every declared field of the frozen dataclass ``obj`` in place."""
    for key, (name, spec) in specs(type(obj)).items():
        object.__setattr__(obj, name, spec.check(prefix + key, getattr(obj, name)))


@dataclass(frozen=True)
class Damper:
    """One Stockbridge damper reduced to in-span mass + spring/dashpot + suspended mass."""

    xi_s: float = param(0.05, "damper position x_s/L", low=0.0, high=1.0, open_low=True,
                        open_high=True)
    alpha_1: float = param(0.001, "in-span (clamp) mass ratio M_c/(m L)", low=0.0)
    alpha_2: float = param(0.1, "suspended mass ratio M_d/(m L)", low=0.0, open_low=True)
    c_d: float = param(94.3, "dashpot coefficient C_d L/sqrt(m EI)", low=0.0)
    k: float = param(17139.7, "linear spring K L^3/EI", low=0.0, open_low=True)
    gamma: float = param(0.1, "cubic (hardening) spring q L^3 r^2/EI", low=0.0)

    def __post_init__(self):
        self.validated()

    def validated(self, prefix: str = "") -> Damper:
        """This damper with every field checked, errors named ``prefix + key``."""
        validate_fields(self, prefix)
        return self

    @property
    def frequency(self) -> float:
        """Natural frequency sqrt(k/alpha_2) of the suspended mass on its linear spring."""
        return math.sqrt(self.k / self.alpha_2)


DAMPER_SPECS = specs(Damper)
DAMPER_KEYS = tuple(DAMPER_SPECS)


class ParamKey(NamedTuple):
    """A parsed model key: ``damper`` is the 1-based damper index of ``dampers.P.name``
    (None for a flat key), ``name`` the public key."""

    damper: int | None
    name: str

    def __str__(self) -> str:
        return self.name if self.damper is None else f"dampers.{self.damper}.{self.name}"


_DOTTED = re.compile(r"dampers\.([1-9][0-9]{0,5})\.([A-Za-z_][A-Za-z0-9_]*)", re.ASCII)


def parse_key(key: Any) -> ParamKey:
    """``'xi_s'`` -> (None, 'xi_s'); ``'dampers.2.c_d'`` -> (2, 'c_d'). The one parser of
    model keys: an unknown key, a malformed dotted key (P must be ASCII digits without a
    leading zero) or a non-damper key after ``dampers.P`` is a ParameterError."""
    if not isinstance(key, str):
        raise ParameterError(_short(key), "model keys are names; valid keys: "
                             + ", ".join(MODEL_KEYS), value=key, allowed=", ".join(MODEL_KEYS))
    if key.startswith("dampers."):
        m = _DOTTED.fullmatch(key)
        if m is None or m.group(2) not in DAMPER_SPECS:
            raise ParameterError(key, "damper keys take the form dampers.P.key with P a 1-based "
                                 "index (ASCII digits) and key one of " + ", ".join(DAMPER_KEYS),
                                 value=key, allowed="dampers.P." + "|".join(DAMPER_KEYS))
        return ParamKey(int(m.group(1)), m.group(2))
    if key in DAMPER_SPECS or key in GLOBAL_SPECS:
        return ParamKey(None, key)
    raise ParameterError(key, "unknown model key; valid keys: " + ", ".join(MODEL_KEYS),
                         value=key, allowed=", ".join(MODEL_KEYS))


@dataclass(frozen=True)
class ModelParams:
    """All nondimensional parameters of the conductor-damper-wake model.

    Defaults are the paper's parametric-analysis set. ``C_L0 = 0.3`` (stationary-cylinder
    lift coefficient) and ``lambda_ = 1.0`` (slender beam, r/L -> 0) are assumptions: the
    paper gives neither. ``time_scale = 23.72 s`` is implied by the paper's Table 1 (see
    docs/model.md).
    """

    dampers: tuple[Damper, ...] = (Damper(),)
    s: float = param(80.33, "tension group: omega_j = j pi sqrt(j^2 pi^2 + 2 s^2)", low=0.0)
    mu: float = param(0.2, "internal (structural) damping, 2 mu w'", low=0.0)
    f_L: float = param(148.1, "lift group: force -f_L q on mode j (at the lift law's "
                       "reference)", low=0.0)
    alpha: float = param(0.183, "aerodynamic damping of the lift term, 2 f_L alpha/omega_s "
                         "w'", low=0.0)
    F: float = param(1.0027, "wake forcing by the beam, omega_s F w_j'")
    G: float = param(0.3763, "Van der Pol parameter of the wake oscillator", low=0.0)
    C_L0: float = param(0.3, "stationary-cylinder lift coefficient (assumed)", low=0.0)
    lambda_: float = param(1.0, "mid-plane stretching factor (assumed)",
                           low=0.0, key="lambda")
    beam_modes: int | tuple[int, ...] = param(
        1, "beam modes of the Galerkin expansion: N (modes 1..N) or a list of mode numbers "
        "(a window)", low=1, high=MAX_BEAM_MODES, integer=True, parser=_mode_numbers,
        allowed_text=f"an integer >= 1 and <= {MAX_BEAM_MODES}, or a list of such in "
        "increasing order")
    lock_in_mode: int = param(1, "beam mode j the wake locks to (one of beam_modes)", low=1,
                              high=MAX_BEAM_MODES, integer=True)
    time_scale: float = param(23.72, "L^2 sqrt(m/EI): nondimensional time to seconds", "s",
                              low=0.0, open_low=True)
    lift_reference_omega_s: float | None = param(
        None, "lift law: omega_s at which f_L applies (null: f_L fixed)", low=0.0,
        open_low=True, optional=True)
    self_damping: SelfDampingTerm | None = param(
        None, "conductor self-damping term b_i(a_i) w_i' (docs/model.md Sec. 10; null: off; with "
        "a conductor: block also a power-law name of docs/ebm.md, e.g. kraus)",
        optional=True, parser=_self_damping_term,
        allowed_text="null or a mapping {coefficient, exponent_y, exponent_f}")
    residual_modes: bool = param(
        False, "add the residual-flexibility modes of the sine modes left out of the basis, "
        "condensed at the damper points at the lock-in mode's frequency (docs/model.md "
        "Sec. 12)", parser=parse_flag, allowed_text="true or false")
    residual_reference_mode: int | None = param(
        None, "sine mode (one of beam_modes) whose bare frequency is the residual modes' "
        "reference frequency (null: the lock-in mode)", low=1, high=MAX_BEAM_MODES,
        integer=True, optional=True)

    def __post_init__(self):
        dampers = self.dampers
        if isinstance(dampers, Damper):
            dampers = (dampers,)
        if not isinstance(dampers, (tuple, list)) or len(dampers) == 0:
            raise ParameterError("dampers", "must be a non-empty list of dampers",
                                 value=dampers, allowed="a non-empty list of dampers")
        for p, d in enumerate(dampers, start=1):
            if not isinstance(d, Damper):
                raise ParameterError(f"dampers.{p}", "must be a Damper", value=d)
        object.__setattr__(self, "dampers", tuple(dampers))
        validate_fields(self)
        if isinstance(self.beam_modes, int) and self.lock_in_mode > self.beam_modes:
            raise ParameterError(
                "lock_in_mode", f"must be an integer in [1, {self.beam_modes}] (beam_modes), "
                f"got {self.lock_in_mode}", value=self.lock_in_mode,
                allowed=f"an integer in [1, {self.beam_modes}]")
        if isinstance(self.beam_modes, tuple) and self.lock_in_mode not in self.beam_modes:
            raise ParameterError(
                "lock_in_mode", f"must be one of beam_modes {list(self.beam_modes)}, got "
                f"{self.lock_in_mode}", value=self.lock_in_mode,
                allowed="one of " + ", ".join(map(str, self.beam_modes)))

        ref = self.residual_reference_mode
        if ref is not None and ref not in self.mode_numbers:
            raise ParameterError(
                "residual_reference_mode", f"must be one of the beam modes (an omitted mode's "
                f"frequency is a pole of the residual modes), got {ref}", value=ref,
                allowed="null or one of the beam modes")

    @property
    def mode_numbers(self) -> tuple[int, ...]:
        """The sine-mode numbers of the Galerkin basis (1..N, or the given window)."""
        if isinstance(self.beam_modes, int):
            return tuple(range(1, self.beam_modes + 1))
        return self.beam_modes

    @property
    def n_residual_modes(self) -> int:
        """Residual-flexibility modes after the sine modes (:mod:`residual_modes`): one per
        distinct damper position and side of the lock-in frequency with omitted modes on
        it (none unless ``residual_modes``)."""
        if not self.residual_modes:
            return 0
        return _residual_count(self)

    @property
    def n_beam_modes(self) -> int:
        """Number of beam coordinates: the sine modes (N, or the window's length) and the
        residual modes."""
        return len(self.mode_numbers) + self.n_residual_modes

    @property
    def lock_in_index(self) -> int:
        """0-based position of the lock-in mode in :attr:`mode_numbers`."""
        return self.mode_numbers.index(self.lock_in_mode)

    # -- the lens: one value per public key ---------------------------------------------------
    def value(self, key: str) -> Any:
        """The value of a public key: ``'s'``, ``'lambda'``, ``'dampers.2.xi_s'``, or a flat
        damper key (``'xi_s'``: the value shared by every damper)."""
        k = parse_key(key)
        if k.name in GLOBAL_SPECS:
            if k.damper is not None:
                raise ParameterError(key, f"{k.name} is not a damper key")
            return getattr(self, GLOBAL_SPECS[k.name][0])
        if k.damper is not None:
            return getattr(self._damper(key, k.damper), k.name)
        values = {getattr(d, k.name) for d in self.dampers}
        if len(values) != 1:
            raise ParameterError(key, f"differs between the {self.n_dampers} dampers; use "
                                 f"dampers.P.{k.name}")
        return values.pop()

    def with_values(self, changes: Mapping[str, Any] | None = None, **more: Any) -> ModelParams:
        """A copy with public keys changed (validated). ``dampers.P.key`` (1-based P) changes
        one damper, a flat damper key changes every damper."""
        changes = {**(changes or {}), **more}
        top: dict[str, Any] = {}
        per_damper: list[dict[str, Any]] = [{} for _ in self.dampers]
        for key, value in changes.items():
            k = parse_key(key)
            if k.name in GLOBAL_SPECS:
                if k.damper is not None:
                    raise ParameterError(key, f"{k.name} is not a damper key")
                top[GLOBAL_SPECS[k.name][0]] = value
            elif k.damper is None:
                for d in per_damper:
                    d[k.name] = value
            else:
                self._damper(key, k.damper)
                per_damper[k.damper - 1][k.name] = value
        dampers = tuple(self._changed_damper(p, d, c)
                        for p, (d, c) in enumerate(zip(self.dampers, per_damper, strict=True),
                                                   start=1))
        return dataclasses.replace(self, dampers=dampers, **top)

    def _damper(self, key: str, p: int) -> Damper:
        if not 1 <= p <= self.n_dampers:
            raise ParameterError(key, f"damper index must be in 1..{self.n_dampers} (1-based); "
                                 f"the model has {self.n_dampers} damper(s)", value=p,
                                 allowed=f"1..{self.n_dampers}")
        return self.dampers[p - 1]

    def _changed_damper(self, p: int, damper: Damper, changes: dict[str, Any]) -> Damper:
        if not changes:
            return damper
        return _build_damper(self.n_dampers, p, {**_damper_dict(damper), **changes})

    # -- conversions ------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, values: Mapping[str, Any] | None = None, **overrides: Any) -> ModelParams:
        """Build from flat keys (single damper) or a ``dampers`` list of mappings.

        Flat damper keys (``xi_s`` ...) given together with ``dampers`` apply to every damper
        as defaults that each damper mapping may override.
        """
        merged = {**(values or {}), **overrides}
        for key in merged:
            if key != "dampers" and (not isinstance(key, str) or key.startswith("dampers.")
                                     or parse_key(key).damper is not None):
                raise ParameterError(str(key), "unknown model key; valid keys: "
                                     + ", ".join(MODEL_KEYS), value=key)
        damper_defaults = {k: merged.pop(k) for k in DAMPER_KEYS if k in merged}
        raw = merged.pop("dampers", None)
        dampers = (_build_damper(1, 1, damper_defaults),) if raw is None else \
            _build_dampers(raw, damper_defaults)
        top = {GLOBAL_SPECS[k][0]: v for k, v in merged.items()}
        return cls(dampers=dampers, **top)

    def to_dict(self) -> dict[str, Any]:
        """Flat dictionary with the public keys; dampers as a list when there are several."""
        out: dict[str, Any] = {}
        if len(self.dampers) == 1:
            out.update(_damper_dict(self.dampers[0]))
        else:
            out["dampers"] = [_damper_dict(d) for d in self.dampers]
        for key, (name, _spec) in GLOBAL_SPECS.items():
            value = getattr(self, name)
            if name in ("lift_reference_omega_s", "self_damping",
                        "residual_reference_mode") and value is None:
                continue  # off by default: no key (hashes of such studies unchanged)
            if name == "residual_modes" and not value:
                continue
            if name == "beam_modes" and isinstance(value, tuple):
                value = list(value)
            elif name == "self_damping":
                value = asdict(value)
            out[key] = value
        return out

    @property
    def n_dampers(self) -> int:
        return len(self.dampers)

    @property
    def n_dof(self) -> int:
        """Second-order degrees of freedom: N beam modes + n damper masses + 1 wake variable."""
        return self.n_beam_modes + self.n_dampers + 1

    @property
    def n_states(self) -> int:
        return 2 * self.n_dof


def _residual_count(params: ModelParams) -> int:
    """Number of residual modes of ``params`` (the model's own construction, cached)."""
    from conductor_cli.model.residual_modes import residual_modes_of

    return residual_modes_of(params).count


GLOBAL_SPECS = specs(ModelParams)
GLOBAL_KEYS = tuple(GLOBAL_SPECS)
MODEL_KEYS = DAMPER_KEYS + GLOBAL_KEYS + ("dampers",)


def _damper_dict(d: Damper) -> dict[str, Any]:
    return {key: getattr(d, name) for key, (name, _spec) in DAMPER_SPECS.items()}


def _build_damper(n: int, p: int, values: Mapping[str, Any]) -> Damper:
    """A Damper from public keys; errors name ``dampers.P.key`` when there are several."""
    prefix = f"dampers.{p}." if n > 1 else ""
    for key in values:
        if key not in DAMPER_SPECS:
            raise ParameterError(f"dampers.{p}.{key}", "unknown damper key; valid keys: "
                                 + ", ".join(DAMPER_KEYS), value=key)
    draft = object.__new__(Damper)
    for f in fields(Damper):
        object.__setattr__(draft, f.name, values.get(f.name, f.default))
    return draft.validated(prefix)


def _build_dampers(raw: Any, defaults: Mapping[str, Any]) -> tuple[Damper, ...]:
    if not isinstance(raw, (list, tuple)) or len(raw) == 0:
        raise ParameterError("dampers", "must be a non-empty list of damper mappings",
                             value=raw, allowed="a non-empty list of damper mappings")
    built = []
    for p, d in enumerate(raw, start=1):
        if isinstance(d, Damper):
            built.append(d)
        elif isinstance(d, Mapping):
            built.append(_build_damper(len(raw), p, {**defaults, **d}))
        else:
            raise ParameterError(f"dampers.{p}", "must be a mapping of damper keys", value=d)
    return tuple(built)


def key_table() -> list[tuple[str, str, str, str, str]]:
    """(key, default, allowed, unit, meaning) for every model key, dampers first: the table of
    the README, generated from the declarations."""
    rows = []
    for group, cls in (("per damper", Damper), ("model", ModelParams)):
        for key, (name, spec) in specs(cls).items():
            default = next(f.default for f in fields(cls) if f.name == name)
            text = ("null" if default is None else str(default).lower()
                    if isinstance(default, bool) else f"{default:g}")
            rows.append((key, text, spec.allowed(),
                         spec.unit, f"{spec.doc} ({group})"))
    return rows


def key_table_markdown() -> str:
    """:func:`key_table` as a Markdown table."""
    lines = ["| key | default | allowed | unit | meaning |", "|---|---|---|---|---|"]
    lines += ["| " + " | ".join((f"`{r[0]}`",) + r[1:]) + " |" for r in key_table()]
    return "\n".join(lines)


def table1_params(**overrides: Any) -> ModelParams:
    """The paper's Table 1 validation case (xi_s=0.05, alpha_1=0.0045, alpha_2=0.1088)."""
    base = dict(xi_s=0.05, alpha_1=0.0045, alpha_2=0.1088, s=80.33, k=17139.7)
    base.update(overrides)
    return ModelParams.from_dict(base)


__all__ = [
    "DAMPER_KEYS",
    "GLOBAL_KEYS",
    "MAX_BEAM_MODES",
    "MODEL_KEYS",
    "Damper",
    "ModelParams",
    "ParamKey",
    "ParameterError",
    "Spec",
    "check_number",
    "key_table",
    "key_table_markdown",
    "param",
    "parse_key",
    "table1_params",
]
