"""Motor control of the insect (world side): from a locomotion goal to CPG inputs.

Behaviour layers (natural walking, stimulation responses) ask for a forward speed and a yaw
rate; ``MotorControl`` turns that into step frequency and left/right stride amplitudes with an
inverse model of this physics model's gait -- the animal's knowledge of its own legs. There is
no feedback loop pulling the body to the goal: what the legs then do is up to the physics.

Gait tables, measured on the physics by ``python -m cyborgsim.studies.gait_tables`` (4 s walks
from standing, measured over the last 2 s; amplitude 1 for speed, left/right amplitudes
-0.5/+0.5, a turn in place, for turning; ``tests/test_behaviour.py`` checks that the goals are
reached): forward speed = K_SPEED(f) * f * a, with f the step frequency and a the mean stride
amplitude; yaw rate = K_YAW(f) * f * (a_R - a_L) (a longer left stride turns the insect
clockwise).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from cyborgsim.body.cpg import MAX_STEP_FREQUENCY_HZ, CpgInput

GAIT_TABLE_FREQUENCY_HZ = np.array([1.5, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12], dtype=float)
# forward speed per (step frequency x amplitude), m/s per Hz
K_SPEED_MPS_PER_HZ = 0.01 * np.array([0.73, 0.751, 0.795, 0.847, 0.908, 0.979, 1.064, 1.156,
                                      1.272, 1.279, 1.283, 1.286])
# yaw rate per (step frequency x amplitude difference), rad/s per Hz
K_YAW_RADPS_PER_HZ = np.radians([10.4, 10.76, 11.43, 12.17, 13.05, 14.07, 15.23, 16.57,
                                 18.13, 18.2, 18.3, 18.36])
_SPEED_AT_UNIT_AMPLITUDE = K_SPEED_MPS_PER_HZ * GAIT_TABLE_FREQUENCY_HZ
_YAW_AT_UNIT_DIFFERENCE = K_YAW_RADPS_PER_HZ * GAIT_TABLE_FREQUENCY_HZ


@dataclasses.dataclass(frozen=True)
class BodyState:
    """What the insect senses of its own body and surroundings (SI units)."""

    t_s: float
    x_m: float
    y_m: float
    yaw_rad: float
    pitch_rad: float
    forward_speed_mps: float
    yaw_rate_radps: float
    # Rangefinders (m): a reading outside [0, cutoff) means nothing within reach (MuJoCo
    # clamps a miss to +-cutoff, 0.1 m for the antennae and the palp).
    antenna_left_m: float  # along the left antenna
    antenna_right_m: float
    palp_m: float  # low forward rangefinder


@dataclasses.dataclass(frozen=True)
class MotorGoal:
    """Locomotion wanted now: forward speed (m/s), yaw rate (rad/s, + counter-clockwise)."""

    forward_speed_mps: float = 0.0
    yaw_rate_radps: float = 0.0
    lift_scale: float = 1.0  # raised swing height, to step onto obstacles


STAND_STILL = MotorGoal(0.0, 0.0)


@dataclasses.dataclass(frozen=True)
class MotorParams:
    min_step_frequency_hz: float = 3.0  # lower end of natural stepping (SPEC section 2)
    max_amplitude: float = 1.5  # largest stride amplitude used (leg workspace)
    max_amplitude_difference: float = 2.0  # a_R - a_L for turning on the spot


# The compiled function np.interp calls for real tables (without its argument handling).
_interp = np._core.multiarray.interp


def _speed_gain(frequency_hz: float) -> float:
    return float(_interp(frequency_hz, GAIT_TABLE_FREQUENCY_HZ, K_SPEED_MPS_PER_HZ, None, None))


def _yaw_gain(frequency_hz: float) -> float:
    return float(_interp(frequency_hz, GAIT_TABLE_FREQUENCY_HZ, K_YAW_RADPS_PER_HZ, None, None))


class MotorControl:
    """Goal (speed, yaw rate) -> CPG input through the inverse gait model."""

    def __init__(self, params: MotorParams | None = None):
        self.params = params or MotorParams()
        # (lowest frequency, slowest and fastest speed at nominal stride), for those params
        self._limits: tuple[float, float, float] | None = None

    def command(self, goal: MotorGoal) -> CpgInput:
        """The CPG input expected to give the goal's speed and yaw rate."""
        p = self.params
        speed = max(0.0, goal.forward_speed_mps)
        yaw_rate = goal.yaw_rate_radps
        if speed == 0.0 and yaw_rate == 0.0:
            return CpgInput(0.0, 1.0, 1.0, goal.lift_scale)
        f_min, f_max = p.min_step_frequency_hz, MAX_STEP_FREQUENCY_HZ
        # Slow walking shortens strides at the lowest step frequency; faster walking raises
        # the frequency at nominal stride, then lengthens strides at the top frequency.
        if self._limits is None or self._limits[0] != f_min:
            self._limits = (f_min, _speed_gain(f_min) * f_min, _speed_gain(f_max) * f_max)
        _, slowest, fastest = self._limits
        if speed <= slowest:
            frequency, amplitude = f_min, speed / slowest
        elif speed <= fastest:
            frequency = float(_interp(speed, _SPEED_AT_UNIT_AMPLITUDE,
                                      GAIT_TABLE_FREQUENCY_HZ, None, None))
            amplitude = 1.0
        else:
            frequency, amplitude = f_max, min(p.max_amplitude, speed / fastest)
        # Turning: a stride difference, raising the frequency if the difference would not fit.
        needed = abs(yaw_rate) / p.max_amplitude_difference
        if needed > _yaw_gain(frequency) * frequency:
            frequency = float(_interp(needed, _YAW_AT_UNIT_DIFFERENCE,
                                      GAIT_TABLE_FREQUENCY_HZ, None, None))
            amplitude = speed / (_speed_gain(frequency) * frequency)
        difference = yaw_rate / (_yaw_gain(frequency) * frequency)
        difference = min(max(difference, -p.max_amplitude_difference),
                         p.max_amplitude_difference)
        left = min(max(amplitude - difference / 2, -1.0), p.max_amplitude)
        right = min(max(amplitude + difference / 2, -1.0), p.max_amplitude)
        return CpgInput(frequency, left, right, goal.lift_scale)
