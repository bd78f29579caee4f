"""One continuation job: everything that determines its result, in one frozen object.

A :class:`Case` is built by the study layer (one per sweep point), hashed for the result
cache, sent unchanged to the worker (as :meth:`Case.to_dict` across the process boundary) and
used as it is by ``compute_families``, ``conductor check``, ``conductor simulate`` and the
validation checks, so that every command computes the model the sweep computed (including the
lift law, :attr:`ModelParams.lift_reference_omega_s`).
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

from conductor_cli.engine.settings import SolverSettings
from conductor_cli.model.params import ModelParams, ParameterError
from conductor_cli.model.physical_axis import PhysicalLens


@dataclass(frozen=True)
class Case:
    """What one job computes.

    params         model parameters (nondimensional groups and the lift law)
    omega_s_range  (low, high) of the continuation parameter omega_s (nondimensional)
    settings       solver settings
    start_omega_s  omega_s values at which a family is also started from time integration
    axis           the continuation parameter: 'omega_s' (default), or a continuable model
                   key (model/complex_step.py) continued over ``omega_s_range`` (then the
                   range of that key) at the fixed shedding frequency ``omega_s``
    omega_s        the fixed omega_s of a parameter axis (None for the omega_s axis)
    switch_branches  start and trace the other branch at every branch point and the
                   period-2 orbit at every period doubling (engine/branch_switching.py)
    lens           a physical axis (model/physical_axis.py): ``axis`` is then the physical
                   key (``conductor.T``, ...) and ``omega_s_range`` its range in its units
    orbit_window   re-centre the mode window (``params.beam_modes``) on the lock-in orbit's
                   frequency before the search (engine/orbit_window.py; envelope jobs)
    """

    params: ModelParams = field(default_factory=ModelParams)
    omega_s_range: tuple[float, float] = (300.0, 450.0)
    settings: SolverSettings = field(default_factory=SolverSettings)
    start_omega_s: tuple[float, ...] = ()
    axis: str = "omega_s"
    omega_s: float | None = None
    switch_branches: bool = False
    lens: PhysicalLens | None = None
    orbit_window: bool = False

    def __post_init__(self):
        if not isinstance(self.params, ModelParams):
            raise ParameterError("params", "must be ModelParams")
        if not isinstance(self.settings, SolverSettings):
            raise ParameterError("settings", "must be SolverSettings")
        try:
            lo, hi = (float(v) for v in self.omega_s_range)
        except (TypeError, ValueError):
            raise ParameterError("omega_s_range", "must be two numbers (low, high)") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ParameterError("omega_s_range", f"must be finite with low < high, got "
                                 f"({lo!r}, {hi!r})")
        object.__setattr__(self, "omega_s_range", (lo, hi))
        starts = tuple(float(v) for v in self.start_omega_s)
        if not all(math.isfinite(v) and v > 0 for v in starts):
            raise ParameterError("start_omega_s", "must be finite positive numbers")
        object.__setattr__(self, "start_omega_s", starts)
        if not isinstance(self.switch_branches, bool):
            raise ParameterError("switch_branches", "must be true or false")
        if not isinstance(self.orbit_window, bool):
            raise ParameterError("orbit_window", "must be true or false")
        if self.orbit_window and self.axis != "omega_s":
            raise ParameterError("orbit_window", "a window following the orbit is for the "
                                 "omega_s axis")
        self._check_axis()

    def _check_axis(self) -> None:
        """A parameter axis: a continuable key, a fixed positive omega_s, a range of valid
        values, no time-integration starts, not the structured solver."""
        if self.axis == "omega_s":
            if self.omega_s is not None:
                raise ParameterError("omega_s", "a fixed omega_s needs a parameter axis")
            return
        from conductor_cli.model.complex_step import check_continuable

        if self.lens is not None:
            if not isinstance(self.lens, PhysicalLens) or self.lens.key != self.axis:
                raise ParameterError("lens", f"must be the PhysicalLens of axis {self.axis!r}")
            check_continuable(self.params, self.lens.model_keys[0])
        else:
            object.__setattr__(self, "axis", check_continuable(self.params, self.axis))
        ws = self.omega_s
        if isinstance(ws, bool) or not isinstance(ws, (int, float)) or not (
                math.isfinite(ws) and ws > 0):
            raise ParameterError("omega_s", f"a parameter axis needs a fixed omega_s > 0, got "
                                 f"{ws!r}")
        object.__setattr__(self, "omega_s", float(ws))
        for v in self.omega_s_range:
            self.params_at(v)
        if self.start_omega_s:
            raise ParameterError("start_omega_s", "time-integration starts are for the "
                                 "omega_s axis")
        if self.settings.linear_solver == "structured":
            raise ParameterError("linear_solver", "a parameter axis uses the dense solver; "
                                 "use auto or dense")

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-serialisable data; :meth:`from_dict` inverts it exactly."""
        out: dict[str, Any] = {
            "model": self.params.to_dict(),
            "omega_s": [self.omega_s_range[0], self.omega_s_range[1]],
            "solver": self.settings.to_dict(),
        }
        if self.start_omega_s:
            out["start_omega_s"] = list(self.start_omega_s)
        if self.axis != "omega_s":  # absent for the omega_s axis: those hashes are unchanged
            out["axis"] = self.axis
            out["fixed_omega_s"] = self.omega_s
        if self.lens is not None:
            out["lens"] = asdict(self.lens)
        if self.switch_branches:  # only when set: the digests of other jobs stay as they were
            out["switch_branches"] = True
        if self.orbit_window:  # likewise
            out["orbit_window"] = True
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Case:
        return cls(params=ModelParams.from_dict(data["model"]),
                   omega_s_range=tuple(data["omega_s"]),
                   settings=SolverSettings.from_dict(data["solver"]),
                   start_omega_s=tuple(data.get("start_omega_s", ())),
                   axis=data.get("axis", "omega_s"), omega_s=data.get("fixed_omega_s"),
                   switch_branches=bool(data.get("switch_branches", False)),
                   lens=PhysicalLens(**data["lens"]) if "lens" in data else None,
                   orbit_window=bool(data.get("orbit_window", False)))

    def digest(self) -> str:
        """A stable hash of :meth:`to_dict` (16 hex digits)."""
        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"), default=str)
        return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]

    def with_params(self, params: ModelParams) -> Case:
        """The same job for other model parameters."""
        return Case(params, self.omega_s_range, self.settings, self.start_omega_s, self.axis,
                    self.omega_s, self.switch_branches, self.lens, self.orbit_window)

    def params_at(self, value: float) -> ModelParams:
        """The model parameters at the axis value ``value`` (validated)."""
        if self.lens is not None:
            return self.lens.params_at(self.params, value)
        return self.params.with_values({self.axis: value})

    def axis_value(self) -> float:
        """The value of the axis key in ``params`` (in the key's units)."""
        if self.lens is not None:
            return self.lens.value_of(self.params)
        return float(self.params.value(self.axis))
