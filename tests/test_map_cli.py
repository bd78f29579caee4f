"""`conductor map`: bad map blocks are one line and exit 2; the output files of a small map."""

import json

import pandas as pd
import pytest
from typer.testing import CliRunner

from conductor_cli.cli import app
from conductor_cli.engine.case import Case
from conductor_cli.engine.codim2.map import compute_map
from conductor_cli.engine.settings import SolverSettings
from conductor_cli.model.params import ModelParams
from conductor_cli.study.map_output import write_map_outputs
from conductor_cli.study.schema import parse_study

BAD_MAPS = {
    "not_continuable": ("map:\n  beam_modes: [1, 3]\n", "map.beam_modes", "continuable keys"),
    "unknown": ("map:\n  x_s: [1, 3]\n", "map.x_s", "continuable keys"),
    "two_keys": ("map:\n  xi_s: [0.1, 0.2]\n  c_d: [1, 2]\n", "map", "one continuable key"),
    "bounds_order": ("map:\n  xi_s: [0.3, 0.2]\n", "map.xi_s", "low < high"),
    "bounds_outside": ("map:\n  xi_s: [0.1, 1.5]\n", "map.xi_s[2]", "(0, 1)"),
    "bad_damper": ("map:\n  dampers.2.c_d: [1, 2]\n", "map.dampers.2.c_d", "damper index"),
    "missing": ("study: t\n", "", "map: missing"),
    "with_axis": ("continuation:\n  c_d: [1, 2]\n  omega_s: 380\nmap:\n  xi_s: [0.1, 0.2]\n",
                  "map", "over an omega_s range"),
}


@pytest.mark.parametrize("case", sorted(BAD_MAPS))
def test_bad_map_block_one_line_exit_2(tmp_path, case):
    text, field, words = BAD_MAPS[case]
    path = tmp_path / f"{case}.yaml"
    path.write_text(text)
    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["map", str(path), "--out", str(out)])
    assert result.exit_code == 2, result.output
    err = result.stderr.strip()
    assert len(err.splitlines()) == 1 and str(path) in err, err
    assert field in err and words in err, err
    assert not out.exists()


@pytest.fixture(scope="module")
def small_map():
    case = Case(ModelParams().with_values(xi_s=0.1), (355.0, 395.0),
                SolverSettings(harmonics=5))
    return compute_map(case, "xi_s", (0.095, 0.105), seeds=(0.1,))


@pytest.mark.xdist_group("test_map_cli")  # the module fixture computed once
def test_map_output_files(tmp_path, small_map):
    study = parse_study({"study": "small", "continuation": {"omega_s": [355, 395]},
                         "solver": {"harmonics": 5}, "map": {"xi_s": [0.095, 0.105]}})
    written = write_map_outputs(study, small_map, tmp_path, 1.0)
    names = {p.name for p in written}
    assert {"curves.csv", "peak.csv", "map.png", "peak.png", "manifest.json"} <= names
    curves = pd.read_csv(tmp_path / "curves.csv", keep_default_na=False)
    assert list(curves.columns[:6]) == ["curve", "type", "omega_s", "xi_s", "amplitude",
                                        "omega"]
    assert "codim2" in curves.columns
    assert set(curves["type"]) == {"fold", "hopf", "torus"}
    peak = pd.read_csv(tmp_path / "peak.csv")
    assert list(peak.columns[:4]) == ["xi_s", "amplitude", "omega_s", "omega"]
    assert peak["xi_s"].min() == pytest.approx(0.095) and peak["xi_s"].max() == \
        pytest.approx(0.105)
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert manifest["outputs"]["curves.csv"]["rows"] == len(curves)
    assert manifest["map"]["hysteresis"] == [[pytest.approx(0.095), pytest.approx(0.105)]]
    assert manifest["study"]["map"] == {"xi_s": [0.095, 0.105]}
    # the seed's one-parameter run: its located maximum is on the written peak curve
    seed = manifest["map"]["seeds"][0]
    row = peak.iloc[(peak["xi_s"] - 0.1).abs().argmin()]
    assert row["xi_s"] == pytest.approx(0.1, abs=1e-9)
    assert row["amplitude"] == pytest.approx(seed["amplitude_max"]["amplitude"], rel=1e-6)


@pytest.mark.xdist_group("test_map_cli")
def test_hopf_curves_match_hopf_points_located_at_fixed_p(small_map):
    """Each Hopf curve point is the Hopf point that hopf.find_hopf_points locates (grid
    scan and Brent's method) in the model at that p."""
    from conductor_cli.engine.hopf import find_hopf_points
    from conductor_cli.model.equations import ConductorModel

    hopf_curves = [c for c in small_map.curves if c.type == "hopf"]
    assert len(hopf_curves) == 2
    for c in hopf_curves:
        q = c.points[len(c.points) // 3]
        model = ConductorModel(ModelParams().with_values(xi_s=q.p))
        found = find_hopf_points(model, (q.omega_s * 0.99, q.omega_s * 1.01))
        assert min(abs(h.omega_s - q.omega_s) for h in found) <= 1e-9 * q.omega_s


@pytest.mark.xdist_group("test_map_cli")
def test_fold_curve_spans_the_bounds_and_has_unit_multiplier(small_map):
    folds = [c for c in small_map.curves if c.type == "fold"]
    assert len(folds) == 1 and folds[0].status == "parameter_bound"
    assert folds[0].p_range == (pytest.approx(0.095), pytest.approx(0.105))
    # at a fold a non-trivial multiplier is 1 (the fold's own): floquet_max >= 1 - 1e-6
    assert all(q.floquet_max >= 1.0 - 1e-6 for q in folds[0].points)
    # at a torus point a complex pair is on the unit circle (monodromy, a second method)
    for c in (c for c in small_map.curves if c.type == "torus"):
        assert all(q.floquet_max >= 1.0 - 1e-5 for q in c.points)
