"""Exploration strategies: step-length distributions, uniform relative bearing, the wall rule,
bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from controllers.api import ImuSample, Observation, TrackingPose
from controllers.exploration import (
    STRATEGIES,
    Explorer,
    StrategyParams,
    draw_step_length,
)

BOUNDS = (-10.0, -10.0, 10.0, 10.0)
_IMU = ImuSample(0.0, np.array([0.0, 0.0, 9.81]), np.zeros(3), np.array([1.0, 0, 0, 0]))


def _obs(t: float, x: float, y: float, yaw: float) -> Observation:
    return Observation(t, _IMU, tracking=TrackingPose(x, y, yaw))


def _draws(strategy: str, n: int = 20000) -> np.ndarray:
    rng = np.random.default_rng(1)
    return np.array([draw_step_length(strategy, rng) for _ in range(n)])


def test_fixed_and_brownian_lengths():
    assert set(_draws("fixed", 100)) == {0.5}
    assert set(_draws("brownian", 100)) == {30.0}


def test_uniform_range_and_mean():
    d = _draws("uniform")
    assert d.min() >= 0.5 and d.max() <= 20.0
    assert stats.kstest((d - 0.5) / 19.5, "uniform").pvalue > 1e-3


def test_levy_minimum_and_power_law_tail():
    d = _draws("levy")
    assert d.min() >= 0.5
    # P(l > x) = (l_min / x)^(mu - 1) with mu = 2
    for x in (1.0, 5.0, 50.0):
        expected = 0.5 / x
        observed = (d > x).mean()
        assert abs(observed - expected) < 4 * math.sqrt(expected * (1 - expected) / len(d)) \
            + 1e-3


class _FakeNavigator:
    """Records its destination; arrives when told."""

    def __init__(self, dest):
        self.dest = dest
        self.done = False

    def step(self, obs):
        return None


def test_relative_bearing_is_uniform():
    made = []

    def factory(dest):
        nav = _FakeNavigator(dest)
        made.append(nav)
        return nav

    ex = Explorer("fixed", BOUNDS, np.random.default_rng(3), navigator_factory=factory)
    yaw = 1.0
    for k in range(2000):
        ex.step(_obs(float(k), 0.0, 0.0, yaw))
        made[-1].done = True
    rel = np.array([(math.atan2(n.dest[1], n.dest[0]) - yaw) % (2 * math.pi) for n in made])
    assert stats.kstest(rel / (2 * math.pi), "uniform").pvalue > 1e-3
    assert np.allclose([math.hypot(*n.dest) for n in made], 0.5)


def test_wall_rule_steers_away_then_draws_anew():
    made = []

    def factory(dest):
        nav = _FakeNavigator(dest)
        made.append(nav)
        return nav

    ex = Explorer("brownian", BOUNDS, np.random.default_rng(0), navigator_factory=factory)
    ex.step(_obs(0.0, 0.0, 0.0, 0.0))  # a 30 m destination: beyond a wall
    assert ex.destinations[-1][3] == "draw"
    ex.step(_obs(1.0, 5.0, 0.0, 0.0))  # far from the walls: keep going
    assert len(ex.destinations) == 1
    ex.step(_obs(2.0, 9.95, 0.0, 0.0))  # within 10 cm of the +x wall
    _, x, y, kind = ex.destinations[-1]
    assert kind == "escape" and x < 9.95 and y == pytest.approx(0.0)
    ex.step(_obs(3.0, 9.9, 0.0, 0.0))  # still escaping: no new destination
    assert len(ex.destinations) == 2
    made[-1].done = True
    ex.step(_obs(4.0, 9.7, 0.0, math.pi))
    assert ex.destinations[-1][3] == "draw" and len(ex.destinations) == 3


def test_corner_escape_points_inward_diagonally():
    ex = Explorer("brownian", BOUNDS, np.random.default_rng(0),
                  navigator_factory=_FakeNavigator)
    ex.step(_obs(0.0, -9.95, -9.95, 0.0))
    ex.destinations[-1] = (0.0, -40.0, -40.0, "draw")  # a destination beyond the corner
    ex.navigator = _FakeNavigator((-40.0, -40.0))
    ex.step(_obs(1.0, -9.95, -9.95, 0.0))
    _, x, y, kind = ex.destinations[-1]
    assert kind == "escape" and x > -9.95 and y > -9.95


def test_destination_inside_near_wall_is_navigated_normally():
    ex = Explorer("fixed", BOUNDS, np.random.default_rng(0), navigator_factory=_FakeNavigator)
    ex.step(_obs(0.0, 9.5, 0.0, 0.0))
    ex.destinations[-1] = (0.0, 9.5, 0.5, "draw")
    ex.navigator = _FakeNavigator((9.5, 0.5))
    ex.step(_obs(1.0, 9.5, 0.0, 0.0))
    assert len(ex.destinations) == 1


@pytest.mark.parametrize("bad", [{"fixed_m": 0.0}, {"levy_min_m": -1.0}, {"brownian_m": 0.0},
                                 {"uniform_m": (0.5, 0.2)}, {"uniform_m": (-1.0, 2.0)},
                                 {"levy_mu": 1.0}])
def test_bad_step_lengths_are_refused(bad):
    with pytest.raises(ValueError, match="must be"):
        StrategyParams(**bad)


def test_unknown_strategy_is_refused():
    with pytest.raises(ValueError, match=r"unknown exploration strategy 'spiral'.*levy"):
        Explorer("spiral", BOUNDS, np.random.default_rng(0))
    with pytest.raises(ValueError, match="allowed"):
        draw_step_length("zigzag", np.random.default_rng(0))


def test_every_strategy_drives_the_waypoint_follower():
    for strategy in STRATEGIES:
        ex = Explorer(strategy, BOUNDS, np.random.default_rng(0))
        cmd = ex.step(_obs(0.0, 0.0, 0.0, 0.0))
        assert cmd is not None and cmd.duration_s == 0.5
        assert ex.step(_obs(0.2, 0.0, 0.0, 0.0)) is None  # the train is still running
        assert ex.step(_obs(0.5, 0.0, 0.0, 0.0)) is not None
