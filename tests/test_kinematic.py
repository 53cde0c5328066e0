"""The kinematic world: determinism, walls, the same controllers as the physics, the IMU
model, small study runs and bad input."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from controllers.api import Channel, StimulationCommand
from controllers.exploration import Explorer, ImuPose
from controllers.localization import ImprovedVarianceEstimator
from cyborgsim.analysis.coverage import coverage_pct, first_visits, swept
from cyborgsim.body.natural_walk import State
from cyborgsim.body.profiles import cohort
from cyborgsim.studies import fidelity, strategies
from cyborgsim.worlds.arenas import Box
from cyborgsim.worlds.kinematic import KinematicArena, KinematicParams, KinematicWorld

ROOT = Path(__file__).resolve().parents[1]
PROFILE = cohort(4)[0]


def _path(seed: int, behaviour: str = "levy", minutes: float = 5.0) -> np.ndarray:
    _, ins, _ = strategies.run_episode(behaviour, seed, 0, minutes / 60.0, None, (4.0, 4.0),
                                       (0.0, 0.0))
    return np.array(ins.path)


def test_same_seed_same_path_other_seed_other_path():
    a, b, c = _path(1), _path(1), _path(2)
    assert np.array_equal(a, b)
    assert a.shape != c.shape or not np.allclose(a, c)


def test_natural_walk_captures_walls_and_stays_inside():
    arena = KinematicArena((1.0, 1.0), [Box(0.2, 0.2, 0.1, 0.1, 0.05)])
    world = KinematicWorld(arena)
    ins = world.add_insect(PROFILE, 0.0, -0.3, -math.pi / 2, seed=5)
    states = set()
    for k in range(1, 600):
        world.run(k * 1.0)
        states.add(ins.brain.behaviour.state)
        assert arena.contains(ins.x, ins.y, world.params.clearance_m - 1e-9)
        if arena.boxes and abs(ins.x - 0.2) < 0.05 + 0.02 and abs(ins.y - 0.2) < 0.05 + 0.02:
            pytest.fail("entered the tall box")
    assert State.WALL_WALK in states and State.STOP in states


def test_the_same_controller_class_runs_in_both_worlds():
    from cyborgsim.studies.fidelity import _physics_path

    path, explorer, motion = _physics_path("uniform", 3, 0, 0.1)  # 6 s of physics
    assert explorer.destinations and path[-1, 0] == pytest.approx(6.0)
    _, ins, kin_explorer = strategies.run_episode("uniform", 3, 0, 0.1 / 60, None,
                                                  fidelity.ARENA_M, fidelity.START_M)
    assert type(kin_explorer) is type(explorer) and kin_explorer.destinations
    # both worlds account the time by the same states; stimulated almost throughout
    for acc in (motion, ins.motion):
        assert sum(a[0] for a in acc.values()) == pytest.approx(6.0, abs=0.02)
        assert acc["stimulated"][0] > 5.0
    assert ins.controller_calls >= 10  # one per 0.5 s pulse train


def test_imu_stream_drives_an_imu_estimator_near_the_truth():
    arena = KinematicArena((4.0, 4.0))
    world = KinematicWorld(arena, KinematicParams(imu_stream=True))
    # improved-estimator gain as calibrated on the physics for insect 0 (~0.059)
    estimator = ImprovedVarianceEstimator(gain=0.059, mode="2d")
    ex = Explorer("levy", arena.bounds_m(), np.random.default_rng(0),
                  pose=ImuPose(estimator, (0.0, 0.0)))
    ins = world.add_insect(PROFILE, 0.0, 0.0, 0.0, seed=2, controller=ex, tracking=False)
    world.run(30.0)
    p = np.array(ins.path)
    true_distance = np.hypot(np.diff(p[:, 1]), np.diff(p[:, 2])).sum()
    assert ins.controller_calls == pytest.approx(3000, abs=2)
    assert 0.5 < estimator.distance_m / true_distance < 2.0


def test_target_detection_within_radius():
    world = KinematicWorld(KinematicArena((20.0, 20.0)))
    ins = world.add_insect(PROFILE, 0.0, 0.0, 0.0, seed=0, behaviour="steady",
                           target_m=(1.0, 0.0))
    world.run(100.0, stop_on_detection=True)
    # steady walk at the natural speed straight at the target: 0.5 m to go
    assert ins.detected_t == pytest.approx(0.5 / PROFILE.natural_speed_mps, rel=1e-6)


def test_coverage_definitions():
    path = np.array([[0.0, -0.95, 0.05, 0.0], [10.0, 0.95, 0.05, 0.0]])
    crossed = first_visits(path, (-1.0, -1.0, 1.0, 1.0))
    assert coverage_pct(crossed, np.array([10.0]))[0] == pytest.approx(5.0)  # 20 of 400
    disc = swept(crossed, 0.5)
    assert coverage_pct(disc, np.array([10.0]))[0] > 40.0


def test_small_strategy_and_fidelity_trials():
    out = strategies.strategy_trial({"behaviour": "brownian",
                                     "seed": 1, "insect": 0, "hours": 0.05, "example": True,
                                     "arena_m": [20.0, 20.0], "start_m": [-9.5, -9.5],
                                     "target_m": [4.0, -4.5]})
    cov = np.array(out["coverage_pct"])
    assert np.all(np.diff(cov) >= 0) and cov[-1] > 0 and out["example_path"]
    m = fidelity.metrics(_path(4, "natural", 2.0), None)
    assert set(m) == {"speed_mps", "moving_speed_mps", "stop_share", "turn_rate_dps",
                      "coverage_pct", "wall_share"}
    assert 0.0 <= m["stop_share"][0] <= 1.0


class _Forward:
    """Back-to-back forward (both cerci) pulse trains, as a far destination straight ahead."""

    def reset(self) -> None:
        pass

    def step(self, obs):
        return StimulationCommand(Channel.BOTH)


def _driven_into_wall(p_pin: float, seed: int) -> tuple[np.ndarray, object]:
    world = KinematicWorld(KinematicArena((1.0, 1.0)), KinematicParams(wall_pin_probability=p_pin))
    ins = world.add_insect(PROFILE, 0.0, 0.0, 0.3, seed=seed, controller=_Forward())
    world.run(60.0)
    return np.array(ins.path), ins


def test_a_wall_pin_holds_a_stimulated_insect_at_its_first_contact():
    path, ins = _driven_into_wall(1.0, 0)
    assert ins.pinned_t is not None and ins.pinned_t < 30.0
    after = path[path[:, 0] > ins.pinned_t]
    assert len(after) > 10 and np.ptp(after[:, 1]) == 0.0 and np.ptp(after[:, 3]) == 0.0
    assert 0.5 - abs(after[0, 1]) < 0.03  # at the wall x = 0.5 m
    free, ins = _driven_into_wall(0.0, 0)
    assert ins.pinned_t is None
    moved = free[free[:, 0] > 40.0]
    assert np.ptp(moved[:, 1]) + np.ptp(moved[:, 2]) > 0.05  # slides on along the walls


def test_wall_contacts_and_pins_are_counted_from_the_path():
    t = np.arange(0.0, 200.0, 0.5)
    x = np.where((t > 10) & (t < 12), 1.49, 0.0)  # a 2 s contact with the wall x = 1.5 m
    x = np.where(t > 100, -1.48, x)  # a contact from 100 s to the end (> PIN_MIN_S)
    path = np.column_stack([t, x, np.zeros_like(t), np.zeros_like(t)])
    got = fidelity.wall_contacts(path)
    assert got["wall_contacts"] == 2 and got["wall_pins"] == 1
    assert got["pinned_s"] == pytest.approx(199.5 - 100.5)  # to the last sample


def test_bad_input():
    world = KinematicWorld(KinematicArena((20.0, 20.0)))
    with pytest.raises(ValueError, match="outside"):
        world.add_insect(PROFILE, 10.5, 0.0, 0.0, seed=0)
    with pytest.raises(ValueError, match=r"target .* outside"):
        world.add_insect(PROFILE, 0.0, 0.0, 0.0, seed=0, target_m=(30.0, 0.0))
    with pytest.raises(ValueError, match="unknown exploration strategy"):
        strategies.run_episode("spiral", 0, 0, 0.01, None)
    with pytest.raises(ValueError, match="must be > 0"):
        KinematicParams(poll_s=0.0)
    with pytest.raises(ValueError, match=r"must be in \[0, 1\]"):
        KinematicParams(wall_pin_probability=1.5)
    r = subprocess.run([sys.executable, "-m", "cyborgsim", "study", "strategies", "--hours",
                        "-1"], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--hours" in r.stderr


def test_study_refuses_start_or_target_outside_and_unknown_behaviour(tmp_path):
    with pytest.raises(ValueError, match=r"start .* outside"):
        strategies.run_strategy_study(tmp_path, 1, 0.01, start_m=(-12.0, 0.0))
    with pytest.raises(ValueError, match=r"target .* outside"):
        strategies.run_strategy_study(tmp_path, 1, 0.01, target_m=(4.0, 10.5))
    with pytest.raises(ValueError, match="unknown exploration strategy"):
        strategies.run_strategy_study(tmp_path, 1, 0.01, behaviours=("natural", "spiral"))
    assert not any(tmp_path.iterdir())  # nothing half-written


@pytest.mark.parametrize("yaw_rate", [0.0, 3.6e-16, -1e-12, 0.35, -6.0])
def test_a_segment_moves_along_its_arc_for_any_yaw_rate(yaw_rate: float):
    world = KinematicWorld(KinematicArena((4.0, 4.0)))
    ins = world.add_insect(PROFILE, 0.0, 0.0, 1.0, seed=0)
    v, dt = 0.02, 0.2
    world._move(ins, dt, v, yaw_rate, d_wall=1.0)
    # the chord of an arc of length v dt turning by yaw_rate dt
    turn = yaw_rate * dt
    chord = v * dt if turn == 0.0 else 2.0 * v / yaw_rate * math.sin(turn / 2.0)
    assert math.hypot(ins.x, ins.y) == pytest.approx(chord, rel=1e-9)
    assert math.atan2(ins.y, ins.x) == pytest.approx(1.0 + turn / 2.0, abs=1e-12)
    assert ins.yaw == pytest.approx(1.0 + turn, abs=1e-12)


def test_a_wall_following_insect_walks_on_along_the_wall():
    _, ins, _ = strategies.run_episode("natural", 20, 2, 600 / 3600, None, fidelity.ARENA_M,
                                       fidelity.START_M)
    time_s, distance_m, _ = ins.motion["wall_walk"]
    assert time_s > 60.0  # this seed follows a wall for minutes
    assert distance_m / time_s > 0.5 * ins.profile.natural_speed_mps
