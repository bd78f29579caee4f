"""Parameter validation, defaults and conversions (conductor_cli.model.params)."""

from __future__ import annotations

import math

import pytest

from conductor_cli.model.params import Damper, ModelParams, ParameterError, table1_params
from conductor_cli.model.self_damping_term import SelfDampingTerm


def test_defaults_are_the_papers_parametric_set():
    p = ModelParams()
    d = p.dampers[0]
    assert (d.xi_s, d.alpha_1, d.alpha_2, d.c_d, d.k, d.gamma) == (
        0.05, 0.001, 0.1, 94.3, 17139.7, 0.1)
    assert (p.s, p.mu, p.f_L, p.alpha, p.F, p.G) == (80.33, 0.2, 148.1, 0.183, 1.0027, 0.3763)
    # assumptions (not in the paper) and the Table-1-implied time scale
    assert (p.C_L0, p.lambda_, p.time_scale) == (0.3, 1.0, 23.72)
    assert (p.beam_modes, p.lock_in_mode, p.n_dampers) == (1, 1, 1)
    assert p.n_dof == 3 and p.n_states == 6


def test_table1_params():
    d = table1_params().dampers[0]
    assert (d.xi_s, d.alpha_1, d.alpha_2, d.k) == (0.05, 0.0045, 0.1088, 17139.7)
    assert table1_params().s == 80.33


@pytest.mark.parametrize(
    "values, field",
    [
        ({"xi_s": 0.0}, "xi_s"),
        ({"xi_s": 1.0}, "xi_s"),
        ({"xi_s": -0.2}, "xi_s"),
        ({"xi_s": 1.5}, "xi_s"),
        ({"mu": -0.1}, "mu"),
        ({"c_d": -1.0}, "c_d"),
        ({"alpha_2": 0.0}, "alpha_2"),
        ({"alpha_1": -0.001}, "alpha_1"),
        ({"k": 0.0}, "k"),
        ({"k": -5.0}, "k"),
        ({"gamma": -1.0}, "gamma"),
        ({"beam_modes": 0}, "beam_modes"),
        ({"beam_modes": 2.5}, "beam_modes"),
        ({"lock_in_mode": 2}, "lock_in_mode"),
        ({"beam_modes": 3, "lock_in_mode": 4}, "lock_in_mode"),
        ({"beam_modes": 3, "lock_in_mode": 0}, "lock_in_mode"),
        ({"s": math.nan}, "s"),
        ({"f_L": math.inf}, "f_L"),
        ({"xi_s": math.nan}, "xi_s"),
        ({"time_scale": 0.0}, "time_scale"),
        ({"F": "big"}, "F"),
        ({"lambda": -1.0}, "lambda"),
    ],
)
def test_invalid_values_name_the_field(values, field):
    with pytest.raises(ParameterError) as err:
        ModelParams.from_dict(values)
    assert err.value.field == field
    assert str(err.value).startswith(field + ":")


def test_damper_errors_carry_their_index():
    with pytest.raises(ParameterError) as err:
        ModelParams.from_dict({"dampers": [{"xi_s": 0.05}, {"xi_s": 1.2}]})
    assert err.value.field == "dampers.2.xi_s"


def test_unknown_key_is_rejected():
    with pytest.raises(ParameterError) as err:
        ModelParams.from_dict({"xi": 0.1})
    assert err.value.field == "xi"


def test_valid_multi_damper_round_trip():
    p = ModelParams.from_dict(
        {"dampers": [{"xi_s": 0.05}, {"xi_s": 0.95, "alpha_2": 0.2}], "beam_modes": 3,
         "lock_in_mode": 2, "lambda": 0.5}
    )
    assert p.n_dampers == 2 and p.n_dof == 3 + 2 + 1
    assert p.dampers[1] == Damper(xi_s=0.95, alpha_2=0.2)
    assert ModelParams.from_dict(p.to_dict()) == p
    q = p.with_values(**{"dampers.2.k": 100.0})
    assert q.dampers[1].k == 100.0 and q.dampers[0].k == p.dampers[0].k


# -- the lens: one declaration per key ----------------------------------------------------
from conductor_cli.model.params import (  # noqa: E402
    DAMPER_KEYS,
    GLOBAL_KEYS,
    ParamKey,
    key_table_markdown,
    parse_key,
)

TWO = ModelParams.from_dict({"dampers": [{"xi_s": 0.05}, {"xi_s": 0.95, "c_d": 10.0}],
                             "beam_modes": 3, "lock_in_mode": 2})


def test_value_reads_every_key_as_the_dataclass_holds_it():
    p = ModelParams()
    for key in GLOBAL_KEYS:
        attr = "lambda_" if key == "lambda" else key
        assert p.value(key) == getattr(p, attr)
    for key in DAMPER_KEYS:
        assert p.value(key) == getattr(p.dampers[0], key) == p.value(f"dampers.1.{key}")
    assert TWO.value("dampers.2.c_d") == 10.0 and TWO.value("dampers.1.c_d") == 94.3
    assert TWO.value("alpha_2") == 0.1  # shared by both dampers
    with pytest.raises(ParameterError) as err:
        TWO.value("xi_s")  # differs between the dampers
    assert err.value.field == "xi_s"


def test_with_values_round_trips_through_value_for_every_key():
    """with_values(k=v).value(k) == v for every key, and nothing else changes."""
    base = ModelParams.from_dict({"beam_modes": 3})
    new = {"xi_s": 0.3, "alpha_1": 0.002, "alpha_2": 0.2, "c_d": 10.0, "k": 100.0,
           "gamma": 0.5, "s": 50.0, "mu": 0.1, "f_L": 100.0, "alpha": 0.1, "F": -1.0,
           "G": 0.2, "C_L0": 0.25, "lambda": 0.5, "beam_modes": 4, "lock_in_mode": 2,
           "time_scale": 10.0, "lift_reference_omega_s": 350.0,
           "self_damping": SelfDampingTerm(coefficient=1.0, exponent_y=2.5, exponent_f=5.0),
           "residual_modes": True, "residual_reference_mode": 3}
    assert set(new) == set(DAMPER_KEYS + GLOBAL_KEYS)
    for key, value in new.items():
        changed = base.with_values({key: value})
        assert changed.value(key) == value
        others = {k: base.value(k) for k in new if k != key}
        if key != "beam_modes":
            assert {k: changed.value(k) for k in others} == others
    assert base.with_values() == base


def test_with_values_addresses_one_damper_and_validates():
    q = TWO.with_values({"dampers.2.k": 100.0, "s": 10.0})
    assert q.dampers[1].k == 100.0 and q.dampers[0].k == TWO.dampers[0].k and q.s == 10.0
    assert TWO.with_values(gamma=0.0).value("gamma") == 0.0  # a flat key: every damper
    with pytest.raises(ParameterError) as err:
        TWO.with_values({"dampers.2.xi_s": 1.5})
    assert err.value.field == "dampers.2.xi_s" and err.value.value == 1.5
    assert err.value.allowed == "a number in (0, 1)"
    with pytest.raises(ParameterError) as err:
        TWO.with_values({"dampers.3.xi_s": 0.5})
    assert err.value.field == "dampers.3.xi_s" and err.value.allowed == "1..2"


@pytest.mark.parametrize("key", ["dampers.\uff12.xi_s", "dampers.\u00b2.xi_s", "dampers.02.xi_s",
                                 "dampers.0.xi_s", "dampers.2", "dampers.2.xi_s.x",
                                 "dampers.2.s", "dampers..xi_s", "xi", "dampers", 3, None])
def test_parse_key_refuses_malformed_keys_with_a_parameter_error(key):
    with pytest.raises(ParameterError):
        parse_key(key)


def test_parse_key_reads_flat_and_dotted_keys():
    assert parse_key("xi_s") == ParamKey(None, "xi_s")
    assert parse_key("dampers.12.c_d") == ParamKey(12, "c_d")
    assert str(parse_key("dampers.12.c_d")) == "dampers.12.c_d"
    assert parse_key("lambda") == ParamKey(None, "lambda")


@pytest.mark.parametrize("value", [10**400, -(10**400), math.nan, math.inf, True, "1", None])
def test_every_key_refuses_non_numbers_with_structured_fields(value):
    for key in DAMPER_KEYS + GLOBAL_KEYS:
        if key in ("lift_reference_omega_s", "self_damping",
                   "residual_reference_mode") and value is None:
            continue  # null is allowed: the fixed-lift law, no self-damping term, the
            # lock-in mode's frequency
        if key == "residual_modes" and value is True:
            continue  # a yes/no key: true is one of its two values
        with pytest.raises(ParameterError) as err:
            ModelParams().with_values({key: value})
        assert err.value.field == key and err.value.allowed
        assert "\n" not in str(err.value) and len(str(err.value)) < 200


def test_readme_key_table_is_generated_from_the_declarations():
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    table = readme.split("<!-- model-keys:begin -->\n", 1)[1].split("\n<!-- model-keys:end -->")[0]
    assert table == key_table_markdown()
