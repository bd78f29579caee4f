"""The nonlinear lock-in orbit beside the EBM (docs/engineering.md Sec. 7, issue 12).

The EBM assumes that the span vibrates at the shedding frequency of the wind, f = St V/D, i.e.
at tuning nu = omega_s/omega = 1. On a traced lock-in family nu varies (mid-plane stretching
and the wake's in-phase lift move the orbit's frequency), so the like-for-like orbit is the one
where nu crosses 1: :func:`tuned_orbits` finds it by linear interpolation in nu between the
neighbouring rows of a branch table (:attr:`conductor_cli.engine.branch.Branch.data`) whose
two rows are both stable. :func:`ebm_at_frequency` is the EBM balance at that orbit's
frequency with the study's laws and dampers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd


@dataclass(frozen=True)
class TunedOrbit:
    """A stable orbit at nu = 1: omega_s (nondim.), frequency [Hz], displacement_max (nondim.,
    the span's largest |w|) and the branch id."""

    omega_s: float
    frequency_hz: float
    displacement_max: float
    branch: int


def tuned_orbits(data: pd.DataFrame) -> list[TunedOrbit]:
    """Every crossing of nu = omega_s/omega = 1 between two consecutive stable rows of each
    branch of ``data`` (columns branch, omega_s, omega, stable, frequency_hz,
    displacement_max), interpolated linearly in nu."""
    out = []
    for branch, rows in data.groupby("branch", sort=True):
        nu = (rows["omega_s"] / rows["omega"]).to_numpy()
        stable = rows["stable"].to_numpy(dtype=bool)
        cols = {c: rows[c].to_numpy(dtype=float)
                for c in ("omega_s", "frequency_hz", "displacement_max")}
        for i in range(len(nu) - 1):
            a, b = nu[i] - 1.0, nu[i + 1] - 1.0
            if not (stable[i] and stable[i + 1]) or a * b > 0 or a == b:
                continue
            t = a / (a - b)
            vals = {c: v[i] + t * (v[i + 1] - v[i]) for c, v in cols.items()}
            out.append(TunedOrbit(vals["omega_s"], vals["frequency_hz"],
                                  vals["displacement_max"], int(branch)))
    return out


def ebm_at_frequency(study, frequency_hz: float, attachment: str | None = None) -> float:
    """EBM y_max [m] at ``frequency_hz`` with the study's ebm laws and dampers (nan: no
    balance); ``attachment`` overrides the study's ``ebm.attachment``."""
    from conductor_cli.model.ebm import balance_amplitude
    from conductor_cli.study.ebm_report import run_ebm

    _, ctx = run_ebm(study, study.ebm_block)
    y = balance_amplitude(frequency_hz, ctx["span"], ctx["wind"], ctx["damping"],
                          ctx["dampers"], attachment=attachment or ctx["attachment"])
    return float(y) if math.isfinite(y) else float(np.nan)


__all__ = ["TunedOrbit", "ebm_at_frequency", "tuned_orbits"]
