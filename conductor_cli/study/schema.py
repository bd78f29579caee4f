"""Study files (YAML): strict schema, validation with file/field/line, resolved sweep points.

A study file::

    study: damper_position            # output folder name: results/<study>/
    description: Effect of damper position (paper Fig. 3)
    model:                            # any model key; omitted keys take defaults
      alpha_1: 0.001
    sweep:                            # one or more keys, each a non-empty list (cartesian product)
      xi_s: [0.05, 0.10, 0.15]
    continuation:
      omega_s: [300, 450]             # range of the continuation parameter
    plot:
      x: omega                        # omega | omega_s | frequency_hz
    solver:                           # optional SolverSettings keys
      harmonics: 10

``model.dampers`` may be a list of per-damper mappings; a sweep key may address one damper by a
1-based dotted path (``dampers.1.xi_s``).

Every problem raises :class:`~conductor_cli.study.errors.UserInputError` naming the file, the
field (dotted path, damper indices 1-based), the line when the parser knows it, and what is
allowed. The file is read by :mod:`conductor_cli.study.source` (bounded YAML); model keys,
values and bounds are those declared in :mod:`conductor_cli.model.params` (the parameter lens:
``parse_key``, ``ModelParams.value``/``with_values``, structured ``ParameterError``) and
:mod:`conductor_cli.engine.settings`, so this module holds no list of its own of either.
The limits below refuse, before any compute, a study that would exhaust memory or time or
fail only after computing (a file name too long, a plot title matplotlib cannot render).

Pydantic is not used: the declaration of each key is its dataclass field (default, bounds,
unit, doc); a pydantic model would be a second declaration of the same keys, and the
checks left here are the study's structure and cross-block rules, which are a few lines each.
"""

from __future__ import annotations

import itertools
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from conductor_cli.engine.case import Case
from conductor_cli.engine.settings import SOLVER_KEYS, SolverSettings
from conductor_cli.model.params import (
    DAMPER_KEYS,
    MODEL_KEYS,
    ModelParams,
    ParameterError,
    parse_key,
)
from conductor_cli.model.physical import PhysicalInput
from conductor_cli.model.physical_axis import is_physical_key
from conductor_cli.study.errors import UserInputError
from conductor_cli.study.source import dotted as _dotted
from conductor_cli.study.source import read_value, read_yaml

STUDY_KEYS = ("study", "description", "model", "sweep", "continuation", "plot", "solver",
              "conductor", "wind", "ebm", "map", "optimise", "envelope")
CONTINUATION_KEYS = ("omega_s", "wind_speed", "start_omega_s", "start_wind_speed",
                     "switch_branches")
PLOT_KEYS = ("x", "y")
PLOT_X = ("omega", "omega_s", "frequency_hz", "wind_speed")
PLOT_Y = ("amplitude", "amplitude_mm")
#: plot axes that need physical input (a conductor: block)
PHYSICAL_PLOT_AXES = ("wind_speed", "amplitude_mm")
DEFAULT_OMEGA_S = (300.0, 450.0)
_NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$", re.ASCII)

# -- limits: beyond them a study is refused before any compute (issue 11, item 4) ----------
#: file-name stems (the study name, the sweep point labels) are at most this many bytes:
#: file systems allow 255 bytes per name, the atomic writer adds ".tmp-", 9 characters and
#: the suffix
MAX_NAME_BYTES = 200
#: sweep points (the cartesian product) of one study
MAX_SWEEP_POINTS = 10_000
#: harmonic-balance unknowns n_states*(2H+1) of one orbit: the corrector factors a dense
#: matrix of this size (10^4 unknowns: 0.8 GB)
MAX_HB_UNKNOWNS = 10_000
#: omega_s (nondimensional) of a continuation range: the beam frequencies of the paper's
#: models lie in 10..1e6; outside, periods and step sizes underflow or overflow
OMEGA_S_LIMITS = (1e-2, 1e7)
#: smallest relative width (high - low)/high of the omega_s range
MIN_RELATIVE_RANGE = 1e-9
#: largest ratio of a damper's natural frequency sqrt(k/alpha_2) to the top of the omega_s
#: range (the paper's damper: 414/450): beyond it the model is stiff (alpha_2: 1e-12 gives
#: 3e5) and the time integration of a start would run for hours; a chosen bound, not
#: measured. Checked for nondimensional studies only: the groups of a real span (conductor:
#: block) are large numbers by nature (a 350 m span's damper has sqrt(k/alpha_2) ~ 5e6)
MAX_STIFFNESS_RATIO = 1e3
MAX_DESCRIPTION = 500


# -- the study -----------------------------------------------------------------------------
@dataclass(frozen=True)
class OptimiseSpec:
    """The ``optimise:`` block: one or two model keys with their bounds, the objective (a
    name of study/objectives.py OBJECTIVES) and the scan points per key."""

    bounds: dict[str, tuple[float, float]]
    objective: str = "peak_amplitude"
    scan: int = 0  # 0: automatic (9 for one key, 5 x 5 for two)
    # the physical keys among ``bounds`` (model/physical_axis.py): key -> PhysicalLens
    lenses: dict[str, Any] = field(default_factory=dict)

    def params_at(self, base: ModelParams, values: Mapping[str, float]) -> ModelParams:
        """``base`` with the optimised keys at ``values`` (physical ones through their lens)."""
        from conductor_cli.model.physical_axis import params_with

        return params_with(base, dict(values), self.lenses)

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(self.bounds)


@dataclass(frozen=True)
class SweepPoint:
    """One resolved point of the sweep: the swept values and the full model parameters."""

    index: int
    values: dict[str, Any]
    params: ModelParams
    # a point's own omega_s range and CSV name (the modes of an envelope, study/envelope.py);
    # None: the study's range and ``<label>.csv``
    omega_s_range: tuple[float, float] | None = None
    csv: str | None = None
    orbit_window: bool = False  # the job re-centres its mode window on the orbit (envelope)

    @property
    def label(self) -> str:
        return point_label(self.values)

    @property
    def csv_name(self) -> str:
        return self.csv or f"{self.label}.csv"


@dataclass(frozen=True)
class Study:
    """A validated study. ``points`` is the cartesian product of the sweep (one point if none)."""

    name: str
    description: str
    path: str | None
    model: dict[str, Any]
    sweep: dict[str, list[Any]]
    omega_s_range: tuple[float, float]
    plot_x: str
    solver: SolverSettings
    base_params: ModelParams
    points: tuple[SweepPoint, ...] = field(default_factory=tuple)
    # physical input (docs/engineering.md): the conductor/wind blocks, the wind-speed range
    # of a wind-speed continuation, the omega_s at which f_L applies when the lift scales with
    # the wind speed, the nondimensional keys set physically (key -> physical field), and the
    # constants of the engineering CSV columns
    plot_y: str = "amplitude"
    physical: PhysicalInput | None = None
    wind_speed_range: tuple[float, float] | None = None
    lift_reference_omega_s: float | None = None
    physical_keys: dict[str, str] = field(default_factory=dict)
    engineering: dict[str, Any] | None = None
    # omega_s values at which a family is also started from time integration (families.py)
    start_omega_s: tuple[float, ...] = ()
    # the study's ebm: block as given (study/ebm_report.py; the EBM y_max on the plot)
    ebm_block: Any = None
    # the map: block of `conductor map`: (continuable key, (low, high)), None without one
    map_range: tuple[str, tuple[float, float]] | None = None
    # continuation in a model key (continuation: {KEY: [low, high], omega_s: VALUE}): the
    # key, and the fixed omega_s; omega_s_range then holds the key's range
    axis: str = "omega_s"
    fixed_omega_s: float | None = None
    # the optimise: block (conductor optimise), None without one
    optimise: OptimiseSpec | None = None
    # continuation.switch_branches: switch at branch points and period doublings
    switch_branches: bool = False
    # the envelope: block (study/envelope.py), None without one
    envelope: Any = None
    # a continuation in a physical key (model/physical_axis.py): its lens, else None
    axis_lens: Any = None
    # a map in a physical key: its lens, else None
    map_lens: Any = None

    @property
    def sweep_keys(self) -> tuple[str, ...]:
        return tuple(self.sweep)

    def case(self, index: int = 0) -> Case:
        """The job of sweep point ``index``: what the worker, check and simulate compute."""
        point = self.points[index]
        return Case(params=point.params, omega_s_range=point.omega_s_range or self.omega_s_range,
                    settings=self.solver, start_omega_s=self.start_omega_s, axis=self.axis,
                    omega_s=self.fixed_omega_s, switch_branches=self.switch_branches,
                    lens=self.axis_lens, orbit_window=point.orbit_window)

    def resolved(self) -> dict[str, Any]:
        """The resolved study as plain JSON-serialisable data (for the manifest)."""
        return {
            "study": self.name,
            "description": self.description,
            "file": self.path,
            "model": self.base_params.to_dict(),
            "sweep": {k: list(v) for k, v in self.sweep.items()},
            "continuation": self.continuation_block(),
            "plot": {"x": self.plot_x},
            "solver": self.solver.to_dict(),
        } | self._resolved_physical() | self._resolved_map()

    def continuation_block(self) -> dict[str, Any]:
        """The resolved continuation block (the manifest's ``continuation``)."""
        if self.axis != "omega_s":
            return {self.axis: list(self.omega_s_range), "omega_s": self.fixed_omega_s}
        return {"omega_s": list(self.omega_s_range)} | (
            {"start_omega_s": list(self.start_omega_s)} if self.start_omega_s else {}) | (
            {"switch_branches": True} if self.switch_branches else {})

    def _resolved_map(self) -> dict[str, Any]:
        if self.map_range is None:
            return {}
        return {"map": {self.map_range[0]: list(self.map_range[1])}}

    def _resolved_physical(self) -> dict[str, Any]:
        if self.physical is None or not self.physical.present:
            return {"plot": {"x": self.plot_x, "y": self.plot_y}} if self.plot_y != "amplitude" \
                else {}
        from dataclasses import asdict

        out: dict[str, Any] = {"plot": {"x": self.plot_x, "y": self.plot_y}}
        if self.physical.conductor is not None:
            out["conductor"] = asdict(self.physical.conductor)
        out["wind"] = asdict(self.physical.wind)
        cont: dict[str, Any] = {"omega_s": list(self.omega_s_range)}
        if self.wind_speed_range is not None:
            cont["wind_speed"] = list(self.wind_speed_range)
            cont["lift_reference_omega_s"] = self.lift_reference_omega_s
        if self.start_omega_s:
            cont["start_omega_s"] = list(self.start_omega_s)
        out["continuation"] = cont
        out["physical_keys"] = dict(self.physical_keys)
        return out


def format_value(value: Any) -> str:
    """Deterministic short text for a swept value (file names, labels)."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if value == int(value) and abs(value) < 1e15:
            return str(int(value)) if not math.isnan(value) else "nan"
        return format(value, ".10g")
    return str(value)


def point_label(values: Mapping[str, Any]) -> str:
    """``key=value`` pairs joined with ``,`` (the per-point CSV stem); ``point`` if empty."""
    if not values:
        return "point"
    return ",".join(f"{k}={format_value(v)}" for k, v in values.items())


class _Ctx:
    """Error helper bound to one file and its line map."""

    def __init__(self, file: str | None, lines: dict):
        self.file = file
        self.lines = lines

    def line(self, path: tuple) -> int | None:
        while True:
            if path in self.lines:
                return self.lines[path]
            if not path:
                return None
            path = path[:-1]

    def error(self, path: tuple, message: str) -> UserInputError:
        return UserInputError(message, file=self.file, field=_dotted(path) or None,
                              line=self.line(path))

    def param_path(self, section: tuple, field_name: str, model: Mapping) -> tuple:
        """Map a ParameterError field to the YAML path it came from (for the line)."""
        try:
            key = parse_key(field_name)
        except ParameterError:  # 'dampers', 'dampers.2': a structural field
            return section + _field_path(field_name)
        if key.damper is not None:
            return section + ("dampers", key.damper - 1, key.name)
        if key.name in DAMPER_KEYS and key.name not in model and isinstance(
            model.get("dampers"), list
        ):
            return section + ("dampers", 0, key.name)
        return section + (key.name,)


def _number(value: Any) -> float | None:
    """``value`` as a finite float, or None (bools, strings, NaN, inf, huge integers)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    if isinstance(value, int) and abs(value) > 1e300:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def _is_number(value: Any) -> bool:
    return _number(value) is not None


def _type_name(value: Any) -> str:
    if value is None:
        return "nothing (null)"
    return {bool: "a boolean", str: "a string", list: "a list", dict: "a mapping"}.get(
        type(value), type(value).__name__
    ) + f" ({value!r})"


#: model keys whose value is not a number, so not a sweep key
NOT_SWEPT = ("self_damping",)


def _valid_sweep_keys(base: ModelParams) -> list[str]:
    keys = [k for k in MODEL_KEYS if k != "dampers" and k not in NOT_SWEPT]
    if base.n_dampers > 1:
        keys += [f"dampers.{p}.{k}" for p in range(1, base.n_dampers + 1) for k in DAMPER_KEYS]
    else:
        keys.append("dampers.1.<key>")
    return keys


def parse_study(data: Any, *, file: str | None = None, lines: dict | None = None,
                default_name: str = "study") -> Study:
    """Validate already-parsed study data. ``lines`` maps YAML paths to line numbers.

    Each block is checked by its own function below, in file order; everything a run needs
    (file-name lengths, plot title, problem size) is checked here, before any compute."""
    ctx = _Ctx(file, lines or {})
    _check_top(data, ctx)
    name = _parse_name(data, default_name, ctx)
    description = _parse_description(data, ctx)
    model_given = _parse_model_block(data, ctx)
    phys = _physical_input(data, model_given, ctx)
    _check_ebm_block(data, ctx)
    envelope = _parse_envelope_block(data, ctx)
    base = _base_params(phys, model_given, ctx)
    sweep = _parse_sweep(data, base, phys, ctx)
    axis = _parse_axis(data, base, phys, sweep, ctx)
    if axis is None:
        omega_s_range = _parse_omega_s(data, phys, ctx)
        start_omega_s = (_parse_starts(data, omega_s_range, ctx)
                         + _parse_wind_starts(data, phys, omega_s_range, ctx))
    else:
        omega_s_range, start_omega_s = axis[2], ()
    switch = _parse_switch(data, axis, ctx)
    plot_x, plot_y = _parse_plot(data, phys, ctx, axis[0] if axis else None)
    solver = _parse_solver(data, ctx)
    map_range = _parse_map(data, base, phys, ctx)
    if map_range is not None and axis is not None:
        raise ctx.error(("map",), f"the map is drawn over an omega_s range; this study "
                        f"continues in {axis[0]} at a fixed omega_s (give continuation: "
                        "{omega_s: [low, high]})")
    points = resolve_points(base, sweep, ctx)
    _check_problem_size(points, solver, ctx)
    if phys.input.conductor is None:  # a real span's groups are large (docs/engineering.md)
        top = omega_s_range if axis is None else (axis[1], axis[1])
        _check_stiffness(points, top, sweep, ctx)
    engineering = None
    if phys.input.conductor is not None:
        from conductor_cli.study.engineering import engineering_context

        engineering = engineering_context(phys.input, phys.lift_reference_omega_s, base.f_L)
    optimise = _parse_optimise(data, base, phys, engineering, ctx)
    if optimise is not None and axis is not None:
        raise ctx.error(("optimise",), "conductor optimise reads the peak of a continuation in "
                        f"omega_s or wind_speed; this study continues in {axis[0]}")
    return Study(name=name, description=description, path=file, model=phys.model, sweep=sweep,
                 omega_s_range=omega_s_range, plot_x=plot_x, solver=solver, base_params=base,
                 points=points, plot_y=plot_y,
                 physical=phys.input if phys.input.present else None,
                 wind_speed_range=phys.wind_speed_range,
                 lift_reference_omega_s=phys.lift_reference_omega_s,
                 physical_keys=dict(phys.keys), engineering=engineering,
                 start_omega_s=start_omega_s, ebm_block=data.get("ebm"),
                 map_range=map_range[:2] if map_range else None,
                 map_lens=map_range[2] if map_range else None,
                 axis=axis[0] if axis else "omega_s",
                 fixed_omega_s=axis[1] if axis else None, optimise=optimise,
                 switch_branches=switch, envelope=envelope,
                 axis_lens=axis[3] if axis else None)


def _parse_switch(data: Mapping, axis, ctx: _Ctx) -> bool:
    """continuation.switch_branches: true or false; with the omega_s (or wind-speed) axis
    only (engine/branch_switching.py switches branches of compute_families)."""
    switch = (data.get("continuation") or {}).get("switch_branches", False)
    path = ("continuation", "switch_branches")
    if not isinstance(switch, bool):
        raise ctx.error(path, "must be true or false; got " + _type_name(switch))
    if switch and axis is not None:
        raise ctx.error(path, "branch switching is available for a continuation in omega_s "
                        f"or wind_speed, not in {axis[0]}")
    return switch


def _check_top(data: Any, ctx: _Ctx) -> None:
    if data is None:
        raise ctx.error((), "empty study file; expected a mapping with keys "
                        + ", ".join(STUDY_KEYS))
    if not isinstance(data, Mapping):
        raise ctx.error((), f"the study must be a mapping of {', '.join(STUDY_KEYS)}; got "
                        + _type_name(data))
    for key in data:
        if key not in STUDY_KEYS:
            raise ctx.error((_key_text(key),), "unknown key; valid keys: "
                            + ", ".join(STUDY_KEYS))


def _key_text(key: Any) -> str:
    """A key as it may appear in a message (short, one line)."""
    text = str(key) if isinstance(key, str) else repr(key)
    return text if len(text) <= 60 else text[:40] + "..."


def _parse_name(data: Mapping, default_name: str, ctx: _Ctx) -> str:
    name = data.get("study", default_name)
    if not isinstance(name, str) or not _NAME_RE.match(name):
        raise ctx.error(("study",), "must be a name of letters, digits, '_', '-', '.' "
                        f"(it names the output folder); got {_type_name(name)}")
    if len(name.encode("utf-8")) > MAX_NAME_BYTES:
        raise ctx.error(("study",), f"a name of {len(name)} characters; it names the output "
                        f"folder and the plots: at most {MAX_NAME_BYTES}")
    return name


def _parse_description(data: Mapping, ctx: _Ctx) -> str:
    """The plot title: a string of at most MAX_DESCRIPTION characters that matplotlib can
    render (``$...$`` is mathtext, checked here rather than after the compute)."""
    description = data.get("description", "")
    if description is None:
        return ""
    if not isinstance(description, str):
        raise ctx.error(("description",), f"must be a string; got {_type_name(description)}")
    if len(description) > MAX_DESCRIPTION:
        raise ctx.error(("description",), f"{len(description)} characters; the plot title "
                        f"has at most {MAX_DESCRIPTION}")
    if "$" in description:
        from matplotlib import cbook
        from matplotlib.mathtext import MathTextParser

        if cbook.is_math_text(description):
            try:
                MathTextParser("path").parse(description)
            except ValueError as err:
                first = " ".join(str(err).split())[:80] or "parse error"
                raise ctx.error(("description",), "the plot title is not valid matplotlib "
                                f"mathtext ({first}); escape a literal dollar as \\$") from None
    return description


def _parse_model_block(data: Mapping, ctx: _Ctx) -> dict[str, Any]:
    """The ``model:`` mapping with known keys (types and values are checked by ModelParams)."""
    model = data.get("model") or {}
    if not isinstance(model, Mapping):
        raise ctx.error(("model",), "must be a mapping of model keys ("
                        + ", ".join(MODEL_KEYS) + f"); got {_type_name(model)}")
    model = dict(model)
    for key, value in model.items():
        if key not in MODEL_KEYS:
            raise ctx.error(("model", _key_text(key)), "unknown model key; valid keys: "
                            + ", ".join(MODEL_KEYS))
        if key == "dampers":
            _check_damper_list(value, ctx)
    return model


def _check_damper_list(value: Any, ctx: _Ctx) -> None:
    if not isinstance(value, list) or not value:
        raise ctx.error(("model", "dampers"), "must be a non-empty list of damper mappings "
                        "with keys " + ", ".join(DAMPER_KEYS))
    for i, d in enumerate(value):
        if not isinstance(d, Mapping):
            raise ctx.error(("model", "dampers", i), "must be a mapping with keys "
                            + ", ".join(DAMPER_KEYS) + f"; got {_type_name(d)}")
        for dk in d:
            if dk not in DAMPER_KEYS:
                raise ctx.error(("model", "dampers", i, _key_text(dk)),
                                "unknown damper key; valid keys: " + ", ".join(DAMPER_KEYS))


def _base_params(phys: _Physical, model_given: Mapping, ctx: _Ctx) -> ModelParams:
    """ModelParams of the model block merged with the physical input (and its lift law)."""
    try:
        base = ModelParams.from_dict(phys.model)
        if phys.lift_reference_omega_s is not None:  # wind-speed continuation: the lift law
            base = base.with_values(lift_reference_omega_s=phys.lift_reference_omega_s)
    except ParameterError as err:
        raise ctx.error(phys.param_path(ctx, err.field, model_given), err.detail) from None
    return base


def _parse_sweep(data: Mapping, base: ModelParams, phys: _Physical,
                 ctx: _Ctx) -> dict[str, list[Any]]:
    sweep_raw = data.get("sweep")
    if sweep_raw is None:
        return {}
    if not isinstance(sweep_raw, Mapping):
        raise ctx.error(("sweep",), "must be a mapping of key: [values, ...]; got "
                        + _type_name(sweep_raw))
    sweep = {_sweep_key(key, base, phys, ctx): values for key, values in sweep_raw.items()}
    for key, values in sweep.items():
        _check_sweep_values(key, values, ctx)
    total = math.prod(len(v) for v in sweep.values())
    if total > MAX_SWEEP_POINTS:
        raise ctx.error(("sweep",), f"{total} sweep points (the product of the list "
                        f"lengths); a study has at most {MAX_SWEEP_POINTS}: split it")
    return {k: list(v) for k, v in sweep.items()}


def _sweep_key(key: Any, base: ModelParams, phys: _Physical, ctx: _Ctx,
               section: str = "sweep") -> str:
    """A sweep key (or of ``section``), checked by the model's own key parser (and not set
    physically)."""
    path = (section, _key_text(key))
    if not isinstance(key, str) or key == "dampers":
        raise ctx.error(path, f"unknown {section} key; valid keys: "
                        + ", ".join(_valid_sweep_keys(base)))
    if key in NOT_SWEPT:
        raise ctx.error(path, f"{key} is not a {section} key (its value is not a number); valid "
                        "keys: " + ", ".join(_valid_sweep_keys(base)))
    try:
        base.value(key) if parse_key(key).damper is not None else parse_key(key)
    except ParameterError as err:
        detail = err.detail
        if detail.startswith("unknown model key"):
            detail = (f"unknown {section} key; valid keys: "
                      + ", ".join(_valid_sweep_keys(base)))
        raise ctx.error(path, detail) from None
    if key in phys.keys:
        raise ctx.error(path, f"set physically by {phys.keys[key]}; a quantity is given "
                        "either physically or nondimensionally, not both")
    return key


#: keys of the optimise: block besides the model keys; at most this many model keys
OPTIMISE_OPTIONS = ("objective", "scan")
MAX_OPTIMISE_KEYS = 2
#: scan points per key before the local search (2 keys: scan**2 jobs); bounds of the option
OPTIMISE_SCAN_LIMITS = (3, 41)


def _parse_optimise(data: Mapping, base: ModelParams, phys: _Physical,
                    engineering: Mapping | None, ctx: _Ctx) -> OptimiseSpec | None:
    """The optimise: block (module docs of study/optimise.py): ``key: [low, high]`` for one
    or two sweepable model keys, optional ``objective`` and ``scan``."""
    from conductor_cli.study.objectives import OBJECTIVES

    raw = data.get("optimise")
    if raw is None:
        return None
    if not isinstance(raw, Mapping) or not raw:
        raise ctx.error(("optimise",), "must be a mapping of one or two model keys with "
                        "bounds, e.g. {xi_s: [0.02, 0.5]}; got " + _type_name(raw))
    bounds, lenses = {}, {}
    named = raw.get("objective", "peak_amplitude")
    # an envelope objective only sets the key's values (no peak curve continues it)
    continued = not (named in OBJECTIVES and OBJECTIVES[named].envelope is not None)
    for key, value in raw.items():
        if key in OPTIMISE_OPTIONS:
            continue
        if is_physical_key(key):
            lenses[key] = _physical_lens(key, base, phys, {}, ("optimise", key), ctx,
                                         continuable=continued)
            bounds[key] = _optimise_bounds(key, value, base, ctx, lenses[key])
            continue
        name = _sweep_key(key, base, phys, ctx, section="optimise")
        bounds[name] = _optimise_bounds(name, value, base, ctx)
    if not 1 <= len(bounds) <= MAX_OPTIMISE_KEYS:
        raise ctx.error(("optimise",), f"{len(bounds)} keys to optimise; give one or "
                        f"{MAX_OPTIMISE_KEYS} model keys with bounds, e.g. xi_s: [0.02, 0.5]")
    objective = raw.get("objective", "peak_amplitude")
    if objective not in OBJECTIVES:
        raise ctx.error(("optimise", "objective"), "must be one of "
                        + ", ".join(OBJECTIVES) + f"; got {_type_name(objective)}")
    if OBJECTIVES[objective].needs_physical and "wire_diameter" not in (engineering or {}):
        raise ctx.error(("optimise", "objective"), f"{objective} needs a conductor: block "
                        "with wire_diameter and wire_modulus (the fymax stress)")
    _check_envelope_objective(objective, data.get("envelope"), ctx)
    scan = raw.get("scan", 0)
    lo, hi = OPTIMISE_SCAN_LIMITS
    if isinstance(scan, bool) or not isinstance(scan, int) or not (scan == 0
                                                                  or lo <= scan <= hi):
        raise ctx.error(("optimise", "scan"), f"must be 0 (automatic) or an integer in "
                        f"[{lo}, {hi}] (values per key); got " + _type_name(scan))
    return OptimiseSpec(bounds, objective, scan, lenses)


def _check_envelope_objective(objective: str, envelope: Any, ctx: _Ctx) -> None:
    """An envelope objective needs an envelope: block (envelope_damage: with a wind
    distribution); an envelope study optimises only an envelope objective."""
    from conductor_cli.study.objectives import OBJECTIVES

    names = [n for n, o in OBJECTIVES.items() if o.envelope is not None]
    if OBJECTIVES[objective].envelope is None:
        if envelope is not None:
            raise ctx.error(("optimise", "objective"), "an envelope study optimises an "
                            "envelope objective: one of " + ", ".join(names))
        return
    if envelope is None:
        raise ctx.error(("optimise", "objective"), f"{objective} needs an envelope: block "
                        "(the band envelope.wind_speed)")
    if objective == "envelope_damage" and not (isinstance(envelope, Mapping) and (
            "weibull" in envelope or "hours" in envelope)):
        raise ctx.error(("optimise", "objective"), "envelope_damage needs a wind "
                        "distribution: envelope.weibull or envelope.hours")


def _optimise_bounds(key: str, value: Any, base: ModelParams, ctx: _Ctx,
                     lens: Any = None) -> tuple[float, float]:
    path = ("optimise", key)
    nums = [_number(v) for v in value] if isinstance(value, list) else []
    if len(nums) != 2 or None in nums or not nums[0] < nums[1]:
        raise ctx.error(path, "must be [low, high], two finite numbers with low < high, e.g. "
                        f"[{key_example(key)}, ...]; got {_type_name(value)}")
    for k, v in enumerate(nums):
        try:
            base.with_values({key: v}) if lens is None else lens.params_at(base, v)
        except ParameterError as err:
            raise ctx.error(path + (k,), err.detail) from None
    return (nums[0], nums[1])


def _check_sweep_values(key: str, values: Any, ctx: _Ctx) -> None:
    path = ("sweep", key)
    if not isinstance(values, list):
        raise ctx.error(path, f"must be a list of values, e.g. [{key_example(key)}]; got "
                        + _type_name(values))
    if not values:
        raise ctx.error(path, "empty sweep list; give at least one value")
    if len(values) > MAX_SWEEP_POINTS:
        raise ctx.error(path, f"{len(values)} values; a study has at most "
                        f"{MAX_SWEEP_POINTS} sweep points")
    for i, v in enumerate(values):
        if _number(v) is None:
            raise ctx.error(path + (i,), f"must be a number (finite); got {_type_name(v)}")
    labels = [format_value(v) for v in values]
    if len(set(labels)) != len(labels):
        dup = next(lab for lab in labels if labels.count(lab) > 1)
        raise ctx.error(path, f"duplicate value {dup}; each swept value must be distinct")


def _parse_map(data: Mapping, base: ModelParams, phys: _Physical,
               ctx: _Ctx) -> tuple[str, tuple[float, float], Any] | None:
    """The ``map:`` block: one continuable key (model/complex_step.py) or physical key
    (model/physical_axis.py) with [low, high], both values valid for the key; returns
    (key, bounds, lens or None)."""
    from conductor_cli.model.complex_step import check_continuable, continuable_keys_text

    raw = data.get("map")
    if raw is None:
        return None
    if not isinstance(raw, Mapping) or len(raw) != 1:
        raise ctx.error(("map",), "must be a mapping of one continuable key to [low, high], "
                        f"e.g. {{xi_s: [0.02, 0.3]}}; got {_type_name(raw)}"[:300])
    key, bounds = next(iter(raw.items()))
    path = ("map", _key_text(key))
    lens = _physical_lens(key, base, phys, {}, path, ctx) if is_physical_key(key) else None
    if lens is None and key in phys.keys:
        raise ctx.error(path, f"set physically by {phys.keys[key]}; map the physical key "
                        "itself (" + _physical_keys_text() + ") or give the key "
                        "nondimensionally; continuable keys: " + continuable_keys_text())
    try:
        key = check_continuable(base, key) if lens is None else key
    except ParameterError as err:
        raise ctx.error(path, err.detail) from None
    return key, _key_bounds(bounds, base, key, lens, path, ctx), lens


def _parse_continuation(data: Mapping, ctx: _Ctx) -> Mapping:
    cont = data.get("continuation") or {}
    if not isinstance(cont, Mapping):
        raise ctx.error(("continuation",), "must be a mapping with key omega_s: [low, high]; "
                        f"got {_type_name(cont)}")
    for key in cont:
        if key not in CONTINUATION_KEYS:
            raise ctx.error(("continuation", _key_text(key)),
                            "unknown key; valid keys: " + ", ".join(CONTINUATION_KEYS)
                            + ", or one continuable model key with [low, high] and a fixed "
                            "omega_s (" + _continuable_text() + ")")
    return cont


def _physical_keys_text() -> str:
    from conductor_cli.model.physical_axis import physical_axis_keys_text

    return physical_axis_keys_text()


def _continuable_text() -> str:
    from conductor_cli.model.complex_step import continuable_keys_text
    from conductor_cli.model.physical_axis import physical_axis_keys_text

    return continuable_keys_text() + "; with a conductor block: " + physical_axis_keys_text()


def _key_bounds(bounds: Any, base: ModelParams, key: str, lens, path: tuple,
                ctx: _Ctx) -> tuple[float, float]:
    """``[low, high]`` of a continuation/map key: two finite numbers, low < high, each a valid
    value of ``key`` (through the physical ``lens`` when given)."""
    values = [_number(v) for v in bounds] if isinstance(bounds, list) else []
    if len(values) != 2 or None in values or not values[0] < values[1]:
        raise ctx.error(path, "must be [low, high], two finite numbers with low < high; got "
                        + _type_name(bounds)[:200])
    for i, v in enumerate(values):
        try:
            base.with_values({key: v}) if lens is None else lens.params_at(base, v)
        except ParameterError as err:
            raise ctx.error(path + (i,), err.detail) from None
    return float(values[0]), float(values[1])


def _parse_axis(data: Mapping, base: ModelParams, phys: _Physical, sweep: Mapping,
                ctx: _Ctx) -> tuple[str, float, tuple[float, float]] | None:
    """Continuation in a model key: ``continuation: {KEY: [low, high], omega_s: VALUE}`` ->
    (key, fixed omega_s, (low, high)); None for the omega_s continuation."""
    from conductor_cli.model.complex_step import check_continuable

    cont = data.get("continuation") or {}
    if not isinstance(cont, Mapping):
        return None
    keys = [k for k in cont if k not in CONTINUATION_KEYS]
    if not keys:
        return None
    key = keys[0]
    path = ("continuation", _key_text(key))
    lens = None
    if is_physical_key(key):
        lens = _physical_lens(key, base, phys, sweep, path, ctx)
    else:
        try:
            key = check_continuable(base, key)
        except ParameterError as err:
            _parse_continuation(data, ctx)  # an unknown key: the message lists the valid ones
            raise ctx.error(path, err.detail) from None
    if len(keys) > 1:
        raise ctx.error(("continuation", _key_text(keys[1])), "one continuation parameter "
                        f"at a time; {key} is already given")
    for other in ("wind_speed", "start_omega_s", "start_wind_speed"):
        if other in cont or (other == "wind_speed" and phys.omega_s_range is not None):
            raise ctx.error(("continuation", other), f"not with a continuation in {key} (at "
                            "a fixed omega_s)")
    if key in sweep:
        raise ctx.error(path, f"{key} is swept; a key is either swept or continued")
    if key in phys.keys:
        raise ctx.error(path, f"set physically by {phys.keys[key]}; continue the physical "
                        "key itself (" + _physical_keys_text() + ") or the nondimensional "
                        "key in a study without it")
    ws = _number(cont.get("omega_s"))
    if ws is None or not OMEGA_S_LIMITS[0] <= ws <= OMEGA_S_LIMITS[1]:
        raise ctx.error(("continuation", "omega_s"), f"with a continuation in {key}, the "
                        f"fixed shedding frequency: one number in [{OMEGA_S_LIMITS[0]:g}, "
                        f"{OMEGA_S_LIMITS[1]:g}]; got {_type_name(cont.get('omega_s'))}"[:300])
    bounds = _key_bounds(cont[keys[0]], base, key, lens, path, ctx)
    return key, float(ws), bounds, lens


def _physical_lens(key: str, base: ModelParams, phys: _Physical, sweep: Mapping, path: tuple,
                   ctx: _Ctx, continuable: bool = True):
    """The lens (model/physical_axis.py) of a physical axis/map/optimise key: the study needs
    a conductor block, and the model keys the physical key sets are not swept.
    ``continuable``: the key is continued (complex-step derivatives in it); False for an
    optimised key of an envelope objective, which only sets values."""
    from conductor_cli.model.complex_step import check_continuable
    from conductor_cli.model.physical_axis import lens_from_conductor, physical_axis_keys_text

    if phys.input.conductor is None:
        raise ctx.error(path, "a physical key needs a conductor: block; physical keys: "
                        + physical_axis_keys_text())
    try:
        lens = lens_from_conductor(key, phys.input.conductor, base.n_dampers,
                                   phys.input.wind, phys.lift_speed,
                                   phys.wind_speed_range is not None)
        if continuable:
            check_continuable(base, lens.model_keys[0])
    except ParameterError as err:
        raise ctx.error(path, err.detail) from None
    for model_key in lens.model_keys:
        if model_key in sweep or model_key.split(".")[-1] in sweep:
            raise ctx.error(path, f"sets {model_key}, which is swept; a key is either swept "
                            "or continued")
    return lens


def _parse_omega_s(data: Mapping, phys: _Physical, ctx: _Ctx) -> tuple[float, float]:
    cont = _parse_continuation(data, ctx)
    if phys.omega_s_range is not None:
        return check_omega_s_range(list(phys.omega_s_range), ctx, ("continuation",
                                                                   "wind_speed"))
    omega_s = cont.get("omega_s", list(DEFAULT_OMEGA_S))
    return check_omega_s_range(omega_s, ctx, ("continuation", "omega_s"))


def _parse_starts(data: Mapping, omega_s_range: tuple[float, float],
                  ctx: _Ctx) -> tuple[float, ...]:
    cont = data.get("continuation") or {}
    if "start_omega_s" not in cont:
        return ()
    raw = cont["start_omega_s"]
    path = ("continuation", "start_omega_s")
    if not isinstance(raw, list) or not raw or len(raw) > 100:
        raise ctx.error(path, "must be a non-empty list (at most 100) of shedding frequencies "
                        f"in the omega_s range, e.g. [350]; got {_type_name(raw)}")
    for k, v in enumerate(raw):
        x = _number(v)
        if x is None or not omega_s_range[0] <= x <= omega_s_range[1]:
            raise ctx.error(path + (k,), "must be a number within the omega_s range "
                            f"[{omega_s_range[0]:g}, {omega_s_range[1]:g}]; got "
                            + _type_name(v))
    return tuple(float(v) for v in raw)


def _parse_wind_starts(data: Mapping, phys: _Physical, omega_s_range: tuple[float, float],
                       ctx: _Ctx) -> tuple[float, ...]:
    """``continuation.start_wind_speed`` [m/s]: time-integration starts given as wind speeds
    (a physical study only), converted to omega_s = 2 pi St V t_s / D; each must lie in the
    continuation range (checked in m/s, the unit the user wrote)."""
    from conductor_cli.model.physical import omega_s_from_speed, speed_from_omega_s

    cont = data.get("continuation") or {}
    if "start_wind_speed" not in cont:
        return ()
    path = ("continuation", "start_wind_speed")
    if "start_omega_s" in cont:
        raise ctx.error(path, "give time-integration starts either as start_omega_s or as "
                        "start_wind_speed, not both")
    conductor = phys.input.conductor
    if conductor is None:
        raise ctx.error(path, "wind-speed starts convert with the conductor's D and t_s: add "
                        "a conductor: block (or give start_omega_s)")
    strouhal = phys.input.wind.strouhal
    vlo, vhi = (float(speed_from_omega_s(w, conductor, strouhal)) for w in omega_s_range)
    raw = cont["start_wind_speed"]
    if not isinstance(raw, list) or not raw or len(raw) > 100:
        raise ctx.error(path, "must be a non-empty list (at most 100) of wind speeds in m/s "
                        f"within the continuation range, e.g. [{vlo:.3g}]; got "
                        + _type_name(raw))
    starts = []
    for k, v in enumerate(raw):
        x = _number(v)
        if x is None or not vlo * (1 - 1e-12) <= x <= vhi * (1 + 1e-12):
            raise ctx.error(path + (k,), "must be a wind speed in m/s within the "
                            f"continuation range [{vlo:.6g}, {vhi:.6g}]; got " + _type_name(v))
        ws = omega_s_from_speed(float(x), conductor, strouhal)
        starts.append(min(max(ws, omega_s_range[0]), omega_s_range[1]))
    return tuple(starts)


def _parse_plot(data: Mapping, phys: _Physical, ctx: _Ctx,
                axis: str | None = None) -> tuple[str, str]:
    plot = data.get("plot") or {}
    if not isinstance(plot, Mapping):
        raise ctx.error(("plot",), f"must be a mapping with key x; got {_type_name(plot)}")
    for key in plot:
        if key not in PLOT_KEYS:
            raise ctx.error(("plot", _key_text(key)), "unknown key; valid keys: "
                            + ", ".join(PLOT_KEYS))
    plot_x = plot.get("x", "omega" if axis is None else axis)
    if axis is not None and plot_x not in (axis, "omega", "frequency_hz"):
        raise ctx.error(("plot", "x"), f"with a continuation in {axis}: one of {axis}, omega, "
                        "frequency_hz; got " + _type_name(plot_x))
    if plot_x not in PLOT_X and plot_x != axis:
        raise ctx.error(("plot", "x"), f"must be one of {', '.join(PLOT_X)}; got "
                        + _type_name(plot_x))
    plot_y = plot.get("y", "amplitude")
    if plot_y not in PLOT_Y:
        raise ctx.error(("plot", "y"), f"must be one of {', '.join(PLOT_Y)}; got "
                        + _type_name(plot_y))
    for axis, value in (("x", plot_x), ("y", plot_y)):
        if value in PHYSICAL_PLOT_AXES and phys.input.conductor is None:
            raise ctx.error(("plot", axis), f"{value} needs physical input: add a conductor: "
                            "block (docs/engineering.md)")
    return plot_x, plot_y


def _parse_solver(data: Mapping, ctx: _Ctx) -> SolverSettings:
    solver_raw = data.get("solver") or {}
    if not isinstance(solver_raw, Mapping):
        raise ctx.error(("solver",), "must be a mapping of solver keys ("
                        + ", ".join(SOLVER_KEYS) + f"); got {_type_name(solver_raw)}")
    for key in solver_raw:
        if key not in SOLVER_KEYS:
            raise ctx.error(("solver", _key_text(key)),
                            "unknown solver key; valid keys: " + ", ".join(SOLVER_KEYS))
    try:
        return SolverSettings.from_dict(dict(solver_raw))
    except ParameterError as err:
        raise ctx.error(("solver", err.field), err.detail) from None


def _check_stiffness(points: tuple[SweepPoint, ...], omega_s_range: tuple[float, float],
                     sweep: Mapping[str, list[Any]], ctx: _Ctx) -> None:
    """Every damper's sqrt(k/alpha_2) within MAX_STIFFNESS_RATIO times the top of the range."""
    limit = MAX_STIFFNESS_RATIO * omega_s_range[1]
    for point in points:
        for p, d in enumerate(point.params.dampers, start=1):
            if d.frequency > limit:
                swept = [k for k in sweep if k.split(".")[-1] in ("alpha_2", "k")]
                path = ("sweep", swept[0]) if swept else ("model", "alpha_2")
                raise ctx.error(path, f"damper {p} has natural frequency sqrt(k/alpha_2) = "
                                f"{d.frequency:.3g}, over {MAX_STIFFNESS_RATIO:g} times the "
                                f"top of the omega_s range ({omega_s_range[1]:g}): a model too "
                                "stiff to integrate; raise alpha_2 or lower k")


def _check_problem_size(points: tuple[SweepPoint, ...], solver: SolverSettings,
                        ctx: _Ctx) -> None:
    """Harmonic-balance size n_states*(2H+1) of every point within MAX_HB_UNKNOWNS."""
    worst = max(points, key=lambda p: p.params.n_states)
    unknowns = worst.params.n_states * (2 * solver.harmonics + 1)
    if unknowns > MAX_HB_UNKNOWNS:
        raise ctx.error(("solver", "harmonics"), f"the harmonic balance of "
                        f"{worst.params.n_states} states with {solver.harmonics} harmonics has "
                        f"{unknowns} unknowns; the limit is {MAX_HB_UNKNOWNS} (fewer "
                        "harmonics or beam_modes)")


# -- physical input (conductor:, wind:, continuation.wind_speed) ------------------------------
@dataclass
class _Physical:
    """The physical blocks of a study merged into its model mapping."""

    input: PhysicalInput
    model: dict[str, Any]
    keys: dict[str, str]
    omega_s_range: tuple[float, float] | None = None
    wind_speed_range: tuple[float, float] | None = None
    lift_reference_omega_s: float | None = None
    # the speed [m/s] at which f_L applies when the lift is set physically, else None
    lift_speed: float | None = None

    def param_path(self, ctx: _Ctx, field_name: str, model_given: Mapping) -> tuple:
        if field_name in self.keys:
            return _field_path(self.keys[field_name].split(", ")[0])
        return ctx.param_path(("model",), field_name, model_given)


def _check_ebm_block(data: Mapping, ctx: _Ctx) -> None:
    """The optional ebm: block (conductor_cli/study/ebm_report.py); it needs a conductor."""
    if "ebm" not in data:
        return
    if "conductor" not in data:
        raise ctx.error(("ebm",), "the energy balance needs physical input: add a conductor: "
                        "block (docs/ebm.md)")
    from conductor_cli.study.ebm_report import parse_ebm_block

    try:
        parse_ebm_block(data["ebm"])
    except ParameterError as err:
        raise ctx.error(_field_path(err.field), err.detail) from None


def _parse_envelope_block(data: Mapping, ctx: _Ctx):
    """The optional envelope: block (conductor_cli/study/envelope.py); it needs a conductor
    and excludes continuation.wind_speed / omega_s (its band is the wind-speed range)."""
    if "envelope" not in data:
        return None
    if "conductor" not in data:
        raise ctx.error(("envelope",), "the envelope needs physical input: add a conductor: "
                        "block (docs/engineering.md)")
    cont = data.get("continuation")
    if isinstance(cont, Mapping) and cont:
        key = _key_text(next(iter(cont)))
        raise ctx.error(("continuation", key), "an envelope study gives its band as "
                        "envelope.wind_speed and chooses each mode's range and starts; "
                        "remove the continuation block")
    from conductor_cli.study.envelope import parse_envelope_block

    try:
        return parse_envelope_block(data["envelope"], data.get("ebm"))
    except ParameterError as err:
        raise ctx.error(_field_path(err.field), err.detail) from None


def _field_path(dotted: str) -> tuple:
    """'conductor.dampers.2.x_s' -> ('conductor', 'dampers', 1, 'x_s') (a YAML path)."""
    parts: list[Any] = []
    for part in dotted.split("."):
        parts.append(int(part) - 1 if part.isascii() and part.isdigit() and parts
                     and parts[-1] == "dampers"
                     else part)
    return tuple(parts)


def _both(key_path: tuple, source: str) -> str:
    return (f"given both nondimensionally ({_dotted(key_path)}) and physically ({source}); "
            "give each quantity once")


def _check_speed_range(value: Any, ctx: _Ctx, path: tuple) -> tuple[float, float]:
    if (not isinstance(value, list) or len(value) != 2
            or not all(_is_number(v) for v in value)):
        raise ctx.error(path, "must be a list of two wind speeds [low, high] in m/s, e.g. "
                        f"[1, 7]; got {_type_name(value)}")
    low, high = float(value[0]), float(value[1])
    if not (math.isfinite(low) and math.isfinite(high)) or not 0 < low < high:
        raise ctx.error(path, f"must satisfy 0 < low < high (m/s); got [{format_value(low)}, "
                        f"{format_value(high)}]")
    return (low, high)


def _physical_input(data: Mapping, model: dict[str, Any], ctx: _Ctx) -> _Physical:
    """Parse the conductor/wind blocks, convert them to groups and merge them into ``model``.

    A quantity given both physically and nondimensionally is an error naming both fields.
    """
    from conductor_cli.model.physical import (
        DEFAULT_WAKE_SOURCE,
        global_groups,
        omega_s_from_speed,
    )

    cont = data.get("continuation") or {}
    cont = cont if isinstance(cont, Mapping) else {}
    if "conductor" not in data and "wind" not in data:
        if "wind_speed" in cont:
            raise ctx.error(("continuation", "wind_speed"), "a wind-speed continuation needs "
                            "physical input: add a conductor: block (docs/engineering.md)")
        if isinstance(model.get("self_damping"), str):
            raise ctx.error(("model", "self_damping"), "a self-damping law by name converts "
                            "with the conductor's L, EI, m, EA and T: add a conductor: block, "
                            "or give the mapping {coefficient, exponent_y, exponent_f}")
        return _Physical(input=PhysicalInput(), model=model, keys={})
    phys = _parse_physical_blocks(data, ctx)
    wind_range, ref_speed, lift_source = _wind_range(_envelope_band(data, cont), phys, ctx)
    keys: dict[str, str] = {}
    merged = dict(model)
    if isinstance(model.get("self_damping"), str):
        merged["self_damping"] = _self_damping_from_law(model["self_damping"], phys, ctx)
        keys["self_damping"] = (f"model.self_damping, law {model['self_damping']} with the "
                                "conductor's L, EI, m, EA, T")
    for key, (value, source) in global_groups(phys, ref_speed).items():
        source = lift_source if key == "f_L" else source
        if source == DEFAULT_WAKE_SOURCE:  # a default of the calibrated wake: the model
            if key not in model:  # block, a sweep or --set replaces it
                merged[key] = value
            continue
        if key in model:
            raise ctx.error(("model", key), _both(("model", key), source))
        merged[key] = value
        keys[key] = source
    _merge_physical_dampers(phys, model, merged, keys, ctx)
    omega_range = lift_ref = None
    if wind_range is not None:
        c, st = phys.conductor, phys.wind.strouhal
        omega_range = (omega_s_from_speed(wind_range[0], c, st),
                       omega_s_from_speed(wind_range[1], c, st))
        lift_ref = omega_s_from_speed(ref_speed, c, st)
    return _Physical(input=phys, model=merged, keys=keys, omega_s_range=omega_range,
                     wind_speed_range=wind_range, lift_reference_omega_s=lift_ref,
                     lift_speed=ref_speed if "f_L" in keys else None)


def _self_damping_from_law(name: str, phys: PhysicalInput, ctx: _Ctx):
    """The model's self-damping term of the power law ``name`` of model/self_damping.py
    (P/L = k y^l f^m / T^n, k by the Lilien rule) for the study's conductor."""
    from conductor_cli.model.self_damping import (
        POWER_LAW_EXPONENTS,
        SelfDampingLaw,
        law_for_conductor,
    )
    from conductor_cli.model.self_damping_term import SelfDampingTerm

    path = ("model", "self_damping")
    try:
        law = law_for_conductor(name, phys.conductor, field="model.self_damping")
    except ParameterError as err:
        raise ctx.error(path, err.detail) from None
    if not isinstance(law, SelfDampingLaw):
        raise ctx.error(path, f"{name} is not a power law P/L = k y^l f^m / T^n; name a power "
                        "law (" + ", ".join(POWER_LAW_EXPONENTS) + ") or give the mapping "
                        "{coefficient, exponent_y, exponent_f}")
    c = phys.conductor
    try:
        return SelfDampingTerm.from_law(law, L=c.L, EI=c.EI, mass=c.m, EA=c.EA, T=c.T)
    except ParameterError as err:
        raise ctx.error(path, err.detail) from None


def _parse_physical_blocks(data: Mapping, ctx: _Ctx) -> PhysicalInput:
    from conductor_cli.model.physical import parse_physical

    for block in ("conductor", "wind"):
        if block in data and not isinstance(data[block], Mapping):
            raise ctx.error((block,), f"must be a mapping; got {_type_name(data[block])}")
    try:
        phys = parse_physical(data.get("conductor"), data.get("wind"))
    except ParameterError as err:
        raise ctx.error(_field_path(err.field), err.detail) from None
    if phys.conductor is None:
        raise ctx.error(("wind",), "the wind block converts with the conductor's D, L and "
                        "EI: add a conductor: block")
    return phys


def _wind_range(cont: Mapping, phys: PhysicalInput,
                ctx: _Ctx) -> tuple[tuple[float, float] | None, float | None, str]:
    """(wind-speed range or None, reference speed of the lift law, where it comes from).
    An envelope study's range is its band, envelope.wind_speed (``cont`` is then the
    envelope block: _envelope_band)."""
    ref_speed = phys.wind.speed
    if "wind_speed" not in cont:
        return None, ref_speed, "wind.speed"
    block = "envelope" if cont.get(_ENVELOPE_BAND) else "continuation"
    if "omega_s" in cont:
        raise ctx.error(("continuation", "wind_speed"), "give the continuation range "
                        "either as omega_s or as wind_speed, not both")
    wind_range = _check_speed_range(cont["wind_speed"], ctx, (block, "wind_speed"))
    if ref_speed is None:
        return wind_range, wind_range[0], f"{block}.wind_speed"
    return wind_range, ref_speed, "wind.speed"


#: marks the envelope band passed to _wind_range in place of the continuation block
_ENVELOPE_BAND = object()


def _envelope_band(data: Mapping, cont: Mapping) -> Mapping:
    """The continuation block, or for an envelope study (no continuation range) its band."""
    env = data.get("envelope")
    if isinstance(env, Mapping) and "wind_speed" in env and not (
            "wind_speed" in cont or "omega_s" in cont):
        return {"wind_speed": env["wind_speed"], _ENVELOPE_BAND: True}
    return cont


def _merge_physical_dampers(phys: PhysicalInput, model: Mapping, merged: dict[str, Any],
                            keys: dict[str, str], ctx: _Ctx) -> None:
    """Put the groups of conductor.dampers into ``merged`` (and their sources into ``keys``)."""
    from conductor_cli.model.physical import physical_damper_groups

    phys_dampers = physical_damper_groups(phys)
    if not phys_dampers:
        return
    model_dampers = model.get("dampers")
    if model_dampers is not None and len(model_dampers) != len(phys_dampers):
        raise ctx.error(("model", "dampers"), f"has {len(model_dampers)} damper(s) but "
                        f"conductor.dampers has {len(phys_dampers)}; give the same number "
                        "(damper P of each list is the same damper)")
    dampers = []
    for p, g in enumerate(phys_dampers):
        entry = dict(model_dampers[p]) if model_dampers is not None else {}
        for key, (value, source) in g.items():
            if key in model:
                raise ctx.error(("model", key), _both(("model", key), source))
            if key in entry:
                raise ctx.error(("model", "dampers", p, key),
                                _both(("model", "dampers", p, key), source))
            entry[key] = value
            keys[f"dampers.{p + 1}.{key}"] = source
            keys.setdefault(key, source)  # a flat key would apply to this damper too
        dampers.append(entry)
    if len(phys_dampers) == 1 and model_dampers is None:
        for key, value in dampers[0].items():
            merged.setdefault(key, value)
    else:
        merged["dampers"] = dampers


def key_example(key: str) -> str:
    return "1, 2" if key in ("beam_modes", "lock_in_mode") else "0.05, 0.10"


def check_omega_s_range(value: Any, ctx: _Ctx | None = None,
                        path: tuple = ("continuation", "omega_s")) -> tuple[float, float]:
    """[low, high] with OMEGA_S_LIMITS[0] <= low < high <= OMEGA_S_LIMITS[1] and a relative
    width of at least MIN_RELATIVE_RANGE."""
    ctx = ctx or _Ctx(None, {})
    if not isinstance(value, list) or len(value) != 2:
        raise ctx.error(path, "must be a list of two numbers [low, high], e.g. [300, 450]; got "
                        + _type_name(value))
    low, high = _number(value[0]), _number(value[1])
    if low is None or high is None:
        raise ctx.error(path, "must be two finite numbers [low, high], e.g. [300, 450]; got "
                        + _type_name(value))
    if not 0 < low < high:
        raise ctx.error(path, f"must satisfy 0 < low < high; got [{format_value(low)}, "
                        f"{format_value(high)}]")
    lo_lim, hi_lim = OMEGA_S_LIMITS
    if low < lo_lim or high > hi_lim:
        raise ctx.error(path, f"must lie within [{lo_lim:g}, {hi_lim:g}] (nondimensional "
                        f"shedding frequency); got [{format_value(low)}, {format_value(high)}]")
    if (high - low) < MIN_RELATIVE_RANGE * high:
        raise ctx.error(path, f"a range narrower than {MIN_RELATIVE_RANGE:g} of omega_s; got "
                        f"[{format_value(low)}, {format_value(high)}]")
    return (low, high)


def resolve_points(base: ModelParams, sweep: Mapping[str, list[Any]],
                   ctx: _Ctx | None = None) -> tuple[SweepPoint, ...]:
    """Cartesian product of the sweep, each point constructed (and so validated), each label
    a file name of at most MAX_NAME_BYTES bytes."""
    ctx = ctx or _Ctx(None, {})
    keys = list(sweep)
    # check each value on its own first so the error points at the offending list entry
    for key in keys:
        for i, v in enumerate(sweep[key]):
            try:
                base.with_values({key: v})
            except ParameterError as err:
                raise ctx.error(("sweep", key, i), err.detail) from None
    points = []
    for n, combo in enumerate(itertools.product(*(sweep[k] for k in keys))):
        values = dict(zip(keys, combo, strict=True))
        try:
            params = base.with_values(values) if values else base
        except ParameterError as err:
            where = ", ".join(f"{k}={format_value(v)}" for k, v in values.items())
            raise ctx.error(("sweep",), f"sweep point {where}: {err}") from None
        point = SweepPoint(index=n, values=values, params=params)
        if len(point.label.encode("utf-8")) > MAX_NAME_BYTES:
            raise ctx.error(("sweep",), f"the file name of sweep point {n + 1} "
                            f"({point.label[:40]}...) has {len(point.label.encode())} bytes; at "
                            f"most {MAX_NAME_BYTES}: sweep fewer keys or shorter values")
        points.append(point)
    return tuple(points)


def load_study(path: str | Path) -> Study:
    """Read and validate a study file (raises UserInputError with file/field/line)."""
    data, lines = read_yaml(path)
    return parse_study(data, file=str(path), lines=lines, default_name=Path(path).stem)


def load_model_params(path: str | Path) -> ModelParams:
    """The model parameters of a study file (its ``model:`` block; defaults for the rest).

    The whole file is validated as a study, so errors carry file, field and line.
    """
    return load_study(path).base_params


def parse_set_option(item: str) -> tuple[str, Any]:
    """Parse one ``--set key=value`` (value read as YAML: numbers, lists)."""
    if "=" not in item:
        raise UserInputError(f"expected key=value, got {item!r}", field="--set")
    key, _, raw = item.partition("=")
    key = key.strip()
    if key.startswith("model."):
        key = key[len("model."):]
    try:
        value = read_value(raw) if raw.strip() else None
    except (UserInputError, ValueError):
        raise UserInputError(f"cannot read value {raw[:60]!r}", field=f"--set {key}") from None
    return key, value


def apply_overrides(study: Study, overrides: list[str]) -> Study:
    """A copy of ``study`` with ``--set`` overrides applied to the model (or solver/continuation).

    Keys: any model key, ``dampers.P.key``, ``solver.KEY``, ``continuation.omega_s``. The
    overridden model keys become the point's values (the columns in front of the CSV).
    The sweep of the study is dropped: the result has exactly one point.
    """
    values: dict[str, Any] = {}
    solver = study.solver.to_dict()
    omega_s_range = study.omega_s_range
    params = study.base_params
    for item in overrides:
        key, value = parse_set_option(item)
        fld = f"--set {key}"
        if key.startswith("solver."):
            solver[_solver_override(key[len("solver."):], fld)] = value
        elif key == "continuation.omega_s":
            if study.wind_speed_range is not None:
                raise UserInputError("this study continues in wind speed (continuation."
                                     "wind_speed); change the range in the study file",
                                     field=fld)
            if study.axis != "omega_s":
                raise UserInputError(f"this study continues in {study.axis} at a fixed "
                                     "omega_s; change the continuation block in the study "
                                     "file", field=fld)
            omega_s_range = check_omega_s_range(value, _Ctx(None, {}), (fld,))
        else:
            params = _model_override(study, params, key, value, fld)
            values[key] = value
    try:
        settings = SolverSettings.from_dict(solver)
    except ParameterError as err:
        raise UserInputError(err.detail, field=f"--set solver.{err.field}") from None
    point = SweepPoint(index=0, values=values, params=params)
    if len(point.label.encode("utf-8")) > MAX_NAME_BYTES:
        raise UserInputError(f"the point's file name has {len(point.label.encode())} bytes; at "
                             f"most {MAX_NAME_BYTES}", field="--set")
    ctx = _Ctx(None, {})
    _check_problem_size((point,), settings, ctx)
    return replace(study, sweep={k: [v] for k, v in values.items()},
                   omega_s_range=omega_s_range, solver=settings, points=(point,))


def _solver_override(key: str, fld: str) -> str:
    if key not in SOLVER_KEYS:
        raise UserInputError("unknown solver key; valid keys: " + ", ".join(SOLVER_KEYS),
                             field=fld)
    return key


def _model_override(study: Study, params: ModelParams, key: str, value: Any,
                    fld: str) -> ModelParams:
    """``params`` with one ``--set`` model key changed (the lens checks key and value)."""
    if key in study.physical_keys:
        raise UserInputError(f"set physically by {study.physical_keys[key]}; a quantity "
                             "is given either physically or nondimensionally, not both",
                             field=fld)
    try:
        parse_key(key)
    except ParameterError:
        valid = [k for k in MODEL_KEYS if k != "dampers"] + ["dampers.P.key", "solver.KEY",
                                                             "continuation.omega_s"]
        raise UserInputError("unknown key; valid keys: " + ", ".join(valid), field=fld) \
            from None
    if not _is_number(value):
        raise UserInputError(f"must be a number (finite); got {_type_name(value)}", field=fld)
    try:
        return params.with_values({key: value})
    except ParameterError as err:
        raise UserInputError(err.detail, field=fld) from None


__all__ = [
    "PLOT_X",
    "STUDY_KEYS",
    "Study",
    "SweepPoint",
    "apply_overrides",
    "format_value",
    "load_model_params",
    "load_study",
    "parse_study",
    "point_label",
    "read_yaml",
]
