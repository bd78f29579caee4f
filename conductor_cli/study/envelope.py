"""``conductor envelope STUDY.yaml``: every lock-in mode across a wind-speed band (issue 14).

The study block (strictly validated by :func:`parse_envelope_block`)::

    envelope:
      wind_speed: [1.0, 7.0]   # the band [m/s] (required); it is the study's wind-speed range
      mode_window: 3           # odd number of beam modes around each lock-in mode j (1..15)
      window_centre: orbit     # orbit: the window centred on the lock-in orbit's frequency
                               # (engine/orbit_window.py; it always holds j), lock_in: on j
      margin: 1.0              # lock-in range: omega_j -/+ margin x neighbour spacing
                               # (model/lock_in_modes.py), in [0.05, 3]
      grid_step: 0.002         # [m/s] spacing of the envelope.csv grid
      strain_limit: 150        # [microstrain, peak to peak] strain criterion
      weibull: {k: 2.0, c: 3.5}          # wind-speed distribution for Miner's rule, or
      hours: [[1.0, 2.0, 800], ...]      # a table of [V_low, V_high, hours per year]
      damage_limit: 1.0        # Miner damage at failure

The modes: :func:`~conductor_cli.model.lock_in_modes.select_lock_in_modes` over the band's
omega_s range (the linearised conductor with its dampers, full basis). One job per mode
through the sweep runner (:mod:`conductor_cli.study.runner`: fork pool, ``--jobs``, dask,
resume, ``--force``, progress counting modes): the base model with ``beam_modes`` the window
around j, ``lock_in_mode: j``, and the wind-speed continuation over the mode's lock-in range
(clipped to the band). The job of mode j is the job of the single-mode study with that model
block and ``continuation.wind_speed`` over that range and ``solver.step_max_outside`` at
OUTSIDE_STEP_FACTOR x ``step_max`` unless set (``tests/test_envelope.py``). Outputs:
:mod:`conductor_cli.study.envelope_output`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import pandas as pd

from conductor_cli.engine.settings import MAX_STEP
from conductor_cli.model.params import ParameterError
from conductor_cli.study.ebm_report import EbmSettings, parse_ebm_block

ENVELOPE_KEYS = ("wind_speed", "mode_window", "window_centre", "margin", "grid_step",
                 "strain_limit", "weibull", "hours", "damage_limit")
WINDOW_CENTRES = ("orbit", "lock_in")
#: the envelope jobs' solver.step_max_outside when the study does not set it: this many times
#: step_max. A branch from a Hopf point outside a mode's range is traced there at step_max
#: for hundreds of points (measured on the Aster 570 envelope: at j = 60, 335 of 363 steps
#: outside at step_max with 3 Newton iterations) that are never reported; the entry into
#: the range is located exactly either way (docs/performance.md Sec. 8f)
OUTSIDE_STEP_FACTOR = 4.0
#: mode windows: odd, at most this many modes (cost grows as the cube of the basis)
MAX_MODE_WINDOW = 15
#: rows of the envelope grid (a 1-7 m/s band at the default step has 3001)
MAX_GRID_POINTS = 100_000
DEFAULT_GRID_STEP = 0.002
#: strain criterion [microstrain, peak to peak] (docs/fatigue.md §3)
DEFAULT_STRAIN_LIMIT = 150.0
MAX_HOURS_BINS = 1000


@dataclass(frozen=True)
class EnvelopeSettings:
    """The envelope: block (module docs); ``ebm`` holds the study's ebm: laws."""

    wind_speed: tuple[float, float]
    mode_window: int = 3
    window_centre: str = "orbit"
    margin: float = 1.0
    grid_step: float = DEFAULT_GRID_STEP
    strain_limit: float = DEFAULT_STRAIN_LIMIT
    weibull: tuple[float, float] | None = None
    hours: tuple[tuple[float, float, float], ...] | None = None
    damage_limit: float = 1.0
    ebm: EbmSettings = EbmSettings()

    def __post_init__(self):
        lo, hi = self.wind_speed
        if (hi - lo) / self.grid_step + 1 > MAX_GRID_POINTS:
            raise ParameterError("envelope.grid_step", f"the band has "
                                 f"{(hi - lo) / self.grid_step + 1:.0f} grid speeds at this "
                                 f"step; at most {MAX_GRID_POINTS}")

    def grid(self) -> np.ndarray:
        """The envelope's wind speeds [m/s]: V_min + k grid_step up to V_max (included)."""
        lo, hi = self.wind_speed
        n = int(math.floor((hi - lo) / self.grid_step + 1e-9))
        v = lo + self.grid_step * np.arange(n + 1)
        return v if v[-1] >= hi - 1e-12 else np.append(v, hi)


def _positive(field: str, value: Any, upper: float = math.inf) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
            math.isfinite(value) and 0 < value <= upper):
        limit = "" if upper == math.inf else f" and at most {upper:g}"
        raise ParameterError(field, f"must be a number > 0{limit}; got {value!r}")
    return float(value)


def _band(value: Any) -> tuple[float, float]:
    if (not isinstance(value, list) or len(value) != 2 or any(
            isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)
            or not all(math.isfinite(v) for v in value) or not 0 < value[0] < value[1]):
        raise ParameterError("envelope.wind_speed", "must be [V_min, V_max] in m/s with "
                             f"0 < V_min < V_max, e.g. [1, 7]; got {value!r}")
    return float(value[0]), float(value[1])


def _window(value: Any) -> int:
    if (isinstance(value, bool) or not isinstance(value, int) or value < 1
            or value > MAX_MODE_WINDOW or value % 2 == 0):
        raise ParameterError("envelope.mode_window", f"must be an odd integer in "
                             f"1..{MAX_MODE_WINDOW} (modes around j); got {value!r}")
    return value


def _weibull(value: Any) -> tuple[float, float]:
    if not isinstance(value, Mapping) or set(value) != {"k", "c"}:
        raise ParameterError("envelope.weibull", "must be a mapping {k: shape, c: scale in "
                             f"m/s}}; got {value!r}")
    return (_positive("envelope.weibull.k", value["k"]),
            _positive("envelope.weibull.c", value["c"]))


def _hours(value: Any) -> tuple[tuple[float, float, float], ...]:
    field = "envelope.hours"
    if not isinstance(value, list) or not 1 <= len(value) <= MAX_HOURS_BINS:
        raise ParameterError(field, f"must be a list (1..{MAX_HOURS_BINS}) of [V_low, V_high, "
                             f"hours per year]; got {value!r}")
    rows = []
    for i, row in enumerate(value):
        ok = (isinstance(row, list) and len(row) == 3 and all(
            not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)
            for v in row))
        if not ok or not 0 <= row[0] < row[1] or row[2] < 0:
            raise ParameterError(f"{field}.{i + 1}", "must be [V_low, V_high, hours] with "
                                 f"0 <= V_low < V_high and hours >= 0; got {row!r}")
        if rows and row[0] < rows[-1][1]:
            raise ParameterError(f"{field}.{i + 1}", "bins must increase without overlap")
        rows.append((float(row[0]), float(row[1]), float(row[2])))
    if sum(r[2] for r in rows) > 8784.0:
        raise ParameterError(field, "the hours add up to more than a year (8784 h)")
    return tuple(rows)


def parse_envelope_block(data: Any, ebm_block: Any = None) -> EnvelopeSettings:
    """Validate an ``envelope:`` mapping (module docs); ParameterError naming the field."""
    if not isinstance(data, Mapping):
        raise ParameterError("envelope", "must be a mapping with keys "
                             + ", ".join(ENVELOPE_KEYS))
    for key in data:
        if key not in ENVELOPE_KEYS:
            raise ParameterError(f"envelope.{key}", "unknown envelope key; valid keys: "
                                 + ", ".join(ENVELOPE_KEYS))
    if "wind_speed" not in data:
        raise ParameterError("envelope.wind_speed", "missing: give the band [V_min, V_max] "
                             "in m/s")
    if "weibull" in data and "hours" in data:
        raise ParameterError("envelope.hours", "give the wind distribution either as "
                             "weibull or as hours, not both")
    out: dict[str, Any] = {"wind_speed": _band(data["wind_speed"])}
    if "mode_window" in data:
        out["mode_window"] = _window(data["mode_window"])
    if "window_centre" in data:
        if data["window_centre"] not in WINDOW_CENTRES:
            raise ParameterError("envelope.window_centre", "must be one of "
                                 f"{', '.join(WINDOW_CENTRES)}; got {data['window_centre']!r}")
        out["window_centre"] = data["window_centre"]
    if "margin" in data:
        from conductor_cli.model.lock_in_modes import MARGIN_LIMITS

        m = _positive("envelope.margin", data["margin"], MARGIN_LIMITS[1])
        if m < MARGIN_LIMITS[0]:
            raise ParameterError("envelope.margin", f"must be in [{MARGIN_LIMITS[0]:g}, "
                                 f"{MARGIN_LIMITS[1]:g}]; got {m!r}")
        out["margin"] = m
    for key, upper in (("grid_step", 1.0), ("strain_limit", 1e5), ("damage_limit", 1e3)):
        if key in data:
            out[key] = _positive(f"envelope.{key}", data[key], upper)
    if "weibull" in data:
        out["weibull"] = _weibull(data["weibull"])
    if "hours" in data:
        out["hours"] = _hours(data["hours"])
    out["ebm"] = parse_ebm_block(ebm_block)
    return EnvelopeSettings(**out)


# -- the jobs -------------------------------------------------------------------------------
def envelope_study(study):
    """(the study with one point per selected mode, the modes): point n is mode j with
    ``beam_modes`` the window around j, ``lock_in_mode`` j, its own omega_s range (the lock-in
    range clipped to the band) and CSV ``modes/<j>.csv``. ParameterError when the band's
    modes cannot be selected."""
    from conductor_cli.model.lock_in_modes import mode_window, select_lock_in_modes
    from conductor_cli.study.schema import SweepPoint

    env = study.envelope
    band = study.omega_s_range
    modes = select_lock_in_modes(study.base_params, band, env.margin)
    points = []
    for n, mode in enumerate(modes):
        params = study.base_params.with_values(beam_modes=mode_window(mode.j, env.mode_window),
                                               lock_in_mode=mode.j)
        lo, hi = max(mode.omega_s_range[0], band[0]), min(mode.omega_s_range[1], band[1])
        points.append(SweepPoint(index=n, values={"lock_in_mode": mode.j}, params=params,
                                 omega_s_range=(lo, hi), csv=f"modes/{mode.j}.csv",
                                 orbit_window=env.window_centre == "orbit"))
    solver = study.solver
    if solver.step_max_outside is None:
        solver = replace(solver, step_max_outside=min(OUTSIDE_STEP_FACTOR * solver.step_max,
                                                      MAX_STEP))
    return replace(study, sweep={"lock_in_mode": [m.j for m in modes]},
                   points=tuple(points), solver=solver), modes


class _BranchWithClamp:
    """A branch whose data carry ``clamp_amplitude``: per orbit, the largest over the dampers
    and the period of |w(xi_p, t)|, the conductor's motion at the damper clamp
    (nondimensional, like displacement_max)."""

    def __init__(self, branch, S: np.ndarray, iw, harmonics: int):
        self._branch = branch
        self._extra = _clamp_amplitudes(branch, S, iw, harmonics)

    @property
    def data(self) -> pd.DataFrame:
        df = self._branch.data.copy()
        if len(df):
            df["clamp_amplitude"] = self._extra
        return df

    def metadata(self) -> dict[str, Any]:
        return self._branch.metadata()


class _FamiliesWithClamp(list):
    """The branches of a Families result (with clamp amplitudes) and its metadata."""

    def __init__(self, families, branches):
        super().__init__(branches)
        self._families = families

    def metadata(self) -> dict[str, Any]:
        return self._families.metadata()


def _clamp_amplitudes(branch, S: np.ndarray, iw, harmonics: int) -> np.ndarray:
    from conductor_cli.engine.harmonic_balance import trig_max_abs

    K = 2 * harmonics + 1
    if not branch.points:
        return np.zeros(0)
    # every point's damper rows in one call (its cost is per call, not per row)
    rows = np.stack([S @ np.asarray(p.z[:-1]).reshape(-1, K)[iw] for p in branch.points])
    P, n = rows.shape[:2]
    return np.max(trig_max_abs(rows.reshape(P * n, K), harmonics).reshape(P, n), axis=1)


def envelope_compute(case, progress=None):
    """compute_families of one mode's Case, with the clamp motion of every orbit (the
    runner's ``compute``; module level so that process backends can pickle it)."""
    from conductor_cli.engine.families import compute_families
    from conductor_cli.model.equations import ConductorModel

    families = compute_families(case, progress=progress)
    model = ConductorModel(families.params)  # the basis traced (a window re-centred on the orbit)
    branches = [_BranchWithClamp(b, model.S, model.iw, case.settings.harmonics)
                for b in families]
    return _FamiliesWithClamp(families, branches)


def run_envelope(study, out_dir=None, *, jobs: int = 2, backend: str = "fork",
                 scheduler: str | None = None, force: bool = False, quiet: bool = False,
                 strict: bool = False, live: bool | None = None) -> int:
    """Select the modes, run one job per mode, write the envelope outputs, print the
    summary (envelope, fatigue, TB 273 screening); the exit code of the run."""
    from pathlib import Path

    from conductor_cli.study.envelope_output import summary_lines
    from conductor_cli.study.io import read_json
    from conductor_cli.study.runner import run_and_report

    mode_study, modes = envelope_study(study)
    out = Path(out_dir) if out_dir is not None else Path("results") / study.name
    if not quiet:
        js = [m.j for m in modes]
        print(f"envelope of {study.name}: {len(modes)} lock-in modes j = {js[0]}..{js[-1]} "
              f"over {study.envelope.wind_speed[0]:g}..{study.envelope.wind_speed[1]:g} m/s "
              f"(windows of {study.envelope.mode_window} modes centred on "
              f"{'the lock-in orbit' if study.envelope.window_centre == 'orbit' else 'j'})")
    code = run_and_report(mode_study, out, jobs=jobs, backend=backend, scheduler=scheduler,
                          force=force, quiet=quiet, compute=envelope_compute, strict=strict,
                          live=live)
    summary = read_json(out / "envelope.json")
    if summary and not quiet:
        for line in summary_lines(summary):
            print(line)
    if strict and (summary or {}).get("status") != "ok":
        code = max(code, 1)
    return code


#: what envelope_objective can minimise: a key of envelope.json
OBJECTIVES = {"max_microstrain_pp": "largest clamp strain over the band [microstrain p-p]",
              "max_y_mm": "largest antinode amplitude over the band [mm]",
              "damage_per_year": "Miner damage per year (needs envelope.weibull or hours)"}


@dataclass(frozen=True)
class EnvelopeObjective:
    """The value of an envelope objective, the envelope's status and its summary; for the
    largest strain, each mode's largest clamp strain over its stable orbits at the grid
    speeds (``mode_maxima``, j -> microstrain p-p: the value is their largest)."""

    value: float
    status: str
    summary: dict[str, Any]
    mode_maxima: dict[int, float] = field(default_factory=dict)


def only_modes(mode_study, modes):
    """The mode study of :func:`envelope_study` with only the modes j in ``modes`` (each
    point, and so each job, unchanged: the same hashes as in the whole study)."""
    keep = set(int(j) for j in modes)
    points = tuple(pt for pt in mode_study.points if int(pt.values["lock_in_mode"]) in keep)
    return replace(mode_study, sweep={"lock_in_mode": [pt.values["lock_in_mode"]
                                                        for pt in points]},
                   points=tuple(replace(pt, index=n) for n, pt in enumerate(points)))


def envelope_objective(study, out_dir, objective: str = "max_microstrain_pp", *,
                       jobs: int = 1, backend: str = "fork", force: bool = False,
                       modes=None) -> EnvelopeObjective:
    """Run the envelope of ``study`` (quietly, no plots, results and cache in ``out_dir``)
    and return the ``objective`` (:data:`OBJECTIVES`) with the envelope's status; value nan
    when the envelope has no such number (no stable orbit, no clamp data, no distribution).
    For ``conductor optimise``: a damper position changes the study, so each evaluation is
    its own set of jobs (its own hashes; a repeated position is a cache hit). ``modes``:
    only those lock-in modes j (of the band's selection; :func:`only_modes`), the envelope
    of a subset, whose largest strain is a lower bound of the whole band's (the largest of
    the same modes' maxima)."""
    from pathlib import Path

    from conductor_cli.study.io import read_json
    from conductor_cli.study.runner import run_study

    if objective not in OBJECTIVES:
        raise ParameterError("objective", f"unknown objective {objective!r}; valid: "
                             + ", ".join(OBJECTIVES))
    mode_study, _ = envelope_study(study)
    if modes is not None:
        mode_study = only_modes(mode_study, modes)
    if not mode_study.points:
        return EnvelopeObjective(value=math.nan, status="failed",
                                 summary={"modes": [], "reason": "no selected mode in "
                                          "the subset"})
    run_study(mode_study, out_dir, jobs=jobs, backend=backend, force=force,
              compute=envelope_compute, plot=False, warn=lambda message: None)
    summary = read_json(Path(out_dir) / "envelope.json") or {}
    maxima: dict[int, float] = {}
    if objective == "max_microstrain_pp":
        table = Path(out_dir) / "envelope.csv"
        if table.exists():
            rows = pd.read_csv(table, usecols=["mode", "microstrain_pp"]).dropna()
            maxima = {int(j): float(v) for j, v in
                      rows.groupby("mode")["microstrain_pp"].max().items()}
    if objective == "damage_per_year":
        value = (summary.get("fatigue") or {}).get("damage_per_year")
    else:
        value = (summary.get(objective) or {}).get("value")
    return EnvelopeObjective(value=float(value) if value is not None else math.nan,
                             status=str(summary.get("status", "failed")), summary=summary,
                             mode_maxima=maxima)


__all__ = [
    "ENVELOPE_KEYS",
    "OBJECTIVES",
    "EnvelopeObjective",
    "envelope_objective",
    "EnvelopeSettings",
    "only_modes",
    "envelope_compute",
    "envelope_study",
    "parse_envelope_block",
    "run_envelope",
]
