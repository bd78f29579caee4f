"""``conductor ebm STUDY.yaml``: the energy-balance baseline of a physical study.

Study-side glue between a validated study (conductor:/wind: blocks, optional ebm: block) and
:mod:`conductor_cli.model.ebm`; writes ``results/<study>/ebm.csv`` atomically. The optional
study block (strictly validated, :func:`parse_ebm_block`)::

    ebm:
      wind_law: cigre              # conductor_cli/model/wind_power.py, default cigre
      damping_law: foti_martinelli # conductor_cli/model/self_damping.py, default foti_martinelli
      wind_speed: [0.5, 7.0]       # [m/s]; default continuation.wind_speed, else [0.5, 7.0]
      points: 61                   # frequencies, evenly spaced in wind speed (default 61)
      attachment: free_wave        # or compliant: the damper's force moves its attachment
                                   # (model/ebm.py; default free_wave, the usual EBM)

Dampers: the study's physical ``conductor.dampers`` (a quantity not given physically comes
from the model block's group, converted back to SI). Without ``conductor.dampers`` the span
is bare (damper power 0) whatever the model block says, and the summary says so.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import pandas as pd

from conductor_cli.model.ebm import EbmDamper, EbmResult, EbmSpan, EbmStatus, solve_ebm
from conductor_cli.model.params import ParameterError
from conductor_cli.model.self_damping import DEFAULT_SELF_DAMPING_LAW, law_for_conductor
from conductor_cli.model.wind_power import DEFAULT_WIND_LAW, wind_power_law

EBM_KEYS = ("wind_law", "damping_law", "wind_speed", "points", "attachment")
#: default wind-speed range [m/s] when neither ebm.wind_speed nor continuation.wind_speed is
#: given: the usual aeolian range (a project choice, docs/ebm.md)
DEFAULT_WIND_SPEED = (0.5, 7.0)
DEFAULT_POINTS = 61


@dataclass(frozen=True)
class EbmSettings:
    wind_law: str = DEFAULT_WIND_LAW
    damping_law: str = DEFAULT_SELF_DAMPING_LAW
    wind_speed: tuple[float, float] | None = None
    points: int = DEFAULT_POINTS
    attachment: str = "free_wave"


def parse_ebm_block(data: Any, prefix: str = "ebm") -> EbmSettings:
    """Validate an ``ebm:`` mapping (None = absent). Errors: ParameterError naming the field."""
    if data is None:
        return EbmSettings()
    if not isinstance(data, Mapping):
        raise ParameterError(prefix, "must be a mapping with keys " + ", ".join(EBM_KEYS))
    for key in data:
        if key not in EBM_KEYS:
            raise ParameterError(f"{prefix}.{key}",
                                 "unknown ebm key; valid keys: " + ", ".join(EBM_KEYS))
    out: dict[str, Any] = {}
    if "wind_law" in data:
        out["wind_law"] = wind_power_law(data["wind_law"], f"{prefix}.wind_law").name
    if "damping_law" in data:
        name = data["damping_law"]
        from conductor_cli.model.self_damping import SELF_DAMPING_LAW_NAMES

        if name not in SELF_DAMPING_LAW_NAMES:
            raise ParameterError(f"{prefix}.damping_law", f"unknown self-damping law {name!r}; "
                                 "valid: " + ", ".join(SELF_DAMPING_LAW_NAMES))
        out["damping_law"] = name
    if "wind_speed" in data:
        ws = data["wind_speed"]
        if (not isinstance(ws, list) or len(ws) != 2
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in ws)
                or not (0 < ws[0] < ws[1]) or not math.isfinite(ws[1])):
            raise ParameterError(f"{prefix}.wind_speed",
                                 f"must be [low, high] in m/s with 0 < low < high; got {ws!r}")
        out["wind_speed"] = (float(ws[0]), float(ws[1]))
    if "points" in data:
        n = data["points"]
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= 10000:
            raise ParameterError(f"{prefix}.points", f"must be an integer in 1..10000; got {n!r}")
        out["points"] = n
    if "attachment" in data:
        from conductor_cli.model.ebm import ATTACHMENTS

        if data["attachment"] not in ATTACHMENTS:
            raise ParameterError(f"{prefix}.attachment", f"unknown attachment "
                                 f"{data['attachment']!r}; valid: " + ", ".join(ATTACHMENTS))
        out["attachment"] = data["attachment"]
    return EbmSettings(**out)


def _dampers(study) -> tuple[EbmDamper, ...]:
    """The physical dampers in SI (missing quantities from the model groups, converted)."""
    c = study.physical.conductor
    if not c.dampers:
        return ()
    groups = study.base_params.dampers
    r2 = c.EI / c.EA
    out = []
    for p, d in enumerate(c.dampers):
        g = groups[p]
        given = d.given()
        out.append(EbmDamper(
            x_d=given.get("x_s", g.xi_s * c.L),
            M_c=given.get("M_c", g.alpha_1 * c.m * c.L),
            M_d=given.get("M_d", g.alpha_2 * c.m * c.L),
            K=given.get("K", g.k * c.EI / c.L**3),
            K3=given.get("K3", g.gamma * c.EI / (c.L**3 * r2)),
            C_d=given.get("C_d", g.c_d * math.sqrt(c.m * c.EI) / c.L),
        ))
    return tuple(out)


def _settings(study, raw_block: Any, wind_law: str | None, damping_law: str | None):
    settings = parse_ebm_block(raw_block)
    if wind_law is not None:
        settings = replace(settings, wind_law=wind_power_law(wind_law, "--wind-law").name)
    if damping_law is not None:
        settings = replace(settings, damping_law=damping_law)
    return settings


def run_ebm(study, raw_block: Any = None, *, wind_law: str | None = None,
            damping_law: str | None = None) -> tuple[EbmResult, dict[str, Any]]:
    """The EBM of a physical study; (result, context for the summary). ParameterError on bad
    law names (``--wind-law``/``--damping-law`` or the ebm block) or missing conductor data."""
    if study.physical is None or study.physical.conductor is None:
        raise ParameterError("conductor", "the energy balance needs a conductor: block "
                             "(docs/engineering.md, docs/ebm.md)")
    settings = _settings(study, raw_block, wind_law, damping_law)
    c = study.physical.conductor
    field = "--damping-law" if damping_law is not None else "ebm.damping_law"
    damping = law_for_conductor(settings.damping_law, c, field)
    wind = wind_power_law(settings.wind_law)
    speeds = settings.wind_speed or study.wind_speed_range or DEFAULT_WIND_SPEED
    n = settings.points
    lo, hi = speeds
    v = [lo] if n == 1 else [lo + (hi - lo) * i / (n - 1) for i in range(n)]
    st = study.physical.wind.strouhal
    f = [st * vi / c.D for vi in v]
    span = EbmSpan(L=c.L, T=c.T, m=c.m, EI=c.EI, D=c.D)
    dampers = _dampers(study)
    result = solve_ebm(f, span, wind, damping, dampers, strouhal=st,
                       attachment=settings.attachment)
    context = {"wind": wind, "damping": damping, "dampers": dampers, "span": span,
               "strouhal": st, "attachment": settings.attachment}
    return result, context


def result_frame(result: EbmResult) -> pd.DataFrame:
    return pd.DataFrame(result.columns())


def write_ebm_csv(result: EbmResult, out_dir: str | Path) -> Path:
    from conductor_cli.study.io import write_csv

    return write_csv(Path(out_dir) / "ebm.csv", result_frame(result))


def summary_lines(study, result: EbmResult, context: Mapping[str, Any]) -> list[str]:
    span = context["span"]
    lines = [
        f"energy balance of {study.name}: L = {span.L:g} m, T = {span.T:g} N, "
        f"D = {span.D * 1e3:g} mm, m = {span.m:g} kg/m, EI = {span.EI:g} N m^2, "
        f"St = {context['strouhal']:g}",
        f"wind law: {result.wind_law} ({context['wind'].label}); self-damping law: "
        f"{result.damping_law}",
        f"dampers: {len(context['dampers'])} (attachment: {context.get('attachment', 'free_wave')})"
        if context["dampers"]
        else "dampers: none (bare span; conductor.dampers not given)",
        f"{'V m/s':>7} {'f Hz':>8} {'y_max mm':>10} {'y/D':>7}  status",
    ]
    for i in range(len(result.frequency_hz)):
        y = result.y_max[i]
        ytxt = f"{1e3 * y:10.4g}" if math.isfinite(y) else f"{'-':>10}"
        ddtxt = f"{result.y_over_d[i]:7.3f}" if math.isfinite(y) else f"{'-':>7}"
        lines.append(f"{result.wind_speed[i]:7.3f} {result.frequency_hz[i]:8.3f} {ytxt} "
                     f"{ddtxt}  {result.status[i].value}")
    bad = [s for s in result.status if s is not EbmStatus.OK]
    if bad:
        lines.append(f"warning: {len(bad)} of {len(result.status)} frequencies are not ok "
                     f"({sum(s is EbmStatus.OUTSIDE_LAW_RANGE for s in bad)} outside the wind "
                     f"law's fitted y/D range, {sum(s is EbmStatus.NO_BALANCE for s in bad)} "
                     "without a balance)")
    return lines


__all__ = [
    "DEFAULT_POINTS",
    "DEFAULT_WIND_SPEED",
    "EBM_KEYS",
    "EbmSettings",
    "parse_ebm_block",
    "result_frame",
    "run_ebm",
    "summary_lines",
    "write_ebm_csv",
]
