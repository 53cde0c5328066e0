"""The blob study, the thermal-view outputs and the thermal benchmark."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import imageio.v2 as imageio
import numpy as np
import pytest

from cyborgsim.analysis.thermal_mosaic import render_thermal_mosaic
from cyborgsim.bench.thermal import bench_thermal
from cyborgsim.studies.blob import (
    DISTANCES_M,
    POSTURES,
    REFERENCES,
    hottest_region,
    run_blob_study,
)
from cyborgsim.studies.thermal_view import run_thermal_walk


def test_blob_study_writes_the_summary_and_plots(tmp_path: Path) -> None:
    summary = run_blob_study(tmp_path, frames_per_distance=25, seed=3)
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk["per_distance"] == summary["per_distance"]
    every = summary["per_distance"]
    assert {(r["posture"], r["reference"]) for r in every} == {
        (p, ref) for p in POSTURES for ref in REFERENCES}
    by = {(p, ref): [r for r in every if (r["posture"], r["reference"]) == (p, ref)]
          for p in POSTURES for ref in REFERENCES}
    # the seated person's torso front is 0.60 m behind its toes: the camera 0.6 m further
    # from the body stands where it stood at the toes' distance
    toes, body = by["seated", "toes"], by["seated", "body"]
    for near, far in zip(toes, body[1:], strict=False):
        assert far["thermal_info_pct"] == pytest.approx(near["thermal_info_pct"], rel=0.1)
    assert len(by["standing", "body"]) == len(DISTANCES_M)
    rows = toes
    assert [r["distance_m"] for r in rows] == list(DISTANCES_M)
    assert DISTANCES_M[0] == 0.6 and DISTANCES_M[-1] == 5.4
    for r in rows:
        assert 0.0 <= r["accuracy"] <= 1.0 and 0.0 <= r["outdoor_rule_pass_rate"] <= 1.0
        assert r["n_frames"] == 25
    info = [r["thermal_info_pct"] for r in rows]
    # Falls with distance; far out, where the person covers ~2 px and the lens blur is the
    # diffraction limit (~0.04 px), the mean of 25 frames may rise by a fraction of a pixel.
    one_pixel_pct = 100.0 / 1024
    assert all(a >= b - 0.5 * one_pixel_pct for a, b in itertools.pairwise(info))
    assert info[0] > 10 * info[-1]
    assert info[0] > 4.9 > info[2]  # close up only: the Phase II -> III threshold
    assert rows[0]["accuracy"] >= 0.9
    assert (tmp_path / "blob_vs_distance.png").stat().st_size > 10_000
    assert (tmp_path / "example_frames.png").stat().st_size > 10_000
    with pytest.raises(ValueError, match="frames_per_distance"):
        run_blob_study(tmp_path, frames_per_distance=2)


def test_hottest_region_is_the_component_holding_the_maximum() -> None:
    frame = np.full((32, 32), 25.0)
    frame[5:9, 5:9] = 30.0
    frame[20:25, 20:25] = 34.0
    region = hottest_region(frame)
    assert region[22, 22] and not region[6, 6]
    assert region.sum() == 25 - 4  # the 3x3 median trims the square's corners


def test_mosaic_and_video_hold_every_frame(tmp_path: Path) -> None:
    frames = [np.full((32, 32), 25.0) + k for k in range(5)]
    paths = render_thermal_mosaic(frames, [0.0, 1.0, 2.0, 3.0, 4.0], tmp_path, fps=1.0)
    assert paths["mosaic_png"].stat().st_size > 5_000
    reader = imageio.get_reader(paths["mp4"])
    video = [f for f in reader]
    assert len(video) == 5 and video[0].shape == (320, 320, 3)
    # Warmer frames are brighter on the colour map.
    assert video[4][100:200, 100:200].mean() > video[0][100:200, 100:200].mean()
    with pytest.raises(ValueError, match="one capture time per frame"):
        render_thermal_mosaic(frames, [0.0], tmp_path)


def test_thermal_walk_sees_the_person_oven_and_lamp(tmp_path: Path) -> None:
    result = run_thermal_walk(tmp_path, n_frames=12, backend="raycast")
    frames = np.stack(result["frames"])
    assert frames.shape == (12, 32, 32)
    assert result["frames_npz"].exists() and result["mp4"].exists()
    # The oven (40 C) and the lamp (55 C) show up; at the start the scene is ahead.
    assert frames.max() > 38.0
    assert frames[0].max() > 30.0
    left_half, right_half = frames[5][:, :16], frames[5][:, 16:]
    assert left_half.max() > 28.0  # the person sits to the left of the path
    assert right_half.max() > 35.0  # the oven stands to the right


def test_bench_reports_the_targets() -> None:
    result = bench_thermal(repeats=10)
    assert result["n_rays"] == 32 * 32 * 16
    # Speed targets are checked by `python -m cyborgsim bench`, not here: the test asserts
    # that the bench measures what it reports.
    assert result["blob_detect_ms"] > 0.0
    assert result["raycast_frame_ms"] > 0.0
    if result["render_frame_ms"] is not None:
        assert result["backend_agreement_pct"] >= 98.0
