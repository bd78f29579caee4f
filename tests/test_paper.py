"""The paper's parametric analysis (Figs. 3-6), asserted on the computed branches.

Run alone with ``pytest -m paper``. Each shipped study file (configs/*.yaml) is computed at
its full resolution (default solver settings, omega_s in [300, 450]); the assertions are the
paper's own statements, checked on the lock-in family:

- Fig. 3: peak amplitude strictly decreases as xi_s goes 0.05 -> 0.10 -> 0.15.
- Fig. 4: alpha_1 0.001 -> 0.01 changes the peak amplitude by under 1%; 0.1 lowers the
  lock-in frequency at the peak and raises the peak amplitude slightly.
- Fig. 5: peak amplitude strictly decreases as alpha_2 goes 0.10 -> 0.11 -> 0.12.
- Fig. 6: peak amplitude strictly increases with c_d.
- Every lock-in branch: unstable from its Hopf point to its fold, the fold located, stable
  from the fold on; stability consistent with time integration at sampled points.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest

from conductor_cli.engine.families import compute_families
from conductor_cli.study.schema import load_study

pytestmark = pytest.mark.paper

CONFIGS = Path(__file__).resolve().parent.parent / "configs"
STUDIES = {
    "damper_position": "xi_s",
    "inspan_mass": "alpha_1",
    "hanging_mass": "alpha_2",
    "dashpot": "c_d",
}


@functools.cache
def _study_point(name: str, index: int):
    """(swept value, the lock-in branch, all branches) of sweep point ``index`` of study
    ``name``, computed once per test process (the stability tests, spread over the
    processes, compute only their own point)."""
    key = STUDIES[name]
    study = load_study(CONFIGS / f"{name}.yaml")
    assert tuple(study.sweep) == (key,)
    point = study.points[index]
    branches = compute_families(study.case(point.index))
    lock = [b for b in branches if b.family == "lock-in"]
    assert len(lock) == 1, f"{name} {point.label}: {len(lock)} lock-in families"
    return point.values[key], lock[0], branches


@pytest.fixture(scope="module")
def studies():
    return {name: [_study_point(name, i) for i in range(_points(name))] for name in STUDIES}


def _points(name: str) -> int:
    return len(load_study(CONFIGS / f"{name}.yaml").points)


def _peak(branch):
    """(amplitude, omega, omega_s) at the located amplitude maximum of a branch."""
    peaks = [p for p in branch.special_points if p.type == "amplitude_max"]
    best = max(peaks, key=lambda p: p.amplitude)
    assert best.amplitude >= branch.data["amplitude"].max() - 1e-12
    return best.amplitude, best.omega, best.omega_s


@pytest.mark.xdist_group("test_paper_studies")  # the module fixture computed once
def test_fig3_amplitude_decreases_as_damper_moves_from_the_clamp(studies):
    values = [v for v, _, _ in studies["damper_position"]]
    peaks = [_peak(b)[0] for _, b, _ in studies["damper_position"]]
    assert values == [0.05, 0.10, 0.15]
    assert peaks[0] > peaks[1] > peaks[2]


@pytest.mark.xdist_group("test_paper_studies")
def test_fig4_inspan_mass(studies):
    (v1, b1, _), (v2, b2, _), (v3, b3, _) = studies["inspan_mass"]
    assert (v1, v2, v3) == (0.001, 0.01, 0.1)
    a1, w1, _ = _peak(b1)
    a2, _, _ = _peak(b2)
    a3, w3, _ = _peak(b3)
    assert abs(a2 - a1) / a1 < 0.01
    assert w3 < w1  # lock-in frequency at the peak lowered
    assert a1 < a3 < 1.05 * a1  # peak raised slightly


@pytest.mark.xdist_group("test_paper_studies")
def test_fig5_amplitude_decreases_with_hanging_mass(studies):
    values = [v for v, _, _ in studies["hanging_mass"]]
    peaks = [_peak(b)[0] for _, b, _ in studies["hanging_mass"]]
    assert values == [0.10, 0.11, 0.12]
    assert peaks[0] > peaks[1] > peaks[2]


@pytest.mark.xdist_group("test_paper_studies")
def test_fig6_amplitude_increases_with_dashpot_damping(studies):
    values = [v for v, _, _ in studies["dashpot"]]
    peaks = [_peak(b)[0] for _, b, _ in studies["dashpot"]]
    assert values == sorted(values) and len(values) >= 3
    assert all(a < b for a, b in zip(peaks, peaks[1:], strict=False))


@pytest.mark.xdist_group("test_paper_studies")
def test_every_lock_in_branch_is_stable_beyond_its_located_fold(studies):
    for name, results in studies.items():
        for value, lock, _ in results:
            df = lock.data
            folds = df.index[df["bifurcation"] == "fold"]
            assert len(folds) >= 1, f"{name}={value}: no fold"
            last_fold = folds[-1]
            rec = [r for r in lock.bifurcations if r.type == "fold"][-1]
            lo, hi = rec.omega_s_bracket
            assert hi - lo <= 1e-6 * rec.omega_s, f"{name}={value}: fold not located"
            assert df.loc[last_fold + 1 :, "stable"].all(), f"{name}={value}"
            assert not df.loc[1 : folds[0] - 1, "stable"].any(), f"{name}={value}"


#: (study, index of its sweep point): one stability test per lock-in branch, so that the
#: test processes share the integrations
BRANCHES = [(name, i) for name in STUDIES for i in range(_points(name))]


@pytest.mark.parametrize(("name", "index"), BRANCHES)
def test_stability_agrees_with_time_integration(name, index):
    """From an orbit perturbed by 1e-4, the amplitude error shrinks on a stable orbit and grows
    on an unstable one (Floquet multipliers vs DOP853 integration).

    One stable and one unstable point per lock-in branch of every study (Figs. 3-6), integrated
    for as many periods as the largest multiplier needs to change a perturbation by a factor
    1000."""
    from scipy.integrate import solve_ivp

    from conductor_cli.engine.harmonic_balance import trig_max_abs
    from conductor_cli.model.equations import ConductorModel

    value, lock, _ = _study_point(name, index)
    model = ConductorModel(_params_of(name, value))
    j = model.lock_in_index
    regular = [p for p in lock.points if p.regular and p.observables.amplitude > 0]
    stable = [p for p in regular if p.floquet.stable and p.floquet.floquet_max < 0.99]
    unstable = [p for p in regular if p.floquet.floquet_max > 1.01]
    for p, expect_stable in ((stable[len(stable) // 2], True), (unstable[-1], False)):
        mu = p.floquet.floquet_max
        periods = int(np.ceil(abs(np.log(1000.0) / np.log(mu)))) + 8
        x0 = p.states([0.0])[:, 0]
        x0 = x0 * (1.0 + 1e-4 * np.random.default_rng(0).normal(size=x0.size))
        T = p.period
        n_s = 1000
        sol = solve_ivp(lambda _t, x, ws=p.omega_s, m=model: m.rhs(x, ws), (0, periods * T),
                        x0, method="DOP853", rtol=1e-11, atol=1e-14,
                        t_eval=np.linspace(0, periods * T, n_s * periods + 1))
        # per-period amplitude error of w_j and of the wake variable q (an unstable complex
        # pair is the wake's own oscillation: it shows in q first); maxima refined by a
        # parabola through the three samples around each (error ~1e-7 at 1000 samples)
        C = p.coefficients
        H = (C.shape[1] - 1) // 2
        errs = []
        for comp in (j, model.iq):
            x_c = _period_maxima(np.abs(sol.y[comp]).reshape(-1)[:-1].reshape(periods, n_s))
            ref = float(trig_max_abs(C[comp], H))
            errs.append(np.abs(x_c - ref) / ref)
        err = np.max(errs, axis=0)
        err_first = err[2:7].max()  # after the fast transients
        err_last = err[-5:].max()
        if expect_stable:
            assert err_last < 0.1 * err_first, f"{name}={value}: stable orbit at {p.omega_s}"
        else:
            assert err_last > 10 * err_first, f"{name}={value}: unstable at {p.omega_s}"


def _period_maxima(rows: np.ndarray) -> np.ndarray:
    """Maximum of each row (one period of samples), refined by a parabola through the three
    samples around it."""
    k = np.clip(rows.argmax(axis=1), 1, rows.shape[1] - 2)
    i = np.arange(rows.shape[0])
    a, b, c = rows[i, k - 1], rows[i, k], rows[i, k + 1]
    curv = a - 2 * b + c
    return np.where(curv < 0, b - (c - a) ** 2 / (8 * np.where(curv < 0, curv, -1.0)), b)


def _params_of(name, value):
    study = load_study(CONFIGS / f"{name}.yaml")
    key = STUDIES[name]
    return next(pt.params for pt in study.points if pt.values[key] == value)
