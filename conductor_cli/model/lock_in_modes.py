"""Which beam modes can lock in over a band of shedding frequencies, and where (the mode
selection of ``conductor envelope``; docs/engineering.md, "The aeolian envelope").

The linearised conductor with its dampers (:func:`conductor_cli.model.modal.natural_frequencies`
over the full basis 1..N, N above the band) has natural angular frequencies omega_c. Beam mode
j is assigned the linear mode c(j) with the largest modal content |phi_jc| among the modes
that are not damper modes (damper share of the modal mass < 1/2), the rule of
``engine.families.lock_in_natural_frequency``; omega_j = omega_c(j) (nondimensional).

The lock-in range of mode j in the shedding frequency omega_s is the natural frequency
widened by ``margin`` times the spacing to each neighbour::

    [omega_j - margin (omega_j - omega_{j-1}),  omega_j + margin (omega_{j+1} - omega_j)]

(omega_0 = 0; above the last mode the last spacing repeats). With margin = 1 each range
reaches the neighbours' natural frequencies, so neighbouring ranges overlap and an orbit of
mode j that coexists with one of mode j +- 1 is traced in both. A mode is selected when its
range meets the band. The test ``tests/test_envelope.py`` checks the selection against a
brute scan of the trivial state's Hopf points over the band (each Hopf point's dominant beam
mode must be selected, with the Hopf point inside its range).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from conductor_cli.model.modal import bare_beam_frequencies, natural_frequencies
from conductor_cli.model.params import ModelParams, ParameterError

#: the full basis reaches this factor above the top of the band (bare-beam frequency), plus
#: EXTRA_MODES, so that every mode whose range can meet the band has both neighbours
BASIS_FACTOR = 1.5
EXTRA_MODES = 3
#: largest full basis of the selection (a 350 m span at 7 m/s needs about 270)
MAX_SELECTION_MODES = 3000
#: margin bounds: below 0.05 the ranges leave gaps between neighbours' natural frequencies
#: that the selection would not see; above 3 a range spans several modes
MARGIN_LIMITS = (0.05, 3.0)


@dataclass(frozen=True)
class LockInMode:
    """Beam mode ``j``: natural angular frequency ``omega_n`` of its linear mode with the
    dampers (nondimensional, as omega_s) and its lock-in range ``omega_s_range``."""

    j: int
    omega_n: float
    omega_s_range: tuple[float, float]

    def __post_init__(self):
        lo, hi = self.omega_s_range
        if not (self.j >= 1 and 0 < lo < self.omega_n < hi):
            raise ParameterError("lock_in_mode", f"mode {self.j}: need 0 < low < omega_n < "
                                 f"high, got {lo!r}, {self.omega_n!r}, {hi!r}")


def selection_basis(params: ModelParams, omega_top: float) -> int:
    """N: the smallest basis whose bare-beam top frequency exceeds BASIS_FACTOR * omega_top,
    plus EXTRA_MODES (ParameterError beyond MAX_SELECTION_MODES)."""
    n = 8
    while bare_beam_frequencies(params.s, np.array([n]))[0] <= BASIS_FACTOR * omega_top:
        n *= 2
        if n > 2 * MAX_SELECTION_MODES:
            break
    modes = np.arange(1, n + 1)
    top = int(np.searchsorted(bare_beam_frequencies(params.s, modes),
                              BASIS_FACTOR * omega_top)) + 1 + EXTRA_MODES
    if top > MAX_SELECTION_MODES:
        raise ParameterError("envelope.wind_speed", f"the band reaches beam mode {top}; at "
                             f"most {MAX_SELECTION_MODES} modes")
    return top


def mode_frequencies(params: ModelParams, modes: int) -> np.ndarray:
    """omega_j for j = 1..modes (module docs): the natural frequency of the non-damper linear
    mode with the largest content of beam mode j, with the dampers, over the basis 1..modes."""
    # the full basis itself: no residual modes (they would be condensed at mode 1)
    full = params.with_values(beam_modes=int(modes), lock_in_mode=1, residual_modes=False)
    modal = natural_frequencies(full)
    candidates = np.where(modal.damper_fraction < 0.5)[0]
    if candidates.size == 0:
        candidates = np.arange(len(modal))
    content = np.abs(modal.shapes[:modes, candidates])  # (beam mode, linear mode)
    return modal.omega[candidates[np.argmax(content, axis=1)]]


def lock_in_ranges(omega: np.ndarray, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) of every mode's lock-in range from the frequencies omega_1..omega_N."""
    w = np.asarray(omega, dtype=float)
    below = np.diff(np.concatenate([[0.0], w]))
    above = np.concatenate([np.diff(w), [w[-1] - w[-2] if w.size > 1 else w[-1]]])
    return w - margin * np.abs(below), w + margin * np.abs(above)


def select_lock_in_modes(params: ModelParams, band: tuple[float, float],
                         margin: float = 1.0) -> tuple[LockInMode, ...]:
    """Every beam mode whose lock-in range meets the omega_s ``band`` (module docs), in
    increasing j. ``params`` gives the span, the dampers and the tension (its beam_modes and
    lock_in_mode are ignored)."""
    lo_m, hi_m = MARGIN_LIMITS
    if not lo_m <= float(margin) <= hi_m:
        raise ParameterError("envelope.margin", f"must be in [{lo_m:g}, {hi_m:g}], got "
                             f"{margin!r}")
    lo, hi = (float(v) for v in band)
    if not 0 < lo < hi:
        raise ParameterError("envelope.wind_speed", f"need 0 < low < high, got {band!r}")
    n = selection_basis(params, hi)
    omega = mode_frequencies(params, n)
    low, high = lock_in_ranges(omega, float(margin))
    chosen = np.nonzero((high >= lo) & (low <= hi))[0]
    return tuple(LockInMode(j=int(k + 1), omega_n=float(omega[k]),
                            omega_s_range=(float(max(low[k], 1e-12)), float(high[k])))
                 for k in chosen)


def mode_window(j: int, width: int) -> list[int]:
    """``width`` consecutive mode numbers around j (centred; shifted up near mode 1)."""
    start = max(1, j - width // 2)
    return list(range(start, start + width))


__all__ = [
    "LockInMode",
    "lock_in_ranges",
    "mode_frequencies",
    "mode_window",
    "select_lock_in_modes",
    "selection_basis",
]
