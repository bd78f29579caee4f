"""A mode window centred on the lock-in orbit's frequency instead of on the lock-in mode.

The calibrated wake oscillator pulls a locked orbit's frequency above the lock-in mode's own:
its lift in phase with the motion acts as a negative mass on mode j alone. On the Aster 570
span (docs/engineering.md Sec. 8) the pull is 0.65 % at j = 27, 1.2 % at j = 82 and 2 % at
j = 163, i.e. 0.2, 1.0 and 3.2 mode spacings (the spacing is about 1/j of the frequency), so
above j ~ 80 the orbit of mode j vibrates at the bare frequency of mode j + 1 ... j + 3.
Those modes are then resonant and the dampers drive them; a window centred on j leaves them
out (and no residual mode can stand for a resonant mode): measured at 3.0 m/s, the one-mode
window is 18 % below the 9-mode one and at 6.0 m/s 13 % below 5 modes around j, which still
leave an attachment error of 7 at j = 162 (docs/model.md Sec. 13).

So the window follows the orbit: the job first finds the orbit's frequency omega_o (the
largest stable backbone seed at the first lock-in start, :func:`families.lock_in_orbit_
frequency`, in the one-mode basis [j] with the study's residual modes), takes the sine mode c
whose bare frequency is nearest to it, and uses the contiguous window

    min(j, c - h) .. max(j, c + h),        h = (w - 1) / 2

(w the requested window size; it always holds j), with the residual modes (when on) taken
at the bare frequency of c (``residual_reference_mode``), where their compliance is exact.
When c = j this is the window around j, unchanged. A family's stable orbits can span more
frequencies than that window (their frequency follows the shedding frequency off the
coincidence): when the traced family's damper attachment error then exceeds its threshold,
the job traces it once more in the window over the stable orbits' whole frequency band
(:func:`widened_case`). Nondimensional frequencies throughout.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

#: sine modes searched on each side of the root estimate of :func:`nearest_sine_mode`
_NEIGHBOURS = 2
#: most modes of a widened window (:func:`widened_case`; as envelope.mode_window's limit)
MAX_WINDOW = 15


def bare_frequency(i: int, s: float) -> float:
    """Omega_i = i pi sqrt((i pi)^2 + 2 s^2): the bare pinned tensioned beam's i-th natural
    frequency (nondimensional)."""
    k = i * math.pi
    return k * math.sqrt(k * k + 2.0 * s * s)


def nearest_sine_mode(omega: float, s: float) -> int:
    """The sine mode i >= 1 whose bare frequency Omega_i is nearest to omega: from the root
    (i pi)^2 = sqrt(s^4 + omega^2) - s^2 of Omega_i = omega, then the neighbours compared."""
    root = math.sqrt(max(math.sqrt(s**4 + omega * omega) - s * s, 0.0)) / math.pi
    lo = max(1, int(math.floor(root)) - _NEIGHBOURS)
    return min(range(lo, lo + 2 * _NEIGHBOURS + 2),
               key=lambda i: abs(bare_frequency(i, s) - omega))


def orbit_window(j: int, c: int, half: int) -> tuple[int, ...]:
    """min(j, c - half) .. max(j, c + half), from mode 1 at least (module docs)."""
    return tuple(range(max(1, min(j, c - half)), max(j, c + half) + 1))


def orbit_centred_case(case) -> tuple[Any, dict[str, Any]]:
    """(the case with its window centred on the lock-in orbit's frequency, a record of the
    choice). The case's ``beam_modes`` is a window of w modes; the record gives the estimate
    omega_o (None when no stable orbit was found: the window stays around j), the centre c,
    the window and the residual modes' reference mode."""
    centred, record, _ = orbit_centred_case_and_seed(case)
    return centred, record


def orbit_centred_case_and_seed(case):
    """:func:`orbit_centred_case` and the one-mode orbit that centred it, as a
    :class:`lock_in.LockInSeed` for the centred window (None when there is none):
    (case, record, seed)."""
    from conductor_cli.engine.families import lock_in_probe

    params = case.params
    j, w = params.lock_in_mode, len(params.mode_numbers)
    probe = replace(case, params=params.with_values(beam_modes=[j]), orbit_window=False)
    seed = lock_in_probe(probe)
    omega_o = None if seed is None else seed.omega
    record: dict[str, Any] = {"requested_window": list(params.mode_numbers),
                              "orbit_omega": omega_o}
    if omega_o is None:
        record |= {"centre": None, "window": list(params.mode_numbers),
                   "reason": "no stable backbone orbit in the one-mode basis: window kept "
                             "around the lock-in mode"}
        return replace(case, orbit_window=False), record, None
    c = nearest_sine_mode(omega_o, params.s)
    window = orbit_window(j, c, (w - 1) // 2)
    changes: dict[str, Any] = {"beam_modes": list(window)}
    if params.residual_modes:
        changes["residual_reference_mode"] = None if c == j else c
    record |= {"centre": c, "window": list(window),
               "pull_spacings": (omega_o - bare_frequency(j, params.s))
               / (bare_frequency(j + 1, params.s) - bare_frequency(j, params.s))}
    return replace(case, params=params.with_values(changes), orbit_window=False), record, seed


def widened_case(case, result, record: dict[str, Any], error_max: float):
    """The second pass of an orbit window: when the first pass's damper attachment error
    exceeds ``error_max`` (some stable orbit of the family vibrates near a mode the window
    left out: the family's frequencies span more than the window), the window from the
    stable orbits' lowest to their highest frequency, min(j, c_lo - h) .. max(j, c_hi + h)
    (c_lo, c_hi the nearest sine modes), at most MAX_WINDOW modes (kept around the middle
    of that band), with the residual modes referred to the mode nearest the band's middle.
    The band and the error are the first pass's basis check (families.basis_check).
    (case, record) or None when the first pass is good enough or the window would not grow."""
    basis = result.basis or {}
    error, band = basis.get("damper_attachment_error"), basis.get("stable_omega_band")
    if error is None or error <= error_max or not band or record.get("centre") is None:
        return None
    low, high = band
    params = case.params
    j, s = params.lock_in_mode, params.s
    half = (len(record["requested_window"]) - 1) // 2
    c_lo, c_hi = nearest_sine_mode(low, s), nearest_sine_mode(high, s)
    middle = nearest_sine_mode(0.5 * (low + high), s)
    lo, hi = max(1, min(j, c_lo - half)), max(j, c_hi + half)
    if hi - lo + 1 > MAX_WINDOW:  # keep j and the middle of the band
        lo = max(min(j, middle - MAX_WINDOW // 2), 1)
        hi = lo + MAX_WINDOW - 1
        if j > hi:
            lo, hi = j - MAX_WINDOW + 1, j
    window = tuple(range(lo, hi + 1))
    if set(window) <= set(params.mode_numbers):
        return None
    if middle not in window:
        middle = min(window, key=lambda i: abs(i - middle))
    changes: dict[str, Any] = {"beam_modes": list(window)}
    if params.residual_modes:
        changes["residual_reference_mode"] = None if middle == j else middle
    widened = {**record, "first_window": record["window"], "first_attachment_error": error,
               "window": list(window), "widened_to_band": [low, high]}
    return replace(case, params=params.with_values(changes)), widened


__all__ = ["bare_frequency", "nearest_sine_mode", "orbit_centred_case",
           "orbit_centred_case_and_seed", "orbit_window", "widened_case"]
