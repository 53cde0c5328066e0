"""The per-regime analyses of the IMU studies, on signals whose answer is known."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controllers.api import ImuSample
from cyborgsim.analysis import regimes
from cyborgsim.body.natural_walk import NaturalWalk, State
from cyborgsim.body.profiles import cohort


def _samples(lin: np.ndarray) -> list[ImuSample]:
    """Level IMU samples (identity orientation) reading linear acceleration lin + gravity."""
    return [ImuSample(t_s=0.01 * k, accel_mps2=np.array([a[0], a[1], a[2] + 9.81]),
                      gyro_radps=np.zeros(3), quat_wxyz=np.array([1.0, 0.0, 0.0, 0.0]))
            for k, a in enumerate(lin)]


def test_linear_acceleration_removes_gravity_in_the_world_frame() -> None:
    half = math.sqrt(0.5)
    s = ImuSample(0.0, np.array([0.0, 0.0, 9.81]), np.zeros(3),
                  np.array([half, half, 0.0, 0.0]))  # rolled 90 deg: gravity along IMU +z
    # is world -y after the roll, so the world-frame reading is (0, -9.81, 0) - g.
    lin = regimes.linear_acceleration([s])[0]
    assert lin == pytest.approx([0.0, -9.81, -9.81], abs=1e-9)


def test_overread_counts_each_regime_on_its_own() -> None:
    n = 200
    labels = ["walking"] * 100 + ["stopped"] * 100
    truth = np.zeros((n + 1, 3))
    truth[:101, 0] = np.linspace(0.0, 0.1, 101)  # 10 cm walked, then still
    truth[101:, 0] = 0.1
    track = np.zeros((n, 3))
    track[:100, 0] = np.linspace(0.002, 0.2, 100)  # reads 20 cm while walking ...
    track[100:, 0] = 0.2 + np.linspace(0.0005, 0.05, 100)  # ... and 5 cm while stopped
    out = regimes.overread_by_regime(labels, truth, {"plain": track}, dims=2)
    assert list(out) == ["walking", "stopped"]
    assert out["walking"]["time_s"] == pytest.approx(1.0)
    assert out["walking"]["true_distance_m"] == pytest.approx(0.1)
    assert out["walking"]["plain_overread"] == pytest.approx(2.0)
    assert out["stopped"]["plain_distance_m"] == pytest.approx(0.05)
    assert out["stopped"]["plain_overread"] is None  # nothing truly moved


def test_speed_variance_fit_recovers_a_power_law() -> None:
    rng = np.random.default_rng(0)
    rows = [("walking", 0.05 * var ** 0.5, var) for var in rng.uniform(0.01, 1.0, 40)]
    rows += [("stopped", 0.0, 1e-4)] * 5
    out = regimes.speed_variance_summary(rows)
    fit = out["walking"]["power_law"]
    assert fit["coefficient"] == pytest.approx(0.05)
    assert fit["exponent"] == pytest.approx(0.5)
    assert fit["r2"] == pytest.approx(1.0)
    assert out["stopped"]["power_law"] is None
    assert out["stopped"]["windows"] == 5


def test_windows_keep_only_windows_of_one_regime() -> None:
    n = 300
    t = np.arange(n) * 0.01
    lin = np.stack([np.sin(2 * math.pi * 3 * t), np.zeros(n), np.zeros(n)], axis=1)
    labels = ["walking"] * 150 + ["turning_in_place"] * 150
    truth = np.zeros((n + 1, 3))
    truth[:, 0] = 0.02 * np.arange(n + 1) * 0.01
    rows = regimes.speed_variance_windows(_samples(lin), truth, labels, dims=2)
    assert [r[0] for r in rows] == ["walking", "turning_in_place"]  # the mixed one is left out
    assert rows[0][1] == pytest.approx(0.02)
    assert rows[0][2] == pytest.approx(0.5, rel=0.02)  # var of a unit sine


def test_walking_spectrum_finds_the_stepping_frequency() -> None:
    n = 1200
    t = np.arange(n) * 0.01
    lin = np.stack([np.sin(2 * math.pi * 4 * t), 0.2 * np.sin(2 * math.pi * 24 * t),
                    np.zeros(n)], axis=1)
    freqs, psd, segments = regimes.walking_spectrum(_samples(lin), ["walking"] * n)
    assert segments == 8
    assert 3.6 < freqs[np.argmax(psd)] < 4.4
    share = np.trapezoid(psd[freqs < 10], freqs[freqs < 10]) / np.trapezoid(psd, freqs)
    assert share == pytest.approx(1 / 1.04, abs=0.02)
    assert regimes.walking_spectrum(_samples(lin[:100]), ["walking"] * 100) is None


def test_natural_walk_reports_its_regime() -> None:
    walk = NaturalWalk(cohort(1)[0], np.random.default_rng(3))
    expected = {State.WALK: "walking", State.WALL_WALK: "walking", State.STOP: "stopped"}
    for state, regime in expected.items():
        walk.state = state
        assert walk.regime == regime
    for state in (State.TURN, State.WALL_EXIT):
        walk.state = state
        for in_place, regime in ((True, "turning_in_place"), (False, "walking_turn")):
            walk.turn_in_place = in_place
            assert walk.regime == regime


def test_about_half_the_free_turns_are_made_in_place_and_blocked_turns_all() -> None:
    walk = NaturalWalk(cohort(1)[0], np.random.default_rng(7))
    kinds = []
    for _ in range(400):
        walk._end_free_walk()
        kinds.append(walk.turn_in_place)
    assert 0.4 < np.mean(kinds) < 0.6  # in_place_turn_share 0.5
    for _ in range(20):
        walk.blocked(0.5)
        assert walk.turn_in_place
