"""The output stage of a sweep: per-point CSVs, then a list of output functions.

``point_frame`` turns one job's branches into its CSV table: one column per swept key in
front (filled from the parameters the worker computed with, :func:`swept_value`), then
BRANCH_COLUMNS, then the extra columns in a fixed order. After the jobs, each function of
:data:`OUTPUTS` writes its files from the :class:`OutputContext` and records them in the
manifest's ``outputs.files`` (sha256 and rows); the runner writes the manifest last.

Every plot is drawn from the combined table as it reads back from ``branches.csv`` (values
rounded like the CSV), so a resumed run, whose cached points come from their CSVs, draws the
same figure, byte for byte in the SVG, as the run that computed them.
"""

from __future__ import annotations

import io
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from conductor_cli.engine.branch import BRANCH_COLUMNS
from conductor_cli.model.params import ModelParams, ParameterError
from conductor_cli.study.cache import content_record
from conductor_cli.study.engineering import order_extra_columns
from conductor_cli.study.io import csv_text, read_branches_csv, write_text
from conductor_cli.study.schema import Study

BRANCHES_CSV = "branches.csv"


def swept_value(params: ModelParams, key: str, fallback: Any) -> Any:
    """The value of swept ``key`` in the parameters a job computed with (``xi_s``,
    ``dampers.2.c_d``, ``lambda``, ...: the parameter lens ``ModelParams.value``);
    ``fallback`` for keys that are not model keys."""
    try:
        return params.value(key)
    except ParameterError:
        return fallback


def point_frame(study: Study, index: int, data: pd.DataFrame) -> pd.DataFrame:
    """The point's branches with one column per swept key in front, in a fixed column order."""
    point = study.points[index]
    keys = list(study.sweep_keys)
    extra = [c for c in data.columns if c not in BRANCH_COLUMNS and c not in keys]
    cols = axis_before_omega_s(
        [c for c in BRANCH_COLUMNS if c in data.columns] + order_extra_columns(extra),
        study.axis)
    out = data.loc[:, cols].copy()
    for pos, key in enumerate(keys):
        value = swept_value(point.params, key, point.values[key])
        out.insert(pos, key, [value] * len(out))
    return out.reset_index(drop=True)


def write_table(path: Path, frame: pd.DataFrame, text: str | None = None) -> dict[str, Any]:
    """Write ``frame`` as a deterministic CSV (``text``: its csv_text, if made already);
    return its content record (sha256, rows)."""
    text = csv_text(frame) if text is None else text
    write_text(path, text)
    return content_record(text.encode("utf-8"), rows=len(frame))


def combine(study: Study, frames: list[pd.DataFrame]) -> pd.DataFrame:
    """Concatenate per-point frames in sweep order with a fixed column order."""
    keys = list(study.sweep_keys)
    frames = [f for f in frames if len(f)]
    if not frames:
        return pd.DataFrame(columns=keys + list(BRANCH_COLUMNS))
    df = pd.concat(frames, ignore_index=True)
    extra = order_extra_columns(c for c in df.columns if c not in keys
                                and c not in BRANCH_COLUMNS)
    cols = axis_before_omega_s(keys + [c for c in BRANCH_COLUMNS if c in df.columns] + extra,
                               study.axis)
    return df.loc[:, cols]


def combined_csv_text(combined: pd.DataFrame, frames: list[pd.DataFrame],
                      texts: list[str] | None) -> str:
    """``csv_text(combined)`` for ``combined = combine(study, frames)``, from the points' own
    CSV texts where that is the same text: every non-empty frame with the combined table's
    columns, in its order, and the same dtype per column (pd.concat then keeps every dtype,
    and the CSV formats each value on its own: the combined body is the points' bodies one
    after another). Otherwise, and without ``texts``, the combined table is formatted."""
    parts = [(f, t) for f, t in zip(frames, texts or [None] * len(frames), strict=True)
             if len(f)]
    if not parts or any(t is None for _, t in parts):
        return csv_text(combined)
    cols = list(combined.columns)
    dtypes = [combined[c].dtype for c in cols]
    for frame, _ in parts:
        if list(frame.columns) != cols or list(frame.dtypes) != dtypes:
            return csv_text(combined)
    header = parts[0][1].partition("\n")[0]
    return "\n".join([header] + [t.partition("\n")[2].rstrip("\n") for _, t in parts]) + "\n"


def axis_before_omega_s(cols: list[str], axis: str) -> list[str]:
    """A parameter axis's column moved in front of ``omega_s`` (the fixed value)."""
    if axis == "omega_s" or axis not in cols or "omega_s" not in cols:
        return cols
    cols = [c for c in cols if c != axis]
    cols.insert(cols.index("omega_s"), axis)
    return cols


@dataclass
class OutputContext:
    """What the output functions need: the study, where to write, the finished points'
    frames in sweep order, whether to plot; ``files`` collects the content records and
    ``paths`` the written files in order."""

    study: Study
    out_dir: Path
    frames: list[pd.DataFrame]
    plot: bool = True
    files: dict[str, dict[str, Any]] = field(default_factory=dict)
    # the manifest's job entries (status per point), for outputs that report them
    entries: list[dict[str, Any]] = field(default_factory=list)
    paths: list[Path] = field(default_factory=list)
    combined_text: str = ""
    # each frame's CSV text as written (the point CSVs), when the runner has them
    texts: list[str] | None = None


def branches_csv(ctx: OutputContext) -> None:
    """``branches.csv``: every finished point's rows, swept keys in front."""
    combined = combine(ctx.study, ctx.frames)
    ctx.combined_text = combined_csv_text(combined, ctx.frames, ctx.texts)
    path = ctx.out_dir / BRANCHES_CSV
    data = ctx.combined_text.encode("utf-8")
    write_text(path, ctx.combined_text)
    ctx.files[BRANCHES_CSV] = content_record(data, rows=len(combined))
    ctx.paths.append(path)


def plots(ctx: OutputContext) -> None:
    """``<study>.png`` and ``<study>.svg`` from the combined table as written (see module)."""
    if not ctx.plot or ctx.study.envelope is not None:  # an envelope draws its own plots
        return
    from conductor_cli.study.plotting import plot_branches

    study = ctx.study
    table = read_branches_csv(io.StringIO(ctx.combined_text))
    paths = plot_branches(table, ctx.out_dir / study.name, x=study.plot_x,
                          title=study.description or study.name,
                          sweep_keys=list(study.sweep_keys), y=study.plot_y, parallel=True,
                          ebm=_ebm_marks(study))
    for path in paths:
        ctx.files[path.name] = content_record(path.read_bytes())
    ctx.paths += paths


def envelope(ctx: OutputContext) -> None:
    """An envelope study's envelope.csv, fatigue, plots and summary (study/envelope_output)."""
    if ctx.study.envelope is None:
        return
    from conductor_cli.study.envelope_output import write_envelope_outputs

    write_envelope_outputs(ctx)


def _ebm_marks(study: Study):
    """The energy balance of a physical study with an ``ebm:`` block (its laws and speeds),
    for the amplitude (mm) against wind speed plot; None otherwise."""
    if study.ebm_block is None or study.plot_x != "wind_speed" \
            or study.plot_y != "amplitude_mm":
        return None
    from conductor_cli.study.ebm_report import result_frame, run_ebm

    return result_frame(run_ebm(study, study.ebm_block)[0])


OUTPUTS: tuple[Callable[[OutputContext], None], ...] = (branches_csv, plots, envelope)


def write_outputs(ctx: OutputContext, outputs: Iterable[Callable] = OUTPUTS) -> OutputContext:
    for output in outputs:
        output(ctx)
    return ctx


def output_paths(study: Study, out_dir: Path) -> list[Path]:
    """Every file a run of ``study`` writes in ``out_dir``."""
    names = [p.csv_name for p in study.points] + [BRANCHES_CSV, "manifest.json",
                                                       study.name + ".png",
                                                       study.name + ".svg"]
    if study.envelope is not None:
        from conductor_cli.study.envelope_output import OUTPUT_FILES

        names += list(OUTPUT_FILES)
    return [out_dir / n for n in names]


def replot(csv_path: str | Path, x: str | None = None, out_dir: str | Path | None = None,
           y: str | None = None) -> list[Path]:
    """Re-plot a branches CSV written by the runner (no recomputation)."""
    from conductor_cli.study.errors import UserInputError
    from conductor_cli.study.io import read_json
    from conductor_cli.study.plotting import plot_branches
    from conductor_cli.study.schema import PLOT_X, PLOT_Y

    csv_path = Path(csv_path)
    if not csv_path.exists():
        raise UserInputError("file not found", file=str(csv_path))
    if x is not None and x not in PLOT_X:
        raise UserInputError(f"must be one of {', '.join(PLOT_X)}; got {x!r}", field="--x")
    if y is not None and y not in PLOT_Y:
        raise UserInputError(f"must be one of {', '.join(PLOT_Y)}; got {y!r}", field="--y")
    try:
        df = read_branches_csv(csv_path)
    except (OSError, ValueError, pd.errors.ParserError, UnicodeDecodeError) as err:
        raise UserInputError(f"cannot read CSV ({err})", file=str(csv_path)) from None
    needed = ["branch", "amplitude", "stable", x or "omega"]
    missing = [c for c in needed if c not in df.columns]
    if missing:
        raise UserInputError(f"not a branches CSV: missing column(s) {', '.join(missing)}; "
                             f"expected {', '.join(BRANCH_COLUMNS)}", file=str(csv_path))
    manifest = read_json(csv_path.parent / "manifest.json") or {}
    study = manifest.get("study", {}) if isinstance(manifest, dict) else {}
    study = study if isinstance(study, dict) else {}
    name = study.get("study") or csv_path.parent.name or csv_path.stem
    plot = study.get("plot") if isinstance(study.get("plot"), dict) else {}
    x = x or plot.get("x", "omega")
    y = y or plot.get("y", "amplitude")
    for axis, col in (("--x", x), ("--y", y)):
        if col not in df.columns:  # wind_speed / amplitude_mm need physical input
            raise UserInputError(f"the CSV has no {col} column (engineering columns are "
                                 "written only for studies with a conductor: block)",
                                 field=axis, file=str(csv_path))
    title = study.get("description") or name
    out_dir = Path(out_dir) if out_dir is not None else csv_path.parent
    return plot_branches(df, out_dir / name, x=x, title=title, y=y, parallel=True)
