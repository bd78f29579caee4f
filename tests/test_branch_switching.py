"""Branch switching (issue 15, item 5) on a real branch: the twin-arm damper of
configs/twin_damper_branch_points.yaml (two identical suspended masses at one clamp, tuned
below the lock-in frequency, weakly damped, strongly hardening). Its lock-in branch is
symmetric (both arms move alike); at two branch points the arms' antiphase motion becomes
unstable and an asymmetric branch bifurcates. The switched branch is checked against Newton
shooting (the periodic-orbit equations of the ODEs) and direct time integration."""

from __future__ import annotations

import numpy as np
import pytest

from conductor_cli.checks.switching import shooting_check, time_integration_check
from conductor_cli.engine.branch_switching import (
    DoubledBalance,
    SwitchStatus,
    embed_doubled,
)
from conductor_cli.engine.case import Case
from conductor_cli.engine.families import compute_families
from conductor_cli.engine.harmonic_balance import HarmonicBalance
from conductor_cli.engine.problem import PeriodicOrbitProblem
from conductor_cli.engine.settings import SolverSettings
from conductor_cli.model.equations import ConductorModel
from conductor_cli.model.params import Damper, ModelParams

ARM = Damper(xi_s=0.05, alpha_1=0.0005, alpha_2=0.05, c_d=0.5, k=5780.0, gamma=1e6)
PARAMS = ModelParams(dampers=(ARM, ARM))
# H = 8: the harmonic balance agrees with shooting to ~5e-10 here (H = 4: 2e-5, measured)
SETTINGS = SolverSettings(harmonics=8, floquet_steps=128)


@pytest.fixture(scope="module")
def switched():
    case = Case(PARAMS, (370.0, 380.0), SETTINGS, switch_branches=True)
    families = compute_families(case)
    problem = PeriodicOrbitProblem(ConductorModel(PARAMS), SETTINGS)
    return families, problem


def _strokes(branch):
    return branch.data[["damper_amplitude.1", "damper_amplitude.2"]].to_numpy()


@pytest.mark.xdist_group("test_branch_switching")  # the module fixture computed once
def test_branch_point_is_switched_to_an_asymmetric_branch(switched):
    families, _ = switched
    assert families.complete, families.reasons
    parent = families[1]
    bps = [b for b in parent.bifurcations if b.type == "branch_point"]
    assert len(bps) == 1 and bps[0].omega_s == pytest.approx(377.38535, abs=1e-4)
    (record,) = families.switches
    assert record.status == SwitchStatus.TRACED and record.parent == 1
    new = families[record.branch]
    assert new.start["kind"] == "branch_point" and new.start["parent"] == 1
    assert new.start["event"] == record.event
    # the parent is symmetric (both arms alike), the switched branch is not
    s_parent, s_new = _strokes(parent), _strokes(new)
    assert np.max(np.abs(s_parent[:, 0] - s_parent[:, 1]) / s_parent.max(axis=1)) < 1e-8
    assert np.max(np.abs(s_new[:, 0] - s_new[:, 1]) / s_new.max(axis=1)) > 0.5
    # it leaves from the branch point: its orbit nearest the BP has the BP's amplitude
    near = min(new.points, key=lambda p: abs(p.omega_s - bps[0].omega_s))
    assert near.observables.amplitude == pytest.approx(bps[0].amplitude, rel=1e-3)
    assert new.metadata()["start"]["parent"] == 1


@pytest.mark.xdist_group("test_branch_switching")
def test_switched_orbits_satisfy_the_periodic_orbit_equations(switched):
    families, problem = switched
    new = families[families.switches[0].branch]
    regular = [p for p in new.points if p.regular]
    stable = [p for p in regular if p.floquet.stable]
    unstable = [p for p in regular if not p.floquet.stable]
    assert stable and unstable
    for p in (min(stable, key=lambda q: q.floquet.floquet_max), unstable[len(unstable) // 2]):
        check = shooting_check(problem, p, tol=1e-5)
        assert check.passed, check.detail
        assert check.extra["shooting_stable"] == p.floquet.stable


@pytest.mark.xdist_group("test_branch_switching")
@pytest.mark.slow
def test_stable_switched_orbit_matches_time_integration(switched):
    """From the orbit's state perturbed by 1e-6, 100 periods: the trajectory stays on (and
    returns to) the orbit to 1e-5 (|mu|max 0.986: the perturbation decays to 0.24 of
    itself; at an unstable orbit, |mu|max 1.04, it would grow 50-fold)."""
    families, problem = switched
    new = families[families.switches[0].branch]
    p = min((q for q in new.points if q.regular and q.floquet.stable),
            key=lambda q: q.floquet.floquet_max)
    check = time_integration_check(problem, p, periods=100, tol=1e-5, perturbation=1e-6)
    assert check.passed, check.detail


@pytest.mark.xdist_group("test_branch_switching")
def test_doubled_balance_holds_the_period_one_orbit(switched):
    """The period-2 harmonic balance (phase b_2(w_j) = 0) at omega/2 with 2H harmonics: the
    parent's orbit embedded by harmonic h -> 2h solves it to the parent's own residual, and
    its Jacobian (phase row replaced) equals central differences of its residual."""
    families, problem = switched
    p = families[1].points[5]
    C2, om2 = embed_doubled(p.coefficients, p.omega, SETTINGS.harmonics)
    model = problem.model
    hb2 = DoubledBalance(model, 2 * SETTINGS.harmonics, 4 * 2 * SETTINGS.harmonics + 4)
    z2 = hb2.join(C2, om2)
    F1 = HarmonicBalance(model, SETTINGS.harmonics, SETTINGS.n_samples).residual(p.z, p.omega_s)
    F2, A2 = hb2.residual_and_jacobian(z2, p.omega_s)
    assert np.max(np.abs(F2)) <= 10 * max(np.max(np.abs(F1)), 1e-12)
    assert F2[-1] == C2[model.lock_in_index, 4]
    v = np.random.default_rng(0).standard_normal(z2.size)
    step = 1e-7
    d_fd = (hb2.residual(z2 + step * v, p.omega_s) - hb2.residual(z2 - step * v, p.omega_s))
    d_fd /= 2 * step
    assert np.allclose(A2[:, :-1] @ v, d_fd, rtol=1e-5, atol=1e-6 * np.max(np.abs(d_fd)))


@pytest.mark.parametrize("continuation", [
    {"omega_s": [300, 450], "switch_branches": "yes"},
    {"xi_s": [0.02, 0.3], "omega_s": 370, "switch_branches": True},
])
def test_bad_switch_branches_names_the_field(continuation):
    from conductor_cli.study.errors import UserInputError
    from conductor_cli.study.schema import parse_study

    with pytest.raises(UserInputError) as err:
        parse_study({"study": "t", "continuation": continuation})
    assert err.value.field == "continuation.switch_branches"


def test_switch_branches_reaches_the_case():
    from conductor_cli.study.schema import parse_study

    study = parse_study({"study": "t", "continuation": {"omega_s": [300, 450],
                                                        "switch_branches": True}})
    case = study.case(0)
    assert case.switch_branches and Case.from_dict(case.to_dict()) == case
    assert "switch_branches" not in Case().to_dict()  # other jobs' digests unchanged
