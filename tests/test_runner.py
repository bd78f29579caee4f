"""The sweep runner: outputs, manifest, skip-on-rerun, --force, determinism, atomic writes,
job failures and the dask backend.

These tests are about the runner, not the maths: unless the name says ``real``, they replace
``compute_families`` with the deterministic synthetic ``fake_branches.fake_compute``.
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
from fake_branches import failing_compute, fake_compute

from conductor_cli import __version__
from conductor_cli.engine.branch import BRANCH_COLUMNS
from conductor_cli.study import io as cio
from conductor_cli.study.runner import job_hash, job_spec, run_study
from conductor_cli.study.schema import parse_study

ROOT = Path(__file__).resolve().parents[1]


def small_study(values=(0.05, 0.10, 0.15), **extra):
    data = {"study": "demo", "description": "demo sweep", "sweep": {"xi_s": list(values)},
            "continuation": {"omega_s": [300, 450]}, **extra}
    return parse_study(data)


def read_bytes(directory: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(directory.glob("*.csv"))}


def test_outputs_and_manifest(tmp_path):
    """Synthetic compute: files, CSV columns, manifest contents."""
    study = small_study()
    res = run_study(study, tmp_path, jobs=1, compute=fake_compute)
    assert res.exit_code == 0
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == sorted(["branches.csv", "demo.png", "demo.svg", "manifest.json",
                            "xi_s=0.05.csv", "xi_s=0.1.csv", "xi_s=0.15.csv"])
    df = pd.read_csv(tmp_path / "branches.csv")
    assert list(df.columns) == ["xi_s", *BRANCH_COLUMNS]
    assert sorted(df["xi_s"].unique()) == [0.05, 0.1, 0.15]
    one = pd.read_csv(tmp_path / "xi_s=0.1.csv")
    assert (one["xi_s"] == 0.1).all() and len(one) == 52

    man = json.loads((tmp_path / "manifest.json").read_text())
    assert man["status"] == "ok"
    assert man["package"]["version"] == __version__
    assert man["solver"]["harmonics"] == study.solver.harmonics
    assert man["study"]["sweep"] == {"xi_s": [0.05, 0.10, 0.15]}
    assert man["study"]["model"]["c_d"] == 94.3
    assert [j["status"] for j in man["jobs"]] == ["ok"] * 3
    job = man["jobs"][0]
    assert job["hash"] == job_hash(job_spec(study, 0))
    assert job["elapsed_s"] >= 0 and job["points"] == 52
    assert {b["type"] for b in job["bifurcations"]} == {"fold", "hopf"}
    assert job["branches"][0]["family"] == "lock-in"
    assert man["outputs"]["plots"] == ["demo.png", "demo.svg"]
    assert cio.leftover_temp_files(tmp_path) == []


def test_rerun_skips_and_force_recomputes(tmp_path):
    """Synthetic compute: the second run reuses every job; --force recomputes all."""
    study = small_study()
    calls = []

    def counting(case, progress=None):
        calls.append(case.params.dampers[0].xi_s)
        return fake_compute(case)

    run_study(study, tmp_path, jobs=1, compute=counting)
    first = read_bytes(tmp_path)
    assert len(calls) == 3
    res = run_study(study, tmp_path, jobs=1, compute=counting)
    assert len(calls) == 3, "rerun recomputed cached jobs"
    assert res.manifest["run"]["cached"] == 3
    assert all(j["cached"] for j in res.manifest["jobs"])
    assert read_bytes(tmp_path) == first  # cached results re-assemble byte-identically

    # a new sweep value: only that job runs
    run_study(small_study((0.05, 0.10, 0.15, 0.2)), tmp_path, jobs=1, compute=counting)
    assert calls[3:] == [0.2]

    # changed solver settings change every hash
    run_study(small_study(solver={"harmonics": 6}), tmp_path, jobs=1, compute=counting)
    assert len(calls) == 7

    res = run_study(small_study(solver={"harmonics": 6}), tmp_path, jobs=1, force=True,
                    compute=counting)
    assert len(calls) == 10 and res.manifest["run"]["cached"] == 0


def test_deleted_csv_is_recomputed(tmp_path):
    """Synthetic compute: a cached entry whose CSV is gone is not trusted."""
    study = small_study()
    run_study(study, tmp_path, jobs=1, compute=fake_compute)
    (tmp_path / "xi_s=0.1.csv").unlink()
    res = run_study(study, tmp_path, jobs=1, compute=fake_compute)
    assert [j["cached"] for j in res.manifest["jobs"]] == [True, False, True]
    assert (tmp_path / "xi_s=0.1.csv").exists()


def test_byte_identical_csvs_across_runs_and_job_counts(tmp_path):
    """Synthetic compute in loky worker processes vs in-process: identical bytes."""
    study = small_study()
    run_study(study, tmp_path / "a", jobs=1, compute=fake_compute)
    run_study(study, tmp_path / "b", jobs=2, compute=fake_compute)
    run_study(study, tmp_path / "c", jobs=2, compute=fake_compute, force=True)
    a, b, c = (read_bytes(tmp_path / d) for d in "abc")
    assert a == b == c and len(a) == 4


def test_failing_job_recorded_others_finish(tmp_path):
    """Synthetic compute that raises for xi_s = 0.1: recorded, others complete, exit 1."""
    res = run_study(small_study(), tmp_path, jobs=1, compute=failing_compute)
    assert res.exit_code == 1
    man = json.loads((tmp_path / "manifest.json").read_text())
    assert man["status"] == "failed"
    status = {j["label"]: j for j in man["jobs"]}
    assert status["xi_s=0.1"]["status"] == "failed"
    assert "synthetic corrector blow-up" in status["xi_s=0.1"]["reason"]
    assert status["xi_s=0.05"]["status"] == status["xi_s=0.15"]["status"] == "ok"
    assert not (tmp_path / "xi_s=0.1.csv").exists()
    df = pd.read_csv(tmp_path / "branches.csv")
    assert sorted(df["xi_s"].unique()) == [0.05, 0.15]
    # a rerun retries the failed job only
    res = run_study(small_study(), tmp_path, jobs=1, compute=fake_compute)
    assert res.exit_code == 0
    assert [j["cached"] for j in res.manifest["jobs"]] == [True, False, True]


def test_failing_job_in_worker_processes(tmp_path):
    """Synthetic failing compute on the loky pool: failure is recorded, not raised."""
    res = run_study(small_study(), tmp_path, jobs=2, compute=failing_compute)
    assert [j["status"] for j in res.manifest["jobs"]] == ["ok", "failed", "ok"]


def test_atomic_write_leaves_no_partial_file(tmp_path, monkeypatch):
    """A crash in the middle of writing leaves the old file (or none) and no temp file."""
    target = tmp_path / "x.csv"
    cio.write_text(target, "old\n")

    def broken_csv(df):
        raise OSError("disk full")

    with pytest.raises(RuntimeError), cio.atomic_path(target) as tmp:
        tmp.write_text("half a fi")
        raise RuntimeError("crash mid-write")
    assert target.read_text() == "old\n"
    assert cio.leftover_temp_files(tmp_path) == []
    monkeypatch.setattr(cio, "csv_text", broken_csv)
    with pytest.raises(OSError):
        cio.write_csv(tmp_path / "new.csv", pd.DataFrame({"a": [1]}))
    assert not (tmp_path / "new.csv").exists()
    assert cio.leftover_temp_files(tmp_path) == []


def _interrupted_at(call: int):
    """(a compute that raises KeyboardInterrupt at its ``call``-th call (Ctrl-C during that
    job) and computes fake_compute otherwise, the list of the xi_s it was called with)."""
    calls = []

    def interrupted(case, progress=None):
        calls.append(case.params.dampers[0].xi_s)
        if len(calls) == call:
            raise KeyboardInterrupt
        return fake_compute(case)

    return interrupted, calls


def test_interrupt_mid_run_leaves_complete_files_and_resumes(tmp_path):
    """Synthetic compute; Ctrl-C during the second job: only complete files, rerun resumes."""
    study = small_study()
    interrupted, calls = _interrupted_at(2)
    with pytest.raises(KeyboardInterrupt):
        run_study(study, tmp_path, jobs=1, compute=interrupted)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["manifest.json", "xi_s=0.05.csv"]
    assert cio.leftover_temp_files(tmp_path) == []
    man = json.loads((tmp_path / "manifest.json").read_text())
    assert man["status"] == "interrupted"
    pd.read_csv(tmp_path / "xi_s=0.05.csv")  # complete and readable
    res = run_study(study, tmp_path, jobs=1, compute=interrupted)
    assert res.exit_code == 0 and calls == [0.05, 0.1, 0.1, 0.15]
    assert [j["cached"] for j in res.manifest["jobs"]] == [True, False, False]


def test_the_manifest_is_rewritten_at_most_every_interval_and_kept_on_an_interrupt(
        tmp_path, monkeypatch):
    """The manifest is written at the start, as jobs finish at most every
    MANIFEST_INTERVAL_S, and at the end: with an interval longer than the run, twice for
    three jobs; with none, after every job too. An interrupt writes every job finished
    before it, so the rerun reuses them although no write happened in between."""
    import conductor_cli.study.runner as runner_module

    writes = []
    real = runner_module.write_json

    def counted(path, obj):
        writes.append(Path(path).name)
        return real(path, obj)

    monkeypatch.setattr(runner_module, "write_json", counted)
    monkeypatch.setattr(runner_module.mf, "write_json", counted)
    study = small_study()
    monkeypatch.setattr(runner_module, "MANIFEST_INTERVAL_S", 1e9)
    run_study(study, tmp_path / "long", jobs=1, compute=fake_compute, plot=False)
    assert writes.count("manifest.json") == 2
    writes.clear()
    monkeypatch.setattr(runner_module, "MANIFEST_INTERVAL_S", 0.0)
    run_study(study, tmp_path / "none", jobs=1, compute=fake_compute, plot=False)
    assert writes.count("manifest.json") == 2 + len(study.points)
    monkeypatch.setattr(runner_module, "MANIFEST_INTERVAL_S", 1e9)
    interrupted, _ = _interrupted_at(3)
    with pytest.raises(KeyboardInterrupt):
        run_study(study, tmp_path / "cut", jobs=1, compute=interrupted, plot=False)
    man = json.loads((tmp_path / "cut" / "manifest.json").read_text())
    assert man["status"] == "interrupted"
    assert [j["status"] for j in man["jobs"]][:2] == ["ok", "ok"]
    res = run_study(study, tmp_path / "cut", jobs=1, compute=interrupted, plot=False)
    assert [j["cached"] for j in res.manifest["jobs"]] == [True, True, False]


def test_crash_while_writing_plots_keeps_outputs_whole(tmp_path, monkeypatch):
    """Synthetic compute; an exception inside savefig: no partial PNG/SVG left behind, and
    the manifest records every finished job although none was written since the start (a
    MANIFEST_INTERVAL_S longer than the run)."""
    import matplotlib.figure

    import conductor_cli.study.runner as runner_module

    def boom(self, fname, **kwargs):
        Path(fname).write_bytes(b"\x89PNG partial")
        raise RuntimeError("renderer crashed")

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", boom)
    monkeypatch.setattr(runner_module, "MANIFEST_INTERVAL_S", 1e9)
    with pytest.raises(RuntimeError):
        run_study(small_study(), tmp_path, jobs=1, compute=fake_compute)
    man = json.loads((tmp_path / "manifest.json").read_text())
    assert [j["status"] for j in man["jobs"]] == ["ok"] * len(small_study().points)
    assert not list(tmp_path.glob("*.png")) and not list(tmp_path.glob("*.svg"))
    assert cio.leftover_temp_files(tmp_path) == []
    for csv in tmp_path.glob("*.csv"):
        pd.read_csv(csv)


def test_dask_backend_local_cluster(tmp_path):
    """Synthetic compute on a dask.distributed LocalCluster on loopback: same CSV bytes."""
    distributed = pytest.importorskip("distributed")
    study = small_study()
    run_study(study, tmp_path / "loky", jobs=1, compute=fake_compute)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  host="127.0.0.1", protocol="tcp",
                                  dashboard_address=None) as cluster:
        res = run_study(study, tmp_path / "dask", backend="dask",
                        scheduler=cluster.scheduler_address, compute=fake_compute)
    assert res.exit_code == 0
    assert res.manifest["run"]["backend"] == "dask"
    assert read_bytes(tmp_path / "dask") == read_bytes(tmp_path / "loky")


def test_dask_backend_bad_scheduler_is_user_error(tmp_path):
    """No cluster listening: a one-line user error before anything is written."""
    pytest.importorskip("distributed")
    from conductor_cli.study.errors import UserInputError

    with pytest.raises(UserInputError, match="--scheduler"):
        run_study(small_study(), tmp_path / "out", backend="dask", scheduler=None)
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_real_compute_families_small_range(tmp_path):
    """The real engine end to end on a narrow omega_s range (skipped until families.py lands)."""
    pytest.importorskip("conductor_cli.engine.families")
    study = parse_study({"study": "real", "sweep": {"xi_s": [0.05, 0.1]},
                         "continuation": {"omega_s": [360, 420]}})
    res = run_study(study, tmp_path, jobs=2)
    assert res.exit_code == 0, res.failed
    df = pd.read_csv(tmp_path / "branches.csv")
    assert list(df.columns)[:2] == ["xi_s", "branch"]
    assert len(df) > 0
    assert set(df["family"]) <= {"lock-in", "wake"}
    man = json.loads((tmp_path / "manifest.json").read_text())
    assert all(j["branches"] for j in man["jobs"])
    first = read_bytes(tmp_path)
    run_study(study, tmp_path, jobs=1, force=True)  # in-process vs worker processes
    assert read_bytes(tmp_path) == first


@pytest.mark.slow
def test_real_engine_on_dask_worker_processes(tmp_path):
    """The real engine on a LocalCluster worker process (loopback): same bytes as in-process."""
    distributed = pytest.importorskip("distributed")
    pytest.importorskip("conductor_cli.engine.families")
    study = parse_study({"study": "real", "sweep": {"xi_s": [0.15]},
                         "continuation": {"omega_s": [370, 390]}})
    run_study(study, tmp_path / "loky", jobs=1, plot=False)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        res = run_study(study, tmp_path / "dask", backend="dask",
                        scheduler=cluster.scheduler_address, plot=False)
    assert res.exit_code == 0, res.failed
    assert read_bytes(tmp_path / "dask") == read_bytes(tmp_path / "loky")


def test_manifest_json_is_strict():
    """NaN/inf (e.g. a Floquet modulus that could not be computed) become null."""
    import numpy as np

    text = cio.json_text({"x": np.float64("nan"), "y": [np.int64(2), float("inf")]})
    assert json.loads(text) == {"x": None, "y": [2, None]}
    assert "NaN" not in text


# -- results on disk are what the manifest says (issue 11, item 2) ---------------------------
def run_quiet(study, out, compute=fake_compute, plot=False, **kwargs):
    warnings: list[str] = []
    res = run_study(study, out, jobs=1, compute=compute, warn=warnings.append, plot=plot,
                    **kwargs)
    return res, warnings


def test_manifest_records_content_hash_and_rows_of_every_output(tmp_path):
    import hashlib

    res, warnings = run_quiet(small_study(), tmp_path, plot=True)
    assert warnings == []
    files = res.manifest["outputs"]["files"]
    assert set(files) == {"branches.csv", "demo.png", "demo.svg", "xi_s=0.05.csv",
                          "xi_s=0.1.csv", "xi_s=0.15.csv"}
    for name, record in files.items():
        data = (tmp_path / name).read_bytes()
        assert record["sha256"] == hashlib.sha256(data).hexdigest(), name
        if name.endswith(".csv"):
            assert record["rows"] == len(pd.read_csv(tmp_path / name)), name
    assert files["branches.csv"]["rows"] == 3 * 52
    job = res.manifest["jobs"][1]
    assert job["csv_sha256"] == files["xi_s=0.1.csv"]["sha256"] and job["points"] == 52


def _cut(path: Path) -> None:
    text = path.read_text()
    path.write_text(text[: len(text) // 2])  # cut mid-row, mid-number


def _edit(path: Path) -> None:
    lines = path.read_text().splitlines(keepends=True)
    lines[5] = lines[5].replace("0.", "9.", 1)
    path.write_text("".join(lines))


@pytest.mark.parametrize("damage", ["cut", "edited", "swapped", "extra_row", "directory"])
def test_damaged_cached_csv_is_recomputed_with_a_warning(tmp_path, damage):
    """Synthetic compute: a CSV that is not the one the manifest describes is not reused."""
    study = small_study()
    run_quiet(study, tmp_path)
    first = read_bytes(tmp_path)
    target = tmp_path / "xi_s=0.1.csv"
    if damage == "cut":
        _cut(target)
    elif damage == "edited":
        _edit(target)
    elif damage == "swapped":  # another point's (valid) result under this name
        target.write_bytes((tmp_path / "xi_s=0.15.csv").read_bytes())
    elif damage == "extra_row":
        lines = target.read_text().splitlines(keepends=True)
        target.write_text("".join(lines + lines[-1:]))
    else:
        target.unlink()
        target.mkdir()
    if damage == "directory":  # nothing could be written there: refused before computing
        from conductor_cli.study.errors import UserInputError

        with pytest.raises(UserInputError, match="is a directory"):
            run_quiet(study, tmp_path)
        return
    res, warnings = run_quiet(study, tmp_path)
    assert [j["cached"] for j in res.manifest["jobs"]] == [True, False, True]
    assert len(warnings) == 1 and warnings[0].startswith("xi_s=0.1.csv: ")
    assert "recomputing" in warnings[0]
    assert res.manifest["warnings"] == warnings
    assert read_bytes(tmp_path) == first


@pytest.mark.parametrize("text", ["[1, 2, 3]", '"a string"', '{"jobs": null}',
                                  '{"jobs": "x"}', '{"jobs": [1, "a", null]}', "{not json",
                                  "null"])
def test_malformed_manifest_is_no_cache_with_a_warning(tmp_path, text):
    """Synthetic compute: any manifest the runner did not write means: recompute all."""
    study = small_study()
    run_quiet(study, tmp_path)
    first = read_bytes(tmp_path)
    (tmp_path / "manifest.json").write_text(text)
    res, warnings = run_quiet(study, tmp_path)
    assert res.exit_code == 0
    assert res.manifest["run"]["cached"] == 0
    assert len(warnings) == 1 and "manifest.json" in warnings[0], warnings
    assert read_bytes(tmp_path) == first


def test_output_path_that_is_a_file_is_a_user_error(tmp_path):
    from conductor_cli.study.errors import UserInputError

    (tmp_path / "out").write_text("not a directory")
    with pytest.raises(UserInputError, match="--out: cannot create the output directory"):
        run_quiet(small_study(), tmp_path / "out")


def test_old_manifest_without_hashes_recomputes(tmp_path):
    study = small_study()
    run_quiet(study, tmp_path)
    man = json.loads((tmp_path / "manifest.json").read_text())
    for job in man["jobs"]:
        del job["csv_sha256"]
    (tmp_path / "manifest.json").write_text(json.dumps(man))
    res, warnings = run_quiet(study, tmp_path)
    assert res.manifest["run"]["cached"] == 0
    assert len(warnings) == 3 and all("no content hash" in w for w in warnings)


def test_swept_column_comes_from_the_computed_parameters():
    """The swept-key columns are read from the job's parameters (the lens), not the YAML."""
    from conductor_cli.model.params import Damper, ModelParams
    from conductor_cli.study.outputs import swept_value

    params = ModelParams(dampers=(Damper(xi_s=0.2), Damper(xi_s=0.7, c_d=50.0)),
                         beam_modes=2)
    assert swept_value(params, "dampers.2.c_d", None) == 50.0
    assert swept_value(params, "dampers.1.xi_s", None) == 0.2
    assert swept_value(params, "beam_modes", None) == 2
    assert swept_value(params, "lambda", None) == params.lambda_
    assert swept_value(params, "wind_speed", "yaml") == "yaml"  # not a model key


# -- incomplete jobs and --strict (issue 11, items 1 and 5) ----------------------------------
def capped_compute(case, progress=None):
    """Synthetic compute whose lock-in branch for xi_s = 0.1 ends at max_points."""
    from dataclasses import replace

    branches = fake_compute(case)
    if abs(case.params.dampers[0].xi_s - 0.1) < 1e-12:
        branches[0] = replace(branches[0], status="max_points", reason="reached max_points")
    return branches


def test_incomplete_job_has_its_own_status_and_strict_exits_1(tmp_path, capsys):
    from conductor_cli.study.runner import run_and_report

    res, _ = run_quiet(small_study(), tmp_path / "api", compute=capped_compute)
    assert [j["status"] for j in res.manifest["jobs"]] == ["ok", "incomplete", "ok"]
    assert "branch 0 (lock-in) ended with max_points" in res.manifest["jobs"][1]["reason"]
    assert res.manifest["status"] == "incomplete" and res.exit_code == 0
    assert (tmp_path / "api" / "xi_s=0.1.csv").exists()  # kept, and shown

    code = run_and_report(small_study(), tmp_path / "cli", jobs=1, compute=capped_compute)
    out, err = capsys.readouterr()
    assert code == 0
    assert "incomplete" in out and "incomplete: xi_s=0.1: branch 0 (lock-in)" in out
    assert "1 of 3 jobs incomplete" in err and "--strict" in err
    code = run_and_report(small_study(), tmp_path / "cli", jobs=1, compute=capped_compute,
                          strict=True, quiet=True)
    out, err = capsys.readouterr()
    assert code == 1 and out == ""
    assert "error: 1 of 3 jobs incomplete (--strict)" in err
    code = run_and_report(small_study(), tmp_path / "ok", jobs=1, compute=fake_compute,
                          strict=True, quiet=True)
    assert code == 0


class _Seen(list):
    def append_args(self, *args):
        self.append(args)


def test_job_progress_reaches_the_callback_in_process_and_from_fork_workers(tmp_path):
    """A compute that reports ProgressEvents: the runner forwards them per job, throttled."""
    from fake_branches import progress_compute

    for jobs in (1, 2):
        seen = _Seen()
        res = run_study(small_study(), tmp_path / str(jobs), jobs=jobs, plot=False,
                        compute=progress_compute, job_progress=seen.append_args)
        assert res.exit_code == 0
        assert {s[0] for s in seen} == {0, 1, 2}
        for _index, points, omega_s, elapsed in seen:
            assert points >= 1 and 300 <= omega_s <= 450 and elapsed >= 0


def test_plotting_warm_up_finishes_before_an_interrupt(monkeypatch):
    """A SIGTERM during the runner's matplotlib warm-up (runner._prepare_plotting, while a
    core is idle) is held back until the warm-up is done, then raised as Terminated: an
    interrupted ``import matplotlib`` would leave a half-made package for the output stage."""
    import os
    import signal
    import time

    import conductor_cli.study.plotting as plotting
    from conductor_cli.study import runner
    from conductor_cli.study.signals import Terminated, terminate_as_interrupt

    done = []

    def warm_up():
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(0.05)
        done.append(True)

    monkeypatch.setattr(plotting, "warm_up", warm_up)
    with terminate_as_interrupt(), pytest.raises(Terminated):
        runner._prepare_plotting()
    assert done == [True]


def _frames_for_concat():
    """Point frames with the value kinds a branches CSV holds (floats to the format's last
    digit, NaN, ints, bools, text with a comma and a quote, an empty bifurcation)."""
    def frame(xi, n, shift):
        return pd.DataFrame({"xi_s": [xi] * n, "branch": list(range(n)),
                             "omega": [float("nan") if k == 1 else 1e12 * (k + shift)
                                       for k in range(n)],
                             "amplitude": [1.0 / 3.0 + shift * k for k in range(n)],
                             "stable": [k % 2 == 0 for k in range(n)],
                             "bifurcation": ["" if k else 'fold, "a"' for k in range(n)]})
    return [frame(0.05, 3, 0.1), frame(0.1, 0, 0.0), frame(0.15, 4, 1e-9)]


def test_combined_csv_from_the_point_texts_equals_the_combined_table_formatted(monkeypatch):
    """branches.csv is assembled from the points' own CSV texts when their columns and dtypes
    agree (no formatting of the combined table), the same text as formatting it; points of
    other dtypes (ints in one, floats with NaN in the other) format the combined table."""
    from conductor_cli.study import outputs

    study = small_study()
    frames = _frames_for_concat()
    texts = [cio.csv_text(f) for f in frames]
    expected = cio.csv_text(outputs.combine(study, frames))
    formatted = []
    monkeypatch.setattr(outputs, "csv_text", lambda df: formatted.append(len(df))
                        or cio.csv_text(df))
    combined = outputs.combine(study, frames)
    assert outputs.combined_csv_text(combined, frames, texts) == expected
    assert formatted == []  # from the texts
    assert outputs.combined_csv_text(combined, frames, None) == expected
    assert formatted == [7]
    # (an int of 11 digits reads back as is, as a float to the format's 10 digits)
    other = [frames[0].assign(branch=[12345678901, 1, 2]),
             frames[2].assign(branch=[0.5, float("nan"), 2.0, 3.0])]
    other_texts = [cio.csv_text(f) for f in other]
    combined = outputs.combine(study, other)
    assert outputs.combined_csv_text(combined, other, other_texts) == cio.csv_text(combined)
    assert formatted == [7, 7]
    # the same point texts in another column order are not what the combined table has
    swapped = [f[["xi_s", "amplitude", "branch", "stable", "omega", "bifurcation"]]
               for f in frames]
    combined = outputs.combine(study, swapped)
    text = outputs.combined_csv_text(combined, swapped, [cio.csv_text(f) for f in swapped])
    assert text == cio.csv_text(combined)


_HEAP_PROBE = """
import resource, sys
from conductor_cli.study.heap import set_heap_for_numerics
done = set_heap_for_numerics() if sys.argv[1] == "set" else False
import numpy as np
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(200):
    a = np.ones(2**18)  # 2 MiB, touched: a fresh mmap (512 page faults) if above the threshold
    del a
print(done, resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
"""


@pytest.mark.skipif(__import__("platform").libc_ver()[0] != "glibc", reason="glibc's malloc")
def test_the_heap_keeps_large_temporaries_for_jobs():
    """A process started with MALLOC_TRIM_THRESHOLD_ (as dask's nanny starts its workers)
    maps and zeroes every 2 MiB temporary afresh (about 512 page faults each); after
    set_heap_for_numerics it reuses the heap (a few faults in all), with the variable or
    without."""
    import os
    import subprocess
    import sys

    def probe(mode, trim):
        env = {k: v for k, v in os.environ.items() if k != "MALLOC_TRIM_THRESHOLD_"}
        if trim:
            env["MALLOC_TRIM_THRESHOLD_"] = "65536"
        out = subprocess.run([sys.executable, "-c", _HEAP_PROBE, mode], env=env,
                             capture_output=True, text=True, check=True).stdout.split()
        return out[0] == "True", int(out[1])

    fixed, after, plain = probe("no", True), probe("set", True), probe("set", False)
    assert not fixed[0] and after[0] and plain[0]
    assert fixed[1] > 50_000  # 200 fresh mappings of 512 pages
    assert after[1] < 5_000 and plain[1] < 5_000
