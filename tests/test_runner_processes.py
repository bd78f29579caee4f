"""Signals, worker processes, the output lock and live progress, through the real console
script (a subprocess, as a user runs it): what only a real process tree shows.

Linux only (/proc, fork, flock); each test keeps the command in its own session and kills
that session at the end, so no process outlives a test.
"""

from __future__ import annotations

import contextlib
import fcntl
import gc
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.skipif(not sys.platform.startswith("linux"), reason="Linux only"),
              pytest.mark.slow]

EXE = shutil.which("conductor") or str(Path(sys.executable).with_name("conductor"))

QUICK = """study: quick
sweep:
  c_d: [94.3, 94.4]
continuation:
  omega_s: [420, 430]
"""

# four jobs of a few seconds each: the workers are busy when the parent is signalled
BUSY = """study: busy
model:
  beam_modes: 4
sweep:
  c_d: [60, 70, 80, 90]
continuation:
  omega_s: [300, 450]
"""


def write_study(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "study.yaml"
    path.write_text(text)
    return path


def _default_stop_signals() -> None:
    """In the child before exec: SIGINT and SIGTERM as in a terminal's foreground job. An
    ignored signal is inherited across exec, and conductor keeps an inherited 'ignore' (a
    background job's). A test run started in the background of a non-interactive shell has
    SIGINT ignored (bash does that without job control) and would pass it on: the sweep
    then ran to its end, exit 0 and no message, after a SIGINT during plotting."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def start(*args: str) -> subprocess.Popen:
    return subprocess.Popen([EXE, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True, preexec_fn=_default_stop_signals)


def children(pid: int) -> list[int]:
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except OSError:
        return []
    return [int(p) for p in text.split()]


def process_state(pid: int) -> str | None:
    """The state letter of /proc/PID/stat (R, S, T, Z, ...); None when it is gone."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return None


def alive(pid: int) -> bool:
    return process_state(pid) not in (None, "Z")


def wait_for(predicate, timeout: float, step: float = 0.01) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(step)
    return False


@contextlib.contextmanager
def session(proc: subprocess.Popen):
    """Kill whatever is left of the command's session (process group) at the end."""
    try:
        yield proc
    finally:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(proc.pid, signal.SIGKILL)
        with contextlib.suppress(Exception):
            proc.communicate(timeout=5)


def busy_workers(proc: subprocess.Popen, n: int = 2) -> list[int]:
    assert wait_for(lambda: len(children(proc.pid)) >= n or proc.poll() is not None, 60)
    workers = children(proc.pid)
    assert len(workers) >= n, f"no workers: exit {proc.poll()}"
    time.sleep(0.5)  # inside their first jobs
    return workers


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_workers_die_with_the_parent_and_release_the_pipes(tmp_path, sig):
    """kill -KILL / kill -TERM of the sweep: no worker keeps running or keeps the pipes."""
    study = write_study(tmp_path, BUSY)
    with session(start("sweep", str(study), "--out", str(tmp_path / "out"), "--jobs", "2",
                       "--quiet")) as proc:
        workers = busy_workers(proc)
        os.kill(proc.pid, sig)
        # communicate returns only when every holder of stdout/stderr has exited
        out, err = proc.communicate(timeout=15)
        assert wait_for(lambda: not any(alive(w) for w in workers), 5)
    if sig == signal.SIGTERM:
        text = err.decode()
        assert proc.returncode == 128 + signal.SIGTERM, text
        assert "terminated (SIGTERM): finished jobs are kept in" in text
        assert "Traceback" not in text
        man = json.loads((tmp_path / "out" / "manifest.json").read_text())
        assert man["status"] == "interrupted"
        assert not list((tmp_path / "out").glob(".tmp-*"))


def stopped(pid: int) -> bool:
    return process_state(pid) in ("T", "t")


def plot_temporaries(out: Path) -> list[Path]:
    return list(out.glob(".tmp-*.svg")) + list(out.glob(".tmp-*.png"))


def interrupt_while_plotting(study: Path, out: Path) -> tuple[bool, subprocess.Popen, str]:
    """Start a sweep; as soon as a temporary plot file appears, freeze its process group
    (SIGSTOP), look whether a plot is still being written, send SIGINT and let it go on
    (SIGCONT). Returns (a plot was being written when SIGINT was sent, process, stderr).

    The freeze makes "during plotting" a checked fact instead of a timing assumption: in a
    long pytest process a garbage collection between seeing the file and sending the signal
    can take longer than the ~0.3 s the plots take, and the sweep then has already
    finished (exit 0) when the signal comes."""
    with session(start("sweep", str(study), "--out", str(out), "--quiet")) as proc:
        gc.disable()  # no collection between seeing the file and freezing the group
        try:
            plotting = wait_for(lambda: bool(plot_temporaries(out)) or proc.poll() is not None,
                                60, step=0.001)
            assert plotting and proc.poll() is None, "the run ended before plotting"
            os.killpg(proc.pid, signal.SIGSTOP)
        finally:
            gc.enable()
        assert wait_for(lambda: stopped(proc.pid), 10), "the sweep did not stop"
        writing = bool(plot_temporaries(out))  # only the (frozen) sweep renames or removes them
        os.killpg(proc.pid, signal.SIGINT)
        os.killpg(proc.pid, signal.SIGCONT)
        _, err = proc.communicate(timeout=30)
    return writing, proc, err.decode()


def test_ctrl_c_during_plotting_always_interrupts(tmp_path):
    """SIGINT to the process group (Ctrl-C) while the PNG/SVG are being written: exit 130,
    one message, no traceback, no plot or temporary file, manifest 'interrupted'.

    Three interrupted runs are required; a try in which the frozen sweep had already
    finished its plots does not count (at most 10 tries)."""
    study = write_study(tmp_path, QUICK)
    interrupted = 0
    for attempt in range(10):
        out = tmp_path / f"out{attempt}"
        writing, proc, text = interrupt_while_plotting(study, out)
        if not writing:
            continue
        interrupted += 1
        assert proc.returncode == 130, (attempt, text)
        assert text.strip().splitlines() == [
            f"interrupted: finished jobs are kept in {out}; rerun to resume"], text
        assert not list(out.glob("*.png")) and not list(out.glob("*.svg"))
        assert not list(out.glob(".tmp-*"))
        assert json.loads((out / "manifest.json").read_text())["status"] == "interrupted"
        if interrupted == 3:
            break
    assert interrupted == 3, f"only {interrupted} of 10 tries froze the sweep while plotting"


def test_temp_files_of_a_killed_run_are_removed(tmp_path):
    study = write_study(tmp_path, QUICK)
    out = tmp_path / "out"
    out.mkdir()
    (out / ".tmp-branches.abc123.csv").write_text("half a fi")
    (out / ".tmp-quick.xyz.svg").write_text("<svg")
    proc = subprocess.run([EXE, "sweep", str(study), "--out", str(out), "--quiet"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert not list(out.glob(".tmp-*"))
    assert (out / "branches.csv").exists()


def test_second_run_on_the_same_output_directory_is_refused(tmp_path):
    """While a run holds --out, another one gets one line and exit 2, and writes nothing."""
    study = write_study(tmp_path, QUICK)
    out = tmp_path / "out"
    out.mkdir()
    fd = os.open(out, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # as a running sweep holds it
        proc = subprocess.run([EXE, "sweep", str(study), "--out", str(out), "--quiet"],
                              capture_output=True, text=True, timeout=120)
    finally:
        os.close(fd)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "in use by another conductor run" in lines[0], proc.stderr
    assert list(out.iterdir()) == []
    again = subprocess.run([EXE, "sweep", str(study), "--out", str(out), "--quiet"],
                           capture_output=True, text=True, timeout=120)
    assert again.returncode == 0, again.stderr


def test_two_concurrent_sweeps_do_not_mix(tmp_path):
    """Two real sweeps started together on one --out: one runs, the other exits 2."""
    study = write_study(tmp_path, BUSY.replace("[60, 70, 80, 90]", "[60, 70]"))
    out = tmp_path / "out"
    out.mkdir()
    with session(start("sweep", str(study), "--out", str(out), "--quiet")) as first:
        assert wait_for(lambda: (out / "manifest.json").exists(), 60)
        second = subprocess.run([EXE, "sweep", str(study), "--out", str(out), "--quiet"],
                                capture_output=True, text=True, timeout=120)
        first.communicate(timeout=120)
    assert first.returncode == 0
    assert second.returncode == 2 and "in use" in second.stderr


def test_svg_png_and_csvs_byte_identical_after_resume(tmp_path):
    study = write_study(tmp_path, QUICK)
    out = tmp_path / "out"

    def run(*extra):
        proc = subprocess.run([EXE, "sweep", str(study), "--out", str(out), "--quiet", *extra],
                              capture_output=True, text=True, timeout=120)
        assert proc.returncode == 0, proc.stderr
        return {p.name: p.read_bytes() for p in out.iterdir() if p.suffix != ".json"}

    first = run()
    assert run() == first  # every job cached
    (out / "c_d=94.4.csv").unlink()
    assert run() == first  # one computed, one cached
    assert run("--force") == first


def test_live_progress_from_fork_workers(tmp_path):
    """--progress with stderr not a terminal: plain lines per running job, from the forked
    workers; nothing without --progress (stderr is a pipe) or with --quiet."""
    study = write_study(tmp_path, QUICK)

    def sweep(*extra):
        return subprocess.run([EXE, "sweep", str(study), "--out", str(tmp_path / "o"),
                               "--force", "--jobs", "2", *extra],
                              capture_output=True, text=True, timeout=120)

    shown = sweep("--progress")
    assert shown.returncode == 0, shown.stderr
    lines = [ln for ln in shown.stderr.splitlines() if ln.startswith("progress: ")]
    for label in ("c_d=94.3", "c_d=94.4"):
        mine = [ln for ln in lines if ln.startswith(f"progress: {label}: ")]
        assert mine, shown.stderr
        assert all(" points, omega_s = " in ln and ln.endswith(" s") for ln in mine)
    assert "progress: " not in sweep().stderr
    assert "progress: " not in sweep("--progress", "--quiet").stderr


def test_live_progress_on_a_terminal_by_default(tmp_path):
    """stderr a terminal (a pseudo-terminal here), no option: the running jobs' lines are
    drawn under the bar."""
    import pty
    import re
    import select

    study = write_study(tmp_path, QUICK)
    pid, fd = pty.fork()
    if pid == 0:  # child: the command on the terminal
        os.execv(EXE, [EXE, "sweep", str(study), "--out", str(tmp_path / "o"), "--jobs", "2"])
    text = b""
    try:
        while select.select([fd], [], [], 120)[0]:
            try:
                chunk = os.read(fd, 65536)
            except OSError:  # EIO: the terminal's other side closed
                break
            if not chunk:
                break
            text += chunk
    finally:
        _, status = os.waitpid(pid, 0)
        os.close(fd)
    assert os.waitstatus_to_exitcode(status) == 0
    lines = set(re.findall(r"(c_d=94\.[34]): (\d+) points, omega_s = ([0-9.]+), ([0-9.]+) s",
                           text.decode("utf-8", "replace")))
    assert {label for label, *_ in lines} == {"c_d=94.3", "c_d=94.4"}, text[-2000:]
    assert all(410 <= float(w) <= 440 for _, _, w, _ in lines)
