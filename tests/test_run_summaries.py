"""What run summaries say about the world (issue 26): every person in a search scene is a
possible find, the report's error is measured to the one found; MuJoCo's warnings are counted
into every scenario and search run's summary and said on stderr."""

from __future__ import annotations

import json
import math
import signal
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from cyborgsim import cli
from cyborgsim.constants import REPO_ROOT
from cyborgsim.runs.simulation import Simulation

INDOOR = (REPO_ROOT / "scenarios" / "indoor.toml").read_text()
# The insect starts 1.2 m from a second person, the file's first one 4 m away: it finds the
# second within seconds.
TWO_PEOPLE = INDOOR.replace("duration_s = 900.0", "duration_s = 10.0").replace(
    "x_m = -2.1\ny_m = -3.0\nyaw_deg = -135.0", "x_m = 0.0\ny_m = -1.0\nyaw_deg = 60.0") + """
[[objects]]
kind = "person_seated"
name = "second_person"
x_m = 0.6
y_m = 0.2
yaw_deg = -120.0
"""
WALK = (REPO_ROOT / "scenarios" / "walk.toml").read_text().replace(
    "duration_s = 10.0", "duration_s = 0.1").replace("plot = true", "plot = false")


@pytest.fixture(autouse=True)
def restore_signals() -> Iterator[None]:
    """``cli.main`` installs its SIGINT/SIGTERM/SIGALRM handlers: put pytest's back."""
    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGALRM)}
    yield
    for s, handler in saved.items():
        signal.signal(s, handler)


def _run(tmp_path: Path, text: str, capsys: pytest.CaptureFixture) -> tuple[dict, str]:
    (tmp_path / "s.toml").write_text(text)
    code = cli.main(["scenario", str(tmp_path / "s.toml"), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 0, err
    return json.loads((tmp_path / "out" / "summary.json").read_text()), err


def _nan_velocity_once(monkeypatch: pytest.MonkeyPatch) -> None:
    """The first control period starts from a NaN velocity: MuJoCo warns (mjWARN_BADQVEL)
    and resets the state."""
    step = Simulation.step

    def step_from_nan(sim: Simulation):
        if sim.time_s == 0.0:
            sim.world.data.qvel[0] = np.nan
        return step(sim)

    monkeypatch.setattr(Simulation, "step", step_from_nan)


def test_the_error_is_to_the_person_found_and_every_person_is_listed(
        tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    summary, _ = _run(tmp_path, TWO_PEOPLE, capsys)
    assert summary["found"]
    people = {p["name"]: p for p in summary["people"]}
    assert list(people) == ["person", "second_person"]  # file order
    assert people["second_person"]["found"] and not people["person"]["found"]
    report = summary["victim_report"]["position_m"]
    for p in people.values():
        assert p["distance_from_report_m"] == pytest.approx(
            math.hypot(report[0] - p["xy_m"][0], report[1] - p["xy_m"][1]))
    assert summary["person_true_xy_m"] == [0.6, 0.2]
    assert summary["victim_error_m"] == people["second_person"]["distance_from_report_m"] < 0.5
    assert people["person"]["distance_from_report_m"] > 2.5
    assert summary["mujoco_warnings"] == {"by_type": {}, "total": 0}


def test_mujoco_warnings_are_counted_in_a_scenario_summary(
        tmp_path: Path, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)  # MuJoCo appends its own message to ./MUJOCO_LOG.TXT
    (tmp_path / "clean").mkdir()
    clean, err = _run(tmp_path / "clean", WALK, capsys)
    assert clean["mujoco_warnings"] == {"by_type": {}, "total": 0} and "MuJoCo" not in err
    _nan_velocity_once(monkeypatch)
    (tmp_path / "bad").mkdir()
    summary, err = _run(tmp_path / "bad", WALK, capsys)
    assert summary["mujoco_warnings"] == {"by_type": {"mjWARN_BADQVEL": 1}, "total": 1}
    lines = [line for line in err.splitlines() if "MuJoCo warned" in line]
    assert len(lines) == 1 and "mjWARN_BADQVEL x 1" in lines[0], err


def test_mujoco_warnings_are_counted_in_a_search_summary(
        tmp_path: Path, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    _nan_velocity_once(monkeypatch)
    summary, err = _run(tmp_path, TWO_PEOPLE.replace("duration_s = 10.0", "duration_s = 0.5"),
                        capsys)
    assert summary["mujoco_warnings"] == {"by_type": {"mjWARN_BADQVEL": 1}, "total": 1}
    assert sum("MuJoCo warned 1 time(s)" in line for line in err.splitlines()) == 1, err
