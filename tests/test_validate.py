"""`conductor validate` end to end, and that a failing check fails the command."""

from __future__ import annotations

import json

import pandas as pd
import pytest
from typer.testing import CliRunner

from conductor_cli.checks import validation
from conductor_cli.cli import app


@pytest.fixture(scope="module")
def quick_checks():
    return validation.run_validation(quick=True)


@pytest.mark.xdist_group("quick_checks")  # one process computes the module fixture
def test_validate_quick_passes_and_writes_its_files(tmp_path, quick_checks, monkeypatch):
    calls = []

    def cached(omega_s=390.0, quick=False):
        calls.append((omega_s, quick))
        return quick_checks

    monkeypatch.setattr(validation, "run_validation", cached)
    result = CliRunner().invoke(app, ["validate", "--quick", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert calls == [(390.0, True)]
    nf = pd.read_csv(tmp_path / "natural_frequencies.csv")
    assert list(nf.columns) == ["mode", "computed_hz", "present_hz", "multiple_scales_hz",
                                "fea_hz", "rel_error_multiple_scales", "rel_error_fea"]
    assert (nf["rel_error_multiple_scales"].abs() <= 0.003).all()
    assert (nf["rel_error_fea"].abs() <= 0.012).all()
    pp = pd.read_csv(tmp_path / "phase_portrait.csv")
    amp = pp["w_continuation"].abs().max()
    assert (pp["w_continuation"] - pp["w_time_integration"]).abs().max() < 1e-4 * amp
    assert (tmp_path / "phase_portrait.png").stat().st_size > 10_000
    summary = json.loads((tmp_path / "validation.json").read_text())
    assert summary["passed"] and len(summary["checks"]) == 4
    assert all(c.passed for c in quick_checks)


@pytest.mark.xdist_group("quick_checks")
def test_validate_exits_1_when_a_check_fails(tmp_path, quick_checks, monkeypatch):
    # the real Jacobian check with an impossible limit fails; the others are the real ones
    failing = validation.check_jacobian(tol=1e-30)
    assert not failing.passed
    monkeypatch.setattr(validation, "run_validation",
                        lambda omega_s=390.0, quick=False: quick_checks[:3] + [failing])
    result = CliRunner().invoke(app, ["validate", "--quick", "--out", str(tmp_path)])
    assert result.exit_code == 1
    assert "FAIL" in result.output


def test_jacobian_check_catches_a_wrong_small_entry(monkeypatch):
    """A 1e-6 relative error in one damper-row entry must fail the check."""
    from conductor_cli.model.equations import ConductorModel

    real = ConductorModel.jacobian

    def wrong(self, x, omega_s):
        J = real(self, x, omega_s)
        J[..., self.d + self.N, 0] *= 1.0 + 1e-6
        return J

    assert validation.check_jacobian().passed
    monkeypatch.setattr(ConductorModel, "jacobian", wrong)
    assert not validation.check_jacobian().passed


def test_validate_rejects_an_omega_s_without_a_stable_orbit(tmp_path):
    result = CliRunner().invoke(app, ["validate", "--omega-s", "1000", "--out", str(tmp_path)])
    assert result.exit_code == 2
    assert "--omega-s" in result.output and "Traceback" not in result.output
    assert not any(tmp_path.iterdir())


def test_check_cross_validates_the_three_coexisting_orbits_at_424_5():
    """At omega_s = 424.5 the stable wake orbit, the unstable and the stable lock-in orbit
    coexist (hysteresis); shooting reproduces each."""
    from conductor_cli.engine.case import Case

    df = validation.cross_check_point(Case(), 424.5)
    assert sorted(df["family"]) == ["lock-in", "lock-in", "wake"]
    assert (df["amplitude_rel_diff"] < 1e-6).all() and (df["period_rel_diff"] < 1e-9).all()
    assert (abs(df["floquet_max_hb"] - df["floquet_max_shooting"]) < 1e-6).all()
    lock = df[df["family"] == "lock-in"].sort_values("amplitude_hb")
    assert list(lock["stable_hb"]) == [False, True]
    assert df.loc[df["family"] == "wake", "stable_hb"].item()
    result = CliRunner().invoke(app, ["check", "--omega-s", "424.5"])
    assert result.exit_code == 0 and result.output.count("lock-in") == 2


def test_fig2_from_rest_as_a_user_would_run_it():
    """The Fig. 2 check as `conductor validate` runs it by default: time integration from the
    trivial state plus q = 0.01 (not from near the orbit) until steady, against continuation."""
    check = validation.check_phase_portrait(390.0, quick=False)
    assert check.passed, check.detail
    assert check.value < 1e-6  # measured 4.5e-10; the criterion is 1e-4
    assert check.extra["steady"].t_final > 20.0  # it really integrated through the transient
