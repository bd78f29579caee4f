"""Solver settings for periodic-orbit continuation (the study file's ``solver:`` block).

A frozen dataclass validated at construction, like :class:`conductor_cli.model.params.ModelParams`:
each setting is declared once (default, bounds, doc) and checked by the same validator.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Any

from conductor_cli.engine.floquet import MAGNUS_ORDERS
from conductor_cli.model.params import ParameterError, param, parse_flag, validate_fields

#: limits of the solver settings: beyond them a study is a memory or time bomb (issue 11), or
#: its orbits are not as accurate as the table says (a loose corrector tolerance)
MAX_HARMONICS = 100
MAX_SAMPLES = 4096
MAX_POINTS = 100_000
MAX_NEWTON_ITER = 100
MAX_FLOQUET_STEPS = 65_536
MAX_STEP = 10.0
MAX_NEWTON_TOL = 1e-6
MAX_BIFURCATION_TOL = 1e-2
MAX_HOPF_AMPLITUDE = 1.0

LINEAR_SOLVERS = ("auto", "dense", "structured")
STABILITY_METHODS = ("monodromy", "hill", "reduced", "auto")


def _one_of(choices: tuple[str, ...]):
    """A text setting's ``Spec.parser``: the value if it is one of ``choices``."""

    def parse(spec, name: str, value: Any) -> str:
        if isinstance(value, str) and value in choices:
            return value
        raise ParameterError(name, f"must be {spec.allowed()}, got {value!r}"[:120],
                             value=value, allowed=spec.allowed())

    return parse


def _choice(default: str, doc: str, choices: tuple[str, ...]):
    """A text setting declared with its allowed values (:func:`param` with a parser)."""
    return param(default, doc, parser=_one_of(choices), allowed_text="one of "
                 + ", ".join(choices))


@dataclass(frozen=True)
class SolverSettings:
    """Discretisation, continuation-step and tolerance settings (each declared once with its
    bounds, :func:`conductor_cli.model.params.param`).

    harmonics        H, number of harmonics of the harmonic-balance discretisation
    samples          time samples per period of the AFT scheme (0: automatic, 4H+4 rounded up)
    step_initial     first pseudo-arclength step (in the scaled (omega_s, state) space)
    step_min         smallest step before a branch ends with status 'step_min'
    step_max         largest step
    step_max_outside largest step while a branch has not yet met the omega_s range (a branch
                     from a Hopf point outside it; its points there are not reported, only
                     the located entry): null for step_max
    max_points       maximum number of points per branch
    newton_tol       corrector tolerance on the scaled residual and update
    newton_max_iter  corrector iterations before a step counts as failed
    floquet_steps    Magnus steps per period of the monodromy matrix (the 'monodromy'
                     method and every fallback to it)
    magnus_order     order of that Magnus integrator, 4 or 6 (floquet.py): 6 with 96 steps
                     (the defaults) is about ten times more accurate than 4 with 256 on the
                     Aster 570 envelope's stiff windows, at 0.4 of the cost (docs/
                     performance.md, "The sixth-order monodromy"); 4 with 256 steps gives the
                     multipliers of conductor 0.1
    core_steps       Magnus steps per period of the reduced method's core (fourth order; its
                     Floquet solutions are sampled on this grid for the coupling harmonics)
    bifurcation_tol  relative tolerance in omega_s when locating bifurcations
    hopf_amplitude   lock-in modal amplitude of the first orbit started from a Hopf point
    max_turn_degrees largest angle between consecutive tangents (weighted norm): sets the
                     point density where the branch bends (plots, brackets of special points)
    linear_solver    'dense' (LU of the whole system), 'structured' (block diagonal per beam
                     mode + low rank, Schur complement: cost linear in the number of modes) or
                     'auto' (structured from linear_solver.STRUCTURED_MIN_MODES modes where
                     its factorisation takes fewer flops: resolve_linear_solver)
    stability        'monodromy' (Magnus, all multipliers, cost (2d)^3 per step), 'reduced'
                     (a monodromy of the few strongly modulated exponents, the others by
                     second-order perturbation around that core's Floquet solutions,
                     conjugate pairs by their own 2 x 2 monodromies, reduced_floquet.py),
                     'hill' (averaged-Jacobian prediction, the exponents the perturbation
                     does not certify refined by shift-invert Arnoldi on the structured Hill
                     matrix, hill_floquet.py) or 'auto' (monodromy below
                     problem.REDUCED_MIN_MODES beam modes, else reduced). 'reduced' falls
                     back to 'hill' (or straight to the monodromy below
                     problem.FLOQUET_CORE_MIN_STATES states, or when Hill would refine many
                     exponents) and 'hill' to the monodromy at a point where the method
                     does not account for every multiplier to its tolerance
    half_wave        at an orbit with x(t + T/2) = -x(t) (its even harmonics zero: the Hopf
                     and lock-in families of the odd vector field), the dense harmonic-
                     balance systems split by harmonic parity into two LUs (a quarter of the
                     flops at H = 5) and the monodromy as the square of the half period's
                     (engine/half_wave.py, docs/continuation.md section 8b; the same
                     results up to rounding); false: the whole systems and period
    """

    harmonics: int = param(10, "harmonics H of the harmonic balance", low=1,
                           high=MAX_HARMONICS, integer=True)
    samples: int = param(0, "AFT time samples per period (0: 4H+4)", low=0, high=MAX_SAMPLES,
                         integer=True)
    step_initial: float = param(0.02, "first pseudo-arclength step", low=0.0, open_low=True,
                                high=MAX_STEP)
    step_min: float = param(1e-6, "smallest step", low=0.0, open_low=True, high=MAX_STEP)
    step_max: float = param(0.5, "largest step", low=0.0, open_low=True, high=MAX_STEP)
    step_max_outside: float | None = param(
        None, "largest step before a branch meets the omega_s range (null: step_max)",
        low=0.0, open_low=True, high=MAX_STEP, optional=True)
    max_points: int = param(2000, "most points per branch", low=2, high=MAX_POINTS,
                            integer=True)
    newton_tol: float = param(1e-10, "corrector tolerance", low=0.0, open_low=True,
                              high=MAX_NEWTON_TOL)
    newton_max_iter: int = param(8, "corrector iterations", low=2, high=MAX_NEWTON_ITER,
                                 integer=True)
    floquet_steps: int = param(96, "Magnus steps per period of the monodromy", low=2,
                               high=MAX_FLOQUET_STEPS, integer=True)
    magnus_order: int = param(6, "order of the monodromy's Magnus integrator (4 or 6)", low=4,
                              high=6, integer=True)
    core_steps: int = param(256, "Magnus steps per period of the reduced method's core",
                            low=8, high=MAX_FLOQUET_STEPS, integer=True)
    bifurcation_tol: float = param(1e-6, "relative omega_s tolerance of located bifurcations",
                                   low=0.0, open_low=True, high=MAX_BIFURCATION_TOL)
    hopf_amplitude: float = param(1e-3, "lock-in amplitude of the first orbit from a Hopf "
                                  "point", low=0.0, open_low=True, high=MAX_HOPF_AMPLITUDE)
    max_turn_degrees: float = param(6.0, "largest tangent turn per step", "degree", low=0.0,
                                    high=90.0, open_low=True, open_high=True)
    linear_solver: str = _choice("auto", "linear solver of the harmonic-balance systems",
                                 LINEAR_SOLVERS)
    stability: str = _choice("auto", "Floquet multiplier method", STABILITY_METHODS)
    half_wave: bool = param(True, "split the systems and the monodromy of half-wave "
                            "symmetric orbits (engine/half_wave.py)", parser=parse_flag,
                            allowed_text="true or false")

    def __post_init__(self):
        validate_fields(self)
        if self.samples != 0 and self.samples < 2 * self.harmonics + 1:
            raise ParameterError("samples", "must be 0 (automatic) or >= 2*harmonics+1",
                                 value=self.samples, allowed="0 or >= 2*harmonics+1")
        if self.magnus_order not in MAGNUS_ORDERS:
            raise ParameterError("magnus_order", "must be 4 or 6", value=self.magnus_order,
                                 allowed="4 or 6")
        if not self.step_min <= self.step_initial <= self.step_max:
            raise ParameterError(
                "step_initial", "must satisfy step_min <= step_initial <= step_max",
                value=self.step_initial, allowed="step_min <= step_initial <= step_max")

    @property
    def n_samples(self) -> int:
        if self.samples:
            return self.samples
        return 4 * self.harmonics + 4

    @classmethod
    def from_dict(cls, values: dict[str, Any] | None) -> SolverSettings:
        values = dict(values or {})
        valid = [f.name for f in fields(cls)]
        unknown = sorted(set(values) - set(valid))
        if unknown:
            raise ParameterError(unknown[0], f"unknown solver key; valid keys: {', '.join(valid)}",
                                 value=unknown[0], allowed=", ".join(valid))
        return cls(**values)

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        if self.step_max_outside is None:  # only when set: other jobs' digests unchanged
            del out["step_max_outside"]
        return out


SOLVER_KEYS = tuple(f.name for f in fields(SolverSettings))
