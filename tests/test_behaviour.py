"""Stimulation responses, individuals, motor control and the waypoint follower."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from controllers.api import Channel, Observation, StimulationCommand, TrackingPose
from controllers.waypoints import WaypointFollower, steer
from cyborgsim.body.brain import InsectBrain, SteadyWalk
from cyborgsim.body.locomotion import MotorControl, MotorGoal
from cyborgsim.body.profiles import InsectProfile, cohort, draw_cohort, load_profiles, save_profiles
from cyborgsim.body.stimulation import StimulationResponder, amplitude_gains, command_error
from cyborgsim.studies.response import run_trial
from cyborgsim.worlds.arenas import InsectArena
from cyborgsim.worlds.physics import InsectPlacement, PhysicsWorld


@pytest.fixture(scope="module")
def lab() -> list[InsectProfile]:
    return cohort(4)


def _trial(profile: InsectProfile, channel: Channel) -> dict:
    world = PhysicsWorld(InsectArena(size_m=(3.0, 3.0)), [InsectPlacement()])
    brain = InsectBrain(profile, SteadyWalk(profile.natural_speed_mps),
                        np.random.default_rng(0))
    return run_trial(world, brain, channel, profile.natural_speed_mps, 60.0)


@pytest.mark.parametrize("index", [0, 2])
def test_left_cercus_clockwise_right_counter_clockwise_both_faster(lab, index) -> None:
    profile = lab[index]
    assert _trial(profile, Channel.LEFT)["yaw_rate_dps"] < -20.0  # clockwise from above
    assert _trial(profile, Channel.RIGHT)["yaw_rate_dps"] > 20.0
    both = _trial(profile, Channel.BOTH)
    assert both["linear_speed_mps"] > 1.5 * both["natural_speed_mps"]


def test_motor_control_reaches_speeds_and_turn_rates_in_physics() -> None:
    world = PhysicsWorld(InsectArena(size_m=(3.0, 3.0)), [InsectPlacement(x_m=-1.0)])
    motor = MotorControl()
    for speed, rate in ((0.02, 0.0), (0.08, 0.0), (0.14, 0.0), (0.02, math.radians(90))):
        world.reset()
        measured_speed, measured_rate = [], []
        for k in range(200):
            world.step([motor.command(MotorGoal(speed, rate))])
            if k >= 100:
                body = world.body_state(0)
                measured_speed.append(body.forward_speed_mps)
                measured_rate.append(body.yaw_rate_radps)
        assert np.mean(measured_speed) == pytest.approx(speed, rel=0.15)
        assert np.mean(measured_rate) == pytest.approx(rate, abs=math.radians(10))


def test_bad_commands_are_rejected_and_logged_never_raised(lab) -> None:
    responder = StimulationResponder(lab[0], np.random.default_rng(0))
    bad = [StimulationCommand(Channel.BOTH, amplitude_v=12.0),
           StimulationCommand(Channel.LEFT, duration_s=-0.5),
           StimulationCommand("sideways"),  # type: ignore[arg-type]
           StimulationCommand(Channel.RIGHT, pulse_frequency_hz=float("nan")),
           "not a command"]
    for k, cmd in enumerate(bad):
        assert responder.deliver(cmd, float(k), 0.02) is False  # type: ignore[arg-type]
    assert len(responder.log) == len(bad) and responder.response is None
    assert "unknown stimulus channel" in responder.log[2][1]
    assert "outside the stimulator's range" in responder.log[0][1]
    assert command_error(StimulationCommand(Channel.BOTH)) is None


def test_habituation_weakens_repeated_responses_and_recovers_with_rest(lab) -> None:
    responder = StimulationResponder(lab[1], np.random.default_rng(0))
    for k in range(10):
        responder.deliver(StimulationCommand(Channel.BOTH), k * 1.0, 0.02)
    tired = responder.responsiveness
    assert tired < 0.8
    responder.rest_for(600.0)
    assert responder.responsiveness > 0.99 > tired


def test_amplitude_scaling_follows_erickson_direction() -> None:
    low_speed, low_turn = amplitude_gains(1.0, 50.0)
    high_speed, high_turn = amplitude_gains(4.0, 50.0)
    assert high_speed > 1.0 > low_speed  # stronger pulses: faster runs
    assert high_turn < 1.0 < low_turn  # ... and slower turns
    assert amplitude_gains(0.2, 50.0) == (0.0, 0.0)  # below threshold
    assert amplitude_gains(2.0, 25.0)[0] < 1.0 == amplitude_gains(2.0, 50.0)[0]


def test_profiles_are_seeded_saved_and_loaded(tmp_path: Path, lab) -> None:
    assert cohort(2) == lab[:2]  # insect k is the same animal whatever the study size
    assert draw_cohort(4, seed=1) != lab
    path = tmp_path / "profiles.json"
    calibrated = [lab[0].with_imu_gain("plain", "floor", 0.17), *lab[1:]]
    save_profiles(path, calibrated)
    assert load_profiles(path) == calibrated
    assert load_profiles(path)[0].imu_gains == {"plain/floor": 0.17}
    stimulated = np.mean([p.stimulated_speed_mps for p in lab])
    assert stimulated == pytest.approx(0.084, rel=0.15)


@pytest.mark.parametrize(("mutate", "message"), [
    (lambda d: d.update(version=99), "version 99 is not supported"),
    (lambda d: d.update(format="something"), "not an insect profile"),
    (lambda d: d.update(wings=2), "unknown keys ['wings']"),
    (lambda d: d.update(latency_s=-1.0), "latency_s must be a finite number >= 0"),
])
def test_malformed_or_foreign_profile_files_fail_clearly(tmp_path: Path, lab, mutate,
                                                        message) -> None:
    data = lab[0].to_dict()
    mutate(data)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps([data]))
    with pytest.raises(ValueError, match=None) as err:
        load_profiles(path)
    assert message in str(err.value) and str(path) in str(err.value)


def test_waypoint_rule_and_order() -> None:
    assert steer(0.0, 0.0, 0.0, (1.0, 0.05), math.radians(20)) is Channel.BOTH
    assert steer(0.0, 0.0, 0.0, (0.0, 1.0), math.radians(20)) is Channel.RIGHT  # turn left
    assert steer(0.0, 0.0, 0.0, (0.0, -1.0), math.radians(20)) is Channel.LEFT  # turn right
    follower = WaypointFollower([(0.5, 0.0), (0.5, 0.5)])
    imu = None
    obs = Observation(0.0, imu, tracking=TrackingPose(0.45, 0.0, 0.0))  # type: ignore[arg-type]
    cmd = follower.step(obs)
    assert follower.index == 1 and cmd is not None and cmd.channel is Channel.RIGHT
    assert follower.step(Observation(0.1, imu, tracking=TrackingPose(0.45, 0.0, 0.0))) is None
