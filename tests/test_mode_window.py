"""A basis of chosen modes (beam_modes as a list of mode numbers, issue 12 item 4)."""

from __future__ import annotations

import numpy as np
import pytest

from conductor_cli.engine.case import Case
from conductor_cli.engine.families import compute_families, lock_in_natural_frequency
from conductor_cli.engine.hopf import find_hopf_points
from conductor_cli.model.equations import ConductorModel
from conductor_cli.model.modal import bare_beam_frequencies, natural_frequencies
from conductor_cli.model.params import ModelParams, ParameterError


def _pair(n, j, **extra):
    full = ModelParams.from_dict(dict(beam_modes=n, lock_in_mode=j, **extra))
    window = ModelParams.from_dict(dict(beam_modes=list(range(1, n + 1)), lock_in_mode=j,
                                        **extra))
    return full, window


def test_window_one_to_n_is_the_full_basis_bit_for_bit():
    full, window = _pair(4, 3, dampers=[{"xi_s": 0.05}, {"xi_s": 0.9, "alpha_1": 0.01}])
    a, b = ConductorModel(full), ConductorModel(window)
    X = np.random.default_rng(3).normal(size=(full.n_states, 5))
    np.testing.assert_array_equal(a.rhs(X, 390.0), b.rhs(X, 390.0))
    np.testing.assert_array_equal(a.jacobian(X, 390.0), b.jacobian(X, 390.0))
    np.testing.assert_array_equal(natural_frequencies(full).omega,
                                  natural_frequencies(window).omega)
    ha, hb = find_hopf_points(a, (300.0, 450.0)), find_hopf_points(b, (300.0, 450.0))
    assert [h.omega_s for h in ha] == [h.omega_s for h in hb]


def test_window_one_to_n_gives_identical_families():
    full, window = _pair(2, 1)
    fa = compute_families(Case(params=full, omega_s_range=(300.0, 450.0)))
    fb = compute_families(Case(params=window, omega_s_range=(300.0, 450.0)))
    assert fa.status == fb.status
    assert len(fa) == len(fb) > 0
    for x, y in zip(fa, fb, strict=True):
        assert x.status == y.status
        np.testing.assert_array_equal(x.data.drop(columns=["elapsed"], errors="ignore")
                                      .select_dtypes("number").to_numpy(),
                                      y.data.drop(columns=["elapsed"], errors="ignore")
                                      .select_dtypes("number").to_numpy())


def test_window_frequencies_converge_to_the_full_basis():
    """Mode 10 with a damper at xi = 0.05: windows of 1, 3, 5, 9 modes centred on 10 against
    the full basis 1..60. The error decreases with the width; the one-mode window is the
    single-mode Rayleigh quotient, above the full-basis value."""
    extra = dict(xi_s=0.05, alpha_1=0.02)
    full = ModelParams.from_dict(dict(beam_modes=60, lock_in_mode=10, **extra))
    ref = lock_in_natural_frequency(full)
    errors = []
    for half in (0, 1, 2, 4):
        modes = list(range(10 - half, 10 + half + 1))
        p = ModelParams.from_dict(dict(beam_modes=modes, lock_in_mode=10, **extra))
        errors.append(abs(lock_in_natural_frequency(p) - ref) / ref)
    assert all(b < a for a, b in zip(errors[:-1], errors[1:], strict=False)), errors
    assert errors[-1] < 0.2 * errors[0]
    # with the damper's in-span mass off and a vanishing spring the window is the bare mode
    bare = ModelParams.from_dict(dict(beam_modes=[9, 10, 11], lock_in_mode=10, xi_s=0.05,
                                      alpha_1=0.0, k=1e-3))
    omega = natural_frequencies(bare).omega
    assert omega[np.argmin(np.abs(omega - bare_beam_frequencies(80.33, [10])[0]))] == \
        pytest.approx(bare_beam_frequencies(80.33, [10])[0], rel=1e-6)


@pytest.mark.parametrize("modes, j, field", [
    ([25, 26, 28], 27, "lock_in_mode"),
    ([26, 25], 25, "beam_modes"),
    ([25, 25], 25, "beam_modes"),
    ([], 1, "beam_modes"),
    ([0, 1], 1, "beam_modes"),
])
def test_invalid_windows_are_refused(modes, j, field):
    with pytest.raises(ParameterError) as err:
        ModelParams.from_dict(dict(beam_modes=modes, lock_in_mode=j))
    assert err.value.field == field


def test_window_round_trip_and_counts():
    p = ModelParams.from_dict(dict(beam_modes=[25, 26, 27, 28, 29], lock_in_mode=27))
    assert p.mode_numbers == (25, 26, 27, 28, 29)
    assert p.n_beam_modes == 5 and p.lock_in_index == 2 and p.n_dof == 7
    assert ModelParams.from_dict(p.to_dict()) == p
    assert p.to_dict()["beam_modes"] == [25, 26, 27, 28, 29]
    assert ModelParams.from_dict(dict(beam_modes=3)).to_dict()["beam_modes"] == 3


@pytest.mark.parametrize("modes", [(3, 5), (25, 26, 27)])
def test_span_maximum_of_a_window_matches_a_dense_grid(modes):
    """The engine's span maximum of w(xi, t) = sum_i w_i(t) sin(i pi xi) over a mode window
    (engine/problem.py) against a brute-force maximum on a dense (xi, t) grid: never below
    it, and above it by no more than the grid's own resolution."""
    from conductor_cli.engine.harmonic_balance import fourier_basis
    from conductor_cli.engine.problem import _span_maximum

    def model(numbers):
        return ConductorModel(ModelParams.from_dict(dict(beam_modes=list(numbers),
                                                         lock_in_mode=int(numbers[0]))))

    H = 3
    Cw = np.random.default_rng(11).normal(size=(len(modes), 2 * H + 1))
    span = _span_maximum(Cw, H, model(modes))
    xi = np.linspace(0.0, 1.0, 6001)
    theta = np.linspace(0.0, 2 * np.pi, 1441)
    w = np.sin(np.outer(xi, np.array(modes) * np.pi)) @ Cw @ fourier_basis(H, theta).T
    dense = float(np.abs(w).max())
    assert dense <= span * (1 + 1e-12)
    assert span - dense < 1e-4 * dense  # measured 3e-7 (3, 5) and 2.3e-5 (25-27)
    # the mode numbers matter: the same coefficients on modes 1..n give another maximum
    assert abs(_span_maximum(Cw, H, model(range(1, len(modes) + 1))) - span) > 1e-3 * span


@pytest.mark.parametrize("residual", [False, True])
def test_span_maximum_by_newton_equals_the_nested_grids(residual, monkeypatch):
    """The span maximum's refinement by Newton's method in (xi, theta)
    (engine/problem.py, _newton_span_point) against the five further nested grids it replaces
    (kept as its fallback): equal to 1e-13 relative on 20 random coefficient sets of a
    window 25..29 with a damper at 0.02 (and its residual mode, through the Chebyshev
    interpolant's derivatives). Newton is tried wherever the bracket holds no damper point
    (measured: 20 of 20 sets without the residual mode, 13 with it, whose shapes peak at the
    damper) and succeeds wherever tried."""
    from conductor_cli.engine import problem

    params = ModelParams.from_dict(dict(beam_modes=[25, 26, 27, 28, 29], lock_in_mode=27,
                                        dampers=[{"xi_s": 0.02}], residual_modes=residual))
    model = ConductorModel(params)
    assert (getattr(model, "residual", None) is not None) == residual
    H, rng = 5, np.random.default_rng(5)
    scale = np.ones((model.N, 1))
    scale[5:] = 0.01  # the residual mode's share is small (a real orbit's: below 1e-2)
    sets = [scale * rng.normal(size=(model.N, 2 * H + 1)) / (1.0 + np.arange(2 * H + 1))
            for _ in range(20)]
    taken = []
    newton = problem._newton_span_point

    def counted(*args, **kw):
        out = newton(*args, **kw)
        taken.append(out is not None)
        return out

    monkeypatch.setattr(problem, "_newton_span_point", counted)
    fast = np.array([problem._span_maximum(Cw, H, model) for Cw in sets])
    assert len(taken) >= (10 if residual else 20) and all(taken)
    tried = len(taken)
    bracket = problem._bracket_shapes
    monkeypatch.setattr(problem, "_bracket_shapes",
                        lambda m, lo, hi: problem.BracketShapes(bracket(m, lo, hi).values))
    grids = np.array([problem._span_maximum(Cw, H, model) for Cw in sets])
    assert len(taken) == tried  # no derivatives: the nested grids only
    assert np.max(np.abs(fast - grids) / grids) < 1e-13


def test_sampled_fraction_bounds_the_sampled_maximum():
    """sampled_fraction(H) <= (sampled maximum) / (maximum) of |f| for trigonometric
    polynomials of degree H: random ones (true maximum by a 20000-phase grid refined by
    trig_max_abs) and the near-worst case cos(H (theta - pi / n)), whose maxima lie
    midway between two samples; and the bound is not loose by more than a factor 2 there."""
    from conductor_cli.engine.harmonic_balance import (
        fourier_basis,
        sampled_fraction,
        trig_grid,
        trig_max_abs,
        trig_sampled_max_abs,
    )

    rng = np.random.default_rng(3)
    for H in (1, 3, 5, 10):
        frac = sampled_fraction(H)
        c = rng.normal(size=(200, 2 * H + 1))
        fine = np.abs(c @ fourier_basis(H, np.linspace(0, 2 * np.pi, 20000)).T).max(axis=1)
        true = np.maximum(trig_max_abs(c, H), fine)
        assert np.all(trig_sampled_max_abs(c, H) >= frac * true)
    for H in (1, 4, 5, 8):  # H divides the n of these: every maximum midway between samples
        frac, n = sampled_fraction(H), trig_grid(H)
        assert n % H == 0
        worst = fourier_basis(H, [np.pi / n]) * 0.0
        worst[0, 2 * H - 1] = np.cos(H * np.pi / n)  # cos(H theta - H pi / n) expanded
        worst[0, 2 * H] = np.sin(H * np.pi / n)
        ratio = trig_sampled_max_abs(worst, H)[0] / trig_max_abs(worst[0], H)
        assert frac <= ratio and 1.0 - ratio > 0.5 * (1.0 - frac)


def test_time_maximum_is_the_largest_peak_not_the_largest_samples_peak():
    """trig_max_abs refines every sampled peak within sampled_fraction of the largest sample:
    on random trigonometric polynomials (H = 1..20) it is never below a 20001-phase grid and
    never above the true maximum (that grid's best phase refined by a bounded search), to
    1e-12; in some of them the maximum lies at a peak whose samples are not the largest (the
    case refining only the largest sample's peak missed, by up to 0.9 % here); a
    half-wave-symmetric series keeps the phase of its largest sample's peak."""
    from scipy.optimize import minimize_scalar

    from conductor_cli.engine.harmonic_balance import fourier_basis, trig_grid, trig_max_abs

    rng = np.random.default_rng(1)
    theta = np.linspace(0, 2 * np.pi, 20001)
    other_peak = 0
    for H in (1, 3, 5, 10, 20):
        B = fourier_basis(H, theta)
        n = trig_grid(H)
        samples = fourier_basis(H, 2 * np.pi * np.arange(n) / n)
        for _ in range(100):
            c = rng.standard_normal((int(rng.integers(1, 30)), 2 * H + 1)) * (
                rng.uniform(0.2, 1.0) ** np.arange(2 * H + 1))
            best, phase = trig_max_abs(c, H, return_phase=True)
            dense = np.abs(c @ B.T)
            assert np.all(best >= dense.max(axis=1) * (1.0 - 1e-12))
            for row, value, at in zip(c, best, theta[np.argmax(dense, axis=1)], strict=True):
                res = minimize_scalar(lambda t, row=row, H=H: -abs(row @ fourier_basis(H, [t])[0]),
                                      bounds=(at - 1e-3, at + 1e-3), method="bounded",
                                      options={"xatol": 1e-12})
                assert value <= -res.fun * (1.0 + 1e-12)
            top = 2 * np.pi * np.argmax(np.abs(c @ samples.T), axis=1) / n
            gap = np.abs(np.angle(np.exp(1j * (phase - top))))
            other_peak += int(np.sum(gap > 2.5 * np.pi / n))
    assert other_peak > 0
    odd = np.zeros(11)
    odd[[1, 2, 5, 6]] = [1.0, 0.3, 0.05, -0.02]  # harmonics 1 and 3 only: f(t + pi) = -f(t)
    n = trig_grid(5)
    values = np.abs(odd @ fourier_basis(5, 2 * np.pi * np.arange(n) / n).T)
    _, phase = trig_max_abs(odd, 5, return_phase=True)
    k = int(np.argmax(values))
    assert abs(np.angle(np.exp(1j * (phase - 2 * np.pi * k / n)))) < 2 * np.pi / n


def test_a_deferred_span_maximum_is_the_one_observables_gives():
    """A problem with defer_span leaves the span maximum out (nan) and with_span_maximum
    adds exactly the value of the problem without it (random orbits of a 3-mode window with
    residual modes); a point that has one, and a one-mode model, are left as they are."""
    from conductor_cli.engine.problem import PeriodicOrbitProblem

    params = ModelParams.from_dict(dict(beam_modes=[60, 61, 62], lock_in_mode=60,
                                        dampers=[{"xi_s": 0.01}], residual_modes=True))
    model = ConductorModel(params)
    deferred = PeriodicOrbitProblem(model, defer_span=True)
    inline = PeriodicOrbitProblem(model)
    rng = np.random.default_rng(5)
    for _ in range(5):
        u = rng.normal(size=deferred.n) / (1.0 + np.arange(deferred.n) % deferred.hb.K)
        u[-2:] = [3.0e5, 3.0e5]  # omega, omega_s
        late = deferred.make_point(u, with_floquet=False)
        assert np.isnan(late.observables.displacement_max)
        done = deferred.with_span_maximum(late)
        now = inline.make_point(u, with_floquet=False)
        assert done.observables == now.observables
        assert deferred.with_span_maximum(done) is done
    one = PeriodicOrbitProblem(ConductorModel(ModelParams()), defer_span=True)
    p = one.make_point(np.concatenate([np.full(one.n - 2, 0.01), [356.0, 356.0]]),
                       with_floquet=False)
    assert one.with_span_maximum(p) is p and np.isfinite(p.observables.displacement_max)


def test_span_maxima_of_many_orbits_at_once_equal_one_at_a_time(monkeypatch):
    """with_span_maxima (the stages of all the orbits in one pass) against
    with_span_maximum one orbit at a time: the same values to 1e-14 (the rounding of the
    batched products), Newton's point accepted as often (the nested grids as rarely),
    points that have one kept as they are; and the clamp motion of a branch's points in one
    call against one point at a time."""
    from conductor_cli.engine import problem as problem_module
    from conductor_cli.engine.harmonic_balance import trig_max_abs
    from conductor_cli.engine.problem import PeriodicOrbitProblem
    from conductor_cli.study.envelope import _clamp_amplitudes

    params = ModelParams.from_dict(dict(beam_modes=[60, 61, 62], lock_in_mode=60,
                                        dampers=[{"xi_s": 0.01}, {"xi_s": 0.97}],
                                        residual_modes=True))
    model = ConductorModel(params)
    deferred = PeriodicOrbitProblem(model, defer_span=True)
    rng = np.random.default_rng(8)
    points = []
    for _ in range(12):
        u = rng.normal(size=deferred.n) / (1.0 + np.arange(deferred.n) % deferred.hb.K)
        u[-2:] = [3.0e5, 3.0e5]
        points.append(deferred.make_point(u, with_floquet=False))
    points[3] = deferred.with_span_maximum(points[3])
    grids = problem_module._nested_grids
    calls = []

    def counted(*args):
        calls.append(1)
        return grids(*args)

    monkeypatch.setattr(problem_module, "_nested_grids", counted)
    together = deferred.with_span_maxima(points)
    batched = len(calls)
    assert together[3] is points[3]
    for p, q in zip(together, points, strict=True):
        alone = deferred.with_span_maximum(q).observables.displacement_max
        assert abs(p.observables.displacement_max - alone) <= 1e-14 * alone
    assert batched == len(calls) - batched < len(points) - 1  # (point 3 kept, not redone)

    class Branch:  # (the points of a branch)
        pass

    branch = Branch()
    branch.points = together
    H, K = deferred.hb.harmonics, deferred.hb.K
    clamp = _clamp_amplitudes(branch, model.S, model.iw, H)
    for value, p in zip(clamp, together, strict=True):
        one_by_one = np.max(trig_max_abs(model.S @ p.z[:-1].reshape(-1, K)[model.iw], H))
        assert abs(value - one_by_one) <= 1e-14 * one_by_one


def test_span_maximum_refines_only_candidates_and_equals_the_full_refinement(monkeypatch):
    """The span maximum refines the time maximum only at grid points whose sampled one is
    within sampled_fraction of the largest: the same value as refining all 401, to the
    rounding of the batched products (30 random coefficient sets of a 3-mode window with
    residual modes), with few candidates; a non-finite row gives nan, not an error."""
    from conductor_cli.engine import harmonic_balance, problem

    params = ModelParams.from_dict(dict(beam_modes=[60, 61, 62], lock_in_mode=60,
                                        dampers=[{"xi_s": 0.01}], residual_modes=True))
    model = ConductorModel(params)
    H, rng = 5, np.random.default_rng(11)
    scale = np.ones((model.N, 1))
    scale[3:] = 0.01
    sets = [scale * rng.normal(size=(model.N, 2 * H + 1)) / (1.0 + np.arange(2 * H + 1))
            for _ in range(30)]
    real = problem.trig_max_abs
    first = []  # rows of each set's first time-maximum refinement (the grid's candidates)

    def counted(c, *args, **kw):
        first.append(np.atleast_2d(c).shape[0])
        return real(c, *args, **kw)

    def span_max(Cw):
        first.clear()
        out = problem._span_maximum(Cw, H, model)
        return out, first[0]

    monkeypatch.setattr(problem, "trig_max_abs", counted)
    pruned = [span_max(Cw) for Cw in sets]
    monkeypatch.setattr(problem, "sampled_fraction", lambda H: -np.inf)  # every point
    full = [span_max(Cw) for Cw in sets]
    xi, _ = model.span_grid
    a, b = np.array([v for v, _ in pruned]), np.array([v for v, _ in full])
    assert np.max(np.abs(a - b) / b) <= 1e-15  # (rounding of the batch products)
    assert all(n == len(xi) for _, n in full)
    assert max(n for _, n in pruned) < 40
    assert harmonic_balance.sampled_fraction(H) > 0.98
    rows = np.ones((5, 2 * H + 1))
    assert problem._largest_time_maximum(rows, H)[:2] == (0, pytest.approx(
        harmonic_balance.trig_max_abs(rows[0], H), rel=1e-15))
    rows[2, 0] = np.nan  # a non-finite row: all rows refined, the value is nan (no error)
    assert np.isnan(problem._largest_time_maximum(rows, H)[1])
