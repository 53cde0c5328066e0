"""Cerci stimulation: the backpack's stimulator limits and the insect's response to it.

Response model (world side), acting only through locomotion goals and so through the CPG:
- left cercus -> turn right (clockwise), right cercus -> turn left, both -> run forward
  (SPEC section 1);
- the response starts ``latency_s`` after the pulse train starts and lasts as long as it; a
  train delivered while an earlier response is still to come or under way does not cut that
  one short: each response keeps its own window, and a later one takes over when it starts;
- its size is drawn per trial around the insect's own mean (``InsectProfile``), scaled by
  amplitude and pulse frequency and by habituation.
Amplitude scaling follows Erickson et al., PLOS ONE 2015 (this species, 1 -> 4 V): the forward
run sped up from 3.9 to 5.6 cm/s (+12.6 % per V around 2 V) and the turn rate fell from 62.8 to
41.2 deg/s (-13 % per V around 2 V). Below ``THRESHOLD_AMPLITUDE_V`` nothing happens. Pulse
frequency: the response grows as f / (f + F_HALF) (normalised to 1 at 50 Hz); F_HALF is open in
the source, 20 Hz here. Habituation: each stimulus removes ``habituation_decrement`` of the
remaining responsiveness, which recovers exponentially at rest (Thompson & Spencer 1966).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from controllers.api import (
    DEFAULT_AMPLITUDE_V,
    DEFAULT_PULSE_FREQUENCY_HZ,
    STIMULATOR_AMPLITUDE_V,
    STIMULATOR_DURATION_S,
    STIMULATOR_PULSE_FREQUENCY_HZ,
    Channel,
    StimulationCommand,
)
from cyborgsim.body.locomotion import MotorGoal
from cyborgsim.body.profiles import InsectProfile


@dataclasses.dataclass(frozen=True)
class StimulatorLimits:
    """What the backpack's four-channel stimulator can deliver."""

    amplitude_v: tuple[float, float] = STIMULATOR_AMPLITUDE_V
    pulse_frequency_hz: tuple[float, float] = STIMULATOR_PULSE_FREQUENCY_HZ
    duration_s: tuple[float, float] = STIMULATOR_DURATION_S


HARDWARE = StimulatorLimits()
_LIMIT_NAMES = tuple(f.name for f in dataclasses.fields(StimulatorLimits))
THRESHOLD_AMPLITUDE_V = 0.5
SPEED_GAIN_PER_V = 0.126
TURN_GAIN_PER_V = -0.13
F_HALF_HZ = 20.0


def command_error(cmd: object, limits: StimulatorLimits = HARDWARE) -> str | None:
    """Why a command cannot be delivered, or None if it can."""
    if not isinstance(cmd, StimulationCommand):
        return f"not a StimulationCommand: {cmd!r}"
    if not isinstance(cmd.channel, Channel):
        return (f"unknown stimulus channel {cmd.channel!r}; allowed: "
                + ", ".join(c.value for c in Channel))
    for name in _LIMIT_NAMES:  # not asdict: no deep copy per command
        lo, hi = getattr(limits, name)
        value = getattr(cmd, name)
        if isinstance(value, bool) or not isinstance(value, int | float) \
                or not math.isfinite(value):
            return f"{name} = {value!r} is not a number"
        if not lo <= value <= hi:
            return f"{name} = {value!r} is outside the stimulator's range [{lo}, {hi}]"
    return None


def amplitude_gains(amplitude_v: float, pulse_frequency_hz: float) -> tuple[float, float]:
    """(forward-speed gain, turn-rate gain) relative to the 2 V, 50 Hz default."""
    if amplitude_v < THRESHOLD_AMPLITUDE_V:
        return 0.0, 0.0
    freq = (pulse_frequency_hz / (pulse_frequency_hz + F_HALF_HZ)) / (
        DEFAULT_PULSE_FREQUENCY_HZ / (DEFAULT_PULSE_FREQUENCY_HZ + F_HALF_HZ))
    speed = max(0.0, 1.0 + SPEED_GAIN_PER_V * (amplitude_v - DEFAULT_AMPLITUDE_V))
    turn = max(0.2, 1.0 + TURN_GAIN_PER_V * (amplitude_v - DEFAULT_AMPLITUDE_V))
    return speed * freq, turn * freq


@dataclasses.dataclass(frozen=True)
class Response:
    """A scheduled response: goal held from start to end (s)."""

    channel: Channel
    start_s: float
    end_s: float
    goal: MotorGoal


class StimulationResponder:
    """Turns delivered stimuli into locomotion goals for one insect."""

    def __init__(self, profile: InsectProfile, rng: np.random.Generator):
        self.profile = profile
        self.rng = rng
        self.responsiveness = 1.0
        self._last_update_s = 0.0
        self.response: Response | None = None  # the latest delivered, still to end
        self._earlier: Response | None = None  # the one before it, until the latest starts
        self.log: list[tuple[float, str]] = []  # (time, message) of rejected commands

    def _recover(self, t_s: float) -> None:
        rest = max(0.0, t_s - self._last_update_s)
        tau = self.profile.habituation_recovery_s
        self.responsiveness = 1.0 - (1.0 - self.responsiveness) * math.exp(-rest / tau)
        self._last_update_s = t_s

    def rest_for(self, duration_s: float, clock_s: float = 0.0) -> None:
        """Recover over an unsimulated rest of duration_s, then continue at world time clock_s
        (the world was reset). Any scheduled response is dropped."""
        self._last_update_s -= duration_s
        self._recover(self._last_update_s + duration_s)
        self._last_update_s = clock_s
        self.response = self._earlier = None

    def deliver(self, cmd: StimulationCommand, t_s: float, natural_speed_mps: float) -> bool:
        """Deliver a command at t_s; a bad one is rejected and logged. True if delivered."""
        error = command_error(cmd)
        if error is not None:
            self.log.append((t_s, f"rejected: {error}"))
            return False
        if cmd.channel is Channel.NONE:
            return True
        self._recover(t_s)
        p = self.profile
        speed_gain, turn_gain = amplitude_gains(cmd.amplitude_v, cmd.pulse_frequency_hz)
        h = self.responsiveness
        self.responsiveness *= 1.0 - p.habituation_decrement
        if cmd.channel is Channel.BOTH:
            trial = max(0.005, self.rng.normal(p.stimulated_speed_mps,
                                               p.stimulated_speed_trial_sd_mps))
            speed = natural_speed_mps + (trial - natural_speed_mps) * h * speed_gain
            goal = MotorGoal(max(natural_speed_mps, speed), 0.0)
        else:
            trial = max(5.0, self.rng.normal(p.angular_speed_dps, p.angular_speed_trial_sd_dps))
            rate = math.radians(trial) * h * turn_gain
            sign = -1.0 if cmd.channel is Channel.LEFT else 1.0  # left cercus -> clockwise
            goal = MotorGoal(natural_speed_mps, sign * rate)
        start = t_s + p.latency_s
        current = self.response
        if current is not None and current.end_s > t_s and current.start_s < start:
            self._earlier = current
        self.response = Response(cmd.channel, start, start + cmd.duration_s, goal)
        return True

    def goal(self, t_s: float) -> MotorGoal | None:
        """The response goal active at t_s, if any."""
        r = self.response
        if r is None:
            return None
        if t_s >= r.end_s:
            self.response = self._earlier = None
            return None
        if t_s >= r.start_s:
            self._earlier = None
            return r.goal
        e = self._earlier
        if e is not None and e.start_s <= t_s < e.end_s:
            return e.goal
        return None
