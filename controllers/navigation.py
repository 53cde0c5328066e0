"""Steering by cerci stimulation: the SPEC section 5 rule, plain or with prediction.

The rule (SPEC section 5): heading error theta between the insect's heading and the bearing
to the destination; |theta| < tolerance (20 deg) -> both cerci (run forward), otherwise the
cercus that turns the insect toward it (right cercus -> it turns left, counter-clockwise;
left cercus -> it turns right). A new pulse train starts only when the previous one has ended
(the stimulator is never restarted mid-train), and every command is clamped to the backpack's
stimulator limits (``controllers.api.STIMULATOR_*``).

Plain mode ("plain", today's follower): the rule applied to the heading measured now, with
fixed 0.5 s trains.

Predictive mode ("predictive"), the design chosen here (the source's rule set is not public):
1. What the insect does with a stimulus is learned on board, from the IMU alone: the yaw
   from the orientation quaternion and the yaw rate from the gyro (its world-vertical part).
   For every turn train, issued at t0 for d seconds in direction s (+1 counter-clockwise):
   - latency: the first time after t0 at which the smoothed yaw rate s * r exceeds an onset
     threshold (the larger of 25 deg/s, above the 10-15 deg/s gait wobble seen in the
     simulator, and 40 % of the learned turn rate), searched within ``max_latency_s``;
     measured only when the insect was not already turning that way at t0 (otherwise there
     is no onset to see);
   - turn rate: the yaw change over [t0 + latency, t0 + latency + d] divided by d. This
     window belongs to this train alone, since trains do not overlap and each response is
     shifted by the same latency.
   Both enter exponential averages (``learning_rate``) starting from literature priors
   (``prior_latency_s``, ``prior_turn_rate_dps``: Erickson et al. 2015, 2 V), never from the
   insect's profile, so they follow habituation as it happens.
2. A command issued now takes effect one latency later; the rotation still to come from
   trains already issued (their response windows overlapping [now, now + latency], at the
   learned rate) is added to the heading measured now. The rule is applied to this predicted
   heading (and, toward a point, to the position predicted one latency ahead at the current
   speed), so a turn that is already under way is not extended past the target.
3. A turn train lasts as long as the learned rate needs to cancel the predicted error,
   |theta_pred| / rate, within [``min_turn_duration_s``, ``max_turn_duration_s``]: the last
   train of a turn is short instead of a fixed 0.5 s that overshoots by up to rate * 0.5 s
   (about 40 deg for a mean insect). An insect that stops responding (habituation) is met
   with the longest train, never with anything outside the hardware limits; ``responsive``
   reports when the learned rate has fallen below ``unresponsive_rate_dps``.
Forward (both-cerci) trains keep the fixed duration: they carry no overshoot risk.

No simulator imports: this runs on the backpack.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from controllers.api import (
    DEFAULT_AMPLITUDE_V,
    DEFAULT_DURATION_S,
    DEFAULT_PULSE_FREQUENCY_HZ,
    STIMULATOR_AMPLITUDE_V,
    STIMULATOR_DURATION_S,
    STIMULATOR_PULSE_FREQUENCY_HZ,
    Channel,
    ImuSample,
    StimulationCommand,
)

MODES = ("plain", "predictive")
# Channel -> direction of the turn it evokes (+1: counter-clockwise, SPEC section 1).
TURN_SIGN = {Channel.RIGHT: 1.0, Channel.LEFT: -1.0}


def wrap_angle(angle_rad: float) -> float:
    """Angle in [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


def steer(heading_rad: float, x_m: float, y_m: float, target: tuple[float, float],
          heading_tolerance_rad: float) -> Channel:
    """The stimulus that brings the insect toward ``target`` (SPEC section 5 rule)."""
    bearing = math.atan2(target[1] - y_m, target[0] - x_m)
    return steer_heading(heading_rad, bearing, heading_tolerance_rad)


def steer_heading(heading_rad: float, target_heading_rad: float,
                  heading_tolerance_rad: float) -> Channel:
    """The stimulus that turns the insect toward a heading (SPEC section 5 rule)."""
    error = wrap_angle(target_heading_rad - heading_rad)  # > 0: the target is to the left
    if abs(error) < heading_tolerance_rad:
        return Channel.BOTH
    return Channel.RIGHT if error > 0 else Channel.LEFT


def clamp(value: float, limits: tuple[float, float]) -> float:
    """value clipped to [lo, hi]; NaN becomes lo."""
    lo, hi = limits
    if not math.isfinite(value):
        return lo if not value > 0 else hi
    return min(hi, max(lo, value))


def imu_yaw_and_rate(sample: ImuSample) -> tuple[float, float] | None:
    """Yaw (rad, counter-clockwise from world x) of the IMU's forward axis and the
    world-vertical body rate (rad/s) from one sample; None for a malformed or non-finite one."""
    try:
        q = [float(v) for v in sample.quat_wxyz]
        g = [float(v) for v in sample.gyro_radps]
    except (AttributeError, TypeError, ValueError):
        return None
    if len(q) != 4 or len(g) != 3 or not all(math.isfinite(v) for v in q + g):
        return None
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if n < 0.5:
        return None
    w, x, y, z = q[0] / n, q[1] / n, q[2] / n, q[3] / n
    fx, fy = 1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y + w * z)
    if math.hypot(fx, fy) < 1e-3:
        return None
    rate = (2.0 * (x * z - w * y) * g[0] + 2.0 * (y * z + w * x) * g[1]
            + (1.0 - 2.0 * (x * x + y * y)) * g[2])
    return math.atan2(fy, fx), rate


@dataclass(frozen=True)
class SteeringParams:
    """Steering rule and stimulus settings; see the module docstring. Angles in deg, times
    in s, rates in deg/s."""

    mode: str = "plain"
    heading_tolerance_deg: float = 20.0
    amplitude_v: float = DEFAULT_AMPLITUDE_V
    pulse_frequency_hz: float = DEFAULT_PULSE_FREQUENCY_HZ
    duration_s: float = DEFAULT_DURATION_S
    min_turn_duration_s: float = 0.1  # 5 pulses at 50 Hz
    max_turn_duration_s: float = 1.0
    prior_latency_s: float = 0.2
    prior_turn_rate_dps: float = 55.0  # Erickson et al. 2015: 62.8 at 1 V, 41.2 at 4 V
    learning_rate: float = 0.3
    max_latency_s: float = 0.6
    rate_smoothing_s: float = 0.05
    unresponsive_rate_dps: float = 10.0

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"steering mode {self.mode!r}; allowed: {', '.join(MODES)}")
        if not 0.0 < self.learning_rate <= 1.0:
            raise ValueError("learning_rate must be in (0, 1]")
        if not 0.0 < self.min_turn_duration_s <= self.max_turn_duration_s:
            raise ValueError("need 0 < min_turn_duration_s <= max_turn_duration_s")


@dataclass(frozen=True)
class Train:
    """A pulse train the backpack issued: start (s), duration (s), channel."""

    t_s: float
    duration_s: float
    channel: Channel
    onset_visible: bool = False


class Steering:
    """Issues pulse trains by the SPEC section 5 rule, plain or predictive.

    Call :meth:`observe` with every IMU sample (it learns from the yaw in both modes; only
    the predictive mode uses what it learned), then :meth:`toward_point` or
    :meth:`toward_heading` when a decision is wanted; both return None while a train runs.
    """

    def __init__(self, params: SteeringParams | None = None):
        self.params = params or SteeringParams()
        self.reset()

    def reset(self) -> None:
        p = self.params
        self.latency_s = p.prior_latency_s
        self.turn_rate_radps = math.radians(p.prior_turn_rate_dps)
        self.latency_samples = 0
        self.rate_samples = 0
        self.issued: dict[str, int] = {c.value: 0 for c in Channel if c is not Channel.NONE}
        self.stimulation_s = 0.0
        self.bad_imu_samples = 0
        self._busy_until_s = -math.inf
        self._yaw: float | None = None  # unwrapped IMU yaw, rad
        self._rate = 0.0  # smoothed yaw rate, rad/s
        self._history: deque[tuple[float, float, float]] = deque()  # (t, yaw, rate)
        self._pending: list[Train] = []
        self._recent: list[Train] = []  # trains whose responses may still be under way

    # ------------------------------------------------------------------ learning
    @property
    def yaw_rad(self) -> float | None:
        """Latest IMU yaw in [-pi, pi) (None before the first good sample), rad."""
        return None if self._yaw is None else wrap_angle(self._yaw)

    @property
    def yaw_rate_radps(self) -> float:
        """Smoothed IMU yaw rate, rad/s."""
        return self._rate

    @property
    def responsive(self) -> bool:
        """False once the learned turn rate is below ``unresponsive_rate_dps``."""
        return math.degrees(self.turn_rate_radps) >= self.params.unresponsive_rate_dps

    def observe(self, sample: ImuSample) -> None:
        """Track the IMU yaw and learn from the trains whose responses have ended."""
        got = imu_yaw_and_rate(sample)
        t = getattr(sample, "t_s", math.nan)
        if got is None or not isinstance(t, int | float) or not math.isfinite(t):
            self.bad_imu_samples += 1
            return
        yaw, rate = got
        if self._history and t <= self._history[-1][0]:
            self.bad_imu_samples += 1
            return
        if self._yaw is None:
            self._yaw = yaw
            self._rate = rate
        else:
            self._yaw += wrap_angle(yaw - wrap_angle(self._yaw))
            dt = t - self._history[-1][0]
            alpha = 1.0 - math.exp(-dt / self.params.rate_smoothing_s)
            self._rate += (rate - self._rate) * alpha
        self._history.append((t, self._yaw, self._rate))
        keep = self.params.max_latency_s + self.params.max_turn_duration_s + 1.0
        while self._history[0][0] < t - keep:
            self._history.popleft()
        if self._pending:
            self._learn(t)
        self._recent = [tr for tr in self._recent
                        if tr.t_s + tr.duration_s + self.params.max_latency_s > t]

    def _learn(self, t: float) -> None:
        p = self.params
        still = []
        for train in self._pending:
            sign = TURN_SIGN[train.channel]
            end = train.t_s + max(p.max_latency_s, self.latency_s) + train.duration_s + 0.02
            if t < end:
                still.append(train)
                continue
            hist = np.array(self._history)
            if hist.size == 0 or hist[0, 0] > train.t_s:
                continue
            latency = self.latency_s
            if train.onset_visible:
                threshold = max(math.radians(25.0), 0.4 * self.turn_rate_radps)
                window = hist[(hist[:, 0] >= train.t_s)
                              & (hist[:, 0] <= train.t_s + p.max_latency_s)]
                onset = np.flatnonzero(sign * window[:, 2] >= threshold)
                if onset.size:
                    latency = float(window[onset[0], 0] - train.t_s)
                    self.latency_s += (latency - self.latency_s) * p.learning_rate
                    self.latency_samples += 1
            t_a, t_b = train.t_s + latency, train.t_s + latency + train.duration_s
            yaw_a = float(np.interp(t_a, hist[:, 0], hist[:, 1]))
            yaw_b = float(np.interp(t_b, hist[:, 0], hist[:, 1]))
            rate = max(0.0, sign * (yaw_b - yaw_a) / train.duration_s)
            self.turn_rate_radps += (rate - self.turn_rate_radps) * p.learning_rate
            self.rate_samples += 1
        self._pending = still

    # ------------------------------------------------------------------ prediction
    def rotation_to_come_rad(self, t_s: float) -> float:
        """Yaw change (rad, counter-clockwise positive) that the trains already issued will
        still cause between t_s and t_s + latency, at the learned rate."""
        lat = self.latency_s
        total = 0.0
        for tr in self._recent:
            sign = TURN_SIGN.get(tr.channel)
            if sign is None:
                continue
            start, end = tr.t_s + lat, tr.t_s + lat + tr.duration_s
            overlap = min(end, t_s + lat) - max(start, t_s)
            if overlap > 0:
                total += sign * self.turn_rate_radps * overlap
        return total

    def busy(self, t_s: float) -> bool:
        """True while a pulse train runs."""
        return t_s < self._busy_until_s

    # ------------------------------------------------------------------ decisions
    def toward_point(self, t_s: float, x_m: float, y_m: float, heading_rad: float,
                     target: tuple[float, float], speed_mps: float = 0.0
                     ) -> StimulationCommand | None:
        """The next train toward a point (None while a train runs). heading_rad: the
        insect's heading now; speed_mps: its speed now (for the predicted position)."""
        if self.busy(t_s):
            return None
        if self.params.mode == "predictive" and math.isfinite(speed_mps):
            ahead = max(0.0, speed_mps) * self.latency_s
            heading = heading_rad + self.rotation_to_come_rad(t_s)
            x_m += ahead * math.cos(heading)
            y_m += ahead * math.sin(heading)
        bearing = math.atan2(target[1] - y_m, target[0] - x_m)
        return self.toward_heading(t_s, heading_rad, bearing)

    def toward_heading(self, t_s: float, heading_rad: float, target_heading_rad: float
                       ) -> StimulationCommand | None:
        """The next train toward a heading (None while a train runs)."""
        if self.busy(t_s) or not (math.isfinite(heading_rad)
                                  and math.isfinite(target_heading_rad)):
            return None
        p = self.params
        tolerance = math.radians(p.heading_tolerance_deg)
        if p.mode == "plain":
            return self.issue(t_s, steer_heading(heading_rad, target_heading_rad, tolerance),
                              p.duration_s)
        predicted = heading_rad + self.rotation_to_come_rad(t_s)
        error = wrap_angle(target_heading_rad - predicted)
        if abs(error) < tolerance:
            return self.issue(t_s, Channel.BOTH, p.duration_s)
        channel = Channel.RIGHT if error > 0 else Channel.LEFT
        rate = max(self.turn_rate_radps, 1e-6)
        duration = min(p.max_turn_duration_s, max(p.min_turn_duration_s, abs(error) / rate))
        return self.issue(t_s, channel, duration)

    def issue(self, t_s: float, channel: Channel, duration_s: float) -> StimulationCommand:
        """Start a train now (the caller has checked :meth:`busy`); values are clamped to
        the stimulator's limits and the train is recorded for learning."""
        p = self.params
        duration = clamp(duration_s, STIMULATOR_DURATION_S)
        cmd = StimulationCommand(channel, clamp(p.amplitude_v, STIMULATOR_AMPLITUDE_V),
                                 clamp(p.pulse_frequency_hz, STIMULATOR_PULSE_FREQUENCY_HZ),
                                 duration)
        self._busy_until_s = t_s + duration
        if channel is Channel.NONE:
            return cmd
        self.issued[channel.value] += 1
        self.stimulation_s += duration
        if channel in TURN_SIGN:
            sign = TURN_SIGN[channel]
            already = any(tr.channel is channel and tr.t_s + tr.duration_s + self.latency_s
                          > t_s for tr in self._recent)
            train = Train(t_s, duration, channel,
                          onset_visible=not already and sign * self._rate < math.radians(15.0))
            self._pending.append(train)
        else:
            train = Train(t_s, duration, channel)
        self._recent.append(train)
        return cmd

    def describe(self) -> dict:
        """What was learned and issued, for logs and summaries."""
        return {"mode": self.params.mode, "latency_s": self.latency_s,
                "turn_rate_dps": math.degrees(self.turn_rate_radps),
                "latency_samples": self.latency_samples, "rate_samples": self.rate_samples,
                "issued": dict(self.issued), "stimulation_s": self.stimulation_s,
                "responsive": self.responsive, "bad_imu_samples": self.bad_imu_samples}
