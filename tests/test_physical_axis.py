"""Continuation in a physical key (model/physical_axis.py): a damper position x_s in metres and
the conductor tension T in N, checked against the continuation in xi_s = x_s/L, fresh omega_s
runs at a sampled tension, and central differences of the residual."""

import math

import numpy as np
import pytest
from orbit_match import assert_orbits_match

from conductor_cli.engine.axis import ParameterAxis
from conductor_cli.engine.case import Case
from conductor_cli.engine.families import compute_families, lock_in_natural_frequency, orbits_at
from conductor_cli.engine.problem import PeriodicOrbitProblem
from conductor_cli.engine.settings import SolverSettings
from conductor_cli.model.equations import ConductorModel
from conductor_cli.model.params import ModelParams, ParameterError
from conductor_cli.model.physical import Conductor, conductor_groups
from conductor_cli.model.physical_axis import PhysicalLens, tension_groups

SETTINGS = SolverSettings(harmonics=5)
WS = 370.0
L, EI, EA = 35.0, 1500.0, 3.0e7
T0 = 2.0 * EI * 80.33**2 / L**2  # the tension of the default s = 80.33
XI_BOUNDS = (0.08, 0.14)
X_LENS = PhysicalLens("conductor.dampers.1.x_s", L, EI, EA)
T_LENS = PhysicalLens("conductor.T", L, EI, EA)
BASE = ModelParams().with_values({"xi_s": 0.1, **tension_groups(T0, L, EI, EA)})


def test_tension_groups_is_the_parser_conversion_and_inverts():
    c = Conductor(L=L, D=0.03, m=1.6, EI=EI, EA=EA, T=T0)
    g = conductor_groups(c)
    assert g["s"] == pytest.approx(80.33, rel=1e-14)
    assert (g["s"], g["lambda"]) == (tension_groups(T0, L, EI, EA)["s"],
                                     tension_groups(T0, L, EI, EA)["lambda"])
    assert g["lambda"] == pytest.approx(1.0 - T0 / EA, rel=1e-15)
    assert T_LENS.value_of(BASE) == pytest.approx(T0, rel=1e-14)
    assert X_LENS.value_of(BASE) == pytest.approx(0.1 * L, rel=1e-14)
    rts = PhysicalLens("conductor.tension_rts", L, EI, EA, rts=4 * T0)
    assert rts.value_of(BASE) == pytest.approx(0.25, rel=1e-14)
    assert rts.groups(0.25)["s"] == pytest.approx(80.33, rel=1e-14)


@pytest.mark.parametrize("lens", [X_LENS, T_LENS], ids=["x_s", "T"])
def test_complex_step_dF_dp_matches_central_differences(lens):
    """dF/dp of the physical axis (complex step through the lens) against a central
    difference of F at p -+ h (h = 1e-5 p: truncation ~1e-10 relative)."""
    p0 = lens.value_of(BASE)
    axis = ParameterAxis(BASE, lens.key, WS, (0.9 * p0, 1.1 * p0), SETTINGS, lens=lens)
    rng = np.random.default_rng(3)
    hb = axis.hb_at(p0)
    z = 1e-2 * rng.standard_normal(hb.n_unknowns)
    z[-1] = 1.0
    _, J = axis.jacobian(z, p0)
    h = 1e-5 * p0
    Fp, _ = axis.jacobian(z, p0 + h)
    Fm, _ = axis.jacobian(z, p0 - h)
    central = (Fp - Fm) / (2 * h)
    assert np.linalg.norm(J[:, -1]) > 0
    assert np.allclose(J[:, -1], central, rtol=1e-6, atol=1e-8 * np.abs(central).max())


def _branches(case):
    fams = compute_families(case)
    assert fams.complete, fams.reasons
    return sorted(fams.branches, key=lambda b: (b.family, b.branch_id))


def test_x_s_continuation_equals_the_xi_s_continuation_point_by_point():
    xi = _branches(Case(BASE, XI_BOUNDS, SETTINGS, axis="xi_s", omega_s=WS))
    x_case = Case(BASE, (XI_BOUNDS[0] * L, XI_BOUNDS[1] * L), SETTINGS, axis=X_LENS.key,
                  omega_s=WS, lens=X_LENS)
    assert Case.from_dict(x_case.to_dict()) == x_case
    xs = _branches(x_case)
    assert len(xs) == len(xi) == 2
    for a, b in zip(xi, xs, strict=True):
        assert list(b.data.columns[:3]) == ["branch", "family", X_LENS.key]
        assert len(a.data) == len(b.data)
        # each orbit is within newton_tol (relative) of the exact one: two runs, 2 tol apart;
        # a located bifurcation is placed to bifurcation_tol in the parameter (its bracket)
        located = (a.data["bifurcation"].fillna("").astype(str) != "").to_numpy()
        assert located.any() and np.array_equal(located, (
            b.data["bifurcation"].fillna("").astype(str) != "").to_numpy())
        for rows, tol in ((~located, 2 * SETTINGS.newton_tol),
                          (located, SETTINGS.bifurcation_tol)):
            np.testing.assert_allclose(b.data[X_LENS.key][rows] / L, a.data["xi_s"][rows],
                                       rtol=tol)
            np.testing.assert_allclose(b.data["amplitude"][rows], a.data["amplitude"][rows],
                                       rtol=tol)


def test_tension_continuation_orbit_equals_a_fresh_omega_s_run():
    t_case = Case(BASE, (0.99 * T0, 1.02 * T0), SETTINGS, axis=T_LENS.key, omega_s=WS,
                  lens=T_LENS)
    branches = _branches(t_case)
    assert branches
    T = 1.01 * T0
    params = BASE.with_values(tension_groups(T, L, EI, EA))  # as a study with that tension
    fresh = compute_families(Case(params, (365.0, 375.0), SETTINGS))
    problem = PeriodicOrbitProblem(ConductorModel(params), SETTINGS,
                                   omega_ref=lock_in_natural_frequency(params))
    reference = [p for _, p in orbits_at(problem, fresh.branches, WS)]
    axis = ParameterAxis(BASE, T_LENS.key, WS, t_case.omega_s_range, SETTINGS, lens=T_LENS)
    ax_problem = PeriodicOrbitProblem(ConductorModel(params), SETTINGS,
                                      omega_ref=lock_in_natural_frequency(params), axis=axis)
    found = [p for _, p in orbits_at(ax_problem, branches, T)]
    assert reference and len(found) == len(reference)
    assert_orbits_match(found, reference)


def test_bad_physical_keys():
    with pytest.raises(ParameterError, match="physical keys: conductor.dampers.P.x_s"):
        PhysicalLens("conductor.EI", L, EI, EA)
    with pytest.raises(ParameterError, match="damper 2 does not exist"):
        PhysicalLens("conductor.dampers.2.x_s", L, EI, EA)
    with pytest.raises(ParameterError, match="needs conductor.rts"):
        PhysicalLens("conductor.tension_rts", L, EI, EA)
    with pytest.raises(ParameterError, match="conductor.dampers.1.x_s: must lie inside"):
        X_LENS.params_at(BASE, 40.0)


# -- the study: continuation: {conductor.KEY: [low, high], omega_s: VALUE} --------------------
def _study(cont: dict, dampers=({"x_s": 3.5},)) -> dict:
    """A physical study of the span above (ILLUSTRATIVE numbers, not catalogue data)."""
    conductor = {"L": L, "D": 0.03, "m": 1.6, "EI": EI, "EA": EA, "tension_rts": 0.25,
                 "rts": 4 * T0}
    if dampers:
        conductor["dampers"] = [dict(d) for d in dampers]
    return {"conductor": conductor, "continuation": cont}


def test_study_with_a_physical_axis_builds_the_lens_case():
    from conductor_cli.study.schema import parse_study

    study = parse_study(_study({"conductor.dampers.1.x_s": [2.8, 4.9], "omega_s": WS}))
    case = study.case()
    assert (case.axis, case.omega_s, case.omega_s_range) == (X_LENS.key, WS, (2.8, 4.9))
    assert case.lens == PhysicalLens(X_LENS.key, L, EI, EA, 4 * T0)
    assert Case.from_dict(case.to_dict()) == case
    # the model at x_s is the parser's model of a study with that x_s
    at = parse_study(_study({"omega_s": [360, 380]}, dampers=({"x_s": 4.2},))).base_params
    assert case.params_at(4.2) == at
    study = parse_study(_study({"conductor.tension_rts": [0.2, 0.3], "omega_s": WS}))
    at = parse_study({**_study({"omega_s": [360, 380]}),
                      "conductor": {**_study({})["conductor"], "tension_rts": 0.27}})
    assert study.case().params_at(0.27).s == pytest.approx(at.base_params.s, rel=1e-15)
    assert study.case().params_at(0.27).lambda_ == pytest.approx(
        at.base_params.lambda_, rel=1e-15)


BAD_STUDIES = {
    "unknown physical key": ({"conductor.EI": [1000, 2000], "omega_s": WS},
                             "continuation.conductor.EI", "conductor.dampers.P.x_s"),
    "no such damper": ({"conductor.dampers.3.x_s": [1, 2], "omega_s": WS},
                       "continuation.conductor.dampers.3.x_s", "damper 3 does not exist"),
    "outside the span": ({"conductor.dampers.1.x_s": [1, 40], "omega_s": WS},
                         "continuation.conductor.dampers.1.x_s", "inside the span"),
    "rts fraction >= 1": ({"conductor.tension_rts": [0.2, 4.0], "omega_s": WS},
                          "continuation.conductor.tension_rts", "(0, 1)"),
    "tension above EA": ({"conductor.T": [1e4, 4e7], "omega_s": WS},
                         "continuation.conductor.T", "below EA"),
}


@pytest.mark.parametrize("name", sorted(BAD_STUDIES))
def test_bad_physical_axis_keys_exit_2_one_line(tmp_path, name):
    import yaml
    from typer.testing import CliRunner

    from conductor_cli.cli import app

    cont, field, other = BAD_STUDIES[name]
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(_study(cont), sort_keys=False))
    result = CliRunner().invoke(app, ["sweep", str(path), "--out", str(tmp_path / "out")])
    assert result.exit_code == 2, result.output
    lines = [ln for ln in result.output.splitlines() if ln.strip()]
    assert len(lines) == 1, result.output
    assert str(path) in lines[0] and field in lines[0] and other in lines[0], lines[0]
    assert not (tmp_path / "out").exists()


# -- optimise: a physical key maps through the same lens -------------------------------------
OPT_FAST = {"continuation": {"omega_s": [365, 390]},
            "solver": {"harmonics": 4, "floquet_steps": 64}}


def test_optimise_objective_in_x_s_equals_the_objective_in_xi_s():
    """The objective evaluated at x_s = 4.2 m of a physical study is the objective at
    xi_s = 4.2/35 = 0.12 of the same study optimised in xi_s (one compute each)."""
    from conductor_cli.study.optimise import _Objective
    from conductor_cli.study.schema import parse_study

    x = parse_study({**_study({}, dampers=()), **OPT_FAST,
                     "optimise": {"conductor.dampers.1.x_s": [2.0, 5.0]}})
    xi = parse_study({**_study({}, dampers=()), **OPT_FAST, "optimise": {"xi_s": [0.06, 0.14]}})
    assert x.optimise.params_at(x.base_params, {X_LENS.key: 4.2}) == \
        xi.optimise.params_at(xi.base_params, {"xi_s": 4.2 / L})
    ex = _Objective(x, x.optimise, None)({X_LENS.key: 4.2}, "scan")
    ei = _Objective(xi, xi.optimise, None)({"xi_s": 4.2 / L}, "scan")
    assert math.isfinite(ex.result.value) and ex.result.value > 0
    assert ex.result.value == pytest.approx(ei.result.value, rel=1e-10)
    # optimum.json of that point names the physical key and holds xi_s = x_s/L
    from conductor_cli.study.optimise import OptimumResult, OptimumStatus
    from conductor_cli.study.optimum_output import optimum_record

    res = OptimumResult(x.optimise, dict(ex.values), ex, (ex,), {}, (),
                        OptimumStatus.INCOMPLETE, (), {}, None)
    rec = optimum_record(x, res)
    assert rec[X_LENS.key] == 4.2 and rec["bounds"] == {X_LENS.key: [2.0, 5.0]}
    assert rec["model"]["xi_s"] == pytest.approx(4.2 / L, rel=1e-15)


@pytest.mark.parametrize("block,field,other", [
    ({"conductor.EI": [1, 2]}, "optimise.conductor.EI", "physical keys"),
    ({"conductor.dampers.1.x_s": [2.0, 36.0]}, "optimise.conductor.dampers.1.x_s",
     "inside the span"),
])
def test_bad_physical_optimise_keys(block, field, other):
    from conductor_cli.study.errors import UserInputError
    from conductor_cli.study.schema import parse_study

    with pytest.raises(UserInputError, match=field.replace(".", r"\.")) as err:
        parse_study({**_study({}, dampers=()), **OPT_FAST, "optimise": block}, file="s.yaml")
    assert other in str(err.value) and "\n" not in str(err.value)


# -- map: a physical key maps through the same lens ------------------------------------------
def test_map_in_x_s_equals_the_map_in_xi_s_point_by_point():
    """Fold, Hopf and peak curves of a map in x_s [m] are those of the map in xi_s = x_s/L."""
    from conductor_cli.engine.codim2.map import compute_map

    case = Case(BASE, (355.0, 395.0), SETTINGS)
    xi = compute_map(case, "xi_s", (0.095, 0.105), seeds=(0.1,), with_torus=False)
    xs = compute_map(case, X_LENS.key, (0.095 * L, 0.105 * L), seeds=(0.1 * L,),
                     with_torus=False, lens=X_LENS)
    assert xs.key == X_LENS.key
    assert [c.type for c in xs.curves] == [c.type for c in xi.curves]
    assert {"fold", "hopf"} <= {c.type for c in xi.curves}
    for a, b in zip(xi.curves, xs.curves, strict=True):
        assert len(a.points) == len(b.points)
        np.testing.assert_allclose([q.p * L for q in a.points], [q.p for q in b.points],
                                   rtol=1e-10)
        np.testing.assert_allclose([q.omega_s for q in a.points],
                                   [q.omega_s for q in b.points], rtol=1e-10)
    assert len(xs.peak.points) == len(xi.peak.points) > 2
    np.testing.assert_allclose([q.amplitude for q in xs.peak.points],
                               [q.amplitude for q in xi.peak.points], rtol=1e-10)

