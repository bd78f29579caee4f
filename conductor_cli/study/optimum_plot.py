"""The plot of ``conductor optimise``: the objective against the optimised key (one key: the
evaluations as a curve, scan points and the local search marked) or the evaluated points in
the plane of the two keys (colour = objective); the optimum marked; the peak curve when
it was computed. PNG + SVG."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from conductor_cli.study.plotting import PAPER_SIZE, SYMBOLS, plt, save_figure


def _label(key: str) -> str:
    name = key.rsplit(".", 1)[-1]
    return f"${SYMBOLS[name]}$ ({key})" if name in SYMBOLS else key


def _one_key(ax, evals: pd.DataFrame, key: str, optimum: dict, objective: str,
             curve=None, best_value: float | None = None) -> None:
    finite = evals[evals["objective"] < float("inf")]
    whole = finite[finite["modes"] == "all"] if "modes" in finite else finite
    line = finite if len(whole) == len(finite) else finite[finite["modes"] != "all"]
    ax.plot(line[key], line["objective"], color="0.4", lw=1.0, zorder=1)
    if len(whole) < len(finite):  # a search on candidate modes: its whole envelopes
        ax.plot(whole[key], whole["objective"], ls="none", marker="s", mfc="none",
                color="k", label="whole envelope", zorder=4)
    if curve:
        ax.plot([c[0] for c in curve], [c[1] for c in curve], color="tab:orange", lw=2.0,
                alpha=0.6, zorder=0, label="peak curve (extended system)")
    for stage, style in (("scan", dict(marker="o", color="tab:blue")),
                         ("search", dict(marker=".", color="tab:green")),
                         ("tolerance", dict(marker="x", color="tab:purple"))):
        sub = finite[finite["stage"] == stage]
        if len(sub):
            ax.plot(sub[key], sub["objective"], ls="none", label=stage, **style)
    if best_value is None:
        best_value = float(finite.loc[finite["objective"].idxmin(), "objective"])
    ax.plot([optimum[key]], [best_value], ls="none", marker="*", ms=12,
            color="tab:red", label="optimum", zorder=5)
    ax.set_xlabel(_label(key))
    ax.set_ylabel(objective)


def _two_keys(fig, ax, evals: pd.DataFrame, keys: list[str], optimum: dict,
              objective: str) -> None:
    finite = evals[evals["objective"] < float("inf")]
    sc = ax.scatter(finite[keys[0]], finite[keys[1]], c=finite["objective"], cmap="viridis",
                    s=18)
    fig.colorbar(sc, ax=ax, label=objective)
    ax.plot([optimum[keys[0]]], [optimum[keys[1]]], ls="none", marker="*", ms=14,
            color="tab:red", label="optimum")
    ax.set_xlabel(_label(keys[0]))
    ax.set_ylabel(_label(keys[1]))


def write_objective_plot(evals: pd.DataFrame, optimum: dict, objective: str, stem: Path,
                         title: str = "", curve=None, best_value: float | None = None
                         ) -> list[Path]:
    """objective.png and objective.svg (module docs); ``curve``: the peak curve's
    [[p, amplitude], ...] (one key), drawn beside the evaluations; ``best_value`` the
    optimum's objective (default the lowest evaluation: a search on candidate modes has
    lower bounds below it, and its whole envelopes drawn apart)."""
    keys = list(optimum)
    with plt.rc_context({"svg.hashsalt": "conductor", "font.size": 9}):
        fig, ax = plt.subplots(figsize=PAPER_SIZE, dpi=100, layout="constrained")
        try:
            if len(keys) == 1:
                _one_key(ax, evals, keys[0], optimum, objective, curve, best_value)
            else:
                _two_keys(fig, ax, evals, keys, optimum, objective)
            ax.legend(loc="best", fontsize=8, frameon=False)
            ax.grid(True, lw=0.4, alpha=0.5)
            if title:
                ax.set_title(title, fontsize=10)
            return save_figure(fig, stem)
        finally:
            plt.close(fig)
