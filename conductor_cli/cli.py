"""The ``conductor`` command line: thin wrappers that parse, call the library and report.

Every command turns bad input into one line on stderr and exit code 2 (``UserInputError`` or
``ParameterError``); no traceback is shown for user errors.
"""

from __future__ import annotations

import os
import sys

import typer

from conductor_cli import __version__
from conductor_cli.model.params import ParameterError
from conductor_cli.study.errors import UserInputError

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="Continuation studies of conductor vibration with Stockbridge dampers under "
    "vortex-induced (aeolian) forcing.",
)


@app.callback()
def _root() -> None:
    """conductor: frequency-amplitude continuation studies for conductors with dampers."""


def fail(message: str, code: int = 2) -> None:
    """Print one line to stderr and exit with ``code``."""
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code)


@app.command("version")
def version_cmd() -> None:
    """Print the package version."""
    typer.echo(__version__)


# -- sweep / run / plot (study files, runner, plots) ---------------------------------------
_FAST_EXIT = False  # set by main(): only the console script may end without teardown


def _finish(code: int = 0) -> None:
    """End a sweep/run/plot command with ``code``.

    From the console script (``main``), the output is flushed and the atexit handlers run,
    then the process ends without the interpreter's module teardown, which takes ~0.25 s with
    numpy, scipy, pandas and matplotlib loaded. In-process callers (tests, CliRunner) get
    the usual ``typer.Exit``.
    """
    if _FAST_EXIT:
        import atexit

        for stream in (sys.stdout, sys.stderr):
            stream.flush()
        # loky's reusable executor keeps idle workers for 300 s and is normally stopped by a
        # threading exit hook that os._exit skips: stop it here, or multiprocessing's atexit
        # handler waits for those workers
        loky = sys.modules.get("joblib.externals.loky.reusable_executor")
        executor = getattr(loky, "_executor", None) if loky is not None else None
        if executor is not None:
            executor.shutdown(wait=True, kill_workers=True)
        atexit._run_exitfuncs()
        for stream in (sys.stdout, sys.stderr):
            stream.flush()
        os._exit(code)
    raise typer.Exit(code)


def _study_guard(func, *args, **kwargs):
    """Call ``func``; user errors become one line on stderr and exit 2."""
    try:
        return func(*args, **kwargs)
    except (UserInputError, ParameterError) as err:
        fail(str(err))


_OUT_HELP = "Output directory (default results/<study>/)."
_JOBS_HELP = "Parallel jobs (one per sweep point) on this machine."
_BACKEND_HELP = ("fork (default: worker processes forked from this one, which inherit the "
                 "loaded engine; Linux), loky (joblib's fresh-interpreter processes), "
                 "threading, or dask (needs --scheduler).")
_SCHED_HELP = "dask.distributed scheduler address, e.g. tcp://127.0.0.1:8786."
_QUIET_HELP = "No progress display or summary (errors and warnings still go to stderr)."
_STRICT_HELP = ("Exit 1 when a job is incomplete (a branch ended by max_points, step_min or "
                "end_failed, or a failed start), not only when a job failed.")
_PROGRESS_HELP = ("Show each running job's points, omega_s and elapsed time on stderr "
                  "(default: only when stderr is a terminal; never with --quiet).")
_SET_OPTION = typer.Option(None, "--set", help="Override key=value (model key, dampers.P.key, "
                           "solver.KEY, continuation.omega_s=[a,b]); repeatable.")


def _refuse_envelope(config: str, study) -> None:
    if study.envelope is not None:
        fail(f"{config}: field envelope: an envelope study runs with `conductor envelope "
             f"{config}`")


@app.command("sweep")
def sweep_cmd(
    config: str = typer.Argument(..., help="Study file (YAML), e.g. configs/damper_position.yaml."),
    out: str = typer.Option(None, "--out", help=_OUT_HELP),
    jobs: int = typer.Option(2, "--jobs", "-j", help=_JOBS_HELP),
    backend: str = typer.Option("fork", "--backend", help=_BACKEND_HELP),
    scheduler: str = typer.Option(None, "--scheduler", help=_SCHED_HELP),
    force: bool = typer.Option(False, "--force", help="Recompute jobs that have results."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help=_QUIET_HELP),
    strict: bool = typer.Option(False, "--strict", help=_STRICT_HELP),
    progress: bool = typer.Option(None, "--progress/--no-progress", help=_PROGRESS_HELP),
) -> None:
    """Run every point of a study's sweep: CSV branches, plots (PNG+SVG), manifest.json."""
    from conductor_cli.study.runner import check_backend, run_and_report
    from conductor_cli.study.schema import load_study

    study = _study_guard(load_study, config)
    _refuse_envelope(config, study)
    _study_guard(check_backend, backend, scheduler, jobs)
    code = _study_guard(run_and_report, study, out, jobs=jobs, backend=backend,
                        scheduler=scheduler, force=force, quiet=quiet, strict=strict,
                        live=progress)
    _finish(code)


@app.command("run")
def run_cmd(
    config: str = typer.Argument(..., help="Study file (YAML); its sweep is ignored."),
    set_: list[str] = _SET_OPTION,
    out: str = typer.Option(None, "--out", help=_OUT_HELP),
    force: bool = typer.Option(False, "--force", help="Recompute even if results exist."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help=_QUIET_HELP),
    strict: bool = typer.Option(False, "--strict", help=_STRICT_HELP),
    progress: bool = typer.Option(None, "--progress/--no-progress", help=_PROGRESS_HELP),
) -> None:
    """Compute one parameter point (the study's model plus --set overrides)."""
    from conductor_cli.study.runner import run_and_report
    from conductor_cli.study.schema import apply_overrides, load_study

    study = _study_guard(load_study, config)
    _refuse_envelope(config, study)
    study = _study_guard(apply_overrides, study, list(set_ or []))
    code = _study_guard(run_and_report, study, out, jobs=1, force=force, quiet=quiet,
                        strict=strict, live=progress)
    _finish(code)


@app.command("plot")
def plot_cmd(
    csv: str = typer.Argument(..., help="A branches CSV, e.g. results/<study>/branches.csv."),
    x: str = typer.Option(None, "--x", help="omega (default), omega_s, frequency_hz or "
                          "wind_speed (physical studies)."),
    y: str = typer.Option(None, "--y", help="amplitude (default) or amplitude_mm (physical "
                          "studies)."),
    out: str = typer.Option(None, "--out", help="Output directory (default: the CSV's)."),
) -> None:
    """Re-plot a branches CSV without recomputing (PNG + SVG)."""
    from conductor_cli.study.outputs import replot

    try:
        paths = _study_guard(replot, csv, x=x, out_dir=out, y=y)
    except KeyboardInterrupt:  # Ctrl-C while plotting: no partial file (io.atomic_path)
        typer.echo("interrupted: no plot written", err=True)
        _finish(130)
    typer.echo("wrote " + ", ".join(str(p) for p in paths))
    _finish(0)


# -- modes / simulate (modal analysis, time integration) -----------------------------------
def _model_params(config: str | None):
    from conductor_cli.model.params import ModelParams
    from conductor_cli.study.schema import load_model_params

    return ModelParams() if config is None else _study_guard(load_model_params, config)


@app.command("modes")
def modes_cmd(
    config: str = typer.Argument(None, help="Study file (YAML); its model: block is used. "
                                 "Default: the built-in default parameters."),
    modes: int = typer.Option(None, "--modes", "-N", help="Beam modes N (default: the "
                              "model's beam_modes; the point damper converges like N^-3)."),
    count: int = typer.Option(10, "--count", help="Number of frequencies to print."),
    table1: bool = typer.Option(False, "--table1", help="Use the paper's Table 1 case instead "
                                "of CONFIG and compare with its rows."),
) -> None:
    """Natural frequencies of the linearised conductor with its dampers (nondim. and Hz)."""
    from conductor_cli.model.modal import TABLE1_PAPER, natural_frequencies
    from conductor_cli.model.params import table1_params

    if table1 and config is not None:
        fail("give either CONFIG or --table1, not both")
    if count < 1:
        fail(f"--count: must be >= 1, got {count}")
    params = table1_params() if table1 else _model_params(config)
    result = _study_guard(natural_frequencies, params, modes=modes, count=count)
    df = result.table()
    typer.echo(f"N = {result.beam_modes} beam modes, n = {result.n_dampers} damper(s), "
               f"time_scale = {params.time_scale:g} s")
    header = f"{'mode':>4}  {'omega':>12}  {'f [Hz]':>10}  {'damper %':>8}  dominant"
    if table1:
        header += f"  {'MS [Hz]':>8}  {'err MS':>7}  {'FEA [Hz]':>8}  {'err FEA':>7}"
    typer.echo(header)
    for i, row in df.iterrows():
        line = (f"{row['mode']:>4d}  {row['omega']:>12.4f}  {row['frequency_hz']:>10.5f}  "
                f"{100 * row['damper_fraction']:>8.2f}  {row['dominant']:<9}")
        if table1 and i < len(TABLE1_PAPER["fea"]):
            ms, fea = TABLE1_PAPER["multiple_scales"][i], TABLE1_PAPER["fea"][i]
            line += (f"  {ms:>8.4f}  {100 * (row['frequency_hz'] / ms - 1):>+6.3f}%"
                     f"  {fea:>8.4f}  {100 * (row['frequency_hz'] / fea - 1):>+6.3f}%")
        typer.echo(line.rstrip())


_SIMULATE_METHODS = ("DOP853", "RK45", "RK23", "Radau", "BDF", "LSODA")


def _check_simulate_options(omega_s, t_end, method, rtol, samples) -> None:
    """One line and exit 2 for an option of `conductor simulate` outside what is allowed."""
    if method not in _SIMULATE_METHODS:
        fail(f"--method: must be one of {', '.join(_SIMULATE_METHODS)}, got {method!r}")
    if not (omega_s > 0 and omega_s < float("inf")):
        fail(f"--omega-s: must be a finite number > 0, got {omega_s}")
    if not (t_end > 0 and t_end < float("inf")):
        fail(f"--t-end: must be a finite number > 0, got {t_end}")
    if rtol is not None and not 0 < rtol < 1:
        fail(f"--rtol: must lie in (0, 1), got {rtol}")
    if samples < 4:
        fail(f"--samples-per-period: must be >= 4, got {samples}")


@app.command("simulate")
def simulate_cmd(
    config: str = typer.Argument(..., help="Study file (YAML); its model: block is used."),
    omega_s: float = typer.Option(..., "--omega-s", help="Nondimensional shedding frequency."),
    t_end: float = typer.Option(30.0, "--t-end", help="End time (nondimensional); with "
                                "--steady the longest time to integrate."),
    out: str = typer.Option("results/simulate", "--out", help="Output directory."),
    steady: bool = typer.Option(False, "--steady", help="Integrate until the periodic response "
                                "has settled and report amplitude and period."),
    method: str = typer.Option("DOP853", "--method", help="solve_ivp method (DOP853, RK45, "
                               "Radau, BDF, LSODA)."),
    rtol: float = typer.Option(None, "--rtol", help="Relative tolerance (default 1e-10, "
                               "1e-11 with --steady)."),
    samples: int = typer.Option(40, "--samples-per-period", help="Output samples per "
                                "period."),
) -> None:
    """Time-integrate the model: CSV of all states and a phase portrait (w_j against w_j')."""
    from pathlib import Path

    from conductor_cli.engine.time_integration import simulate, simulate_to_steady_state
    from conductor_cli.study.simulation_output import write_steady_state, write_trajectory

    _check_simulate_options(omega_s, t_end, method, rtol, samples)
    params = _model_params(config)  # the study's model, lift law included
    j = params.lock_in_mode
    stem = f"simulate_{Path(config).stem}_omega_s_{omega_s:g}"
    title = f"{Path(config).name}: omega_s = {omega_s:g}"
    if steady:
        res = _study_guard(simulate_to_steady_state, params, omega_s, max_time=t_end,
                           rtol=rtol or 1e-11, atol=(rtol or 1e-11) * 1e-2, method=method,
                           samples_per_period=max(samples, 16), keep_periods=8)
        written = write_steady_state(res, params, omega_s, Path(out), stem, title)
        typer.echo(f"status: {res.status} ({res.reason})")
        typer.echo(f"amplitude max|w{j}| = {res.amplitude:.10g}, period = {res.period:.12g}, "
                   f"omega = {res.omega:.10g}")
    else:
        df = _study_guard(simulate, params, omega_s, t_end, method=method,
                          rtol=rtol or 1e-10, atol=(rtol or 1e-10) * 1e-2,
                          samples_per_period=samples)
        written = write_trajectory(df, params, omega_s, t_end, Path(out), stem, title)
    typer.echo("wrote " + ", ".join(str(p) for p in written))


@app.command("groups")
def groups_cmd(
    config: str = typer.Argument(..., help="Study file (YAML) with conductor:/wind: blocks."),
) -> None:
    """Print the nondimensional groups of a study and where each comes from (physical input
    converted by Eq. 18 of the paper, see docs/engineering.md; or the model block/defaults)."""
    from conductor_cli.model.physical import groups_lines
    from conductor_cli.study.schema import load_study

    study = _study_guard(load_study, config)
    for line in groups_lines(study):
        typer.echo(line)


def main() -> None:  # pragma: no cover - console entry point
    from threadpoolctl import threadpool_limits

    from conductor_cli.study.heap import set_heap_for_numerics

    # small dense systems: single-threaded BLAS is faster (see families.compute_families)
    threadpool_limits(limits=1)
    set_heap_for_numerics()  # (before the fork pool, which inherits it)
    global _FAST_EXIT
    _FAST_EXIT = True
    try:
        app()
    except (UserInputError, ParameterError) as err:
        typer.echo(f"error: {err}", err=True)
        sys.exit(2)


# -- validate (the paper's validation section) ----------------------------------------------
@app.command("validate")
def validate_cmd(
    out: str = typer.Option("results/validation", "--out", help="Output directory."),
    omega_s: float = typer.Option(390.0, "--omega-s", help="Shedding frequency of the Fig. 2 "
                                  "comparison (a stable lock-in point)."),
    quick: bool = typer.Option(False, "--quick", help="Start the time integration near the "
                               "orbit (1% off) instead of from rest: same check, faster."),
) -> None:
    """Reproduce the paper's validation: Table 1, Fig. 2, Floquet and Jacobian checks.

    Exit code 0 only if every check passes, 1 otherwise.
    """
    from rich.console import Console
    from rich.table import Table

    from conductor_cli.checks.validation import run_validation
    from conductor_cli.study.validation_output import write_validation

    console = Console()
    if not 300.0 <= omega_s <= 450.0:
        fail(f"--omega-s: {omega_s:g} is outside the validated range [300, 450]; "
             "use a stable lock-in point such as 390")
    checks = _study_guard(run_validation, omega_s=omega_s, quick=quick)
    table1 = checks[0].data
    t = Table(title="Table 1: natural frequencies (Hz), Table 1 case "
              f"({checks[0].extra.get('beam_modes')} beam modes)")
    for col in ("mode", "computed", "Present", "Mult. scales", "err", "FEA", "err"):
        t.add_column(col, justify="right")
    for _, r in table1.iterrows():
        t.add_row(str(int(r["mode"])), f"{r['computed_hz']:.4f}", f"{r['present_hz']:.4f}",
                  f"{r['multiple_scales_hz']:.4f}", f"{r['rel_error_multiple_scales']:+.3%}",
                  f"{r['fea_hz']:.4f}", f"{r['rel_error_fea']:+.3%}")
    console.print(t)
    s = Table(title="Validation checks")
    for col in ("check", "result", "measured", "limit", "detail"):
        s.add_column(col)
    for c in checks:
        s.add_row(c.name, "[green]pass[/]" if c.passed else "[red]FAIL[/]", f"{c.value:.3g}",
                  f"{c.limit:.3g}", c.detail)
    console.print(s)
    paths = write_validation(checks, out)
    console.print("wrote " + ", ".join(str(p) for p in paths))
    raise typer.Exit(0 if all(c.passed for c in checks) else 1)


# -- check (cross-check one omega_s by a second method) -------------------------------------
@app.command("check")
def check_cmd(
    config: str = typer.Argument(None, help="Study file (YAML); its model: block is used. "
                                 "Default: the built-in default parameters."),
    omega_s: float = typer.Option(..., "--omega-s", help="Shedding frequency to cross-check."),
) -> None:
    """Cross-check every continuation orbit at one omega_s against single shooting."""
    from rich.console import Console
    from rich.table import Table

    from conductor_cli.checks.validation import cross_check_point
    from conductor_cli.engine.case import Case

    if config is None:
        case = Case()
    else:
        from conductor_cli.study.schema import load_study

        case = _study_guard(load_study, config).case()  # the model the sweep computes
    if case.axis != "omega_s":
        fail(f"{config}: continuation: this study continues in {case.axis} at a fixed "
             "omega_s; conductor check compares the orbits of an omega_s continuation")
    rng = case.omega_s_range
    if not rng[0] <= omega_s <= rng[1]:
        fail(f"--omega-s: {omega_s:g} is outside the study's omega_s range "
             f"[{rng[0]:g}, {rng[1]:g}]")
    df = cross_check_point(case, omega_s)
    if df.empty:
        typer.echo(f"no periodic orbit at omega_s={omega_s:g}")
        raise typer.Exit(1)
    t = Table(title=f"Orbits at omega_s = {omega_s:g}: harmonic balance vs shooting")
    for col in ("family", "amplitude (HB)", "rel. diff", "period (HB)", "rel. diff",
                "|mu|max HB", "|mu|max shooting", "stable"):
        t.add_column(col, justify="right")
    for r in df.to_dict("records"):
        t.add_row(r["family"], f"{r['amplitude_hb']:.10g}",
                  f"{r.get('amplitude_rel_diff', float('nan')):.1e}", f"{r['period_hb']:.10g}",
                  f"{r.get('period_rel_diff', float('nan')):.1e}", f"{r['floquet_max_hb']:.8f}",
                  f"{r.get('floquet_max_shooting', float('nan')):.8f}", str(r["stable_hb"]))
    Console().print(t)


# -- calibrate (wake coefficients against a wind power law, issue 12) -----------------------
@app.command("calibrate")
def calibrate_cmd(
    law: str = typer.Option("cigre", "--law", help="Target wind power law (cigre)."),
    free: str = typer.Option("G,F_D,alpha_D", "--free", help="Coefficients to fit, "
                             "comma-separated, from C_L0, G, F_D, alpha_D."),
    c_l0: float = typer.Option(0.3, "--C-L0", help="C_L0 (start value, or fixed)."),
    g: float = typer.Option(0.3763, "--G", help="G (start value, or fixed)."),
    f_d: float = typer.Option(-5.0, "--F-D", help="F*D (start value, or fixed); nonzero."),
    alpha_d: float = typer.Option(0.2, "--alpha-D", help="alpha*D (start value, or fixed)."),
    air_density: float = typer.Option(1.225, "--air-density", help="kg/m^3 (ISO 2533)."),
    strouhal: float = typer.Option(0.185, "--strouhal", help="Strouhal number."),
    eta_range: str = typer.Option("0.05,0.8", "--eta-range", help="Fit range LO,HI of y/D."),
    points: int = typer.Option(16, "--points", help="Equispaced fit points (>= 4)."),
    out: str = typer.Option("results/calibrate", "--out", help="Output directory (plot)."),
    strict: bool = typer.Option(False, "--strict", help="Exit 1 unless the status is ok."),
) -> None:
    """Fit the wake-oscillator coefficients so that its reduced power at lock-in matches a
    wind power law over 0.05 <= y/D <= 0.8 (--eta-range; docs/model.md Sec. 9); print the
    fitted set, the residual and the detuning sensitivity, and plot p(y/D) against the law."""
    from pathlib import Path

    from conductor_cli.model.wake_power import WakeCoefficients
    from conductor_cli.study.calibration import (
        parse_eta_range,
        parse_free,
        report_lines,
        run_calibration,
        sensitivity_line,
        write_fit_plot,
    )

    try:
        start = WakeCoefficients(C_L0=c_l0, G=g, F_D=f_d, alpha_D=alpha_d)
    except ParameterError as err:
        fail(f"--{err.field.replace('_', '-')}: {str(err).split(': ', 1)[-1]}")
    for name, value in (("--air-density", air_density), ("--strouhal", strouhal)):
        if not value > 0:
            fail(f"{name}: must be > 0, got {value!r}")
    if points < 4:
        fail(f"--points: must be an integer >= 4, got {points!r}")
    try:
        keys = parse_free(free)
        rng = parse_eta_range(eta_range)
        fit = run_calibration(law, keys, start, air_density, strouhal, rng, points)
    except UserInputError as err:
        fail(str(err))
    for line in report_lines(fit, law):
        typer.echo(line)
    typer.echo(sensitivity_line(fit, air_density, strouhal))
    png = write_fit_plot(fit, law, Path(out) / f"calibrate_{law}.png", air_density, strouhal)
    typer.echo(f"wrote {png}")
    raise typer.Exit(1 if strict and fit.status != "ok" else 0)


# -- catalogue / ebm (the conductor catalogue and the energy-balance baseline, docs/ebm.md) --
@app.command("catalogue")
def catalogue_cmd() -> None:
    """List the catalogue conductors with every value and its source
    (conductor: {name: ...} in a study fills them)."""
    from conductor_cli.model.catalogue import catalogue_lines

    for line in catalogue_lines():
        typer.echo(line)


@app.command("ebm")
def ebm_cmd(
    config: str = typer.Argument(..., help="Physical study file (YAML, conductor:/wind: "
                                 "blocks; optional ebm: block)."),
    wind_law: str = typer.Option(None, "--wind-law", help="Wind power law (default: the "
                                 "study's ebm.wind_law, else cigre)."),
    damping_law: str = typer.Option(None, "--damping-law", help="Self-damping law (default: "
                                    "the study's ebm.damping_law, else foti_martinelli)."),
    out: str = typer.Option(None, "--out", help=_OUT_HELP),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No summary table."),
) -> None:
    """Energy balance method: the antinode amplitude y_max where the wind power equals
    self-damping plus damper power, per wind speed; writes <out>/ebm.csv."""
    from pathlib import Path

    from conductor_cli.study.ebm_report import run_ebm, summary_lines, write_ebm_csv
    from conductor_cli.study.schema import load_study, read_yaml

    study = _study_guard(load_study, config)
    data, _ = read_yaml(config)
    try:
        result, context = run_ebm(study, data.get("ebm"), wind_law=wind_law,
                                  damping_law=damping_law)
    except ParameterError as err:
        fail(f"{config}: {err}")
    path = write_ebm_csv(result, Path(out) if out else Path("results") / study.name)
    if not quiet:
        for line in summary_lines(study, result, context):
            typer.echo(line)
    typer.echo(f"wrote {path}")


@app.command("screen")
def screen_cmd(
    config: str = typer.Argument(..., help="Physical study file (YAML, conductor: block; "
                                 "optional ebm: block)."),
    terrain: int = typer.Option(None, "--terrain", help="CIGRE TB 273 terrain category 1-4 "
                                "(default: all four)."),
    weibull_k: float = typer.Option(None, "--weibull-k", help="Weibull shape k of the wind "
                                    "speed (with --weibull-c: Miner damage per year)."),
    weibull_c: float = typer.Option(None, "--weibull-c", help="Weibull scale c [m/s]."),
    out: str = typer.Option(None, "--out", help=_OUT_HELP),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No summary table."),
) -> None:
    """TB 273 span screening (H/w, LD/m) and the clamp bending strain, stress and fatigue of
    the EBM amplitudes; writes <out>/screen.csv (docs/fatigue.md)."""
    from pathlib import Path

    from conductor_cli.study.schema import load_study, read_yaml
    from conductor_cli.study.screen_report import run_screen, summary_lines, write_screen_csv

    study = _study_guard(load_study, config)
    data, _ = read_yaml(config)
    if (weibull_k is None) != (weibull_c is None):
        fail(f"{config}: --weibull-k and --weibull-c go together (shape k > 0, scale c > 0 "
             "m/s)")
    weibull = None if weibull_k is None else (weibull_k, weibull_c)
    try:
        report = run_screen(study, data.get("ebm"), terrain=terrain, weibull=weibull)
    except ParameterError as err:
        fail(f"{config}: {err}")
    path = write_screen_csv(report, Path(out) if out else Path("results") / study.name)
    if not quiet:
        for line in summary_lines(study, report):
            typer.echo(line)
    typer.echo(f"wrote {path}")


# -- map (two-parameter curves, issue 15) ----------------------------------------------------
@app.command("map")
def map_cmd(
    config: str = typer.Argument(..., help="Study file (YAML) with a map: {KEY: [low, high]} "
                                 "block; its sweep is ignored."),
    out: str = typer.Option(None, "--out", help=_OUT_HELP),
    torus: bool = typer.Option(True, "--torus/--no-torus", help="Also the torus curves "
                               "(the costliest: a Hill eigenproblem per corrector step)."),
) -> None:
    """Fold, torus and Hopf curves in (omega_s, KEY), cusps and fold-torus points, the
    hysteresis range and the peak-amplitude curve: curves.csv, peak.csv, plots, manifest."""
    from pathlib import Path

    from conductor_cli.study.map_run import run_map
    from conductor_cli.study.schema import load_study

    study = _study_guard(load_study, config)
    if study.map_range is None:
        fail(f"{config}: map: missing; add a block such as map: {{xi_s: [0.02, 0.3]}} "
             "(one continuable key with [low, high])")
    out_dir = Path(out) if out else Path("results") / study.name
    result, written = _study_guard(run_map, study, out_dir, with_torus=torus)
    for line in map_report(result):
        typer.echo(line)
    typer.echo(f"wrote {len(written)} files to {out_dir}")
    raise typer.Exit(0 if result.status == "complete" else 1)


def map_report(result) -> list[str]:
    """The map's summary lines: curves, codim-2 points, hysteresis, the peak curve."""
    lines = [f"map of {result.key} in [{result.bounds[0]:g}, {result.bounds[1]:g}]: "
             f"{result.status}"]
    lines += [f"  curve {c.curve_id}: {c.type}, {len(c.points)} points, {c.status}"
              for c in result.curves]
    lines += [f"  {q.codim2} at {result.key}={q.p:.8g}, omega_s={q.omega_s:.8g}"
              for _, q in result.codim2_points]
    ranges = ", ".join(f"[{a:.6g}, {b:.6g}]" for a, b in result.hysteresis) or "none"
    lines.append(f"  hysteresis for {result.key} in {ranges}")
    if result.peak is not None:
        lines.append(f"  peak curve: {result.peak.status}, {len(result.peak.points)} points")
    lines += [f"  incomplete: {r}" for r in result.reasons]
    return lines


# -- optimise (damper parameters minimising the peak lock-in response, issue 15) ------------
@app.command("optimise")
def optimise_cmd(
    config: str = typer.Argument(..., help="Study file (YAML) with an optimise: block, e.g. "
                                 "optimise: {xi_s: [0.02, 0.5]}; its sweep is ignored."),
    out: str = typer.Option(None, "--out", help=_OUT_HELP),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress lines or summary."),
    jobs: int = typer.Option(2, "--jobs", "-j", min=1, max=64,
                             help="Parallel mode jobs of each envelope (envelope objectives)."),
) -> None:
    """The one or two damper/model parameters (with bounds) that minimise the peak lock-in
    amplitude (peak_amplitude) or, for a physical study, the fymax stress there
    (peak_stress), or for an envelope study the largest strain or the damage over its band
    (envelope_strain, envelope_damage: one envelope per evaluation, in OUT/envelopes);
    writes optimum.json, optimum_branches.csv, objective.csv and a plot."""
    from pathlib import Path

    from conductor_cli.study.optimise import optimise
    from conductor_cli.study.optimum_output import summary_lines, write_optimum
    from conductor_cli.study.schema import load_study

    study = _study_guard(load_study, config)
    if study.optimise is None:
        fail(f"{config}: optimise: no optimise: block; add one, e.g. optimise: "
             "{xi_s: [0.02, 0.5]} (one or two model keys with bounds)")

    def progress(ev) -> None:
        where = ", ".join(f"{k}={v:.6g}" for k, v in ev.values.items())
        typer.echo(f"  {ev.stage:9s} {where}: {ev.result.value:.6g} ({ev.result.status})",
                   err=True)

    out_dir = Path(out) if out else Path("results") / study.name
    result = _study_guard(optimise, study, progress=None if quiet else progress,
                          work_dir=out_dir / "envelopes", jobs=jobs)
    paths = write_optimum(study, result, out_dir)
    if not quiet:
        for line in summary_lines(study, result):
            typer.echo(line)
    typer.echo("wrote " + ", ".join(str(p) for p in paths))
    _finish(0)


@app.command("envelope")
def envelope_cmd(
    config: str = typer.Argument(..., help="Physical study file (YAML) with an envelope: block, "
                                 "e.g. configs/aster570_350m_envelope.yaml."),
    out: str = typer.Option(None, "--out", help=_OUT_HELP),
    jobs: int = typer.Option(2, "--jobs", "-j", help="Parallel jobs (one per lock-in mode)."),
    backend: str = typer.Option("fork", "--backend", help=_BACKEND_HELP),
    scheduler: str = typer.Option(None, "--scheduler", help=_SCHED_HELP),
    force: bool = typer.Option(False, "--force", help="Recompute modes that have results."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help=_QUIET_HELP),
    strict: bool = typer.Option(False, "--strict", help=_STRICT_HELP + " Also exit 1 when "
                                "the envelope's status is not ok."),
    progress: bool = typer.Option(None, "--progress/--no-progress", help=_PROGRESS_HELP),
) -> None:
    """Every lock-in mode across the band envelope.wind_speed, one job per mode: modes/<j>.csv,
    envelope.csv, fatigue.csv, envelope.png, envelope.json; prints the envelope, the Miner
    damage and the TB 273 screening (docs/engineering.md, "The aeolian envelope")."""
    from conductor_cli.study.envelope import run_envelope
    from conductor_cli.study.runner import check_backend
    from conductor_cli.study.schema import load_study

    study = _study_guard(load_study, config)
    if study.envelope is None:
        fail(f"{config}: field envelope: missing; add an envelope: block with wind_speed: "
             "[V_min, V_max] (docs/engineering.md)")
    _study_guard(check_backend, backend, scheduler, jobs)
    code = _study_guard(run_envelope, study, out, jobs=jobs, backend=backend,
                        scheduler=scheduler, force=force, quiet=quiet, strict=strict,
                        live=progress)
    _finish(code)
