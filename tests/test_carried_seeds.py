"""Starts before a time integration (engine/lock_in.py, engine/families.py): the backbone
guess with the other states in their linear response (``with_linear_response``), and orbits
carried from another mode basis (``LockInSeed``, ``seed_guess``)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from conductor_cli.engine.families import (
    _FamilySearch,
    compute_families,
    orbit_from_time_integration,
)
from conductor_cli.engine.lock_in import (
    BACKBONE_LADDERS,
    LockInSeed,
    lock_in_seed,
    lock_in_starts,
    seed_guess,
    with_linear_response,
)
from conductor_cli.engine.orbit_window import orbit_centred_case_and_seed
from conductor_cli.engine.problem import PeriodicOrbitProblem
from conductor_cli.engine.settings import SolverSettings
from conductor_cli.model.equations import ConductorModel
from conductor_cli.model.params import ModelParams
from conductor_cli.study.envelope import envelope_study
from conductor_cli.study.schema import parse_study

ROOT = Path(__file__).resolve().parent.parent


def _linear_problem():
    """Four beam modes and two dampers, every nonlinearity of the beam rows off (no
    mid-plane stretching, no cubic spring, no self-damping): those rows are linear."""
    from conductor_cli.model.params import Damper

    dampers = [Damper(xi_s=0.05, alpha_1=0.02, alpha_2=0.1, k=3e3, gamma=0.0, c_d=40.0),
               Damper(xi_s=0.9, alpha_1=0.01, alpha_2=0.05, k=5e3, gamma=0.0, c_d=20.0)]
    params = ModelParams(beam_modes=[1, 2, 3, 5], lock_in_mode=3, lambda_=0.0,
                         dampers=dampers)
    return PeriodicOrbitProblem(ConductorModel(params), SolverSettings(harmonics=4))


def test_linear_response_zeroes_the_free_rows_of_a_linear_model():
    """On a model whose beam and damper rows are linear, the states that
    with_linear_response fills satisfy their harmonic-balance rows (the AFT residual, an
    independent evaluation of the same equations) to rounding, at every harmonic, for any
    motion of the fixed states (lock-in mode and wake); the fixed rows are unchanged."""
    problem = _linear_problem()
    model, hb = problem.model, problem.hb
    rng = np.random.default_rng(3)
    C = np.zeros((hb.n_states, hb.K))
    fixed = [model.j, model.d + model.j, model.iq, model.iqd]
    C[fixed, 1:] = rng.normal(size=(4, hb.K - 1))
    omega_s, omega = 1.3 * model.modal_omega[model.j], 1.1 * model.modal_omega[model.j]
    z = with_linear_response(problem, hb.join(C, omega), omega_s)
    assert z is not None
    C2, omega2 = hb.split(z)
    assert omega2 == omega and np.array_equal(C2[fixed], C[fixed])
    R = hb.residual(z, omega_s)[:-1].reshape(hb.n_states, hb.K)
    free = np.setdiff1d(np.arange(hb.n_states), fixed)
    scale = np.abs(omega * C2 @ hb.D.T).max()
    assert np.abs(R[free]).max() <= 1e-12 * scale
    assert np.abs(C2[free]).max() > 1e-3 * np.abs(C[fixed]).max()  # (not a zero response)


def test_seed_round_trip_and_a_fixed_mask():
    """A seed of an orbit guess carries its sine modes, dampers and wake unchanged: in the
    same basis (no residual modes) seed_guess returns the orbit exactly; a seed without the
    lock-in mode gives no guess; a bad array is refused at construction."""
    problem = _linear_problem()
    hb = problem.hb
    rng = np.random.default_rng(5)
    z = hb.join(rng.normal(size=(hb.n_states, hb.K)), 2.0)
    seed = lock_in_seed(problem, z, 1.5)
    assert seed.mode_numbers == (1, 2, 3, 5) and seed.n_dampers == 2
    guess = seed_guess(problem, seed, 1.5)
    assert np.array_equal(guess, z)  # every state is carried: nothing left to fill
    other = replace(seed, mode_numbers=(1, 2, 4, 5))
    assert seed_guess(problem, other, 1.5) is None
    with pytest.raises(ValueError, match="LockInSeed.coefficients"):
        LockInSeed(1.0, 1.0, (3,), 0, np.zeros((3, hb.K)))


def _band_mode_case(x_s: float, j: int):
    """The envelope job of mode j of configs/optimise_envelope_aster570_band.yaml with its
    damper at x_s (m): its orbit-centred case and the probe's seed."""
    data = yaml.safe_load((ROOT / "configs" / "optimise_envelope_aster570_band.yaml")
                          .read_text())
    data.pop("optimise")
    data["conductor"]["dampers"][0]["x_s"] = x_s
    mode_study, modes = envelope_study(parse_study(data, file="band.yaml"))
    case = mode_study.case([m.j for m in modes].index(j))
    return case, *orbit_centred_case_and_seed(case)


@pytest.fixture(scope="module")
def aster_mode_176():
    """Aster 570 band, damper at 1.46518 m (the band optimum), mode 176: its orbit is
    pulled 3.3 mode spacings up, and the window is 176 ... 180."""
    return _band_mode_case(1.46518, 176)


def test_linear_guess_reaches_the_orbit_that_time_integration_finds(aster_mode_176):
    """Aster 570 mode 176 in its window 176 ... 180: no backbone guess with the other modes
    at rest converges to a stable orbit at the coincidence (any of the four ladders); the
    first ladder with them in their linear response does, and that orbit is the one a time
    integration from rest settles on (amplitude to 1e-8, frequency to 1e-10): mode 178
    moves nearly as much as mode 176."""
    _, centred, record, _ = aster_mode_176
    assert record["window"] == [176, 177, 178, 179, 180]
    search = _FamilySearch(centred, None, defer_span=True)
    problem = search.problem
    ws = lock_in_starts(problem.model.params, search.range, search_window=search.window)[0]
    rest = [p for ladder in BACKBONE_LADDERS
            for p, _ in search._backbone_seeds(ws, ladder, form="rest")]
    assert not any(p.floquet.stable for p in rest)
    linear = [p for p, _ in search._backbone_seeds(ws, BACKBONE_LADDERS[0], form="linear")]
    stable = [p for p in linear if p.floquet.stable]
    assert len(stable) == 1
    point, info = orbit_from_time_integration(problem, ws)
    assert point is not None and point.floquet.stable, info
    a, b = stable[0], point
    assert abs(a.observables.amplitude / b.observables.amplitude - 1) < 1e-8
    assert abs(a.z[-1] / b.z[-1] - 1) < 1e-10
    C = problem.hb.split(a.z)[0]
    h1 = np.hypot(C[:5, 1], C[:5, 2])  # first harmonic of modes 176 ... 180
    assert h1[2] > 0.5 * h1[0]


def test_a_widened_window_starts_from_the_first_passs_orbit(aster_mode_176):
    """The job of mode 176: its first window's family is too narrow (the damper attachment
    error), so it is traced once more in a widened window, and that pass starts from the
    first pass's stable orbit (a carried seed) instead of a time integration (the code
    before this start ran one in each pass); the stable orbit it traces at the coincidence
    is the one a time integration in the widened window settles on (amplitude to 1e-8)."""
    case, _, _, _ = aster_mode_176
    families = compute_families(case)
    assert families.status == "complete", families.reasons
    window = families.basis["orbit_window"]
    assert "first_window" in window, window  # the widened pass was kept
    carried = [s for s in families.starts if s.detail.get("seed") == "carried"
               and s.branch is not None]
    assert carried and not [s for s in families.starts if "stages" in s.detail]
    problem = PeriodicOrbitProblem(ConductorModel(families.params), case.settings)
    ws = carried[0].omega_s
    point, info = orbit_from_time_integration(problem, ws)
    assert point is not None and point.floquet.stable, info
    from conductor_cli.engine.families import orbits_at

    amps = [p.observables.amplitude for _, p in orbits_at(problem, families.branches, ws)
            if p.floquet.stable]
    assert any(abs(a / point.observables.amplitude - 1) < 1e-8 for a in amps), amps


def test_node_guess_reaches_the_orbit_that_time_integration_finds():
    """Aster 570 mode 118 with the damper at 0.5 m (window 118 ... 121): its stable orbit
    is modes 118 and 119 at nearly equal amplitude in anti-phase, which leaves the damper
    still. No guess with the other modes at rest or in their linear response reaches a
    stable orbit at the coincidence; the node guess (lock_in.with_node_partner, mode j + 1)
    does, and that orbit is the one a time integration from rest settles on (amplitude to
    1e-8, frequency to 1e-10)."""
    _, centred, record, _ = _band_mode_case(0.5, 118)
    assert record["window"] == [118, 119, 120, 121]
    search = _FamilySearch(centred, None, defer_span=True)
    problem = search.problem
    ws = lock_in_starts(problem.model.params, search.range, search_window=search.window)[0]
    for form in ("rest", "linear"):
        assert not any(p.floquet.stable for p, _ in search._ladder_seeds(ws, form=form))
    node = [p for p, _ in search._ladder_seeds(ws, form="node+1") if p.floquet.stable]
    assert len(node) == 1
    point, info = orbit_from_time_integration(problem, ws)
    assert point is not None and point.floquet.stable, info
    assert abs(node[0].observables.amplitude / point.observables.amplitude - 1) < 1e-8
    assert abs(node[0].z[-1] / point.z[-1] - 1) < 1e-10
    C = problem.hb.split(node[0].z)[0]
    h1 = np.hypot(C[:2, 1], C[:2, 2])  # first harmonic of modes 118, 119
    assert 0.9 < h1[1] / h1[0] < 1.0


def test_node_partner_leaves_a_single_damper_still():
    """with_node_partner on a one-damper model: the pair's motion at the damper,
    S_j w_j + S_c w_c, is zero at every harmonic (to rounding), w_c = -(S_j/S_c) w_j; the
    other free rows are the linear response (their harmonic-balance rows vanish on a linear
    model); no partner outside the basis, none equal to j, none with a node at the damper."""
    from conductor_cli.engine.lock_in import with_node_partner
    from conductor_cli.model.params import Damper

    damper = Damper(xi_s=0.07, alpha_1=0.02, alpha_2=0.1, k=3e3, gamma=0.0, c_d=40.0)
    params = ModelParams(beam_modes=[2, 3, 4, 6], lock_in_mode=3, lambda_=0.0,
                         dampers=[damper])
    problem = PeriodicOrbitProblem(ConductorModel(params), SolverSettings(harmonics=3))
    model, hb = problem.model, problem.hb
    rng = np.random.default_rng(11)
    C = np.zeros((hb.n_states, hb.K))
    fixed = [model.j, model.d + model.j, model.iq, model.iqd]
    C[fixed, 1:] = rng.normal(size=(4, hb.K - 1))
    omega_s = omega = 1.05 * model.modal_omega[model.j]
    z = with_node_partner(problem, hb.join(C, omega), omega_s, 4)
    C2 = hb.split(z)[0]
    at_damper = model.S[0, 1] * C2[1] + model.S[0, 2] * C2[2]  # modes 3 and 4
    assert np.abs(at_damper).max() <= 1e-13 * np.abs(C2[model.j]).max()
    assert np.allclose(C2[2], -model.S[0, 1] / model.S[0, 2] * C2[1], rtol=1e-14, atol=0)
    R = hb.residual(z, omega_s)[:-1].reshape(hb.n_states, hb.K)
    others = [0, 3, model.N, model.d, model.d + 3, model.d + model.N]  # modes 2, 6, damper
    assert np.abs(R[others]).max() <= 1e-12 * np.abs(omega * C2 @ hb.D.T).max()
    assert with_node_partner(problem, hb.join(C, omega), omega_s, 5) is None
    assert with_node_partner(problem, hb.join(C, omega), omega_s, 3) is None
    at_node = PeriodicOrbitProblem(ConductorModel(params.with_values(xi_s=0.5)),
                                   SolverSettings(harmonics=3))  # sin(4 pi / 2) = 0
    assert with_node_partner(at_node, hb.join(C, omega), omega_s, 4) is None
