"""The energy balance (conductor_cli/model/ebm.py), the catalogue and the `ebm` command.

Independent checks: the closed-form bare-span balance of power-law wind against power-law
damping; the damper power from Re(Z) against the dashpot's own dissipation 1/2 C_d w^2 |R|^2;
the rigid-damper impedance; the dispersion relation; damper superposition.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from conductor_cli.cli import app
from conductor_cli.model.catalogue import catalogue, lookup
from conductor_cli.model.ebm import (
    EbmDamper,
    EbmSpan,
    EbmStatus,
    _transfer,
    damper_impedance,
    damper_power,
    damper_stroke,
    solve_ebm,
    wavenumber,
)
from conductor_cli.model.params import ParameterError
from conductor_cli.model.physical import parse_conductor
from conductor_cli.model.self_damping import DampingConductor, SelfDampingLaw, self_damping_law
from conductor_cli.model.wind_power import WIND_POWER_LAWS, WindPowerLaw

cli = CliRunner()
SPAN = EbmSpan(L=350.0, T=37060.0, m=1.571, EI=28.28, D=0.03105)
ASTER = DampingConductor(D=0.03105, m=1.571, rts=185300.0, EI_max=2155.0,
                         limit_curvature_ratio=0.140652249164)
DAMPER = EbmDamper(x_d=1.0, M_c=0.9, M_d=1.8, K=5.0e4, C_d=100.0)


def _power_wind(a: float, b: int) -> WindPowerLaw:
    """p = a x**b as a polynomial, 'fitted' everywhere (a test law)."""
    return WindPowerLaw("pw", "test", (0.0,) * b + (a,), (0.0, 10.0), "test")


@pytest.mark.parametrize("b", [1, 2])
@pytest.mark.parametrize("name", ["kraus", "pdm", "tompkins"])
def test_bare_span_matches_the_closed_form(name, b):
    """a f^3 D^(4-b) y^b = k y^l f^m / T^n  =>  y = (a f^3 D^(4-b) T^n / (k f^m))^(1/(l-b))."""
    law = self_damping_law(name, ASTER)
    wind = _power_wind(15.0, b)
    f = np.array([18.0, 24.0, 30.0])
    res = solve_ebm(f, SPAN, wind, law, y_over_d_search_max=10.0)
    D, T = SPAN.D, SPAN.T
    expected = (15.0 * f**3 * D ** (4 - b) * T**law.n / (law.k * f**law.m)) ** (
        1.0 / (law.l - b))
    np.testing.assert_allclose(res.y_max, expected, rtol=1e-9)
    np.testing.assert_allclose(res.wind_power, res.self_damping_power, rtol=1e-9)
    assert res.status == (EbmStatus.OK,) * 3
    np.testing.assert_allclose(res.wind_speed, f * D / 0.185)


def test_dispersion_relation_and_string_limit():
    f = np.array([2.0, 10.0, 40.0])
    kappa = wavenumber(f, SPAN)
    omega = 2 * math.pi * f
    np.testing.assert_allclose(SPAN.EI * kappa**4 + SPAN.T * kappa**2, SPAN.m * omega**2,
                               rtol=1e-12)
    string = EbmSpan(L=350.0, T=37060.0, m=1.571, EI=1e-9, D=0.03105)
    np.testing.assert_allclose(wavenumber(f, string), omega * math.sqrt(SPAN.m / SPAN.T),
                               rtol=1e-9)


@pytest.mark.parametrize("K3", [0.0, 2.0e9])
def test_damper_power_equals_the_dashpot_dissipation(K3):
    d = EbmDamper(x_d=1.0, M_c=0.9, M_d=1.8, K=5.0e4, C_d=100.0, K3=K3)
    for f in (5.0, 14.0, 30.0):
        omega = 2 * math.pi * f
        w = 0.004
        stroke = damper_stroke(omega, d, w) if K3 else None
        r = w * abs(_transfer(omega, d, d.K + (0.75 * K3 * stroke**2 if K3 else 0.0)))
        if K3:
            assert r == pytest.approx(stroke, rel=1e-10)  # the equivalent-linear fixed point
        p_z = 0.5 * damper_impedance(omega, d, stroke).real * (omega * w) ** 2
        assert p_z == pytest.approx(0.5 * d.C_d * omega**2 * r**2, rel=1e-10)
        assert p_z > 0


def test_rigid_damper_is_a_mass():
    d = EbmDamper(x_d=1.0, M_c=0.9, M_d=1.8, K=1.0e13, C_d=0.0)
    omega = 2 * math.pi * 10.0
    z = damper_impedance(omega, d)
    assert z.real == pytest.approx(0.0, abs=1e-12)
    assert z.imag == pytest.approx(omega * (d.M_c + d.M_d), rel=1e-6)


def test_damper_power_uses_the_standing_wave_factor():
    f = 12.0
    lam = 2 * math.pi / float(wavenumber(f, SPAN))
    at_node = EbmDamper(x_d=lam, M_c=0.9, M_d=1.8, K=5.0e4, C_d=100.0)
    at_loop = EbmDamper(x_d=lam / 4, M_c=0.9, M_d=1.8, K=5.0e4, C_d=100.0)
    assert damper_power(0.01, f, SPAN, at_node) == pytest.approx(0.0, abs=1e-20)
    omega = 2 * math.pi * f
    expected = 0.5 * damper_impedance(omega, at_loop).real * (omega * 0.01) ** 2
    assert damper_power(0.01, f, SPAN, at_loop) == pytest.approx(expected, rel=1e-12)


def test_two_dampers_add_like_one_of_double_size():
    law = self_damping_law("foti_martinelli", ASTER)
    wind = WIND_POWER_LAWS["cigre"]
    f = np.array([6.0, 12.0, 20.0])
    double = EbmDamper(x_d=1.0, M_c=1.8, M_d=3.6, K=1.0e5, C_d=200.0)
    two = solve_ebm(f, SPAN, wind, law, dampers=(DAMPER, DAMPER))
    one = solve_ebm(f, SPAN, wind, law, dampers=(double,))
    np.testing.assert_allclose(two.y_max, one.y_max, rtol=1e-9)
    bare = solve_ebm(f, SPAN, wind, law)
    assert np.all(two.y_max < bare.y_max)
    np.testing.assert_allclose(two.wind_power, two.self_damping_power + two.damper_power,
                               rtol=1e-8)


def test_statuses_outside_range_and_no_balance():
    law = self_damping_law("foti_martinelli", ASTER)
    res = solve_ebm([5.958, 29.79], SPAN, WIND_POWER_LAWS["cigre"], law)
    # bare Aster 570 at 1 m/s: y/D = 0.99, beyond the cubic's maximum (0.68): flagged
    assert res.status == (EbmStatus.OUTSIDE_LAW_RANGE, EbmStatus.OK)
    assert res.y_over_d[0] > 0.68 > res.y_over_d[1]
    weak = SelfDampingLaw("weak", k=1e-30, l=2.0, m=5.0, n=2.0, source="test")
    none = solve_ebm([10.0], SPAN, _power_wind(5.0, 1), weak, y_over_d_search_max=2.0)
    assert none.status == (EbmStatus.NO_BALANCE,)
    assert math.isnan(none.y_max[0])


def test_span_and_damper_validation():
    with pytest.raises(ParameterError):
        EbmSpan(L=0.0, T=1.0, m=1.0, EI=1.0, D=0.03)
    with pytest.raises(ParameterError):
        EbmDamper(x_d=1.0, M_c=-1.0, M_d=1.0, K=1.0, C_d=1.0)
    with pytest.raises(ParameterError):
        solve_ebm([0.0], SPAN, WIND_POWER_LAWS["cigre"], self_damping_law("pdm", ASTER))


# -- catalogue ----------------------------------------------------------------------------
def test_aster570_is_the_issue_data_and_every_value_has_a_source():
    aster = lookup("Aster 570")
    expected = {"D": 0.03105, "m": 1.571, "rts": 185300.0, "EI_min": 28.28, "EI_max": 2155.0,
                "wire_diameter": 0.00345, "wire_modulus": 6.8e10}
    for key, value in expected.items():
        assert aster.values[key] == pytest.approx(value, rel=1e-12)
    for entry in catalogue().values():
        assert set(entry.sources) == set(entry.values)
        assert all(entry.sources.values())


def test_conductor_name_fills_and_explicit_keys_override():
    c = parse_conductor({"name": "Aster 570", "L": 350.0, "tension_rts": 0.2})
    assert (c.D, c.m, c.EI, c.EI_min, c.EI_max, c.EA) == (0.03105, 1.571, 28.28, 28.28,
                                                          2155.0, 3.76e7)
    assert c.T == pytest.approx(0.2 * 185300.0)
    assert c.aluminium_layers == 4 and c.name == "Aster 570"
    c = parse_conductor({"name": "Aster 570", "L": 350.0, "T": 30000.0, "EI": 2155.0})
    assert c.EI == 2155.0 and c.T == 30000.0 and c.rts == 185300.0


def test_unknown_conductor_name_lists_the_catalogue():
    with pytest.raises(ParameterError) as err:
        parse_conductor({"name": "Aster 571", "L": 350.0, "T": 3e4})
    assert str(err.value).startswith("conductor.name")
    assert "Aster 570" in str(err.value) and "Drake" in str(err.value)


def test_drake_without_stiffness_needs_it_in_the_study():
    with pytest.raises(ParameterError) as err:
        parse_conductor({"name": "Drake", "L": 300.0, "T": 25000.0})
    assert "conductor.EI" in str(err.value)


def test_catalogue_file_ships_as_package_data():
    text = Path(__file__).resolve().parents[1].joinpath("pyproject.toml").read_text()
    assert '"conductor_cli.model" = ["data/*.yaml"]' in text


# -- CLI ----------------------------------------------------------------------------------
STUDY = """study: ebm_test
conductor:
  name: Aster 570
  L: 350.0
  tension_rts: 0.2
ebm:
  wind_law: cigre
  damping_law: foti_martinelli
  wind_speed: [1.0, 4.0]
  points: 4
"""


def test_ebm_command_writes_the_csv(tmp_path):
    cfg = tmp_path / "s.yaml"
    cfg.write_text(STUDY)
    out = tmp_path / "out"
    result = cli.invoke(app, ["ebm", str(cfg), "--out", str(out)])
    assert result.exit_code == 0, result.output
    df = pd.read_csv(out / "ebm.csv")
    assert list(df.columns) == ["frequency_hz", "wind_speed", "y_max_mm", "y_over_D",
                                "wind_power_w", "self_damping_power_w", "damper_power_w",
                                "status"]
    np.testing.assert_allclose(df.wind_speed, [1.0, 2.0, 3.0, 4.0])
    assert df.status.tolist()[-1] == "ok" and "outside_law_range" in df.status.tolist()
    assert "warning:" in result.output
    again = cli.invoke(app, ["ebm", str(cfg), "--out", str(out), "--damping-law", "pdm", "-q"])
    assert again.exit_code == 0
    assert not pd.read_csv(out / "ebm.csv").y_max_mm.equals(df.y_max_mm)


@pytest.mark.parametrize("args, field", [
    (["--wind-law", "rawlins83"], "--wind-law"),
    (["--damping-law", "lilien"], "--damping-law"),
])
def test_ebm_command_wrong_law_is_one_line_exit_2(tmp_path, args, field):
    cfg = tmp_path / "s.yaml"
    cfg.write_text(STUDY)
    result = cli.invoke(app, ["ebm", str(cfg), "--out", str(tmp_path / "o"), *args])
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and field in lines[0] and "valid:" in lines[0]
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("block, field", [
    ("ebm:\n  wind_lw: cigre\n", "ebm.wind_lw"),
    ("ebm:\n  wind_law: olla\n", "ebm.wind_law"),
    ("ebm:\n  damping_law: x\n", "ebm.damping_law"),
    ("ebm:\n  wind_speed: [3, 1]\n", "ebm.wind_speed"),
    ("ebm:\n  points: 0\n", "ebm.points"),
])
def test_study_ebm_block_is_validated(tmp_path, block, field):
    cfg = tmp_path / "s.yaml"
    cfg.write_text("study: t\nconductor:\n  name: Aster 570\n  L: 350.0\n  T: 3.0e4\n" + block)
    result = cli.invoke(app, ["groups", str(cfg)])
    assert result.exit_code == 2
    assert str(cfg) in result.output and field in result.output


def test_ebm_block_needs_a_conductor(tmp_path):
    cfg = tmp_path / "s.yaml"
    cfg.write_text("study: t\nebm:\n  wind_law: cigre\n")
    result = cli.invoke(app, ["groups", str(cfg)])
    assert result.exit_code == 2 and "ebm" in result.output


def test_catalogue_command_lists_the_conductors():
    result = cli.invoke(app, ["catalogue"])
    assert result.exit_code == 0
    assert "Aster 570" in result.output and "Drake" in result.output
    assert "[dohl]" in result.output


def test_hardening_stroke_is_the_lowest_root_of_a_brute_force_scan():
    """Near resonance with a strong cubic spring the equivalent-linear stroke equation has
    three roots; damper_stroke returns the lowest, checked against a fine scan."""
    d = EbmDamper(x_d=1.0, M_c=0.0, M_d=1.8, K=5.0e4, C_d=5.0, K3=5.0e10)
    omega = 1.15 * math.sqrt(d.K / d.M_d)  # above the linear resonance: hardening folds
    w = 5.0e-5
    r = np.linspace(0.0, 0.01, 1_000_001)
    residual = r - w * np.abs(_transfer(omega, d, d.K + 0.75 * d.K3 * r**2))
    roots = r[np.nonzero(np.diff(np.sign(residual)))[0]]
    assert roots.size == 3  # the folded (three-solution) case is really tested
    stroke = damper_stroke(omega, d, w)
    assert stroke == pytest.approx(roots[0], abs=2e-8)
    np.testing.assert_allclose(damper_stroke(omega, d, np.array([w, 0.0])), [stroke, 0.0])


def test_law_for_a_study_conductor_takes_the_catalogue_data():
    from conductor_cli.model.self_damping import law_for_conductor

    c = parse_conductor({"name": "Aster 570", "L": 350.0, "tension_rts": 0.2})
    law = law_for_conductor("foti_martinelli", c)
    ref = self_damping_law("foti_martinelli", ASTER)
    y, f = np.array([1e-3, 1e-2]), 12.0
    np.testing.assert_allclose(law.power_per_length(y, f, c.T), ref.power_per_length(y, f, c.T),
                               rtol=1e-15)
    plain = parse_conductor({"L": 350.0, "D": 0.03, "m": 1.5, "EI": 30.0, "EA": 3e7,
                             "T": 3e4})
    with pytest.raises(ParameterError) as err:
        law_for_conductor("foti_martinelli", plain)
    assert "EI_max" in str(err.value)


def _time_integrated_damper_power(d: EbmDamper, omega: float, w: float) -> float:
    """Mean dashpot power C_d <R'^2> of the damper driven at its clamp by W = w cos(omega t),
    from a time integration of M_d V'' = K R + K3 R^3 + C_d R' (R = W - V) past the transient
    (decay rate C_d/(2 M_d) = 28/s here; 1.5 s, then 10 periods averaged)."""
    from scipy.integrate import solve_ivp

    def rhs(t, s):
        r = w * math.cos(omega * t) - s[0]
        rd = -w * omega * math.sin(omega * t) - s[1]
        return [s[1], (d.K * r + d.K3 * r**3 + d.C_d * rd) / d.M_d]

    period = 2 * math.pi / omega
    t0 = math.ceil(1.5 / period) * period
    sol = solve_ivp(rhs, (0.0, t0 + 10 * period), [0.0, 0.0], method="DOP853", rtol=1e-11,
                    atol=1e-15, dense_output=True)
    t = np.linspace(t0, t0 + 10 * period, 8001)
    rd = -w * omega * np.sin(omega * t) - sol.sol(t)[1]
    return d.C_d * np.trapezoid(rd**2, t) / (t[-1] - t[0])


@pytest.mark.parametrize("K3, f, rtol", [(0.0, 12.0, 1e-8), (0.0, 30.0, 1e-8),
                                         (1.0e8, 30.0, 1e-3)])
def test_damper_power_against_time_integration(K3, f, rtol):
    """Second method: the clamp-driven damper integrated in time. Linear: exact. Cubic: the
    equivalent linearisation (first harmonic) is within 1e-3 (measured 2.0e-4 at 30 Hz,
    stroke 2 mm x |H|, K3 = 1e8 N/m^3; docs/ebm.md)."""
    d = EbmDamper(x_d=1.0, M_c=0.9, M_d=1.8, K=5.0e4, C_d=100.0, K3=K3)
    omega, w = 2 * math.pi * f, 2.0e-3
    stroke = damper_stroke(omega, d, w) if K3 else None
    p_formula = 0.5 * damper_impedance(omega, d, stroke).real * (omega * w) ** 2
    assert p_formula == pytest.approx(_time_integrated_damper_power(d, omega, w), rel=rtol)


def test_ebm_dampers_from_physical_and_from_model_groups_agree(tmp_path):
    """A damper given fully in SI and the same damper with M_d, K, C_d given as model groups
    (converted by damper_groups) give the same EBM: the groups are converted back."""
    from conductor_cli.model.physical import PhysicalDamper, damper_groups
    from conductor_cli.study.ebm_report import run_ebm
    from conductor_cli.study.schema import load_study

    c = parse_conductor({"name": "Aster 570", "L": 350.0, "tension_rts": 0.2})
    g = damper_groups(PhysicalDamper(M_d=1.8, K=5.0e4, C_d=100.0), c)
    head = "study: t\nconductor:\n  name: Aster 570\n  L: 350.0\n  tension_rts: 0.2\n"
    full = tmp_path / "full.yaml"
    full.write_text(head + "  dampers:\n    - {x_s: 1.0, M_c: 0.9, M_d: 1.8, K: 5.0e4, "
                    "K3: 0.0, C_d: 100.0}\n")
    mixed = tmp_path / "mixed.yaml"
    mixed.write_text(head + "  dampers:\n    - {x_s: 1.0, M_c: 0.9, K3: 0.0}\nmodel:\n"
                     f"  dampers:\n    - {{alpha_2: {g['alpha_2']!r}, k: {g['k']!r}, "
                     f"c_d: {g['c_d']!r}}}\n")
    block = {"wind_speed": [1.0, 3.0], "points": 3}
    a, ctx_a = run_ebm(load_study(full), block)
    b, ctx_b = run_ebm(load_study(mixed), block)
    for key in ("x_d", "M_c", "M_d", "K", "K3", "C_d"):
        assert getattr(ctx_b["dampers"][0], key) == pytest.approx(
            getattr(ctx_a["dampers"][0], key), rel=1e-12)
    np.testing.assert_allclose(a.y_max, b.y_max, rtol=1e-10)
    bare_path = tmp_path / "bare.yaml"
    bare_path.write_text(head)
    bare, ctx = run_ebm(load_study(bare_path), block)
    assert ctx["dampers"] == ()
    assert np.all(bare.y_max >= a.y_max) and np.any(bare.y_max > 1.5 * a.y_max)


# -- the compliant attachment (ebm.attachment: compliant) -----------------------------------
def test_attachment_receptance_is_the_finite_span_modal_sum_without_the_resonant_mode():
    """The semi-infinite beam's reactive receptance at the damper against the 350 m span's
    exact modal sum over every sine mode but the resonant one j, at f_j (measured within
    0.43 % for j <= 100 at 1 m; 2.5 % at j = 177), and its taut-string limit x/T."""
    from conductor_cli.model.ebm import attachment_receptance
    from conductor_cli.model.residual_modes import modal_stiffness, omitted_compliance

    s = math.sqrt(SPAN.T * SPAN.L**2 / (2.0 * SPAN.EI))
    t_s = SPAN.L**2 * math.sqrt(SPAN.m / SPAN.EI)
    for j in (27, 54, 100):
        w = math.sqrt(modal_stiffness(j, s))
        _, R = omitted_compliance([j], s, 1.0 / SPAN.L, [w])
        modal = float(R[0]) * SPAN.L**3 / SPAN.EI
        H = attachment_receptance(w / (2 * math.pi * t_s), SPAN, 1.0, 1.0)
        assert H == pytest.approx(modal, rel=6e-3)
    string = EbmSpan(L=350.0, T=37060.0, m=1.571, EI=1e-9, D=0.03105)
    k = float(wavenumber(2.0, string))
    assert attachment_receptance(2.0, string, 0.7, 0.7) == pytest.approx(
        math.sin(2 * k * 0.7) / (2 * string.T * k), rel=1e-6)
    assert attachment_receptance(2.0, string, 0.7, 1.3) == attachment_receptance(
        2.0, string, 1.3, 0.7)


@pytest.mark.parametrize("K3", [0.0, 4e7])
def test_compliant_attachment_solves_its_equation(K3):
    """One damper: W = y sin(kappa x) / (1 + i omega Z(W) H) (Z at W's own stroke for a cubic
    spring), so the damper power is 1/2 Re Z |omega W|^2 with that W; a mass-like damper
    below the segment's resonance moves more than the free wave."""
    from conductor_cli.model.ebm import (
        _attachment_amplitudes,
        _powers,
        attachment_receptance,
        damper_stroke,
    )

    d = EbmDamper(x_d=1.0, M_c=0.9, M_d=1.8, K=5.0e4, C_d=100.0, K3=K3)
    f = 6.0
    omega = 2 * math.pi * f
    y = np.array([0.002, 0.02])
    W = _attachment_amplitudes(y, f, SPAN, (d,))[0]
    H = attachment_receptance(f, SPAN, 1.0, 1.0)
    free = y * math.sin(float(wavenumber(f, SPAN)) * 1.0)
    stroke = damper_stroke(omega, d, W) if K3 else None
    Z = damper_impedance(omega, d, stroke)
    np.testing.assert_allclose(W, np.abs(free / (1 + 1j * omega * Z * H)), rtol=1e-10)
    _, _, pd_c = _powers(y, f, SPAN, WIND_POWER_LAWS["cigre"], _NO_DAMPING, (d,), "compliant")
    np.testing.assert_allclose(pd_c, 0.5 * np.real(Z) * (omega * W) ** 2, rtol=1e-10)
    assert np.all(W > free)


class _NoDamping:
    name = "none"

    def power_per_length(self, y, f, T):
        return np.zeros_like(np.asarray(y, dtype=float))


_NO_DAMPING = _NoDamping()


def test_attachment_name_is_checked():
    with pytest.raises(ParameterError, match="free_wave, compliant"):
        solve_ebm([5.0], SPAN, WIND_POWER_LAWS["cigre"], _NO_DAMPING, (DAMPER,),
                  attachment="rigid")
    from conductor_cli.study.ebm_report import parse_ebm_block

    with pytest.raises(ParameterError, match="ebm.attachment"):
        parse_ebm_block({"attachment": "rigid"})
    assert parse_ebm_block({"attachment": "compliant"}).attachment == "compliant"


@pytest.mark.parametrize("dampers", [(), (DAMPER,),
                                     (DAMPER, EbmDamper(x_d=1.4, M_c=0.5, M_d=1.2, K=2.0e4,
                                                        K3=3.0e7, C_d=60.0))],
                         ids=["bare", "one", "two_cubic"])
@pytest.mark.parametrize("name", ["noiseux", "pdm"])
def test_vectorised_balance_equals_one_frequency_at_a_time(name, dampers):
    """balance_amplitudes (every frequency at once, Illinois regula falsi) against
    balance_amplitude (brentq, one frequency at a time) over 6-42 Hz, the Aster 570
    envelope's band: the same frequencies without a balance, and the roots within four
    times brentq's tolerance of each other (each within twice it of the root); with a
    self-damping too weak for a balance of the bare span, nan at the same frequencies (all
    of them for the bare span)."""
    from conductor_cli.model.ebm import (
        BALANCE_RTOL,
        BALANCE_XTOL,
        balance_amplitude,
        balance_amplitudes,
    )

    law = self_damping_law(name, ASTER)
    wind = WIND_POWER_LAWS["cigre"]
    f = np.linspace(6.0, 42.0, 61)
    one = np.array([balance_amplitude(fi, SPAN, wind, law, dampers) for fi in f])
    every = balance_amplitudes(f, SPAN, wind, law, dampers)
    assert np.array_equal(np.isnan(one), np.isnan(every)) and np.isfinite(one).sum() > 50
    ok = np.isfinite(one)
    assert np.all(np.abs(every[ok] - one[ok]) <= 4.0 * (BALANCE_XTOL + BALANCE_RTOL * one[ok]))
    weak = SelfDampingLaw("weak", k=1e-30, l=2.0, m=5.0, n=2.0, source="test")
    one = np.array([balance_amplitude(fi, SPAN, _power_wind(5.0, 1), weak, dampers)
                    for fi in f[:5]])
    every = balance_amplitudes(f[:5], SPAN, _power_wind(5.0, 1), weak, dampers)
    assert np.array_equal(np.isnan(one), np.isnan(every))
    assert np.all(np.isnan(every)) or dampers
    ok = np.isfinite(one)
    assert np.all(np.abs(every[ok] - one[ok]) <= 4.0 * (BALANCE_XTOL + BALANCE_RTOL * one[ok]))
