"""Ctrl-C and SIGTERM at any moment: the retry timer never outlives the interrupt (no SIGALRM,
exit 142), a signal noted while held or swallowed where it was raised is raised at the next
checkpoint, and a runner study stopped at start-up ends within seconds with 130."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import pytest

from cyborgsim.constants import REPO_ROOT
from cyborgsim.runs import interrupts


@pytest.fixture
def installed() -> None:
    """The CLI's handlers, fresh for the test (an earlier test's ``cli.main`` may have left them
    installed, with the signals it received); pytest's put back after."""
    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGALRM)}
    signal.signal(signal.SIGINT, signal.default_int_handler)  # so install() starts afresh
    interrupts.install()
    yield
    signal.setitimer(signal.ITIMER_REAL, 0)
    interrupts._retry.clear()
    interrupts._received.clear()
    for s, handler in saved.items():
        signal.signal(s, handler)


def _frame(filename: str, name: str = "cb") -> SimpleNamespace:
    return SimpleNamespace(f_code=SimpleNamespace(co_filename=filename, co_name=name))


@pytest.mark.parametrize("where", [("<frozen importlib._bootstrap>", "cb"),
                                   ("/usr/lib/python3.11/_weakrefset.py", "_remove"),
                                   ("/somewhere/module.py", "__del__")])
def test_a_signal_where_it_would_be_swallowed_is_raised_later_and_the_timer_cancelled(
        installed: None, where: tuple[str, str]) -> None:
    interrupts._handler(signal.SIGINT, _frame(*where))  # noted, retried in RETRY_S
    assert signal.getitimer(signal.ITIMER_REAL)[0] > 0
    with pytest.raises(KeyboardInterrupt):
        interrupts._handler(signal.SIGTERM, None)  # a second one, raised at once
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)  # no SIGALRM left to kill us
    assert interrupts.exit_code() == 130


def test_the_retry_raises_once_outside_and_leaves_no_timer(installed: None) -> None:
    interrupts._handler(signal.SIGTERM, _frame("<frozen importlib._bootstrap>"))
    with pytest.raises(interrupts.Terminated):
        time.sleep(1.0)  # the SIGALRM retry arrives here, outside the import system
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)
    assert interrupts.exit_code() == 143


def test_a_signal_while_held_is_raised_by_the_next_check(installed: None) -> None:
    with interrupts.signals_held():
        signal.raise_signal(signal.SIGINT)
        interrupts.check()  # not inside the held step
    with pytest.raises(KeyboardInterrupt):
        interrupts.check()


def test_check_does_nothing_without_the_handlers() -> None:
    saved = signal.signal(signal.SIGINT, signal.default_int_handler)  # not the CLI's
    interrupts._received[:] = [signal.SIGINT]
    try:
        interrupts.check()  # another handler: a signal of an earlier run is not this run's
    finally:
        interrupts._received.clear()
        signal.signal(signal.SIGINT, saved)


STUDY = ["study", "strategies", "--trials", "2", "--hours", "0.01", "--workers", "1"]


def _handlers_installed(pid: int) -> bool:
    """Whether the process catches SIGALRM, as only ``interrupts.install()`` makes it (before
    that, a Ctrl-C meets Python's own handler, as in any Python program)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    caught = int(next(ln for ln in status.splitlines() if ln.startswith("SigCgt:")).split()[1],
                 16)
    return bool(caught >> (signal.SIGALRM - 1) & 1)


@pytest.mark.parametrize("after_partial_s", [None, 0.0, 0.5, 1.0])
def test_ctrl_c_at_start_up_of_a_runner_study_ends_it_with_130(
        tmp_path: Path, after_partial_s: float | None) -> None:
    """SIGINT as soon as the handlers are installed (the imports follow), or as the staging
    folder appears and while the Dask cluster starts: exit 130 within seconds, never 142, no
    traceback."""
    def ctrl_c_enabled() -> None:
        signal.signal(signal.SIGINT, signal.SIG_DFL)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "cyborgsim", *STUDY, "--out", str(out)],
                            cwd=REPO_ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, preexec_fn=ctrl_c_enabled)
    deadline = time.monotonic() + 60
    while not (_handlers_installed(proc.pid) if after_partial_s is None
               else out.with_name("out.partial").exists()) and proc.poll() is None \
            and time.monotonic() < deadline:
        time.sleep(0.002)
    time.sleep(after_partial_s or 0.0)
    sent = time.monotonic()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=90)
    assert proc.returncode == 130, err
    assert time.monotonic() - sent < 30.0  # a hang guard for a loaded 2-core machine
    assert "Traceback" not in err and "Exception ignored" not in err, err


def test_the_exit_code_survives_a_keyboard_interrupt_caught_after_an_exec(tmp_path: Path) -> None:
    """``python -m``: a KeyboardInterrupt that once escaped an exec of a string (as one raised
    while dataclasses build their methods does) must not turn exit 143 into death by SIGINT."""
    (tmp_path / "stopped.py").write_text(
        "from cyborgsim.runs import interrupts\n"
        "try:\n    exec('raise KeyboardInterrupt')\nexcept KeyboardInterrupt:\n    pass\n"
        "interrupts.exit_with(143)\n")
    done = subprocess.run([sys.executable, "-m", "stopped"], cwd=tmp_path, timeout=60,
                          env={"PYTHONPATH": str(REPO_ROOT), "PATH": "/usr/bin:/bin"})
    assert done.returncode == 143
