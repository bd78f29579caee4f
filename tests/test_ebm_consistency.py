"""Consistency of the two methods (issue 12): the nonlinear continuation with the calibrated
wake and the Kraus self-damping term against the project's EBM with the CIGRE law and the Kraus
law, for the Aster 570 span with the published SDM damper (configs/aster570_350m_damper*.yaml;
docs/engineering.md Sec. 7). The continuation range is narrowed around the wind speed to keep
the test fast; the orbit at the wind speed is the one the full study traces there."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from conductor_cli.engine.families import compute_families, orbits_at
from conductor_cli.engine.problem import PeriodicOrbitProblem
from conductor_cli.model.equations import ConductorModel
from conductor_cli.model.physical import omega_s_from_speed
from conductor_cli.study.ebm_compare import ebm_at_frequency, tuned_orbits
from conductor_cli.study.ebm_report import run_ebm
from conductor_cli.study.schema import load_study

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def _narrowed(tmp_path, name, speed):
    text = (CONFIGS / f"{name}.yaml").read_text()
    lo, hi = speed - 0.02 * speed, speed + 0.02 * speed
    wide = f"[{speed - 0.05 * speed:g}, {speed + 0.05 * speed:g}]"
    assert text.count(f"wind_speed: {wide}") == 2
    path = tmp_path / f"{name}.yaml"
    path.write_text(text.replace(f"wind_speed: {wide}", f"wind_speed: [{lo:g}, {hi:g}]"))
    return load_study(path)


def _model_and_ebm(tmp_path, name, speed):
    """(largest stable lock-in orbit at the wind speed [mm], its study, the stable lock-in
    branches) of the narrowed study."""
    study = _narrowed(tmp_path, name, speed)
    case = study.case(0)
    families = compute_families(case)
    locked = [b for b in families if b.family == "lock-in" and b.data["stable"].any()]
    assert locked, families.metadata()
    c = study.physical.conductor
    problem = PeriodicOrbitProblem(ConductorModel(case.params), case.settings)
    ws = omega_s_from_speed(speed, c, study.physical.wind.strouhal)
    stable = [p for _, p in orbits_at(problem, locked, ws) if p.floquet.stable]
    assert stable
    return max(p.observables.displacement_max for p in stable) * c.r * 1e3, study, locked


def _ebm_mm(study, speed, attachment):
    block = dict(study.ebm_block, wind_speed=[0.99 * speed, 1.01 * speed], points=3,
                 attachment=attachment)
    ebm, _ = run_ebm(study, block)
    assert ebm.wind_speed[1] == pytest.approx(speed, rel=1e-12)
    return 1e3 * float(ebm.y_max[1]), ebm.status[1].value


def test_stable_lock_in_orbit_at_1_m_s_is_within_15_percent_of_the_ebm(tmp_path):
    """configs/aster570_350m_damper.yaml (one-mode window with residual modes: within 0.1 %
    of the converged full basis, tests/test_residual_modes.py): the largest stable lock-in
    orbit at 1 m/s against the EBM at 1 m/s, the usual free-wave EBM (measured 17.66 / 20.75
    mm = 0.851) and the EBM with the compliant attachment (17.66 / 18.19 = 0.971); and the
    stable orbit at nu = omega_s/omega = 1 (the EBM's assumption f = St V/D) against the EBM
    at its frequency (17.42 / 20.78 = 0.838 free wave, 17.42 / 18.20 = 0.957 compliant)."""
    y_model, study, locked = _model_and_ebm(tmp_path, "aster570_350m_damper", 1.0)
    ratios = {}
    for attachment, measured in (("free_wave", 0.851), ("compliant", 0.971)):
        y_ebm, status = _ebm_mm(study, 1.0, attachment)
        assert status == "ok"
        ratios[attachment] = y_model / y_ebm
        assert abs(ratios[attachment] - 1.0) < 0.15
        assert ratios[attachment] == pytest.approx(measured, abs=0.01)
    c = study.physical.conductor
    at_one = tuned_orbits(pd.concat([b.data for b in locked]))
    assert len(at_one) == 1
    y_tuned = at_one[0].displacement_max * c.r
    for attachment, measured in (("free_wave", 0.838), ("compliant", 0.957)):
        ratio = y_tuned / ebm_at_frequency(study, at_one[0].frequency_hz, attachment)
        assert ratio == pytest.approx(measured, abs=0.01)
    assert abs(ratio - 1.0) < 0.05  # the compliant EBM at nu = 1


def test_at_2_m_s_the_damper_bounces_on_its_span_end_segment(tmp_path):
    """configs/aster570_350m_damper_2ms.yaml: at 12 Hz the damper's mass resonates on the
    1 m segment between it and the clamp (T / x = 37 kN/m against about 7 kg: 11.6 Hz), so
    its attachment moves far more than the free standing wave and the damper takes out about
    twice the power (the lock-in mode's damping ratio with the damper is 5.28e-4 against
    2.46e-4 in a bare window, tests/test_residual_modes.py). The nonlinear orbit (3.67 mm)
    and the EBM with the compliant attachment (2.54 mm) both lie far below the free-wave EBM
    (15.05 mm): the ratio is 0.244, outside 15 %, for a physical reason the free-wave EBM
    does not hold (docs/engineering.md Sec. 7); model and compliant EBM are both at
    y/D ~ 0.1, where the calibrated wake and the CIGRE law part (docs/model.md Sec. 9). (On
    the narrowed range of this test the orbit is 3.56 mm.)"""
    y_model, study, _ = _model_and_ebm(tmp_path, "aster570_350m_damper_2ms", 2.0)
    free, _ = _ebm_mm(study, 2.0, "free_wave")
    compliant, _ = _ebm_mm(study, 2.0, "compliant")
    # the narrowed range's orbit at 2 m/s is 3.56 mm (the full study's 3.67 mm)
    assert y_model / free == pytest.approx(0.24, abs=0.015)
    assert y_model / compliant == pytest.approx(1.42, abs=0.05)
    assert max(y_model, compliant) < 0.3 * free


def test_tuned_orbits_interpolate_the_crossing_of_nu_1_on_stable_segments_only():
    data = pd.DataFrame({
        "branch": [0, 0, 0, 0, 1, 1],
        "omega_s": [0.98, 1.0, 1.02, 1.04, 1.0, 1.0],
        "omega": [1.0, 0.98, 1.0, 1.0, 1.1, 0.9],
        "stable": [True, True, False, True, False, False],
        "frequency_hz": [5.0, 6.0, 7.0, 8.0, 1.0, 1.0],
        "displacement_max": [1.0, 3.0, 5.0, 7.0, 1.0, 1.0],
    })
    out = tuned_orbits(data)
    # nu = 0.98, 1.0204, 1.02, 1.04: crossing between rows 0 and 1 (both stable) at t = 0.02 /
    # 0.0404; the row 1-2 pair holds no crossing, branch 1 crosses on unstable rows only
    assert len(out) == 1
    t = 0.02 / (1.0 / 0.98 - 0.98)
    assert out[0].frequency_hz == pytest.approx(5.0 + t, rel=1e-12)
    assert out[0].displacement_max == pytest.approx(1.0 + 2 * t, rel=1e-12)
    assert out[0].branch == 0
