"""Residual-flexibility modes (model/residual_modes.py): the omitted sine modes condensed at
the damper points.

- the closed-form static Green function against the brute modal sum (tensioned and pure
  bending);
- the Ritz step is exact at the reference frequency: the residual modes' compliance at the
  damper points equals the omitted modes' compliance R (itself checked against a brute sum),
  and their frequencies stay on their own side of it;
- the shapes psi_r(xi) equal their sine series and their values at the dampers;
- the model with residual modes: analytic Jacobian against differences, the structured
  Jacobian against the dense one, rest Jacobians bit for bit, the natural frequency of the
  lock-in mode against a full basis of 2048 modes, and the Aster 570 lock-in orbit of a
  one-mode window against a 60-mode basis (both with residual modes; without them the window
  is 16 % off).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from conductor_cli.engine.harmonic_balance import HarmonicBalance
from conductor_cli.engine.linear_solver import dense_matrix
from conductor_cli.engine.structured_jacobian import structured_jacobian
from conductor_cli.model.equations import ConductorModel
from conductor_cli.model.modal import natural_frequencies
from conductor_cli.model.params import ModelParams, ParameterError
from conductor_cli.model.residual_modes import (
    SHAPE_TERMS,
    modal_stiffness,
    residual_modes,
    static_green,
)

ASTER_S = 8970.0  # about the Aster 570 case's tension group (350 m, 20 % RTS)


@pytest.mark.parametrize("s", [0.0, 80.33, ASTER_S])
def test_static_green_function_is_the_modal_sum(s):
    i = np.arange(1, 400_001)
    K = modal_stiffness(i, s)
    for a, b in [(0.1, 0.37), (0.05, 0.05), (0.5, 0.2), (1 / 350, 1 / 350)]:
        brute = np.sum(2 * np.sin(i * np.pi * a) * np.sin(i * np.pi * b) / K)
        assert static_green(a, b, s) == pytest.approx(brute, rel=1e-9)
        assert static_green(b, a, s) == pytest.approx(brute, rel=1e-9)


CASES = [([27], [0.05], 80.33), ([26, 27, 28], [0.05, 0.05, 0.3], 80.33),
         (list(range(1, 28)), [0.05], 80.33), ([27], [1 / 350], ASTER_S),
         ([20, 21, 22, 23, 24], [0.02, 0.97], 300.0)]


@pytest.mark.parametrize("basis, positions, s", CASES)
def test_ritz_step_is_exact_at_the_reference_frequency(basis, positions, s):
    j = basis[len(basis) // 2]
    w_r = float(np.sqrt(modal_stiffness(j, s)))
    rm = residual_modes(basis, s, positions, w_r)
    # the omitted modes' compliance R, by brute summation
    i = np.arange(1, 600_001)
    omitted = ~np.isin(i, basis)
    S = np.sin(np.outer(rm.positions, i[omitted] * np.pi))
    brute = (S * (2.0 / (modal_stiffness(i[omitted], s) - w_r**2))) @ S.T
    np.testing.assert_allclose(rm.compliance, brute, rtol=1e-6,
                               atol=1e-9 * np.abs(brute).max())
    # the residual modes reproduce it exactly at w_r (model normalisation: force -2 phi F)
    phi = rm.at_dampers
    R_psi = (phi[:, None, :] * phi[None, :, :] * 2.0 / (rm.stiffness - w_r**2)).sum(-1)
    index = [int(np.argmin(np.abs(rm.positions - x))) for x in positions]
    np.testing.assert_allclose(R_psi, rm.compliance[np.ix_(index, index)], rtol=1e-9,
                               atol=1e-12 * np.abs(rm.compliance).max())
    # one mode per distinct position and side of w_r that has omitted modes
    sides = int((modal_stiffness(np.arange(1, min(basis)), s) < w_r**2).any()) + 1
    assert rm.count == len(rm.positions) * sides
    omega = np.sqrt(rm.stiffness)
    below = [k for k in range(1, min(basis))]
    if below:
        assert np.sum(omega < w_r) == len(rm.positions)
        assert omega[omega < w_r].max() <= np.sqrt(modal_stiffness(max(below), s)) * (1 + 1e-12)
    assert omega[omega > w_r].min() >= np.sqrt(modal_stiffness(max(basis) + 1, s)) * (1 - 1e-12)


@pytest.mark.parametrize("basis, positions, s", CASES[:2] + CASES[4:])
def test_shapes_are_their_sine_series(basis, positions, s):
    j = basis[len(basis) // 2]
    w_r = float(np.sqrt(modal_stiffness(j, s)))
    rm = residual_modes(basis, s, positions, w_r)
    xi = np.array([0.013, 0.2, 0.5, 0.77] + list(positions))
    psi = rm.shapes(xi)
    # the series: psi_r = sum_i a_ri sin(i pi xi), a from the two groups' weights
    i = np.arange(1, 400_001)
    omitted = ~np.isin(i, basis)
    K = modal_stiffness(i, s)
    low = omitted & (K < w_r**2)
    up = omitted & ~low
    m = len(rm.positions)
    coef = np.zeros((rm.count, i.size))
    for p, x in enumerate(rm.positions):
        b = 2.0 * np.sin(i * np.pi * x) / np.where(omitted, K - w_r**2, 1.0)
        coef += np.outer(rm.position_weights[p], np.where(low, b, 0.0))
        coef += np.outer(rm.position_weights[m + p], np.where(up, b, 0.0))
    np.testing.assert_allclose(rm.sine_coefficients(i[:2000]), coef[:, :2000], rtol=1e-12,
                               atol=1e-15)
    series = np.sin(np.outer(xi, i * np.pi)) @ coef.T
    scale = np.abs(psi).max()
    np.testing.assert_allclose(psi, series, atol=1e-5 * scale)
    # unit mass, and the values at the dampers
    np.testing.assert_allclose((coef**2).sum(axis=1), 1.0, rtol=1e-6)
    np.testing.assert_allclose(psi[4:], rm.at_dampers, rtol=1e-9, atol=1e-9 * scale)
    assert SHAPE_TERMS >= 1024


def _residual_params(**extra):
    return ModelParams.from_dict(dict(beam_modes=[9, 10, 11], lock_in_mode=10,
                                      residual_modes=True, dampers=[
                                          dict(xi_s=0.04, gamma=3e4, alpha_1=0.02),
                                          dict(xi_s=0.9, c_d=30.0)], **extra))


def test_params_count_the_residual_modes_and_refuse_a_non_flag():
    p = _residual_params()
    assert p.n_residual_modes == 4  # two positions, omitted modes on both sides
    assert p.n_beam_modes == 7 and p.n_dof == 7 + 2 + 1
    assert ModelParams.from_dict(p.to_dict()) == p
    assert "residual_modes" not in ModelParams().to_dict()  # off: no key, hashes unchanged
    with pytest.raises(ParameterError, match="residual_modes.*true or false"):
        ModelParams.from_dict(dict(residual_modes="yes"))
    full = ModelParams.from_dict(dict(beam_modes=3, residual_modes=True))
    assert full.n_residual_modes == 1  # 1..N omits modes above only


def test_jacobian_with_residual_modes_matches_differences():
    model = ConductorModel(_residual_params(lift_reference_omega_s=380.0))
    rng = np.random.default_rng(5)
    x = rng.normal(size=model.n_states)
    x[: model.d] *= 0.05
    x[model.d:] *= 10.0
    J = model.jacobian(x, 383.0)
    fd = np.empty_like(J)
    for c in range(model.n_states):
        h = 1e-6 * max(1.0, abs(x[c]))
        e = np.zeros_like(x)
        e[c] = h
        fd[:, c] = (model.rhs(x + e, 383.0) - model.rhs(x - e, 383.0)) / (2 * h)
    np.testing.assert_allclose(J, fd, rtol=1e-6, atol=1e-7 * np.abs(J).max())
    batch = model.trivial_jacobians(np.array([1.0, 383.0]))
    for Jt, ws in zip(batch, [1.0, 383.0], strict=True):
        assert np.array_equal(Jt, model.jacobian(np.zeros(model.n_states), ws))


def test_structured_jacobian_with_residual_modes_is_the_dense_jacobian():
    model = ConductorModel(_residual_params())
    hb = HarmonicBalance(model, 5, 24)
    rng = np.random.default_rng(9)
    C = 1e-3 * rng.normal(size=(hb.n_states, hb.K))
    C[model.j, 1] = 0.2
    C[model.iq, 2] = 0.3
    C[model.d:] *= 300.0
    z = hb.join(C, 300.0)
    _, A = hb.residual_and_jacobian(z, 310.0)
    S = dense_matrix(structured_jacobian(hb, z, 310.0))
    assert np.max(np.abs(S - A)) < 1e-10 * np.max(np.abs(A))


def test_lock_in_frequency_of_a_window_with_residual_modes_matches_a_full_basis():
    """The damped span's natural frequency near the lock-in mode: a one-mode window with its
    residual modes against the full basis 1..2048 (no residual modes), a damper near the
    clamp (xi = 0.01, a stiff spring: the attachment's compliance matters)."""
    damper = dict(xi_s=0.01, alpha_1=0.01, alpha_2=0.02, k=2e6, c_d=0.0)
    full = natural_frequencies(ModelParams.from_dict(dict(beam_modes=2048, lock_in_mode=30,
                                                          s=300.0, **damper)), count=60)
    ref = full.omega[np.argmin(np.abs(full.omega - np.sqrt(modal_stiffness(30, 300.0))))]
    errors = {}
    for residual in (False, True):
        p = ModelParams.from_dict(dict(beam_modes=[30], lock_in_mode=30, s=300.0,
                                       residual_modes=residual, **damper))
        om = natural_frequencies(p).omega
        errors[residual] = np.min(np.abs(om - ref)) / ref
    # measured 4.3e-6 against 1.2e-3 (the full basis 1..1024 is within 3e-7 of 1..2048)
    assert errors[True] < 2e-5 and errors[True] < 1e-2 * errors[False]


def test_one_mode_window_with_residual_modes_matches_a_larger_basis():
    """The Aster 570 lock-in orbit at 1 m/s (configs/aster570_350m_damper.yaml, the published
    four-mode damper at 1 m): window [27] with residual modes against 1..60 with residual
    modes (0.16 %), and the bare window (16 % off, the error the residual modes remove);
    bench/residual_modes.py compares with the full basis up to N = 2048."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
    from residual_modes import orbit_in_basis, window_orbit

    start = window_orbit()
    amp = {key: orbit_in_basis(start, basis, res)["amplitude_mm"]
           for key, (basis, res) in {"window": ([27], False), "window+r": ([27], True),
                                     "60+r": (60, True)}.items()}
    assert abs(amp["window+r"] / amp["60+r"] - 1) < 3e-3  # measured 1.6e-3
    assert amp["window"] / amp["60+r"] - 1 > 0.1  # measured 0.164


def test_compliance_share_sees_the_residual_modes():
    """families.damper_compliance_share: a one-mode window near the clamp holds almost none
    of the compliance; with its residual modes it holds all of it at the reference frequency
    and within a few per mille at +-0.5 % of it (Aster-like span, damper at 1/350)."""
    from conductor_cli.engine.families import damper_compliance_share

    base = dict(beam_modes=[27], lock_in_mode=27, s=ASTER_S, xi_s=1 / 350)
    bare = ModelParams.from_dict(base)
    assert damper_compliance_share(bare) < 0.01
    w_r = float(np.sqrt(modal_stiffness(27, ASTER_S)))
    assert damper_compliance_share(bare, [w_r]) < 0.1  # measured 0.041
    p = ModelParams.from_dict(dict(base, residual_modes=True))
    assert damper_compliance_share(p) == pytest.approx(1.0, abs=1e-9)
    near = damper_compliance_share(p, w_r * np.array([0.995, 1.0, 1.005]))
    assert 0.99 < near < 1.0
    # at a neighbouring mode's frequency the one-mode window is wrong, and says so
    assert damper_compliance_share(p, [float(np.sqrt(modal_stiffness(28, ASTER_S)))
                                       * 0.999]) < 0.95


@pytest.mark.parametrize("config, j", [("aster570_350m_damper", 27),
                                       ("aster570_350m_damper_2ms", 54)])
def test_lock_in_mode_damping_of_a_window_with_residual_modes(config, j):
    """The damping ratio the published damper gives the lock-in mode (linear, no wind): the
    one-mode window with residual modes against the full basis 1..400 (bench/residual_modes.py
    --linear goes to N = 2048: 2.133e-4 and 5.237e-4, converging towards the window's
    2.137e-4 and 5.278e-4); without residual modes the window is 17 % and 53 % low."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
    from residual_modes import lock_in_damping

    _, ref = lock_in_damping(config, j, 400, False)
    _, with_res = lock_in_damping(config, j, [j], True)
    _, bare = lock_in_damping(config, j, [j], False)
    # measured 1.8 % (j = 27), 9.7 % (j = 54): N = 400 is itself short of converged
    assert abs(with_res / ref - 1) < (0.03 if j == 27 else 0.12)
    assert with_res > ref  # the full basis approaches it from below (N = 400, 1024, 2048)
    assert bare / ref - 1 < -0.15


def test_damper_attachment_error_and_dynamic_stiffness():
    """families.damper_attachment_error on the shipped Aster 570 studies: the published damper
    in a one-mode window misses 11 % of its point's motion at f_27 (the amplitude is 16 %
    high), with residual modes < 1 % over the mode's own band; the bare study's negligible
    damper gives ~0. And D(omega) of one damper against a direct solve of the model's damper
    rows (alpha_2 v'' = k (y - v) + c (y' - v'), force alpha_1 y'' + k (y - v) + c (y' - v'))."""
    from conductor_cli.engine.families import (
        damper_attachment_error,
        damper_dynamic_stiffness,
        own_band,
    )
    from conductor_cli.study.schema import load_study

    root = Path(__file__).resolve().parents[1] / "configs"
    p = load_study(root / "aster570_350m_damper.yaml").case().params
    w = float(np.sqrt(modal_stiffness(27, p.s)))
    assert damper_attachment_error(p.with_values(residual_modes=False), [w]) > 0.1
    lo, hi = own_band(p)
    assert damper_attachment_error(p, np.linspace(lo, hi, 9)) < 0.01
    bare = load_study(root / "aster570_350m.yaml").case().params
    assert damper_attachment_error(bare.with_values(residual_modes=False), [w]) < 1e-6
    d = p.dampers[0]
    om = 0.9 * w
    v = (d.k + 1j * om * d.c_d) / (d.k + 1j * om * d.c_d - d.alpha_2 * om**2)  # per unit y
    force = -d.alpha_1 * om**2 + (d.k + 1j * om * d.c_d) * (1 - v)
    assert damper_dynamic_stiffness(d, om) == pytest.approx(force, rel=1e-12)


def test_complex_step_derivative_through_the_residual_modes():
    """d f/d xi_s of the model with residual modes by the complex step (model/complex_step.py,
    through residual_modes' first-order complex eigen-perturbation) against a central
    difference of real models."""
    from conductor_cli.model.complex_step import complex_step_model

    p = ModelParams.from_dict(dict(beam_modes=[9, 10, 11], lock_in_mode=10,
                                   residual_modes=True, xi_s=0.04, alpha_1=0.02))
    x = np.random.default_rng(2).normal(size=p.n_states) * 0.1
    cs = complex_step_model(p, "xi_s", h=1e-30)
    d_cs = np.imag(cs.rhs(x.astype(complex), 380.0)) / 1e-30
    h = 1e-6
    up = ConductorModel(p.with_values(xi_s=0.04 + h)).rhs(x, 380.0)
    down = ConductorModel(p.with_values(xi_s=0.04 - h)).rhs(x, 380.0)
    np.testing.assert_allclose(d_cs, (up - down) / (2 * h), rtol=1e-5,
                               atol=1e-6 * np.abs(d_cs).max())


@pytest.mark.parametrize("s, xi, basis, factors", [
    (80.33, 0.05, list(range(1, 28)), (0.5, 0.97, 1.03)),
    (ASTER_S, 1.0 / 350.0, [27], (0.97, 0.999, 1.003, 1.03)),
    (ASTER_S, 1.0 / 350.0, [150], (0.99, 1.004, 1.02)),
    (ASTER_S, 1.0 / 350.0, list(range(1, 101)), (0.98, 1.01)),
    (0.0, 0.1, [1], (0.3, 2.0)),
])
def test_omitted_compliance_tail_is_below_its_bound(s, xi, basis, factors):
    """omitted_compliance sums the dynamic part to dynamic_terms(omega) modes (the tail
    bound 4 omega^2 / (7 pi^8 I^7) below 1e-10 G_0): against 10^6 terms it is within 1e-10
    of G_0, with far fewer terms than that."""
    from conductor_cli.model.residual_modes import dynamic_terms, omitted_compliance

    w = np.sqrt(modal_stiffness(max(basis), s)) * np.asarray(factors)
    G0, fast = omitted_compliance(basis, s, xi, w)
    _, brute = omitted_compliance(basis, s, xi, w, n_terms=1_000_000)
    assert np.max(np.abs(fast - brute)) <= 1e-10 * G0
    assert dynamic_terms(w.max(), G0, max(basis)) < 50_000
