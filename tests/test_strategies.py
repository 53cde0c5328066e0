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
    ExplorationParams,
    Explorer,
    StrategyParams,
    draw_step_length,
)
from cyborgsim.studies import strategies
from cyborgsim.studies.runner import RunnerConfig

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


def test_the_step_lengths_are_exploration_parameters():
    """ExplorationParams.steps sets the Levy exponent and minimum step and the uniform range
    the explorer draws with (issue 25 item 7)."""
    steps = StrategyParams(levy_mu=3.0, levy_min_m=0.2, uniform_m=(1.0, 2.0))
    for strategy, check in (
            ("levy", lambda d: d.min() >= 0.2 and abs((d > 0.4).mean() - 0.25) < 0.02),
            ("uniform", lambda d: d.min() >= 1.0 and d.max() <= 2.0)):
        made = []

        def factory(dest, made=made):
            nav = _FakeNavigator(dest)
            made.append(nav)
            return nav

        ex = Explorer(strategy, BOUNDS, np.random.default_rng(5), ExplorationParams(steps=steps),
                      navigator_factory=factory)
        for k in range(4000):
            ex.step(_obs(float(k), 0.0, 0.0, 0.0))
            made[-1].done = True
        assert check(np.array([math.hypot(*n.dest) for n in made]))  # P(l > 2 l_min) = 1/4


def test_levy_exponent_sweep_small(tmp_path):
    """The sweep: same seeds at every exponent, the levy behaviour's trials reused at its own
    exponent, intervals per point, the plot."""
    s = strategies.run_strategy_study(tmp_path, 2, 1.0, config=RunnerConfig(workers=1,
                                                                             progress=False),
                                      behaviours=("levy", "uniform"),
                                      levy_mu_sweep=(1.5, 2.0, 1.5))
    sweep = s["levy_mu_sweep"]
    assert [p["levy_mu"] for p in sweep["points"]] == [1.5, 2.0]
    assert {p["trials"] for p in sweep["points"]} == {2}
    assert sorted(f.name for f in (tmp_path / "trials").iterdir() if "mu" in f.name) == [
        "levy-mu1.5-000.json", "levy-mu1.5-001.json"]  # 2.0 is the levy behaviour's
    at2, levy = sweep["points"][1], s["behaviours"]["levy"]
    assert at2["coverage_pct_at_end"]["mean"] == levy["coverage_pct_at_h"]["1"]["mean"]
    assert at2["success_rate"] == levy["success_rate"]
    assert at2["search_time_min"]["mean"] == levy["search_time_min"]["mean"]
    for p in sweep["points"]:
        cov = p["coverage_pct_at_end"]
        assert cov["n"] == 2 and cov["ci95"][0] <= cov["mean"] <= cov["ci95"][1]
        lo, hi = p["success_ci95"]
        assert 0.0 <= lo <= p["success_rate"] <= hi <= 1.0
    assert sweep["points"][0]["coverage_pct_at_end"] != sweep["points"][1]["coverage_pct_at_end"]
    assert sweep["uniform_reference"]["uniform_m"] == [0.5, 20.0]
    assert s["protocol"]["steps"] == {"levy_mu": 2.0, "levy_min_m": 0.5, "uniform_m": [0.5, 20.0]}
    assert (tmp_path / "levy_mu_sweep.png").stat().st_size > 0


def test_sweep_exponents_are_checked(tmp_path):
    with pytest.raises(ValueError, match=r"levy_mu must be in \(1, 3\]"):
        strategies.run_strategy_study(tmp_path, 1, 0.01, levy_mu_sweep=(1.0,))
    assert not any(tmp_path.iterdir())
