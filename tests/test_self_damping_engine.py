"""The conductor self-damping term (model/self_damping_term.py) in the structured solver and
the reduced / Hill stability methods (docs/continuation.md, sections 8 and 9b):

- the structured Jacobian (and the shifted Hill matrix), the matrix-free Jacobian action,
  the averaged Jacobian and the eigenbasis harmonics M_k with the term equal the model's dense
  Jacobian (two dampers, the Kraus exponents);
- families traced with the structured solver equal the dense solver's to 1e-9 (amplitude,
  period, omega_s, the located folds and torus points) with the same stability flags, at
  N = 8 and 16;
- the reduced multipliers along those branches equal the full monodromy's to 1e-6.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from conductor_cli.engine.case import Case
from conductor_cli.engine.families import compute_families
from conductor_cli.engine.floquet_perturbation import eigenbasis_harmonics, harmonics_of_samples
from conductor_cli.engine.harmonic_balance import HarmonicBalance
from conductor_cli.engine.hill_floquet import averaged_jacobian, jacobian_action
from conductor_cli.engine.linear_solver import StructuredSchur, dense_matrix
from conductor_cli.engine.problem import DenseLU, PeriodicOrbitProblem
from conductor_cli.engine.reduced_floquet import ReducedFloquetResult, reduced_floquet
from conductor_cli.engine.settings import SolverSettings
from conductor_cli.engine.structured_jacobian import structured_jacobian, without_frequency
from conductor_cli.model.equations import ConductorModel
from conductor_cli.model.params import ModelParams
from conductor_cli.study.schema import parse_study

# the exponents of the Kraus & Hagedorn law (model/self_damping.py); the coefficient makes the
# term 2.5 % of the lock-in amplitude of the default model (0.232 against 0.238 at 8 modes)
TERM = {"coefficient": 1e-10, "exponent_y": 2.47, "exponent_f": 5.38}


def test_structured_jacobian_with_self_damping_is_the_dense_jacobian():
    rng = np.random.default_rng(3)
    params = ModelParams.from_dict({
        "beam_modes": 4, "lock_in_mode": 2, "self_damping": dict(TERM, coefficient=5e-10),
        "dampers": [{"xi_s": 0.05}, {"xi_s": 0.9, "alpha_1": 0.02, "gamma": 50.0}]})
    model = ConductorModel(params.with_values({"lift_reference_omega_s": 380.0}))
    hb = HarmonicBalance(model, 4, 20)
    z = rng.normal(size=hb.n_unknowns) * 0.1
    z[-1] = 357.0
    C, _ = hb.split(z)
    _, A = hb.residual_and_jacobian(z, 390.0)
    without = ConductorModel(params.with_values({"lift_reference_omega_s": 380.0,
                                                 "self_damping": None}))
    _, A0 = HarmonicBalance(without, 4, 20).residual_and_jacobian(z, 390.0)
    scale = np.max(np.abs(A))
    assert np.max(np.abs(A - A0)) > 1e6 * 1e-14 * scale  # the term is far above the tolerance
    assert np.max(np.abs(dense_matrix(structured_jacobian(hb, z, 390.0)) - A)) < 1e-14 * scale
    sigma = 3.0 + 40.0j
    H = dense_matrix(without_frequency(structured_jacobian(hb, z, 390.0, shift=sigma)))
    nC = hb.n_states * hb.K
    assert np.max(np.abs(H - A[:nC, :nC] - sigma * np.eye(nC))) < 1e-14 * scale
    # the matrix-free action and the sample Jacobians
    X = hb.samples(C)
    J = model.jacobian(X, 390.0)
    V = rng.normal(size=(hb.n_states, 5))
    ref = J[3] @ V
    assert np.max(np.abs(jacobian_action(model, X[:, 3], V, 390.0) - ref)) < 1e-13 * np.max(
        np.abs(ref))
    mean = J.mean(axis=0)  # the Ns AFT samples (the term is not a polynomial)
    assert np.max(np.abs(averaged_jacobian(hb, C, 390.0) - mean)) < 1e-14 * np.max(np.abs(mean))
    lam, Vc = np.linalg.eig(averaged_jacobian(hb, C, 390.0))
    Vi = np.linalg.inv(Vc)
    M = eigenbasis_harmonics(hb, C, 390.0, Vc, Vi)
    Jk = harmonics_of_samples(np.moveaxis(J, 0, -1), 2 * hb.harmonics)
    top = np.max(np.abs(Vi @ Jk[:, :, 0] @ Vc))
    for i in range(M.count):
        for negative in (False, True):
            ref = Vi @ (np.conj(Jk[:, :, i]) if negative else Jk[:, :, i]) @ Vc
            assert np.max(np.abs(M.matrix(i, negative) - ref)) < 1e-12 * top, (i, negative)
    # every harmonic at once (the time parts of the Floquet core), rows and columns selected
    assert M.sd_left is not None
    rows, cols = np.array([0, 2, 9, 11]), np.array([1, 4, 6])
    for negative, stack in zip((False, True), M.matrices(rows, cols), strict=True):
        assert stack.shape == (M.count, rows.size, cols.size)
        for i in range(M.count):
            ref = Vi @ (np.conj(Jk[:, :, i]) if negative else Jk[:, :, i]) @ Vc
            assert np.max(np.abs(stack[i] - ref[np.ix_(rows, cols)])) < 1e-12 * top


def test_methods_with_self_damping_are_the_chosen_ones():
    """An explicit structured solver or reduced/Hill stability is used as chosen (no
    refusal, no silent dense/monodromy substitute); auto picks them by N as without it."""
    params = ModelParams.from_dict({"beam_modes": 8, "self_damping": TERM})
    Case(params, settings=SolverSettings(linear_solver="structured", stability="hill"))
    Case(params, settings=SolverSettings(stability="reduced"))
    auto = PeriodicOrbitProblem(ConductorModel(params))
    assert isinstance(auto.linear_solver, StructuredSchur) and auto.stability == "reduced"
    small = PeriodicOrbitProblem(ConductorModel(params.with_values({"beam_modes": 4})))
    assert isinstance(small.linear_solver, DenseLU) and small.stability == "monodromy"
    study = parse_study({"model": {"beam_modes": 8, "self_damping": TERM},
                         "solver": {"linear_solver": "structured", "stability": "reduced"}})
    chosen = PeriodicOrbitProblem(ConductorModel(study.base_params), study.case().settings)
    assert isinstance(chosen.linear_solver, StructuredSchur) and chosen.stability == "reduced"


@functools.cache
def _families(N: int):
    """The lock-in family (fold, torus, fold) and the wake family near the lock-in Hopf
    point with the self-damping term, traced by both solvers (H = 6 to keep it fast). The
    events are located to bifurcation_tol = 1e-9: a located point is one end of its final
    bracket, and at the default 1e-6 the wake family's torus point came out at opposite ends
    for the two solvers (5.7e-9 of omega_s, 3.8e-8 in amplitude apart; 1.6e-9 in amplitude
    at 1e-8, 3.2e-11 at 1e-9), which the comparisons at 1e-9 below cannot resolve."""
    params = ModelParams.from_dict({"beam_modes": N, "self_damping": TERM})
    return {name: compute_families(Case(params, (419.0, 423.0), SolverSettings(
        linear_solver=name, harmonics=6, bifurcation_tol=1e-9)))
            for name in ("dense", "structured")}


def _compare_solvers(N: int):
    runs = _families(N)
    assert len(runs["dense"]) == len(runs["structured"]) == 2
    kinds = set()
    for a, b in zip(runs["dense"], runs["structured"], strict=True):
        da, db = a.data, b.data
        assert a.family == b.family and a.status == b.status and len(da) == len(db)
        assert b.discretisation["linear_solver"] == "structured"
        assert list(da["bifurcation"]) == list(db["bifurcation"])
        for col in ("amplitude", "period", "omega_s", "displacement_max", "floquet_max"):
            x, y = da[col].to_numpy(), db[col].to_numpy()
            assert np.max(np.abs(x - y) / np.maximum(np.abs(x), 1e-12)) < 1e-9, col
        # at a located fold or torus point a multiplier is on the unit circle by
        # construction (floquet_max = 1 to ~1e-12): its flag is rounding; compared elsewhere
        regular = (da["bifurcation"].fillna("") == "").to_numpy()
        assert list(da["stable"][regular]) == list(db["stable"][regular])
        assert da["stable"][regular].any() and not da["stable"][regular].all()
        for ra, rb in zip(a.bifurcations, b.bifurcations, strict=True):
            assert ra.type == rb.type and abs(ra.omega_s - rb.omega_s) < 1e-9 * ra.omega_s
            kinds.add(ra.type)
    assert {"fold", "torus"} <= kinds


def _compare_reduced_with_monodromy(N: int):
    """Every point of the structured lock-in branch: the band multipliers
    (0.9 < |mu| < 1.1) of the reduced method and the full monodromy agree to 1e-6 where the
    reduced method certifies them, which is everywhere but at most one located fold."""
    branch = next(b for b in _families(N)["structured"] if b.family == "lock-in")
    assert branch.discretisation["floquet"].startswith("reduced")
    problem = PeriodicOrbitProblem(ConductorModel(ModelParams.from_dict(
        {"beam_modes": N, "self_damping": TERM})), SolverSettings(harmonics=6))
    worst, compared, unconverged = 0.0, 0, 0
    for point in branch.points:
        if point.floquet is None or abs(point.observables.amplitude) < 1e-3:
            continue  # the Hopf row: a zero orbit
        ref = problem.monodromy_floquet(point.z, point.omega_s)
        red = reduced_floquet(problem.hb, point.z, point.omega_s)
        assert isinstance(red, ReducedFloquetResult)
        if not red.converged:
            # only at a located fold (the multiplier 1 double: measured at the N = 8 fold),
            # where the method says so and the caller takes the monodromy
            assert not point.regular
            unconverged += 1
            continue
        for x, y in ((ref, red), (red, ref)):
            band = x.nontrivial[(np.abs(x.nontrivial) > 0.9) & (np.abs(x.nontrivial) < 1.1)]
            worst = max([worst] + [float(np.min(np.abs(y.nontrivial - mu))) for mu in band])
        assert abs(red.floquet_max - ref.floquet_max) < 1e-6
        if point.regular:
            assert red.stable == ref.stable
        compared += 1
    assert compared >= 5 and unconverged <= 1
    assert worst < 1e-6
    return worst


def test_structured_and_dense_with_self_damping_agree_at_8_modes():
    _compare_solvers(8)


def test_reduced_with_self_damping_equals_the_monodromy_at_8_modes():
    _compare_reduced_with_monodromy(8)


@pytest.mark.slow
def test_self_damping_at_16_modes():
    _compare_solvers(16)
    _compare_reduced_with_monodromy(16)

