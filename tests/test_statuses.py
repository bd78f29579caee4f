"""Honest job statuses of physical studies (study/statuses.py, issue 12 item 7)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from conductor_cli.engine.families import basis_check, edge_modes
from conductor_cli.model.params import ModelParams
from conductor_cli.study.manifest import record_result, run_status
from conductor_cli.study.statuses import honest_checks

ENG = {"law_y_over_d_max": 0.8}
GOOD_BASIS = {"basis": {"harmonic_ratio": 1e-6, "edge_mode_ratio": 1e-4, "edge_modes": [25]}}


def _frame(stable, family, y_over_d):
    return pd.DataFrame({"stable": stable, "family": family, "y_over_D": y_over_d})


def test_ok_lock_in_orbit_in_range():
    data = _frame([True, False], ["lock-in", "lock-in"], [0.3, 0.5])
    assert honest_checks(data, GOOD_BASIS, ENG) == []


def test_each_status():
    no_stable = _frame([False, False], ["lock-in", "wake"], [0.3, 0.5])
    assert [s for s, _ in honest_checks(no_stable, GOOD_BASIS, ENG)] == ["no_stable_orbit"]
    wake_only = _frame([True, False], ["wake", "lock-in"], [0.01, 0.5])
    assert [s for s, _ in honest_checks(wake_only, GOOD_BASIS, ENG)] == ["lock_in_not_found"]
    big = _frame([True], ["lock-in"], [0.85])
    assert [s for s, _ in honest_checks(big, GOOD_BASIS, ENG)] == ["outside_law_range"]
    # without the calibrated wake's range the limit is y/D = 1
    assert honest_checks(big, GOOD_BASIS, {"r": 1.0}) == []
    assert [s for s, _ in honest_checks(_frame([True], ["lock-in"], [1.2]), GOOD_BASIS,
                                        {"r": 1.0})] == ["outside_law_range"]
    coarse = {"basis": {"harmonic_ratio": 5e-3, "edge_mode_ratio": None, "edge_modes": []}}
    ok = _frame([True], ["lock-in"], [0.3])
    assert [s for s, _ in honest_checks(ok, coarse, ENG)] == ["basis_unconverged"]
    narrow = {"basis": {"harmonic_ratio": 1e-6, "edge_mode_ratio": 0.05, "edge_modes": [26]}}
    checks = honest_checks(big, narrow, ENG)
    assert [s for s, _ in checks] == ["basis_unconverged", "outside_law_range"]
    assert "26" in checks[0][1]
    # a nondimensional (paper) study keeps ok / incomplete
    assert honest_checks(no_stable, GOOD_BASIS, None) == []


def test_manifest_entry_and_run_status():
    entry = {}
    result = {"status": "ok", "reason": "", "elapsed_s": 1.0, "branches": [],
              "families": {"status": "complete", "reasons": []},
              "checks": [("lock_in_not_found", "why"), ("outside_law_range", "far")]}
    record_result(entry, result)
    assert entry["status"] == "lock_in_not_found"
    assert "outside_law_range: far" in entry["reason"]
    assert [c["status"] for c in entry["checks"]] == ["lock_in_not_found", "outside_law_range"]
    assert run_status([entry, {"status": "ok"}]) == "incomplete"


def test_edge_modes_and_basis_check_of_a_window():
    window = ModelParams.from_dict(dict(beam_modes=[25, 26, 27, 28, 29], lock_in_mode=27))
    assert edge_modes(window) == (0, 4)
    assert edge_modes(ModelParams.from_dict(dict(beam_modes=[27], lock_in_mode=27))) == ()
    assert edge_modes(ModelParams.from_dict(dict(beam_modes=4, lock_in_mode=2))) == ()
    edge = ModelParams.from_dict(dict(beam_modes=[26, 27], lock_in_mode=27))
    assert edge_modes(edge) == (0,)

    from conductor_cli.engine.problem import PeriodicOrbitProblem
    from conductor_cli.engine.settings import SolverSettings
    from conductor_cli.model.equations import ConductorModel

    problem = PeriodicOrbitProblem(ConductorModel(window), SolverSettings(harmonics=3))
    C = np.zeros((window.n_states, problem.hb.K))
    C[2, 1] = 1.0    # lock-in mode 27, first harmonic 1
    C[2, 5] = 2e-3   # its third (last) harmonic
    C[4, 1] = 0.03   # mode 29 (upper edge)
    C[0, 2] = 0.01   # mode 25 (lower edge)

    k = 27 * np.pi
    omega_27 = k * np.sqrt(k * k + 2 * window.s**2)

    class P:  # the only thing basis_check reads of an orbit
        z = problem.hb.join(C, omega_27)

    class B:
        points = [P()]

    out = basis_check(problem, [B()])
    assert abs(out["harmonic_ratio"] - 2e-3) < 1e-15
    assert abs(out["edge_mode_ratio"] - 0.03 / 1.002) < 1e-12
    assert out["edge_modes"] == [25, 29]
    lo, hi = out["own_band"]
    assert lo < omega_27 < hi and out["beyond_own_band"] == 0
    # the same orbit at mode 28's frequency is beyond the band: counted (for information)
    k = 28 * np.pi

    class Far:
        z = problem.hb.join(C, k * np.sqrt(k * k + 2 * window.s**2))

    class B2:
        points = [Far()]

    out = basis_check(problem, [B2()])
    assert out["beyond_own_band"] == 1
    assert abs(out["edge_mode_ratio"] - 0.03 / 1.002) < 1e-12


def test_default_wake_is_the_calibrate_fit():
    """The default wake of a physical study reproduces the residual documented for the fit
    (docs/model.md Sec. 9): RMS 9.67 %, max 30.4 % against the CIGRE law on 16 points of
    0.05 <= y/D <= 0.8 (rho = 1.225, St = 0.185), recomputed from the wake's own power."""
    from conductor_cli.model.wake_calibration import CALIBRATED_WAKE, CALIBRATED_WAKE_RANGE
    from conductor_cli.model.wake_power import power_curve_at_tuning
    from conductor_cli.model.wind_power import wind_power_law

    etas = np.linspace(*CALIBRATED_WAKE_RANGE, 16)
    p, _ = power_curve_at_tuning(etas, CALIBRATED_WAKE, 1.225, 0.185)
    e = p / wind_power_law("cigre").reduced_power(etas) - 1.0
    assert abs(np.sqrt(np.mean(e**2)) - 0.0967) < 5e-4
    assert abs(np.max(np.abs(e)) - 0.304) < 5e-4


def test_damper_compliance_share_against_the_string_green_function():
    """Tension-dominated span (s large): the full sum is the string's static Green function
    at the damper, sum_i sin^2(i pi xi)/(i pi)^2 = xi (1 - xi)/2 (over 2 s^2), so the share
    of 1..N is the partial sum over xi (1 - xi)/2."""
    from conductor_cli.engine.families import damper_compliance_share

    xi = 1.0 / 350.0
    for n in (1, 27, 200, 1024):
        p = ModelParams.from_dict(dict(s=1e6, beam_modes=n, lock_in_mode=1, xi_s=xi))
        i = np.arange(1, n + 1) * np.pi
        partial = float(np.sum(np.sin(i * xi) ** 2 / i**2))
        assert damper_compliance_share(p) == pytest.approx(partial / (xi * (1 - xi) / 2),
                                                           rel=1e-3)


def test_a_basis_missing_the_damper_attachment_compliance_is_unconverged():
    ok = _frame([True], ["lock-in"], [0.3])
    thin = {"basis": dict(GOOD_BASIS["basis"], damper_attachment_error=0.11)}
    checks = honest_checks(ok, thin, ENG)
    assert [s for s, _ in checks] == ["basis_unconverged"]
    assert "11.0% of its motion" in checks[0][1]
    full = {"basis": dict(GOOD_BASIS["basis"], damper_attachment_error=0.004)}
    assert honest_checks(ok, full, ENG) == []
