"""Reduced power of the wake oscillator on a prescribed harmonic motion, and its fit
(conductor_cli/model/wake_power.py, wake_calibration.py; docs/model.md Sec. 9)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conductor_cli.model.equations import ConductorModel
from conductor_cli.model.params import ModelParams
from conductor_cli.model.physical import Conductor, lift_group
from conductor_cli.model.wake_calibration import fit_wake_coefficients
from conductor_cli.model.wake_power import (
    WakeBranch,
    WakeCoefficients,
    WakeHarmonicBalance,
    lock_in_reduced_power,
    power_curve_at_tuning,
    reduced_power_by_time_integration,
    reduced_power_of,
    response_at_tuning,
)
from conductor_cli.model.wind_power import WIND_POWER_LAWS

RHO, ST = 1.225, 0.185
COEFFS = WakeCoefficients(C_L0=0.3, G=0.3763, F_D=-5.0, alpha_D=0.2)
# Aster 570 (issue 12): D, m, EI, EA = E * area (68 GPa, 570.22 mm^2), 20 % RTS
ASTER = Conductor(L=350.0, D=0.03105, m=1.571, EI=28.28, EA=68e9 * 570.22e-6, T=37060.0)


def test_harmonic_balance_solves_the_models_own_wake_equation():
    """q(theta) of the harmonic balance, put into ConductorModel.rhs with w_j' = A omega
    cos(theta), satisfies the model's wake row: q'' (model) = omega^2 q_thetatheta on the
    harmonics 0..H (a wrong coefficient or sign in either equation fails this)."""
    omega_s, nu, eta = 390.0, 1.07, 0.3
    omega = omega_s / nu
    D_over_r = ASTER.D / ASTER.r
    params = ModelParams.from_dict(dict(F=COEFFS.F_D / D_over_r, G=COEFFS.G, C_L0=COEFFS.C_L0))
    model = ConductorModel(params)
    A = eta * D_over_r  # w_j amplitude in units of r
    hb = WakeHarmonicBalance(11)
    resp = response_at_tuning(eta, nu, COEFFS, hb)
    assert resp.converged
    c = resp.coefficients
    X = np.zeros((model.n_states, hb.Ns))
    X[model.iq] = hb.E @ c
    X[model.iqd] = omega * (hb.Ed @ c)
    X[model.d + model.j] = A * omega * np.cos(hb.theta)
    X[model.j] = A * np.sin(hb.theta)
    qdd_model = model.rhs(X, omega_s)[model.iqd]
    qdd_hb = omega**2 * (hb.Edd @ c)
    # the Galerkin condition of the harmonic balance: equal up to harmonics above H
    np.testing.assert_allclose(hb.P @ qdd_model, hb.P @ qdd_hb, rtol=0,
                               atol=1e-9 * np.abs(qdd_hb).max())


def test_wake_branch_on_its_grid_equals_the_continuation_to_each_tuning():
    """WakeBranch (the backbone ladders' wake responses, kept per process) against
    response_at_tuning's own continuation to each tuning: the same responses to 1e-12 at
    forcings of the Aster 570 envelope's ladder (B = 0.3 ... 36.5) and tunings on both sides
    of the branch start; each response depends on the tuning alone, not on which were asked
    before (the same bits in reverse order); a tuning beyond a point where the path stops
    converging gives an unconverged response, as the continuation does."""
    hb = WakeHarmonicBalance(5)
    G, C_L0 = 0.005365, 0.3
    nus = [0.93, 0.9445, 0.99, 0.999996, 1.0, 1.02, 1.11]
    for B in (-0.3, -3.3, -36.5):
        coeffs = WakeCoefficients(C_L0=C_L0, G=G, F_D=B)
        forward, backward = WakeBranch(hb, G, C_L0, B), WakeBranch(hb, G, C_L0, B)
        fwd = [forward.at(nu) for nu in nus]
        bwd = [backward.at(nu) for nu in reversed(nus)][::-1]
        for nu, a, b in zip(nus, fwd, bwd, strict=True):
            ref = response_at_tuning(1.0, nu, coeffs, hb)
            assert a.converged == b.converged == ref.converged
            assert np.array_equal(a.coefficients, b.coefficients) and a.nu == b.nu == nu
            if ref.converged:
                scale = np.abs(ref.coefficients).max()
                assert np.abs(a.coefficients - ref.coefficients).max() < 1e-12 * scale
    # a strongly nonlinear wake (G = 3) at a weak forcing: no locked response at nu = 1.5
    # (the path stops); at G = 1 the start's own Newton fails and the steps from it converge
    for G, nu, converged in ((3.0, 1.5, False), (1.0, 0.8, True)):
        branch = WakeBranch(hb, G, C_L0, -0.05)
        ref = response_at_tuning(1.0, nu, WakeCoefficients(C_L0=C_L0, G=G, F_D=-0.05), hb)
        assert branch.at(nu).converged == ref.converged == converged
        assert branch.start.converged == (G == 3.0)
        if converged:
            assert np.abs(branch.at(nu).coefficients - ref.coefficients).max() < 1e-12


@pytest.mark.parametrize("nu", [1.0, 1.08])
@pytest.mark.parametrize("eta", [0.05, 0.3, 0.8])
def test_harmonic_balance_power_matches_time_integration(eta, nu):
    hb = WakeHarmonicBalance(15)
    resp = response_at_tuning(eta, nu, COEFFS, hb)
    assert resp.converged
    p_hb = reduced_power_of(resp, eta, COEFFS, RHO, ST)
    p_ti = reduced_power_by_time_integration(eta, nu, COEFFS, RHO, ST, q0=0.1)
    assert p_ti == pytest.approx(p_hb, rel=1e-7, abs=1e-9 * abs(p_hb))


def test_lock_in_power_is_converged_and_stable():
    for eta in (0.05, 0.4, 0.8):
        r = lock_in_reduced_power(eta, COEFFS, RHO, ST, harmonics=15)
        assert r.status == "ok", r
        assert r.truncation_change < 1e-6 and r.multiplier < 1.0


def test_reduced_power_is_the_models_lift_power_in_si():
    """p f^3 D^4 L equals the model's mean lift power (1/2) f_L <(q - 2 alpha w'/omega_s) w'>
    times the energy/time scale EI r^2/(L^3 t_s), with f_L = rho V^2 D L^4/(2 EI r) from
    physical.lift_group at V = f D/St (nu = 1)."""
    c = ASTER
    eta, j = 0.4, 27
    omega = j * math.pi * math.sqrt((j * math.pi) ** 2 + c.T * c.L**2 / c.EI)  # bare mode
    f = omega / (2 * math.pi * c.time_scale)
    V = f * c.D / ST
    f_L = lift_group(c, RHO, V)
    alpha_bar = COEFFS.alpha_D * c.r / c.D
    hb = WakeHarmonicBalance(15)
    resp = response_at_tuning(eta, 1.0, COEFFS, hb)
    A = eta * c.D / c.r
    q = hb.E @ resp.coefficients
    wd = A * omega * np.cos(hb.theta)
    p_nd = np.mean(0.5 * f_L * (q - 2 * alpha_bar * wd / omega) * wd)
    power = p_nd * c.EI * c.r**2 / (c.L**3 * c.time_scale)
    p = reduced_power_of(resp, eta, COEFFS, RHO, ST)
    assert power == pytest.approx(p * f**3 * c.D**4 * c.L, rel=1e-10)


def test_exact_tuning_response_is_nearly_in_quadrature_and_odd_in_F():
    """At nu = 1 and small G C_L0^2 the locked q is nearly in phase with the displacement
    (averaging: exactly), so <q cos theta> is a small part of the amplitude; and the
    symmetry q -> -q of the wake equation makes it odd in F."""
    hb = WakeHarmonicBalance(11)
    for G in (0.004, 0.002):
        c1 = {}
        for F_D in (-0.5, 0.5):
            co = WakeCoefficients(C_L0=0.3, G=G, F_D=F_D, alpha_D=0.0)
            r = response_at_tuning(0.2, 1.0, co, hb)
            assert r.converged
            R = math.hypot(r.coefficients[1], r.coefficients[hb.H + 1])
            assert 0 < abs(r.c1) < 0.05 * R
            c1[F_D] = r.c1
        assert c1[-0.5] > 0
        assert c1[-0.5] == pytest.approx(-c1[0.5], rel=1e-9)


def test_fit_recovers_known_coefficients():
    etas = np.linspace(0.05, 0.8, 16)
    truth = WakeCoefficients(C_L0=0.3, G=0.0054, F_D=-56.0, alpha_D=1.0)
    p_true, _ = power_curve_at_tuning(etas, truth, RHO, ST, harmonics=15)
    assert np.all(p_true > 0)

    def target(eta):
        return np.interp(eta, etas, p_true)  # exact on the fit grid

    start = WakeCoefficients(C_L0=0.3, G=0.008, F_D=-45.0, alpha_D=0.8)
    fit = fit_wake_coefficients(target, start, air_density=RHO, strouhal=ST,
                                free=("G", "F_D", "alpha_D"))
    assert fit.status == "ok"
    assert fit.max_relative < 1e-7
    assert fit.coefficients.G == pytest.approx(truth.G, rel=1e-5)
    assert fit.coefficients.F_D == pytest.approx(truth.F_D, rel=1e-5)
    assert fit.coefficients.alpha_D == pytest.approx(truth.alpha_D, rel=1e-5)


def test_fit_status_reflects_the_tolerance():
    target = WIND_POWER_LAWS["cigre"].reduced_power  # Foti & Martinelli 2018, Eqs. 4-5

    start = WakeCoefficients(C_L0=0.3, G=0.3763, F_D=-5.0, alpha_D=0.2)
    fit = fit_wake_coefficients(target, start, air_density=RHO, strouhal=ST)
    rel = np.abs(fit.p_model / fit.p_target - 1)
    assert fit.max_relative == pytest.approx(rel.max())
    assert fit.status == ("ok" if fit.max_relative <= 0.10 else "above_tolerance")
    start_rel = np.abs(power_curve_at_tuning(fit.etas, start, RHO, ST, harmonics=15)[0]
                       / fit.p_target - 1)
    assert fit.rms_relative < 0.5 * np.sqrt(np.mean(start_rel**2))


def test_detuning_sensitivity_of_the_calibrated_wake_matches_time_integration():
    """d ln p / d nu at nu = 1 of the default wake (docs/model.md Sec. 9, measured -48, -34,
    -26, -29 at y/D = 0.2, 0.3, 0.5, 0.8: a 1 % detuning changes the locked power by a quarter
    to a half), from
    harmonic balance and, independently, from time integrations of the forced wake equation
    at nu = 0.99, 1, 1.01."""
    from conductor_cli.model.wake_calibration import CALIBRATED_WAKE
    from conductor_cli.model.wake_power import (
        detuning_sensitivity,
        reduced_power_by_time_integration,
    )

    eta = 0.5
    hb = detuning_sensitivity(eta, CALIBRATED_WAKE, 1.225, 0.185)
    p = [reduced_power_by_time_integration(eta, nu, CALIBRATED_WAKE, 1.225, 0.185,
                                           periods=100, average_periods=10)
         for nu in (0.99, 1.0, 1.01)]  # the locked response is reached to 1e-9 in 90 periods
    ti = (p[2] - p[0]) / (0.02 * p[1])
    assert abs(hb - ti) < 1e-4 * abs(hb)
    assert hb == pytest.approx(-26.2, abs=0.1)
