"""Gain calibration: the 5 s free-run protocol and its failure modes."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from controllers.api import ImuSample
from controllers.calibration import CalibrationError, calibrate_gain
from controllers.localization import (
    K_SEED,
    ImprovedVarianceEstimator,
    PlainVarianceEstimator,
)
from cyborgsim.sensors.imu import ImuParams, MemsImu

G = 9.81
DT = 0.01


def level_walk(seconds: float, amplitude: float = 1.0, yaw: float = 0.0,
               pitch_up: float = 0.0, step_hz: float = 5.0) -> list[ImuSample]:
    """100 Hz samples of a body bobbing vertically while heading ``yaw`` (rad)."""
    qz = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
    # Nose-up pitch is a negative rotation about body y; compose yaw then pitch.
    c, s = math.cos(-pitch_up / 2), math.sin(-pitch_up / 2)
    q = np.array([qz[0] * c, -qz[3] * s, qz[0] * s, qz[3] * c])
    grav = G * np.array([math.sin(pitch_up), 0.0, math.cos(pitch_up)])
    bob = np.array([0.0, 0.0, amplitude])
    return [ImuSample(k * DT, grav + bob * math.cos(2 * math.pi * step_hz * k * DT),
                      np.zeros(3), q) for k in range(round(seconds / DT))]


def test_gain_rescales_so_imu_distance_matches_truth():
    samples = level_walk(5.0)
    seeded = PlainVarianceEstimator(gain=K_SEED)
    for s in samples:
        seeded.update(s)
    true_distance = 0.5 * seeded.distance_m  # the seed gain over-reads by 2x
    res = calibrate_gain(samples, true_distance)
    # K_adj = K_seed * true / IMU, not the source's printed IMU / true.
    assert res.gain == pytest.approx(K_SEED / 2)
    assert res.imu_distance_m == pytest.approx(seeded.distance_m)
    assert res.true_distance_m == true_distance
    assert res.duration_s == pytest.approx(4.99)
    check = PlainVarianceEstimator(gain=res.gain)
    for s in samples:
        check.update(s)
    assert check.distance_m == pytest.approx(true_distance, rel=1e-9)


def test_improved_estimator_calibrates_with_its_own_law():
    samples = level_walk(5.0, amplitude=2.0)
    res = calibrate_gain(samples, 0.25, estimator_factory=ImprovedVarianceEstimator)
    est = ImprovedVarianceEstimator(gain=res.gain)
    for s in samples:
        est.update(s)
    assert est.distance_m == pytest.approx(0.25, rel=1e-9)


def test_pitch_and_yaw_offsets():
    samples = level_walk(5.0, yaw=0.3, pitch_up=math.radians(3.0))
    true_dir = 0.3 + math.radians(10.0)
    res = calibrate_gain(samples, 0.2,
                         true_displacement_m=0.2 * np.array([math.cos(true_dir),
                                                             math.sin(true_dir)]))
    assert res.pitch_offset_rad == pytest.approx(math.radians(3.0), abs=1e-9)
    assert res.yaw_offset_rad == pytest.approx(math.radians(10.0), abs=1e-6)
    # A run that came back near its start cannot tell the direction.
    assert calibrate_gain(samples, 0.2, true_displacement_m=[0.01, 0.0]).yaw_offset_rad is None
    assert calibrate_gain(samples, 0.2).yaw_offset_rad is None


@pytest.mark.parametrize(("samples", "distance", "match"), [
    ([], 0.1, "sample"),
    (level_walk(5.0), 0.0, "did not walk"),
    (level_walk(5.0), math.nan, "finite"),
    (level_walk(5.0), -1.0, "finite"),
    (level_walk(5.0, amplitude=0.0), 0.1, "no walking vibration"),
    ([ImuSample(math.nan, np.zeros(3), np.zeros(3), np.zeros(4))] * 10, 0.1, "usable"),
])
def test_unusable_runs_raise_calibration_error(samples, distance, match):
    with pytest.raises(CalibrationError, match=match):
        calibrate_gain(samples, distance)
    assert issubclass(CalibrationError, ValueError)


def imu_walk(seconds: float, seed: int, amplitude: float = 1.5,
             step_hz: float = 6.0) -> list[ImuSample]:
    """A walk through the full IMU model (noise, biases, fusion) from 1 kHz true signals."""
    imu = MemsImu(ImuParams(), np.random.default_rng(seed))
    imu.reset(np.array([1.0, 0.0, 0.0, 0.0]))
    out = []
    for k in range(round(seconds / DT)):
        t = (k * 10 + np.arange(1, 11)) * 1e-3
        phase = 2 * math.pi * step_hz * t
        force = np.stack([0.5 * amplitude * np.sin(phase), np.zeros(10),
                          G + amplitude * np.cos(phase)], axis=1)
        out.append(imu.process(t[-1], force, np.zeros((10, 3))))
    return out


@pytest.mark.parametrize("factory", [PlainVarianceEstimator,
                                     functools.partial(ImprovedVarianceEstimator, mode="3d")])
def test_five_second_calibration_holds_on_a_fresh_minute(factory):
    true_speed = 0.05  # m/s, the same gait in both runs
    res = calibrate_gain(imu_walk(5.0, seed=1), true_speed * 5.0, estimator_factory=factory)
    est = factory(gain=res.gain)
    for s in imu_walk(60.0, seed=2):
        est.update(s)
    assert est.distance_m == pytest.approx(true_speed * 60.0, rel=0.10)
