"""conductor envelope (issue 14): mode selection against a brute Hopf scan, each mode's job
against a separate single-mode wind-speed run, the grid table's orbits and flags, the Miner
damage against a hand calculation, resume, and the block's validation.

The span is a 20 m piece of Aster 570 (catalogue) at 20 % RTS with an illustrative damper at
1 m (the data of bench/mode_window.py); its modes 2-4 shed at 1-3 m/s, so the checks run in
seconds. The wake numbers are illustrative too (not the calibrated set): the tests compare
the envelope with independent computations of the same model, not with measurements.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

from conductor_cli.cli import app
from conductor_cli.engine.families import compute_families
from conductor_cli.engine.hopf import find_hopf_points
from conductor_cli.model.equations import ConductorModel
from conductor_cli.model.fatigue import cycles_to_failure, weibull_bin_hours
from conductor_cli.model.lock_in_modes import mode_window, select_lock_in_modes
from conductor_cli.study.envelope import envelope_compute, envelope_study, parse_envelope_block
from conductor_cli.study.envelope_fatigue import envelope_damage
from conductor_cli.study.envelope_output import ENVELOPE_COLUMNS, envelope_table
from conductor_cli.study.runner import run_study
from conductor_cli.study.schema import parse_study

DAMPER = {"x_s": 1.0, "M_c": 0.8, "M_d": 1.7, "K": 15100.0, "K3": 0.0, "C_d": 32.0}


def small_span(envelope=None, **blocks):
    data = {
        "study": "small_env",
        "conductor": {"name": "Aster 570", "L": 20.0, "EI": 28.28, "tension_rts": 0.2,
                      "dampers": [dict(DAMPER)]},
        "wind": {"alpha": 1.0148, "F": -56.27},
        "model": {"C_L0": 0.3, "G": 0.005365},
        "envelope": envelope or {"wind_speed": [1.2, 1.9], "margin": 0.5,
                                 "grid_step": 0.01},
        "solver": {"harmonics": 2},
    }
    data.update(blocks)
    return data


# -- the modes ------------------------------------------------------------------------------
def test_selected_modes_cover_every_hopf_point_of_a_brute_scan():
    """A brute scan: the Hopf points of the trivial state in the band for every lock-in mode
    j = 1..8 of the full basis 1..8 (beyond the band's top, mode 5). A *locked* Hopf point
    (response frequency omega away from the shedding frequency omega_s, |omega/omega_s - 1|
    >= 1e-3: the lift is locked to a structural mode) belongs to a selected mode: the beam
    mode that dominates its eigenvector is selected and the point lies in its range. The
    other Hopf points are the wake oscillator's own mode (omega = omega_s to 1e-3, where the
    wake changes stability off resonance, e.g. lock-in mode 6 at omega_s = 9942, far below
    its natural frequency 13764): they lie inside the selected ranges too."""
    study = parse_study(small_span({"wind_speed": [1.0, 3.0]}))
    band = study.omega_s_range
    selected = {m.j: m for m in select_lock_in_modes(study.base_params, band, 1.0)}
    assert sorted(selected) == [1, 2, 3, 4, 5]
    locked, wake = [], []
    for j in range(1, 9):
        model = ConductorModel(study.base_params.with_values(beam_modes=8, lock_in_mode=j))
        for hopf in find_hopf_points(model, band):
            beam = np.abs(hopf.eigenvector[:model.N])
            row = (j, int(np.argmax(beam)) + 1, hopf.omega_s)
            (wake if abs(hopf.omega / hopf.omega_s - 1) < 1e-3 else locked).append(row)
    assert len(locked) >= 3 and len(wake) >= 5
    assert {k for _, k, _ in locked} == {2, 3, 4}
    for j, k, ws in locked:
        assert k in selected, (j, k, ws)
        lo, hi = selected[k].omega_s_range
        assert lo <= ws <= hi, (j, k, ws, lo, hi)
    for j, k, ws in wake:
        assert any(m.omega_s_range[0] <= ws <= m.omega_s_range[1]
                   for m in selected.values()), (j, k, ws)


def test_mode_window():
    assert mode_window(27, 3) == [26, 27, 28]
    assert mode_window(1, 3) == [1, 2, 3]
    assert mode_window(2, 5) == [1, 2, 3, 4, 5]
    assert mode_window(9, 1) == [9]


# -- the jobs against single-mode runs --------------------------------------------------------
@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("envelope")
    study = parse_study(small_span(), file="small_env.yaml")
    mode_study, modes = envelope_study(study)
    result = run_study(mode_study, out, jobs=1, compute=envelope_compute, plot=False)
    return study, mode_study, modes, result, out


@pytest.mark.xdist_group("test_envelope")  # the module fixture computed once
def test_each_mode_equals_a_single_mode_wind_speed_run(small_run):
    """The envelope's job of mode j is the study with beam_modes = the window, lock_in_mode
    j and continuation.wind_speed over the mode's range: same branches to 1e-8."""
    study, mode_study, modes, result, out = small_run
    assert [m.j for m in modes] == [2, 3]
    assert result.exit_code == 0
    point = mode_study.points[1]
    v_lo, v_hi = (float(v) for v in pd.read_csv(out / "modes/3.csv")["wind_speed"].agg(
        ["min", "max"]))
    from conductor_cli.model.physical import speed_from_omega_s

    c, st = study.physical.conductor, study.physical.wind.strouhal
    speeds = [float(speed_from_omega_s(w, c, st)) for w in point.omega_s_range]
    single = small_span()
    del single["envelope"]
    # the job's basis: the window of 3 re-centred on the orbit's frequency (here the pull is
    # far below a spacing, so it stays around j), as its manifest records it
    job = next(j for j in json.loads((out / "manifest.json").read_text())["jobs"]
               if j["values"] == {"lock_in_mode": 3})
    record = job["families"]["basis"]["orbit_window"]
    assert record["requested_window"] == mode_window(3, 3)
    assert record["centre"] == 3 and record["window"] == mode_window(3, 3)
    single["model"] = {**single["model"], "beam_modes": record["window"], "lock_in_mode": 3}
    single["continuation"] = {"wind_speed": speeds}
    single["wind"] = {**single["wind"], "speed": 1.2}  # the envelope's lift reference: V_min
    from conductor_cli.study.envelope import OUTSIDE_STEP_FACTOR

    # the envelope's larger steps before a branch meets the mode's range
    single["solver"] = {**single["solver"], "step_max_outside": OUTSIDE_STEP_FACTOR * 0.5}
    case = parse_study(single).case(0)
    ours = pd.read_csv(out / "modes/3.csv")
    theirs = pd.concat([b.data for b in compute_families(case)], ignore_index=True)
    assert len(ours) == len(theirs) > 20
    for col in ("omega_s", "omega", "amplitude", "displacement_max", "damper_amplitude",
                "floquet_max"):
        np.testing.assert_allclose(ours[col], theirs[col], rtol=1e-8, err_msg=col)
    assert list(ours["stable"]) == list(theirs["stable"])
    assert v_lo >= speeds[0] - 1e-9 and v_hi <= speeds[1] + 1e-9


@pytest.mark.xdist_group("test_envelope")
def test_envelope_outputs_and_resume(small_run):
    study, mode_study, modes, result, out = small_run
    table = pd.read_csv(out / "envelope.csv")
    assert list(table.columns) == list(ENVELOPE_COLUMNS)
    grid = study.envelope.grid()
    assert sorted(table["wind_speed"].unique()) == pytest.approx(list(grid), abs=1e-9)
    # one envelope row per grid speed that has a stable orbit, and it is the largest there
    has = table.dropna(subset=["mode"])
    top = has.loc[has["envelope"]]
    assert top["wind_speed"].is_unique
    assert set(top["wind_speed"]) == set(has["wind_speed"])
    best = has.groupby("wind_speed")["y_max_mm"].max()
    np.testing.assert_allclose(top.set_index("wind_speed")["y_max_mm"], best[top["wind_speed"]])
    # resume: every mode cached, envelope.csv byte for byte
    before = (out / "envelope.csv").read_bytes()
    again = run_study(mode_study, out, jobs=1, compute=envelope_compute, plot=False)
    assert again.manifest["run"]["cached"] == len(modes)
    assert (out / "envelope.csv").read_bytes() == before


# -- the grid table ---------------------------------------------------------------------------
def _branch(v, y, stable, mode, branch=0, boundary=()):
    n = len(v)
    labels = ["boundary" if i in boundary else "stable" if s else "unstable"
              for i, s in enumerate(stable)]
    return pd.DataFrame({"lock_in_mode": mode, "branch": branch, "wind_speed": v,
                         "frequency_hz": np.linspace(10.0, 11.0, n), "amplitude_mm": y,
                         "damper_stroke_mm": 0.5 * np.asarray(y),
                         "clamp_motion_mm": 0.25 * np.asarray(y), "stable": stable,
                         "stability": labels})


def test_orbits_on_the_grid_through_a_fold_and_between_modes():
    """An S-shaped branch (two folds) has three orbits at speeds between its folds, two of them
    stable; a second mode's orbit at the same speed makes the orbits coexist between modes.
    Linear data are interpolated exactly. The folds are bifurcation points ('boundary', as
    the engine marks them): a segment takes the stability of its nearer end that is not
    one."""
    v = [1.0, 2.0, 3.0, 2.0, 1.5, 4.0]            # folds at V = 3 and V = 1.5
    y = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    stable = [True, True, False, False, False, True]  # the middle part unstable
    frames = {5: _branch(v, y, stable, 5, boundary=(2, 4)),
              6: _branch([2.4, 2.6], [0.5, 0.7], [True, True], 6)}
    grid = np.array([1.25, 1.75, 2.5, 3.5])
    t = envelope_table(frames, grid, D=0.03, clamp=None, ebm_y_mm=None)
    at = {g: t.loc[np.isclose(t["wind_speed"], g)] for g in grid}
    assert list(at[1.25]["y_max_mm"]) == pytest.approx([1.25])
    # 1.75: rising part (1.75) and the part after the second fold (5 + 0.25/2.5 = 5.1);
    # the unstable middle (4.5) is not listed
    assert sorted(at[1.75]["y_max_mm"]) == pytest.approx([1.75, 5.1])
    assert bool(at[1.75]["coexisting"].iloc[0]) and not bool(at[1.75]["between_modes"].iloc[0])
    # 2.5: mode 5 stable at 2.5 and 5.4, mode 6 at 0.6: three orbits of two modes
    assert sorted(at[2.5]["y_max_mm"]) == pytest.approx([0.6, 2.5, 5.4])
    assert set(at[2.5]["orbits"]) == {3} and bool(at[2.5]["between_modes"].all())
    assert float(at[2.5].loc[at[2.5]["envelope"], "y_max_mm"].iloc[0]) == pytest.approx(5.4)
    assert list(at[2.5]["damper_stroke_mm"] / at[2.5]["y_max_mm"]) == pytest.approx([0.5] * 3)
    assert list(at[3.5]["y_max_mm"]) == pytest.approx([5.8])


def test_the_plot_draws_every_run_of_every_branch_solid_or_dashed():
    """envelope.png's thin lines: each branch's stable runs in the solid collection and its
    unstable runs in the dashed one, each run carried on to the next run's first point (so
    the line is unbroken; a branch's last run of one point adds a point, no length)."""
    from conductor_cli.study.envelope_plot import _branch_arrays, _branch_lines
    from conductor_cli.study.plotting import plt

    v = [1.0, 2.0, 3.0, 2.0, 1.5, 4.0]
    y = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    frames = {5: _branch(v, y, [True, True, False, False, False, True], 5),
              6: _branch([2.4, 2.6], [0.5, 0.7], [True, True], 6)}
    fig, ax = plt.subplots()
    try:
        _branch_lines(ax, _branch_arrays(frames), "amplitude_mm", None)
        solid, dashed = ax.collections
        runs = {"solid": [s.tolist() for s in solid.get_segments()],
                "dashed": [s.tolist() for s in dashed.get_segments()]}
        assert solid.get_linestyle()[0][1] is None and dashed.get_linestyle()[0][1]
        x0, x1 = ax.get_xlim()
    finally:
        plt.close(fig)
    assert runs["solid"] == [[[1.0, 1.0], [2.0, 2.0], [3.0, 3.0]], [[4.0, 6.0]],
                             [[2.4, 0.5], [2.6, 0.7]]]
    assert runs["dashed"] == [[[3.0, 3.0], [2.0, 4.0], [1.5, 5.0], [4.0, 6.0]]]
    assert x0 <= 1.0 and x1 >= 4.0  # the axes scaled to the collections


def test_a_speed_without_stable_orbit_has_one_empty_row():
    frames = {2: _branch([1.0, 2.0], [1.0, 2.0], [False, False], 2)}
    t = envelope_table(frames, np.array([1.5]), D=0.03, clamp=None, ebm_y_mm=None)
    assert len(t) == 1 and pd.isna(t["mode"].iloc[0]) and int(t["orbits"].iloc[0]) == 0


# -- fatigue ----------------------------------------------------------------------------------
def _table(speeds, stress, freq):
    n = len(speeds)
    return pd.DataFrame({"wind_speed": speeds, "mode": [3] * n, "stress_ps_mpa": stress,
                         "frequency_hz": freq})


def test_miner_damage_of_an_envelope_by_hand():
    """Weibull: a constant 20 MPa at 20 Hz on every grid speed 1..3 m/s (multilayer line,
    N = 22.5^5 = 5 766 503.9): D = 3600 * 20 * H / N with H the Weibull hours of [0.95, 3.05]
    (closed form 8766 (exp(-(0.95/c)^k) - exp(-(3.05/c)^k)))."""
    class Cond:
        aluminium_layers = 2

    speeds = np.round(np.arange(1.0, 3.0001, 0.1), 10)
    env = parse_envelope_block({"wind_speed": [1.0, 3.0], "grid_step": 0.1,
                                "weibull": {"k": 2.0, "c": 3.0}})
    damage, bins = envelope_damage(_table(speeds, [20.0] * speeds.size, [20.0] * speeds.size),
                                   env, Cond())
    hours = 8766.0 * (math.exp(-(0.95 / 3.0) ** 2) - math.exp(-(3.05 / 3.0) ** 2))
    assert bins["hours"].sum() == pytest.approx(hours, rel=1e-12)
    assert damage.damage_per_year == pytest.approx(3600 * 20 * hours / 22.5**5, rel=1e-12)
    # table of hours: the bin's governing orbit is the largest stress in it
    env2 = parse_envelope_block({"wind_speed": [1.0, 3.0], "grid_step": 0.1,
                                 "hours": [[1.0, 2.0, 100.0], [2.0, 3.0, 50.0]]})
    stress = np.where(speeds < 1.95, 10.0, 30.0)
    stress[3] = 25.0  # the worst orbit of the first bin, at 12 Hz
    freq = np.where(speeds < 1.95, 11.0, 30.0)
    freq[3] = 12.0
    d2, b2 = envelope_damage(_table(speeds, stress, freq), env2, Cond())
    expected = (3600 * 100 * 12.0 / cycles_to_failure(25.0, 2)
                + 3600 * 50 * 30.0 / cycles_to_failure(30.0, 2))
    assert d2.damage_per_year == pytest.approx(expected, rel=1e-12)
    assert list(b2["speeds"]) == [10, 11]
    assert weibull_bin_hours([0.0, 1e9], 2.0, 3.0).sum() == pytest.approx(8766.0)


def test_a_bin_without_a_stable_orbit_makes_the_damage_incomplete():
    from conductor_cli.study.envelope_fatigue import damage_summary

    class Cond:
        aluminium_layers = 2

    speeds = np.array([1.0, 1.5, 2.0])
    env = parse_envelope_block({"wind_speed": [1.0, 2.0], "grid_step": 0.5,
                                "weibull": {"k": 2.0, "c": 3.0}})
    damage, bins = envelope_damage(_table(speeds, [20.0, np.nan, 20.0], [20.0] * 3), env,
                                   Cond())
    assert damage_summary(damage, bins)["status"] == "incomplete"


# -- the block ---------------------------------------------------------------------------------
@pytest.mark.parametrize("block, field", [
    ({"wind_speed": [3, 1]}, "envelope.wind_speed"),
    ({"wind_speed": [1, 3], "mode_window": 4}, "envelope.mode_window"),
    ({"wind_speed": [1, 3], "margin": 10}, "envelope.margin"),
    ({"wind_speed": [1, 3], "spacing": 1}, "envelope.spacing"),
    ({"wind_speed": [1, 3], "weibull": {"k": 2}}, "envelope.weibull"),
    ({"wind_speed": [1, 3], "hours": [[2, 1, 5]]}, "envelope.hours.1"),
    ({"wind_speed": [1, 3], "grid_step": 1e-7}, "envelope.grid_step"),
    ({"margin": 1}, "envelope.wind_speed"),
])
def test_bad_envelope_block_is_one_line_exit_2(tmp_path, block, field):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(small_span(block)))
    result = CliRunner().invoke(app, ["envelope", str(path), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and field in lines[0] and "bad.yaml" in lines[0]
    assert not (tmp_path / "o").exists()


def test_envelope_block_rules(tmp_path):
    data = small_span()
    data["continuation"] = {"wind_speed": [1, 2]}
    with pytest.raises(Exception, match="continuation.wind_speed"):
        parse_study(data)
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(small_span()))
    result = CliRunner().invoke(app, ["sweep", str(path), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2 and "conductor envelope" in result.output


@pytest.mark.xdist_group("test_envelope")
def test_envelope_objective_reads_the_envelope(small_run, tmp_path):
    """The optimiser's objective is the envelope's own number (here from the cached jobs of
    the module's run: copying its results makes every mode a cache hit)."""
    import shutil

    from conductor_cli.study.envelope import envelope_objective

    study, _, _, _, out = small_run
    target = tmp_path / "obj"
    shutil.copytree(out, target)
    result = envelope_objective(study, target, "max_y_mm")
    table = pd.read_csv(target / "envelope.csv")
    assert result.value == pytest.approx(float(table["y_max_mm"].max()), rel=1e-12)
    assert result.status == result.summary["status"]
    assert result.summary["modes"][0]["j"] == 2
    with pytest.raises(Exception, match="unknown objective"):
        envelope_objective(study, target, "cost")


def test_mode_status_flags_a_lock_in_cut_by_its_range():
    """A stable orbit with more than 10 % of the mode's peak at an inner end of its range is
    range_truncated; at a band edge (where the envelope ends anyway) it is not."""
    from conductor_cli.study.envelope_output import mode_status

    frame = pd.DataFrame({"omega_s": [100.0, 110.0, 120.0], "displacement_max": [1.0, 5.0, 2.0],
                          "stable": [True, True, True]})
    entry = {"status": "ok"}
    assert mode_status(entry, frame, (100.0, 120.0), (90.0, 130.0)) == "range_truncated"
    assert mode_status(entry, frame, (100.0, 120.0), (100.0, 120.0)) == "ok"
    small = frame.assign(displacement_max=[0.1, 5.0, 0.2])
    assert mode_status(entry, small, (100.0, 120.0), (90.0, 130.0)) == "ok"
    assert mode_status(entry, frame.assign(stable=False), (100.0, 120.0),
                       (90.0, 130.0)) == "no_stable_orbit"
    assert mode_status({"status": "failed"}, None, (100.0, 120.0), (90.0, 130.0)) == "failed"


def test_a_truncated_tail_below_another_modes_orbit_leaves_the_maximum():
    """truncated_ends gives each inner end's largest stable orbit (speed, y_max mm, rising
    towards the end) above 10 % of the peak; tail_below_envelope is True only when at every
    such end the branch falls and another mode has a stable orbit at least as large at the
    nearest grid speed inside the range."""
    from conductor_cli.study.envelope_output import tail_below_envelope, truncated_ends

    frame = pd.DataFrame({"omega_s": [100.0, 110.0, 120.0], "displacement_max": [1.0, 5.0, 2.0],
                          "amplitude_mm": [3.0, 15.0, 6.0], "stable": [True, True, True],
                          "branch": [0, 0, 0]})
    assert truncated_ends(frame, (100.0, 120.0), (90.0, 130.0)) == [(100.0, 3.0, False),
                                                                   (120.0, 6.0, False)]
    assert truncated_ends(frame, (100.0, 120.0), (100.0, 130.0)) == [(120.0, 6.0, False)]
    rising = frame.assign(displacement_max=[1.0, 5.0, 7.0], amplitude_mm=[3.0, 15.0, 21.0])
    assert truncated_ends(rising, (100.0, 120.0), (100.0, 130.0)) == [(120.0, 21.0, True)]
    # a grid of 1.00, 1.01, ..., 1.05 m/s; mode 7 spans 1.00-1.05 and ends at 1.05 with 6 mm
    grid = np.round(np.arange(1.0, 1.0501, 0.01), 10)
    rows = [{"wind_speed": v, "mode": 7, "y_max_mm": 6.0} for v in grid]
    table = pd.DataFrame(rows + [{"wind_speed": 1.05, "mode": 8, "y_max_mm": 9.0}])
    assert tail_below_envelope(7, [(1.05, 6.0, False)], (1.0, 1.05), table)
    assert not tail_below_envelope(7, [(1.05, 6.0, True)], (1.0, 1.05), table)  # rising
    assert not tail_below_envelope(7, [(1.05, 6.0, False)], (1.0, 1.05),
                                   table.assign(y_max_mm=[6.0] * len(grid) + [5.0]))
    # both ends must be covered: nothing else at 1.00
    assert not tail_below_envelope(7, [(1.0, 3.0, False), (1.05, 6.0, False)], (1.0, 1.05),
                                   table)
    # the grid speed nearest to the end inside the range (1.049 -> 1.04: no other mode)
    assert not tail_below_envelope(7, [(1.049, 6.0, False)], (1.0, 1.049), table)


@pytest.mark.xdist_group("test_envelope")
def test_the_command_prints_the_envelope_fatigue_and_screening(small_run, tmp_path):
    """conductor envelope end to end on the module's results (every mode a cache hit): the
    summary, the Miner line (Weibull) and the TB 273 screening; --strict exits 1 because the
    small span's envelope has speeds without a stable orbit (status incomplete)."""
    import shutil

    _, _, _, _, out = small_run
    target = tmp_path / "cli"
    shutil.copytree(out, target)
    data = small_span()
    data["envelope"] = {**data["envelope"], "weibull": {"k": 2.0, "c": 3.0}}
    path = tmp_path / "small_env.yaml"
    path.write_text(yaml.safe_dump(data))
    result = CliRunner().invoke(app, ["envelope", str(path), "--out", str(target),
                                      "--no-progress"])
    assert result.exit_code == 0, result.output
    text = result.output
    assert "2 lock-in modes j = 2..3" in text and "envelope small_env: status" in text
    assert "Miner damage" in text and "span screening (CIGRE TB 273)" in text
    assert (target / "fatigue.csv").is_file() and (target / "envelope.png").is_file()
    summary = json.loads((target / "envelope.json").read_text())
    strict = CliRunner().invoke(app, ["envelope", str(path), "--out", str(target), "--strict",
                                      "--quiet"])
    assert strict.exit_code == (0 if summary["status"] == "ok" else 1)


# -- conductor optimise with an envelope objective (issue 14 item 4) ---------------------------
OPTIMISE_X_S = {"conductor.dampers.1.x_s": [0.6, 1.6], "objective": "envelope_strain",
                "scan": 3}


@pytest.mark.parametrize("blocks, message", [
    ({"optimise": OPTIMISE_X_S, "envelope": None}, "needs an envelope: block"),
    ({"optimise": {**OPTIMISE_X_S, "objective": "peak_amplitude"}},
     "optimises an envelope objective"),
    ({"optimise": {**OPTIMISE_X_S, "objective": "envelope_damage"}},
     "envelope_damage needs a wind distribution"),
])
def test_envelope_objective_block_rules(tmp_path, blocks, message):
    data = small_span(**{k: v for k, v in blocks.items() if v is not None})
    if blocks.get("envelope", 1) is None:
        del data["envelope"]
        data["continuation"] = {"wind_speed": [1.2, 1.9]}
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data))
    result = CliRunner().invoke(app, ["optimise", str(path), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2, result.output
    assert "optimise.objective" in result.output and message in result.output
    assert len(result.output.strip().splitlines()) == 1


def test_optimise_runs_one_envelope_per_evaluation_at_the_physical_damper_position(
        tmp_path, monkeypatch):
    """The optimiser's envelope evaluations (envelope objective replaced by a known function
    of the position seen by the envelope, x = xi_s L): each evaluation runs one envelope
    of the study with the damper at x_s (the lens), the optimum is the function's minimum
    (1.1 m) to the search tolerance, and the record lists every envelope."""
    import conductor_cli.study.envelope as envelope_module
    from conductor_cli.study.envelope import EnvelopeObjective
    from conductor_cli.study.optimise import XTOL, optimise

    study = parse_study(small_span(optimise=OPTIMISE_X_S), file="small_env.yaml")
    seen = []

    def fake(study_at, out_dir, objective, jobs=1, **_):
        x = study_at.base_params.dampers[0].xi_s * study_at.physical.conductor.L
        seen.append((x, str(out_dir)))
        assert objective == "max_microstrain_pp"
        summary = {"status": "ok", "modes": [{"j": 2}], "modes_not_ok": [],
                   "max_microstrain_pp": {"value": 150 + (x - 1.1) ** 2, "mode": 2},
                   "max_y_mm": {"value": 3.0}}
        return EnvelopeObjective(150 + (x - 1.1) ** 2, "ok", summary)

    monkeypatch.setattr(envelope_module, "envelope_objective", fake)
    result = optimise(study, work_dir=tmp_path / "envelopes")
    x = result.values["conductor.dampers.1.x_s"]
    assert abs(x - 1.1) < 2 * XTOL * 1.0
    assert [e.values["conductor.dampers.1.x_s"] for e in result.evaluations] == pytest.approx(
        [s[0] for s in seen], rel=1e-12)
    assert len({s[1] for s in seen}) == len(seen) == len(result.optimiser["envelopes"])
    assert str(result.status) == "ok", result.notes
    assert str(result.best.result.status) == "band_maximum"
    # the tolerance of a physical position is +-10 mm (issue 14), not 1 % of the range
    tol = result.tolerance["conductor.dampers.1.x_s"]
    assert tol["step"] == 0.010
    for name, sign in (("minus", -1.0), ("plus", 1.0)):
        assert tol[name]["value"] == pytest.approx(x + sign * 0.010, abs=1e-12)
        assert tol[name]["change"] == pytest.approx((x + sign * 0.010 - 1.1) ** 2
                                                    - (x - 1.1) ** 2, abs=1e-9)


#: strains per mode of the damper position x (test_optimise_searches_...): mode 2 alone is
#: a candidate at x = 1.1, whose optimum x = 1.3 mode 3 governs
_TWO_ROUND_STRAINS = {2: lambda x: 100 + 20 * (x - 1.3) ** 2,
                      3: lambda x: 70 + 1500 * (x - 1.1) ** 2, 4: lambda x: 50.0}


def _strain_envelope(strains, calls):
    """An envelope_objective whose modes j have the largest strains strains[j](x) at the
    damper position x (only the requested modes run); each call recorded in ``calls``."""
    from conductor_cli.study.envelope import EnvelopeObjective

    def fake(study_at, out_dir, objective, jobs=1, modes=None, **_):
        x = study_at.base_params.dampers[0].xi_s * study_at.physical.conductor.L
        run = sorted(strains) if modes is None else sorted(modes)
        calls.append((x, None if modes is None else frozenset(modes), out_dir.name))
        maxima = {j: float(strains[j](x)) for j in run}
        top = max(maxima, key=maxima.get)
        summary = {"status": "ok", "modes": [{"j": j} for j in run], "modes_not_ok": [],
                   "max_microstrain_pp": {"value": maxima[top], "mode": top},
                   "max_y_mm": {"value": 3.0}}
        return EnvelopeObjective(maxima[top], "ok", summary, mode_maxima=maxima)

    return fake


def test_optimise_on_candidates_not_certified_reports_the_whole_envelope(tmp_path,
                                                                         monkeypatch):
    """With one round allowed, the two-round strains end uncertified: the status says
    candidates_not_certified, the optimum's value is the whole envelope's there (130.0,
    mode 3), not the candidates' lower bound (100.0), and its tolerance is measured by
    whole envelopes."""
    import conductor_cli.study.envelope as envelope_module
    import conductor_cli.study.optimise as optimise_module

    study = parse_study(small_span(optimise=OPTIMISE_X_S), file="small_env.yaml")
    calls = []
    monkeypatch.setattr(envelope_module, "envelope_objective",
                        _strain_envelope(_TWO_ROUND_STRAINS, calls))
    monkeypatch.setattr(optimise_module, "MAX_CANDIDATE_ROUNDS", 1)
    result = optimise_module.optimise(study, work_dir=tmp_path / "envelopes")
    assert str(result.status) == "candidates_not_certified"
    cand = result.optimiser["candidate_modes"]
    assert cand["used"] and not cand["certified"] and len(cand["rounds"]) == 1
    x = result.values["conductor.dampers.1.x_s"]
    assert result.best.modes == "all"
    assert result.best.result.value == pytest.approx(
        max(f(x) for f in _TWO_ROUND_STRAINS.values()), rel=1e-12)
    assert result.best.result.value > cand["rounds"][0]["candidate_value"]
    tolerance = [e for e in result.evaluations if e.stage == "tolerance"]
    assert tolerance and all(e.modes == "all" for e in tolerance)
    assert any("not certified" in n for n in result.notes)


def test_optimise_searches_whole_envelopes_where_most_modes_are_candidates(tmp_path,
                                                                          monkeypatch):
    """Where more than half of the modes are candidates at the scan's middle (here both),
    every evaluation is a whole envelope, as without candidate modes."""
    import conductor_cli.study.envelope as envelope_module
    from conductor_cli.study.optimise import optimise

    study = parse_study(small_span(optimise=OPTIMISE_X_S), file="small_env.yaml")
    strains = {2: lambda x: 100 + 20 * (x - 1.3) ** 2, 3: lambda x: 95 + 20 * (x - 0.9) ** 2}
    calls = []
    monkeypatch.setattr(envelope_module, "envelope_objective", _strain_envelope(strains, calls))
    result = optimise(study, work_dir=tmp_path / "envelopes")
    assert not result.optimiser["candidate_modes"]["used"]
    assert all(c[1] is None for c in calls) and all(e.modes == "all"
                                                    for e in result.evaluations)


def test_optimise_searches_the_largest_strain_on_candidate_modes_and_certifies_them(
        tmp_path, monkeypatch):
    """The largest-strain objective on candidate modes (optimise.py, "Candidate modes"),
    the envelope replaced by known strains per mode of the position x: s_2 = 100 + 20
    (x - 1.3)^2, s_3 = 70 + 1500 (x - 1.1)^2, s_4 = 50. The whole envelope at the scan's
    middle (x = 1.1: 100.8, 70, 50) makes mode 2 the only candidate; its optimum x = 1.3
    is not certified (the whole envelope there is 130, mode 3), so mode 3 joins and the
    second round's optimum, where s_2 = s_3 (x = 1.24158, 100.07), is certified by the
    whole envelope there. Candidate envelopes run only their modes, in the directory of
    their position (the whole one's jobs there are reused), and the objective over the
    candidates is never above the whole band's (a lower bound)."""
    import conductor_cli.study.envelope as envelope_module
    from conductor_cli.study.optimise import XTOL, optimise

    study = parse_study(small_span(optimise=OPTIMISE_X_S), file="small_env.yaml")
    strains = _TWO_ROUND_STRAINS
    calls = []
    monkeypatch.setattr(envelope_module, "envelope_objective", _strain_envelope(strains, calls))
    result = optimise(study, work_dir=tmp_path / "envelopes")
    from scipy.optimize import brentq

    x = result.values["conductor.dampers.1.x_s"]
    crossing = brentq(lambda u: strains[2](u) - strains[3](u), 1.15, 1.3, xtol=1e-14)
    assert abs(crossing - 1.24158) < 1e-5 and abs(x - crossing) < 2 * XTOL
    cand = result.optimiser["candidate_modes"]
    assert cand["used"] and cand["certified"] and len(cand["rounds"]) == 2
    assert [r["candidates"] for r in cand["rounds"]] == [[2], [2, 3]]
    assert not cand["rounds"][0]["certified"] and cand["rounds"][0]["whole_governing_mode"] == 3
    assert abs(cand["rounds"][0]["optimum"]["conductor.dampers.1.x_s"] - 1.3) < 2 * XTOL
    assert result.best.result.value == pytest.approx(max(f(x) for f in strains.values()),
                                                     rel=1e-12)
    whole = [c for c in calls if c[1] is None]
    assert len(whole) == 3 and whole[0][0] == pytest.approx(1.1)
    # one directory per position, whatever modes ran there
    by_dir = {}
    for xc, _, name in calls:
        by_dir.setdefault(name, set()).add(round(xc, 12))
    assert all(len(v) == 1 for v in by_dir.values())
    for e in result.evaluations:  # the candidates' value is a lower bound
        xe = e.values["conductor.dampers.1.x_s"]
        assert e.result.value <= max(f(xe) for f in strains.values()) + 1e-12
        assert e.modes in ("all", "candidates")
    assert str(result.status) in ("ok", "structure_change"), result.notes


@pytest.mark.xdist_group("test_envelope")
def test_the_optimiser_evaluates_the_real_envelope(small_run, tmp_path):
    """One evaluation of the envelope objective at the study's own damper position, its
    envelope a cache hit of the module's run (copied in as the first evaluation's
    directory): the value is that envelope's largest strain (envelope.json) and the
    governing mode its mode."""
    import shutil

    from conductor_cli.study.optimise import _Objective

    study, _, _, _, out = small_run
    data = small_span(optimise=OPTIMISE_X_S)
    study = parse_study(data, file="small_env.yaml")
    shutil.copytree(out, tmp_path / "envelopes" / "envelope_000")
    f = _Objective(study, study.optimise, None, {"work_dir": tmp_path / "envelopes"})
    ev = f({"conductor.dampers.1.x_s": 1.0}, "scan")
    summary = json.loads((tmp_path / "envelopes/envelope_000/envelope.json").read_text())
    assert ev.result.value == pytest.approx(summary["max_microstrain_pp"]["value"], rel=1e-12)
    assert ev.result.branch == summary["max_microstrain_pp"]["mode"]
    assert ev.result.complete == (summary["status"] == "ok")


@pytest.mark.xdist_group("test_envelope")
@pytest.mark.slow
def test_envelope_on_a_dask_local_cluster_writes_the_same_bytes(small_run, tmp_path):
    """The envelope's mode jobs on a dask.distributed LocalCluster worker process (loopback)
    write the same bytes as the module's in-process run: every CSV (the mode CSVs,
    branches.csv, envelope.csv; issue 14 speed)."""
    distributed = pytest.importorskip("distributed")
    _, mode_study, _, _, out = small_run
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        res = run_study(mode_study, tmp_path / "dask", backend="dask",
                        scheduler=cluster.scheduler_address, compute=envelope_compute,
                        plot=False)
    assert res.exit_code == 0, res.failed
    assert res.manifest["run"]["backend"] == "dask"
    names = sorted(str(p.relative_to(out)) for p in out.rglob("*.csv"))
    assert "envelope.csv" in names and "modes/3.csv" in names
    for name in names:
        assert (tmp_path / "dask" / name).read_bytes() == (out / name).read_bytes(), name


_MODE_100 = """
import hashlib, sys
import conductor_cli  # first, as the CLI and every worker import it
import numpy as np
from conductor_cli.study.envelope import envelope_compute, envelope_study
from conductor_cli.study.schema import load_study
mode_study, modes = envelope_study(load_study(sys.argv[1]))
index = [m.j for m in modes].index(100)
result = envelope_compute(mode_study.case(index))
z = np.concatenate([p.z for b in result for p in b._branch.points])
print(hashlib.sha256(z.tobytes()).hexdigest(), len(z))
"""


@pytest.mark.slow
def test_an_aster_mode_has_the_same_bits_whatever_blas_threads_a_process_starts_with(
        tmp_path):
    """Mode 100 of the Aster 570 envelope over 3.70-3.76 m/s (a 6-mode window with residual
    modes, thousands of BLAS calls) in two fresh processes, one started with
    OPENBLAS_NUM_THREADS=1 (as dask workers are) and one without: the same bits of every
    orbit. Before conductor_cli started BLAS single-threaded itself, they differed (and so
    did the fork pool's CSVs and a dask cluster's, in their last digits; docs/performance.md
    Sec. 8g)."""
    import os
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[1]
    data = yaml.safe_load((root / "configs" / "aster570_350m_envelope.yaml").read_text())
    data["envelope"]["wind_speed"] = [3.70, 3.76]  # modes 100-103
    path = tmp_path / "aster_band.yaml"
    path.write_text(yaml.safe_dump(data))
    base = {k: v for k, v in os.environ.items()
            if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    runs = [subprocess.Popen([sys.executable, "-c", _MODE_100, str(path)], env=env, cwd=root,
                             stdout=subprocess.PIPE, text=True)
            for env in (base, {**base, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"})]
    out = [r.communicate()[0].split() for r in runs]
    assert [r.returncode for r in runs] == [0, 0]
    assert out[0] == out[1] and int(out[0][1]) > 1000


def test_envelope_jobs_take_larger_steps_outside_their_ranges_unless_set():
    """envelope_study: solver.step_max_outside = OUTSIDE_STEP_FACTOR x step_max (at most
    the settings' MAX_STEP) unless the study sets it."""
    from conductor_cli.engine.settings import MAX_STEP
    from conductor_cli.study.envelope import OUTSIDE_STEP_FACTOR

    def outside(solver):
        data = small_span(solver={"harmonics": 2, **solver})
        return envelope_study(parse_study(data))[0].solver.step_max_outside

    assert outside({}) == OUTSIDE_STEP_FACTOR * 0.5
    assert outside({"step_max": 5.0}) == MAX_STEP
    assert outside({"step_max_outside": 0.7}) == 0.7
