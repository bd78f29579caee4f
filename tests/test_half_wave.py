"""The half-wave split (engine/half_wave.py): the vector field is odd, the parity blocks solve
the dense systems, the half-period monodromy squares to the whole one, whole branches agree
with the unsplit ones, and asymmetric orbits take the dense systems."""

from __future__ import annotations

import numpy as np
import pytest

from conductor_cli.engine import half_wave
from conductor_cli.engine.branch_switching import DoubledBalance
from conductor_cli.engine.case import Case
from conductor_cli.engine.families import compute_families
from conductor_cli.engine.half_wave import (
    SYMMETRY_TOL,
    HalfWaveJacobian,
    dense_positions,
    is_half_wave_symmetric,
    parity_columns,
    splits,
    symmetric_part,
)
from conductor_cli.engine.problem import DenseLU, PeriodicOrbitProblem
from conductor_cli.engine.settings import SolverSettings
from conductor_cli.model.equations import ConductorModel
from conductor_cli.model.params import ModelParams

RANGE = (300.0, 450.0)


@pytest.fixture(scope="module")
def both_ways():
    """The default families with the split (the default) and without it."""
    params = ModelParams()
    split = compute_families(Case(params, RANGE))
    whole = compute_families(Case(params, RANGE, settings=SolverSettings(half_wave=False)))
    return params, {b.family: b for b in split}, {b.family: b for b in whole}


def _points(branch, count=6):
    pts = [p for p in branch.points if p.regular and p.observables.amplitude > 0]
    return [pts[i] for i in np.unique(np.linspace(0, len(pts) - 1, count).round().astype(int))]


def _models():
    base = ModelParams()
    yield base
    yield base.with_values(beam_modes=3, self_damping={"coefficient": 0.02, "exponent_y": 2.4,
                                                       "exponent_f": 4.0})


def test_the_vector_field_is_odd_and_its_jacobian_even():
    """f(-x) = -f(x) and Df(-x) = Df(x) (the premise of the split), with the cubic spring,
    the stretching, the wake and a self-damping law."""
    rng = np.random.default_rng(3)
    for params in _models():
        model = ConductorModel(params)
        X = rng.standard_normal((model.n_states, 7))
        assert np.array_equal(model.rhs(-X, 390.0), -model.rhs(X, 390.0))
        np.testing.assert_allclose(model.jacobian(-X, 390.0), model.jacobian(X, 390.0),
                                   rtol=1e-14, atol=0.0)


@pytest.mark.xdist_group("test_half_wave")
def test_parity_blocks_solve_the_dense_systems(both_ways):
    """At orbits of the default lock-in family: the same residual (bit for bit), the dense
    matrix back from the blocks exactly, the solves of the fixed-omega_s and the bordered
    systems backward stable on the dense matrices (the blocks left out are rounding; the
    forward difference is that times the condition, about 1e8 here) and the same
    determinant signs."""
    params, split, _ = both_ways
    problem = PeriodicOrbitProblem(ConductorModel(params), omega_ref=356.0)
    hb, dense, halves = problem.hb, DenseLU(), DenseLU(half_wave=True)
    rng = np.random.default_rng(7)
    for p in _points(split["lock-in"]):
        assert is_half_wave_symmetric(hb, p.z)
        F, A = dense.jacobian(hb, p.z, p.omega_s)
        Fh, Ah = halves.jacobian(hb, p.z, p.omega_s)
        assert isinstance(Ah, HalfWaveJacobian) and np.array_equal(F, Fh)
        assert np.array_equal(Ah.toarray(), A)
        row = (problem.weights**2 * p.tangent)[None, :]
        for M, Mh in ((dense.without_parameter(A), halves.without_parameter(Ah)),
                      (dense.bordered(A, row), halves.bordered(Ah, row))):
            assert isinstance(Mh, HalfWaveJacobian) and Mh.shape == M.shape
            rhs = rng.standard_normal(M.shape[0])
            f, fh = dense.factor(M), halves.factor(Mh)
            for x in (f.solve(rhs), fh.solve(rhs)):  # both backward stable on the dense M
                scale = np.linalg.norm(M, 1) * np.linalg.norm(x, 1) + np.linalg.norm(rhs, 1)
                assert np.linalg.norm(M @ x - rhs, 1) <= 1e-14 * scale
            assert f.det_sign == fh.det_sign


@pytest.mark.xdist_group("test_half_wave")
def test_half_period_monodromy_squares_to_the_whole_one(both_ways):
    """Phi(T/2)^2 against the whole period's Magnus product of the same steps: 1e-12 of the
    matrix, multipliers within 1e-10."""
    params, split, _ = both_ways
    model = ConductorModel(params)
    halves = PeriodicOrbitProblem(model, omega_ref=356.0)
    whole = PeriodicOrbitProblem(model, SolverSettings(half_wave=False), omega_ref=356.0)
    for p in _points(split["lock-in"], 4):
        M, Mh = whole.monodromy(p.z, p.omega_s), halves.monodromy(p.z, p.omega_s)
        assert np.linalg.norm(M - Mh) <= 1e-12 * np.linalg.norm(M)
        mu = np.sort_complex(np.linalg.eigvals(M))
        assert np.max(np.abs(mu - np.sort_complex(np.linalg.eigvals(Mh)))) <= 1e-10


@pytest.mark.xdist_group("test_half_wave")
def test_branches_with_and_without_the_split_agree(both_ways):
    """Both default families: the same points (omega_s and amplitude within 1e-9 relative),
    the same located bifurcations and stability flags, the same statuses."""
    _, split, whole = both_ways
    _assert_same_branches(split, whole, located_within_brackets=False)


def _assert_same_branches(split: dict, whole: dict, located_within_brackets: bool) -> None:
    """The same families, statuses, point counts, events and stability flags; omega_s and
    amplitude within 1e-9 relative, or at a located point (one with a bracket) with
    ``located_within_brackets`` within the wider of the two brackets (1e-9 at least) and
    5e-8 in amplitude (measured: 1.1e-8 at the 8-mode wake family's torus point, the two
    ends of its bracket, 1.6e-9 of omega_s apart)."""
    assert sorted(split) == sorted(whole)
    for family, b in split.items():
        w = whole[family]
        assert b.status == w.status and len(b.points) == len(w.points)
        for p, q in zip(b.points, w.points, strict=True):
            assert p.bifurcation == q.bifurcation and p.special == q.special
            amp = q.observables.amplitude
            brackets = [x for x in (p.omega_s_bracket, q.omega_s_bracket) if x is not None]
            if located_within_brackets and brackets:
                width = max(abs(x[1] - x[0]) for x in brackets)
                assert abs(p.omega_s - q.omega_s) <= max(width, 1e-9 * abs(q.omega_s))
                assert abs(p.observables.amplitude - amp) <= 5e-8 * max(amp, 1e-12)
            else:
                assert abs(p.omega_s - q.omega_s) <= 1e-9 * abs(q.omega_s)
                assert abs(p.observables.amplitude - amp) <= 1e-9 * max(amp, 1e-12)
            if p.floquet is not None and not p.bifurcation:
                assert p.floquet.stable == q.floquet.stable


def test_asymmetric_orbits_take_the_dense_systems(both_ways):
    """An orbit with an even harmonic (1e-6 of it) is not symmetric: the dense Jacobian, a
    bordered row that breaks the symmetry gives the dense bordered matrix, and the period-2
    balance (phase on b_2) never splits."""
    params, split, _ = both_ways
    problem = PeriodicOrbitProblem(ConductorModel(params), omega_ref=356.0)
    hb, halves = problem.hb, DenseLU(half_wave=True)
    p = _points(split["lock-in"], 1)[0]
    _, even = parity_columns(hb.harmonics)
    z = p.z.copy()
    C = z[:-1].reshape(hb.n_states, hb.K)
    C[0, even[1]] = 1e-6 * np.max(np.abs(C))
    assert not is_half_wave_symmetric(hb, z)
    # the threshold: SYMMETRY_TOL of the orbit, velocity rows divided by omega
    S = p.z[:-1].reshape(hb.n_states, hb.K).copy()
    S[hb.model.d:] /= p.z[-1]
    size = np.linalg.norm(S)
    for factor, symmetric in ((0.5, True), (2.0, False)):
        z = p.z.copy()
        z[even[1]] = factor * SYMMETRY_TOL * size  # (state 0 is a position)
        assert is_half_wave_symmetric(hb, z) == symmetric
        z = p.z.copy()
        z[hb.model.d * hb.K + even[1]] = factor * SYMMETRY_TOL * size * p.z[-1]  # a velocity
        assert is_half_wave_symmetric(hb, z) == symmetric
    assert isinstance(halves.jacobian(hb, z, p.omega_s)[1], np.ndarray)
    _, Ah = halves.jacobian(hb, p.z, p.omega_s)
    row = np.ones(Ah.shape[1])
    B = halves.bordered(Ah, row[None, :])
    assert isinstance(B, np.ndarray)
    assert np.array_equal(B, np.vstack([hb.residual_and_jacobian(p.z, p.omega_s)[1], row]))
    doubled = DoubledBalance(hb.model, 2 * hb.harmonics, 8 * hb.harmonics + 4)
    assert splits(hb) and not splits(doubled)


@pytest.mark.xdist_group("test_half_wave")
def test_newton_stays_in_the_symmetric_subspace(both_ways, monkeypatch):
    """From a perturbed orbit with even coefficients of 0.1 SYMMETRY_TOL of it: the
    fixed-omega_s Newton with the split starts from its symmetric part and ends exactly
    symmetric (every even coefficient 0.0), never forming the even block, at the orbit the
    unsplit Newton reaches (1e-12 of the orbit); the solve in the subspace is the whole
    solve where the right-hand side's even part is zero, and the determinant's sign forms
    the even block once (the positive control of the count) and is the dense one's."""
    params, split, _ = both_ways
    model = ConductorModel(params)
    halves = PeriodicOrbitProblem(model, omega_ref=356.0)
    whole = PeriodicOrbitProblem(model, SolverSettings(half_wave=False), omega_ref=356.0)
    hb = halves.hb
    odd_pos, even_pos = dense_positions(hb)
    rng = np.random.default_rng(11)
    formed = []
    real_block = half_wave._EvenBlock

    class Counting(real_block):
        @property
        def matrix(self):
            formed.append(1)
            return real_block.matrix.__get__(self)

    monkeypatch.setattr(half_wave, "_EvenBlock", Counting)
    for p in _points(split["lock-in"], 6)[1:4]:  # (the first: a Hopf point's tiny orbit)
        z0 = p.z * (1.0 + 1e-4 * rng.standard_normal(p.z.size))
        S = p.z[:-1].reshape(hb.n_states, hb.K).copy()
        S[model.d:] /= p.z[-1]  # (the size SYMMETRY_TOL is measured against)
        positions = even_pos[even_pos < model.d * hb.K]
        z0[positions] = 0.1 * SYMMETRY_TOL * np.linalg.norm(S) / np.sqrt(positions.size)
        assert is_half_wave_symmetric(hb, z0) and np.any(z0[even_pos] != 0.0)
        formed.clear()
        z, ok, _ = halves.correct_fixed(z0, p.omega_s)
        assert ok and not formed
        assert np.all(z[even_pos] == 0.0)
        zw, okw, _ = whole.correct_fixed(z0, p.omega_s)
        assert okw and np.linalg.norm(z - zw) <= 1e-12 * np.linalg.norm(zw)
        # the subspace solve against the whole one, and the lazily formed sign
        _, Ah = DenseLU(half_wave=True).jacobian(hb, z, p.omega_s)
        fh = DenseLU(half_wave=True).factor(Ah.without_parameter())
        rhs = rng.standard_normal(hb.n_unknowns)
        rhs[even_pos] = 0.0
        x_sym = fh.solve_symmetric(rhs)
        assert not formed
        x_all = fh.solve(rhs)
        assert formed == [1]
        assert np.all(x_sym[even_pos] == 0.0) and np.array_equal(x_sym, x_all)
        dense = DenseLU().factor(hb.residual_and_jacobian(z, p.omega_s)[1][:, :-1])
        assert fh.det_sign == dense.det_sign and formed == [1]


def test_a_singular_even_block_fails_the_step(both_ways, monkeypatch):
    """Where the even block is numerically singular (its factors None), the determinant's
    sign is 0 and an arclength step or a tangent that needs it fails (as a singular
    factorisation did before the split), while a fixed-omega_s Newton, which never forms
    it, converges."""
    params, split, _ = both_ways
    problem = PeriodicOrbitProblem(ConductorModel(params), omega_ref=356.0)
    p = _points(split["lock-in"], 6)[2]
    monkeypatch.setattr(half_wave._EvenBlock, "factors", property(lambda self: None))
    _, A = problem.residual_and_jacobian(p.z, p.omega_s)
    f = problem.linear_solver.factor(problem.linear_solver.without_parameter(A))
    assert f.det_sign == 0.0 and f.solve(np.ones(problem.hb.n_unknowns)) is None
    assert problem.correct_fixed(p.z, p.omega_s)[1]
    res = problem.correct_arclength(p.u, p.tangent)
    assert not res.converged
    with pytest.raises(np.linalg.LinAlgError):
        problem.tangent(p.u, p.tangent)


def test_symmetric_part_zeroes_the_even_coefficients_only():
    """symmetric_part: a copy with the even-harmonic coefficients (mean included) 0, the odd
    ones and omega unchanged."""
    problem = PeriodicOrbitProblem(ConductorModel(ModelParams()), omega_ref=356.0)
    hb = problem.hb
    odd_pos, even_pos = dense_positions(hb)
    z = np.arange(1.0, hb.n_unknowns + 1.0)
    s = symmetric_part(hb, z)
    assert s is not z and np.all(s[even_pos] == 0.0)
    keep = np.setdiff1d(np.arange(z.size), even_pos)
    assert np.array_equal(s[keep], z[keep]) and s[-1] == z[-1]
    assert np.array_equal(z, np.arange(1.0, hb.n_unknowns + 1.0))  # (the input untouched)


@pytest.fixture(scope="module")
def structured_orbits():
    """Lock-in orbits of an 8-mode model (the structured solver's size) and its problem."""
    params = ModelParams().with_values(beam_modes=8)
    settings = SolverSettings(linear_solver="structured")
    fams = compute_families(Case(params, RANGE, settings=settings))
    branch = next(b for b in fams if b.family == "lock-in")
    problem = PeriodicOrbitProblem(ConductorModel(params), settings, omega_ref=356.0)
    return problem, _points(branch, 4), fams, params


@pytest.mark.xdist_group("test_half_wave")
def test_structured_parity_blocks_are_the_dense_ones(structured_orbits):
    """The structured solver's split (structured_half_wave_jacobian): each parity's structured
    system is the dense parity block (1e-13 of it, through dense_matrix), the solves of the
    fixed-omega_s and bordered systems equal the dense blocks' to 1e-12, with the same
    determinant signs; a bordering row that breaks the symmetry gives the whole structured
    system."""
    from conductor_cli.engine.linear_solver import StructuredSchur, dense_matrix

    problem, points, _, _ = structured_orbits
    hb = problem.hb
    assert isinstance(problem.linear_solver, StructuredSchur) and problem.linear_solver.half_wave
    ss, dl = StructuredSchur(half_wave=True), DenseLU(half_wave=True)
    rng = np.random.default_rng(5)
    for p in points:
        Fs, As = ss.jacobian(hb, p.z, p.omega_s)
        Fd, Ad = dl.jacobian(hb, p.z, p.omega_s)
        assert isinstance(As, HalfWaveJacobian) and np.array_equal(Fs, Fd)
        for s_block, d_block in ((As.odd, Ad.odd), (As.even, Ad.even)):
            D = dense_matrix(s_block)
            assert D.shape == d_block.shape
            assert np.max(np.abs(D - d_block)) <= 1e-13 * np.max(np.abs(d_block))
        row = (problem.weights**2 * p.tangent)[None, :]
        for Ms, Md in ((ss.without_parameter(As), dl.without_parameter(Ad)),
                       (ss.bordered(As, row), dl.bordered(Ad, row))):
            fs, fd = ss.factor(Ms), dl.factor(Md)
            M = Md.toarray()
            rhs = rng.standard_normal(M.shape[0])
            symmetric = rhs.copy()
            symmetric[dense_positions(hb)[1]] = 0.0
            for x, b in ((fs.solve(rhs), rhs), (fs.solve_symmetric(symmetric), symmetric)):
                scale = np.linalg.norm(M, 1) * np.linalg.norm(x, 1) + np.linalg.norm(b, 1)
                assert np.linalg.norm(M @ x - b, 1) <= 1e-13 * scale  # backward stable
            assert fs.det_sign == fd.det_sign
        whole = ss.bordered(As, np.ones(As.shape[1])[None, :])
        assert not isinstance(whole, HalfWaveJacobian)
        assert whole.shape == (hb.n_unknowns + 1, hb.n_unknowns + 1)


@pytest.mark.xdist_group("test_half_wave")
def test_structured_branches_with_and_without_the_split_agree(structured_orbits):
    """The 8-mode families by the structured solver, split and whole: the same points
    (regular ones within 1e-9, located ones within their brackets), located events and
    stability flags."""
    _, _, split, params = structured_orbits
    whole = compute_families(Case(params, RANGE, settings=SolverSettings(
        linear_solver="structured", half_wave=False)))
    _assert_same_branches({x.family: x for x in split}, {x.family: x for x in whole},
                          located_within_brackets=True)


def _split_models():
    """Models whose rows the split must place: the lock-in mode not the first, two dampers
    (one with an in-span mass and a cubic spring), self-damping, a window basis."""
    from conductor_cli.model.params import Damper

    sd = {"coefficient": 0.02, "exponent_y": 2.4, "exponent_f": 4.0}
    yield ModelParams().with_values(beam_modes=7)
    yield ModelParams(dampers=(Damper(), Damper(xi_s=0.9, alpha_1=0.01, gamma=2.0))
                      ).with_values(beam_modes=6, lock_in_mode=3, self_damping=sd)
    yield ModelParams().with_values(beam_modes=(1, 3, 4, 6, 7, 9), lock_in_mode=4,
                                    self_damping=sd)


@pytest.mark.parametrize("harmonics, samples", [(5, 24), (4, 20), (6, 28)])
def test_parity_blocks_of_both_solvers_are_the_whole_jacobians(harmonics, samples):
    """At random symmetric orbits of three models: the whole dense Jacobian has no
    off-parity entries (1e-14 of it), and the dense and the structured parity blocks are its
    parity rows and columns (1e-14); each solver's bordered system (a symmetric row) solves
    backward stably on [A; row] with sign(det [A; row]), in the subspace too; a bordering row
    that breaks the symmetry gives the whole bordered system (structured: the same matrix);
    a fixed-omega_s system bordered keeps its columns."""
    from conductor_cli.engine.harmonic_balance import HarmonicBalance
    from conductor_cli.engine.linear_solver import StructuredSchur, dense_matrix

    rng = np.random.default_rng(harmonics)
    for params in _split_models():
        hb = HarmonicBalance(ConductorModel(params), harmonics, samples)
        odd_pos, even_pos = dense_positions(hb)
        z = np.zeros(hb.n_unknowns)
        z[odd_pos[:-2]] = 0.05 * rng.standard_normal(odd_pos.size - 2)
        z[-1] = 2.3
        assert is_half_wave_symmetric(hb, z)
        _, A = hb.residual_and_jacobian(z, 390.0)
        scale = np.max(np.abs(A))
        rows = odd_pos[:-1]  # (the coefficients' equations and the phase row)
        assert np.max(np.abs(A[np.ix_(rows, even_pos)])) <= 1e-14 * scale
        assert np.max(np.abs(A[np.ix_(even_pos, odd_pos)])) <= 1e-14 * scale
        row = np.zeros(A.shape[1])
        row[odd_pos] = rng.standard_normal(odd_pos.size)
        whole = np.vstack([A, row])
        for solver in (DenseLU(half_wave=True), StructuredSchur(half_wave=True)):
            _, J = solver.jacobian(hb, z, 390.0)
            blocks = [J.odd, J.even]
            if isinstance(solver, StructuredSchur):
                blocks = [dense_matrix(b) for b in blocks]
            assert np.max(np.abs(blocks[0] - A[np.ix_(rows, odd_pos)])) <= 1e-14 * scale
            assert np.max(np.abs(blocks[1] - A[np.ix_(even_pos, even_pos)])) <= 1e-14 * scale
            f = solver.factor(solver.bordered(J, row[None, :]))
            rhs = rng.standard_normal(whole.shape[0])
            symmetric = rhs.copy()
            symmetric[even_pos] = 0.0
            for x, b in ((f.solve(rhs), rhs), (f.solve_symmetric(symmetric), symmetric)):
                bound = np.linalg.norm(whole, 1) * np.linalg.norm(x, 1) + np.linalg.norm(b, 1)
                assert np.linalg.norm(whole @ x - b, 1) <= 1e-14 * bound
            assert f.det_sign == np.linalg.slogdet(whole)[0]
            breaking = row + 0.3 * np.isin(np.arange(row.size), even_pos)
            B = solver.bordered(J, breaking[None, :])
            assert not isinstance(B, HalfWaveJacobian)
            dense_B = B if isinstance(B, np.ndarray) else dense_matrix(B)
            assert np.max(np.abs(dense_B - np.vstack([A, breaking]))) <= 1e-14 * scale
            fixed = J.without_parameter().bordered(row[:-1])
            assert fixed.shape == (hb.n_unknowns + 1, hb.n_unknowns)
            assert np.array_equal(fixed.toarray(), np.vstack([A[:, :-1], row[:-1]]))


@pytest.mark.xdist_group("test_half_wave")
def test_reduced_method_keeps_the_even_harmonics_only(both_ways):
    """At symmetric orbits the Jacobian has period T/2: its odd harmonics in the eigenbasis
    are rounding (1e-13 of the even ones), the reduced method with ``half_wave`` forms only
    k = 2, 4, ..., 2H, and its multipliers equal those from every harmonic (1e-12, matched
    nearest to nearest), with the same stability and method."""
    import numpy.linalg as la

    from conductor_cli.engine.floquet_perturbation import eigenbasis_harmonics
    from conductor_cli.engine.hill_floquet import averaged_jacobian
    from conductor_cli.engine.reduced_floquet import reduced_floquet

    params = ModelParams().with_values(beam_modes=8)
    problem = PeriodicOrbitProblem(ConductorModel(params), omega_ref=356.0)
    hb = problem.hb
    fams = compute_families(Case(params, RANGE))
    points = [p for b in fams for p in _points(b, 4)]
    for p in points:
        assert is_half_wave_symmetric(hb, p.z)
        C, _ = hb.split(p.z)
        _, V = la.eig(averaged_jacobian(hb, C, p.omega_s))
        every = eigenbasis_harmonics(hb, C, p.omega_s, V, la.inv(V))
        even = eigenbasis_harmonics(hb, C, p.omega_s, V, la.inv(V), even_only=True)
        assert list(even.harmonic_numbers) == list(range(2, 2 * hb.harmonics + 1, 2))
        pos, _ = every.matrices()
        odd_size = np.max(np.abs(pos[0::2]))
        assert odd_size <= 1e-13 * np.max(np.abs(pos[1::2]))
        assert np.array_equal(even.matrices()[0], pos[1::2])
        a = reduced_floquet(hb, p.z, p.omega_s)
        b = reduced_floquet(hb, p.z, p.omega_s, half_wave=True)
        nearest = np.array([b.multipliers[np.argmin(np.abs(b.multipliers - m))]
                            for m in a.multipliers])
        assert np.max(np.abs(nearest - a.multipliers)) <= 1e-12
        assert (a.converged, a.split, a.stable) == (b.converged, b.split, b.stable)
