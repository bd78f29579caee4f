"""envelope.png: amplitude, clamp strain and clamp stress against wind speed (study
envelope_output.py). Each mode's branches are thin lines (stable solid, unstable dashed), the
envelope (largest stable orbit at each grid speed) bold, the EBM amplitude beside it, the
strain criterion and the CIGRE safe border line (at conductor.fatigue_cycles) as horizontal
lines.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from conductor_cli.study.plotting import PNG_KWARGS, plt


def _runs(stable: np.ndarray):
    """(start, stop) index pairs of the runs of equal stability (joined at their ends)."""
    cut = np.nonzero(stable[1:] != stable[:-1])[0] + 1
    edges = np.concatenate([[0], cut, [stable.size]])
    return [(int(a), int(min(b + 1, stable.size))) for a, b in zip(edges[:-1], edges[1:],
                                                                    strict=True)]


def _branch_arrays(frames: dict[int, pd.DataFrame]) -> list[tuple[np.ndarray, ...]]:
    """(wind speed, amplitude mm, frequency Hz, stable) of every branch of every mode, in
    mode then branch order: read once for the three panels."""
    out = []
    for _, frame in sorted(frames.items()):
        for _, b in frame.groupby("branch", sort=True):
            f = (b["frequency_hz"].to_numpy(float) if "frequency_hz" in b
                 else np.full(len(b), np.nan))
            out.append((b["wind_speed"].to_numpy(float), b["amplitude_mm"].to_numpy(float), f,
                        b["stable"].astype(str).str.lower().eq("true").to_numpy()))
    return out


def _branch_lines(ax, branches: list[tuple[np.ndarray, ...]], ycol: str, clamp) -> None:
    """Every mode's branches (:func:`_branch_arrays`) as thin grey lines, its stable runs
    solid and its unstable runs dashed: two line collections (one artist each instead of one
    per run: the full band's 164 modes have about a thousand runs)."""
    from matplotlib.collections import LineCollection

    from conductor_cli.model.bending import clamp_bending

    runs: dict[bool, list[np.ndarray]] = {True: [], False: []}
    for v, y, f, stable in branches:
        if ycol != "amplitude_mm":
            if clamp is None:
                return
            bend = clamp_bending(1e-3 * y, np.where(f > 0, f, np.nan), clamp)
            y = (bend.microstrain_peak_to_peak if ycol == "microstrain_pp"
                 else bend.stress_ps / 1e6)
        for a, z in _runs(stable):
            runs[bool(stable[a])].append(np.column_stack([v[a:z], y[a:z]]))
    for stable, segments in runs.items():
        if segments:
            ax.add_collection(LineCollection(segments, linewidths=0.5, colors="0.55",
                                             linestyles="-" if stable else "--"))
    ax.autoscale_view()


def plot_envelope(frames, table: pd.DataFrame, ebm_y_mm, grid, study, path: Path) -> Path:
    """Draw and write envelope.png atomically (module docs); returns the path."""
    from conductor_cli.model.fatigue import safe_border_line
    from conductor_cli.study.io import atomic_path
    from conductor_cli.study.screen_report import clamp_conductor

    c = study.physical.conductor
    clamp = clamp_conductor(c)
    top = table.loc[table["envelope"].astype(bool)]
    panels = [("amplitude_mm", "y_max [mm]"), ("microstrain_pp", "strain [microstrain p-p]"),
              ("stress_ps_mpa", "Poffenberger-Swart stress [MPa]")]
    fig, axes = plt.subplots(3, 1, figsize=(9, 10), sharex=True)
    branches = _branch_arrays(frames)
    for ax, (col, label) in zip(axes, panels, strict=True):
        _branch_lines(ax, branches, col, clamp)
        ycol = "y_max_mm" if col == "amplitude_mm" else col
        env_y = np.full(grid.size, np.nan)
        idx = np.searchsorted(grid, top["wind_speed"].to_numpy(float))
        env_y[np.clip(idx, 0, grid.size - 1)] = pd.to_numeric(top[ycol], errors="coerce")
        ax.plot(grid, env_y, lw=2.0, color="C0", label="envelope (largest stable orbit)")
        ax.set_ylabel(label)
        ax.grid(True, lw=0.3)
    if ebm_y_mm is not None:
        axes[0].plot(grid, ebm_y_mm, lw=1.2, color="C3", label="EBM")
    axes[1].axhline(study.envelope.strain_limit, color="C1", lw=1.2,
                    label=f"{study.envelope.strain_limit:g} microstrain criterion")
    if c.aluminium_layers is not None:
        axes[2].axhline(safe_border_line(c.fatigue_cycles, c.aluminium_layers), color="C1",
                        lw=1.2, label=f"CIGRE safe border line at {c.fatigue_cycles:.3g} "
                        "cycles")
    for ax in axes:
        ax.legend(fontsize=7, loc="upper left")
    axes[-1].set_xlabel("wind speed [m/s]")
    axes[0].set_title(study.description or study.name, fontsize=9)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, **{**PNG_KWARGS, "dpi": 150})
    plt.close(fig)
    return path


__all__ = ["plot_envelope"]
