"""IMU localization on the physics model: calibration, and plain vs improved vs naive."""

from __future__ import annotations

import numpy as np
import pytest

from controllers.schedule import RandomSteering
from cyborgsim.studies import imu


@pytest.fixture(scope="module")
def calibration() -> dict:
    return imu.calibrate(profile_index=1, seed=0, surface="floor")


def test_calibration_from_5_s_brings_a_fresh_60_s_walk_under_10_pct(calibration) -> None:
    for name in ("plain", "improved"):
        assert calibration[name]["check_distance_error_pct"] < 10.0, calibration[name]
        assert calibration[name]["calibration_true_distance_m"] > 0.05


def test_variance_estimators_beat_double_integration_on_a_steered_walk(calibration) -> None:
    data = {"name": "imu2d-short", "duration_s": 240.0, "seed": 5,
            "arena": {"size_m": [8.0, 12.0], "boxes": imu._obstacles(0)},
            "insects": [imu._insect(1, 0.0, 0.0, 30.0, "natural")]}
    rec = imu.record(imu._scenario("imu2d-short", data), RandomSteering(5))
    samples, truth = rec.samples, rec.truth
    tracks = imu.run_estimators(samples, truth, calibration, "2d")
    rows = imu._trial_rows(tracks, truth, 2)
    distance = rows["plain"]["distance_travelled_m"]
    assert distance > 2.0
    # Double integration drifts as t^2: after four minutes it is far worse than the improved
    # estimator, and worse than the plain one, which (linear in Var, calibrated on natural
    # walking) over-reads the stimulated runs, whose vibration grows much faster than speed.
    final = {name: rows[name]["final_error_m"] for name in rows}
    assert final["double_integration"] > 10 * final["improved"], final
    assert final["double_integration"] > final["plain"] > final["improved"], final
    assert np.all(np.isfinite(tracks["improved"]))
