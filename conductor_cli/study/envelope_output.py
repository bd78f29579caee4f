"""The outputs of ``conductor envelope`` in ``results/<study>/`` (docs/engineering.md,
"The aeolian envelope"), written after the per-mode jobs by the runner's output stage:

    modes/<j>.csv     each mode's branches (written by the runner as each job finishes), with
                      the engineering columns and ``clamp_amplitude``
    envelope.csv      per wind speed of the grid (envelope.grid_step), one row per stable orbit
                      that exists there (ENVELOPE_COLUMNS), or one row with mode empty when none
    fatigue.csv       the Miner bins (with envelope.weibull or envelope.hours)
    envelope.png      amplitude, strain and stress against wind speed (per-mode branches thin,
                      stable solid, unstable dashed; the envelope bold; the EBM curve; the
                      150 microstrain criterion; the CIGRE safe border line)
    envelope.json     the summary: modes and their statuses, maxima, damage, screening

**Orbits on the grid.** A branch is a polyline in (V, quantities) in continuation order.
Each segment [V_a, V_b] (half open at its end, so a branch passing a speed once counts once
and a fold point once) gives, at each grid speed V inside it, the orbit interpolated
linearly in V; it is stable when the segment's end nearer to V is stable (a bifurcation
point, never 'stable', defers to the other end). The clamp stresses and strain are computed
from the interpolated y_max and frequency (model/bending.py).

**Flags.** At each grid speed: ``orbits`` = number of stable orbits, ``modes`` = number of
distinct modes among them, ``coexisting`` = orbits > 1 (hysteresis), ``between_modes`` =
modes > 1 (hysteresis between modes), ``envelope`` marks the orbit with the largest y_max.

**Statuses** (per mode, in envelope.json and the summary): the job's status (ok, incomplete,
failed), ``no_stable_orbit`` when the mode has none in its range, ``range_truncated`` when
a stable orbit at an end of the mode's range (not a band edge) still has more than
TRUNCATION_FRACTION of the mode's largest amplitude (its lock-in goes on beyond the range:
raise envelope.margin). The envelope's status is ``ok`` only when every mode is ``ok``, or
``no_stable_orbit`` (a mode that does not lock in), and every grid speed with hours has a
stable orbit.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from conductor_cli.study.cache import content_record
from conductor_cli.study.io import csv_text, write_json, write_text

ENVELOPE_CSV = "envelope.csv"
FATIGUE_CSV = "fatigue.csv"
ENVELOPE_JSON = "envelope.json"
ENVELOPE_PNG = "envelope.png"
OUTPUT_FILES = (ENVELOPE_CSV, FATIGUE_CSV, ENVELOPE_JSON, ENVELOPE_PNG)
#: quantities interpolated along a branch (engineering units), then the derived ones
INTERPOLATED = ("frequency_hz", "amplitude_mm", "damper_stroke_mm", "clamp_motion_mm")
ENVELOPE_COLUMNS = (
    "wind_speed", "mode", "branch", "frequency_hz", "y_max_mm", "y_over_D",
    "stress_fymax_mpa", "stress_ps_mpa", "microstrain_pp", "damper_stroke_mm",
    "clamp_motion_mm", "ebm_y_max_mm", "orbits", "modes", "coexisting", "between_modes",
    "envelope",
)
#: a stable orbit at an inner range end above this fraction of the mode's largest
#: amplitude marks the mode range_truncated (module docs; a chosen threshold)
TRUNCATION_FRACTION = 0.1


# -- per-mode frames ------------------------------------------------------------------------
def prepare_mode_frame(frame: pd.DataFrame, engineering: dict[str, Any]) -> pd.DataFrame:
    """A mode's CSV frame with ``clamp_motion_mm`` (r * clamp_amplitude) added."""
    out = frame.copy()
    if "clamp_amplitude" in out.columns:
        out["clamp_motion_mm"] = 1e3 * engineering["r"] * out["clamp_amplitude"].astype(float)
    else:
        out["clamp_motion_mm"] = np.nan
    if "damper_stroke_mm" not in out.columns:
        out["damper_stroke_mm"] = np.nan
    return out


def _segment_rows(v: np.ndarray, q: np.ndarray, stable: np.ndarray, boundary: np.ndarray,
                  grid: np.ndarray):
    """(grid index, interpolated quantities, stable) of every grid speed on every segment."""
    idx, vals, stab = [], [], []
    last = len(v) - 2
    for k in range(len(v) - 1):
        a, b = v[k], v[k + 1]
        lo, hi = (a, b) if a <= b else (b, a)
        i0, i1 = np.searchsorted(grid, lo, "left"), np.searchsorted(grid, hi, "right")
        if i1 <= i0:
            continue
        g = grid[i0:i1]
        keep = g != b if k < last else np.ones(g.size, bool)  # half open (module docs)
        g = g[keep]
        if g.size == 0:
            continue
        t = (g - a) / (b - a) if b != a else np.zeros(g.size)
        vals.append(q[k][None, :] + t[:, None] * (q[k + 1] - q[k])[None, :])
        near_a = t < 0.5
        s = np.where(near_a, np.where(boundary[k], stable[k + 1], stable[k]),
                     np.where(boundary[k + 1], stable[k], stable[k + 1]))
        stab.append(s)
        idx.append(np.arange(i0, i1)[keep])
    if not idx:
        return np.zeros(0, int), np.zeros((0, q.shape[1])), np.zeros(0, bool)
    return np.concatenate(idx), np.concatenate(vals), np.concatenate(stab)


def _orbit_rows(frame: pd.DataFrame, grid: np.ndarray):
    """(grid index, branch, interpolated quantities) of the stable orbits of each of one
    mode's branches at the grid speeds, branch by branch (module docs)."""
    for branch_id, b in frame.groupby("branch", sort=True):
        v = b["wind_speed"].to_numpy(float)
        q = b[list(INTERPOLATED)].to_numpy(float)
        stable = b["stable"].astype(str).str.lower().eq("true").to_numpy()
        boundary = (b["stability"].astype(str) == "boundary").to_numpy()
        gi, vals, stab = _segment_rows(v, q, stable, boundary, grid)
        if gi.size and np.any(stab):
            yield gi[stab], int(branch_id), vals[stab]


def _orbits_frame(rows) -> pd.DataFrame:
    """The frame of :func:`orbits_on_grid` from (grid index, mode, branch, quantities)
    rows, in their order."""
    if not rows:
        return pd.DataFrame(columns=["grid_index", "mode", "branch", *INTERPOLATED])
    df = pd.DataFrame(np.concatenate([v for *_, v in rows]), columns=list(INTERPOLATED))
    df.insert(0, "grid_index", np.concatenate([gi for gi, *_ in rows]))
    df.insert(1, "mode", np.concatenate([np.full(gi.size, m, dtype=np.int64)
                                          for gi, m, *_ in rows]))
    df.insert(2, "branch", np.concatenate([np.full(gi.size, b, dtype=np.int64)
                                            for gi, _, b, _ in rows]))
    return df


def orbits_on_grid(frame: pd.DataFrame, grid: np.ndarray, mode: int) -> pd.DataFrame:
    """The stable orbits of one mode's branches at the grid speeds (module docs)."""
    return _orbits_frame([(gi, mode, b, v) for gi, b, v in _orbit_rows(frame, grid)])


# -- the envelope table ---------------------------------------------------------------------
def envelope_table(mode_frames: dict[int, pd.DataFrame], grid: np.ndarray, D: float,
                   clamp, ebm_y_mm: np.ndarray | None) -> pd.DataFrame:
    """ENVELOPE_COLUMNS: every stable orbit at every grid speed (module docs). ``clamp`` is a
    bending.ClampConductor (None: stress and strain columns empty); ``ebm_y_mm`` the EBM
    amplitude at each grid speed (None: empty)."""
    df = _orbits_frame([(gi, j, b, v) for j, f in sorted(mode_frames.items())
                        for gi, b, v in _orbit_rows(f, grid)])  # (one frame for all modes)
    missing = np.setdiff1d(np.arange(grid.size), df["grid_index"].to_numpy(int))
    if missing.size:
        empty = pd.DataFrame({"grid_index": missing, "mode": pd.NA, "branch": pd.NA})
        df = pd.concat([df, empty], ignore_index=True) if len(df) else empty
    df = df.reindex(columns=["grid_index", "mode", "branch", *INTERPOLATED])
    df = df.sort_values(["grid_index", "mode", "branch"], kind="stable",
                        na_position="last").reset_index(drop=True)
    gi = df["grid_index"].to_numpy(int)
    out = pd.DataFrame({"wind_speed": grid[gi], "mode": df["mode"].astype("Int64"),
                        "branch": df["branch"].astype("Int64")})
    y_mm = pd.to_numeric(df["amplitude_mm"], errors="coerce").to_numpy(float)
    f_hz = pd.to_numeric(df["frequency_hz"], errors="coerce").to_numpy(float)
    out["frequency_hz"] = f_hz
    out["y_max_mm"] = y_mm
    out["y_over_D"] = 1e-3 * y_mm / D
    for col in ("stress_fymax_mpa", "stress_ps_mpa", "microstrain_pp"):
        out[col] = np.nan
    if clamp is not None and np.any(np.isfinite(f_hz)):
        from conductor_cli.model.bending import clamp_bending

        ok = np.isfinite(f_hz) & (f_hz > 0)
        bend = clamp_bending(1e-3 * y_mm[ok], f_hz[ok], clamp)
        out.loc[ok, "stress_fymax_mpa"] = bend.stress_fymax / 1e6
        out.loc[ok, "stress_ps_mpa"] = bend.stress_ps / 1e6
        out.loc[ok, "microstrain_pp"] = bend.microstrain_peak_to_peak
    out["damper_stroke_mm"] = pd.to_numeric(df["damper_stroke_mm"], errors="coerce")
    out["clamp_motion_mm"] = pd.to_numeric(df["clamp_motion_mm"], errors="coerce")
    out["ebm_y_max_mm"] = ebm_y_mm[gi] if ebm_y_mm is not None else np.nan
    return _flags(out, gi)


def _flags(out: pd.DataFrame, gi: np.ndarray) -> pd.DataFrame:
    has = out["mode"].notna().to_numpy()
    counts = pd.Series(has.astype(int)).groupby(gi).transform("sum").to_numpy()
    modes = (out.assign(_g=gi).loc[has].groupby("_g")["mode"].nunique()
             .reindex(np.unique(gi), fill_value=0))
    out["orbits"] = counts
    out["modes"] = modes.reindex(gi).to_numpy()
    out["coexisting"] = counts > 1
    out["between_modes"] = out["modes"].to_numpy() > 1
    y = out["y_max_mm"].to_numpy(float)
    top = pd.Series(np.where(has, y, -np.inf)).groupby(gi).transform("max").to_numpy()
    first = ~pd.Series(has & (y == top)).groupby(gi).cumsum().gt(1).to_numpy()
    out["envelope"] = has & (y == top) & first
    return out.loc[:, list(ENVELOPE_COLUMNS)]


def envelope_maximum(table: pd.DataFrame) -> pd.DataFrame:
    """The envelope rows (one per grid speed with a stable orbit: the largest y_max)."""
    return table.loc[table["envelope"].astype(bool)]


# -- mode statuses --------------------------------------------------------------------------
def truncated_ends(frame: pd.DataFrame, omega_s_range: tuple[float, float],
                   band: tuple[float, float]) -> list[tuple[float, float, bool]]:
    """(omega_s, y_max mm, growing) of the largest stable orbit at each inner end of a mode's
    range (not a band edge) whose amplitude exceeds TRUNCATION_FRACTION of the mode's largest
    stable amplitude: where its lock-in goes on beyond the range. ``growing``: that orbit's
    branch rises towards the end (its stable neighbour on the branch, inside the range, is
    smaller), so its continuation beyond the range may rise further."""
    stable = frame["stable"].astype(str).str.lower().eq("true").to_numpy()
    if not len(frame) or not stable.any():
        return []
    amp = frame["displacement_max"].to_numpy(float)
    mm = (frame["amplitude_mm"].to_numpy(float) if "amplitude_mm" in frame
          else np.full(len(frame), np.nan))
    peak = float(np.nanmax(np.where(stable, amp, np.nan)))
    ws = frame["omega_s"].to_numpy(float)
    out = []
    for end, edge in zip(omega_s_range, band, strict=True):
        if abs(end - edge) <= 1e-9 * edge:
            continue  # a band edge: the envelope stops there anyway
        at_end = stable & (np.abs(ws - end) <= 1e-7 * end)
        if np.any(at_end) and np.max(amp[at_end]) > TRUNCATION_FRACTION * peak:
            k = int(np.flatnonzero(at_end)[np.argmax(amp[at_end])])
            out.append((float(end), float(mm[k]), _rises_to_end(frame, k, stable, amp)))
    return out


def _rises_to_end(frame: pd.DataFrame, k: int, stable: np.ndarray, amp: np.ndarray) -> bool:
    """True when the branch point k (at a range end) is larger than its stable neighbour on
    the same branch (or when it has none: nothing says it falls)."""
    branch = frame["branch"].to_numpy() if "branch" in frame else np.zeros(len(frame))
    for n in (k - 1, k + 1):
        if 0 <= n < len(frame) and branch[n] == branch[k] and stable[n]:
            return bool(amp[k] > amp[n])
    return True


def mode_status(entry: dict[str, Any], frame: pd.DataFrame | None,
                omega_s_range: tuple[float, float], band: tuple[float, float]) -> str:
    """A mode's status (module docs)."""
    if entry.get("status") == "failed" or frame is None:
        return str(entry.get("status", "failed"))
    stable = frame["stable"].astype(str).str.lower().eq("true") if len(frame) else []
    if not len(frame) or not np.any(stable):
        return "no_stable_orbit" if entry.get("status") == "ok" else str(entry["status"])
    if truncated_ends(frame, omega_s_range, band):
        return "range_truncated"
    return str(entry.get("status", "ok"))


def tail_below_envelope(j: int, ends: list[tuple[float, float, bool]],
                        speed_range: tuple[float, float], table: pd.DataFrame) -> bool:
    """True when at each truncated end (V_end m/s, y_max mm, growing) of mode j the branch
    falls towards the end and another mode has a stable orbit at least as large at the grid
    speed nearest to V_end inside the mode's ``speed_range``: the envelope maximum there does
    not rest on mode j, and the part of its lock-in beyond the range, falling, leaves the
    maximum as it is. A branch rising towards an end is never below (with the calibrated
    wake the lock-in families grow towards lower speeds: docs/engineering.md Sec. 8)."""
    if table is None or not len(table) or not ends:
        return False
    grid = np.unique(table["wind_speed"].to_numpy(float))
    lo, hi = sorted(speed_range)
    inside = grid[(grid >= lo - 1e-9) & (grid <= hi + 1e-9)]
    if not inside.size:
        return False
    speeds = table["wind_speed"].to_numpy(float)
    for v_end, end_mm, growing in ends:
        if growing:
            return False  # its continuation beyond the end may rise above the others
        v = inside[np.argmin(np.abs(inside - v_end))]
        rows = table.loc[np.abs(speeds - v) <= 1e-9]
        others = pd.to_numeric(rows.loc[rows["mode"] != j, "y_max_mm"], errors="coerce")
        if not others.notna().any() or float(others.max()) < end_mm:
            return False
    return True


CLEAN_MODE_STATUSES = ("ok", "no_stable_orbit")


# -- the output stage -----------------------------------------------------------------------
def _ebm_on_grid(study, grid: np.ndarray) -> tuple[np.ndarray | None, str]:
    """The EBM y_max [mm] at each grid speed's shedding frequency f = St V / D, with the
    study's ebm: laws; (None, reason) when it cannot be computed."""
    from conductor_cli.model.ebm import EbmSpan, solve_ebm
    from conductor_cli.model.self_damping import law_for_conductor
    from conductor_cli.model.wind_power import wind_power_law
    from conductor_cli.study.ebm_report import _dampers

    env, c = study.envelope, study.physical.conductor
    st = study.physical.wind.strouhal
    try:
        damping = law_for_conductor(env.ebm.damping_law, c, "ebm.damping_law")
        res = solve_ebm(st * grid / c.D, EbmSpan(L=c.L, T=c.T, m=c.m, EI=c.EI, D=c.D),
                        wind_power_law(env.ebm.wind_law), damping, _dampers(study),
                        strouhal=st, attachment=env.ebm.attachment)
    except Exception as err:  # noqa: BLE001 - a missing EBM input is reported, not fatal
        return None, f"no EBM column: {err}"
    return 1e3 * res.y_max, f"EBM: {env.ebm.wind_law} wind power, {env.ebm.damping_law} " \
                            f"self-damping, {env.ebm.attachment} attachment, at f = St V/D"


def write_envelope_outputs(ctx) -> None:
    """Write envelope.csv, fatigue.csv, envelope.png and envelope.json (module docs) and record
    them in ``ctx.files``/``ctx.paths``."""
    from conductor_cli.study.envelope_fatigue import envelope_damage, fatigue_frame
    from conductor_cli.study.screen_report import clamp_conductor

    study = ctx.study
    env, c = study.envelope, study.physical.conductor
    grid = env.grid()
    frames = _mode_frames(ctx)
    ebm_y, ebm_note = _ebm_on_grid(study, grid)
    clamp = clamp_conductor(c)
    table = envelope_table(frames, grid, c.D, clamp, ebm_y)
    _write(ctx, ENVELOPE_CSV, csv_text(table))
    damage, bins = envelope_damage(table, env, c)
    if bins is not None:
        _write(ctx, FATIGUE_CSV, csv_text(fatigue_frame(damage, bins)))
    summary = envelope_summary(study, table, frames, ctx.entries, damage, bins,
                               [ebm_note] + ([] if clamp else
                                             ["no clamp stress: the conductor needs "
                                              "wire_diameter and wire_modulus"]))
    if ctx.plot:
        from conductor_cli.study.envelope_plot import plot_envelope

        path = plot_envelope(frames, table, ebm_y, grid, study, ctx.out_dir / ENVELOPE_PNG)
        ctx.files[path.name] = content_record(path.read_bytes())
        ctx.paths.append(path)
    path = ctx.out_dir / ENVELOPE_JSON
    write_json(path, summary)
    ctx.files[path.name] = content_record(path.read_bytes())
    ctx.paths.append(path)


def _write(ctx, name: str, text: str) -> None:
    path = ctx.out_dir / name
    write_text(path, text)
    ctx.files[name] = content_record(text.encode("utf-8"), rows=text.count("\n") - 1)
    ctx.paths.append(path)


def _mode_frames(ctx) -> dict[int, pd.DataFrame]:
    """Each finished mode's frame (the values as the CSVs have them), keyed by j: the rows of
    branches.csv as written (``ctx.combined_text``, the same formatted values as each mode's
    CSV) read back once and split by mode, or, without that text, each frame formatted and
    read back."""
    import io

    from conductor_cli.study.io import read_branches_csv

    if ctx.combined_text:
        table = read_branches_csv(io.StringIO(ctx.combined_text))
        parts = ((int(j), part.reset_index(drop=True))
                 for j, part in table.groupby("lock_in_mode", sort=False))
    else:
        parts = ((int(f["lock_in_mode"].iloc[0]), read_branches_csv(io.StringIO(csv_text(f))))
                 for f in ctx.frames if len(f))
    return {j: prepare_mode_frame(frame, ctx.study.engineering) for j, frame in parts}


def envelope_summary(study, table, frames, entries, damage, bins, notes) -> dict[str, Any]:
    """The content of envelope.json (module docs)."""
    from conductor_cli.study.envelope_fatigue import damage_summary
    from conductor_cli.study.screen_report import screening_verdicts

    env = study.envelope
    modes = []
    max_ok = True  # the maximum rests on no mode's truncated end and no mode is unclean
    for point, entry in zip(study.points, entries, strict=True):
        j = int(point.values["lock_in_mode"])
        frame = frames.get(j)
        status = mode_status(entry, frame, point.omega_s_range, study.omega_s_range)
        speeds = _speeds(study, point.omega_s_range)
        mode = {"j": j, "status": status, "csv": entry.get("csv"), "wind_speed": speeds,
                "reason": entry.get("reason", "")}
        window = ((entry.get("families") or {}).get("basis") or {}).get("orbit_window")
        if window:
            mode["window"] = window.get("window")
        if status == "range_truncated":
            ends = [(float(_speeds(study, (w, w))[0]), mm, up) for w, mm, up in
                    truncated_ends(frame, point.omega_s_range, study.omega_s_range)]
            mode["tail_below_envelope"] = tail_below_envelope(j, ends, tuple(speeds), table)
            # the job's own status under the truncation: clean or not for the maximum
            own = str(entry.get("status", "ok"))
            max_ok &= mode["tail_below_envelope"] and own in CLEAN_MODE_STATUSES
        else:
            max_ok &= status in CLEAN_MODE_STATUSES
        modes.append(mode)
    top = envelope_maximum(table)
    no_orbit = int((table["orbits"] == 0).sum())
    bad = [m for m in modes if m["status"] not in CLEAN_MODE_STATUSES]
    dmg = damage_summary(damage, bins) if damage is not None else None
    status = "ok" if not bad and not no_orbit else "incomplete"
    if any(m["status"] == "failed" for m in modes):
        status = "failed"
    maximum = ("ok" if max_ok and not no_orbit
               else "failed" if status == "failed" else "incomplete")
    return {
        "study": study.name, "status": status, "maximum_status": maximum,
        "band_m_s": list(env.wind_speed), "grid_step_m_s": env.grid_step,
        "mode_window": env.mode_window, "window_centre": env.window_centre,
        "margin": env.margin,
        "modes": modes, "modes_not_ok": [m["j"] for m in bad],
        "grid_speeds": int(table["wind_speed"].nunique()),
        "grid_speeds_without_stable_orbit": no_orbit,
        "grid_speeds_with_coexisting_orbits": int(
            table.loc[table["coexisting"], "wind_speed"].nunique()),
        "grid_speeds_with_orbits_of_several_modes": int(
            table.loc[table["between_modes"], "wind_speed"].nunique()),
        "max_y_mm": _max_row(top, "y_max_mm"),
        "max_microstrain_pp": _max_row(top, "microstrain_pp", table),
        "strain_limit": env.strain_limit,
        "grid_speeds_over_strain_limit": int(
            table.loc[table["microstrain_pp"] > env.strain_limit, "wind_speed"].nunique()),
        "fatigue": dmg,
        "screening": [v.lines() for v in screening_verdicts(study.physical.conductor)],
        "notes": [n for n in notes if n],
    }


def _mode_list(js: list[int]) -> str:
    """Mode numbers as runs: 27-30, 33, 40-41."""
    runs, start = [], None
    for k, j in enumerate(js):
        if start is None:
            start = j
        if k + 1 == len(js) or js[k + 1] != j + 1:
            runs.append(str(start) if start == j else f"{start}-{j}")
            start = None
    return ", ".join(runs)


def _speeds(study, omega_s_range) -> list[float]:
    from conductor_cli.model.physical import speed_from_omega_s

    c, st = study.physical.conductor, study.physical.wind.strouhal
    return [float(speed_from_omega_s(w, c, st)) for w in omega_s_range]


def _max_row(top: pd.DataFrame, col: str, table: pd.DataFrame | None = None):
    """{value, wind_speed, mode, frequency_hz} of the largest ``col`` (over every stable
    orbit of ``table`` when given, else over the envelope rows); None if there is none."""
    src = table if table is not None else top
    vals = pd.to_numeric(src[col], errors="coerce")
    if not np.any(np.isfinite(vals)):
        return None
    k = int(np.nanargmax(vals.to_numpy(float)))
    row = src.iloc[k]
    return {"value": float(row[col]), "wind_speed": float(row["wind_speed"]),
            "mode": int(row["mode"]), "frequency_hz": float(row["frequency_hz"])}


def summary_lines(summary: dict[str, Any]) -> list[str]:
    """What the command prints after the run (from envelope.json)."""
    lines = [f"envelope {summary['study']}: status {summary['status']} (maximum "
             f"{summary.get('maximum_status', summary['status'])}); "
             f"{len(summary['modes'])} modes, {summary['grid_speeds']} wind speeds "
             f"{summary['band_m_s'][0]:g}..{summary['band_m_s'][1]:g} m/s "
             f"(step {summary['grid_step_m_s']:g})"]
    for key, label, unit in (("max_y_mm", "largest amplitude", "mm"),
                             ("max_microstrain_pp", "largest strain", "microstrain p-p")):
        m = summary.get(key)
        if m:
            lines.append(f"{label} {m['value']:.4g} {unit} at {m['wind_speed']:.4g} m/s "
                         f"(mode {m['mode']}, {m['frequency_hz']:.4g} Hz)")
    lines.append(f"wind speeds over the {summary['strain_limit']:g} microstrain criterion: "
                 f"{summary['grid_speeds_over_strain_limit']}; with coexisting stable orbits: "
                 f"{summary['grid_speeds_with_coexisting_orbits']} (of several modes: "
                 f"{summary['grid_speeds_with_orbits_of_several_modes']}); without a stable "
                 f"orbit: {summary['grid_speeds_without_stable_orbit']}")
    bad = [m for m in summary["modes"] if m["status"] not in CLEAN_MODE_STATUSES]
    tails = [m["j"] for m in bad if m["status"] == "range_truncated"
             and m.get("tail_below_envelope") and not m.get("reason")]
    if tails:
        lines.append(f"note: {len(tails)} modes lock in beyond their range below other modes' "
                     f"orbits (range_truncated, tail below the envelope: the maximum stands, "
                     f"the coexisting orbits beyond are not listed): "
                     f"{_mode_list(tails)}")
    for m in bad:
        if m["j"] in tails:
            continue
        lines.append(f"warning: mode {m['j']}: {m['status']}"
                     + (f" ({m['reason']})" if m.get("reason") else ""))
    dmg = summary.get("fatigue")
    if dmg:
        years = dmg["years_to_limit"]
        lines.append(f"Miner damage {dmg['damage_per_year']:.4g} per year "
                     f"({dmg['distribution']}); "
                     f"{'inf' if years is None else format(years, '.4g')} years to damage "
                     f"{dmg['damage_limit']:g}; status {dmg['status']}")
    for verdict in summary["screening"]:
        lines.extend(verdict)
    lines.extend(f"note: {n}" for n in summary["notes"])
    return lines


__all__ = [
    "ENVELOPE_COLUMNS",
    "envelope_maximum",
    "envelope_summary",
    "envelope_table",
    "mode_status",
    "orbits_on_grid",
    "summary_lines",
    "write_envelope_outputs",
]
