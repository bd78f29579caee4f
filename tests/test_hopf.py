"""The trivial state's Hopf scan (engine/hopf.py): its vectorised pair matching against the
plain per-pair loop, and every point found a crossing of the imaginary axis."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from conductor_cli.engine import hopf
from conductor_cli.model.equations import ConductorModel
from conductor_cli.model.params import ModelParams


def _crossing_intervals_by_loop(model, lo, hi, grid=301):
    """The grid intervals and eigenvalues where a pair crosses, by the loop over each pair
    (nearest eigenvalue, mutual partner, sign change of the real part)."""
    grid_ws = np.linspace(lo, hi, grid)
    pairs = [hopf._upper(hopf._sorted_eigenvalues(A)) for A in model.trivial_jacobians(grid_ws)]
    out = []
    for k in range(grid - 1):
        a, b = pairs[k], pairs[k + 1]
        for lam_a in a:
            lam_b = b[np.argmin(np.abs(b - lam_a))]
            if a[np.argmin(np.abs(a - lam_b))] != lam_a:
                continue
            if np.sign(lam_a.real) != np.sign(lam_b.real) and lam_a.real != 0:
                out.append((k, lam_a))
    return grid_ws, out


def _aster_mode_100():
    """The model and search window of the Aster 570 envelope's job for mode 100 (its window
    around j, the published damper, self-damping, residual modes)."""
    from conductor_cli.engine.families import search_window
    from conductor_cli.study.envelope import envelope_study
    from conductor_cli.study.schema import load_study

    config = Path(__file__).resolve().parent.parent / "configs" / "aster570_350m_envelope.yaml"
    study, modes = envelope_study(load_study(config))
    case = study.case(next(n for n, m in enumerate(modes) if m.j == 100))
    return ConductorModel(case.params), search_window(case.omega_s_range)


@pytest.mark.parametrize("which", ["default", "12 modes", "aster 100"])
def test_hopf_scan_equals_the_per_pair_loop_and_finds_crossings(which):
    if which == "aster 100":
        model, (lo, hi) = _aster_mode_100()
    else:
        model = ConductorModel(ModelParams.from_dict({} if which == "default"
                                                     else {"beam_modes": 12}))
        lo, hi = 250.0, 500.0
    grid_ws, loop = _crossing_intervals_by_loop(model, lo, hi)
    found = hopf.find_hopf_points(model, (lo, hi))
    assert len(found) == len(loop)
    for h in found:
        k = int(np.searchsorted(grid_ws, h.omega_s)) - 1
        assert any(kk == k for kk, _ in loop)
        lam = np.linalg.eigvals(model.jacobian(np.zeros(model.n_states), h.omega_s))
        nearest = lam[np.argmin(np.abs(lam - 1j * h.omega))]
        assert abs(nearest.real) < 1e-8 * abs(nearest)
    assert len(found) >= 2  # (each of these models has its lock-in and wake Hopf points)


def _aster_full_basis(N=40):
    """The Aster 570 study (configs/aster570_350m_damper.yaml) in the full basis 1..N over
    1.012-1.022 m/s, and its search window."""
    from conductor_cli.engine.families import search_window
    from conductor_cli.study.schema import parse_study, read_yaml

    config = Path(__file__).resolve().parent.parent / "configs" / "aster570_350m_damper.yaml"
    data, _ = read_yaml(config)
    data["model"]["beam_modes"] = N
    data["continuation"]["wind_speed"] = [1.012, 1.022]
    case = parse_study(data, file=config.name).case()
    return ConductorModel(case.params), case.omega_s_range, search_window(case.omega_s_range)


@pytest.mark.parametrize("which", ["default", "two dampers", "aster 100 window", "aster 30"])
def test_trivial_jacobian_terms_are_the_omega_s_dependence_of_the_trivial_jacobians(which):
    """A(w) - A(w_r) = sum_m (c_m(w) - c_m(w_r)) B_m (ConductorModel.trivial_jacobian_terms)
    against trivial_jacobians itself, to rounding, on models with in-span masses, two
    dampers, the self-damping law, the lift's wind-speed scaling and residual modes; and the
    coefficients are monotone between the grid points (what the exclusion test relies on)."""
    if which == "aster 100 window":
        model, (lo, hi) = _aster_mode_100()
    elif which == "aster 30":
        model, (lo, hi), _ = _aster_full_basis(30)
    else:
        extra = {} if which == "default" else {
            "dampers": [{"xi_s": 0.08, "alpha_1": 0.02}, {"xi_s": 0.9}]}
        model = ConductorModel(ModelParams.from_dict({"beam_modes": 6, **extra}))
        lo, hi = 250.0, 500.0
    ws = np.linspace(lo, hi, 7)
    A = model.trivial_jacobians(ws)
    coeffs, terms = model.trivial_jacobian_terms(ws)
    B = []
    for term in terms:
        if isinstance(term, tuple):
            B.append(np.outer(*term))
        else:
            full = np.zeros_like(A[0])
            full[model.iwd, model.iwd] = term
            B.append(full)
    for k in range(1, ws.size):
        change = A[k] - A[0]
        rebuilt = sum((coeffs[k, m] - coeffs[0, m]) * B[m] for m in range(4))
        assert np.abs(change).max() > 0
        assert np.abs(rebuilt - change).max() <= 1e-12 * np.abs(A[k]).max()
    assert all(np.all(np.diff(c) >= 0) or np.all(np.diff(c) <= 0) for c in coeffs.T)


@pytest.mark.parametrize("which", ["default 40 modes", "two dampers 32 modes", "aster 40"])
def test_certified_scan_finds_the_hopf_points_of_the_scan_of_every_grid_point(which):
    """find_hopf_points with the crossing-free intervals skipped against the same scan of
    every grid point: the same Hopf points (the same numbers: the same eigenvalue problems
    where a crossing was not excluded), over models of 68-90 states."""
    if which == "aster 40":
        model, (lo, hi), (wlo, whi) = _aster_full_basis()
        parts = [(lo, hi), (wlo, lo), (hi, whi)]
    else:
        extra = {} if which.startswith("default") else {
            "dampers": [{"xi_s": 0.08}, {"xi_s": 0.9}]}
        model = ConductorModel(ModelParams.from_dict(
            {"beam_modes": 40 if which.startswith("default") else 32, **extra}))
        parts = [(250.0, 500.0), (125.0, 250.0), (500.0, 1000.0)]
    assert model.n_states >= hopf.CERTIFIED_SCAN_STATES
    total = 0
    for part in parts:
        fast = hopf.find_hopf_points(model, part, certify=True)
        dense = hopf.find_hopf_points(model, part, certify=False)
        assert [h.omega_s for h in fast] == [h.omega_s for h in dense]
        assert [h.omega for h in fast] == [h.omega for h in dense]
        total += len(dense)
    if which != "aster 40":
        assert total >= 2  # the lock-in and wake Hopf points are among them


def test_crossing_free_intervals_hold_no_crossing_and_exclude_most_of_a_quiet_range():
    """Each interval the Gershgorin test calls free has no eigenvalue of the trivial
    Jacobian changing the sign of its real part at 5 points inside it (a finer grid than
    the scan's); the intervals around the default 40-mode model's Hopf points are not free;
    and the test is not empty: the Aster range 1.012-1.022 m/s, where the trivial state
    has no Hopf point, is nearly all excluded, and most of the part above it."""
    model = ConductorModel(ModelParams.from_dict({"beam_modes": 40}))
    grid = np.linspace(250.0, 500.0, 301)
    free = hopf.crossing_free_intervals(model, grid)
    assert free.any()
    for h in hopf.find_hopf_points(model, (250.0, 500.0), certify=False):
        k = int(np.searchsorted(grid, h.omega_s)) - 1
        assert not free[k], h.omega_s
    rng = np.random.default_rng(3)
    for k in rng.choice(np.flatnonzero(free), size=min(12, int(free.sum())), replace=False):
        inner = np.linspace(grid[k], grid[k + 1], 5)
        lam = np.linalg.eigvals(model.trivial_jacobians(inner))
        unstable = (lam.real > 0).sum(axis=1)
        assert np.all(unstable == unstable[0]), (k, unstable)
    aster, (lo, hi), (_, whi) = _aster_full_basis()
    assert hopf.crossing_free_intervals(aster, np.linspace(lo, hi, 301)).mean() > 0.9
    # above the range the wake pair sweeps across the beam modes: the block of the wake
    # pair and its partners (HOPF_BLOCK) keeps most of it excluded (measured 295 of 300)
    assert hopf.crossing_free_intervals(aster, np.linspace(hi, whi, 301)).mean() > 0.8


def test_interval_parts_exclude_what_one_part_cannot_and_hold_no_crossing(monkeypatch):
    """Below the Aster range, [lo/2, lo], the block's own discs over a whole grid step reach
    the axis: each interval tested in parts excludes far more (measured 219 of 300 with the
    two parts of 92 states against 155 with one), and every interval called free still has
    the same number of unstable eigenvalues at 5 points inside it."""
    aster, (lo, _), (wlo, _) = _aster_full_basis()
    grid = np.linspace(wlo, lo, 301)
    free = hopf.crossing_free_intervals(aster, grid)
    assert aster.n_states // hopf.CERTIFIED_STATES_PER_PART >= 2
    assert free.mean() > 0.65
    rng = np.random.default_rng(5)
    for k in rng.choice(np.flatnonzero(free), size=12, replace=False):
        lam = np.linalg.eigvals(aster.trivial_jacobians(np.linspace(grid[k], grid[k + 1], 5)))
        unstable = (lam.real > 0).sum(axis=1)
        assert np.all(unstable == unstable[0]), (k, unstable)
    monkeypatch.setattr(hopf, "CERTIFIED_MAX_PARTS", 1)
    monkeypatch.setattr(hopf, "CERTIFIED_STATES_PER_PART", aster.n_states + 1)
    one_part = hopf.crossing_free_intervals(aster, grid)
    assert one_part.mean() < 0.6  # (the references differ: parts count in the blocks)


def test_an_interval_is_free_only_when_all_its_parts_are(monkeypatch):
    """One grid interval, 350-364, of the default 40-mode model, which holds its Hopf point
    at 362.74, in eight parts: the parts near the reference at its middle are free (measured
    the first four), those by the crossing are not, and the interval is not free."""
    model = ConductorModel(ModelParams.from_dict({"beam_modes": 40}))
    monkeypatch.setattr(hopf, "CERTIFIED_STATES_PER_PART", 1)  # (q = CERTIFIED_MAX_PARTS)
    monkeypatch.setattr(hopf, "CERTIFIED_MIN_BLOCK", 1)  # (a reference for one interval)
    q = hopf.CERTIFIED_MAX_PARTS
    hopfs = hopf.find_hopf_points(model, (350.0, 364.0), certify=False)
    assert len(hopfs) == 1 and 362.0 < hopfs[0].omega_s < 364.0
    seen = []
    free_about = hopf._free_about
    monkeypatch.setattr(hopf, "_free_about", lambda *a: seen.append(free_about(*a)) or seen[-1])
    assert not hopf.crossing_free_intervals(model, np.array([350.0, 364.0]))[0]
    assert len(seen) == 1 and seen[0].shape == (q,)
    assert seen[0][:2].all() and not seen[0][-1]
