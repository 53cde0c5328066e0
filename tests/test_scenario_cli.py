"""Scenario files and the CLI: the walk scenario's outputs and one-line errors on bad input."""

from __future__ import annotations

import itertools
import json
import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cyborgsim.constants import REPO_ROOT
from cyborgsim.scenario import loader as scenario
from cyborgsim.schema import ScenarioError

WALK = (REPO_ROOT / "scenarios" / "walk.toml").read_text()


def _cli(*args: str, cwd: Path = REPO_ROOT) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cyborgsim", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=300)


def test_walk_scenario_writes_summary_trajectory_and_plot(tmp_path: Path) -> None:
    short = tmp_path / "short_walk.toml"
    short.write_text(WALK.replace("duration_s = 10.0", "duration_s = 2.0"))
    out = tmp_path / "out"
    result = _cli("scenario", str(short), "--out", str(out))
    assert result.returncode == 0, result.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["duration_s"] == pytest.approx(2.0)
    assert summary["insects"][0]["net_displacement_m"] > 0.05
    lines = (out / "trajectory.csv").read_text().splitlines()
    assert lines[0].startswith("t_s,x_m,y_m,z_m") and len(lines) == 202
    assert (out / "path.png").stat().st_size > 1000


@pytest.mark.parametrize(("edit", "message"), [
    (("backpack_mass_kg = 0.003", "backpack_mass_kg = -0.002"),
     "key 'insects[0].backpack_mass_kg' = -0.002 is out of range"),
    (("step_frequency_hz = 6.0", "step_frequency_hz = 15.0"),
     "key 'insects[0].cpg.step_frequency_hz' = 15.0 is out of range"),
    (("seed = 0", "seed = 0\ncolour = 'red'"), "unknown key 'colour'"),
    (("duration_s = 10.0", "duration_s = 'long'"), "key 'duration_s' = 'long' has the wrong type"),
    (("x_m = -0.35", "x_m = 3.0"), "outside the arena"),
    (('model = "mems"', 'model = "mems"\nparams = { accel_range_g = 3.0 }'),
     "key 'imu.params'"),
])
def test_bad_scenario_gives_one_line_exit_2_and_no_output(tmp_path: Path, edit, message) -> None:
    bad = tmp_path / "bad.toml"
    assert edit[0] in WALK
    bad.write_text(WALK.replace(edit[0], edit[1], 1))
    out = tmp_path / "out"
    result = _cli("scenario", str(bad), "--out", str(out))
    assert result.returncode == 2
    assert message in result.stderr and str(bad) in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and "Traceback" not in result.stderr
    assert not out.exists() and not (tmp_path / "out.partial").exists()


def test_missing_file_and_unknown_name(tmp_path: Path) -> None:
    result = _cli("scenario", str(tmp_path / "nope.toml"))
    assert result.returncode == 2 and "no such scenario file" in result.stderr
    result = _cli("scenario", "no-such-scenario")
    assert result.returncode == 2 and "unknown scenario 'no-such-scenario'" in result.stderr
    assert "walk" in result.stderr


def test_load_by_name_fills_defaults() -> None:
    s = scenario.load("walk")
    assert s.name == "walk" and s.arena.boxes == ()
    assert s.insects[0].placement.foot_friction == 1.0


def test_every_controller_kind_has_one_backpack_program() -> None:
    from cyborgsim.runs.backpacks import PROGRAMS
    from cyborgsim.scenario.spec import CONTROLLER_SPECS, SCHEMA

    kinds = SCHEMA.fields["insects"].fields["controller"].fields["kind"].choices
    assert tuple(CONTROLLER_SPECS) == kinds == tuple(PROGRAMS)
    assert all(PROGRAMS[k].spec is CONTROLLER_SPECS[k] for k in kinds)


def test_a_studys_table_gets_the_files_checks() -> None:
    table = {"insects": [{"camera": True, "controller": {"kind": "oven_tracking"}}]}
    with pytest.raises(ScenarioError, match=r"<study>: key 'insects\[0\].tracking'"):
        scenario.from_dict(table, Path("<study>"))
    table["insects"][0]["tracking"] = True
    s = scenario.from_dict(table, Path("<study>"))
    assert s.name == "<study>" and s.insects[0].controller.step_m == 1.5


def test_invalid_toml_is_a_scenario_error(tmp_path: Path) -> None:
    bad = tmp_path / "broken.toml"
    bad.write_text("name = \n")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        scenario.load(str(bad))


def test_waypoints_scenario_reaches_five_waypoints_in_order(tmp_path: Path) -> None:
    out = tmp_path / "wp"
    result = _cli("scenario", "waypoints", "--out", str(out))
    assert result.returncode == 0, result.stderr
    insect = json.loads((out / "summary.json").read_text())["insects"][0]
    assert insect["waypoints_reached"] == 5
    times = insect["arrival_times_s"]
    assert times == sorted(times) and len(times) == 5
    points = insect["waypoints_m"]
    gaps = [math.dist(a, b) for a, b in itertools.pairwise(points)]
    assert all(g == pytest.approx(0.5) for g in gaps)


THERMAL = (REPO_ROOT / "scenarios" / "thermal_view.toml").read_text()


def test_thermal_view_writes_frames_mosaic_and_video_without_gl(tmp_path: Path) -> None:
    short = tmp_path / "tv.toml"
    short.write_text(THERMAL.replace("duration_s = 22.0", "duration_s = 3.0")
                     .replace('backend = "auto"', 'backend = "raycast"'))
    out = tmp_path / "out"
    result = _cli("scenario", str(short), "--out", str(out))
    assert result.returncode == 0, result.stderr
    insect = json.loads((out / "summary.json").read_text())["insects"][0]
    assert insect["thermal_frames"] == 6 and insect["thermal_backend"] == "raycast"
    assert (out / "thermal_view_mosaic.png").stat().st_size > 1000
    assert (out / "thermal_view.mp4").stat().st_size > 1000


@pytest.mark.parametrize(("edit", "message"), [
    (("x_m = -0.6\n", "x_m = -2.45\n"), "outside the arena"),
    (("params = { surface_c = 45.0 }", "params = { surface_c = -300.0 }"), "absolute zero"),
    (("params = { surface_c = 45.0 }", "params = { emissivity = 1.5 }"), "emissivity"),
    (('kind = "oven"', 'kind = "dragon"'), "key 'objects[1].kind' = 'dragon' is not allowed"),
])
def test_bad_thermal_objects_are_scenario_errors(tmp_path: Path, edit, message) -> None:
    assert edit[0] in THERMAL
    bad = tmp_path / "bad_thermal.toml"
    bad.write_text(THERMAL.replace(edit[0], edit[1], 1))
    result = _cli("scenario", str(bad), "--out", str(tmp_path / "out"))
    assert result.returncode == 2, result.stderr
    assert message in result.stderr and len(result.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_interrupted_run_keeps_what_it_recorded(tmp_path: Path) -> None:
    long = tmp_path / "long_walk.toml"
    long.write_text(WALK.replace("duration_s = 10.0", "duration_s = 3600.0"))
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "cyborgsim", "scenario", str(long), "--out",
                             str(out)], cwd=REPO_ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    partial = tmp_path / "out.partial"
    deadline = time.monotonic() + 60
    while not partial.exists() and time.monotonic() < deadline:
        time.sleep(0.2)
    time.sleep(3.0)  # let it record a while
    proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=120)
    assert proc.returncode == 130
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True and 0 < summary["duration_s"] < 3600
    rows = (out / "trajectory.csv").read_text().splitlines()
    assert len(rows) == round(summary["duration_s"] / 0.01) + 2
