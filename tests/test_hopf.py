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
