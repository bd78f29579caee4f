"""Two-parameter continuation (engine/codim2): fold curves, cusp, peak curve, checked against
one-parameter runs (the omega_s continuation with its located events, an independent method).

H = 5 harmonics and an omega_s window around the lock-in family keep the runs short; the
checks compare the two methods at the same discretisation.
"""

import numpy as np
import pytest

from conductor_cli.engine.branch import trace_branch
from conductor_cli.engine.case import Case
from conductor_cli.engine.codim2.map import trace_fold_curve
from conductor_cli.engine.codim2.peak import (
    PeakStatus,
    continue_peak_from,
    located_peak,
    peak_point_at,
)
from conductor_cli.engine.codim2.plane import ParameterPlane
from conductor_cli.engine.families import compute_families, lock_in_natural_frequency
from conductor_cli.engine.problem import PeriodicOrbitProblem
from conductor_cli.engine.settings import SolverSettings
from conductor_cli.model.complex_step import CONTINUABLE_KEYS, complex_step_model
from conductor_cli.model.equations import ConductorModel
from conductor_cli.model.params import ModelParams, ParameterError

SETTINGS = SolverSettings(harmonics=5)
RANGE = (355.0, 395.0)
BOUNDS = (0.09, 0.23)


def _case(xi: float, rng=RANGE) -> Case:
    return Case(ModelParams().with_values(xi_s=xi), rng, SETTINGS)


@pytest.fixture(scope="module")
def families():
    """One-parameter runs at three damper positions."""
    return {xi: compute_families(_case(xi)) for xi in (0.095, 0.1, 0.105)}


@pytest.fixture(scope="module")
def fold_curve(families):
    fold = next(p for b in families[0.1] for p in b.points if p.bifurcation == "fold")
    curve = trace_fold_curve(_case(0.1, (340.0, 395.0)), "xi_s", BOUNDS, fold, 0.1)
    assert curve is not None
    return curve


# -- complex-step parameter derivatives ------------------------------------------------------
@pytest.mark.parametrize("key", [k for k in CONTINUABLE_KEYS if k not in ("xi_s", "alpha_1")]
                         + ["dampers.2.xi_s", "dampers.1.alpha_1"])
def test_complex_step_parameter_derivative_matches_central_differences(key):
    params = ModelParams.from_dict({"dampers": [{"xi_s": 0.1}, {"xi_s": 0.8, "alpha_1": 0.01}],
                                    "beam_modes": 3})
    x = np.random.default_rng(0).normal(size=(params.n_states, 4)) * 0.1
    v = float(params.value(key))
    h = 1e-5 * max(abs(v), 1.0)
    plus = ConductorModel(params.with_values({key: v + h}))
    minus = ConductorModel(params.with_values({key: v - h}))
    cs = complex_step_model(params, key)
    for fun in ("rhs", "jacobian"):
        exact = getattr(cs, fun)(x, 370.0).imag / 1e-30
        fd = (getattr(plus, fun)(x, 370.0) - getattr(minus, fun)(x, 370.0)) / (2 * h)
        # central differences: truncation O(h^2) plus rounding ~ eps |f| / h
        rounding = 1e-15 * np.max(np.abs(getattr(plus, fun)(x, 370.0))) / h
        assert np.max(np.abs(exact - fd)) <= 1e-6 * np.max(np.abs(fd)) + rounding, (key, fun)
        assert np.max(np.abs(exact)) > 0


def test_not_continuable_keys_refused():
    for key in ("beam_modes", "time_scale", "lift_reference_omega_s", "x_s", "dampers.3.c_d"):
        with pytest.raises(ParameterError, match="continuable keys"):
            ParameterPlane(ModelParams(), key)


def test_real_model_unchanged_by_complex_support():
    """Real input keeps float arrays (the one-parameter branches stay bit for bit)."""
    model = ConductorModel(ModelParams())
    x = np.random.default_rng(1).normal(size=model.n_states)
    assert model.rhs(x, 370.0).dtype == np.float64
    assert model.jacobian(x, 370.0).dtype == np.float64


# -- the fold curve --------------------------------------------------------------------------
@pytest.mark.xdist_group("test_codim2")  # the module fixture computed once
def test_fold_system_jacobian_matches_differences(families):
    """The complex-step second derivatives of the minimally augmented system."""
    from conductor_cli.engine.codim2.fold import FoldSystem

    fold = next(p for b in families[0.1] for p in b.points if p.bifurcation == "fold")
    case = _case(0.1)
    problem = PeriodicOrbitProblem(ConductorModel(case.params), SETTINGS,
                                   omega_ref=lock_in_natural_frequency(case.params))
    plane = ParameterPlane(case.params, "xi_s", SETTINGS, weights=problem.weights)
    system = FoldSystem(plane, with_floquet=False)
    U = np.concatenate([fold.z, [fold.omega_s, 0.1]])
    G, DG = system.evaluate(U)
    assert abs(G[-1]) < 1e-6  # the located fold is a zero of g
    d = np.random.default_rng(2).normal(size=U.size) * plane.weights_u.min()
    h = 1e-6
    fd = (system.evaluate(U + h * d)[0] - system.evaluate(U - h * d)[0]) / (2 * h)
    assert np.max(np.abs(fd - DG @ d)) <= 1e-5 * np.max(np.abs(DG @ d))


@pytest.mark.xdist_group("test_codim2")
def test_one_parameter_folds_lie_on_the_fold_curve(families, fold_curve):
    """Every fold located on the omega_s branches at sampled xi_s lies on the fold curve:
    the curve corrected at that xi_s has its omega_s within 1e-6 relative."""
    from conductor_cli.engine.codim2.curve import CurveTracer
    from conductor_cli.engine.codim2.fold import FoldSystem
    from conductor_cli.engine.codim2.peak import _plane

    pts = fold_curve.points
    checked = 0
    for xi in (0.095, 0.105):
        folds = [p for b in families[xi] for p in b.points if p.bifurcation == "fold"]
        assert folds
        tracer = CurveTracer(FoldSystem(_plane(_case(xi), "xi_s", BOUNDS), with_floquet=False),
                             BOUNDS, (340.0, 395.0))
        near = min((q for q in pts if q.amplitude > 0.02), key=lambda q: abs(q.p - xi))
        for f in folds:
            guess = np.concatenate([f.z, [near.omega_s, near.p]])
            U, ok = tracer.correct_fixed(guess, guess.size - 1, xi)
            assert ok
            assert abs(U[-2] - f.omega_s) <= 1e-6 * f.omega_s
            # and that point is on the traced curve (between its neighbours in p)
            assert any(min(a.p, b.p) <= xi <= max(a.p, b.p)
                       and min(a.omega_s, b.omega_s) - 1e-6 * f.omega_s <= U[-2]
                       <= max(a.omega_s, b.omega_s) + 1e-6 * f.omega_s
                       for a, b in zip(pts[:-1], pts[1:], strict=False))
            checked += 1
    assert checked >= 2


@pytest.mark.xdist_group("test_codim2")
def test_cusp_found_and_confirmed_by_one_parameter_runs(fold_curve):
    """A cusp on the fold curve: two folds of the omega_s branch just below it, none just
    above (one-parameter runs started from the curve's orbit at the cusp)."""
    cusps = [q for q in fold_curve.points if q.codim2 == "cusp"]
    assert len(cusps) == 1
    cusp = cusps[0]
    assert 0.2 < cusp.p < 0.23
    i = fold_curve.points.index(cusp)
    seed = fold_curve.points[i]
    rng = (340.0, 362.0)
    counts = {}
    for xi in (cusp.p - 0.005, cusp.p + 0.005):
        model = ConductorModel(ModelParams().with_values(xi_s=xi))
        problem = PeriodicOrbitProblem(model, SETTINGS,
                                       omega_ref=lock_in_natural_frequency(model.params))
        # the orbit of the cusp's amplitude at this xi_s (amplitude fixed, omega_s free: a
        # regular system near the folds)
        index = model.lock_in_index * problem.hb.K + 1
        z = _curve_orbit(fold_curve, i)
        u, ok = problem.correct_fixed_amplitude(z, seed.omega_s, index, float(z[index]))
        assert ok
        start = problem.make_point(u)
        direction = np.zeros(problem.n)
        direction[-1] = 1.0
        fwd, _ = trace_branch(problem, start, direction, rng)
        back, _ = trace_branch(problem, start, -direction, rng)
        counts[xi] = sum(p.bifurcation == "fold" for b in (fwd, back) for p in b.points)
    below, above = counts[cusp.p - 0.005], counts[cusp.p + 0.005]
    assert (below, above) == (2, 0), counts


def _curve_orbit(curve, i):
    return curve.orbits[i]


# -- the peak curve --------------------------------------------------------------------------
@pytest.mark.xdist_group("test_codim2")
def test_located_amplitude_maxima_lie_on_the_peak_curve(families):
    case = _case(0.1)
    peak = continue_peak_from(case, "xi_s", (0.09, 0.11), 0.1, case, families[0.1])
    assert peak.status == PeakStatus.COMPLETE
    assert peak.points[0].p == pytest.approx(0.09) or peak.points[-1].p == pytest.approx(0.09)
    for xi in (0.095, 0.105):
        located = located_peak(_case(xi), families[xi])
        near = min(peak.points, key=lambda q: abs(q.p - xi))
        exact = peak_point_at(case, "xi_s", xi, near)
        assert exact is not None
        assert abs(exact.omega_s - located.omega_s) <= 1e-6 * located.omega_s
        assert abs(exact.amplitude - located.observables.amplitude) <= \
            1e-6 * located.observables.amplitude
    amps = [q.amplitude for q in peak.points]
    assert max(amps) > min(amps)  # the peak moves with the damper position


# -- torus curves ----------------------------------------------------------------------------
@pytest.mark.xdist_group("test_codim2")
def test_one_parameter_torus_points_lie_on_the_torus_curves(families):
    """Torus points located on the omega_s branches (monodromy multipliers, Magnus) at
    sampled xi_s lie on the torus curves (Hill exponents, another method) to 1e-6 relative
    in omega_s."""
    from conductor_cli.engine.codim2.curve import CurveTracer
    from conductor_cli.engine.codim2.map import trace_torus_curve
    from conductor_cli.engine.codim2.peak import _plane
    from conductor_cli.engine.codim2.torus import TorusSystem, torus_start_exponent

    bounds = (0.09, 0.11)
    curves = [trace_torus_curve(_case(0.1), "xi_s", bounds, t, 0.1)
              for b in families[0.1] for t in b.points if t.bifurcation == "torus"]
    assert len(curves) == 2 and all(c is not None for c in curves)
    checked = 0
    for xi in (0.095, 0.105):
        plane = _plane(_case(xi), "xi_s", bounds)
        for t in (p for b in families[xi] for p in b.points if p.bifurcation == "torus"):
            deviations = []
            for c in curves:
                k = min(range(len(c.points)), key=lambda i: abs(c.points[i].p - xi))
                near = c.points[k]
                system = TorusSystem(plane, complex(0.0, 1.0))
                U = np.concatenate([c.orbits[k], [near.omega_s, near.p]])
                system.rho = torus_start_exponent(plane, np.concatenate(
                    [t.z, [t.omega_s, xi]]), t.floquet.multipliers)
                Uc, ok = CurveTracer(system, bounds, (340.0, 400.0)).correct_fixed(
                    U, U.size - 1, xi)
                if ok:
                    deviations.append(abs(Uc[-2] - t.omega_s) / t.omega_s)
            assert deviations and min(deviations) <= 1e-6, deviations
            checked += 1
    assert checked == 4
