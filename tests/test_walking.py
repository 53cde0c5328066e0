"""Physics regression tests of walking: straight, faster with frequency, turning, standing,
robust under random inputs, deterministic, and the same in the composer environment."""

from __future__ import annotations

import itertools
import math

import numpy as np
from conftest import random_inputs, walk

from cyborgsim.body.cpg import CpgInput
from cyborgsim.worlds.arenas import InsectArena
from cyborgsim.worlds.composer import make_walk_environment
from cyborgsim.worlds.physics import InsectPlacement, PhysicsWorld, free_joint


def test_walks_straight_at_constant_input() -> None:
    world = walk(CpgInput(6.0), 8.0, x_m=-1.5)
    x, y, _ = world.position_m()
    travelled = x + 1.5
    assert travelled > 0.3
    assert abs(y) < 0.1 * travelled
    assert abs(math.degrees(world.turned_rad)) < 10.0


def test_speed_rises_monotonically_with_step_frequency() -> None:
    distances = [walk(CpgInput(f), 4.0, x_m=-1.5).position_m()[0] + 1.5
                 for f in (2.0, 4.0, 6.0, 8.0, 10.0)]
    assert all(b > a for a, b in itertools.pairwise(distances)), distances


def test_shorter_right_strides_turn_it_right_and_left_strides_left() -> None:
    for strong, weak in ((1.5, 0.3), (1.0, 0.5), (1.2, 1.0)):
        right = walk(CpgInput(6.0, strong, weak), 2.0, x_m=0.0)
        left = walk(CpgInput(6.0, weak, strong), 2.0, x_m=0.0)
        assert math.degrees(right.turned_rad) < -20.0  # clockwise seen from above
        assert math.degrees(left.turned_rad) > 20.0


def test_stands_still_at_zero_frequency() -> None:
    world = PhysicsWorld(InsectArena(size_m=(1.0, 1.0)), [InsectPlacement()])
    for _ in range(100):  # settle onto the feet
        world.step([CpgInput(0.0)])
    start = world.position_m()
    for _ in range(500):
        world.step([CpgInput(0.0)])
    assert np.linalg.norm(world.position_m() - start) < 0.001


def _random_walk_state(seed: int) -> np.ndarray:
    world = PhysicsWorld(InsectArena(size_m=(3.0, 3.0)), [InsectPlacement()])
    for cmd in random_inputs(seed, 1000):
        world.step([cmd])
        assert all(w.number == 0 for w in world.data.warning), "MuJoCo warning"
    return np.concatenate([world.data.qpos, world.data.qvel, world.data.act])


def test_random_inputs_for_ten_seconds_no_warning_no_nan_and_reproducible() -> None:
    first = _random_walk_state(1)
    assert np.all(np.isfinite(first))
    assert np.array_equal(first, _random_walk_state(1))
    assert not np.array_equal(first, _random_walk_state(2))


def test_composer_environment_gives_the_same_trajectory() -> None:
    inputs = random_inputs(3, 200)
    world = PhysicsWorld(InsectArena(size_m=(1.0, 1.0)), [InsectPlacement()])
    env = make_walk_environment(arena_size_m=(1.0, 1.0))
    timestep = env.reset()
    assert "cockroach/imu_accel" in timestep.observation
    for cmd in inputs:
        world.step([cmd])
        timestep = env.step(np.array([cmd.step_frequency_hz, cmd.amplitude_left,
                                      cmd.amplitude_right, cmd.lift_scale]))
    assert np.array_equal(env.physics.bind(free_joint(env.task.insect)).qpos,
                          world.data.qpos[:7])
    assert np.array_equal(env.physics.data.qvel, world.data.qvel)
    assert np.all(np.isfinite(timestep.observation["cockroach/imu_accel"]))
