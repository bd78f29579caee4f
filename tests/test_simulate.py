"""Time integration and the steady-state detector (conductor_cli.engine.time_integration)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from conductor_cli.cli import app
from conductor_cli.engine.time_integration import (
    default_initial_state,
    simulate,
    simulate_to_steady_state,
    state_columns,
)
from conductor_cli.model.equations import ConductorModel
from conductor_cli.model.params import ModelParams, ParameterError
from conductor_cli.study.io import leftover_temp_files

# Limit cycle at omega_s = 390 (default parameters, N = 1), from a run started at the default
# initial condition (q = 0.01) and integrated to t ~ 45 at rtol = 1e-11: the state at an
# upward zero crossing of w1, its amplitude max|w1| and its period.
STATE_390 = np.array([0.0, -1.2563363162751185e-02, 6.3805697530722238e-01,
                      7.7097681830035114e01, 1.2660157388683617e01, 2.3185776838078428e02])
AMPLITUDE_390 = 0.2168595861
PERIOD_390 = 0.017672576143525


def test_state_columns_and_default_initial_state():
    p = ModelParams.from_dict({"dampers": [{"xi_s": 0.05}, {"xi_s": 0.95}], "beam_modes": 2})
    assert state_columns(p) == ["w1", "w2", "v1", "v2", "q", "dw1", "dw2", "dv1", "dv2", "dq"]
    x0 = default_initial_state(p)
    assert x0[4] == 0.01 and np.count_nonzero(x0) == 1


def test_simulate_returns_all_states():
    p = ModelParams.from_dict({"beam_modes": 2})
    df = simulate(p, 390.0, 0.2, samples_per_period=20)
    assert list(df.columns) == ["t"] + state_columns(p)
    np.testing.assert_array_equal(df.iloc[0, 1:].to_numpy(), default_initial_state(p))
    assert df["t"].iloc[-1] == pytest.approx(0.2)
    dt = np.diff(df["t"].to_numpy())
    assert np.allclose(dt, dt[0]) and dt[0] <= 2 * np.pi / 390.0 / 20
    # the state derivatives are the time derivatives of the states
    model = ConductorModel(p)
    t = df["t"].to_numpy()
    x = df[state_columns(p)].to_numpy().T
    i = len(t) // 2
    slope = (x[:, i + 1] - x[:, i - 1]) / (t[i + 1] - t[i - 1])
    f = model.rhs(x[:, i], 390.0)
    np.testing.assert_allclose(slope, f, rtol=2e-2, atol=2e-2 * np.abs(f).max())


def test_explicit_and_implicit_integrators_agree():
    p = ModelParams()
    t_eval = np.linspace(0.0, 0.1, 11)
    a = simulate(p, 390.0, 0.1, x0=STATE_390, t_eval=t_eval, rtol=1e-11, atol=1e-13)
    b = simulate(p, 390.0, 0.1, x0=STATE_390, t_eval=t_eval, method="Radau", rtol=1e-9,
                 atol=1e-11)
    scale = np.abs(a.to_numpy()).max(axis=0)
    assert np.max(np.abs(a.to_numpy() - b.to_numpy()) / scale) < 1e-5


def test_simulate_rejects_bad_input():
    p = ModelParams()
    with pytest.raises(ParameterError, match="omega_s"):
        simulate(p, -1.0, 1.0)
    with pytest.raises(ParameterError, match="t_end"):
        simulate(p, 390.0, float("nan"))
    with pytest.raises(ParameterError, match="x0"):
        simulate(p, 390.0, 1.0, x0=np.zeros(3))


def _relative_energy_drift(p, x0, rtol):
    model = ConductorModel(p)
    df = simulate(p, 390.0, 0.5, x0=x0, rtol=rtol, atol=rtol * 1e-3, samples_per_period=20)
    E = model.energy(df[state_columns(p)].to_numpy().T)
    return np.max(np.abs(E / E[0] - 1))


def test_energy_is_conserved_without_damping_and_wake():
    """mu = c_d = f_L = alpha = 0, q = 0 initially: the mechanical energy is a first integral
    (q is still driven by F w' but no longer acts back on the beam)."""
    p = ModelParams.from_dict({"mu": 0.0, "c_d": 0.0, "f_L": 0.0, "alpha": 0.0,
                               "gamma": 3e5, "lambda": 1.0, "beam_modes": 2})
    x0 = np.zeros(p.n_states)
    x0[0], x0[1], x0[2] = 0.8, -0.3, 0.2  # w1, w2, v1 (stretching and cubic spring active)
    model = ConductorModel(p)
    r = model.S @ x0[:2] - x0[2]
    assert p.dampers[0].gamma * r[0] ** 2 > 0.1 * p.dampers[0].k  # the cubic term matters
    drifts = [_relative_energy_drift(p, x0, rtol) for rtol in (1e-7, 1e-10)]
    assert drifts[1] < 1e-8
    assert drifts[1] < drifts[0] / 30  # and it converges with the tolerance
    # with damping switched back on, the energy decays
    damped = p.with_values(mu=0.2, c_d=94.3)
    assert _relative_energy_drift(damped, x0, 1e-8) > 1e-3


@pytest.fixture(scope="module")
def steady_390():
    """Converge from a 3-digit rounding of the stored limit-cycle state (a perturbation of
    relative size up to ~1e-3), then restart from the detector's own final state."""
    p = ModelParams()
    x0 = np.array([float(f"{v:.3g}") for v in STATE_390])
    first = simulate_to_steady_state(p, 390.0, x0=x0, tol=1e-6, rtol=1e-10, atol=1e-12,
                                     max_time=30.0, keep_periods=0)
    again = simulate_to_steady_state(p, 390.0, x0=first.final_state, tol=1e-6, rtol=1e-10,
                                     atol=1e-12, max_time=30.0, keep_periods=32)
    return first, again


@pytest.mark.xdist_group("steady_390")  # the module fixture computed once
def test_steady_state_converges_to_the_stored_limit_cycle(steady_390):
    first, _ = steady_390
    assert first.status == "converged", first.reason
    assert first.converged and first.amplitude_error < 1e-6 and first.period_error < 1e-6
    assert abs(first.amplitude / AMPLITUDE_390 - 1) < 3e-6
    assert abs(first.period / PERIOD_390 - 1) < 1e-9
    assert first.omega == pytest.approx(2 * np.pi / first.period, rel=1e-15)
    # final_state is an upward zero crossing of w1
    assert abs(first.final_state[0]) < 1e-10 and first.final_state[3] > 0
    cyc = first.cycles
    assert list(cyc.columns) == ["t_start", "period", "amplitude"] and len(cyc) > 21
    assert cyc["amplitude"].iloc[-1] == first.amplitude


@pytest.mark.xdist_group("steady_390")  # the module fixture computed once
def test_steady_state_reproduces_itself_on_restart(steady_390):
    first, again = steady_390
    assert again.status == "converged", again.reason
    assert len(again.cycles) < len(first.cycles)  # already on the cycle: quick
    assert abs(again.amplitude / first.amplitude - 1) < 2e-6
    assert abs(again.period / first.period - 1) < 1e-10
    scale = np.abs(first.final_state)
    assert np.all(np.abs(again.final_state - first.final_state) <= 1e-4 * scale + 1e-9)


@pytest.mark.xdist_group("steady_390")  # the module fixture computed once
def test_steady_trajectory_period_matches_fft_peak_and_amplitude(steady_390):
    _, again = steady_390
    tr = again.trajectory
    assert isinstance(tr, pd.DataFrame) and list(tr.columns) == ["t"] + state_columns(
        ModelParams())
    t, w = tr["t"].to_numpy(), tr["w1"].to_numpy()
    assert t[-1] == pytest.approx(32 * again.period, rel=1e-12)
    # FFT over exactly 32 periods: the peak is bin 32; refine by parabolic interpolation
    spec = np.abs(np.fft.rfft(w[:-1]))
    k = int(np.argmax(spec))
    assert k == 32
    a, b, c = np.log(spec[k - 1 : k + 2])
    f_peak = (k + 0.5 * (a - c) / (a - 2 * b + c)) / t[-1]
    assert abs(f_peak * again.period - 1) < 1e-3
    # sampled maximum can only fall short of the refined amplitude, and only slightly
    assert np.max(np.abs(w)) <= again.amplitude * (1 + 1e-9)
    assert np.max(np.abs(w)) > again.amplitude * (1 - 5e-3)
    # the trajectory starts at the final state and ends where it started (periodic)
    np.testing.assert_allclose(tr.iloc[0, 1:].to_numpy(), again.final_state)
    x_end = tr.iloc[-1, 1:].to_numpy()
    scale = np.abs(again.final_state).max()
    assert np.max(np.abs(x_end - again.final_state)) < 1e-5 * scale


def test_steady_state_reports_non_convergence():
    p = ModelParams()
    short = simulate_to_steady_state(p, 390.0, max_time=0.02)
    assert short.status == "no_oscillation" and not short.converged
    assert "cycles" in short.reason
    slow = simulate_to_steady_state(p, 390.0, x0=STATE_390 * 0.5, max_time=0.6, tol=1e-9)
    assert slow.status == "max_time" and not slow.converged
    assert slow.amplitude_error > 1e-9 and np.isfinite(slow.amplitude)


def test_cli_simulate_writes_csv_and_png(tmp_path):
    cfg = tmp_path / "study.yaml"
    cfg.write_text("study: t\nmodel:\n  beam_modes: 2\n")
    out = tmp_path / "out"
    res = CliRunner().invoke(app, ["simulate", str(cfg), "--omega-s", "390", "--t-end", "0.3",
                                   "--out", str(out)])
    assert res.exit_code == 0, res.output
    csv = out / "simulate_study_omega_s_390.csv"
    png = out / "simulate_study_omega_s_390_phase.png"
    df = pd.read_csv(csv)
    assert list(df.columns) == ["t", "w1", "w2", "v1", "q", "dw1", "dw2", "dv1", "dq"]
    assert df["t"].iloc[-1] == pytest.approx(0.3)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert leftover_temp_files(out) == []


def test_cli_simulate_steady_reports_status(tmp_path):
    cfg = tmp_path / "s.yaml"
    cfg.write_text("model: {}\n")
    out = tmp_path / "o"
    res = CliRunner().invoke(app, ["simulate", str(cfg), "--omega-s", "390", "--t-end", "0.3",
                                   "--steady", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "status: max_time" in res.output
    summary = json.loads((out / "simulate_s_omega_s_390_steady.json").read_text())
    assert summary["status"] == "max_time" and set(summary["final_state"]) == set(
        state_columns(ModelParams()))


@pytest.mark.parametrize("args, field", [
    (["--omega-s", "0"], "--omega-s"),
    (["--omega-s", "390", "--t-end", "-1"], "--t-end"),
    (["--omega-s", "390", "--method", "Euler"], "--method"),
])
def test_cli_simulate_bad_options(tmp_path, args, field):
    cfg = tmp_path / "s.yaml"
    cfg.write_text("model: {}\n")
    res = CliRunner().invoke(app, ["simulate", str(cfg), *args, "--out", str(tmp_path)])
    assert res.exit_code == 2 and field in res.output


def test_cli_simulate_bad_config(tmp_path):
    cfg = tmp_path / "s.yaml"
    cfg.write_text("model:\n  lock_in_mode: 3\n")
    res = CliRunner().invoke(app, ["simulate", str(cfg), "--omega-s", "390"])
    assert res.exit_code == 2 and "lock_in_mode" in res.output
