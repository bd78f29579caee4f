"""Every family that meets the omega_s range is found, or the result says it is incomplete
(issue 11, item 1).

The paper's default model: the lock-in family is born at the Hopf point omega_s = 424.2528
and the wake family at 362.7516. Sub-ranges that hold neither Hopf point used to return no
branch at all (status ok); the families are now sought from Hopf points beyond the range
edges and traced into it. Checked against the full-range branch, corrected at the same
omega_s (an independent fixed-omega_s Newton solve), to 1e-8.
"""

from __future__ import annotations

import pytest

from conductor_cli.engine.case import Case
from conductor_cli.engine.families import StartStatus, compute_families
from conductor_cli.engine.problem import PeriodicOrbitProblem
from conductor_cli.engine.settings import SolverSettings
from conductor_cli.model.equations import ConductorModel
from conductor_cli.model.params import ModelParams

FULL = (300.0, 450.0)


@pytest.fixture(scope="module")
def full_lock_in():
    result = compute_families(Case(ModelParams(), FULL))
    return next(b for b in result if b.family == "lock-in")


@pytest.fixture(scope="module")
def problem():
    return PeriodicOrbitProblem(ConductorModel(ModelParams()), SolverSettings(), omega_ref=356.0)


def _amplitude_on(problem, branch, omega_s):
    """The amplitude of ``branch``'s orbit at omega_s: the nearest regular orbit corrected
    there at fixed omega_s (the branch is single-valued in omega_s below its fold)."""
    pts = [p for p in branch.points if p.regular and p.omega_s < 424.0]
    near = min(pts, key=lambda p: abs(p.omega_s - omega_s))
    z, ok, _ = problem.correct_fixed(near.z, omega_s)
    assert ok
    return problem.observables(z, omega_s).amplitude


@pytest.mark.xdist_group("test_range_completeness")  # the module fixture computed once
@pytest.mark.parametrize("rng", [(390.0, 410.0), (380.0, 420.0), (300.0, 400.0),
                                 (350.0, 420.0)])
def test_sub_ranges_find_the_lock_in_branch(rng, full_lock_in, problem):
    result = compute_families(Case(ModelParams(), rng))
    assert result.complete, result.reasons
    lock = [b for b in result if b.family == "lock-in"]
    assert len(lock) == 1
    df = lock[0].data
    # only orbits in the range, the branch clipped at both edges by located end points
    assert df["omega_s"].between(*rng).all()
    assert df["omega_s"].min() == pytest.approx(rng[0], abs=1e-12)
    assert df["omega_s"].max() == pytest.approx(rng[1], abs=1e-12)
    # the large stable orbit (time integration at omega_s = 400 gives 0.2408)
    assert df["amplitude"].max() > 0.24
    # every row lies on the full-range branch
    for p in lock[0].points:
        if p.regular:
            amp = _amplitude_on(problem, full_lock_in, p.omega_s)
            assert p.observables.amplitude == pytest.approx(amp, rel=1e-8)


@pytest.mark.xdist_group("test_range_completeness")
def test_branch_in_390_410_is_the_full_branch_restricted_to_it(full_lock_in, problem):
    rng = (390.0, 410.0)
    result = compute_families(Case(ModelParams(), rng))
    (lock,) = [b for b in result if b.family == "lock-in"]
    assert lock.start["kind"] == "hopf" and lock.start["omega_s"] == pytest.approx(424.2528,
                                                                                  abs=1e-4)
    full = [p for p in full_lock_in.points if rng[0] <= p.omega_s <= rng[1]]
    inner = lock.points[1:-1]  # without the two located end points at the edges
    assert len(inner) == len(full)
    for a, b in zip(inner, full, strict=True):
        assert a.omega_s == pytest.approx(b.omega_s, rel=1e-8)
        assert a.observables.amplitude == pytest.approx(b.observables.amplitude, rel=1e-8)
        assert (a.bifurcation, a.special) == (b.bifurcation, b.special)
    for end, edge in ((lock.points[0], 410.0), (lock.points[-1], 390.0)):
        assert end.omega_s == edge
        assert end.observables.amplitude == pytest.approx(
            _amplitude_on(problem, full_lock_in, edge), rel=1e-8)
    # the lock-in family's own Hopf start was found and traced in, the wake family too
    assert {s.status for s in result.starts} == {StartStatus.TRACED}
    assert sorted(b.family for b in result) == ["lock-in", "wake"]


@pytest.mark.xdist_group("test_range_completeness")
@pytest.mark.parametrize("amplitude", [0.5, 1.0])
def test_large_hopf_amplitude_never_reports_orbits_outside_the_range(amplitude, full_lock_in,
                                                                     problem):
    """hopf_amplitude 0.5 used to give 0 rows silently, 1 a 'stable' orbit at omega_s=-55.28.
    Every failed first orbit is now recorded and retried at a tenth of the amplitude; the
    families found agree with the default-amplitude run."""
    result = compute_families(Case(ModelParams(), FULL, SolverSettings(hopf_amplitude=amplitude)))
    for b in result:
        assert b.data["omega_s"].between(*FULL).all()
    hopf_starts = [s for s in result.starts if s.kind == "hopf"]
    retried = [s for s in hopf_starts if len(s.detail["attempts"]) > 1]
    assert retried, "the first orbit at this amplitude cannot be on the wake family"
    assert all(not a["in_search_window"] or a.get("reason") for s in retried
               for a in s.detail["attempts"][:-1])
    if result.complete:
        assert sorted(b.family for b in result) == ["lock-in", "wake"]
        lock = next(b for b in result if b.family == "lock-in")
        for p in lock.points[::7]:
            if p.regular and p.omega_s < 424.0:
                amp = _amplitude_on(problem, full_lock_in, p.omega_s)
                assert p.observables.amplitude == pytest.approx(amp, rel=1e-8)
    else:
        assert any(s.status == StartStatus.FAILED for s in result.starts)
