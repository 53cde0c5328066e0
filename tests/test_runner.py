"""The study runner on a real Dask LocalCluster: trials kept as they finish, resumed after an
interruption without recomputing, unreadable files recomputed, folders guarded by a lock."""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from cyborgsim.runs.outputs import (
    LOCK_TEXT,
    OutputInUseError,
    OutputLock,
    default_out_dir,
    resumable_output,
    staged_output,
)
from cyborgsim.studies import runner
from cyborgsim.studies.runner import (
    RunnerConfig,
    RunnerError,
    Trial,
    TrialFileWarning,
    run_trials,
)

TESTS = Path(__file__).resolve().parent
ROOT = TESTS.parent
QUIET_2 = RunnerConfig(workers=2, progress=False)


@pytest.fixture(scope="module")
def shared() -> Iterator[RunnerConfig]:
    """One real cluster of 2 worker processes for the tests that need not start their own
    (``--scheduler``): starting one costs seconds."""
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=":0") as cluster:
        yield RunnerConfig(scheduler=cluster.scheduler_address, progress=False)


def square(params: dict) -> dict:
    """A trial: sleeps ``sleep_s``, returns x squared (and a NaN, which JSON must keep)."""
    time.sleep(params.get("sleep_s", 0.0))
    return {"x": params["x"], "square": params["x"] ** 2, "nan": float("nan")}


def fails_on_one(params: dict) -> dict:
    """A trial that raises for x = 1 (after the others had time to finish) and returns what
    JSON cannot hold for x = 2."""
    if params["x"] == 1:
        time.sleep(1.0)
        raise ValueError("trial one fails")
    return {"x": {params["x"]}} if params["x"] == 2 else {"x": params["x"]}


def _trials(n: int, sleep_s: float = 0.0, offset: int = 0) -> list[Trial]:
    return [Trial(f"sq-{i:03d}", {"x": i + offset, "sleep_s": sleep_s}) for i in range(n)]


def test_finished_trials_are_written_and_a_rerun_reuses_them(tmp_path: Path) -> None:
    first = run_trials(square, _trials(4), tmp_path, QUIET_2)  # on an embedded LocalCluster
    assert not first.interrupted and sorted(first.recomputed) == [f"sq-{i:03d}" for i in range(4)]
    assert list(first.results) == [f"sq-{i:03d}" for i in range(4)]  # in the trials' order
    assert first.results["sq-003"]["square"] == 9 and first.workers == 2
    stored = json.loads((tmp_path / "sq-002.json").read_text())
    assert stored["params"] == {"x": 2, "sleep_s": 0.0} and stored["result"]["square"] == 4
    assert not list(tmp_path.glob(".*.tmp"))
    again = run_trials(square, _trials(4), tmp_path, QUIET_2)
    assert again.recomputed == [] and again.skipped == list(first.results)
    assert again.results == json.loads(json.dumps(first.results))  # NaN kept (nan != nan)
    assert repr(again.results) == repr(first.results)
    assert not tmp_path.with_name(tmp_path.name + ".lock").exists()
    runs = json.loads((tmp_path / "_runs.json").read_text())["runs"]  # the rerun computed none
    assert [(r["workers"], r["trials_computed"], r["trials_reused"]) for r in runs] == [(2, 4, 0)]
    assert runs[0]["wall_clock_s"] == pytest.approx(first.wall_clock_s)


def test_a_trial_file_of_other_params_is_recomputed(tmp_path: Path,
                                                    shared: RunnerConfig) -> None:
    first = run_trials(square, _trials(3), tmp_path, shared)
    assert first.workers == 2 and first.scheduler == shared.scheduler
    changed = run_trials(square, _trials(3, offset=10), tmp_path, shared)
    assert sorted(changed.recomputed) == sorted(first.results) and changed.skipped == []
    assert changed.results["sq-000"]["square"] == 100
    assert changed.summary()["trials_computed"] == 3


def test_a_trial_file_made_by_other_code_is_recomputed_and_said_so(
        tmp_path: Path, shared: RunnerConfig, capsys: pytest.CaptureFixture,
        monkeypatch: pytest.MonkeyPatch) -> None:
    run_trials(square, _trials(3), tmp_path, shared)
    stored = json.loads((tmp_path / "sq-001.json").read_text())
    assert stored["code"] == runner.code_fingerprint()
    stored["code"]["source_sha256"] = "0" * 64  # made by older code
    stored["result"]["square"] = -1
    (tmp_path / "sq-001.json").write_text(json.dumps(stored))
    capsys.readouterr()
    again = run_trials(square, _trials(3), tmp_path, shared)
    assert again.recomputed == ["sq-001"] and again.results["sq-001"]["square"] == 1
    lines = [line for line in capsys.readouterr().err.splitlines() if "other code" in line]
    assert len(lines) == 1 and "1 trial file(s)" in lines[0]
    # A code change (a new fingerprint) recomputes every trial.
    monkeypatch.setattr(runner, "code_fingerprint", lambda: {"version": "next"})
    changed = run_trials(square, _trials(3), tmp_path, shared)
    assert sorted(changed.recomputed) == ["sq-000", "sq-001", "sq-002"]
    assert "3 trial file(s) were made by other code" in capsys.readouterr().err
    assert json.loads((tmp_path / "sq-002.json").read_text())["code"] == {"version": "next"}


def test_corrupt_or_truncated_trial_file_is_recomputed_with_a_warning(
        tmp_path: Path, shared: RunnerConfig) -> None:
    run_trials(square, _trials(3), tmp_path, shared)
    (tmp_path / "sq-000.json").write_text('{"format": 1, "key": "sq-0')  # truncated
    (tmp_path / "sq-001.json").write_bytes(b"\xff\xfe\x00garbage")
    with pytest.warns(TrialFileWarning, match="unreadable trial file") as caught:
        again = run_trials(square, _trials(3), tmp_path, shared)
    assert sum(w.category is TrialFileWarning for w in caught) == 2
    assert sorted(again.recomputed) == ["sq-000", "sq-001"] and again.skipped == ["sq-002"]
    assert json.loads((tmp_path / "sq-000.json").read_text())["result"]["square"] == 0


def test_a_failing_trial_stops_the_run_and_keeps_the_finished_ones(
        tmp_path: Path, shared: RunnerConfig) -> None:
    with pytest.raises(ValueError, match="trial one fails"):
        run_trials(fails_on_one, [Trial("t0", {"x": 0}), Trial("t1", {"x": 1})], tmp_path,
                   shared)
    assert json.loads((tmp_path / "t0.json").read_text())["result"] == {"x": 0}
    with pytest.raises(TypeError, match="trial t2: result is not JSON-serialisable"):
        run_trials(fails_on_one, [Trial("t2", {"x": 2})], tmp_path, shared)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t0.json"]  # no temporary files


@pytest.mark.parametrize("listening", [False, True])
def test_unreachable_scheduler_is_a_clear_error_within_seconds(tmp_path: Path,
                                                               listening: bool) -> None:
    """Nothing at the address (refused at once), or a port that accepts and never answers
    (a timeout, not a hang)."""
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        if listening:
            server.listen()
        address = f"tcp://127.0.0.1:{server.getsockname()[1]}"
        start = time.perf_counter()
        with pytest.raises(RunnerError, match=f"scheduler {re.escape(address)}: "
                           + ("no answer within 5 s" if listening else "cannot connect")):
            run_trials(square, _trials(1), tmp_path,
                       RunnerConfig(scheduler=address, progress=False))
    assert time.perf_counter() - start < 15.0
    assert not list(tmp_path.iterdir())


def test_bad_worker_count_and_keys_are_refused(tmp_path: Path) -> None:
    with pytest.raises(RunnerError, match="workers"):
        run_trials(square, _trials(1), tmp_path, RunnerConfig(workers=0))
    with pytest.raises(ValueError, match="trial key"):
        run_trials(square, [Trial("../up", {"x": 1})], tmp_path, QUIET_2)
    with pytest.raises(ValueError, match="given twice"):
        run_trials(square, _trials(1) + _trials(1), tmp_path, QUIET_2)


def test_two_runs_on_one_folder_are_refused_and_a_dead_runs_lock_is_taken_over(
        tmp_path: Path, shared: RunnerConfig) -> None:
    with OutputLock(tmp_path), pytest.raises(OutputInUseError, match=f"process {os.getpid()}"):
        run_trials(square, _trials(1), tmp_path, shared)
    lock_file = tmp_path.with_name(tmp_path.name + ".lock")
    assert not lock_file.exists()
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)
    lock_file.write_text(LOCK_TEXT.format(pid=int(dead.stdout)))  # left by a killed run
    assert run_trials(square, _trials(1), tmp_path, shared).recomputed == ["sq-000"]
    assert not lock_file.exists()


def test_a_partial_folder_this_run_did_not_make_is_never_deleted(tmp_path: Path) -> None:
    out = tmp_path / "study"
    users = tmp_path / "study.partial"
    users.mkdir()
    (users / "data.txt").write_text("a user's data")
    with pytest.raises(FileExistsError, match="not made by"), staged_output(out):
        pass
    with pytest.raises(FileExistsError, match="not made by cyborgsim"), \
            resumable_output(out, "study natural"):
        pass
    assert (users / "data.txt").read_text() == "a user's data" and not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["study.partial"]


@pytest.mark.parametrize("kind", ["file", "symlink", "folder"])
def test_a_lock_name_that_is_not_our_lock_is_never_written_or_removed(tmp_path: Path,
                                                                      kind: str) -> None:
    lock = tmp_path / "study.lock"
    (tmp_path / "mine.txt").write_text("my data\n")
    if kind == "file":
        lock.write_text("my notes\n")
    elif kind == "symlink":
        lock.symlink_to("mine.txt")
    else:
        lock.mkdir()
    with pytest.raises(FileExistsError, match="not made by cyborgsim"), \
            staged_output(tmp_path / "study"):
        pass
    assert (tmp_path / "mine.txt").read_text() == "my data\n"
    assert kind != "file" or lock.read_text() == "my notes\n"
    assert lock.is_symlink() == (kind == "symlink") and lock.is_dir() == (kind == "folder")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine.txt", "study.lock"]


def test_a_lock_holds_our_pid_and_release_removes_only_it(tmp_path: Path) -> None:
    lock = OutputLock(tmp_path / "study").acquire()
    assert lock.path.read_text() == LOCK_TEXT.format(pid=os.getpid())
    lock.path.unlink()
    lock.path.write_text("a user's file put there meanwhile\n")
    lock.release()
    assert lock.path.read_text() == "a user's file put there meanwhile\n"


def test_resuming_with_other_options_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "study"
    indoor = {"scenario": "indoor", "trials": 2, "seed": 0}
    with resumable_output(out, "study search", indoor) as stage:
        (stage.path / "trials").mkdir()
        (stage.path / "trials" / "a.json").write_text("{}")
    with pytest.raises(FileExistsError, match=r"made with --scenario 'indoor' \(given: 'walk'\)"), \
            resumable_output(out, "study search", {**indoor, "scenario": "walk"}):
        pass
    with resumable_output(out, "study search", indoor) as stage:
        assert stage.resumed and (stage.path / "trials" / "a.json").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["study.partial"]


def test_the_default_output_folder_stays_in_runs() -> None:
    for kind in ("scenario-../../escaped", "scenario-/tmp/x", "..", "study natural"):
        out = default_out_dir(kind)
        assert out.parent == ROOT / "runs" and "/" not in out.name and out.name[0] != "."


def test_resumable_output_keeps_trials_until_finished(tmp_path: Path) -> None:
    out = tmp_path / "study"
    with resumable_output(out, "study natural") as stage:
        assert not stage.resumed
    assert not list(tmp_path.iterdir())  # nothing written, nothing left
    with resumable_output(out, "study natural") as stage:
        (stage.path / "trials").mkdir()
        (stage.path / "trials" / "a.json").write_text("{}")
    with pytest.raises(FileExistsError, match="unfinished 'study natural'"), \
            resumable_output(out, "study wallbox"):
        pass
    with resumable_output(out, "study natural") as stage:
        assert stage.resumed and (stage.path / "trials" / "a.json").exists()
        stage.finished = True
    assert sorted(p.name for p in tmp_path.iterdir()) == ["study"]
    assert sorted(p.name for p in out.iterdir()) == ["trials"]


def test_two_runs_given_the_same_out_are_refused(tmp_path: Path) -> None:
    out = tmp_path / "study"
    with staged_output(out) as staging:
        (staging / "summary.json").write_text("{}")
        with pytest.raises(OutputInUseError, match="in use by another run"), \
                staged_output(out):
            pass
        with pytest.raises(OutputInUseError), resumable_output(out, "study natural"):
            pass
        assert (staging / "summary.json").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["study"]


SLOW_RUN = """
import sys, time
from pathlib import Path
from cyborgsim.runs.outputs import staged_output
with staged_output(Path(sys.argv[1])) as staging:
    print("started", flush=True)
    time.sleep(30)
"""


def test_sigterm_leaves_no_partial_folder_and_no_lock(tmp_path: Path) -> None:
    out = tmp_path / "scenario"
    run = subprocess.Popen([sys.executable, "-c", SLOW_RUN, str(out)], cwd=ROOT,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert run.stdout.readline() == "started\n"
    run.send_signal(signal.SIGTERM)
    _, stderr = run.communicate(timeout=30)
    assert run.returncode != 0 and "KeyboardInterrupt" in stderr
    assert not list(tmp_path.iterdir())


def _ctrl_c_enabled() -> None:
    """In the child before it starts: Ctrl-C as in a terminal, even where this test runs in
    the background (a shell starts background jobs with SIGINT ignored, and children inherit
    that)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


STUDY_IN_A_SUBPROCESS = """
import sys
from pathlib import Path
from test_runner import square, _trials
from cyborgsim.studies.runner import RunnerConfig, run_trials
done = run_trials(square, _trials(12, sleep_s=0.6), Path(sys.argv[1]),
                  RunnerConfig(workers=2, progress=False))
print("interrupted" if done.interrupted else "finished", len(done.results), flush=True)
"""


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_killing_a_study_half_way_and_rerunning_recomputes_no_finished_trial(
        tmp_path: Path, signum: int, shared: RunnerConfig) -> None:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(TESTS), str(ROOT)])}
    run = subprocess.Popen([sys.executable, "-c", STUDY_IN_A_SUBPROCESS, str(tmp_path)],
                           cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           text=True, preexec_fn=_ctrl_c_enabled)
    deadline = time.monotonic() + 60.0
    while len(list(tmp_path.glob("sq-*.json"))) < 3 and time.monotonic() < deadline:
        time.sleep(0.05)
    run.send_signal(signum)
    stdout, stderr = run.communicate(timeout=60)
    assert run.returncode == 0, stderr
    kept = {p.stem: p.stat().st_mtime_ns for p in tmp_path.glob("sq-*.json")}
    assert stdout.split() == ["interrupted", str(len(kept))]
    assert 3 <= len(kept) < 12 and not list(tmp_path.glob(".*.tmp"))
    again = run_trials(square, _trials(12, sleep_s=0.6), tmp_path, shared)
    assert not again.interrupted and set(again.skipped) == set(kept)
    assert set(again.recomputed) == {f"sq-{i:03d}" for i in range(12)} - set(kept)
    assert all((tmp_path / f"{k}.json").stat().st_mtime_ns == t for k, t in kept.items())
