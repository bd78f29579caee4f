"""conductor optimise (issue 15, item 4): the optimum is confirmed by a dense one-parameter
sweep around it; the objectives against hand values; the optimise: block's errors."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from conductor_cli.cli import app
from conductor_cli.engine.families import Families, ResultStatus, compute_families
from conductor_cli.model.bending import fymax_stress
from conductor_cli.study.errors import UserInputError
from conductor_cli.study.objectives import (
    EvaluationContext,
    ValueStatus,
    peak_amplitude,
    peak_stress,
)
from conductor_cli.study.schema import parse_study

cli = CliRunner()

# the default damper at xi_s = 0.05 with the dashpot c_d free: a tuned-damper optimum inside
# [12, 15] (about 13.36, measured with the default solver settings over omega_s [300, 450]);
# coarse settings and a narrow range keep each job near 0.5 s
FAST = {"continuation": {"omega_s": [365, 390]},
        "solver": {"harmonics": 4, "floquet_steps": 64}}


def _study(optimise_block, **extra):
    return parse_study({"study": "t", "optimise": optimise_block, **FAST, **extra})


@pytest.mark.slow
def test_optimum_confirmed_by_dense_sweep(tmp_path):
    """``conductor optimise`` over c_d in [12, 15] (scan 3, then bounded Brent): optimum.json
    has the interface's fields, and a dense sweep around the optimum finds nothing lower
    (about 20 s of CPU: 15 jobs, the peak curve, 7 sweep jobs)."""
    import yaml

    data = {"study": "s", "optimise": {"c_d": [12.0, 15.0], "scan": 3}, **FAST}
    cfg = tmp_path / "s.yaml"
    cfg.write_text(yaml.safe_dump(data))
    out = tmp_path / "out"
    result = cli.invoke(app, ["optimise", str(cfg), "--out", str(out), "-q"])
    assert result.exit_code == 0, result.output
    rec = json.loads((out / "optimum.json").read_text())
    assert set(rec) >= {"c_d", "amplitude", "objective_value", "status", "tolerance",
                        "evaluations", "branches_csv"}
    assert rec["status"] == "ok", rec["notes"]
    assert rec["value_status"] == "located"
    assert rec["amplitude"] == rec["objective_value"]
    assert min(e["objective"] for e in rec["evaluations"]) == rec["objective_value"]
    assert (out / "optimum_branches.csv").read_text().startswith("c_d,branch,")
    assert (out / "objective.png").exists()
    c_opt, best = rec["c_d"], rec["objective_value"]
    assert 12.5 < c_opt < 14.5
    # the dense sweep: 7 values at spacing 0.015 (5x the optimiser's xatol, 1e-3 * 3) around
    # the optimum, each its own job
    case = parse_study(data).case(0)
    spacing = 0.015
    grid = c_opt + spacing * np.arange(-3, 4)
    values = []
    for c in grid:
        fam = compute_families(case.with_params(case.params.with_values({"c_d": float(c)})))
        values.append(peak_amplitude(fam, EvaluationContext()).value)
    values = np.array(values)
    # no sweep value is below the optimum (beyond rounding of the location), and the
    # sweep's own minimum is the optimum's grid point or a neighbour
    assert best <= values.min() * (1 + 1e-9)
    assert abs(int(np.argmin(values)) - 3) <= 1
    assert values[3] == pytest.approx(best, rel=1e-9)  # the same job recomputed
    # a minimum: the sweep rises on both sides, and so do the +-1 % tolerance neighbours
    assert values[0] > best and values[-1] > best
    tol = rec["tolerance"]["c_d"]
    assert tol["step"] == pytest.approx(0.03)
    assert tol["minus"]["change"] > 0 and tol["plus"]["change"] > 0
    # the second method: the peak curve (extended system) over [12, 15] has no point below
    # the optimum (beyond 1e-6 relative), and its lowest point is near it
    curve = rec["peak_curve"]
    assert curve["status"] == "complete" and curve["points"] > 5
    assert curve["relative_difference"] > -1e-6
    assert abs(curve["lowest"]["c_d"] - c_opt) < 0.2


class _Obs:
    def __init__(self, amplitude, omega, displacement_max):
        self.amplitude, self.omega, self.displacement_max = amplitude, omega, displacement_max


class _Point:
    def __init__(self, amplitude, omega, special="", bifurcation="", omega_s=300.0):
        self.observables = _Obs(amplitude, omega, 1.5 * amplitude)
        self.special, self.bifurcation, self.omega_s = special, bifurcation, omega_s


class _Branch:
    def __init__(self, branch_id, family, points):
        self.branch_id, self.family, self.points = branch_id, family, tuple(points)


def _families(*branches):
    return Families(tuple(branches), (), ResultStatus.COMPLETE)


def test_peak_is_the_largest_amplitude_not_the_largest_located_maximum():
    # a branch rising to the range end (0.6, no located maximum) and a small branch with a
    # located maximum (0.0045): the objective is 0.6, flagged range_edge
    rising = _Branch(1, "lock-in", [_Point(0.1, 350.0), _Point(0.6, 352.0)])
    small = _Branch(0, "wake", [_Point(0.004, 360.0), _Point(0.0045, 361.0, "amplitude_max"),
                                _Point(0.003, 362.0)])
    v = peak_amplitude(_families(small, rising), EvaluationContext())
    assert (v.value, v.status, v.branch, v.family) == (0.6, ValueStatus.RANGE_EDGE, 1,
                                                       "lock-in")
    peaked = _Branch(2, "wake", [_Point(0.5, 351.0), _Point(0.7, 353.0, "amplitude_max"),
                                 _Point(0.65, 354.0)])
    v = peak_amplitude(_families(small, rising, peaked), EvaluationContext())
    assert (v.value, v.status, v.branch) == (0.7, ValueStatus.LOCATED, 2)
    assert v.signature == ("located", 3, 2, 0)
    empty = peak_amplitude(_families(), EvaluationContext())
    assert empty.value == math.inf and empty.status == ValueStatus.NO_BRANCH


def test_peak_stress_is_the_fymax_formula_at_the_peak_orbit():
    eng = {"r": 0.01, "time_scale": 18.0, "m": 0.6, "EI_stress": 1500.0,
           "wire_diameter": 0.004, "wire_modulus": 7.0e10}
    br = _Branch(0, "lock-in", [_Point(0.1, 1500.0), _Point(0.2, 1400.0, "amplitude_max"),
                                _Point(0.15, 1300.0)])
    v = peak_stress(_families(br), EvaluationContext(eng))
    y_max = 0.01 * 1.5 * 0.2  # r * displacement_max, m
    f_hz = 1400.0 / (2 * math.pi * 18.0)
    # by hand: pi d E sqrt(m/EI) f y_max
    by_hand = math.pi * 0.004 * 7.0e10 * math.sqrt(0.6 / 1500.0) * f_hz * y_max / 1e6
    assert v.value == pytest.approx(by_hand, rel=1e-14)
    assert v.value == pytest.approx(float(fymax_stress(y_max, f_hz, 0.004, 7e10, 0.6,
                                                       1500.0)) / 1e6, rel=1e-14)
    assert v.amplitude == 0.2 and v.amplitude_mm == pytest.approx(3.0)


@pytest.mark.parametrize("block, field", [
    ({"speed": [1, 2]}, "optimise.speed"),
    ({"xi_s": [0.5, 0.1]}, "optimise.xi_s"),
    ({"xi_s": [0.1, 1.5]}, "optimise.xi_s[2]"),
    ({"xi_s": 0.1}, "optimise.xi_s"),
    ({"xi_s": [0.1, 0.2], "c_d": [10, 20], "k": [1e4, 2e4]}, "optimise"),
    ({"objective": "peak_amplitude"}, "optimise"),
    ({"xi_s": [0.1, 0.2], "objective": "lowest"}, "optimise.objective"),
    ({"xi_s": [0.1, 0.2], "objective": "peak_stress"}, "optimise.objective"),
    ({"xi_s": [0.1, 0.2], "scan": 2}, "optimise.scan"),
])
def test_bad_optimise_block_names_the_field(block, field):
    with pytest.raises(UserInputError) as err:
        _study(block)
    assert err.value.field == field


def test_optimise_refuses_a_parameter_axis():
    with pytest.raises(UserInputError) as err:
        parse_study({"study": "t", "optimise": {"c_d": [5, 40]},
                     "continuation": {"xi_s": [0.02, 0.3], "omega_s": 370}})
    assert err.value.field == "optimise" and "xi_s" in str(err.value)


def test_cli_refuses_a_study_without_optimise_block(tmp_path):
    cfg = tmp_path / "s.yaml"
    cfg.write_text("study: s\nsweep:\n  xi_s: [0.1]\n")
    result = cli.invoke(app, ["optimise", str(cfg), "--out", str(tmp_path / "out")])
    assert result.exit_code == 2
    assert "optimise" in result.output and "s.yaml" in result.output
    assert not (tmp_path / "out").exists()


def test_tolerance_step_is_10_mm_for_a_physical_position_else_1_percent():
    from conductor_cli.study.optimise import tolerance_step

    assert tolerance_step("conductor.dampers.1.x_s", 0.5, 2.0) == 0.010
    assert tolerance_step("conductor.dampers.x_s", 0.5, 3.0) == 0.010
    assert tolerance_step("dampers.1.xi_s", 0.0, 0.3) == pytest.approx(0.003)
    assert tolerance_step("conductor.dampers.1.M_d", 1.0, 3.0) == pytest.approx(0.02)


def test_damper_position_keys():
    from conductor_cli.model.physical_axis import is_damper_position_key

    assert is_damper_position_key("conductor.dampers.2.x_s")
    assert is_damper_position_key("conductor.dampers.x_s")
    assert not is_damper_position_key("conductor.dampers.1.M_d")
    assert not is_damper_position_key("dampers.1.xi_s")
    assert not is_damper_position_key("conductor.x_s")
