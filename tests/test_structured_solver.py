"""The structured (block diagonal + low rank) harmonic-balance solver against the dense one.

- the structured Jacobian is the dense Jacobian, entry by entry (1 and 2 dampers, lift scaled
  with the wind speed so that every omega_s term is present);
- bordered and fixed-omega_s solves agree with dense LU to ~1e-12 relative, with the same
  sign of the determinant, at N = 8, 16, 32 with 1 and 2 dampers;
- whole families traced with either solver agree to 1e-9 (amplitude, period, omega_s, the
  located folds and torus points) with identical stability flags (N = 8 here; N = 16, 32 in
  bench/run.py solver).
"""

from __future__ import annotations

import numpy as np
import pytest

from conductor_cli.engine.case import Case
from conductor_cli.engine.families import compute_families
from conductor_cli.engine.harmonic_balance import HarmonicBalance
from conductor_cli.engine.linear_solver import (
    dense_matrix,
    factor_structured,
    resolve_linear_solver,
    solve_structured,
)
from conductor_cli.engine.problem import PeriodicOrbitProblem
from conductor_cli.engine.settings import SolverSettings
from conductor_cli.engine.structured_jacobian import (
    bordered,
    structured_jacobian,
    without_frequency,
    without_parameter,
)
from conductor_cli.model.equations import ConductorModel
from conductor_cli.model.params import ModelParams, ParameterError


def _params(N: int, dampers: int) -> ModelParams:
    if dampers == 1:
        return ModelParams.from_dict({"beam_modes": N, "dampers": [{"xi_s": 0.13,
                                                                   "gamma": 1e4}]})
    return ModelParams.from_dict({"beam_modes": N, "lock_in_mode": 2, "dampers": [
        {"xi_s": 0.05}, {"xi_s": 0.9, "alpha_1": 0.02, "gamma": 50.0}]})


def _orbit_like_state(hb: HarmonicBalance, rng) -> np.ndarray:
    """A lock-in-like harmonic-balance state: w_j ~ 0.2 cos, wake q ~ 0.3 sin, all other
    coefficients small and random (the Jacobian's every term is exercised)."""
    m = hb.model
    C = 1e-3 * rng.normal(size=(hb.n_states, hb.K)) / (1.0 + np.arange(hb.K))
    C[m.j, 1] = 0.2
    C[m.iq, 2] = 0.3
    omega = 357.0
    C[m.d:] *= omega
    return hb.join(C, omega)


@pytest.mark.parametrize("dampers", [1, 2])
def test_structured_jacobian_is_the_dense_jacobian(dampers):
    rng = np.random.default_rng(3)
    model = ConductorModel(_params(4, dampers).with_values({"lift_reference_omega_s": 380.0}))
    hb = HarmonicBalance(model, 4, 20)
    z = rng.normal(size=hb.n_unknowns) * 0.1
    z[-1] = 357.0
    _, A = hb.residual_and_jacobian(z, 390.0)
    J = structured_jacobian(hb, z, 390.0)
    assert J.shape == A.shape
    err = np.max(np.abs(dense_matrix(J) - A)) / np.max(np.abs(A))
    assert err < 1e-14
    # the shifted Hill matrix: dR/dC + sigma I
    sigma = 3.0 + 40.0j
    H = dense_matrix(without_frequency(structured_jacobian(hb, z, 390.0, shift=sigma)))
    nC = hb.n_states * hb.K
    expected = A[:nC, :nC] + sigma * np.eye(nC)
    assert np.max(np.abs(H - expected)) / np.max(np.abs(A)) < 1e-14


@pytest.mark.parametrize("N", [8, 16, 32])
@pytest.mark.parametrize("dampers", [1, 2])
def test_structured_solves_equal_dense_lu(N, dampers):
    rng = np.random.default_rng(N + 10 * dampers)
    model = ConductorModel(_params(N, dampers).with_values({"lift_reference_omega_s": 400.0}))
    hb = HarmonicBalance(model, 10, 44)
    z = _orbit_like_state(hb, rng)
    _, A = hb.residual_and_jacobian(z, 395.0)
    J = structured_jacobian(hb, z, 395.0)
    row = rng.normal(size=A.shape[1])
    dense_b = np.vstack([A, row])
    rhs = rng.normal(size=dense_b.shape[0])
    f = factor_structured(bordered(J, row))
    x = solve_structured(f, rhs)
    x_dense = np.linalg.solve(dense_b, rhs)
    assert np.linalg.norm(x - x_dense) / np.linalg.norm(x_dense) < 1e-12
    assert f.sign == np.linalg.slogdet(dense_b)[0]
    # residual of the structured solution in the dense system, relative to the data
    res = np.linalg.norm(dense_b @ x - rhs) / (np.linalg.norm(dense_b) * np.linalg.norm(x))
    assert res < 1e-15
    # the square fixed-omega_s system
    sq = factor_structured(without_parameter(J))
    x = solve_structured(sq, rhs[:-1])
    x_dense = np.linalg.solve(A[:, :-1], rhs[:-1])
    assert np.linalg.norm(x - x_dense) / np.linalg.norm(x_dense) < 1e-12
    assert sq.sign == np.linalg.slogdet(A[:, :-1])[0]


def test_linear_solver_setting():
    assert SolverSettings().linear_solver == "auto"
    assert resolve_linear_solver("auto", 1) == "dense"
    assert resolve_linear_solver("auto", 100) == "structured"
    assert resolve_linear_solver("dense", 100) == "dense"
    # 'auto' by the factorisations' flops: the paper's one damper mass at H = 10 from 6
    # modes, as before; a four-mass Stockbridge model at H = 5 (the envelope's windows) from
    # 13, where the capacitance (Ns + 2nK + (2n + 2)K + 2 = 224 wide) stops costing more
    # than the dense LU
    paper = [N for N in range(1, 30) if resolve_linear_solver("auto", N, 1, 21, 44)
             == "structured"]
    sdm = [N for N in range(1, 30) if resolve_linear_solver("auto", N, 4, 11, 24)
           == "structured"]
    assert paper == list(range(6, 30)) and sdm == list(range(13, 30))
    # and the problem passes its own sizes: four damper masses at H = 5 (24 samples)
    four = [{"xi_s": 0.01 * (q + 1)} for q in range(4)]
    for N, solver in ((8, "DenseLU"), (13, "StructuredSchur")):
        model = ConductorModel(ModelParams.from_dict({"beam_modes": N, "dampers": four}))
        problem = PeriodicOrbitProblem(model, SolverSettings(harmonics=5))
        assert (problem.hb.K, problem.hb.n_samples, model.n) == (11, 24, 4)
        assert type(problem.linear_solver).__name__ == solver
    with pytest.raises(ParameterError, match="linear_solver: must be one of auto, dense"):
        SolverSettings(linear_solver="sparse")


@pytest.mark.slow
def test_branches_of_both_solvers_agree_at_8_modes():
    """Dense and structured branches (both with the half-wave split) agree to 1e-9 at every
    row, the located fold and torus points included. Those are located to
    bifurcation_tol = 1e-8 here: a located point is one end of its final bracket, and with
    the default 1e-6 the bracket of the wake family's torus point is 1.6e-9 of omega_s wide,
    so which end is reported (the sign of the test function at a trial point within rounding
    of the root) is not resolved at 1e-9 by either solver (measured: 1.6e-9 in omega_s and
    1.1e-8 in amplitude apart at 1e-6, 8e-11 and 5.5e-10 at 1e-8). The stability flags agree
    point by point; at those located points both say 'boundary'."""
    params = ModelParams(beam_modes=8)
    runs = {
        name: compute_families(Case(params, (300.0, 450.0), SolverSettings(
            linear_solver=name, bifurcation_tol=1e-8)))
        for name in ("dense", "structured")
    }
    assert len(runs["dense"]) == len(runs["structured"]) == 2
    for a, b in zip(runs["dense"], runs["structured"], strict=True):
        da, db = a.data, b.data
        assert a.family == b.family and a.status == b.status
        assert len(da) == len(db)
        assert list(da["bifurcation"]) == list(db["bifurcation"])
        # the stability flags point by point: 'stability' everywhere; where it is
        # 'boundary' (a located fold or torus point, its multiplier on the unit circle to
        # the location's accuracy) the boolean 'stable' is that undecided side
        assert list(da["stability"]) == list(db["stability"])
        decided = (da["stability"] != "boundary").to_numpy()
        assert list(da["stable"][decided]) == list(db["stable"][decided])
        assert decided.sum() >= len(da) - 3
        for col in ("amplitude", "period", "omega_s", "displacement_max"):
            x, y = da[col].to_numpy(), db[col].to_numpy()
            assert np.max(np.abs(x - y) / np.maximum(np.abs(x), 1e-12)) < 1e-9, col
    kinds = {r.type for b in runs["dense"] for r in b.bifurcations}
    assert {"fold", "torus"} <= kinds  # the comparison covers fold and torus positions


def test_stability_setting_and_the_solver_hook():
    """Both text settings are declared with their choices; the problem's linear-solver hook
    follows ``linear_solver`` (auto: dense for the paper's one mode)."""
    from conductor_cli.engine.linear_solver import StructuredSchur
    from conductor_cli.engine.problem import DenseLU, PeriodicOrbitProblem

    assert SolverSettings().stability == "auto"
    with pytest.raises(ParameterError, match="stability: must be one of monodromy, hill"):
        SolverSettings(stability="floquet")
    with pytest.raises(ParameterError, match="must be one of auto, dense, structured"):
        SolverSettings.from_dict({"linear_solver": 3})
    one = PeriodicOrbitProblem(ConductorModel(ModelParams()))
    assert isinstance(one.linear_solver, DenseLU) and one.linear_solver.name == "dense"
    many = PeriodicOrbitProblem(ConductorModel(ModelParams(beam_modes=8)))
    assert isinstance(many.linear_solver, StructuredSchur)
    forced = PeriodicOrbitProblem(ConductorModel(ModelParams(beam_modes=8)),
                                  SolverSettings(linear_solver="dense"))
    assert isinstance(forced.linear_solver, DenseLU)


@pytest.mark.parametrize("dampers", [1, 2])
def test_problem_hook_structured_equals_dense(dampers):
    """Through PeriodicOrbitProblem's hook: the tangent (bordered solve with its determinant
    sign) and a fixed-omega_s Newton update of both solvers agree at N = 8."""
    rng = np.random.default_rng(11)
    model = ConductorModel(_params(8, dampers))
    dense = PeriodicOrbitProblem(model, SolverSettings(linear_solver="dense"))
    structured = PeriodicOrbitProblem(model, SolverSettings(linear_solver="structured"))
    z = _orbit_like_state(dense.hb, rng)
    u = np.concatenate([z, [400.0]])
    t_prev = rng.normal(size=u.size)
    t_d, sign_d = dense.tangent(u, t_prev)
    t_s, sign_s = structured.tangent(u, t_prev)
    assert np.linalg.norm(t_s - t_d) / np.linalg.norm(t_d) < 1e-10
    assert sign_s == sign_d
    z_d, _, _ = dense.correct_fixed(z, 400.0, max_iter=1)
    z_s, _, _ = structured.correct_fixed(z, 400.0, max_iter=1)
    assert np.linalg.norm(z_s - z_d) / np.linalg.norm(z_d - z) < 1e-10


def test_structured_jacobian_of_a_mode_window_is_the_dense_jacobian():
    """beam_modes as a window of mode numbers (8..15, lock-in 10): the structured Jacobian
    rebuilt densely equals HarmonicBalance's."""
    rng = np.random.default_rng(7)
    params = ModelParams.from_dict({"beam_modes": list(range(8, 16)), "lock_in_mode": 10})
    hb = HarmonicBalance(ConductorModel(params), 6, 28)
    z = _orbit_like_state(hb, rng)
    _, A = hb.residual_and_jacobian(z, 400.0)
    S = dense_matrix(structured_jacobian(hb, z, 400.0))
    assert np.max(np.abs(S - A)) < 1e-10 * np.max(np.abs(A))


def test_self_damping_takes_the_chosen_solver_and_stability_method():
    """The structured matrices contain the self-damping term (tests/test_self_damping_engine.py
    checks them against the dense ones): an explicit choice is used and the metadata says so."""
    from conductor_cli.engine.branch import discretisation_of
    from conductor_cli.engine.linear_solver import StructuredSchur
    from conductor_cli.model.self_damping_term import SelfDampingTerm

    term = SelfDampingTerm(coefficient=1e-3, exponent_y=2.0, exponent_f=3.0)
    params = ModelParams(beam_modes=8).with_values({"self_damping": term})
    problem = PeriodicOrbitProblem(ConductorModel(params),
                                   SolverSettings(linear_solver="structured", stability="hill"))
    assert isinstance(problem.linear_solver, StructuredSchur) and problem.stability == "hill"
    meta = discretisation_of(problem)
    assert meta["linear_solver"] == "structured" and meta["floquet"].startswith("hill")


def test_a_non_finite_structured_system_is_not_factored_and_warns_nothing():
    """A diverged Newton iterate (an overflowed state) gives non-finite blocks: the
    factorisation is None (the Newton step fails), without numpy's RuntimeWarnings."""
    import warnings

    model = ConductorModel(_params(8, 1).with_values({"lift_reference_omega_s": 400.0}))
    hb = HarmonicBalance(model, 10, 44)
    z = _orbit_like_state(hb, np.random.default_rng(5))
    z[hb.model.j * hb.K + 1] = np.nan
    J = without_parameter(structured_jacobian(hb, z, 395.0))
    assert not np.all(np.isfinite(J.blocks))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert factor_structured(J) is None


def test_lapack_calls_give_scipy_s_lu_factors_and_solves():
    """lu_with_sign (getrf) and solve_lu (getrs) against scipy's lu_factor and lu_solve:
    the same bits, real and complex right-hand sides, one and several columns; the sign of
    the determinant against slogdet; a singular matrix gives None."""
    from scipy.linalg import lu_factor, lu_solve

    from conductor_cli.engine.linear_solver import lu_with_sign, solve_lu

    rng = np.random.default_rng(11)
    for n in (1, 7, 122):
        M = rng.standard_normal((n, n))
        lu, piv, sign = lu_with_sign(M)
        ref = lu_factor(M, check_finite=False)
        assert np.array_equal(lu, ref[0]) and np.array_equal(piv, ref[1])
        assert sign == np.linalg.slogdet(M)[0]
        for rhs in (rng.standard_normal(n), rng.standard_normal((n, 3)),
                    rng.standard_normal(n) + 1j * rng.standard_normal(n)):
            assert np.array_equal(solve_lu(lu, piv, rhs), lu_solve(ref, rhs, check_finite=False))
    assert lu_with_sign(np.zeros((3, 3))) is None
