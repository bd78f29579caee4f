"""The Aster 570 study (configs/aster570_350m_damper.yaml: calibrated wake, Kraus
self-damping, damper at 1 m) with the full basis 1..27 (bench/aster_convergence.py has
N = 27 ... 200): the lock-in orbit of the shipped one-mode window, carried to 1..27 and
corrected there, is the same orbit with the structured and the dense solver (1e-9), and the
stability the problem reports equals the full monodromy's; with 1..40 the reduced stability
method (a small core, the rest perturbed around the core's Floquet solutions) converges on
this near-harmonic spectrum and equals the monodromy. (The amplitude is not compared with
the window's: with the four-mode Stockbridge reduction of the study the 1..27 orbit is 2.5 %
above the one-mode window's at this point, measured; docs/performance.md has the windows
against the full basis for the earlier single illustrative damper.)
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path

import numpy as np
import pytest

from conductor_cli.engine.families import compute_families
from conductor_cli.engine.problem import PeriodicOrbitProblem
from conductor_cli.engine.settings import SolverSettings
from conductor_cli.model.equations import ConductorModel

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
from aster_convergence import study_for  # noqa: E402


def _embedded(window_point, window_model, model):
    """Window coefficients (mode 27, damper, wake) placed in the 1..N state."""
    Cw = window_point.coefficients
    C = np.zeros((model.n_states, Cw.shape[1]))
    j = window_model.j
    for src, dst in ((j, model.j), (window_model.d + j, model.d + model.j)):
        C[dst] = Cw[src]
    for off_w, off in ((window_model.N, model.N), (window_model.d + window_model.N,
                                                   model.d + model.N)):
        C[off: off + window_model.n + 1] = Cw[off_w: off_w + window_model.n + 1]
    return np.concatenate([C.ravel(), [window_point.omega]])


@functools.cache
def _window_point():
    """The one-mode window's largest stable lock-in orbit and the window's model."""
    window = study_for([27])
    branch = next(b for b in compute_families(window.case()) if b.family == "lock-in")
    point = max((p for p in branch.points if p.floquet is not None and p.floquet.stable),
                key=lambda p: p.observables.amplitude)
    return point, ConductorModel(window.case().params)


@pytest.mark.slow
def test_aster_full_basis_orbit_structured_equals_dense():
    point, window_model = _window_point()
    full = study_for(27).case()
    model = ConductorModel(full.params)
    z0 = _embedded(point, window_model, model)
    orbits = {}
    for name in ("dense", "structured"):
        problem = PeriodicOrbitProblem(model, SolverSettings(linear_solver=name))
        z, ok, _ = problem.correct_fixed(z0, point.omega_s, max_iter=30)
        assert ok
        orbits[name] = (problem, z)
    (dense, zd), (structured, zs) = orbits["dense"], orbits["structured"]
    assert np.linalg.norm(zs - zd) / np.linalg.norm(zd) < 1e-9
    a_full = structured.observables(zs, point.omega_s).displacement_max
    a_window = point.observables.displacement_max
    assert a_full != a_window  # the other 26 modes change the orbit
    auto = structured.floquet(zs, point.omega_s)
    mono = dense.monodromy_floquet(zd, point.omega_s)
    assert auto.stable == mono.stable
    assert abs(auto.floquet_max - mono.floquet_max) < 1e-6


@functools.cache
def _window_orbit_at_1ms():
    """The one-mode window's largest stable lock-in orbit at exactly 1 m/s (as
    bench/aster_convergence_point.py) and the window's model."""
    from conductor_cli.engine.families import orbits_at
    from conductor_cli.model.physical import omega_s_from_speed

    window = study_for([27])
    case = window.case()
    model = ConductorModel(case.params)
    problem = PeriodicOrbitProblem(model, case.settings)
    locked = [b for b in compute_families(case) if b.family == "lock-in"]
    ws = omega_s_from_speed(1.0, window.physical.conductor, window.physical.wind.strouhal)
    stable = [p for _, p in orbits_at(problem, locked, ws) if p.floquet.stable]
    return max(stable, key=lambda p: p.observables.displacement_max), model


def _band_distance(a, b) -> float:
    """Largest distance of a band multiplier (0.9 < |mu| < 1.1) of either result from the
    other's non-trivial ones."""
    worst = 0.0
    for x, y in ((a, b), (b, a)):
        band = x.nontrivial[(np.abs(x.nontrivial) > 0.9) & (np.abs(x.nontrivial) < 1.1)]
        assert band.size >= 60
        worst = max(worst, max(float(np.min(np.abs(y.nontrivial - mu))) for mu in band))
    return worst


def _carried_to(point, window_model, N):
    case = study_for(N).case()
    model = ConductorModel(case.params)
    problem = PeriodicOrbitProblem(model, case.settings)
    z, ok, _ = problem.correct_fixed(_embedded(point, window_model, model), point.omega_s,
                                     max_iter=30)
    assert ok
    return problem, z


@pytest.mark.slow
def test_aster_reduced_stability_converges_and_equals_the_monodromy():
    """1..40 at 1 m/s (most of the 92 multipliers within 0.5 % of the unit circle, each
    coupled to the wake): around the core's Floquet solutions, with conjugate pairs resolved
    on their own, the method converges with a core of 4 (measured; 2 pairs) and every band
    multiplier (0.9 < |mu| < 1.1) of either method lies within 1e-6 of one of the other's
    (measured 2.0e-8). Before, it fell back to the monodromy here."""
    from conductor_cli.engine.reduced_floquet import ReducedFloquetResult

    point, window_model = _window_orbit_at_1ms()
    problem, z = _carried_to(point, window_model, 40)
    red = problem.floquet(z, point.omega_s)
    assert isinstance(red, ReducedFloquetResult) and red.converged
    assert int(red.core.sum()) <= 8 and red.paired >= 2
    assert red.predicted_error < 1e-7 and red.coupling_error < 1e-7
    mono = problem.monodromy_floquet(z, point.omega_s)
    assert red.stable == mono.stable
    assert _band_distance(red, mono) < 1e-6
    assert abs(red.multipliers[red.trivial_index] - mono.multipliers[mono.trivial_index]
               ) < 1e-6


@pytest.mark.slow
def test_aster_reduced_stability_at_a_hard_orbit_says_so_or_is_right():
    """The window's largest stable orbit carried to 1..40 (the lock-in pair's multipliers
    1.000064 and 0.997691 nearly double): the reduced method either certifies its multipliers
    and they equal the monodromy's to 1e-6, or says it did not converge, and the problem's
    multipliers are then the monodromy's. Measured: not converged (the core reached 46, its
    limit of half the 92 exponents, without certifying), so the problem took the monodromy."""
    from conductor_cli.engine.reduced_floquet import reduced_floquet

    point, window_model = _window_point()
    problem, z = _carried_to(point, window_model, 40)
    mono = problem.monodromy_floquet(z, point.omega_s)
    red = reduced_floquet(problem._hb(point.omega_s), z, problem._omega_s(point.omega_s))
    if red.converged:
        assert _band_distance(red, mono) < 1e-6
    else:  # an unresolved result carries no error figures and is never what the problem uses
        assert red.coupling_error == np.inf and red.predicted_error == np.inf
    got = problem.floquet(z, point.omega_s)
    assert getattr(got, "converged", True)
    assert got.stable == mono.stable
    assert _band_distance(got, mono) < 1e-6


def _pair_near_one(mu: np.ndarray) -> np.ndarray:
    return mu[np.argsort(np.abs(mu - 1.0), kind="stable")[:2]]


@pytest.mark.slow
def test_aster_fold_branch_stability_with_the_fold_pair_certified_as_a_block():
    """The lock-in branch in 1..40 over 1.012-1.022 m/s, through both folds (78 orbits,
    most with the trivial multiplier and the amplitude's nearly double). At least 70 orbits
    take the reduced method (measured 71: 69 with the fold pair certified one by one only,
    28 before that), at least 65 with a certified fold pair (measured 69), each with
    pair_error <= PAIR_TOL; the rest (at and next to the folds, where the pair's product
    puts the trivial member more than PAIR_TOL off 1) the monodromy. Where the reduced
    method decides the stability, that equals the full monodromy's; where it does not (a
    'trace' pair whose partner lies within pair_error of the unit circle), the monodromy
    pair's sum lies within pair_error + 1e-7 of 2. Every other band multiplier is within
    1e-6 of the monodromy's and the pair's sum and product within 1e-6 of the monodromy
    pair's. The two multipliers of the pair are not compared one by one: next to a fold
    they are ill-conditioned for the monodromy too (256 vs 1024 steps: up to 2.1e-5,
    bench/fold_pair_conditioning.py)."""
    from conductor_cli.engine.reduced_floquet import PAIR_TOL, ReducedFloquetResult

    case = study_for(40, (1.012, 1.022)).case()
    branch = next(b for b in compute_families(case) if b.family == "lock-in")
    problem = PeriodicOrbitProblem(ConductorModel(case.params), case.settings)
    reduced = blocks = undecided = 0
    assert len(branch.points) >= 60
    assert sum("fold" in p.bifurcation for p in branch.points) == 2
    for p in branch.points:
        mono = problem.monodromy_floquet(p.z, p.omega_s)
        if not isinstance(p.floquet, ReducedFloquetResult):  # the monodromy's own answer
            assert p.floquet.stable == mono.stable
            continue
        reduced += 1
        pair, ref = _pair_near_one(p.floquet.multipliers), _pair_near_one(mono.multipliers)
        if p.floquet.stability_decided:
            assert p.floquet.stable == mono.stable
        else:
            undecided += 1
            assert p.floquet.fold_pair == "trace"
            assert abs(ref.sum() - 2.0) < p.floquet.pair_error + 1e-7
        if p.floquet.pair_error > 0:
            blocks += 1
            assert p.floquet.pair_error <= PAIR_TOL
        assert abs(pair.sum() - ref.sum()) < 1e-6 and abs(pair.prod() - ref.prod()) < 1e-6
        mu = mono.multipliers
        for x in mu[(np.abs(mu) > 0.9) & (np.abs(mu) < 1.1)]:
            if np.min(np.abs(ref - x)) > 0:
                assert np.min(np.abs(p.floquet.multipliers - x)) < 1e-6
    assert reduced >= 70 and blocks >= 65
