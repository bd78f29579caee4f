"""`conductor map` on a physical wind-speed study: curves.csv and peak.csv carry the wind
speed (m/s) and the physical key in its unit, peak.csv the fymax stress; the map is computed
with the study's lift law (f_L ~ V^2) and agrees with the study's own one-parameter run
written by the sweep's engineering columns."""

import math

import numpy as np
import pandas as pd
import pytest

from conductor_cli.engine.codim2.map import compute_map
from conductor_cli.engine.codim2.peak import located_peak
from conductor_cli.engine.families import compute_families
from conductor_cli.model.physical import speed_from_omega_s
from conductor_cli.study.engineering import add_engineering_columns
from conductor_cli.study.map_output import write_map_outputs
from conductor_cli.study.map_run import map_case
from conductor_cli.study.schema import parse_study

L, EI, EA = 35.0, 1500.0, 3.0e7
T0 = 2.0 * EI * 80.33**2 / L**2  # the default s = 80.33
KEY = "conductor.dampers.1.x_s"


def wind_study(map_block: dict) -> dict:
    """ILLUSTRATIVE numbers (not catalogue data): the default groups at xi_s = 0.1, f_L =
    148.1 at V = 0.2387 m/s (the paper's wake)."""
    return {"study": "wind_map",
            "conductor": {"L": L, "D": 0.03, "m": 1.6, "EI": EI, "EA": EA, "T": T0,
                          "wire_diameter": 0.004, "wire_modulus": 7.0e10,
                          "dampers": [{"x_s": 3.5}]},
            "wind": {"speed": 0.2387, "wake": "paper"},
            "continuation": {"wind_speed": [0.229, 0.2548]},
            "solver": {"harmonics": 4},
            "map": map_block}


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    study = parse_study(wind_study({KEY: [3.45, 3.55]}))
    result = compute_map(map_case(study), KEY, (3.45, 3.55), seeds=(3.5,), with_torus=False,
                         lens=study.map_lens)
    out = tmp_path_factory.mktemp("wind_map")
    files = write_map_outputs(study, result, out, 1.0)
    return study, result, out, {p.name for p in files}


@pytest.mark.xdist_group("test_map_physical")  # the module fixture computed once
def test_physical_map_columns_and_units(written):
    study, result, out, names = written
    assert {"curves.csv", "peak.csv", "map.png", "peak.png", "peak_stress.png",
            "peak_stress.svg"} <= names
    curves = pd.read_csv(out / "curves.csv", keep_default_na=False)
    assert list(curves.columns[:7]) == ["curve", "type", "omega_s", "wind_speed", KEY,
                                        "amplitude", "omega"]
    c = study.physical.conductor
    st = study.physical.wind.strouhal
    np.testing.assert_allclose(curves["wind_speed"],
                               speed_from_omega_s(curves["omega_s"].to_numpy(), c, st),
                               rtol=1e-9)
    assert curves[KEY].min() == pytest.approx(3.45) and curves[KEY].max() == \
        pytest.approx(3.55)  # metres, not xi_s
    assert {"fold", "hopf"} <= set(curves["type"])
    peak = pd.read_csv(out / "peak.csv")
    assert {"wind_speed", "amplitude_mm", "stress_mpa"} <= set(peak.columns)
    assert peak[KEY].min() == pytest.approx(3.45) and peak[KEY].max() == pytest.approx(3.55)
    assert (peak["stress_mpa"] > 0).all()


@pytest.mark.xdist_group("test_map_physical")
def test_physical_map_peak_is_the_wind_speed_runs_peak(written):
    """At the seed x_s = 3.5 m, the peak.csv row is the located amplitude maximum of the
    study's own wind-speed run (the sweep's job, with f_L ~ V^2): wind speed, amplitude_mm and
    stress_mpa equal the sweep's engineering columns there; a fixed-lift run peaks
    elsewhere (so the map did use the lift law)."""
    study, result, out, _ = written
    peak = pd.read_csv(out / "peak.csv")
    row = peak.iloc[(peak[KEY] - 3.5).abs().argmin()]
    assert row[KEY] == pytest.approx(3.5, abs=1e-12)
    case = study.case(0)
    families = compute_families(case)
    loc = located_peak(case, families)
    branch = next(b for b in families if any(p is loc for p in b.points))
    data = add_engineering_columns(branch.data, study.engineering)
    at = data.iloc[int(np.argmin(np.abs(data["omega_s"] - loc.omega_s)))]
    assert at["omega_s"] == pytest.approx(loc.omega_s, rel=1e-12)
    assert row["omega_s"] == pytest.approx(loc.omega_s, rel=1e-6)
    assert row["wind_speed"] == pytest.approx(at["wind_speed"], rel=1e-6)
    assert row["amplitude_mm"] == pytest.approx(at["amplitude_mm"], rel=1e-6)
    assert row["stress_mpa"] == pytest.approx(at["stress_amplitude_mpa"], rel=1e-6)
    fixed = case.with_params(case.params.with_values(lift_reference_omega_s=None))
    fixed_peak = located_peak(fixed)
    assert abs(fixed_peak.observables.amplitude - row["amplitude"]) > 1e-4 * row["amplitude"]
    assert math.isfinite(row["stress_mpa"])
