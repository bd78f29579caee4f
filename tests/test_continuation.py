"""Periodic-orbit continuation checked against independent methods.

- harmonic-balance (HB) orbits against single shooting (adaptive RK + Newton) and against
  direct time integration started on the orbit and run until steady;
- Magnus monodromy multipliers against the variational equations integrated by DOP853;
- spectral convergence in the number of harmonics, fitted from refinement;
- fourth-order convergence of the Magnus monodromy, fitted from refinement;
- located folds and torus points against the multipliers computed by shooting there.
"""

from __future__ import annotations

import numpy as np
import pytest

from conductor_cli.engine.case import Case
from conductor_cli.engine.families import compute_families
from conductor_cli.engine.floquet import (
    MAGNUS_ORDERS,
    batched_expm,
    floquet_from_monodromy,
    magnus_monodromy,
)
from conductor_cli.engine.problem import PeriodicOrbitProblem
from conductor_cli.engine.settings import SolverSettings
from conductor_cli.engine.shooting import monodromy_by_variational_equations, shoot_periodic_orbit
from conductor_cli.engine.stepper import continue_periodic_orbits
from conductor_cli.engine.time_integration import simulate_to_steady_state
from conductor_cli.model.equations import ConductorModel
from conductor_cli.model.params import ModelParams


@pytest.fixture(scope="module")
def default_families():
    params = ModelParams()
    branches = compute_families(Case(params, (300.0, 450.0)))
    return params, {b.family: b for b in branches}, branches


def _sample_points(branch, count):
    """``count`` regular points (no Hopf, fold or other located point) along the branch."""
    pts = [
        p
        for p in branch.points
        if p.observables.amplitude > 0 and p.regular
    ]
    idx = np.unique(np.linspace(0, len(pts) - 1, count).round().astype(int))
    return [pts[i] for i in idx]


def _fold(branch):
    return next(p for p in branch.points if p.bifurcation == "fold")


@pytest.mark.xdist_group("test_continuation")  # the module fixture computed once
def test_default_parameters_have_two_labelled_families(default_families):
    _, fams, branches = default_families
    assert sorted(fams) == ["lock-in", "wake"] and len(branches) == 2
    for b in branches:
        assert b.status == "range_end"
        assert b.data["bifurcation"].iloc[0] == "hopf"
        assert b.data["amplitude"].iloc[0] == 0.0
        assert set(b.data["bifurcation"]) <= {
            "",
            "fold",
            "torus",
            "period_doubling",
            "branch_point",
            "hopf",
        }
    lock, wake = fams["lock-in"].data, fams["wake"].data
    peak = lock.loc[lock["amplitude"].idxmax()]
    # lock-in: response frequency locked near the conductor's (~356) while omega_s is far off
    assert abs(peak["omega"] - 356.0) < 2.0 and peak["omega_s"] - peak["omega"] > 20
    # wake family: frequency follows omega_s; amplitude an order of magnitude smaller
    assert np.all(np.abs(wake["omega"] - wake["omega_s"]) < 0.02 * wake["omega_s"])
    assert wake["amplitude"].max() < 0.1 * lock["amplitude"].max()
    # the lock-in family is unstable from its (subcritical) Hopf point up to the fold, stable after
    fold_row = lock.index[lock["bifurcation"] == "fold"][0]
    assert not lock.loc[1 : fold_row - 1, "stable"].any()
    assert lock.loc[fold_row + 1 :, "stable"].all()


def _near_fold(branch):
    """The regular point nearest to the fold (the fold itself is singular at fixed omega_s)."""
    fold = _fold(branch)
    regular = [p for p in branch.points if p.regular]
    return min(regular, key=lambda p: abs(p.omega_s - fold.omega_s)
               + abs(p.observables.amplitude - fold.observables.amplitude))


@pytest.mark.xdist_group("test_continuation")
def test_hb_orbits_match_shooting(default_families):
    from scipy.integrate import solve_ivp

    params, fams, _ = default_families
    model = ConductorModel(params)
    checked = 0
    for branch in fams.values():
        extra = [_near_fold(branch)] if branch.family == "lock-in" else []
        for p in _sample_points(branch, 5) + extra:
            shot = shoot_periodic_orbit(model, p.states([0.0])[:, 0], p.period, p.omega_s)
            assert shot.converged, shot.message
            assert abs(shot.period - p.period) <= 1e-9 * p.period
            # amplitude of the shooting orbit from a dense, independent sampling
            t = np.linspace(0, shot.period, 4001)
            sol = solve_ivp(lambda _t, x, ws=p.omega_s: model.rhs(x, ws), (0, shot.period),
                            shot.x0, method="DOP853", rtol=1e-12, atol=1e-14, t_eval=t)
            amp = np.max(np.abs(sol.y[model.lock_in_index]))
            assert abs(amp - p.observables.amplitude) <= 1e-6 * p.observables.amplitude
            checked += 1
    assert checked >= 11
    fold = _fold(fams["lock-in"])
    assert abs(_near_fold(fams["lock-in"]).omega_s - fold.omega_s) < 0.01 * fold.omega_s


@pytest.mark.xdist_group("test_continuation")
def test_floquet_multipliers_match_variational_equations(default_families):
    params, fams, _ = default_families
    model = ConductorModel(params)
    for branch in fams.values():
        for p in _sample_points(branch, 4):
            shot = shoot_periodic_orbit(model, p.states([0.0])[:, 0], p.period, p.omega_s)
            mono = monodromy_by_variational_equations(model, shot.x0, shot.period, p.omega_s)
            reference = floquet_from_monodromy(mono).multipliers
            ours = p.floquet.multipliers
            # pair each of ours with the nearest reference multiplier (one-to-one)
            remaining = list(reference)
            for mu in ours:
                k = int(np.argmin([abs(mu - r) for r in remaining]))
                assert abs(mu - remaining.pop(k)) < 1e-6
            assert p.floquet.trivial_multiplier_error < 1e-6


@pytest.mark.xdist_group("test_continuation")
@pytest.mark.parametrize("family", ["lock-in", "wake"])
def test_stable_points_agree_with_time_integration(default_families, family):
    """Started on the HB orbit and integrated until steady (not for a fixed time)."""
    params, fams, _ = default_families
    branch = fams[family]
    stable = [p for p in branch.points if p.floquet.stable and p.observables.amplitude > 0]
    chosen = [stable[i] for i in np.unique(np.linspace(0, len(stable) - 1, 3).round().astype(int))]
    if family == "lock-in":
        fold = _fold(branch)
        near = [p for p in stable if abs(p.omega_s - fold.omega_s) < 0.01 * fold.omega_s]
        assert near, "no stable point within 1% of the fold"
        chosen.append(near[0])
    for p in chosen:
        steady = simulate_to_steady_state(
            params,
            p.omega_s,
            x0=p.states([0.0])[:, 0],
            tol=1e-9,
            window=3,
            chunk_periods=20,
            max_time=40 * p.period,
        )
        assert steady.converged, steady.reason
        amp = p.observables.amplitude
        assert abs(steady.amplitude - amp) <= 1e-5 * amp
        assert abs(steady.period - p.period) <= 1e-7 * p.period


@pytest.mark.xdist_group("test_continuation")
def test_harmonic_convergence_is_spectral_and_default_is_converged(default_families):
    """Amplitude error against H=24 decays exponentially: fit log(err) = a - b H.

    The model's nonlinearities are odd and the orbits half-wave symmetric, so only odd
    harmonics are present: refinement is measured over odd H. The default H=10 is then
    compared with H=20 at every regular point of both families (but the three next to each
    Hopf point, where the orbit at fixed omega_s is ill-conditioned: amplitude ~
    sqrt(omega_s - omega_H))."""
    params, fams, _ = default_families
    model = ConductorModel(params)

    def amplitude(problem, p):
        C = problem.hb.resample(p.coefficients, problem.hb.harmonics)
        z, ok, _ = problem.correct_fixed(problem.hb.join(C, p.omega), p.omega_s)
        assert ok
        return problem.observables(z, p.omega_s).amplitude

    ref_problem = PeriodicOrbitProblem(model, SolverSettings(harmonics=24), omega_ref=356.0)
    lock = fams["lock-in"]
    big = lock.data["amplitude"].max()
    sample = [p for p in _sample_points(lock, 7) if p.observables.amplitude > 0.05 * big]
    assert len(sample) >= 4
    for p in sample:
        ref = amplitude(ref_problem, p)
        Hs = np.array([3, 5, 7])
        errs = []
        for H in Hs:
            pr = PeriodicOrbitProblem(model, SolverSettings(harmonics=int(H)), omega_ref=356.0)
            errs.append(abs(amplitude(pr, p) - ref) / ref)
        slope = np.polyfit(Hs, np.log(errs), 1)[0]
        assert slope < -2.0, f"not spectral: log-error slope {slope:.2f} per harmonic"
        assert max(errs) > 1e-13  # the fit measured truncation, not round-off
    pr20 = PeriodicOrbitProblem(model, SolverSettings(harmonics=20), omega_ref=356.0)
    checked = 0
    for branch in fams.values():
        regular = [p for p in branch.points if p.regular
                   and p.observables.amplitude > 0][3:]
        for p in regular:
            a10 = p.observables.amplitude
            assert abs(amplitude(pr20, p) - a10) < 1e-6 * a10, p.omega_s
            checked += 1
    assert checked > 60


@pytest.mark.xdist_group("test_continuation")
@pytest.mark.parametrize("order", MAGNUS_ORDERS)
def test_magnus_monodromy_has_its_order(default_families, order):
    """The fitted convergence order of each Magnus integrator on a lock-in orbit of the
    default problem, against the same integrator at 2048 steps."""
    params, fams, _ = default_families
    model = ConductorModel(params)
    p = _sample_points(fams["lock-in"], 3)[1]
    C = p.coefficients
    H = (C.shape[1] - 1) // 2
    from conductor_cli.engine.harmonic_balance import fourier_basis

    def jac(times):
        return model.jacobian(C @ fourier_basis(H, p.omega * times).T, p.omega_s)

    scaling = np.ones(model.n_states)
    scaling[: model.d] = p.omega
    ref = magnus_monodromy(jac, p.period, 2048, scaling, order=order)
    steps = np.array([16, 32, 64, 128]) if order == 4 else np.array([8, 12, 16, 24])
    errs = [np.max(np.abs(magnus_monodromy(jac, p.period, int(m), scaling, order=order) - ref))
            for m in steps]
    fitted = -np.polyfit(np.log(steps), np.log(errs), 1)[0]
    assert order - 0.3 < fitted < order + 0.5, f"Magnus order {fitted:.2f}, expected {order}"


def test_sixth_order_magnus_on_a_closed_form():
    """Phi' = A(t) Phi with A(t) = [[0, 1], [-(1 + eps cos t), 0]] has no closed form, but
    A(t) = R(t) B R(t)^T with a rotation R(t) = expm(W t) does: Phi(t) = R(t) expm((B - W) t)
    (substitute Phi = R Y: Y' = (B - W) Y). Both orders converge to it at their rates, and
    order 6 with 64 steps is more accurate than order 4 with 256."""
    from scipy.linalg import expm

    W = np.array([[0.0, -1.3, 0.2], [1.3, 0.0, -0.7], [-0.2, 0.7, 0.0]])
    B = np.array([[-0.4, 2.0, 0.1], [-3.0, 0.3, 1.0], [0.5, -1.0, -0.2]])

    def jac(times):
        R = np.stack([expm(W * t) for t in times])
        return R @ B @ np.swapaxes(R, -1, -2)

    T = 2.0
    exact = expm(W * T) @ expm((B - W) * T)

    def err(steps, order):
        return np.max(np.abs(magnus_monodromy(jac, T, steps, order=order) - exact))

    for order in MAGNUS_ORDERS:
        steps = np.array([16, 32, 64])
        fitted = -np.polyfit(np.log(steps), np.log([err(m, order) for m in steps]), 1)[0]
        assert order - 0.3 < fitted < order + 0.5, (order, fitted)
    assert err(64, 6) < err(256, 4)


def test_batched_expm_matches_scipy():
    from scipy.linalg import expm

    rng = np.random.default_rng(1)
    mats = rng.normal(size=(5, 6, 6)) * np.array([0.01, 0.3, 1.0, 5.0, 40.0])[:, None, None]
    ours = batched_expm(mats)
    for m, e in zip(mats, ours, strict=True):
        ref = expm(m)
        assert np.max(np.abs(e - ref)) <= 1e-11 * np.max(np.abs(ref))


@pytest.mark.parametrize("norm", [1e-6, 0.01, 0.07, 0.17, 0.3, 0.5, 2.0])
def test_batched_expm_degree_follows_the_norm_at_rounding_accuracy(norm):
    """The Taylor degree adapts to the scaled 1-norm (taylor_degree) and the Paterson-
    Stockmeyer polynomial keeps exp(M) at rounding level against scipy's Pade expm."""
    from math import factorial

    from scipy.linalg import expm

    from conductor_cli.engine.floquet import UNIT_ROUNDOFF, taylor_degree

    rng = np.random.default_rng(3)
    mats = rng.normal(size=(16, 24, 24))
    mats *= norm / np.max(np.sum(np.abs(mats), axis=-2))
    for m, e in zip(mats, batched_expm(mats), strict=True):
        ref = expm(m)
        assert np.max(np.abs(e - ref)) <= 1e-14 * np.max(np.abs(ref))
    x = min(norm, 0.5)
    m = taylor_degree(x)
    tail = sum(x**k / factorial(k) for k in range(m + 1, m + 40))  # the omitted terms
    assert tail <= UNIT_ROUNDOFF  # the bound holds for the scalar series
    if m > 1:  # and m is the smallest degree whose bound does
        assert x**m / factorial(m) > UNIT_ROUNDOFF
    assert taylor_degree(0.5) == 14 and taylor_degree(0.07) < taylor_degree(0.17) < 14


@pytest.mark.xdist_group("test_continuation")
def test_fold_and_torus_are_located_and_confirmed_by_shooting(default_families):
    params, fams, _ = default_families
    model = ConductorModel(params)
    lock = fams["lock-in"]
    records = {r.type: r for r in lock.bifurcations}
    for kind in ("fold", "torus"):
        lo, hi = records[kind].omega_s_bracket
        assert hi - lo <= 1e-6 * records[kind].omega_s
    fold = _fold(lock)
    torus = next(p for p in lock.points if p.bifurcation == "torus")
    # fold: a second real multiplier at 1, seen by shooting's own monodromy
    shot = shoot_periodic_orbit(model, fold.states([0.0])[:, 0], fold.period, fold.omega_s)
    mu = np.sort(np.abs(shot.floquet.multipliers - 1.0))
    assert mu[0] < 1e-6 and mu[1] < 1e-5
    # fold is the omega_s extremum of the branch
    assert fold.omega_s >= lock.data["omega_s"].max() - 1e-9
    # torus: a complex pair on the unit circle
    shot = shoot_periodic_orbit(model, torus.states([0.0])[:, 0], torus.period, torus.omega_s)
    cplx = shot.floquet.multipliers[np.abs(shot.floquet.multipliers.imag) > 1e-6]
    assert cplx.size and np.min(np.abs(np.abs(cplx) - 1.0)) < 1e-6


@pytest.mark.xdist_group("test_continuation")
def test_hopf_points_are_eigenvalue_crossings(default_families):
    params, fams, _ = default_families
    model = ConductorModel(params)
    for b in fams.values():
        ws = b.data["omega_s"].iloc[0]
        omega = b.data["omega"].iloc[0]
        lam = np.linalg.eigvals(model.jacobian(np.zeros(model.n_states), ws))
        nearest = lam[np.argmin(np.abs(lam - 1j * omega))]
        assert abs(nearest.real) < 1e-8 and abs(nearest.imag - omega) < 1e-8 * omega


def test_generator_yields_points_and_stops_at_max_points():
    params = ModelParams()
    model = ConductorModel(params)
    settings = SolverSettings(max_points=5)
    problem = PeriodicOrbitProblem(model, settings, omega_ref=356.0)
    branches = compute_families(Case(params, (300.0, 450.0), SolverSettings(max_points=5)))
    assert all(b.status == "max_points" for b in branches)
    for b in branches:
        # a Hopf-started branch: the Hopf row + max_points points; a branch from an interior
        # start (the lock-in starts, tried because no stable lock-in branch was traced within
        # max_points) is continued both ways: the start + max_points points each way
        from_hopf = b.data["bifurcation"].iloc[0] == "hopf"
        assert len(b.data) <= (6 if from_hopf else 11), (b.family, len(b.data))
    assert sum(b.data["bifurcation"].iloc[0] == "hopf" for b in branches) == 2
    start = branches[0].points[1]
    gen = continue_periodic_orbits(problem, start, start.tangent, (300.0, 450.0))
    pts = []
    with pytest.raises(StopIteration) as stop:
        while True:
            pts.append(next(gen))
    assert stop.value.value[0] == "max_points"
    assert len(pts) == 5


def test_narrow_range_ends_exactly_at_range_bounds():
    params = ModelParams()
    branches = compute_families(Case(params, (400.0, 430.0)))
    lock = next(b for b in branches if b.family == "lock-in")
    assert lock.status == "range_end"
    assert lock.data["omega_s"].iloc[-1] == pytest.approx(400.0, abs=1e-12)
    assert lock.data["omega_s"].between(400.0, 430.0).all()


def test_time_integration_start_is_deduplicated_and_starts_hopf_free_ranges():
    params = ModelParams()
    # 320 lies on the lock-in family (its low-omega_s, wake-following end): no new branch
    branches = compute_families(Case(params, (300.0, 450.0), start_omega_s=(320.0,)))
    assert len(branches) == 2 and all(b.start["kind"] == "hopf" for b in branches)
    # no Hopf point in [300, 340]: a time-integration start at the midpoint traces the family
    # both ways (given explicitly: by default the family would now come from the Hopf point
    # at 424.25, beyond the range, and be traced into it; that start is then a duplicate)
    branches = compute_families(Case(params, (300.0, 340.0), start_omega_s=(320.0,)))
    assert len(branches) == 1
    b = branches[0]
    assert b.start["kind"] == "time_integration" and b.status == "range_end"
    assert b.data["omega_s"].min() == pytest.approx(300.0) and b.data[
        "omega_s"
    ].max() == pytest.approx(340.0)
    # it is the same orbit family as the full-range lock-in branch at omega_s = 300
    full = next(x for x in compute_families(Case(params, (300.0, 450.0))) if x.family == "lock-in")
    a300 = full.data.loc[full.data["omega_s"].idxmin(), "amplitude"]
    assert b.data.loc[b.data["omega_s"].idxmin(), "amplitude"] == pytest.approx(a300, rel=1e-8)


@pytest.mark.xdist_group("test_continuation")
def test_branch_returning_to_zero_amplitude_ends_at_its_hopf_point(default_families):
    """The wake family traced backwards from a middle point comes back to the Hopf point it
    was born at: status hopf_end, a final zero-amplitude 'hopf' row at that Hopf point, the
    amplitudes of the last regular points falling towards it."""
    from conductor_cli.engine.branch import trace_branch

    params, fams, _ = default_families
    wake = fams["wake"]
    problem = PeriodicOrbitProblem(ConductorModel(params), SolverSettings(), omega_ref=356.0)
    start = _sample_points(wake, 5)[2]
    branch, points = trace_branch(problem, start, -start.tangent, (300.0, 450.0))
    assert branch.status == "hopf_end", branch.reason
    end = points[-1]
    assert end.bifurcation == "hopf" and end.observables.amplitude == 0.0
    born = wake.data.iloc[0]
    assert end.omega_s == pytest.approx(born["omega_s"], rel=1e-10)
    assert end.omega == pytest.approx(born["omega"], rel=1e-10)
    # the amplitudes decrease towards it: the last four regular points fall to the Hopf row
    # (how near the last one lies to the Hopf point is the step control's choice)
    amps = branch.data["amplitude"].to_numpy()
    assert np.all(np.diff(amps[-5:]) < 0)
    assert amps[-2] < amps[0]


def test_progress_reports_every_point_from_the_stepper():
    events = []
    settings = SolverSettings(max_points=5)
    branches = compute_families(Case(ModelParams(), (300.0, 450.0), settings),
                                progress=events.append)
    for b in branches:
        mine = [e for e in events if e.branch == b.branch_id]
        if b.points[0].bifurcation != "hopf":
            # an interior (lock-in) start traced both ways: one event per point each trace
            # yielded (the shared start twice), counted on across the two traces
            counts = [e.points for e in mine]
            assert counts == sorted(counts) and counts[-1] == len(b.points)
            assert len(mine) == len(b.points) + 1
            assert {e.omega_s for e in mine} == {p.omega_s for p in b.points}
            continue
        # one event per point the stepper yielded (the prepended Hopf row is counted, not sent)
        assert [e.points for e in mine] == list(range(2, len(b.points) + 1))
        assert [e.omega_s for e in mine] == [p.omega_s for p in b.points[1:]]
        assert all(e2.elapsed_s >= e1.elapsed_s for e1, e2 in zip(mine, mine[1:], strict=False))


def test_larger_steps_outside_the_range_reach_the_same_branches_in_fewer_steps(monkeypatch):
    """solver.step_max_outside: the envelope job of mode 2 on the small span of
    tests/test_envelope.py, whose lock-in branch comes from a Hopf point outside the mode's
    range and is traced there for hundreds of steps, gives the same branch with four times
    the step before it meets the range (every orbit of one lies on the other, both ways), in
    fewer steps; the setting is left out of the digest when unset."""
    from dataclasses import replace

    from conductor_cli.engine import stepper
    from conductor_cli.engine.families import _on_existing_branch, compute_families
    from conductor_cli.engine.problem import PeriodicOrbitProblem
    from conductor_cli.engine.settings import SolverSettings
    from conductor_cli.study.envelope import envelope_study
    from conductor_cli.study.schema import parse_study
    from tests.test_envelope import small_span

    mode_study, modes = envelope_study(parse_study(small_span()))
    assert modes[0].j == 2
    case = mode_study.case(0)
    steps = []
    real = stepper._step
    monkeypatch.setattr(stepper, "_step", lambda *a: steps.append(1) or real(*a))
    runs = {}
    for outside in (None, 2.0):
        steps.clear()
        settings = replace(case.settings, step_max_outside=outside)
        runs[outside] = (compute_families(replace(case, settings=settings)), len(steps))
    (base, n_base), (fast, n_fast) = runs[None], runs[2.0]
    assert {s.kind for s in base.starts} == {"hopf"} and len(base) == len(fast) == 1
    assert base.params == fast.params
    problem = PeriodicOrbitProblem(ConductorModel(base.params), case.settings)
    for ours, theirs in ((base, fast), (fast, base)):
        points = [p for b in ours for p in b.points if p.bifurcation == ""]
        assert len(points) > 100
        assert all(_on_existing_branch(problem, list(theirs), p) for p in points)
    assert n_fast < 0.8 * n_base
    assert "step_max_outside" not in SolverSettings().to_dict()
    assert SolverSettings.from_dict(SolverSettings(step_max_outside=2.0).to_dict()) == \
        SolverSettings(step_max_outside=2.0)


def test_magnus_monodromy_in_chunks_equals_the_whole_period(monkeypatch):
    """Taking the Jacobian samples a few steps at a time (large systems: memory) gives the
    monodromy of the whole-period evaluation to rounding (a random 12-state periodic system,
    chunks of 3 of 64 steps, one of them short)."""
    import conductor_cli.engine.floquet as floquet

    rng = np.random.default_rng(5)
    A0, A1 = rng.normal(size=(12, 12)), 0.3 * rng.normal(size=(12, 12))

    def jac(t):
        return A0[None] + np.cos(3.0 * t)[:, None, None] * A1[None]

    whole = floquet.magnus_monodromy(jac, 2 * np.pi / 3.0, 64)
    monkeypatch.setattr(floquet, "MONODROMY_CHUNK_BYTES", 3 * 2 * 8 * 12 * 12)
    chunked = floquet.magnus_monodromy(jac, 2 * np.pi / 3.0, 64)
    assert not np.array_equal(whole, chunked)  # a different order of products
    assert np.max(np.abs(chunked - whole)) < 1e-12 * np.max(np.abs(whole))


def _counted_chord_setup(default_families, monkeypatch):
    """(a counter of harmonic-balance Jacobians, the default problem, every 8th regular
    point of the default lock-in branch) for the chord-step tests."""
    calls = {"jacobian": 0}
    full = PeriodicOrbitProblem.residual_and_jacobian

    def counted(self, *args):
        calls["jacobian"] += 1
        return full(self, *args)

    monkeypatch.setattr(PeriodicOrbitProblem, "residual_and_jacobian", counted)
    params, families, _ = default_families
    problem = PeriodicOrbitProblem(ConductorModel(params), omega_ref=356.0)
    points = [p for p in families["lock-in"].points if p.tangent is not None and p.regular][::8]
    return calls, problem, points


@pytest.mark.xdist_group("test_continuation")
def test_chord_last_update_gives_the_newton_orbit_with_fewer_jacobians(default_families,
                                                                        monkeypatch):
    """The corrector's last update by the factors at hand (PeriodicOrbitProblem._chord_ends):
    along a default branch, every arclength step and every fixed-omega_s correction
    converges (or not) as full Newton does (CHORD_MARGIN = 0 turns the chord off), within
    1e-12 of the orbit's size, in the same number of iterations, with the same tangent to
    1e-10 (refined at the new orbit: from the older factors alone it is 1e-6 off, which
    moved a located fold by 1e-6) and the same bordered-determinant sign, and with fewer
    Jacobians."""
    import conductor_cli.engine.problem as problem_module

    calls, problem, points = _counted_chord_setup(default_families, monkeypatch)
    assert len(points) >= 5

    def corrected(margin):
        monkeypatch.setattr(problem_module, "CHORD_MARGIN", margin)
        calls["jacobian"] = 0
        out = []
        for p in points:
            res = problem.correct_arclength(p.u + 0.05 * p.tangent, p.tangent)
            z, ok, it = problem.correct_fixed(p.z * (1.0 + 1e-4), p.omega_s)
            out.append((res.converged, res.iterations, res.u, ok, it, z, res.tangent,
                        res.bordered_sign))
        return out, calls["jacobian"]

    margin = problem_module.CHORD_MARGIN
    plain, plain_jacobians = corrected(0.0)
    chord, chord_jacobians = corrected(margin)
    for (c1, i1, u1, ok1, it1, z1, t1, s1), (c2, i2, u2, ok2, it2, z2, t2, s2) in zip(
            plain, chord, strict=True):
        assert c1 and c2 and i1 == i2 and s1 == s2 and ok1 == ok2 and it1 == it2
        assert problem.wnorm(u1 - u2) <= 1e-12 * problem.wnorm(u1)
        assert problem.wnorm(t1 - t2) <= 1e-10
        if ok1:  # (the smallest orbit, next to the Hopf point, is too far from its guess)
            assert problem.orbit_norm(z1 - z2) <= 1e-12 * problem.orbit_norm(z1)
    assert sum(ok for _, _, _, ok, *_ in plain) >= len(points) - 1
    assert chord_jacobians < plain_jacobians


@pytest.mark.xdist_group("test_continuation")
def test_first_update_chord_from_a_close_guess(default_families, monkeypatch):
    """A corrector whose first update is below sqrt(newton_tol) of the orbit ends with a
    chord step after it (PeriodicOrbitProblem._chord_ends with no update before): from a
    guess 1e-7 (relative) off the orbit of each step, on the step's hyperplane, one
    Jacobian instead of two, the orbit to 1e-12, the tangent to 1e-10 and the bordered
    determinant's sign as full Newton's from that guess (CHORD_MARGIN = 0), and the orbit
    within the Newton tolerance of the step's from the tangent predictor."""
    import conductor_cli.engine.problem as problem_module

    calls, problem, points = _counted_chord_setup(default_families, monkeypatch)
    rng = np.random.default_rng(7)
    monkeypatch.setattr(problem_module, "CHORD_MARGIN", 0.0)
    exact = [problem.correct_arclength(p.u + 0.05 * p.tangent, p.tangent) for p in points]
    guesses = []
    for p, res in zip(points, exact, strict=True):
        assert res.converged
        w2t = problem.weights**2 * p.tangent
        d = rng.standard_normal(res.u.size) / problem.weights
        d -= p.tangent * float(w2t @ d)  # on the hyperplane
        guesses.append(res.u + 1e-7 * problem.wnorm(res.u) / problem.wnorm(d) * d)

    def corrected(margin):
        monkeypatch.setattr(problem_module, "CHORD_MARGIN", margin)
        calls["jacobian"] = 0
        out = [problem.correct_arclength(g, p.tangent) for g, p in zip(guesses, points,
                                                                        strict=True)]
        return out, calls["jacobian"]

    plain, n_plain = corrected(0.0)
    chord, n_chord = corrected(1.0)
    assert n_plain == 2 * len(points) and n_chord == len(points)
    for a, b, e in zip(plain, chord, exact, strict=True):
        assert a.converged and b.converged and a.iterations == b.iterations == 2
        assert problem.wnorm(b.u - a.u) <= 1e-12 * problem.wnorm(a.u)
        assert problem.wnorm(b.u - e.u) <= 2 * problem.settings.newton_tol * problem.wnorm(e.u)
        assert problem.wnorm(b.tangent - a.tangent) <= 1e-10
        assert b.bordered_sign == a.bordered_sign


@pytest.mark.parametrize("previous, order", [(0, 2), (1, 3), (2, 4)])
def test_predictor_guess_error_converges_at_its_order(previous, order):
    """stepper.predictor_guess on a smooth curve (a helix in a weighted norm, the previous
    points a step h and 2h behind): the distance from the guess to where the curve meets the
    step's hyperplane falls as h^(m+2) with m previous points (m = 0: the tangent
    predictor), fitted over h = 0.2 ... 0.025."""
    from types import SimpleNamespace

    from scipy.optimize import brentq

    from conductor_cli.engine.stepper import predictor_guess

    weights = np.array([1.0, 2.0, 0.5, 1.5])
    problem = SimpleNamespace(weights=weights)

    def curve(s):
        return np.array([np.cos(s), np.sin(s), 0.3 * s + 0.1 * s**2, np.sin(2.0 * s) / 3.0])

    def wnorm(v):
        return float(np.linalg.norm(weights * v))

    u = curve(0.0)
    d = (curve(1e-6) - curve(-1e-6)) / 2e-6
    t = d / wnorm(d)
    w2t = weights**2 * t
    errors, hs = [], np.array([0.2, 0.1, 0.05, 0.025])
    for h in hs:
        before = tuple(curve(-k * h) for k in range(1, previous + 1))
        ds = h * wnorm(d)
        s_star = brentq(lambda s, ds=ds: float(w2t @ (curve(s) - u)) - ds, 0.0, 3.0 * h,
                        xtol=1e-15, rtol=1e-15)
        guess = predictor_guess(problem, u, t, before, ds)
        assert abs(float(w2t @ (guess - u)) - ds) <= 1e-12  # on the hyperplane
        errors.append(wnorm(guess - curve(s_star)))
    slope = np.polyfit(np.log(hs), np.log(errors), 1)[0]
    assert abs(slope - order) < 0.25, (slope, errors)


@pytest.mark.xdist_group("test_continuation")
def test_step_falls_back_to_the_tangent_predictor(default_families, monkeypatch):
    """Where the corrector fails from the polynomial guess (here a guess thrown far off),
    the step is corrected from the tangent predictor on the same hyperplane before its size
    is halved: the same orbit and step size as with the tangent predictor alone."""
    import conductor_cli.engine.stepper as stepper

    params, families, _ = default_families
    problem = PeriodicOrbitProblem(ConductorModel(params), omega_ref=356.0)
    points = [p for p in families["lock-in"].points if p.tangent is not None and p.regular]
    prev, before = points[10], (points[9].u, points[8].u)
    plain = stepper._step(problem, prev, 0.05)
    monkeypatch.setattr(stepper, "predictor_guess",
                        lambda problem, u, t, before, ds: u + ds * t + 1e3 * np.abs(u))
    fallen = stepper._step(problem, prev, 0.05, before)
    assert plain is not None and fallen is not None
    assert fallen.ds == plain.ds and not fallen.rejected
    assert problem.wnorm(fallen.result.u - plain.result.u) <= 1e-12 * problem.wnorm(plain.result.u)


def test_predictor_guess_keeps_the_tangent_predictor_for_a_wild_fit():
    """A previous point far off the tangent (here 10 step lengths to the side) would put the
    polynomial guess more than ds / 2 from the tangent predictor: the tangent predictor is
    returned as it is; so is it for a previous point that is not behind u."""
    from types import SimpleNamespace

    from conductor_cli.engine.stepper import predictor_guess

    problem = SimpleNamespace(weights=np.ones(3))
    u, t, ds = np.zeros(3), np.array([1.0, 0.0, 0.0]), 0.1
    lin = u + ds * t
    wild = (u - ds * t + np.array([0.0, 10 * ds, 0.0]),)
    assert np.array_equal(predictor_guess(problem, u, t, wild, ds), lin)
    ahead = (u + ds * t,)
    assert np.array_equal(predictor_guess(problem, u, t, ahead, ds), lin)
    mild = (u - ds * t + np.array([0.0, 0.01 * ds, 0.0]),)
    guess = predictor_guess(problem, u, t, mild, ds)
    assert not np.array_equal(guess, lin) and abs(guess[0] - ds) < 1e-15
