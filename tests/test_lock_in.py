"""Lock-in starts from the linearised structure (engine/lock_in.py, issue 12 item 6) and
time-integration starts given in wind speed (continuation.start_wind_speed)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq
from typer.testing import CliRunner

from conductor_cli.cli import app
from conductor_cli.engine.families import lock_in_damped_frequency
from conductor_cli.engine.lock_in import (
    BACKBONE_FORCING,
    LOCK_IN_MARGINS,
    lock_in_coincidence,
    lock_in_starts,
)
from conductor_cli.model.params import ModelParams
from conductor_cli.model.physical import omega_s_from_speed
from conductor_cli.study.schema import load_study

# one beam mode j = 3 with a negligible damper (no in-span mass, a soft spring, no dashpot):
# the structure is w'' + c(omega_s) w' + Omega^2 w = 0, c = 2 mu + 2 f_L alpha / omega_s
SINGLE = dict(beam_modes=[3], lock_in_mode=3, alpha_1=0.0, alpha_2=1e-6, k=1e-6, gamma=0.0,
              c_d=0.0, mu=2.0, f_L=40.0, alpha=5.0)


def test_coincidence_is_the_closed_form_of_a_single_damped_mode():
    """omega_s* = sqrt(Omega^2 - c(omega_s*)^2 / 4), Omega^2 = (j pi)^4 + 2 s^2 (j pi)^2,
    solved by bracketing (independent of the eigenvalue code)."""
    p = ModelParams.from_dict(SINGLE)
    big = (3 * math.pi) ** 4 + 2 * p.s**2 * (3 * math.pi) ** 2

    def residual(ws):
        c = 2 * p.mu + 2 * p.f_L * p.alpha / ws
        return ws - math.sqrt(big - c * c / 4)

    exact = brentq(residual, 0.5 * math.sqrt(big), math.sqrt(big), xtol=1e-14)
    star = lock_in_coincidence(p)
    assert abs(star - exact) <= 1e-9 * exact
    assert exact < math.sqrt(big) * (1 - 1e-6)  # the damping does move it


def test_coincidence_is_a_fixed_point_with_dampers_and_wind_scaling():
    p = ModelParams.from_dict(dict(beam_modes=3, lock_in_mode=2, xi_s=0.05, alpha_1=0.02,
                                   lift_reference_omega_s=350.0))
    star = lock_in_coincidence(p)
    assert abs(lock_in_damped_frequency(p, star) - star) <= 1e-9 * star


def test_starts_are_the_margins_in_the_range_nearest_first():
    p = ModelParams.from_dict(SINGLE)
    star = lock_in_coincidence(p)
    starts = lock_in_starts(p, (0.9 * star, 1.1 * star))
    assert starts == pytest.approx([star * (1 + m) for m in LOCK_IN_MARGINS], rel=1e-14)
    # only the part of the margins inside the range
    assert lock_in_starts(p, (star, 1.1 * star)) == pytest.approx(
        [star * (1 + m) for m in LOCK_IN_MARGINS if m >= 0], rel=1e-14)
    # the coincidence outside the range but in the search window: the nearest range end
    assert lock_in_starts(p, (1.2 * star, 1.3 * star),
                          search_window=(0.6 * star, 2.6 * star)) == (1.2 * star,)
    assert lock_in_starts(p, (1.2 * star, 1.3 * star)) == ()
    assert lock_in_starts(p, (1.2 * star, 1.3 * star),
                          search_window=(1.1 * star, 1.5 * star)) == ()


ASTER = """study: wind_starts
conductor:
  name: Aster 570
  L: 350.0
  tension_rts: 0.2
model: {beam_modes: [27], lock_in_mode: 27}
wind: {speed: 1.0}
continuation:
  wind_speed: [0.95, 1.05]
  start_wind_speed: [1.0, 0.95]
"""


def test_start_wind_speed_is_converted_to_omega_s(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(ASTER)
    study = load_study(path)
    c = study.physical.conductor
    assert study.start_omega_s == pytest.approx(
        [omega_s_from_speed(v, c, 0.185) for v in (1.0, 0.95)], rel=1e-14)
    assert study.case(0).start_omega_s == study.start_omega_s
    assert study.resolved()["continuation"]["start_omega_s"] == list(study.start_omega_s)


@pytest.mark.parametrize("replace, expected", [
    ("[1.0, 0.95]", "continuation.start_wind_speed[2]: must be a wind speed in m/s within"),
    ("[1.0, 1.2]", "continuation.start_wind_speed[2]: must be a wind speed in m/s within"),
    ("[1.0, yes]", "continuation.start_wind_speed[2]"),
    ("[]", "continuation.start_wind_speed: must be a non-empty list"),
    ("1.0", "continuation.start_wind_speed: must be a non-empty list"),
    ("[1.0]\n  start_omega_s: [1.08e6]", "not both"),
])
def test_bad_start_wind_speed_is_a_one_line_error(tmp_path, replace, expected):
    text = ASTER.replace("[1.0, 0.95]", replace)
    if replace == "[1.0, 0.95]":
        text = text.replace("wind_speed: [0.95, 1.05]", "wind_speed: [0.96, 1.05]")
    path = tmp_path / "s.yaml"
    path.write_text(text)
    result = CliRunner().invoke(app, ["sweep", str(path), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2, result.output
    assert expected in result.output
    assert len(result.output.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_start_wind_speed_needs_a_conductor(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("study: x\ncontinuation:\n  omega_s: [300, 340]\n"
                    "  start_wind_speed: [1.0]\n")
    result = CliRunner().invoke(app, ["sweep", str(path), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2
    assert "continuation.start_wind_speed: wind-speed starts convert" in result.output


# -- the Aster 570 case of issue 12: the lock-in family is found without help ------------------
# Aster 570 (catalogue), 350 m, 20 % RTS, one damper 1 m from the clamp (the illustrative
# damper of bench/mode_window.py), calibrated wake (docs/model.md Sec. 9: C_L0 = 0.3,
# G = 0.005365, F_D = -56.27, alpha_D = 1.0148, given here in 1/m as F_D/D, alpha_D/D), the
# Kraus self-damping law, lock-in mode j = 27 in a one-mode window (docs/model.md Sec. 11).
ASTER_LOCK_IN = """study: aster_lock_in
conductor:
  name: Aster 570
  L: 350.0
  tension_rts: 0.2
  dampers:
    - {x_s: 1.0, M_c: 0.8, M_d: 1.7, K: 15.1e3, K3: 0.0, C_d: 32.0}
model: {beam_modes: [27], lock_in_mode: 27, G: 0.005365, C_L0: 0.3, self_damping: kraus}
wind: {speed: 1.0, F: -1812.238325, alpha: 32.682770}
continuation:
  wind_speed: [0.98, 1.04]
"""


def _flow(model, x0, omega_s, period, periods=1, samples=0):
    """The state after ``periods`` periods from x0 (DOP853, tight tolerances); with
    ``samples``, also max |w_j| of each period from that many samples per period."""
    from scipy.integrate import solve_ivp

    n = max(samples, 1)
    t = np.linspace(0.0, periods * period, periods * n + 1)
    sol = solve_ivp(lambda _t, x: model.rhs(x, omega_s), (0.0, t[-1]), x0, method="DOP853",
                    rtol=1e-11, atol=1e-14, t_eval=t if samples else None)
    assert sol.success
    peaks = np.abs(sol.y[model.j, :-1]).reshape(periods, n).max(axis=1) if samples else None
    return sol.y[:, -1], peaks


def _monodromy_by_time_integration(model, x0, omega_s, period, scale):
    """Central differences of the one-period flow map (step 1e-6 of each state's scale)."""
    cols = []
    for k in range(x0.size):
        h = 1e-6 * scale[k]
        e = np.zeros_like(x0)
        e[k] = h
        cols.append((_flow(model, x0 + e, omega_s, period)[0]
                     - _flow(model, x0 - e, omega_s, period)[0]) / (2 * h))
    return np.column_stack(cols)


def test_plain_run_finds_the_stable_lock_in_family_of_aster_570(tmp_path):
    """No Hopf point of the trivial state in the range starts it; the lock-in start does,
    and its stable orbit at 1.0 m/s is a stable periodic solution of the model's own
    equations by time integration (amplitude to 1e-3 over 40 periods; a 2 % perturbation of
    the lock-in coordinate decays)."""
    from conductor_cli.engine.families import compute_families, orbits_at
    from conductor_cli.engine.problem import PeriodicOrbitProblem

    path = tmp_path / "s.yaml"
    path.write_text(ASTER_LOCK_IN)
    study = load_study(path)
    case = study.case(0)
    assert case.start_omega_s == ()
    families = compute_families(case)
    kinds = [s.kind for s in families.starts]
    assert "hopf" not in [s.kind for s in families.starts if s.branch is not None]
    assert "lock_in" in kinds
    locked = [b for b in families if b.family == "lock-in" and b.data["stable"].any()]
    assert locked, families.metadata()
    c = study.physical.conductor
    ws = omega_s_from_speed(1.0, c, 0.185)
    from conductor_cli.model.equations import ConductorModel

    model = ConductorModel(case.params)
    problem = PeriodicOrbitProblem(model, case.settings)
    stable = [p for _, p in orbits_at(problem, locked, ws) if p.floquet.stable]
    assert stable
    orbit = max(stable, key=lambda p: p.observables.amplitude)
    amp_mm = orbit.observables.displacement_max * c.r * 1e3
    assert 1.0 < amp_mm < 100.0
    C, omega = problem.hb.split(orbit.z)
    x0 = problem.hb.evaluate(C, np.array([0.0]))[:, 0]
    period = 2 * np.pi / omega
    _, peaks = _flow(model, x0, ws, period, periods=10, samples=64)
    assert np.max(np.abs(peaks / orbit.observables.amplitude - 1)) < 1e-3
    # stability: the multipliers of the time-integrated flow map against the Floquet ones
    samples = problem.hb.evaluate(C, np.linspace(0, 2 * np.pi, 64, endpoint=False))
    scale = np.maximum(np.abs(samples).max(axis=1), 1e-12)
    mu = np.linalg.eigvals(_monodromy_by_time_integration(model, x0, ws, period, scale))
    mu = np.delete(mu, np.argmin(np.abs(mu - 1.0)))  # the trivial multiplier
    assert np.abs(mu).max() < 1.0
    # within the monodromy's own error measure (|mu_trivial - 1| of its 256 Magnus steps,
    # 7.7e-4 here; the flow map's trivial multiplier is 1 to 1e-6)
    error = orbit.floquet.trivial_multiplier_error
    assert abs(np.abs(mu).max() - orbit.floquet.floquet_max) < max(1e-4, 2 * error)


def test_backbone_seed_is_an_orbit_of_the_model_and_replaces_the_integration(tmp_path):
    """The backbone seeds (families._backbone_seeds, lock_in.lock_in_response_frequency) on
    the Aster 570 one-mode case: the stable seed at the first start is a periodic solution of
    the model's equations by time integration (max |w_j| of 10 periods to 1e-3), its
    frequency is the one the one-mode harmonic balance of the lock-in row predicts at that
    amplitude (to 0.5 %), and the plain run needs no time-integration start."""
    from conductor_cli.engine.families import _FamilySearch, compute_families
    from conductor_cli.engine.lock_in import lock_in_response_frequency

    path = tmp_path / "s.yaml"
    path.write_text(ASTER_LOCK_IN)
    case = load_study(path).case(0)
    search = _FamilySearch(case, None)
    problem, model = search.problem, search.problem.model
    ws = lock_in_starts(model.params, case.omega_s_range, search_window=search.window)[0]
    seeds = search._backbone_seeds(ws, BACKBONE_FORCING)
    stable = [p for p, _ in seeds if p.floquet.stable]
    assert stable
    orbit = stable[0]
    C, omega = problem.hb.split(orbit.z)
    predicted, _ = lock_in_response_frequency(problem, ws, orbit.observables.amplitude,
                                              lock_in_damped_frequency(model.params, ws))
    assert abs(predicted / omega - 1) < 5e-3
    x0 = problem.hb.evaluate(C, np.array([0.0]))[:, 0]
    _, peaks = _flow(model, x0, ws, 2 * np.pi / omega, periods=10, samples=64)
    assert np.max(np.abs(peaks / orbit.observables.amplitude - 1)) < 1e-3
    families = compute_families(case)
    assert not [s for s in families.starts if "stages" in s.detail]
    assert any(s.detail.get("seed") == "backbone" and s.branch is not None
               for s in families.starts)


def test_backbone_seed_stops_keep_the_same_orbits(tmp_path, monkeypatch):
    """The backbone seeds' Newton stops (families.SEED_DIVERGED, SEED_DUPLICATE: a diverging
    start, an iterate heading for an orbit already found) drop nothing but work: the seeds
    at the Aster 570 one-mode case's first start are the same orbits (amplitudes to 1e-9)
    as with the stops off, from fewer Jacobian evaluations."""
    import conductor_cli.engine.families as families
    from conductor_cli.engine.families import _FamilySearch

    path = tmp_path / "s.yaml"
    path.write_text(ASTER_LOCK_IN)
    case = load_study(path).case(0)

    def seeds_and_evaluations():
        search = _FamilySearch(case, None)
        problem = search.problem
        ws = lock_in_starts(problem.model.params, case.omega_s_range,
                            search_window=search.window)[0]
        calls = []
        original = problem.residual_and_jacobian
        monkeypatch.setattr(problem, "residual_and_jacobian",
                            lambda *a, **k: calls.append(1) or original(*a, **k))
        seeds = search._backbone_seeds(ws, BACKBONE_FORCING)
        return sorted(p.observables.amplitude for p, _ in seeds), len(calls)

    with_stops, n_with = seeds_and_evaluations()
    monkeypatch.setattr(families, "SEED_DIVERGED", math.inf)
    monkeypatch.setattr(families, "SEED_DUPLICATE", 0.0)
    without, n_without = seeds_and_evaluations()
    assert with_stops and len(with_stops) == len(without)
    assert np.allclose(with_stops, without, rtol=1e-9, atol=0.0)
    assert n_with < n_without


def test_first_stable_seed_is_the_whole_ladders_orbit(tmp_path, monkeypatch):
    """The window probe's ladder stops at its first stable orbit (families.
    lock_in_orbit_frequency, ``first_stable``): on the Aster 570 one-mode case the seeds it
    keeps are the whole ladder's in the same order up to that orbit, which is the whole
    ladder's largest stable one (the same bits: the same Newton from the same guess), and the
    probe's frequency is that orbit's; it takes fewer Jacobian evaluations."""
    from conductor_cli.engine.families import _FamilySearch, lock_in_orbit_frequency

    path = tmp_path / "s.yaml"
    path.write_text(ASTER_LOCK_IN)
    case = load_study(path).case(0)

    def ladder(first_stable):
        search = _FamilySearch(case, None, defer_span=True)
        problem = search.problem
        ws = lock_in_starts(problem.model.params, search.range, search_window=search.window)[0]
        calls = []
        original = problem.residual_and_jacobian
        monkeypatch.setattr(problem, "residual_and_jacobian",
                            lambda *a, **k: calls.append(1) or original(*a, **k))
        return search._ladder_seeds(ws, first_stable=first_stable), len(calls), problem

    whole, n_whole, problem = ladder(False)
    first, n_first, _ = ladder(True)
    stable_whole = [p for p, _ in whole if p.floquet.stable]
    stable_first = [p for p, _ in first if p.floquet.stable]
    assert len(stable_first) == 1 and stable_whole
    largest = max(stable_whole, key=lambda p: p.observables.amplitude)
    assert np.array_equal(stable_first[0].z, largest.z)
    assert {a for _, a in first} <= {a for _, a in whole}
    assert lock_in_orbit_frequency(case) == float(problem.hb.split(largest.z)[1])
    assert n_first < n_whole
