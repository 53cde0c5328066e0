"""Stops and turns on the physics (issue 13): stops decelerate into a six-foot stance without a
jolt, turns shake the body as walking does, and turn rates follow the motor goals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cyborgsim.analysis.signals import to_imu_rate
from cyborgsim.body.locomotion import MotorControl, MotorGoal
from cyborgsim.constants import LEGS
from cyborgsim.worlds.arenas import InsectArena
from cyborgsim.worlds.physics import InsectPlacement, PhysicsWorld

WALK = MotorGoal(0.02, 0.0)  # the natural speed
TURN_RATE = math.radians(20.0)  # the natural turn rate (cyborgsim.body.natural_walk)


def _run(goals: list[tuple[MotorGoal, float]]):
    """Walk the goals (goal, seconds) from standing; IMU-rate linear acceleration (n, 3),
    positions and yaw per 10 ms, and the world."""
    world = PhysicsWorld(InsectArena(size_m=(3.0, 3.0)), [InsectPlacement(x_m=-1.0)])
    motor = MotorControl()
    acc, pos, yaw = [], [], []
    for goal, seconds in goals:
        for _ in range(round(seconds / world.control_timestep_s)):
            world.step([motor.command(goal)])
            acc.append(world.linacc_block[0].copy())
            pos.append(world.position_m(0)[:2])
            yaw.append(world.body_state(0).yaw_rad)
    lin = to_imu_rate(np.concatenate(acc), 1.0 / world.physics_timestep_s)
    return lin, np.array(pos), np.unwrap(yaw), world


def _window_var(lin: np.ndarray, start: int, n: int = 100) -> float:
    return float(lin[start:start + n].var(axis=0).sum())


def test_a_stop_decelerates_over_a_stride_into_a_six_foot_stance() -> None:
    lin, pos, _, world = _run([(WALK, 6.0), (MotorGoal(), 3.0)])
    walking = [_window_var(lin, k) for k in range(200, 500, 100)]
    after = [_window_var(lin, k) for k in range(600, 800, 10)]
    assert max(after) < max(walking)  # no jolt: the stop shakes less than the walk
    assert np.abs(lin[600:]).max() < np.abs(lin[200:600]).max()
    assert _window_var(lin, 800) < 0.01 * np.mean(walking)  # settled after two strides
    stride_s = 2.0 / MotorControl().command(WALK).step_frequency_hz
    moved_m = float(np.linalg.norm(pos[-1] - pos[599]))
    assert 0.2 * WALK.forward_speed_mps * stride_s < moved_m < 1.5 * WALK.forward_speed_mps \
        * stride_s  # it slows down over about a stride, neither freezing nor coasting
    touch = [world.data.sensor(f"cockroach/{leg}_foot_touch").data[0] for leg in LEGS]
    assert all(t > 0.0 for t in touch), touch  # six feet down


@pytest.mark.parametrize("speed", [0.0, 0.02])
def test_turns_reach_the_goal_rate_and_shake_the_body_like_walking(speed: float) -> None:
    lin, pos, yaw, _ = _run([(MotorGoal(speed, TURN_RATE), 6.0)])
    rate = (yaw[-1] - yaw[200]) / (len(yaw) - 201) / 0.01
    assert rate == pytest.approx(TURN_RATE, rel=0.15)
    turn_var = np.mean([_window_var(lin, k) for k in range(200, 500, 100)])
    lin_w, _, _, _ = _run([(WALK, 6.0)])
    walk_var = np.mean([_window_var(lin_w, k) for k in range(200, 500, 100)])
    # The stepping pattern of a turn is that of straight walking (Franklin et al. 1981; Jindrich
    # & Full 1999): the body shakes about as much, not several times more.
    assert 0.5 * walk_var < turn_var < 1.5 * walk_var
    if speed == 0.0:  # in place: the stance feet follow the arcs, the body stays put
        assert np.linalg.norm(pos[-1] - pos[200]) < 0.02


@pytest.mark.parametrize("name", ["run_8.4cmps", "turn_86.5dps"])
def test_stimulated_onsets_shake_no_more_than_the_gaits_they_join(name: str) -> None:
    """An onset passes from walking to the response's gait without a transient: no 1 s window
    around it varies much more than the faster of the two steady gaits (within 50 %; before the
    stance feet were planted, a turn onset reached 4x its steady gait)."""
    from cyborgsim.studies.gait import TRANSITIONS, transition

    t = transition(TRANSITIONS[name])
    assert t["steady_window_var"] > t["natural_window_var"]  # the response shakes more
    assert t["max_window_var_around_change"] < 1.5 * t["steady_window_var"]


def test_the_body_bounce_test_fits_one_damped_mode() -> None:
    from cyborgsim.studies.gait import body_mode

    mode = body_mode()
    assert mode["fit_r2"] > 0.95  # one damped oscillation explains the bounce
    assert 3.0 < mode["frequency_hz"] < 50.0
    assert 0.0 < mode["damping_ratio"] < 1.0
