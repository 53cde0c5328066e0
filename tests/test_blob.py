"""The on-board blob detector and thermal-information measures (SPEC sections 3, 4)."""

from __future__ import annotations

import subprocess
import sys

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from controllers.blob import (
    BAD_SHAPE,
    CONSTANT,
    NOT_FINITE_INF,
    NOT_FINITE_NAN,
    OUT_OF_RANGE,
    Blob,
    blob_bearing_rad,
    detect_blob,
    outdoor_rule,
    thermal_info_pct,
)
from cyborgsim.constants import REPO_ROOT


def _frame_with_spot(row: int, col: int, hot_c: float = 33.0, size: int = 3,
                     noise_sd: float = 0.0, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    frame = 25.0 + rng.normal(0.0, noise_sd, (32, 32))
    r0, c0 = row - size // 2, col - size // 2
    frame[max(r0, 0):r0 + size, max(c0, 0):c0 + size] = hot_c
    return frame


@pytest.mark.parametrize(("row", "col"), [(16, 16), (5, 27), (25, 4), (4, 4), (27, 27),
                                          (4, 27), (27, 4)])
def test_finds_a_synthetic_hot_spot_at_its_pixel(row: int, col: int) -> None:
    blob = detect_blob(_frame_with_spot(row, col, noise_sd=0.15))
    assert blob.found and not blob.flags
    assert (blob.u, blob.v) == (col + 1, row + 1)
    assert blob.response < 0
    assert blob.scale_sigma_px in (3.0, 4.0, 5.0)


def test_left_of_the_image_is_small_u_and_bearing_is_positive_to_the_left() -> None:
    left = detect_blob(_frame_with_spot(16, 3))
    right = detect_blob(_frame_with_spot(16, 28))
    assert left.u < 11 and right.u > 22  # SPEC steering zones 1..10 and 23..32
    assert blob_bearing_rad(1) == pytest.approx(np.radians(45.0))
    assert blob_bearing_rad(32) == pytest.approx(np.radians(-45.0))
    assert blob_bearing_rad(16.5) == pytest.approx(0.0)
    assert blob_bearing_rad(left.u) > 0 > blob_bearing_rad(right.u)


def test_lowest_response_wins_between_two_spots() -> None:
    frame = _frame_with_spot(8, 8, hot_c=30.0)
    frame[20:25, 20:25] = 36.0
    blob = detect_blob(frame)
    assert (blob.u, blob.v) == (23, 23)


@pytest.mark.parametrize(("row", "col"), [(0, 16), (2, 2), (29, 29), (16, 1), (2, 29)])
def test_a_spot_near_the_edge_is_found_between_it_and_the_edge(row: int, col: int) -> None:
    # Reflect-101 borders merge a spot within ~3 px of the edge with its mirror image.
    blob = detect_blob(_frame_with_spot(row, col, noise_sd=0.15))
    for true, found in ((col, blob.u - 1), (row, blob.v - 1)):
        edge = 0 if true < 16 else 31
        assert min(true, edge) <= found <= max(true, edge)
        assert abs(found - true) <= 2


def test_weak_spot_under_noise_beats_the_frame_corners() -> None:
    # Border handling: a faint 3 x 3 spot (1 K over 0.15 K noise) is found, not a corner.
    frames = [_frame_with_spot(12, 20, hot_c=26.0, noise_sd=0.15, seed=s) for s in range(50)]
    hits = sum(
        abs(b.u - 21) <= 1 and abs(b.v - 13) <= 1 for b in map(detect_blob, frames)
    )
    assert hits >= 48
    corners = sum(detect_blob(f, cv2.BORDER_REPLICATE).u in (1, 32) for f in frames)
    assert corners > 0  # why the default border is reflect-101, not replicate


def test_thermal_information_counts_the_pixels_in_range() -> None:
    frame = np.full((32, 32), 25.0)
    frame.flat[:50] = 28.0  # inclusive lower bound
    frame.flat[50:60] = 38.0  # inclusive upper bound
    frame.flat[60:70] = 38.1
    assert thermal_info_pct(frame) == pytest.approx(100.0 * 60 / 1024)
    assert thermal_info_pct(frame, (29.0, 35.0)) == 0.0
    frame.flat[0] = np.nan
    assert thermal_info_pct(frame) == pytest.approx(100.0 * 59 / 1024)
    assert thermal_info_pct("garbage") == 0.0


def _outdoor_frame(n_total: int, n_window: int) -> tuple[np.ndarray, Blob]:
    frame = np.full((32, 32), 28.0)
    window = [(r, c) for r in range(14, 19) for c in range(14, 19)]
    far = [(r, c) for r in range(0, 10) for c in range(32)]
    for r, c in window[:n_window] + far[:n_total - n_window]:
        frame[r, c] = 31.0
    return frame, Blob(u=17, v=17, response=-1.0, scale_sigma_px=3.0)


@pytest.mark.parametrize(("n_total", "n_window", "passed"), [
    (26, 12, True), (25, 12, False), (40, 11, False), (40, 25, True),
])
def test_outdoor_rule_needs_more_than_25_pixels_and_12_at_the_blob(n_total, n_window,
                                                                   passed) -> None:
    frame, blob = _outdoor_frame(n_total, n_window)
    check = outdoor_rule(frame, blob)
    assert (check.passed, check.n_in_range, check.n_in_window) == (passed, n_total, n_window)


def test_outdoor_rule_fails_without_a_blob_and_clips_the_window() -> None:
    frame, _ = _outdoor_frame(40, 0)
    assert not outdoor_rule(frame, Blob(None, None, float("nan"), None, ("constant",))).passed
    warm = np.full((32, 32), 31.0)
    warm[31, 31] = 25.0
    corner = outdoor_rule(warm, Blob(1, 1, -1.0, 3.0))
    assert corner.n_in_window == 9 and not corner.passed  # 3 x 3 of the window inside
    assert outdoor_rule(warm, Blob(2, 3, -1.0, 3.0)).n_in_window == 20  # 4 x 5


@pytest.mark.parametrize(("frame", "flag"), [
    (np.full((32, 32), 25.0), CONSTANT),
    (np.where(np.eye(32) > 0, np.nan, 25.0), NOT_FINITE_NAN),
    (np.where(np.eye(32) > 0, np.inf, 25.0), NOT_FINITE_INF),
    (np.where(np.eye(32) > 0, -np.inf, 25.0), NOT_FINITE_INF),
    (np.where(np.eye(32) > 0, 1200.0, 25.0), OUT_OF_RANGE),
    (np.where(np.eye(32) > 0, -40.0, 25.0), OUT_OF_RANGE),
    (np.zeros((32,)), BAD_SHAPE),
    (np.zeros((2, 32)), BAD_SHAPE),
    ([["a", "b"], ["c", "d"]], BAD_SHAPE),
])
def test_bad_frames_give_no_blob_and_a_flag(frame, flag) -> None:
    blob = detect_blob(frame)
    assert not blob.found and blob.v is None and np.isnan(blob.response)
    assert flag in blob.flags


_finite_in_range = st.floats(min_value=-20.0, max_value=1000.0, allow_nan=False)


@settings(max_examples=150, deadline=None)
@given(arrays(np.float64, (32, 32), elements=_finite_in_range))
def test_valid_frames_never_raise_and_give_pixels_in_range(frame: np.ndarray) -> None:
    blob = detect_blob(frame)
    if blob.found:
        assert 1 <= blob.u <= 32 and 1 <= blob.v <= 32 and blob.response < 0
    else:
        assert blob.flags
    assert 0.0 <= thermal_info_pct(frame) <= 100.0
    outdoor_rule(frame, blob)


@settings(max_examples=150, deadline=None)
@given(arrays(np.float64, (32, 32), elements=st.floats(allow_nan=True, allow_infinity=True)),
       st.sampled_from([np.nan, np.inf, -np.inf, 1e4, -300.0]))
def test_frames_with_any_bad_value_never_raise_and_give_no_blob(frame, bad) -> None:
    frame = frame.copy()
    frame[3, 7] = bad
    blob = detect_blob(frame)
    assert not blob.found and blob.flags
    assert not outdoor_rule(frame, blob).passed
    thermal_info_pct(frame)


@settings(max_examples=50, deadline=None)
@given(st.floats(min_value=-20.0, max_value=1000.0))
def test_any_constant_frame_is_flagged(value: float) -> None:
    assert detect_blob(np.full((32, 32), value)).flags == (CONSTANT,)


def test_on_board_module_imports_no_simulator() -> None:
    code = ("import sys, controllers.blob; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in "
            "('mujoco', 'dm_control', 'cyborgsim')))")
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO_ROOT, capture_output=True,
                         text=True, check=True, timeout=60)
    assert out.stdout.strip() == "[]"
