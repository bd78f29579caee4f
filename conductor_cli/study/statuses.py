"""Honest job statuses of a physical study (issue 12 item 7): a finished job whose result is
not the answer a user asked for says so, distinct from ``ok``.

In order of precedence (the first that applies is the job's status; the reason lists all):

no_stable_orbit     no traced orbit in the range is stable (Floquet multipliers)
lock_in_not_found   stable orbits exist, but none on a branch labelled ``lock-in``
basis_unconverged   the discretisation is at its truncation on some orbit: the last
                    harmonic of w_j exceeds HARMONIC_RATIO_MAX of its first, or a mode at
                    the edge of a mode window exceeds EDGE_MODE_RATIO_MAX of the lock-in mode
                    (engine.families.basis_check; a one-mode window and the full basis have
                    no edge mode and are checked in harmonics only; with residual modes the
                    modes beyond are in the basis and the edge content is for information
                    only: the attachment error measures what they miss), or the compliance
                    the basis misses at a
                    damper point moves it by more than DAMPER_ATTACHMENT_ERROR_MAX of its
                    motion at the stable orbits' frequencies
                    (families.damper_attachment_error: the omitted modes that a damper near
                    a clamp deflects; residual modes, ``model.residual_modes``, hold them)
outside_law_range   a stable orbit's antinode amplitude y/D exceeds the range where the laws
                    the model uses are fitted: 0.8 for the calibrated wake (its fit range,
                    docs/model.md Sec. 9), 1.0 otherwise (the wind power laws of
                    model/wind_power.py are fitted to y/D <= 1 at most)

They apply to studies with a ``conductor:`` block (the y/D and the laws are physical); a
nondimensional (paper) study keeps ``ok``/``incomplete``. ``--strict`` exits 1 on each.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import pandas as pd

from conductor_cli.engine.families import DAMPER_ATTACHMENT_ERROR_MAX

HONEST_STATUSES = ("no_stable_orbit", "lock_in_not_found", "basis_unconverged",
                   "outside_law_range")
#: finished jobs whose result is kept and shown but is not the whole answer
NOT_OK_STATUSES = ("incomplete", *HONEST_STATUSES)
HARMONIC_RATIO_MAX = 1e-3
EDGE_MODE_RATIO_MAX = 1e-2
# the engine's threshold (engine/families.py: 5 % of the damper point's motion, about 10 %
# of the damper's power; the Aster 570 one-mode window without residual modes: 11 % at
# 1 m/s, amplitude 16 % high; with them below 0.7 % over the mode's own band, amplitude
# within 0.1 %); an orbit window is widened once above it (engine/orbit_window.py):
# DAMPER_ATTACHMENT_ERROR_MAX, imported above
Y_OVER_D_LAW_MAX = 1.0  # without a narrower fit range of the wake


def _stable(data: pd.DataFrame) -> pd.DataFrame:
    if data is None or not len(data) or "stable" not in data:
        return data.iloc[0:0] if data is not None else pd.DataFrame()
    stable = data["stable"].astype(str).str.lower() == "true"
    return data[stable]


def honest_checks(data: pd.DataFrame, families: Mapping[str, Any] | None,
                  engineering: Mapping[str, Any] | None) -> list[tuple[str, str]]:
    """[(status, reason)] of every check of the module docs that fails, in precedence
    order; empty when the job is ok (or not physical: ``engineering`` None)."""
    if not engineering:
        return []
    out: list[tuple[str, str]] = []
    stable = _stable(data)
    if not len(stable):
        out.append(("no_stable_orbit", "no traced orbit in the range is stable"))
    elif not (stable["family"] == "lock-in").any():
        out.append(("lock_in_not_found", "stable orbits exist but none on a lock-in branch "
                    "(the lock-in family was not found in the range)"))
    basis = (families or {}).get("basis") or {}
    harmonic, edge = basis.get("harmonic_ratio"), basis.get("edge_mode_ratio")
    if harmonic is not None and harmonic > HARMONIC_RATIO_MAX:
        out.append(("basis_unconverged", f"the last harmonic of the lock-in coordinate is "
                    f"{harmonic:.2g} of its first (> {HARMONIC_RATIO_MAX:g}): more harmonics"))
    # with residual modes the modes beyond the window are in the basis (condensed at the
    # dampers, the only place they are coupled) and the attachment error below measures what
    # they still miss: the edge content is then for information (docs/model.md Sec. 13)
    if edge is not None and edge > EDGE_MODE_RATIO_MAX and not basis.get("residual_modes"):
        out.append(("basis_unconverged", f"edge mode(s) {basis.get('edge_modes')} of the "
                    f"window carry {edge:.2g} of the lock-in mode (> {EDGE_MODE_RATIO_MAX:g}):"
                    " widen the mode window"))
    error = basis.get("damper_attachment_error")
    if error is not None and error > DAMPER_ATTACHMENT_ERROR_MAX:
        cure = ("the residual modes are exact at their reference frequency only: widen "
                "the mode window or narrow the range" if basis.get("residual_modes") else
                "model.residual_modes: true adds the omitted modes")
        out.append(("basis_unconverged", f"the mode basis misses compliance at a damper point "
                    f"that moves it by {error:.1%} of its motion (> "
                    f"{DAMPER_ATTACHMENT_ERROR_MAX:.0%}) at one of the stable orbits' "
                    f"frequencies: {cure} (docs/model.md Sec. 12)"))
    limit = float(engineering.get("law_y_over_d_max", Y_OVER_D_LAW_MAX))
    if len(stable) and "y_over_D" in stable:
        worst = float(pd.to_numeric(stable["y_over_D"]).max())
        if worst > limit:
            out.append(("outside_law_range", f"stable orbits reach y/D = {worst:.3g} > "
                        f"{limit:g}, beyond the fitted range of the model's laws"))
    return sorted(out, key=lambda c: HONEST_STATUSES.index(c[0]))
