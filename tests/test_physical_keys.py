"""Every scalar physical damper field and the wind-block fields that enter the model as
continuation keys (model/physical_axis.py): the lens is the study parser's conversion (a
study with that value has the same parameters, exactly), dF/dp by complex step through the
lens against central differences, a branch in the key against fresh omega_s runs of the
parser's model at a sampled value, and bad keys through the CLI (one line, exit 2)."""

import numpy as np
import pytest
import yaml
from orbit_match import assert_orbits_match
from typer.testing import CliRunner

from conductor_cli.cli import app
from conductor_cli.engine.axis import ParameterAxis
from conductor_cli.engine.case import Case
from conductor_cli.engine.families import compute_families, lock_in_natural_frequency, orbits_at
from conductor_cli.engine.problem import PeriodicOrbitProblem
from conductor_cli.engine.settings import SolverSettings
from conductor_cli.model.equations import ConductorModel
from conductor_cli.study.schema import parse_study

L, EI, EA = 35.0, 1500.0, 3.0e7
T0 = 2.0 * EI * 80.33**2 / L**2  # the default s = 80.33
WS = 370.0
SETTINGS = SolverSettings(harmonics=5)
#: ILLUSTRATIVE damper data (not catalogue values), of the order of the default groups
DAMPER = {"x_s": 3.5, "M_c": 0.06, "M_d": 5.6, "K": 3.0e5, "K3": 4.0e12, "C_d": 10.0}
#: key -> a value inside the range the tests continue over (the study's value times 1.02)
KEYS = {**{f"conductor.dampers.1.{k}": 1.02 * v for k, v in DAMPER.items()},
        "conductor.mu": 1.02 * 0.06, "wind.alpha": 1.02 * 25.0, "wind.F": 1.02 * 140.0,
        "wind.air_density": 1.02 * 1.225, "wind.speed": 1.02 * 0.2387}


def study_data(cont: dict, **changes) -> dict:
    """A physical study with every key above given physically; ``changes``: {key: value}
    of the physical keys (as written in the study)."""
    conductor = {"L": L, "D": 0.03, "m": 1.6, "EI": EI, "EA": EA, "T": T0, "mu": 0.06,
                 "dampers": [dict(DAMPER)]}
    wind = {"speed": 0.2387, "wake": "paper", "alpha": 25.0, "F": 140.0}
    for key, value in changes.items():
        parts = key.split(".")
        if parts[1] == "dampers":
            conductor["dampers"][0][parts[3]] = value
        else:
            (conductor if parts[0] == "conductor" else wind)[parts[1]] = value
    return {"study": "keys", "conductor": conductor, "wind": wind, "continuation": cont}


def axis_study(key: str):
    value = KEYS[key]
    return parse_study(study_data({key: [value / 1.04, value * 1.01], "omega_s": WS}))


@pytest.mark.parametrize("key", sorted(KEYS))
def test_lens_is_the_parsers_conversion(key):
    """The model at the key's value through the lens equals the parser's model of a study
    that gives that value (the same conversion function, bit for bit), and the lens inverts."""
    study = axis_study(key)
    case = study.case()
    assert case.lens is not None and case.axis == key
    assert Case.from_dict(case.to_dict()) == case
    direct = parse_study(study_data({"omega_s": [360, 380]}, **{key: KEYS[key]})).base_params
    assert case.params_at(KEYS[key]) == direct
    assert case.lens.value_of(direct) == pytest.approx(KEYS[key], rel=1e-14)
    assert case.lens.value_of(study.base_params) == pytest.approx(KEYS[key] / 1.02, rel=1e-14)


@pytest.mark.parametrize("key", sorted(KEYS))
def test_complex_step_dF_dp_matches_central_differences(key):
    """dF/dp through the lens (complex step) against (a) the five-point central difference
    of F at p -+ h, -+ 2h, h = 1e-2 p (truncation O(h^4)), to 1e-6 relative plus the
    rounding error of the quotient, 10 eps max|F| / h (the residual holds terms ~1e5 while
    the p column of the small-damping keys is ~1e-1: no difference quotient resolves it
    better), and (b) the chain rule dF/dgroup dgroup/dp with dF/dgroup the complex step of
    the nondimensional key (tests/test_codim2.py checks it) and dgroup/dp a central
    difference of the scalar conversion, to 1e-10 of the column."""
    case = axis_study(key).case()
    lens = case.lens
    p0 = lens.value_of(case.params)
    axis = ParameterAxis(case.params, key, WS, case.omega_s_range, SETTINGS, lens=lens)
    rng = np.random.default_rng(5)
    z = 1e-2 * rng.standard_normal(axis.hb_at(p0).n_unknowns)
    z[-1] = 1.0
    F0, J = axis.jacobian(z, p0)
    column = J[:, -1]
    assert np.linalg.norm(column) > 0

    def F(p):
        return axis.jacobian(z, p)[0]

    h = 1e-2 * p0
    central = (-F(p0 + 2 * h) + 8 * F(p0 + h) - 8 * F(p0 - h) + F(p0 - 2 * h)) / (12 * h)
    rounding = 10 * np.finfo(float).eps * np.abs(F0).max() / h
    assert np.allclose(column, central, rtol=1e-6,
                       atol=1e-8 * np.abs(central).max() + rounding)
    (group_key,) = lens.model_keys
    g0 = float(case.params.value(group_key))
    group_axis = ParameterAxis(case.params, group_key, WS, (0.5 * g0, 1.5 * g0), SETTINGS)
    dF_dg = group_axis.jacobian(z, g0)[1][:, -1]
    hg = 1e-4 * p0
    dg_dp = (lens.groups(p0 + hg)[group_key] - lens.groups(p0 - hg)[group_key]) / (2 * hg)
    np.testing.assert_allclose(column, dF_dg * dg_dp, rtol=0,
                               atol=1e-10 * np.abs(column).max())


@pytest.mark.parametrize("key", ["conductor.dampers.1.K", "wind.air_density"])
def test_branch_in_the_key_matches_fresh_runs_of_the_parsers_model(key):
    """Continued in the key at omega_s = 370, the orbits at the value KEYS[key] equal those
    of an omega_s run of the study that gives that value (amplitude and period 1e-8)."""
    study = axis_study(key)
    case = study.case()
    fams = compute_families(Case(case.params, case.omega_s_range, SETTINGS, axis=key,
                                 omega_s=WS, lens=case.lens))
    assert fams.complete, fams.reasons
    value = KEYS[key]
    params = parse_study(study_data({"omega_s": [360, 380]}, **{key: value})).base_params
    fresh = compute_families(Case(params, (365.0, 375.0), SETTINGS))
    problem = PeriodicOrbitProblem(ConductorModel(params), SETTINGS,
                                   omega_ref=lock_in_natural_frequency(params))
    reference = [p for _, p in orbits_at(problem, fresh.branches, WS)]
    axis = ParameterAxis(case.params, key, WS, case.omega_s_range, SETTINGS, lens=case.lens)
    ax_problem = PeriodicOrbitProblem(ConductorModel(params), SETTINGS,
                                      omega_ref=lock_in_natural_frequency(params), axis=axis)
    found = [p for _, p in orbits_at(ax_problem, fams.branches, value)]
    assert reference and len(found) == len(reference)
    assert_orbits_match(found, reference)


def two_mass_data(cont: dict, second_x_s: float = DAMPER["x_s"]) -> dict:
    """study_data with a second damper mass (another M_d, K, C_d) at ``second_x_s``: one
    damper of two modal masses where both lie at one position."""
    data = study_data(cont)
    data["conductor"]["dampers"].append({**DAMPER, "x_s": second_x_s, "M_d": 3.1, "K": 1.0e5,
                                         "C_d": 6.0})
    return data


def test_the_whole_damper_position_moves_every_mass():
    """conductor.dampers.x_s: every damper mass to the one position (the parser's model of a
    study with both masses there, bit for bit), the lens inverts, and its complex step is
    1/L on every xi_s."""
    value = 1.02 * DAMPER["x_s"]
    study = parse_study(two_mass_data({"conductor.dampers.x_s": [value / 1.04, value * 1.01],
                                       "omega_s": WS}))
    case = study.case()
    assert case.lens.model_keys == ("dampers.1.xi_s", "dampers.2.xi_s")
    data = two_mass_data({"omega_s": [360, 380]}, second_x_s=value)
    data["conductor"]["dampers"][0]["x_s"] = value
    direct = parse_study(data).base_params
    assert case.params_at(value) == direct
    assert case.lens.value_of(direct) == pytest.approx(value, rel=1e-14)
    h = 1e-20
    step = case.lens.groups(value + 1j * h)
    assert all(v.imag / h == pytest.approx(1.0 / L, rel=1e-14) for v in step.values())


WIND_MAP = {"wind_speed": [0.229, 0.2548]}
BAD = {
    "whole damper at two positions": (
        two_mass_data({"conductor.dampers.x_s": [3.0, 4.0], "omega_s": WS}, second_x_s=5.0),
        "sweep", "continuation.conductor.dampers.x_s", "lie at x_s = 3.5, 5 m"),
    "strouhal": (study_data({"wind.strouhal": [0.18, 0.2], "omega_s": WS}), "sweep",
                 "continuation.wind.strouhal", "wind.air_density"),
    "no such field": (study_data({"conductor.dampers.1.Q": [1, 2], "omega_s": WS}), "sweep",
                      "continuation.conductor.dampers.1.Q", "conductor.dampers.P.C_d"),
    "negative mass": (study_data({"conductor.dampers.1.M_d": [-1.0, 6.0], "omega_s": WS}),
                      "sweep", "continuation.conductor.dampers.1.M_d", "> 0"),
    "speed in a wind-speed map": ({**study_data(WIND_MAP), "map": {"wind.speed": [0.2, 0.3]}},
                                  "map", "map.wind.speed", "continues in wind speed"),
    "lift from the model": ({**study_data({"omega_s": [360, 380]}),
                             "wind": {"wake": "paper"},
                             "map": {"wind.air_density": [1.0, 1.3]}},
                            "map", "map.wind.air_density", "give wind.speed"),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_physical_keys_exit_2_one_line(tmp_path, name):
    data, command, field, words = BAD[name]
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    result = CliRunner().invoke(app, [command, str(path), "--out", str(tmp_path / "out")])
    assert result.exit_code == 2, result.output
    lines = [ln for ln in result.output.splitlines() if ln.strip()]
    assert len(lines) == 1, result.output
    assert str(path) in lines[0] and field in lines[0] and words in lines[0], lines[0]
    assert not (tmp_path / "out").exists()
