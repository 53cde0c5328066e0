"""Waypoint follower (SPEC section 5) on the external tracking pose.

Visits waypoints in order; D < 10 cm -> arrived, next waypoint. The stimulus each decision is
chosen by :class:`controllers.navigation.Steering`: ``mode = "plain"`` is the SPEC rule on
the heading measured now, ``"predictive"`` adds the on-board learned latency and turn rate
(see that module). A new pulse train starts only when the previous one has ended, arrivals
included, so the stimulator is never restarted mid-train.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from controllers.api import (
    DEFAULT_AMPLITUDE_V,
    DEFAULT_DURATION_S,
    DEFAULT_PULSE_FREQUENCY_HZ,
    Observation,
    StimulationCommand,
)
from controllers.navigation import Steering, SteeringParams, steer, wrap_angle

__all__ = ["SpeedTracker", "WaypointFollower", "WaypointParams", "steer", "wrap_angle"]


@dataclass(frozen=True)
class WaypointParams:
    arrival_radius_m: float = 0.10
    heading_tolerance_deg: float = 20.0
    amplitude_v: float = DEFAULT_AMPLITUDE_V
    pulse_frequency_hz: float = DEFAULT_PULSE_FREQUENCY_HZ
    duration_s: float = DEFAULT_DURATION_S
    mode: str = "plain"  # "plain" or "predictive" (controllers.navigation)

    def steering(self) -> SteeringParams:
        return SteeringParams(mode=self.mode, heading_tolerance_deg=self.heading_tolerance_deg,
                              amplitude_v=self.amplitude_v,
                              pulse_frequency_hz=self.pulse_frequency_hz,
                              duration_s=self.duration_s)


class SpeedTracker:
    """Ground speed (m/s) from successive tracked positions, smoothed over ``tau_s``."""

    def __init__(self, tau_s: float = 0.5):
        self.tau_s = tau_s
        self.reset()

    def reset(self) -> None:
        self.speed_mps = 0.0
        self._last: tuple[float, float, float] | None = None

    def update(self, t_s: float, x_m: float, y_m: float) -> float:
        if not (math.isfinite(t_s) and math.isfinite(x_m) and math.isfinite(y_m)):
            return self.speed_mps
        if self._last is not None and t_s > self._last[0]:
            dt = t_s - self._last[0]
            v = math.hypot(x_m - self._last[1], y_m - self._last[2]) / dt
            self.speed_mps += (v - self.speed_mps) * (1.0 - math.exp(-dt / self.tau_s))
        self._last = (t_s, x_m, y_m)
        return self.speed_mps


class WaypointFollower:
    """Visits waypoints in order; needs ``obs.tracking`` (motion capture)."""

    def __init__(self, waypoints_m: Sequence[tuple[float, float]],
                 params: WaypointParams | None = None):
        if not waypoints_m:
            raise ValueError("need at least one waypoint")
        self.waypoints_m = [(float(x), float(y)) for x, y in waypoints_m]
        self.params = params or WaypointParams()
        self.steering = Steering(self.params.steering())
        self.speed = SpeedTracker()
        self.reset()

    def reset(self) -> None:
        self.index = 0
        self.arrival_times_s: list[float] = []
        self.steering.reset()
        self.speed.reset()

    @property
    def done(self) -> bool:
        return self.index >= len(self.waypoints_m)

    def step(self, obs: Observation) -> StimulationCommand | None:
        self.steering.observe(obs.imu)
        pose = obs.tracking
        if pose is None or self.done:
            return None
        speed = self.speed.update(obs.t_s, pose.x_m, pose.y_m)
        target = self.waypoints_m[self.index]
        if math.hypot(target[0] - pose.x_m, target[1] - pose.y_m) < self.params.arrival_radius_m:
            self.arrival_times_s.append(obs.t_s)
            self.index += 1
            if self.done:
                return None
            target = self.waypoints_m[self.index]
        return self.steering.toward_point(obs.t_s, pose.x_m, pose.y_m, pose.yaw_rad, target,
                                          speed)
