"""Study files can ask for time-integration starts (continuation.start_omega_s)."""

from __future__ import annotations

import pandas as pd
from typer.testing import CliRunner

from conductor_cli.cli import app
from conductor_cli.study.schema import load_study

STUDY = """study: ti_start
model: {}
continuation:
  omega_s: [300, 340]
  start_omega_s: [310]
"""


def test_start_omega_s_reaches_the_engine(tmp_path):
    """[300, 340] holds no Hopf point: the family comes from the time-integration start."""
    path = tmp_path / "s.yaml"
    path.write_text(STUDY)
    assert load_study(path).start_omega_s == (310.0,)
    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["sweep", str(path), "--out", str(out), "--quiet"])
    assert result.exit_code == 0, result.output
    df = pd.read_csv(out / "branches.csv", keep_default_na=False)
    assert df["omega_s"].min() == 300.0 and df["omega_s"].max() == 340.0
    assert set(df["branch"]) == {0}
    import json

    manifest = json.loads((out / "manifest.json").read_text())
    (job,) = manifest["jobs"]
    starts = [b["start"] for b in job["branches"]]
    # the start asked for (310), not the midpoint default (320)
    assert starts == [{**starts[0], "kind": "time_integration", "omega_s": 310.0}]


def test_start_omega_s_outside_the_range_is_a_one_line_error(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(STUDY.replace("[310]", "[310, 500]"))
    result = CliRunner().invoke(app, ["sweep", str(path), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2
    assert "continuation.start_omega_s[2]" in result.output
    assert not (tmp_path / "o").exists()


def test_loose_settling_gives_the_orbit_of_the_strict_stages(monkeypatch):
    """The loose first settling (families._loose_settled_orbit) corrects to the same
    harmonic-balance orbit as the strict stages alone (an independent, longer integration
    to 1e-6), and records itself as a loose stage; the default model at omega_s = 310."""
    import numpy as np

    from conductor_cli.engine import families
    from conductor_cli.engine.problem import PeriodicOrbitProblem
    from conductor_cli.engine.settings import SolverSettings
    from conductor_cli.model.equations import ConductorModel
    from conductor_cli.model.params import ModelParams

    problem = PeriodicOrbitProblem(ConductorModel(ModelParams()), SolverSettings())
    loose, info = families.orbit_from_time_integration(problem, 310.0)
    assert loose is not None and info["stages"][0]["loose"] and info["stages"][0]["stable"]
    assert len(info["stages"]) == 1  # accepted: no strict stage ran
    monkeypatch.setattr(families, "_loose_settled_orbit", lambda *a, **k: None)
    strict, info_strict = families.orbit_from_time_integration(problem, 310.0)
    assert strict is not None and "loose" not in info_strict["stages"][0]
    amp = strict.observables.amplitude
    assert abs(loose.observables.amplitude - amp) <= 1e-8 * amp
    omega = strict.observables.omega
    assert abs(loose.observables.omega - omega) <= 1e-8 * omega
    assert np.allclose(np.sort(np.abs(loose.floquet.multipliers)),
                       np.sort(np.abs(strict.floquet.multipliers)), rtol=1e-6, atol=1e-8)


def test_loose_settling_continues_to_the_next_tolerance(monkeypatch):
    """When the correction at the first loose tolerance fails, the same integration goes on
    (from its final state, in the first stage's remaining time) to the next tolerance and
    corrects again; the orbit is the strict stages' (amplitude, frequency to 1e-8)."""
    from conductor_cli.engine import families, time_integration
    from conductor_cli.engine.problem import PeriodicOrbitProblem
    from conductor_cli.engine.settings import SolverSettings
    from conductor_cli.model.equations import ConductorModel
    from conductor_cli.model.params import ModelParams

    problem = PeriodicOrbitProblem(ConductorModel(ModelParams()), SolverSettings())
    calls, corrections = [], []
    simulate, correct = time_integration.simulate_to_steady_state, families._corrected_period

    def recorded(*args, **kw):
        steady = simulate(*args, **kw)
        calls.append((kw.get("x0"), kw["max_time"], kw["tol"], steady))
        return steady

    def first_fails(*args):
        corrections.append(args[1])
        return None if len(corrections) == 1 else correct(*args)

    monkeypatch.setattr(time_integration, "simulate_to_steady_state", recorded)
    monkeypatch.setattr(families, "_corrected_period", first_fails)
    point, info = families.orbit_from_time_integration(problem, 310.0)
    loose = [s for s in info["stages"] if s.get("loose")]
    assert [s["tol"] for s in loose] == list(families.LOOSE_SETTLE["tols"][:2])
    assert not loose[0]["corrected"] and loose[1]["corrected"] and loose[1]["stable"]
    assert len(info["stages"]) == 2  # no strict stage ran
    (x0_a, max_a, _, first), (x0_b, max_b, _, second) = calls
    assert x0_a is None and max_a == families.TIME_INTEGRATION_STAGES[0]
    assert x0_b is first.final_state  # continued, not restarted
    assert max_b == families.TIME_INTEGRATION_STAGES[0] - first.t_final
    assert second.converged and second.amplitude_error < families.LOOSE_SETTLE["tols"][1]
    monkeypatch.setattr(families, "_corrected_period", correct)
    monkeypatch.setattr(families, "_loose_settled_orbit", lambda *a, **k: None)
    strict, _ = families.orbit_from_time_integration(problem, 310.0)
    for name in ("amplitude", "omega"):
        ref = getattr(strict.observables, name)
        assert abs(getattr(point.observables, name) - ref) <= 1e-8 * ref


def test_rhs_function_is_rhs():
    """ConductorModel.rhs_function (time integration's right-hand side, linear part as one
    matrix) equals rhs to rounding on random states: two dampers with a cubic spring, the
    self-damping term (amplitude exponent 2.44, and 2, where it is linear), residual modes
    and wind-speed scaling of the lift; complex omega_s falls back to rhs itself."""
    import dataclasses

    import numpy as np

    from conductor_cli.model.equations import ConductorModel
    from conductor_cli.model.params import Damper, ModelParams
    from conductor_cli.model.self_damping_term import SelfDampingTerm

    base = ModelParams()
    two = dataclasses.replace(base, dampers=(Damper(xi_s=0.03, gamma=2.0e3), Damper(xi_s=0.91)),
                              beam_modes=4, lock_in_mode=2)
    models = [base, two,
              two.with_values(self_damping=SelfDampingTerm(1e-3, 2.44, 5.63)),
              two.with_values(self_damping=SelfDampingTerm(1e-3, 2.0, 5.63)),
              two.with_values(residual_modes=True, lift_reference_omega_s=300.0)]
    rng = np.random.default_rng(3)
    for params in models:
        model = ConductorModel(params)
        f = model.rhs_function(317.0)
        for _ in range(50):
            x = rng.standard_normal(model.n_states) * 10.0 ** rng.uniform(-4, 1)
            ref = model.rhs(x, 317.0)
            # rounding of the largest term of each row (the linear terms' sizes)
            scale = np.abs(model.jacobian(np.zeros_like(x), 317.0)) @ np.abs(x) + np.abs(ref)
            assert np.all(np.abs(f(x) - ref) <= 1e-13 * scale)
    h = 1e-20j  # a complex-step omega_s: rhs itself
    x = rng.standard_normal(model.n_states)
    assert np.array_equal(model.rhs_function(317.0 + h)(x), model.rhs(x, 317.0 + h))
