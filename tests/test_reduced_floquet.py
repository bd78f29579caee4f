"""Floquet multipliers by second-order perturbation of the averaged Jacobian and a reduced
monodromy (reduced_floquet.py, floquet_perturbation.py) against the full Magnus monodromy,
and the eigenbasis harmonics against the model's dense Jacobian.

Orbits with many modes as in tests/test_hill_floquet.py (the 4-mode families' orbits carried
to N modes and corrected there).
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
from test_hill_floquet import _embedded_orbits

from conductor_cli.engine.case import Case
from conductor_cli.engine.families import compute_families
from conductor_cli.engine.floquet_perturbation import (
    eigenbasis_harmonics,
    harmonics_of_samples,
    second_order,
)
from conductor_cli.engine.hill_floquet import HillFloquetResult, averaged_jacobian
from conductor_cli.engine.problem import PeriodicOrbitProblem
from conductor_cli.engine.reduced_floquet import ReducedFloquetResult, reduced_floquet
from conductor_cli.engine.settings import SolverSettings
from conductor_cli.model.equations import ConductorModel
from conductor_cli.model.params import ModelParams

_TARGETS = (("lock-in", 400.0, True), ("wake", 380.0, False))


@functools.cache
def _orbits(N: int):
    """The stable lock-in and unstable wake orbits with N modes (computed once per N)."""
    return _embedded_orbits(N, list(_TARGETS))


def _eigen_orbits(N: int, even_only: bool = False):
    """Per default orbit with N modes: (hb, C, omega, omega_s, period, lam, V, M), the
    averaged Jacobian's exponents and eigenvectors and the eigenbasis harmonics."""
    problem, orbits = _orbits(N)
    hb = problem.hb
    for z, ws in orbits:
        C, omega = hb.split(z)
        lam, V = np.linalg.eig(averaged_jacobian(hb, C, ws))
        M = eigenbasis_harmonics(hb, C, ws, V, np.linalg.inv(V), even_only=even_only)
        yield hb, C, omega, ws, 2.0 * np.pi / omega, lam, V, M


def _two_damper_problem():
    params = ModelParams.from_dict({"beam_modes": 5, "lock_in_mode": 2, "dampers": [
        {"xi_s": 0.1, "gamma": 30.0}, {"xi_s": 0.8, "alpha_1": 0.02}]})
    return PeriodicOrbitProblem(ConductorModel(params))


@pytest.mark.parametrize("stack", ["kept", "kept, M_-k formed", "per request"])
def test_eigenbasis_harmonics_are_those_of_the_dense_jacobian(stack, monkeypatch):
    """M_k = V^-1 J_k V from the structure equals the transform of the harmonics of the
    model's dense Jacobian sampled along the orbit (every k = +-1..+-2H): with every M_k kept
    formed and M_-k = P conj(M_k) P^T (P the conjugate pairing of V's columns), with M_-k
    formed from the factors too, and from the factors at each request (the stack above
    FULL_STACK_BYTES)."""
    from dataclasses import replace

    from conductor_cli.engine import floquet_perturbation

    problem = _two_damper_problem()
    hb = problem.hb
    C = np.random.default_rng(1).normal(size=(hb.n_states, hb.K)) / (1.0 + np.arange(hb.K))
    lam, V = np.linalg.eig(averaged_jacobian(hb, C, 390.0))
    V_inv = np.linalg.inv(V)
    M = eigenbasis_harmonics(hb, C, 390.0, V, V_inv)
    assert M.conjugate_of is not None and np.iscomplexobj(V)
    assert np.array_equal(np.conj(V), V[:, M.conjugate_of])
    if stack == "kept, M_-k formed":
        M = replace(M, conjugate_of=None)
    if stack == "per request":
        monkeypatch.setattr(floquet_perturbation, "FULL_STACK_BYTES", 0)
    assert (M._full is None) == (stack == "per request")
    J = problem.model.jacobian(hb.samples(C), 390.0)
    Jk = harmonics_of_samples(np.moveaxis(J, 0, -1), 2 * hb.harmonics)
    scale = np.max(np.abs(V_inv @ Jk[:, :, 0] @ V))
    for i in range(M.count):
        for negative in (False, True):
            ref = V_inv @ (np.conj(Jk[:, :, i]) if negative else Jk[:, :, i]) @ V
            assert np.max(np.abs(M.matrix(i, negative) - ref)) < 1e-12 * scale, (i, negative)
    rows = np.array([0, 3])
    part = M.matrix(2, True, rows=rows, cols=rows)
    assert np.allclose(part, M.matrix(2, True)[np.ix_(rows, rows)], rtol=1e-13, atol=0)
    # every harmonic at once (the time parts of the Floquet core), rows and columns selected
    rows, cols = np.array([0, 3, 5, 7]), np.array([1, 2, 6])
    stacks = M.matrices(rows, cols)
    for negative, layers in zip((False, True), stacks, strict=True):
        assert layers.shape == (M.count, rows.size, cols.size)
        for i in range(M.count):
            ref = V_inv @ (np.conj(Jk[:, :, i]) if negative else Jk[:, :, i]) @ V
            assert np.max(np.abs(layers[i] - ref[np.ix_(rows, cols)])) < 1e-12 * scale


def test_conjugate_columns_pair_the_eigenvectors_of_a_real_matrix_only():
    """numpy's eigenvectors of a real matrix: each column's conjugate is a column (a real
    one itself); a complex matrix's are not so paired (None)."""
    from conductor_cli.engine.floquet_perturbation import conjugate_columns

    rng = np.random.default_rng(3)
    A = rng.normal(size=(9, 9))
    _, V = np.linalg.eig(A)
    pi = conjugate_columns(V)
    assert pi is not None and np.array_equal(np.conj(V), V[:, pi])
    assert np.array_equal(pi[pi], np.arange(9)) and np.any(pi != np.arange(9))
    _, V_c = np.linalg.eig(A + 1j * rng.normal(size=(9, 9)))
    assert conjugate_columns(V_c) is None


def test_core_coupling_skips_only_negligible_grid_harmonics():
    """The grid harmonics negligible_grid_harmonics skips (most of the 256 on the lock-in
    and wake orbits: measured 244 and 248) change the core coupling's terms by less than
    the bound they are skipped by (1e-15 of T, in |mu| / |mu|; measured 5.7e-19 and 2.4e-21
    of terms up to 9e-8)."""
    import conductor_cli.engine.reduced_floquet as rf
    from conductor_cli.engine.floquet_perturbation import pair_terms
    from conductor_cli.engine.reduced_floquet import core_coupling, core_set

    original = rf.negligible_grid_harmonics

    def counting(*args, **kw):
        mask = original(*args, **kw)
        skipped["n"] = int(mask.sum())
        return mask

    problem, orbits = _orbits(8)
    hb = problem.hb
    skipped = {}
    for z, ws in orbits:
        C, omega = hb.split(z)
        period = 2 * np.pi / omega
        lam, V = np.linalg.eig(averaged_jacobian(hb, C, ws))
        M = eigenbasis_harmonics(hb, C, ws, V, np.linalg.inv(V))
        ratio = np.max(pair_terms(lam, M, omega, period).ratio, axis=1)
        core = core_set(lam, ratio, np.zeros(lam.size), omega, 1e-2, np.inf)
        skipped = {}
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(rf, "negligible_grid_harmonics", counting)
            fast = core_coupling(lam, M, core, omega, 256)
        full = core_coupling(lam, M, core, omega, 256, negligible=0.0)
        assert skipped["n"] > 128
        for a, b in ((fast.shift_other, full.shift_other), (fast.effective, full.effective)):
            assert period * np.max(np.abs(a - b)) < 1e-15
        assert np.allclose(fast.ratio_other, full.ratio_other, rtol=1e-6, atol=1e-8)
        assert np.array_equal(fast.mu, full.mu)


def test_second_order_of_a_two_by_two_system_is_the_exact_expansion():
    """x' = (diag(a, b) + eps [[0, e^{i theta}], [e^{-i theta}, 0]]) x (rotating coupling):
    in the frame rotating with e^{i theta}, x = diag(e^{i w t}, 1) y, y' = [[a - i w, eps],
    [eps, b]] y, constant: the exponents are exact, the second-order term is
    eps^2 / (a - i w - b) and the error of lambda + term is O(eps^4)."""

    class Harmonics:
        count = 1
        harmonic_numbers = np.array([1])

        def __init__(self, eps):
            self.eps = eps

        def matrix(self, i, negative=False):
            M = np.zeros((2, 2), dtype=complex)
            if negative:
                M[1, 0] = self.eps  # e^{-i theta}
            else:
                M[0, 1] = self.eps
            return M

    a, b, w = -0.3 + 2.0j, -0.1 - 0.5j, 7.0
    errors = []
    for eps in (1e-2, 2e-2):
        pert = second_order(np.array([a, b]), Harmonics(eps), w, 2 * np.pi / w)
        exact = np.linalg.eigvals(np.array([[a - 1j * w, eps], [eps, b]]))
        lam_a = exact[np.argmin(np.abs(exact - (a - 1j * w)))] + 1j * w
        assert abs(pert.correction[0] - eps**2 / (a - 1j * w - b)) < 1e-15
        errors.append(abs(pert.corrected[0] - lam_a))
    assert errors[1] / errors[0] == pytest.approx(16.0, rel=0.05)  # O(eps^4)


def _compare_with_monodromy(problem, orbits):
    worst = 0.0
    for z, ws in orbits:
        ref = problem.monodromy_floquet(z, ws)
        red = reduced_floquet(problem.hb, z, ws)
        assert red.converged and red.coupling_error < 1e-6
        assert red.stable == ref.stable
        assert red.trivial_multiplier_error < 1e-8
        for a, b in ((ref, red), (red, ref)):  # every band multiplier of one in the other
            band = a.nontrivial[(np.abs(a.nontrivial) > 0.9) & (np.abs(a.nontrivial) < 1.1)]
            assert band.size >= 2
            worst = max(worst, max(float(np.min(np.abs(b.nontrivial - mu))) for mu in band))
        assert abs(red.floquet_max - ref.floquet_max) < 1e-6
    assert worst < 1e-6
    return worst


def test_reduced_multipliers_equal_the_monodromy_at_8_modes():
    problem, orbits = _orbits(8)
    assert _compare_with_monodromy(problem, orbits) < 1e-8  # measured 7e-11


@pytest.mark.slow
@pytest.mark.parametrize("N", [16, 32])
def test_reduced_multipliers_equal_the_monodromy(N):
    _compare_with_monodromy(*_orbits(N))


def test_continuation_with_reduced_stability_matches_the_monodromy():
    """8 modes (auto: reduced): both families traced with the reduced method have the
    monodromy's points, stability flags and bifurcation sequence; located torus points
    agree to the bifurcation tolerance."""
    params = ModelParams(beam_modes=8)
    runs = {s: compute_families(Case(params, (300.0, 450.0), SolverSettings(stability=s)))
            for s in ("monodromy", "auto")}
    assert len(runs["monodromy"]) == len(runs["auto"]) == 2
    for a, b in zip(runs["monodromy"], runs["auto"], strict=True):
        assert b.discretisation["floquet"].startswith("reduced")
        assert list(a.data["stable"]) == list(b.data["stable"])
        assert list(a.data["bifurcation"]) == list(b.data["bifurcation"])
        assert np.max(np.abs(a.data["floquet_max"] - b.data["floquet_max"])) < 1e-6
        for ra, rb in zip(a.bifurcations, b.bifurcations, strict=True):
            assert ra.type == rb.type
            assert abs(ra.omega_s - rb.omega_s) <= 1e-5 * ra.omega_s
        assert any(isinstance(p.floquet, ReducedFloquetResult) for p in b.points)


def test_reduced_method_reports_a_core_it_does_not_resolve_and_falls_back():
    """With max_core below the core's size the result says converged False; the problem's
    floquet then takes the Hill method (with the Floquet core allowed) or the monodromy
    (below FLOQUET_CORE_MIN_STATES states), never the unconverged result."""
    import conductor_cli.engine.problem as problem_module

    problem, orbits = _orbits(8)
    z, ws = orbits[0]
    red = reduced_floquet(problem.hb, z, ws, max_core=1)
    assert not red.converged and red.coupling_error == np.inf
    assert red.split == "unresolved"
    assert problem.model.n_states < problem_module.FLOQUET_CORE_MIN_STATES
    reduced = PeriodicOrbitProblem(problem.model, SolverSettings(stability="reduced"))
    ok = reduced.floquet(z, ws)
    assert isinstance(ok, ReducedFloquetResult) and ok.converged
    mono = reduced.monodromy_floquet(z, ws)

    original = problem_module.reduced_floquet
    problem_module.reduced_floquet = lambda *a, **k: original(*a, **k, max_core=1)
    try:
        below = reduced.floquet(z, ws)
        problem_module.FLOQUET_CORE_MIN_STATES, keep = 0, problem_module.FLOQUET_CORE_MIN_STATES
        try:
            fallback = reduced.floquet(z, ws)
        finally:
            problem_module.FLOQUET_CORE_MIN_STATES = keep
    finally:
        problem_module.reduced_floquet = original
    assert not isinstance(below, ReducedFloquetResult)
    assert np.array_equal(below.multipliers, mono.multipliers)
    assert isinstance(fallback, HillFloquetResult) and fallback.converged
    assert abs(fallback.floquet_max - ok.floquet_max) < 1e-8


def test_small_systems_skip_the_floquet_core_and_take_the_monodromy():
    """Below FLOQUET_CORE_MIN_STATES a plain split that does not converge (forced here by a
    zero PLAIN_MAX_CORE: every default orbit passes it) is not followed by the Floquet core
    (floquet_core=False: 'unresolved', converged False) and the problem takes the monodromy;
    the same orbit with the core allowed is resolved by it, equal to that monodromy."""
    import conductor_cli.engine.problem as problem_module
    import conductor_cli.engine.reduced_floquet as reduced_floquet_module

    problem, orbits = _orbits(8)
    z, ws = orbits[0]
    assert reduced_floquet(problem.hb, z, ws).split == "plain"
    assert problem.model.n_states < problem_module.FLOQUET_CORE_MIN_STATES
    reduced = PeriodicOrbitProblem(problem.model, SolverSettings(stability="reduced"))
    keep = reduced_floquet_module.PLAIN_MAX_CORE
    reduced_floquet_module.PLAIN_MAX_CORE = 0
    try:
        forced = reduced_floquet(problem.hb, z, ws, floquet_core=True)
        skipped = reduced_floquet(problem.hb, z, ws, floquet_core=False)
        taken = reduced.floquet(z, ws)
    finally:
        reduced_floquet_module.PLAIN_MAX_CORE = keep
    assert forced.split == "floquet_core" and forced.converged
    assert skipped.split == "unresolved" and not skipped.converged
    assert not isinstance(taken, ReducedFloquetResult)
    mono = reduced.monodromy_floquet(z, ws)
    assert np.array_equal(taken.multipliers, mono.multipliers)
    for mu in mono.multipliers[np.abs(mono.multipliers) > 0.9]:
        assert np.min(np.abs(forced.multipliers - mu)) < 1e-6


def test_core_coupling_from_the_half_period_equals_the_whole_period():
    """At the half-wave symmetric default orbits (even harmonics only), the core's Floquet
    solutions and coupling harmonics from the first half period (_half_period_harmonics)
    against the same from the whole period, for the core and a core grown by six: the
    multipliers, the others' shifts and ratios, the core's ratios and weights and the
    effective matrix (up to the eigenvectors' phases: its diagonal and |entries|) to
    rounding (measured 3e-15, 1e-22 / 9e-8, 2e-11, 3e-11, 3e-20 / 2e-7). Not taken where
    odd harmonics are kept or the steps are odd."""
    import conductor_cli.engine.reduced_floquet as rf
    from conductor_cli.engine.floquet_perturbation import pair_terms

    for hb, C, omega, ws, period, lam, V, M in _eigen_orbits(8, even_only=True):
        ratio = np.max(pair_terms(lam, M, omega, period).ratio, axis=1)
        first = rf.core_set(lam, ratio, np.zeros(lam.size), omega, 1e-2, np.inf)
        grown = first.copy()
        grown[np.argsort(np.abs(lam.real))[:6]] = True
        for core in (first, rf.conjugate_closure(lam, grown)):
            K, W = np.nonzero(core)[0], np.nonzero(~core)[0]
            assert rf._half_period_harmonics(lam, M, K, W, omega, 256) is not None
            assert rf._half_period_harmonics(lam, M, K, W, omega, 255) is None
            half = rf.core_coupling(lam, M, core, omega, 256, negligible=0.0)
            with pytest.MonkeyPatch.context() as mp:
                mp.setattr(rf, "_half_period_harmonics", lambda *args: None)
                full = rf.core_coupling(lam, M, core, omega, 256, negligible=0.0)
            perm = np.array([int(np.argmin(np.abs(half.mu - m))) for m in full.mu])
            assert np.unique(perm).size == perm.size
            assert np.max(np.abs(half.mu[perm] - full.mu)) < 1e-13
            scale = period * np.max(np.abs(full.shift_other))
            assert period * np.max(np.abs(half.shift_other - full.shift_other)) < 1e-12 * scale
            assert np.allclose(half.ratio_other, full.ratio_other, rtol=1e-9, atol=0)
            assert np.allclose(half.ratio_core[perm], full.ratio_core, rtol=1e-9, atol=0)
            assert np.allclose(half.weight_core[perm], full.weight_core, rtol=1e-9, atol=0)
            eff_h, eff_f = half.effective[np.ix_(perm, perm)], full.effective
            size = np.max(np.abs(eff_f))
            assert np.max(np.abs(np.diag(eff_h) - np.diag(eff_f))) < 1e-10 * size
            assert np.max(np.abs(np.abs(eff_h) - np.abs(eff_f))) < 1e-10 * size
        odd_kept = eigenbasis_harmonics(hb, C, ws, V, np.linalg.inv(V))
        assert rf._half_period_harmonics(lam, odd_kept, K, W, omega, 256) is None


def test_skipped_harmonics_change_nothing():
    """The half-wave symmetric default orbits have no odd harmonics in their Jacobian: the
    harmonics skipped by the bound of second_order leave every correction and ratio as they
    are with all harmonics kept."""
    for _, _, omega, _, period, lam, _, M in _eigen_orbits(8):
        odd = list(range(0, M.count, 2))  # k = i + 1 odd
        assert max(np.max(np.abs(M.matrix(i))) for i in odd) < 1e-12 * np.max(
            np.abs(M.matrix(1)))
        full = second_order(lam, M, omega, period, negligible=0.0)
        fast = second_order(lam, M, omega, period)
        assert np.max(np.abs(full.correction - fast.correction)) * period < 1e-15
        finite = np.isfinite(full.ratio)
        assert np.array_equal(finite, np.isfinite(fast.ratio))
        assert np.allclose(full.ratio[finite], fast.ratio[finite], rtol=1e-12, atol=0)


def test_a_reduced_failure_with_many_uncertified_multipliers_takes_the_monodromy():
    """More than HILL_MAX_REFINED uncertified multipliers above 0.5 (a real span's
    near-harmonic spectrum): the Hill method would refine each, so the monodromy is taken;
    the count ignores multipliers below 0.5 and the perturbed (certified) ones."""
    from conductor_cli.engine.problem import HILL_MAX_REFINED, _hill_would_refine_many

    n = HILL_MAX_REFINED + 1
    mu = np.concatenate([np.full(n, 0.99), [0.4, 0.99]])

    def result(core):
        return ReducedFloquetResult(multipliers=mu, trivial_index=0, core=core,
                                    converged=False)

    assert _hill_would_refine_many(result(np.array([True] * n + [True, False])))
    assert not _hill_would_refine_many(result(np.array([True] * (n - 1) + [False, True,
                                                                            False])))


class _CosineCoupling:
    """M_1 = M_-1 = [[0, eps], [eps, g]]: y' = (diag(lam) + 2 cos(omega t) M_1) y, the second
    exponent (the core) modulated at order one (g), coupled to the first by eps."""

    count = 1
    harmonic_numbers = np.array([1])

    def __init__(self, eps: float, g: float):
        self.M1 = np.array([[0.0, eps], [eps, g]], dtype=complex)

    def matrix(self, i, negative=False, rows=slice(None), cols=slice(None)):
        return self.M1[rows][:, cols]

    def matrices(self, rows=slice(None), cols=slice(None)):
        block = self.M1[rows][:, cols][None]
        return block, block


def test_floquet_core_second_order_is_exact_to_fourth_order_in_the_coupling():
    """A strongly modulated core (one exponent, modulation g = 3 at omega = 7: its Floquet
    solution exp(2 g sin(omega t) / omega) varies by a factor 2.4) coupled by eps to a weak
    exponent: the weak multiplier around the core's Floquet solution has an O(eps^4) error
    against the full monodromy (halving eps divides it by 16), the core multiplier too; the
    plain second order around the averaged exponents is off at O(eps^2) (divided by 4)."""
    from conductor_cli.engine.floquet import magnus_monodromy
    from conductor_cli.engine.floquet_perturbation import pair_terms
    from conductor_cli.engine.reduced_floquet import core_coupling

    lam = np.array([-0.05 + 1.3j, -0.1 - 0.4j])
    omega, g = 7.0, 3.0
    period = 2 * np.pi / omega
    core = np.array([False, True])
    errors = {"core_weak": [], "core_core": [], "plain_weak": []}
    for eps in (0.04, 0.02):
        M = _CosineCoupling(eps, g)

        def jac(t, M=M):
            return np.diag(lam)[None] + 2 * np.cos(omega * t)[:, None, None] * M.M1[None]

        exact = np.linalg.eigvals(magnus_monodromy(jac, period, 4096))
        weak, strong = (exact[np.argmin(np.abs(exact - np.exp(lam[i] * period)))]
                        for i in (0, 1))
        cc = core_coupling(lam, M, core, omega, 512)
        mu_weak = np.exp((lam[0] + cc.shift_other[0]) * period)
        mu_core = cc.mu[0] * np.exp(cc.shift_core[0] * period)
        plain = pair_terms(lam, M, omega, period, negligible=0.0)
        mu_plain = np.exp((lam[0] + plain.correction(np.array([0]), np.array([1]))[0])
                          * period)
        errors["core_weak"].append(abs(mu_weak - weak))
        errors["core_core"].append(abs(mu_core - strong))
        errors["plain_weak"].append(abs(mu_plain - weak))
    for key in ("core_weak", "core_core"):
        assert errors[key][0] / errors[key][1] == pytest.approx(16.0, rel=0.1), errors
    assert errors["plain_weak"][0] / errors["plain_weak"][1] == pytest.approx(4.0, rel=0.1)
    assert errors["core_weak"][0] < 1e-2 * errors["plain_weak"][0]


def test_floquet_core_with_a_constant_core_is_the_plain_second_order():
    """With no time dependence inside the core (M_k[K, K] = 0) its Floquet solutions are
    constant and the core-coupling terms equal the plain pair terms (random 6-state system,
    two core exponents)."""
    from conductor_cli.engine.floquet_perturbation import pair_terms
    from conductor_cli.engine.reduced_floquet import core_coupling

    rng = np.random.default_rng(3)
    n, omega = 6, 5.0
    lam = -0.05 * rng.random(n) + 1j * rng.normal(0, 3, n)
    core = np.zeros(n, dtype=bool)
    core[[1, 4]] = True

    class Random:
        count = 2
        harmonic_numbers = np.array([1, 2])
        mats = [0.05 * (rng.normal(size=(n, n)) + 1j * rng.normal(size=(n, n)))
                for _ in range(4)]
        for m in mats:
            m[np.ix_(core, core)] = 0.0

        def matrix(self, i, negative=False, rows=slice(None), cols=slice(None)):
            return self.mats[2 * i + int(negative)][rows][:, cols]

        def matrices(self, rows=slice(None), cols=slice(None)):
            return tuple(np.stack([self.matrix(i, neg, rows, cols) for i in range(self.count)])
                         for neg in (False, True))

    M = Random()
    period = 2 * np.pi / omega
    cc = core_coupling(lam, M, core, omega, 256)
    plain = pair_terms(lam, M, omega, period, negligible=0.0)
    K, W = np.nonzero(core)[0], np.nonzero(~core)[0]
    order = np.argsort(np.abs(cc.mu - np.exp(lam[K] * period)[:, None]).argmin(axis=0))
    assert np.allclose(cc.mu[order], np.exp(lam[K] * period), rtol=1e-12, atol=0)
    assert np.allclose(cc.shift_other, plain.correction(W, K), rtol=1e-9, atol=1e-13)
    assert np.allclose(cc.shift_core[order], plain.correction(K, W), rtol=1e-9, atol=1e-13)


def test_a_core_of_every_exponent_is_the_monodromy():
    """ratio_tol = 0 puts every exponent in the core (a small window can end so): nothing is
    perturbed, and the multipliers are the full monodromy's (in the eigenbasis)."""
    problem, orbits = _orbits(8)
    for z, ws in orbits:
        red = reduced_floquet(problem.hb, z, ws, ratio_tol=0.0, max_core=10**6)
        assert red.converged and bool(np.all(red.core)) and red.paired == 0
        ref = problem.monodromy_floquet(z, ws)
        assert red.stable == ref.stable
        assert abs(red.floquet_max - ref.floquet_max) < 1e-9


def test_pair_mean_bound_holds_for_a_nearly_double_pair():
    """Two nearly double eigenvalues with nearly parallel eigenvectors: each alone has a
    large condition number; a perturbation with |E_ik| <= b_i moves the pair's mean by at
    most pair_mean_bound (to first order), while each of the two moves by far more."""
    from conductor_cli.engine.reduced_floquet import eigenvalue_condition, pair_mean_bound

    rng = np.random.default_rng(7)
    vectors = np.eye(4)
    vectors[:, 1] = vectors[:, 0] + 1e-4 * np.array([0.0, 1.0, 0.3, 0.0])
    lam = np.array([0.0, 1e-5, 0.7, -0.4])
    A = vectors @ np.diag(lam) @ np.linalg.inv(vectors)
    kappa = eigenvalue_condition(vectors)
    rows = 1e-11 * np.array([1.0, 3.0, 0.5, 2.0])
    bound = pair_mean_bound(vectors, [0, 1], rows)
    assert kappa[0] > 1e3 and kappa[1] > 1e3
    assert bound < 1e3 * float(np.max(rows))
    moved_mean = moved_one = 0.0
    for _ in range(50):
        E = rows[:, None] * rng.uniform(-1.0, 1.0, size=(4, 4))
        mu = np.linalg.eigvals(A + E)
        near = mu[np.argsort(np.abs(mu))[:2]]
        moved_mean = max(moved_mean, abs(near.sum() - lam[:2].sum()) / 2)
        moved_one = max(moved_one, float(np.max(np.abs(np.sort_complex(near)
                                                       - np.sort_complex(lam[:2])))))
    assert moved_mean <= bound
    assert moved_one > 10 * bound


def test_fold_pair_certificate_from_the_own_estimates_or_from_the_pair_sum():
    """The trivial multiplier and its nearest core partner within FOLD_PAIR_NEAR, with the
    block estimate below the tolerance, get that block estimate. 'own': the computed pair is
    kept and known to its larger own estimate when that and the stability are certain one by
    one. Else 'trace': the trivial one set to exactly 1, the partner to the pair's real sum
    minus 1, known to twice the block estimate, its stability undecided within that of the
    circle. Unchanged when the block estimate is above the tolerance, when the pair's sum is
    not real, or when no partner is near."""
    from conductor_cli.engine.reduced_floquet import (
        FOLD_PAIR_NEAR,
        PAIR_TOL,
        _fold_pair_certificate,
        pair_mean_bound,
    )

    mix = np.eye(3)
    mix[:, 1] += 0.2 * np.array([1.0, 0.0, 0.5])  # a projector that is not orthogonal
    rows = np.array([2e-9, 3e-9, 1e-9])
    own = np.array([4e-8, 5e-6, 1e-9])
    mu = np.array([1.0, 1.0 + 3e-4, 0.5])
    block = pair_mean_bound(mix, [0, 1], rows)
    assert block > 0.5 * (rows[0] + rows[1])  # the third row counts through P

    def certify(mu_core, rows_=rows, own_=own):
        return _fold_pair_certificate(np.asarray(mu_core, dtype=complex), 0, mix, rows_, own_,
                                      1e-7)

    fold = certify(mu)
    assert fold.mode == "own" and fold.error == 5e-6 and fold.decided
    assert np.allclose(fold.estimates, [block, block, 1e-9], rtol=1e-12)
    assert np.array_equal(fold.multipliers, mu)

    def unchanged(fold, own_=own):
        return fold.mode == "" and fold.error == 0.0 and np.array_equal(fold.estimates, own_)

    def trace(fold, partner, deviation=0.0):
        return (fold.mode == "trace" and abs(fold.deviation - deviation) < 1e-3 * deviation + 1e-18
                and abs(fold.error - (2 * block + fold.deviation)) < 1e-18
                and np.allclose(fold.estimates, [block, block, 1e-9], rtol=1e-12)
                and fold.multipliers[0] == 1.0 and fold.multipliers[2] == 0.5
                and abs(fold.multipliers[1] - partner) < 1e-15)

    # the own estimates too large or the stability not certain one by one: from the sum
    assert trace(certify([1.0, 1.0 + 8e-6, 0.5]), 1.0 + 8e-6)  # own above half the gap
    assert trace(certify(mu, own_=np.array([4e-8, 2 * PAIR_TOL, 1e-9])), 1.0 + 3e-4)
    # a complex pair 1 + 2e-6 +- 1e-6 i: its product (mu_t - 1)(mu_p - 1) = 5e-12 puts the
    # trivial member 5e-12 / 4e-6 off 1, which the error carries
    conj = [1.0 + 2e-6 + 1e-6j, 1.0 + 2e-6 - 1e-6j, 0.5]
    assert trace(certify(conj), 1.0 + 4e-6, deviation=1.25e-6) and certify(conj).decided
    # the trivial member 2e-6 off 1 (own estimates too large): the product says so
    # (2e-6 x 3e-4 / 2.98e-4)
    large = np.array([4e-8, 2 * PAIR_TOL, 1e-9])
    assert trace(certify([1.0 - 2e-6, 1.0 + 3e-4, 0.5], own_=large), 1.0 + 3e-4 - 2e-6,
                 deviation=2e-6 * 3e-4 / 2.98e-4)
    # ... and 2 PAIR_TOL off 1: its error above PAIR_TOL, neither certificate
    assert unchanged(certify([1.0 - 2 * PAIR_TOL, 1.0 + 3e-4, 0.5]))
    # the partner says unstable (1 + 6e-6), the sum with the trivial at 1 stable (1 - 3e-6):
    # not one by one, and the product puts the trivial member 1.8e-5 off 1: neither
    small = np.array([1e-7, 1e-7, 1e-9])
    assert certify([1.0 - 1e-6, 1.0 + 6e-6, 0.5], own_=small).mode == "own"
    assert unchanged(certify([1.0 - 9e-6, 1.0 + 6e-6, 0.5], own_=small), own_=small)
    # at the fold itself: the partner within the pair's error of the circle
    assert all(certify([1.0, 1.0 + s * 0.5 * block, 0.5]).decided is False for s in (-1, 1))
    assert certify([1.0, 1.0 + 3 * block, 0.5]).decided
    # the block estimate above the tolerance: only the partner from the sum, not tight (the
    # caller's last resort), with its error up to PAIR_TOL
    fold = certify(mu, rows_=rows * 100)
    assert fold.mode == "trace" and not fold.tight and fold.error == 200 * block
    assert fold.pair == (0, 1) and certify(mu).tight
    assert unchanged(certify(mu, rows_=rows * PAIR_TOL / block))  # 2 block above PAIR_TOL
    # refused
    assert unchanged(certify([1.0, (1.0 + 1e-6) * np.exp(3e-4j), 0.5]))  # the sum complex
    assert unchanged(certify([1.0, 1.0 - 2 * FOLD_PAIR_NEAR, 0.5]))  # no partner near



def test_an_undecided_fold_pair_reads_boundary_with_its_trivial_deviation():
    """A result whose fold pair does not decide the stability makes the branch row's
    stability 'boundary' (not the 'stable'/'unstable' guess), also off a located
    bifurcation; a 'trace' pair reports as trivial_multiplier_error how far its product puts
    the trivial member off 1 (the member itself is reported at 1), an 'own' pair |mu_t - 1|."""
    from dataclasses import replace

    from conductor_cli.engine.branch import stability_of
    from conductor_cli.engine.problem import Observables, OrbitPoint

    undecided = ReducedFloquetResult(multipliers=np.array([1.0, 1.0 - 1e-9, 0.5]),
                                     trivial_index=0, stability_decided=False,
                                     fold_pair="trace", pair_error=2e-7,
                                     trivial_deviation=3e-8)
    assert undecided.stable and undecided.trivial_multiplier_error == 3e-8
    own = replace(undecided, multipliers=np.array([1.0 - 4e-7, 0.99, 0.5]),
                  stability_decided=True, fold_pair="own", trivial_deviation=0.0)
    assert abs(own.trivial_multiplier_error - 4e-7) < 1e-15
    obs = Observables(omega=1.0, period=2 * np.pi, amplitude=1.0, displacement_max=1.0,
                      damper_amplitudes=(0.1,), amplitude_phase=0.0, amplitude_sign=1.0)
    point = OrbitPoint(z=np.zeros(3), omega_s=1.0, floquet=undecided, observables=obs)
    assert stability_of(point) == "boundary"
    assert stability_of(replace(point, floquet=own)) == "stable"
    assert stability_of(replace(point, floquet=own, bifurcation="fold")) == "boundary"


def test_a_problem_whose_plain_split_keeps_failing_takes_the_monodromy_at_once(monkeypatch):
    """Below FLOQUET_CORE_MIN_STATES, after SPLIT_SKIP_AFTER orbits in a row whose plain split
    failed (forced by a zero PLAIN_MAX_CORE) the problem takes the monodromy without trying
    the split, except at every SPLIT_RETRY-th orbit; every result is that monodromy's. A
    split that converges again resets the count."""
    import conductor_cli.engine.problem as problem_module
    import conductor_cli.engine.reduced_floquet as reduced_floquet_module

    problem, orbits = _orbits(8)
    z, ws = orbits[0]
    reduced = PeriodicOrbitProblem(problem.model, SolverSettings(stability="reduced"))
    assert reduced.stability == "reduced"
    assert problem.model.n_states < problem_module.FLOQUET_CORE_MIN_STATES
    tried = []

    def counted(*args, **kwargs):
        result = reduced_floquet(*args, **kwargs)
        tried.append(result.converged)
        return result

    monkeypatch.setattr(problem_module, "reduced_floquet", counted)
    monkeypatch.setattr(reduced_floquet_module, "PLAIN_MAX_CORE", 0)
    mono = reduced.monodromy_floquet(z, ws)
    after, retry = problem_module.SPLIT_SKIP_AFTER, problem_module.SPLIT_RETRY
    orbits_asked = after + 2 * retry + 3
    for _ in range(orbits_asked):
        taken = reduced.floquet(z, ws)
        assert not isinstance(taken, ReducedFloquetResult)
        assert np.allclose(taken.multipliers, mono.multipliers, rtol=1e-13, atol=0)
    assert tried == [False] * (after + 2)  # the first ones, then one per SPLIT_RETRY orbits
    monkeypatch.undo()
    monkeypatch.setattr(problem_module, "reduced_floquet", counted)
    for _ in range(retry):  # the next retry converges: the split is tried at every orbit
        reduced.floquet(z, ws)
    assert tried[after + 2] is True and tried[after + 3:] == [True] * (len(tried) - after - 3)
    assert len(tried) > after + 3


def test_a_core_hint_starts_from_a_nearby_orbits_core_with_the_same_multipliers(monkeypatch):
    """``core_hint`` (the core exponents of an earlier result) makes the first core the one
    the earlier orbit grew to: fewer rounds, the same multipliers (against the monodromy);
    PeriodicOrbitProblem.floquet passes each orbit's core to the next. Forced on the 8-mode
    lock-in orbit: the plain split off (PLAIN_MAX_CORE = 0) and ratio_tol = 1e-4, where its
    core grows from 4 to 8 exponents in two rounds."""
    import conductor_cli.engine.problem as problem_module
    import conductor_cli.engine.reduced_floquet as rf

    problem, orbits = _orbits(8)
    z, ws = orbits[0]
    monkeypatch.setattr(rf, "PLAIN_MAX_CORE", 0)
    rounds: list[int] = []
    split = rf._split

    def logged(lam, M, terms, core, *args, **kwargs):
        rounds.append(int(core.sum()))
        return split(lam, M, terms, core, *args, **kwargs)

    monkeypatch.setattr(rf, "_split", logged)
    cold = reduced_floquet(problem.hb, z, ws, ratio_tol=1e-4)
    cold_rounds, rounds[:] = list(rounds), []
    warm = reduced_floquet(problem.hb, z, ws, ratio_tol=1e-4, core_hint=cold.core_exponents)
    assert cold_rounds == [4, 8] and rounds == [8]
    assert cold.converged and warm.converged and len(warm.core_exponents) == 8
    mono = problem.monodromy_floquet(z, ws).multipliers
    for mu in mono[np.abs(mono) > 0.9]:
        assert np.min(np.abs(cold.multipliers - mu)) < 1e-8
        assert np.min(np.abs(warm.multipliers - mu)) < 1e-8
    # a hint beyond the core's limit is not taken
    lam = np.linalg.eigvals(averaged_jacobian(problem.hb, problem.hb.split(z)[0], ws))
    first = np.zeros(lam.size, dtype=bool)
    first[:2] = True
    assert np.array_equal(rf.hinted_core(lam, first, cold.core_exponents, 4), first)
    assert rf.hinted_core(lam, first, cold.core_exponents, 20).sum() >= 8
    # the problem passes each orbit's core to the next
    monkeypatch.setattr(problem_module, "FLOQUET_CORE_MIN_STATES", 0)
    original = problem_module.reduced_floquet
    monkeypatch.setattr(problem_module, "reduced_floquet",
                        lambda *a, **k: original(*a, **k, ratio_tol=1e-4))
    reduced = PeriodicOrbitProblem(problem.model, SolverSettings(stability="reduced"))
    rounds[:] = []
    first_call = reduced.floquet(z, ws)
    assert rounds == [4, 8]
    rounds[:] = []
    second_call = reduced.floquet(z, ws)
    assert rounds == [8]
    assert np.max(np.abs(np.sort_complex(first_call.multipliers)
                         - np.sort_complex(second_call.multipliers))) < 1e-9


def test_structured_and_reduced_branches_equal_the_dense_monodromy_to_1e_9():
    """Issue 13's check at N = 8: with the located points converged (bifurcation_tol 1e-9,
    finer than the comparison; at the default 1e-6 the dense run's own torus moves by 1.7e-9
    relative when its tolerance is tightened, docs/performance.md section 6), the structured
    solver with the reduced method gives the dense solver and monodromy's branches to 1e-9:
    amplitude, period, omega_s at every point, the Hopf, torus and fold positions; the
    stability column is equal point by point, and so is the stable flag off the boundary
    (at a located torus the pair is on the unit circle to 1e-12, either way)."""
    params = ModelParams(beam_modes=8)
    runs = [compute_families(Case(params, (300.0, 450.0), SolverSettings(
        linear_solver=solver, stability=method, bifurcation_tol=1e-9)))
        for solver, method in (("dense", "monodromy"), ("structured", "auto"))]
    assert len(runs[0]) == len(runs[1]) == 2
    for a, b in zip(*runs, strict=True):
        assert b.discretisation["floquet"].startswith("reduced")
        assert len(a.data) == len(b.data)
        for col in ("amplitude", "period", "omega_s"):
            x, y = a.data[col].to_numpy(), b.data[col].to_numpy()
            # (relative; the Hopf point's zero amplitude against 1e-12)
            assert np.max(np.abs(x - y) / np.maximum(np.abs(x), 1e-12)) < 1e-9, (a.family, col)
        assert list(a.data["stability"]) == list(b.data["stability"])
        off = (a.data["stability"] != "boundary").to_numpy()
        assert list(a.data["stable"][off]) == list(b.data["stable"][off])
        assert [r.type for r in a.bifurcations] == [r.type for r in b.bifurcations]
        assert {r.type for r in a.bifurcations} >= {"hopf", "torus"}
        for ra, rb in zip(a.bifurcations, b.bifurcations, strict=True):
            assert abs(ra.omega_s - rb.omega_s) <= 1e-9 * ra.omega_s, ra.type
