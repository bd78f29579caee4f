"""``conductor optimise``: the damper parameters (one or two keys, bounded) that minimise an
objective of the largest amplitude maximum (study/objectives.py).

The objective at p is read from ``compute_families(case.with_params(base.with_values(p)))``:
the study's one-parameter omega_s (or wind-speed) run at p, the same job a sweep point
computes. The search (docs/continuation.md, "Optimisation"):

1. **scan**: ``scan`` equispaced values per key (default 9 for one key, 5 x 5 for two),
   bounds included, so that the local search starts in the basin of the scan's best value
   (the objective can be multimodal and jump where the family structure changes);
2. **local search**: one key: scipy's bounded Brent method (``minimize_scalar``,
   ``method='bounded'``) on the scan bracket around the best scan value, ``xatol`` =
   XTOL x the range; two keys: Nelder-Mead with bounds on the unit square (each key scaled
   to its range), started at the best scan point with a simplex of one scan cell,
   ``xatol`` = XTOL; the optimum is the lowest value of all evaluations;
3. **tolerance**: the objective at the optimum +- TOLERANCE_STEP x the range of each key
   (+- POSITION_TOLERANCE_M, 10 mm, for a physical damper position ``conductor.dampers[.P].x_s``;
   within the bounds): how much it worsens, and a check that no neighbour is lower;
4. **second method** (one continuable key, objective ``peak_amplitude``): the peak curve
   (engine/codim2/peak.py, the located amplitude maximum continued in the key as an extended
   system) over the bounds, started at the optimum; its lowest point must not lie below the
   optimum by more than PEAK_CURVE_RTOL relative (``peak_curve`` in the result).

Candidate modes (the largest-strain envelope objective, docs/continuation.md
"Optimisation"): the envelope of a subset of the modes gives a lower bound of the band's
largest strain from the same mode jobs. One whole envelope at the scan's middle value picks
the candidates (its modes within CANDIDATE_MARGIN of its largest strain); steps 1-3 run on
the candidates' envelopes; the whole envelope at the optimum certifies it when its largest
strain is the candidates' (then whole(x*) = cand(x*) <= cand(x) <= whole(x) at every x
evaluated on those candidates); else its candidates join and the search is repeated
(MAX_CANDIDATE_ROUNDS, then status ``candidates_not_certified``, the whole envelope's value
and tolerance reported). Where the candidates are more than
CANDIDATE_MAX_SHARE of the modes, the whole envelopes are searched.

Discontinuities: each evaluation carries the ``signature`` of the families it came from
(number of branches, located maxima, folds). Neighbouring evaluations with different
signatures are reported as *structure changes* (where the objective may jump: a family is
born or dies, a fold pair appears, the peak moves to a range end).

Status (:class:`OptimumStatus`, most severe first): ``incomplete`` (the families at the
optimum are incomplete), ``candidates_not_certified`` (candidate modes, above: the whole
envelope at the optimum is above the candidates'), ``not_located`` (the value at the
optimum is not a located amplitude maximum), ``neighbour_lower`` (a tolerance neighbour is
lower: not a minimum),
``peak_curve_lower`` (a point of the peak curve is lower),
``structure_change`` (the family structure changes within the tolerance step: the objective
may be discontinuous at the optimum), ``at_bound`` (the optimum lies on a bound: a minimum
on the box, not a stationary point), ``ok``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from enum import StrEnum
from typing import Any

import numpy as np

from conductor_cli.engine.families import Families, ResultStatus, compute_families
from conductor_cli.study.objectives import OBJECTIVES, EvaluationContext, ObjectiveValue
from conductor_cli.study.schema import OptimiseSpec, Study

#: local search tolerance in each key, relative to its range
XTOL = 1e-3
#: the tolerance step of the report, relative to each key's range (issue 15: +-1 %)
TOLERANCE_STEP = 0.01
#: the tolerance step of a physical damper position (``conductor.dampers[.P].x_s``, in m):
#: the +-10 mm of issue 14, an installation tolerance, whatever the bounds
POSITION_TOLERANCE_M = 0.010
#: largest number of objective evaluations of the two-key local search
MAX_LOCAL_EVALUATIONS = 80
#: a value that cannot be read (no branch) enters the search as this
NO_VALUE = 1e300
#: the largest-strain envelope objective searches on candidate modes (module docs, "Candidate
#: modes"): every mode whose largest strain at a whole envelope is within this fraction of
#: that envelope's largest
CANDIDATE_MARGIN = 0.15
#: searches on candidate modes before the result says candidates_not_certified
MAX_CANDIDATE_ROUNDS = 3
#: candidate modes only when they are at most this share of the band's modes (else the
#: whole envelopes cost less than the candidates' rounds and certificates)
CANDIDATE_MAX_SHARE = 0.5
#: the peak curve's lowest point may lie below the optimum by this much (relative) before
#: the result says ``peak_curve_lower``: the optimiser's xatol (1e-3 of the range) on a
#: quadratic minimum costs ~1e-7 relative in the objective for the curves measured here
PEAK_CURVE_RTOL = 1e-6


class OptimumStatus(StrEnum):
    INCOMPLETE = "incomplete"
    CANDIDATES_NOT_CERTIFIED = "candidates_not_certified"
    NOT_LOCATED = "not_located"
    NEIGHBOUR_LOWER = "neighbour_lower"
    PEAK_CURVE_LOWER = "peak_curve_lower"
    STRUCTURE_CHANGE = "structure_change"
    AT_BOUND = "at_bound"
    OK = "ok"


@dataclass(frozen=True)
class Evaluation:
    """One objective evaluation at ``values`` (key -> value), made in ``stage`` (scan,
    search, tolerance, certificate) on ``modes`` ('all', or 'candidates': an envelope
    objective on the candidate modes of the module docs)."""

    values: dict[str, float]
    result: ObjectiveValue
    stage: str
    modes: str = "all"

    def to_dict(self) -> dict[str, Any]:
        return {**self.values, "stage": self.stage, "modes": self.modes,
                **self.result.to_dict()}


@dataclass(frozen=True)
class OptimumResult:
    """The optimum (``values``), its evaluation, every evaluation, the tolerance (per key:
    step and the objective change at -step and +step), the structure changes, the status
    with its notes, the optimiser's record, the families at the optimum and the peak-curve
    check (None when it does not apply)."""

    spec: OptimiseSpec
    values: dict[str, float]
    best: Evaluation
    evaluations: tuple[Evaluation, ...]
    tolerance: dict[str, dict[str, Any]]
    structure_changes: tuple[dict[str, Any], ...]
    status: OptimumStatus
    notes: tuple[str, ...]
    optimiser: dict[str, Any]
    families: Families = field(repr=False, compare=False)
    peak_curve: dict[str, Any] | None = None


class _Objective:
    """The objective as a function of the key values, every evaluation recorded and cached
    (a value computed once is reused), the families of the lowest value kept. An envelope
    objective runs the study's envelope at the values (``envelope_run``: its work
    directory and jobs) and keeps no families."""

    def __init__(self, study: Study, spec: OptimiseSpec,
                 progress: Callable[[Evaluation], None] | None,
                 envelope_run: dict[str, Any] | None = None):
        self.study, self.spec, self.progress = study, spec, progress
        self.case = study.case(0)
        self.objective = OBJECTIVES[spec.objective]
        self.context = EvaluationContext(study.engineering)
        self.evaluations: list[Evaluation] = []
        self.cache: dict[tuple, Evaluation] = {}
        self.best: tuple[float, Families] | None = None
        self.envelope_run = envelope_run or {}
        self.envelopes: list[dict[str, Any]] = []
        self.modes: frozenset[int] | None = None  # candidate modes (None: every mode)
        self.mode_maxima: dict[tuple, dict[int, float]] = {}  # whole envelopes' per mode
        self.mode_counts: dict[tuple, int] = {}  # whole envelopes' modes
        self._dirs: dict[tuple, str] = {}

    def _envelope(self, values: dict[str, float]):
        """(ObjectiveValue, no families) of the study's envelope at ``values``: the base
        model with the keys at the values (the modes are selected again: the dampers move
        the natural frequencies), run into work_dir/envelope_NNN."""
        from pathlib import Path

        from conductor_cli.study.envelope import envelope_objective
        from conductor_cli.study.objectives import envelope_value

        study = replace(self.study, base_params=self.spec.params_at(self.study.base_params,
                                                                    values))
        key = tuple(values[k] for k in self.spec.keys)
        # one directory per position: its mode jobs serve every evaluation there (a subset
        # of candidate modes, more candidates, the whole band: the jobs are resumed)
        name = self._dirs.setdefault(key, f"envelope_{len(self._dirs):03d}")
        out = Path(self.envelope_run["work_dir"]) / name
        run = envelope_objective(study, out, self.objective.envelope,
                                 jobs=self.envelope_run.get("jobs", 1), modes=self.modes)
        if self.modes is None:
            self.mode_maxima[key] = run.mode_maxima
            self.mode_counts[key] = len(run.summary.get("modes", []))
        self.envelopes.append({**values, "dir": out.name, "status": run.status,
                               "value": run.value,
                               "modes": len(run.summary.get("modes", []))})
        return envelope_value(run), Families((), (), ResultStatus.COMPLETE)

    def __call__(self, values: dict[str, float], stage: str) -> Evaluation:
        key = tuple(float(values[k]) for k in self.spec.keys)
        if (key, self.modes) in self.cache:
            return self.cache[(key, self.modes)]
        if self.objective.envelope is not None:
            result, families = self._envelope(dict(zip(self.spec.keys, key, strict=True)))
        else:
            params = self.spec.params_at(self.case.params, values)
            families = compute_families(self.case.with_params(params))
            result = self.objective.evaluate(families, self.context)
        ev = Evaluation(dict(zip(self.spec.keys, key, strict=True)), result, stage,
                        "all" if self.modes is None else "candidates")
        self.cache[(key, self.modes)] = ev
        self.evaluations.append(ev)
        if self.best is None or result.value < self.best[0]:
            self.best = (result.value, families)
        if self.progress is not None:
            self.progress(ev)
        return ev

    def value(self, values: dict[str, float], stage: str) -> float:
        v = self(values, stage).result.value
        return v if math.isfinite(v) else NO_VALUE


def _scan_values(lo: float, hi: float, n: int) -> np.ndarray:
    return np.linspace(lo, hi, n)


def _search_one(f: _Objective, key: str, lo: float, hi: float, n: int) -> dict[str, Any]:
    """Scan, then bounded Brent in the scan bracket of the best value (module docs)."""
    from scipy.optimize import minimize_scalar

    xs = _scan_values(lo, hi, n)
    vals = [f.value({key: float(x)}, "scan") for x in xs]
    i = int(np.argmin(vals))
    a, b = float(xs[max(i - 1, 0)]), float(xs[min(i + 1, n - 1)])
    res = minimize_scalar(lambda x: f.value({key: float(x)}, "search"), bounds=(a, b),
                          method="bounded", options={"xatol": XTOL * (hi - lo)})
    return {"method": "scan + bounded Brent (scipy.optimize.minimize_scalar)",
            "scan_points": n, "bracket": [a, b], "converged": bool(res.success),
            "message": str(res.message), "local_evaluations": int(res.nfev)}


def _search_two(f: _Objective, spec: OptimiseSpec, n: int) -> dict[str, Any]:
    """Scan on an n x n grid, then Nelder-Mead with bounds on the unit square."""
    from scipy.optimize import minimize

    keys = spec.keys
    lows = np.array([spec.bounds[k][0] for k in keys])
    span = np.array([spec.bounds[k][1] - spec.bounds[k][0] for k in keys])

    def at(x) -> dict[str, float]:
        x = np.clip(np.asarray(x, dtype=float), 0.0, 1.0)
        return {k: float(v) for k, v in zip(keys, lows + x * span, strict=True)}

    grid = np.linspace(0.0, 1.0, n)
    scan = [(f.value(at((u, v)), "scan"), (u, v)) for u in grid for v in grid]
    x0 = np.array(min(scan)[1])
    h = 1.0 / (n - 1)
    simplex = [x0] + [x0 + np.where(np.arange(2) == d, h if x0[d] + h <= 1 else -h, 0.0)
                      for d in range(2)]
    res = minimize(lambda x: f.value(at(x), "search"), x0, method="Nelder-Mead",
                   bounds=[(0.0, 1.0), (0.0, 1.0)],
                   options={"initial_simplex": np.array(simplex), "xatol": XTOL,
                            "fatol": 0.0, "maxfev": MAX_LOCAL_EVALUATIONS})
    return {"method": "grid scan + Nelder-Mead with bounds (scipy.optimize.minimize)",
            "scan_points": n * n, "start": at(x0), "converged": bool(res.success),
            "message": str(res.message), "local_evaluations": int(res.nfev)}


def _search(f: _Objective, spec: OptimiseSpec, n: int) -> dict[str, Any]:
    if len(spec.keys) == 1:
        key = spec.keys[0]
        return _search_one(f, key, *spec.bounds[key], n)
    return _search_two(f, spec, n)


def _middle(spec: OptimiseSpec, n: int) -> dict[str, float]:
    """The scan point nearest the middle of the bounds (of each key)."""
    out = {}
    for key in spec.keys:
        lo, hi = spec.bounds[key]
        xs = _scan_values(lo, hi, n) if len(spec.keys) == 1 else lo + np.linspace(
            0.0, 1.0, n) * (hi - lo)
        out[key] = float(xs[n // 2])
    return out


def candidate_modes(maxima: dict[int, float], margin: float = CANDIDATE_MARGIN
                    ) -> frozenset[int]:
    """The modes whose largest strain is within ``margin`` (a fraction) of the largest."""
    top = max(maxima.values())
    return frozenset(j for j, v in maxima.items() if v >= (1.0 - margin) * top)


def _candidate_search(f: _Objective, spec: OptimiseSpec, n: int):
    """The search of the largest-strain envelope objective on candidate modes (module docs):
    (the optimiser's record, the candidate evaluation at the optimum, the whole envelope's
    evaluation there, certified); (record, None, None, False) when the whole envelope at the
    middle has no strain per mode (the whole envelopes are then searched)."""
    f.modes = None
    middle = _middle(spec, n)
    f(middle, "scan")
    at = tuple(middle[k] for k in spec.keys)
    maxima = f.mode_maxima.get(at) or {}
    modes = candidate_modes(maxima) if maxima else frozenset()
    if not maxima or len(modes) > CANDIDATE_MAX_SHARE * f.mode_counts.get(at, 0):
        record = _search(f, spec, n)
        record["candidate_modes"] = {"used": False, "reason": (
            "the whole envelope at the scan's middle has no clamp strain per mode"
            if not maxima else f"{len(modes)} of its {f.mode_counts.get(at, 0)} modes "
            f"are candidates (more than {CANDIDATE_MAX_SHARE:.0%}): whole envelopes")}
        return record, None, None, False
    rounds = []
    for _ in range(MAX_CANDIDATE_ROUNDS):
        f.modes = modes
        record = _search(f, spec, n)
        own = [e for key, e in f.cache.items() if key[1] == modes]
        best = min(own, key=lambda e: e.result.value)
        f.modes = None
        whole = f(best.values, "certificate")
        certified = whole.result.value == best.result.value
        rounds.append({"candidates": sorted(modes), "optimum": dict(best.values),
                       "candidate_value": best.result.value,
                       "whole_value": whole.result.value,
                       "whole_governing_mode": whole.result.branch,
                       "certified": bool(certified)})
        at_best = f.mode_maxima.get(tuple(best.values[k] for k in spec.keys)) or {}
        grown = modes | candidate_modes(at_best) if at_best else modes
        if certified or grown == modes or len(rounds) == MAX_CANDIDATE_ROUNDS:
            break  # (grown == modes: no strain per mode there, nothing to add)
        modes = grown
    f.modes = modes  # (the last set searched)
    record["candidate_modes"] = {"used": True, "margin": CANDIDATE_MARGIN,
                                 "rounds": rounds, "certified": bool(certified)}
    return record, best, whole, bool(certified)


def tolerance_step(key: str, lo: float, hi: float) -> float:
    """The tolerance step of ``key`` over the bounds [lo, hi]: POSITION_TOLERANCE_M (m) for a
    physical damper position (``conductor.dampers.x_s``, ``conductor.dampers.P.x_s``), else
    TOLERANCE_STEP x the range."""
    from conductor_cli.model.physical_axis import is_damper_position_key

    if is_damper_position_key(key):
        return POSITION_TOLERANCE_M
    return TOLERANCE_STEP * (hi - lo)


def _tolerance(f: _Objective, best: Evaluation, spec: OptimiseSpec) -> dict[str, Any]:
    """Per key: the objective change at the optimum -+ :func:`tolerance_step` (a side
    beyond a bound is None)."""
    out = {}
    for key, (lo, hi) in spec.bounds.items():
        step = tolerance_step(key, lo, hi)
        sides = {}
        for name, sign in (("minus", -1.0), ("plus", 1.0)):
            x = best.values[key] + sign * step
            if not lo - 1e-12 * (hi - lo) <= x <= hi + 1e-12 * (hi - lo):
                sides[name] = None
                continue
            ev = f({**best.values, key: float(x)}, "tolerance")
            sides[name] = {"value": float(x), "objective": ev.result.value,
                           "change": ev.result.value - best.result.value,
                           "relative_change": (ev.result.value - best.result.value)
                           / abs(best.result.value) if best.result.value else math.nan,
                           "signature": list(ev.result.signature)}
        out[key] = {"step": step, **sides}
    return out


def structure_changes(evaluations, spec: OptimiseSpec) -> list[dict[str, Any]]:
    """Pairs of neighbouring evaluations with different family signatures: consecutive
    values for one key, nearest neighbours (keys scaled to their ranges) for two."""
    evs = list(evaluations)
    keys = spec.keys
    scale = np.array([spec.bounds[k][1] - spec.bounds[k][0] for k in keys])
    X = np.array([[e.values[k] for k in keys] for e in evs]) / scale
    pairs = set()
    if len(keys) == 1:
        order = np.argsort(X[:, 0], kind="stable")
        pairs = {(int(a), int(b)) for a, b in zip(order[:-1], order[1:], strict=True)}
    else:
        for i in range(len(evs)):
            d = np.linalg.norm(X - X[i], axis=1)
            d[i] = np.inf
            j = int(np.argmin(d))
            pairs.add((min(i, j), max(i, j)))
    out = []
    for i, j in sorted(pairs):
        a, b = evs[i], evs[j]
        if a.result.signature != b.result.signature:
            out.append({"between": [a.values, b.values],
                        "objective": [a.result.value, b.result.value],
                        "signatures": [list(a.result.signature), list(b.result.signature)]})
    return out


def peak_curve_check(f: _Objective, best: Evaluation,
                     families: Families) -> dict[str, Any] | None:
    """The peak curve of the one optimised key over its bounds, started at the optimum
    (module docs, step 4) from the ``families`` computed there: its status, point count,
    lowest point and the difference of that point from the optimum; None when it does not
    apply (two keys, another objective)."""
    from conductor_cli.engine.codim2.peak import continue_peak_from
    from conductor_cli.model.complex_step import check_continuable
    from conductor_cli.model.params import ParameterError

    spec = f.spec
    if len(spec.keys) != 1 or spec.objective != "peak_amplitude":
        return None
    key = spec.keys[0]
    p0 = best.values[key]
    try:
        lens = spec.lenses.get(key)
        check_continuable(f.case.params, key if lens is None else lens.model_keys[0])
        # from the branch the optimum was read from (the peak curve's own start would take
        # the lock-in-labelled branches first, and the label is ambiguous here)
        own = [b for b in families if b.branch_id == best.result.branch]
        curve = continue_peak_from(f.case, key, spec.bounds[key], p0,
                                   f.case.with_params(spec.params_at(f.case.params,
                                                                     {key: p0})),
                                   own, lens=lens)
    except ParameterError as err:
        return {"status": "not_continuable", "reason": err.detail}
    out: dict[str, Any] = {"status": str(curve.status), "reasons": list(curve.reasons),
                           "points": len(curve.points)}
    if curve.points:
        low = min(curve.points, key=lambda p: p.amplitude)
        out |= {"lowest": {key: low.p, "amplitude": low.amplitude, "omega_s": low.omega_s},
                "relative_difference": low.amplitude / best.result.value - 1.0,
                "curve": [[p.p, p.amplitude] for p in curve.points]}
    return out


def _status(best: Evaluation, tolerance: dict, spec: OptimiseSpec,
            curve: dict[str, Any] | None = None) -> tuple:
    """(OptimumStatus, notes): the most severe applicable status (module docs)."""
    notes, found = [], []
    band = str(best.result.status) == "band_maximum"  # an envelope objective
    if not best.result.complete:
        found.append(OptimumStatus.INCOMPLETE)
        notes.append("the envelope at the optimum is not ok (a mode not ok or a speed "
                     "without a stable orbit)" if band else "the families at the optimum "
                     "are incomplete (a failed start or an abnormal branch end)")
    if str(best.result.status) not in ("located", "band_maximum"):
        found.append(OptimumStatus.NOT_LOCATED)
        notes.append(f"the objective at the optimum is {best.result.status}, not a located "
                     "amplitude maximum")
    sides = [(k, s) for k, t in tolerance.items() for n, s in t.items()
             if n in ("minus", "plus") and s is not None]
    lower = [(k, s) for k, s in sides if s["change"] < 0]
    if lower:
        found.append(OptimumStatus.NEIGHBOUR_LOWER)
        notes += [f"{k} = {s['value']:.8g} is lower by {-s['change']:.3g}" for k, s in lower]
    if curve and curve.get("relative_difference", 0.0) < -PEAK_CURVE_RTOL:
        found.append(OptimumStatus.PEAK_CURVE_LOWER)
        notes.append(f"the peak curve is lower at {spec.keys[0]} = "
                     f"{curve['lowest'][spec.keys[0]]:.8g} by "
                     f"{-curve['relative_difference']:.3g} relative")
    if curve and curve.get("status") not in (None, "complete"):
        notes.append(f"peak curve: {curve['status']} "
                     + "; ".join(curve.get("reasons", [curve.get("reason", "")])))
    if any(s["signature"] != list(best.result.signature) for _, s in sides):
        found.append(OptimumStatus.STRUCTURE_CHANGE)
        notes.append("the family structure changes within the tolerance step: the objective "
                     "may be discontinuous at the optimum")
    for key, (lo, hi) in spec.bounds.items():
        x = best.values[key]
        if min(x - lo, hi - x) <= 2 * XTOL * (hi - lo):
            found.append(OptimumStatus.AT_BOUND)
            notes.append(f"{key} = {x:.8g} lies on its bound [{lo:g}, {hi:g}]")
    for status in OptimumStatus:
        if status in found:
            return status, tuple(notes)
    return OptimumStatus.OK, tuple(notes)


def optimise(study: Study, progress: Callable[[Evaluation], None] | None = None,
             peak_curve: bool = True, work_dir=None, jobs: int = 1) -> OptimumResult:
    """Minimise the study's objective over its optimise: block (module docs); ``progress``
    is called with each new :class:`Evaluation`; ``peak_curve``: run step 4. An envelope
    objective (study/objectives.py) runs one envelope per evaluation with ``jobs`` jobs
    into ``work_dir`` (required then; each in its own envelope_NNN directory)."""
    spec = study.optimise
    if spec is None:
        raise ValueError("the study has no optimise: block")
    if OBJECTIVES[spec.objective].envelope is not None and work_dir is None:
        raise ValueError("an envelope objective needs a work_dir for its envelopes")
    f = _Objective(study, spec, progress, {"work_dir": work_dir, "jobs": jobs})
    n = spec.scan or (9 if len(spec.keys) == 1 else 5)
    if OBJECTIVES[spec.objective].envelope == "max_microstrain_pp":
        record, best, whole, certified = _candidate_search(f, spec, n)
    else:
        record, best, whole, certified = _search(f, spec, n), None, None, False
    if whole is None:
        best = min(f.evaluations, key=lambda e: e.result.value)
    elif certified:
        # the optimum carries the whole envelope's completeness; its tolerance runs on the
        # candidates (lower bounds of the whole band's, module docs)
        best = replace(best, result=replace(best.result, complete=whole.result.complete))
    else:
        # not certified: the whole envelope's value at the optimum, its tolerance by whole
        # envelopes too (the candidates' values there would be lower bounds of it)
        best = whole
        f.modes = None
    families = f.best[1]
    tolerance = _tolerance(f, best, spec)
    # the evaluations on the optimum's modes (all of them without candidate modes; the
    # cache holds them in the order they were made)
    compared = [e for key, e in f.cache.items() if key[1] == f.modes]
    curve = peak_curve_check(f, best, families) if peak_curve else None
    status, notes = _status(best, tolerance, spec, curve)
    if whole is not None and not certified:
        rounds = record["candidate_modes"]["rounds"]
        last = rounds[-1]
        notes = (f"the candidate modes were not certified in {len(rounds)} "
                 f"round(s): the whole envelope at the optimum ({whole.result.value:.6g}, mode "
                 f"{whole.result.branch}) is above the candidates' "
                 f"({last['candidate_value']:.6g}); its value is the one reported",
                 ) + notes
        order = list(OptimumStatus)
        status = min(status, OptimumStatus.CANDIDATES_NOT_CERTIFIED, key=order.index)
    record["evaluations"] = len(f.evaluations)
    if f.envelopes:
        record["envelopes"] = f.envelopes  # one envelope run per evaluation (its directory
        #                                    per position, holding its last run's outputs)
    return OptimumResult(spec, dict(best.values), best, tuple(f.evaluations), tolerance,
                         tuple(structure_changes(compared, spec)), status, notes,
                         record, families, curve)
