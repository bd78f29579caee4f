"""The bifurcation test functions on constructed multiplier sets (closed-form cases).

The default branches contain folds and torus points (tests/test_continuation.py); period
doubling and the torus test's robustness cases do not occur there, so they are checked here on
multipliers whose crossings are known exactly.
"""

from __future__ import annotations

import numpy as np

from conductor_cli.engine.events import is_torus as _is_torus
from conductor_cli.engine.events import period_doubling_test as _pd_test
from conductor_cli.engine.events import torus_test as _torus_test
from conductor_cli.engine.floquet import FloquetResult, floquet_from_monodromy


def _fl(*mu):
    mu = np.array((1.0,) + mu, dtype=complex)  # the trivial multiplier first
    return FloquetResult(multipliers=mu, trivial_index=0)


def _changes(test, before, after):
    return np.sign(test(before)) != np.sign(test(after))


def test_period_doubling_test_changes_sign_when_a_real_multiplier_crosses_minus_one():
    assert _changes(_pd_test, _fl(-0.99, 0.5, 0.2), _fl(-1.01, 0.5, 0.2))
    assert not _changes(_pd_test, _fl(0.99, 0.5), _fl(1.01, 0.5))  # +1 is a fold, not PD
    assert not _changes(_pd_test, _fl(-0.5, 0.3), _fl(-0.6, 0.3))


def test_torus_test_sees_a_pair_crossing_even_with_another_multiplier_outside():
    inside = _fl(0.99 * np.exp(0.7j), 0.99 * np.exp(-0.7j), 1.3, 0.1)
    outside = _fl(1.01 * np.exp(0.7j), 1.01 * np.exp(-0.7j), 1.3, 0.1)
    assert _changes(_torus_test, inside, outside)
    assert _is_torus(_fl(np.exp(0.7j), np.exp(-0.7j), 1.3, 0.1))


def test_torus_test_ignores_real_crossings_and_pair_collisions_outside():
    # a real multiplier through +1 (fold) or -1 (PD): no torus sign change
    assert not _changes(_torus_test, _fl(0.99, 0.5, 0.2), _fl(1.01, 0.5, 0.2))
    assert not _changes(_torus_test, _fl(-0.99, 0.5, 0.2), _fl(-1.01, 0.5, 0.2))
    # a complex pair outside the circle colliding on the real axis and splitting: no change
    before = _fl(1.2 * np.exp(0.01j), 1.2 * np.exp(-0.01j), 0.3)
    after = _fl(1.25, 1.15, 0.3)
    assert not _changes(_torus_test, before, after)


def test_neutral_saddle_changes_the_sign_but_is_not_a_torus():
    # real mu_1 mu_2 = 1 with mu_1 = 2, mu_2 = 1/2 (a neutral saddle)
    a, b = _fl(2.0, 0.49, 0.1), _fl(2.0, 0.51, 0.1)
    assert _changes(_torus_test, a, b)
    assert not _is_torus(_fl(2.0, 0.5, 0.1))


def test_trivial_multiplier_is_the_one_nearest_one():
    rng = np.random.default_rng(0)
    V = rng.normal(size=(4, 4))
    mono = V @ np.diag([1.0 + 1e-10, 0.5, -0.3, 2.0]) @ np.linalg.inv(V)
    fl = floquet_from_monodromy(mono)
    assert abs(fl.multipliers[fl.trivial_index] - 1.0) < 1e-8
    assert abs(fl.floquet_max - 2.0) < 1e-8 and not fl.stable
    assert fl.crossing_counts() == (1, 0, 0)


def test_the_test_functions_keep_their_sign_with_hundreds_of_multipliers():
    """400 multipliers near the unit circle (a real span at N = 200): the torus test's
    80,000 factors overflow or underflow a plain product (inf, nan, or 0, each read as a
    sign change). The test functions stay finite and nonzero, equal the plain product's
    sign computed in logarithms, and still change sign when one complex pair crosses the
    circle; with few multipliers they are the plain product itself."""
    import warnings

    rng = np.random.default_rng(11)
    angles = rng.uniform(0.05, 3.0, 199)
    radii = rng.uniform(0.990, 0.999, 199)

    def spectrum(r_pair):
        pairs = np.concatenate([[r_pair * np.exp(0.7j)], radii * np.exp(1j * angles)])
        return _fl(*np.concatenate([pairs, np.conj(pairs)]), 0.5)

    inside, outside = spectrum(0.995), spectrum(1.005)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        values = [_torus_test(inside), _torus_test(outside), _pd_test(inside)]
    assert all(np.isfinite(v) and v != 0.0 for v in values)
    assert np.sign(values[0]) != np.sign(values[1])
    mu = inside.nontrivial
    i, k = np.triu_indices(mu.size, 1)
    f = mu[i] * mu[k] - 1.0
    assert np.sign(values[0]) == np.sign(np.cos(np.sum(np.angle(f))))
    few = _fl(0.99 * np.exp(0.7j), 0.99 * np.exp(-0.7j), 1.3, 0.1)
    mu = few.nontrivial
    i, k = np.triu_indices(mu.size, 1)
    assert _torus_test(few) == float(np.real(np.prod(mu[i] * mu[k] - 1.0)))
