"""Mode windows centred on the lock-in orbit's frequency (engine/orbit_window.py): the
nearest sine mode against the closed-form frequencies, the window rule, and on the shipped
Aster 570 envelope (mode 82 at about 3 m/s, where the calibrated wake pulls the orbit one
mode spacing above the mode's own frequency) the orbit-centred 3-mode window against a
9-mode window centred on j, which the one-mode window misses by more than 15 %."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from conductor_cli.engine.families import compute_families, lock_in_orbit_frequency
from conductor_cli.engine.lock_in import lock_in_coincidence
from conductor_cli.engine.orbit_window import (
    bare_frequency,
    nearest_sine_mode,
    orbit_centred_case,
    orbit_window,
)
from conductor_cli.model.lock_in_modes import mode_window
from conductor_cli.study.envelope import envelope_study
from conductor_cli.study.schema import load_study

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("s", [0.0, 80.33, 8959.0])
@pytest.mark.parametrize("i", [1, 5, 27, 163])
def test_nearest_sine_mode_is_the_closed_form_frequencys(s, i):
    w = bare_frequency(i, s)
    assert nearest_sine_mode(w, s) == i
    up = bare_frequency(i + 1, s)
    assert nearest_sine_mode(0.49 * w + 0.51 * up, s) == i + 1
    assert nearest_sine_mode(0.51 * w + 0.49 * up, s) == i
    if i == 1:
        assert nearest_sine_mode(0.2 * w, s) == 1


def test_orbit_window_holds_the_lock_in_mode_and_the_centre():
    assert orbit_window(27, 27, 1) == (26, 27, 28)
    assert orbit_window(82, 83, 1) == (82, 83, 84)
    assert orbit_window(163, 166, 2) == (163, 164, 165, 166, 167, 168)
    assert orbit_window(2, 1, 2) == (1, 2, 3)
    assert orbit_window(5, 9, 0) == (5, 6, 7, 8, 9)


@pytest.fixture(scope="module")
def aster_mode_82():
    """The shipped envelope's job of mode 82 (window of 3, residual modes), its omega_s
    range narrowed to 0.3 % around the lock-in coincidence."""
    study = load_study(ROOT / "configs" / "aster570_350m_envelope.yaml")
    study = replace(study, envelope=replace(study.envelope, mode_window=3))
    mode_study, modes = envelope_study(study)
    index = [m.j for m in modes].index(82)
    case = mode_study.case(index)
    assert case.orbit_window
    star = lock_in_coincidence(case.params.with_values(beam_modes=[82]))
    return replace(case, omega_s_range=(0.9985 * star, 1.0015 * star))


def _peak(families):
    """The largest antinode amplitude max |w(xi, t)| of the stable orbits."""
    amps = [p.observables.displacement_max for b in families for p in b.points
            if p.floquet is not None and p.floquet.stable]
    return max(amps)


def test_orbit_window_of_aster_mode_82_matches_a_wide_window(aster_mode_82):
    case = aster_mode_82
    centred, record = orbit_centred_case(case)
    probe = replace(case, params=case.params.with_values(beam_modes=[82]), orbit_window=False)
    omega_o = lock_in_orbit_frequency(probe)
    assert record["orbit_omega"] == omega_o
    # the orbit sits about one spacing above mode 82's own frequency: centre 83
    assert record["centre"] == nearest_sine_mode(omega_o, case.params.s) == 83
    assert 0.8 < record["pull_spacings"] < 1.3
    assert centred.params.mode_numbers == (82, 83, 84)
    assert centred.params.residual_reference_mode == 83
    ours = compute_families(case)
    assert ours.params.mode_numbers == (82, 83, 84)
    assert ours.basis["orbit_window"]["window"] == [82, 83, 84]
    assert ours.basis["damper_attachment_error"] < 0.01
    omegas = [p.observables.omega for b in ours for p in b.points
              if p.floquet is not None and p.floquet.stable]
    assert ours.basis["stable_omega_band"] == [min(omegas), max(omegas)]
    wide = compute_families(replace(case, params=case.params.with_values(
        beam_modes=mode_window(82, 9)), orbit_window=False))
    one = compute_families(replace(case, params=case.params.with_values(beam_modes=[82]),
                                   orbit_window=False))
    assert abs(_peak(ours) / _peak(wide) - 1) < 0.01
    print("peaks: orbit window", _peak(ours), "wide", _peak(wide), "one mode", _peak(one))
    assert _peak(one) / _peak(wide) < 0.85  # what the centring fixes


def test_residual_reference_mode_is_a_model_key_of_the_basis():
    from conductor_cli.model.params import ModelParams, ParameterError

    p = ModelParams(beam_modes=(82, 83, 84), lock_in_mode=82, residual_modes=True,
                    residual_reference_mode=83)
    assert ModelParams.from_dict(p.to_dict()) == p
    assert "residual_reference_mode" not in ModelParams().to_dict()  # hashes unchanged
    with pytest.raises(ParameterError, match="residual_reference_mode"):
        ModelParams(beam_modes=(82, 83, 84), lock_in_mode=82, residual_reference_mode=85)


def test_a_family_wider_than_its_window_is_traced_once_more_over_its_band():
    """widened_case: above the attachment-error threshold, the window spans the stable
    orbits' frequencies (nearest modes, plus h each side, j kept), the residual modes
    referred to the band's middle; nothing when the error is small or the window would not
    grow; at most MAX_WINDOW modes."""
    from types import SimpleNamespace as NS

    from conductor_cli.engine.case import Case
    from conductor_cli.engine.orbit_window import MAX_WINDOW, widened_case
    from conductor_cli.model.params import ModelParams

    s = 8959.0
    params = ModelParams(beam_modes=(105, 106, 107, 108), lock_in_mode=105, s=s,
                         residual_modes=True, residual_reference_mode=107)
    case = Case(params=params, omega_s_range=(4.0e6, 4.4e6))
    record = {"requested_window": [104, 105, 106], "centre": 107, "window": [105, 106, 107, 108]}

    def run(error, modes):
        omegas = [bare_frequency(i, s) * 1.001 for i in modes]  # the stable orbits' band
        basis = {"damper_attachment_error": error,
                 "stable_omega_band": [min(omegas), max(omegas)]}
        return widened_case(case, NS(basis=basis), record, 0.05)

    assert run(0.01, [106, 111]) is None  # good enough
    wider, rec = run(2.2, [106, 111])
    assert wider.params.mode_numbers == tuple(range(105, 113))
    assert wider.params.residual_reference_mode == nearest_sine_mode(
        0.5 * (bare_frequency(106, s) + bare_frequency(111, s)) * 1.001, s)
    assert rec["first_window"] == [105, 106, 107, 108] and rec["first_attachment_error"] == 2.2
    assert run(2.2, [106, 107]) is None  # the window would not grow
    wide, _ = run(2.2, [100, 140])
    assert len(wide.params.mode_numbers) == MAX_WINDOW and 105 in wide.params.mode_numbers


def test_without_a_stable_backbone_orbit_the_window_stays_around_j(aster_mode_82):
    """With no wake forcing (F = 0) there is no backbone seed: lock_in_orbit_frequency is None
    and orbit_centred_case keeps the window around j, saying why in its record."""
    case = replace(aster_mode_82, params=aster_mode_82.params.with_values(F=0.0))
    probe = replace(case, params=case.params.with_values(beam_modes=[82]), orbit_window=False)
    assert lock_in_orbit_frequency(probe) is None
    kept, record = orbit_centred_case(case)
    assert kept.params.mode_numbers == case.params.mode_numbers == (81, 82, 83)
    assert not kept.orbit_window
    assert record["centre"] is None and record["orbit_omega"] is None
    assert "kept around the lock-in mode" in record["reason"]
