"""The Galerkin model: single-mode reduction, Jacobian, energy balance (model.equations)."""

from __future__ import annotations

import numpy as np
import pytest

from conductor_cli.model.equations import ConductorModel
from conductor_cli.model.params import ModelParams

PI = np.pi


def issue_single_mode_rhs(x, omega_s, p: ModelParams):
    """The single-mode, single-damper block of issue 2, written out independently::

        (1 + 2 a1 S^2) w'' + (pi^4 + 2 pi^2 s^2) w + (lambda/4) pi^4 w^3
            + (f_L 2 alpha/omega_s + 2 mu) w' - f_L q + 2 S fd = 0
        a2 v'' - fd = 0
        q'' - omega_s G (C_L0^2 - 3 q^2) q' + omega_s^2 q - omega_s F w' = 0
    """
    d = p.dampers[0]
    w, v, q, wd, vd, qd = x
    S = np.sin(PI * d.xi_s)
    r = S * w - v
    fd = d.c_d * (S * wd - vd) + d.k * r + d.gamma * r**3
    w_acc = -(
        (PI**4 + 2 * PI**2 * p.s**2) * w
        + (p.lambda_ / 4) * PI**4 * w**3
        + (p.f_L * 2 * p.alpha / omega_s + 2 * p.mu) * wd
        - p.f_L * q
        + 2 * S * fd
    ) / (1 + 2 * d.alpha_1 * S**2)
    v_acc = fd / d.alpha_2
    q_acc = omega_s * p.G * (p.C_L0**2 - 3 * q**2) * qd - omega_s**2 * q + omega_s * p.F * wd
    return np.array([wd, vd, qd, w_acc, v_acc, q_acc])


SINGLE_SETS = [
    ModelParams(),
    ModelParams.from_dict(dict(xi_s=0.13, alpha_1=0.03, alpha_2=0.07, c_d=12.0, k=900.0,
                               gamma=3e4, s=20.0, mu=0.7, f_L=55.0, alpha=0.4, F=2.1, G=0.9,
                               C_L0=0.45, **{"lambda": 2.5})),
]


def random_states(n_states, m, rng, scale=(0.3, 0.05, 0.5, 50.0, 10.0, 100.0)):
    scale = np.resize(np.asarray(scale, float), n_states)
    return rng.normal(size=(n_states, m)) * scale[:, None]


@pytest.mark.parametrize("p", SINGLE_SETS)
def test_single_mode_equations_match_issue_block(p):
    rng = np.random.default_rng(1)
    model = ConductorModel(p)
    X = random_states(6, 20, rng)
    for omega_s in (350.0, 390.0):
        got = model.rhs(X, omega_s)
        want = issue_single_mode_rhs(X, omega_s, p)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("term", ["lambda", "gamma", "c_d", "k", "f_L", "mu", "alpha", "G",
                                  "F", "C_L0", "alpha_1"])
def test_single_mode_term_by_term(term):
    """Switch one term off (or change it) at a time: each term must match on its own."""
    base = SINGLE_SETS[1]
    value = 1e-3 if term == "k" else 0.0
    p = base.with_values(**{term: value})
    rng = np.random.default_rng(2)
    X = random_states(6, 10, rng)
    model = ConductorModel(p)
    np.testing.assert_allclose(model.rhs(X, 377.0), issue_single_mode_rhs(X, 377.0, p),
                               rtol=1e-12, atol=1e-9)
    # and the term really contributes: removing it changes the right-hand side
    assert not np.allclose(model.rhs(X, 377.0), ConductorModel(base).rhs(X, 377.0))


def test_rhs_vectorised_matches_single_states():
    p = ModelParams.from_dict({"dampers": [{"xi_s": 0.05}, {"xi_s": 0.9, "alpha_1": 0.02}],
                               "beam_modes": 3, "lock_in_mode": 2})
    model = ConductorModel(p)
    X = np.random.default_rng(3).normal(size=(p.n_states, 7))
    F = model.rhs(X, 390.0)
    for i in range(7):
        np.testing.assert_allclose(F[:, i], model.rhs(X[:, i], 390.0), rtol=1e-14,
                                   atol=1e-14 * np.abs(F).max())


JAC_SETS = [
    ModelParams(),
    ModelParams.from_dict(dict(gamma=5e5, **{"lambda": 3.0})),
    ModelParams.from_dict({"dampers": [{"xi_s": 0.05, "gamma": 2e5},
                                       {"xi_s": 0.93, "alpha_1": 0.02, "alpha_2": 0.05,
                                        "c_d": 10.0, "k": 3000.0, "gamma": 7e4}],
                           "beam_modes": 3, "lock_in_mode": 2, "lambda": 1.5}),
    ModelParams.from_dict({"beam_modes": 4, "lock_in_mode": 3, "xi_s": 0.21}),
]


@pytest.mark.parametrize("p", JAC_SETS)
def test_jacobian_matches_central_differences(p):
    model = ConductorModel(p)
    rng = np.random.default_rng(4)
    X = rng.normal(size=(p.n_states, 3))
    X[: p.n_dof] *= 0.3
    X[p.n_dof:] *= 30.0
    omega_s = 383.0
    J = model.jacobian(X, omega_s)
    assert J.shape == (3, p.n_states, p.n_states)
    for m in range(3):
        x = X[:, m]
        np.testing.assert_allclose(model.jacobian(x, omega_s), J[m], rtol=1e-14,
                                   atol=1e-14 * np.abs(J[m]).max())
        fd = np.empty_like(J[m])
        for c in range(p.n_states):
            h = 1e-6 * max(1.0, abs(x[c]))
            e = np.zeros_like(x)
            e[c] = h
            fd[:, c] = (model.rhs(x + e, omega_s) - model.rhs(x - e, omega_s)) / (2 * h)
        scale = np.abs(J[m]).max()
        np.testing.assert_allclose(J[m], fd, rtol=1e-6, atol=1e-7 * scale)


def test_omega_s_derivative_matches_differences():
    p = JAC_SETS[2]
    model = ConductorModel(p)
    x = np.random.default_rng(5).normal(size=p.n_states)
    h = 1e-4
    fd = (model.rhs(x, 390.0 + h) - model.rhs(x, 390.0 - h)) / (2 * h)
    np.testing.assert_allclose(model.rhs_omega_s_derivative(x, 390.0), fd, rtol=1e-7,
                               atol=1e-7 * np.abs(fd).max())


def _power(model, x, omega_s):
    """dE/dtau along the flow, grad E . f, by the complex step (exact to round-off)."""
    h = 1e-30
    return model.energy(x + 1j * h * model.rhs(x, omega_s)).imag / h


@pytest.mark.parametrize("p", JAC_SETS[1:])
def test_energy_balance_of_the_mechanical_part(p):
    """dE/dt = -(mu + f_L alpha/omega_s)|w'|^2 - sum_p c_dp r_p'^2 when the lift is off.

    With mu = c_d = f_L = 0 the energy is a first integral; with damping on the loss rate is
    exactly the dissipation of the internal damping, stall term and dashpots.
    """
    off = p.with_values(f_L=0.0)
    model = ConductorModel(off)
    rng = np.random.default_rng(6)
    omega_s = 390.0
    for _ in range(5):
        x = rng.normal(size=p.n_states)
        x[: p.n_dof] *= 0.2
        x[p.n_dof:] *= 20.0
        wd = x[model.iwd]
        rd = model.S @ wd - x[model.ivd]
        loss = (off.mu + off.f_L * off.alpha / omega_s) * wd @ wd + model.c_d @ rd**2
        E = model.energy(x)
        assert loss > 1e-3 * E
        assert abs(_power(model, x, omega_s) + loss) < 1e-12 * max(E, loss)
        conservative = off.with_values(mu=0.0, c_d=0.0)
        cm = ConductorModel(conservative)
        assert abs(_power(cm, x, omega_s)) < 1e-12 * cm.energy(x)


@pytest.mark.parametrize("reference", [None, 380.0])
def test_omega_s_derivative_matches_finite_differences(reference):
    """df/d omega_s, with constant lift and with wind-speed lift scaling f_L ~ omega_s**2."""
    params = ModelParams.from_dict(beam_modes=2, dampers=[{}, {"xi_s": 0.9}])
    model = ConductorModel(params.with_values(lift_reference_omega_s=reference))
    x = np.random.default_rng(3).normal(size=model.n_states)
    h = 1e-4
    fd = (model.rhs(x, 390.0 + h) - model.rhs(x, 390.0 - h)) / (2 * h)
    exact = model.rhs_omega_s_derivative(x, 390.0)
    assert np.max(np.abs(fd - exact)) <= 1e-8 * np.max(np.abs(fd))
    if reference is not None:
        assert model.lift(2 * reference)[0] == pytest.approx(4 * params.f_L)


def _trivial_jacobian_models():
    from conductor_cli.model.self_damping import SelfDampingLaw
    from conductor_cli.model.self_damping_term import SelfDampingTerm

    span = dict(L=350.0, EI=28.28, mass=1.571, EA=68e9 * 570.22e-6, T=37060.0)
    law = SelfDampingLaw(name="illustrative", source="test value", k=0.5, l=2.44, m=5.63,
                         n=2.76)
    two = ModelParams.from_dict(dict(beam_modes=3, lock_in_mode=2, dampers=[
        dict(xi_s=0.05, c_d=40.0, k=500.0, gamma=1e4), dict(xi_s=0.95, alpha_1=0.02)]))
    return [*SINGLE_SETS, two,
            SINGLE_SETS[1].with_values(lift_reference_omega_s=410.0),
            ModelParams.from_dict(dict(beam_modes=[26, 27, 28], lock_in_mode=27, xi_s=1 / 350,
                                       self_damping=SelfDampingTerm.from_law(law, **span)))]


@pytest.mark.parametrize("p", _trivial_jacobian_models())
def test_trivial_jacobians_equal_the_jacobian_at_rest_bit_for_bit(p):
    """The rest Jacobians of a Hopf scan (one per omega_s) against the full
    analytic Jacobian at x = 0: one damper, two dampers with cubic springs, the wind-speed
    lift law, a mode window with the self-damping term."""
    model = ConductorModel(p)
    grid = np.array([0.37, 1.0, 12.5, 380.0, 424.5, 2900.0])
    batch = model.trivial_jacobians(grid)
    assert batch.shape == (grid.size, model.n_states, model.n_states)
    for J, ws in zip(batch, grid, strict=True):
        # against the entry-by-entry form (jacobian itself starts from trivial_jacobians)
        full = model.jacobian_direct(np.zeros(model.n_states), ws)
        assert np.array_equal(J, full)  # same operations: a Hopf scan is unchanged
        assert np.array_equal(model.jacobian(np.zeros(model.n_states), ws), full)


@pytest.mark.parametrize("p", [*JAC_SETS, *_trivial_jacobian_models()])
def test_jacobian_equals_the_directly_formed_one(p):
    """jacobian (the rest Jacobian plus the state's terms) against jacobian_direct (every
    entry formed from the equations) at random states, one and many at a time, and at two
    shedding frequencies in turn (the rest Jacobian it keeps): within rounding."""
    model = ConductorModel(p)
    rng = np.random.default_rng(5)
    X = rng.normal(size=(p.n_states, 9))
    X[: p.n_dof] *= 0.3
    X[p.n_dof:] *= 30.0
    for omega_s in (383.0, 412.5, 383.0):
        J, ref = model.jacobian(X, omega_s), model.jacobian_direct(X, omega_s)
        np.testing.assert_allclose(J, ref, rtol=0.0, atol=1e-14 * np.abs(ref).max())
        np.testing.assert_allclose(model.jacobian(X[:, 4], omega_s), ref[4], rtol=0.0,
                                   atol=1e-14 * np.abs(ref).max())
