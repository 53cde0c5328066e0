"""Progress on stderr (cyborgsim.runs.progress): into a log or a pipe a plain line every few
percent, not a carriage-return bar redrawn thousands of times."""

from __future__ import annotations

import io
import subprocess
import sys
from pathlib import Path

from cyborgsim.constants import REPO_ROOT
from cyborgsim.runs.progress import STEP_PCT, Progress


def test_plain_lines_every_few_percent_when_not_a_terminal() -> None:
    stream = io.StringIO()
    with Progress(1000, "walk", "sim s", stream=stream) as bar:
        for k in range(1000):
            bar.set_postfix_str(f"t = {k} s")
            bar.update(1)
    lines = stream.getvalue().splitlines()
    assert "\r" not in stream.getvalue()
    assert len(lines) == round(100 / STEP_PCT)
    assert lines[-1] == "walk: 1000/1000 sim s (100 %), t = 999 s"


def test_a_stopped_run_ends_with_its_count() -> None:
    stream = io.StringIO()
    bar = Progress(1000, "walk", "sim s", stream=stream)
    bar.update(7)
    bar.close()
    assert stream.getvalue().splitlines() == ["walk: 7/1000 sim s (1 %)"]


def test_search_run_into_a_pipe_writes_few_progress_lines(tmp_path: Path) -> None:
    short = tmp_path / "indoor_short.toml"
    short.write_text((REPO_ROOT / "scenarios" / "indoor.toml").read_text()
                     .replace("duration_s = 900.0", "duration_s = 40.0"))
    result = subprocess.run([sys.executable, "-m", "cyborgsim", "scenario", str(short),
                             "--out", str(tmp_path / "out")], capture_output=True, text=True,
                            cwd=REPO_ROOT, timeout=300)
    assert result.returncode == 0, result.stderr
    progress = [line for line in result.stderr.splitlines() if "sim s" in line]
    assert "\r" not in result.stderr
    assert 1 <= len(progress) <= round(100 / STEP_PCT) + 1, result.stderr
