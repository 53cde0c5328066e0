"""The study runner on a real Dask LocalCluster: trials kept as they finish, resumed after an
interruption without recomputing, unreadable files recomputed, folders guarded by a lock."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cyborgsim.outputs import OutputInUseError, OutputLock, resumable_output, staged_output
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


def square(params: dict) -> dict:
    """A trial: sleeps ``sleep_s``, returns x squared (and a NaN, which JSON must keep)."""
    time.sleep(params.get("sleep_s", 0.0))
    return {"x": params["x"], "square": params["x"] ** 2, "nan": float("nan")}


def _trials(n: int, sleep_s: float = 0.0, offset: int = 0) -> list[Trial]:
    return [Trial(f"sq-{i:03d}", {"x": i + offset, "sleep_s": sleep_s}) for i in range(n)]


def test_finished_trials_are_written_and_a_rerun_reuses_them(tmp_path: Path) -> None:
    first = run_trials(square, _trials(4), tmp_path, QUIET_2)
    assert not first.interrupted and sorted(first.recomputed) == [f"sq-{i:03d}" for i in range(4)]
    assert list(first.results) == [f"sq-{i:03d}" for i in range(4)]  # in the trials' order
    assert first.results["sq-003"]["square"] == 9 and first.workers == 2
    stored = json.loads((tmp_path / "sq-002.json").read_text())
    assert stored["params"] == {"x": 2, "sleep_s": 0.0} and stored["result"]["square"] == 4
    assert not list(tmp_path.glob(".*.tmp")) and not (tmp_path.with_name("x.lock")).exists()
    again = run_trials(square, _trials(4), tmp_path, QUIET_2)
    assert again.recomputed == [] and again.skipped == list(first.results)
    assert again.results == json.loads(json.dumps(first.results))  # NaN kept (nan != nan)
    assert repr(again.results) == repr(first.results)
    changed = run_trials(square, _trials(4, offset=10), tmp_path, QUIET_2)  # other params
    assert sorted(changed.recomputed) == sorted(first.results)
    assert changed.results["sq-000"]["square"] == 100
    assert changed.summary()["trials_computed"] == 4


def test_corrupt_or_truncated_trial_file_is_recomputed_with_a_warning(tmp_path: Path) -> None:
    run_trials(square, _trials(3), tmp_path, QUIET_2)
    (tmp_path / "sq-000.json").write_text('{"format": 1, "key": "sq-0')  # truncated
    (tmp_path / "sq-001.json").write_bytes(b"\xff\xfe\x00garbage")
    with pytest.warns(TrialFileWarning, match="unreadable trial file") as caught:
        again = run_trials(square, _trials(3), tmp_path, QUIET_2)
    assert len(caught) == 2
    assert sorted(again.recomputed) == ["sq-000", "sq-001"] and again.skipped == ["sq-002"]
    assert json.loads((tmp_path / "sq-000.json").read_text())["result"]["square"] == 0


def test_unreachable_scheduler_is_a_clear_error_within_seconds(tmp_path: Path) -> None:
    start = time.perf_counter()
    with pytest.raises(RunnerError, match=r"scheduler tcp://127\.0\.0\.1:9: no answer"):
        run_trials(square, _trials(1), tmp_path,
                   RunnerConfig(scheduler="tcp://127.0.0.1:9", progress=False))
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
        tmp_path: Path) -> None:
    with OutputLock(tmp_path), pytest.raises(OutputInUseError, match=f"process {os.getpid()}"):
        run_trials(square, _trials(1), tmp_path, QUIET_2)
    lock_file = tmp_path.with_name(tmp_path.name + ".lock")
    assert not lock_file.exists()
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)
    lock_file.write_text(dead.stdout)  # left by a run that was killed
    assert run_trials(square, _trials(1), tmp_path, QUIET_2).recomputed == ["sq-000"]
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
        tmp_path: Path, signum: int) -> None:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(TESTS), str(ROOT)])}
    run = subprocess.Popen([sys.executable, "-c", STUDY_IN_A_SUBPROCESS, str(tmp_path)],
                           cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           text=True)
    deadline = time.monotonic() + 60.0
    while len(list(tmp_path.glob("sq-*.json"))) < 3 and time.monotonic() < deadline:
        time.sleep(0.05)
    run.send_signal(signum)
    stdout, stderr = run.communicate(timeout=60)
    assert run.returncode == 0, stderr
    kept = {p.stem: p.stat().st_mtime_ns for p in tmp_path.glob("sq-*.json")}
    assert stdout.split() == ["interrupted", str(len(kept))]
    assert 3 <= len(kept) < 12 and not list(tmp_path.glob(".*.tmp"))
    again = run_trials(square, _trials(12, sleep_s=0.6), tmp_path, QUIET_2)
    assert not again.interrupted and set(again.skipped) == set(kept)
    assert set(again.recomputed) == {f"sq-{i:03d}" for i in range(12)} - set(kept)
    assert all((tmp_path / f"{k}.json").stat().st_mtime_ns == t for k, t in kept.items())
