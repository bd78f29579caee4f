"""Continuation in a model parameter at a fixed omega_s (engine/axis.py), checked against the
omega_s continuation (an independent run of the stepper in the other parameter) and the fold
curve of engine/codim2."""

import numpy as np
import pytest
from orbit_match import assert_orbits_match

from conductor_cli.engine.case import Case
from conductor_cli.engine.families import compute_families, lock_in_natural_frequency
from conductor_cli.engine.problem import PeriodicOrbitProblem
from conductor_cli.engine.settings import SolverSettings
from conductor_cli.model.equations import ConductorModel
from conductor_cli.model.params import ModelParams, ParameterError
from conductor_cli.study.errors import UserInputError
from conductor_cli.study.schema import parse_study

SETTINGS = SolverSettings(harmonics=5)
WS = 370.0
BOUNDS = (0.08, 0.14)


@pytest.fixture(scope="module")
def xi_families():
    case = Case(ModelParams().with_values(xi_s=0.1), BOUNDS, SETTINGS, axis="xi_s", omega_s=WS)
    return compute_families(case)


@pytest.mark.xdist_group("test_parameter_axis")  # the module fixture computed once
def test_branches_in_xi_s_carry_the_key_and_the_fixed_omega_s(xi_families):
    assert xi_families.complete, xi_families.reasons
    assert len(xi_families) == 2
    for b in xi_families:
        df = b.data
        assert list(df.columns[:4]) == ["branch", "family", "xi_s", "omega_s"]
        assert (df["omega_s"] == WS).all()
        assert df["xi_s"].between(*BOUNDS).all()
        assert b.metadata()["axis"] == "xi_s"
    lock = next(b for b in xi_families if b.family == "lock-in")
    assert [p.bifurcation for p in lock.points if p.bifurcation == "fold"] == ["fold"]


@pytest.mark.xdist_group("test_parameter_axis")
def test_orbits_agree_with_the_omega_s_continuation(xi_families):
    """At sampled xi_s the orbits of the xi_s branches at omega_s = 370 are the orbits of the
    omega_s branches at xi_s (amplitude and period to 1e-8, same stability)."""
    for xi in (0.09, 0.11):
        params = ModelParams().with_values(xi_s=xi)
        omega_fams = compute_families(Case(params, (360.0, 380.0), SETTINGS))
        problem = PeriodicOrbitProblem(ConductorModel(params), SETTINGS,
                                       omega_ref=lock_in_natural_frequency(params))
        from conductor_cli.engine.families import orbits_at

        reference = [p for _, p in orbits_at(problem, omega_fams.branches, WS)]
        assert reference
        ax_problem = PeriodicOrbitProblem(
            ConductorModel(params), SETTINGS, omega_ref=lock_in_natural_frequency(params),
            axis=_axis(xi_families, params))
        found = [p for _, p in orbits_at(ax_problem, xi_families.branches, xi)]
        assert len(found) == len(reference)
        assert_orbits_match(found, reference)


def _axis(families, params):
    from conductor_cli.engine.axis import ParameterAxis

    return ParameterAxis(params, "xi_s", WS, BOUNDS, SETTINGS)


@pytest.mark.xdist_group("test_parameter_axis")
def test_fold_in_xi_s_lies_on_the_fold_curve(xi_families):
    """A fold of the xi_s branch at fixed omega_s is a point where F_z is singular: the fold
    curve (codim2) corrected at that xi_s passes through omega_s = 370 to 1e-6."""
    from conductor_cli.engine.codim2.curve import CurveTracer
    from conductor_cli.engine.codim2.fold import FoldSystem
    from conductor_cli.engine.codim2.peak import _plane

    lock = next(b for b in xi_families if b.family == "lock-in")
    fold = next(p for p in lock.points if p.bifurcation == "fold")
    xi = fold.omega_s  # the axis value
    case = Case(ModelParams().with_values(xi_s=xi), (340.0, 400.0), SETTINGS)
    tracer = CurveTracer(FoldSystem(_plane(case, "xi_s", BOUNDS), with_floquet=False), BOUNDS,
                         (340.0, 400.0))
    guess = np.concatenate([fold.z, [WS + 0.5, xi]])
    U, ok = tracer.correct_fixed(guess, guess.size - 1, xi)
    assert ok
    assert abs(U[-2] - WS) <= 1e-6 * WS


def test_case_and_study_validation():
    with pytest.raises(ParameterError, match="continuable keys"):
        Case(ModelParams(), (1.0, 3.0), axis="beam_modes", omega_s=WS)
    with pytest.raises(ParameterError, match="fixed omega_s"):
        Case(ModelParams(), BOUNDS, axis="xi_s")
    with pytest.raises(ParameterError, match="xi_s"):
        Case(ModelParams(), (0.1, 1.5), axis="xi_s", omega_s=WS)
    case = Case(ModelParams(), BOUNDS, axis="xi_s", omega_s=WS)
    assert Case.from_dict(case.to_dict()) == case
    assert "axis" not in Case().to_dict()  # omega_s jobs hash as before
    study = parse_study({"continuation": {"c_d": [50, 150], "omega_s": 380}})
    assert (study.axis, study.fixed_omega_s, study.omega_s_range) == ("c_d", 380.0,
                                                                       (50.0, 150.0))
    assert study.case().axis == "c_d" and study.plot_x == "c_d"
    bad = {
        "continuation.omega_s": {"continuation": {"xi_s": [0.1, 0.2], "omega_s": [300, 400]}},
        "continuation.beam_modes": {"continuation": {"beam_modes": [1, 2], "omega_s": 380}},
        "continuation.xi_s": {"continuation": {"xi_s": [0.2, 0.1], "omega_s": 380}},
        "continuation.start_omega_s": {"continuation": {"xi_s": [0.1, 0.2], "omega_s": 380,
                                                        "start_omega_s": [380]}},
    }
    for field, data in bad.items():
        with pytest.raises(UserInputError, match=field.replace(".", r"\.")):
            parse_study(data, file="s.yaml")
