"""Phase I exploration (SPEC section 5): destination-drawing strategies driving a navigator.

Each new destination has a bearing drawn uniformly in [0, 360) deg *relative to the insect's
heading* and a distance drawn by the strategy:

- ``fixed``: always 0.5 m (the human detector's minimum useful range);
- ``levy``: power-law step lengths P(l) ~ l^-mu for l >= l_min, default mu = 2 (optimal for
  sparse, revisitable targets: Viswanathan et al., Nature 1999), drawn by inverse-transform
  sampling l = l_min * U^(-1/(mu - 1)) (SPEC section 10), default l_min = 0.5 m. With mu <= 2
  the mean is unbounded; draws are not truncated (a far destination simply ends at a wall,
  see below). Mantegna's algorithm (Mantegna, Phys Rev E 1994) is the other standard
  generator; the power-law form is used because its minimum step is exact and its one
  parameter is mu. SPEC leaves mu open (1 < mu <= 3) and the search time depends on it
  strongly: ``ExplorationParams.steps`` sets it (``study strategies --levy-mu-sweep``);
- ``uniform``: uniform in [min, max], default [0.5, 20] m;
- ``brownian``: 30 m, the arena's longest length: a new destination whenever a wall is met.

Wall rule (SPEC section 5): when the insect is within 10 cm of a wall because the destination
lies beyond it, the controller first steers away from the wall -- an escape waypoint
``escape_m`` along the inward normal(s) of the wall(s) it is near -- then draws a new
destination. The backpack knows the walls only from on-board configuration: the arena's
rectangle (``bounds_m``, as a map loaded before the run), compared with its *own* pose (the
tracking pose, or its IMU estimate). It never senses wall contact. A destination "beyond the
wall" is one outside the rectangle shrunk by the wall margin; destinations inside it are
navigated to normally (the navigator arrives within 10 cm).

Pose source: ``tracking`` uses ``obs.tracking``; ``imu`` feeds every IMU sample to an on-board
variance estimator started from the known start pose, and hands its position and heading to
the navigator as the pose (the navigator's interface takes it in ``obs.tracking``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Protocol

import numpy as np

from controllers.api import Observation, StimulationCommand, TrackingPose
from controllers.waypoints import WaypointFollower, WaypointParams

STRATEGIES = ("fixed", "levy", "uniform", "brownian")


class Navigator(Protocol):
    """Goes to one destination: the step interface of the waypoint follower."""

    done: bool

    def step(self, obs: Observation) -> StimulationCommand | None: ...


@dataclasses.dataclass(frozen=True)
class StrategyParams:
    """Step-length parameters (m) of every strategy; SPEC section 5 values."""

    fixed_m: float = 0.5
    levy_min_m: float = 0.5
    levy_mu: float = 2.0
    uniform_m: tuple[float, float] = (0.5, 20.0)
    brownian_m: float = 30.0

    def __post_init__(self) -> None:
        for name, value in (("fixed_m", self.fixed_m), ("levy_min_m", self.levy_min_m),
                            ("brownian_m", self.brownian_m), ("uniform_m[0]", self.uniform_m[0])):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"strategy step length {name} must be > 0 m, got {value!r}")
        if not (math.isfinite(self.uniform_m[1]) and self.uniform_m[1] > self.uniform_m[0]):
            raise ValueError(f"uniform_m must be (low, high) with high > low > 0, got "
                             f"{self.uniform_m!r}")
        if not 1.0 < self.levy_mu <= 3.0:
            raise ValueError(f"levy_mu must be in (1, 3], got {self.levy_mu!r}")


def check_strategy(name: str) -> str:
    if name not in STRATEGIES:
        raise ValueError(f"unknown exploration strategy {name!r}; allowed: "
                         + ", ".join(STRATEGIES))
    return name


def draw_step_length(strategy: str, rng: np.random.Generator,
                     params: StrategyParams = StrategyParams()) -> float:
    """One destination distance, m."""
    check_strategy(strategy)
    if strategy == "fixed":
        return params.fixed_m
    if strategy == "levy":
        u = 1.0 - rng.random()  # (0, 1]
        return params.levy_min_m * u ** (-1.0 / (params.levy_mu - 1.0))
    if strategy == "uniform":
        return float(rng.uniform(*params.uniform_m))
    return params.brownian_m


def inside(point: tuple[float, float], bounds_m: tuple[float, float, float, float],
           margin_m: float = 0.0) -> bool:
    """Whether (x, y) lies in the rectangle (xmin, ymin, xmax, ymax) shrunk by margin_m."""
    x, y = point
    return (bounds_m[0] + margin_m <= x <= bounds_m[2] - margin_m
            and bounds_m[1] + margin_m <= y <= bounds_m[3] - margin_m)


@dataclasses.dataclass(frozen=True)
class ExplorationParams:
    wall_margin_m: float = 0.10  # SPEC section 5: "within 10 cm of a wall"
    # Open: how far to steer away before drawing anew. 0.3 m is 5 body lengths, enough that
    # the next destination's first heading correction does not bring it straight back.
    escape_m: float = 0.30
    navigator: WaypointParams = dataclasses.field(default_factory=WaypointParams)
    # The strategies' step lengths: Levy exponent mu and minimum step, uniform range, ...
    steps: StrategyParams = dataclasses.field(default_factory=StrategyParams)


class ImuPose:
    """On-board pose from an IMU estimator started at a known pose (no tracking)."""

    def __init__(self, estimator, start_xy_m: tuple[float, float]):
        self.estimator = estimator
        self.start_xy_m = start_xy_m
        self.reset()

    def reset(self) -> None:
        self.estimator.reset((self.start_xy_m[0], self.start_xy_m[1], 0.0))

    def update(self, obs: Observation) -> TrackingPose:
        e = self.estimator
        e.update(obs.imu)
        x, y, _ = e.position_m
        return TrackingPose(float(x), float(y), e.heading_rad)


class Explorer:
    """Phase I controller: draws destinations with a strategy and drives a navigator.

    strategy: one of STRATEGIES; bounds_m: the arena rectangle (xmin, ymin, xmax, ymax) from
    on-board configuration; rng: the backpack's random generator; pose: None for the tracking
    pose, or an ``ImuPose``; params.steps: the strategies' step lengths; navigator_factory:
    destination -> Navigator (default: today's waypoint follower). While its last pulse train
    runs the controller only updates its pose (the navigator is not consulted), so its output
    can change only when a train ends: the kinematic world relies on this to call it only
    then. ``destinations`` logs (t, x, y, kind)
    with kind "draw" or "escape".
    """

    def __init__(self, strategy: str, bounds_m: tuple[float, float, float, float],
                 rng: np.random.Generator, params: ExplorationParams = ExplorationParams(),
                 pose: ImuPose | None = None,
                 navigator_factory: Callable[[tuple[float, float]], Navigator] | None = None):
        self.strategy = check_strategy(strategy)
        if not (bounds_m[2] > bounds_m[0] and bounds_m[3] > bounds_m[1]):
            raise ValueError(f"bounds_m must be (xmin, ymin, xmax, ymax), got {bounds_m!r}")
        self.bounds_m = tuple(float(b) for b in bounds_m)
        self.rng = rng
        self.params = params
        self.steps = params.steps
        self.pose_source = pose
        self.navigator_factory = navigator_factory or (
            lambda dest: WaypointFollower([dest], params.navigator))
        self.reset()

    def reset(self) -> None:
        self.navigator: Navigator | None = None
        self.escaping = False
        self.destinations: list[tuple[float, float, float, str]] = []
        self.last_pose: TrackingPose | None = None
        self._busy_until_s = -math.inf
        if self.pose_source is not None:
            self.pose_source.reset()

    def _new_destination(self, t_s: float, pose: TrackingPose) -> None:
        bearing = pose.yaw_rad + self.rng.uniform(0.0, 2.0 * math.pi)
        length = draw_step_length(self.strategy, self.rng, self.steps)
        dest = (pose.x_m + length * math.cos(bearing), pose.y_m + length * math.sin(bearing))
        self._go(t_s, dest, "draw")

    def _go(self, t_s: float, dest: tuple[float, float], kind: str) -> None:
        self.destinations.append((t_s, dest[0], dest[1], kind))
        self.navigator = self.navigator_factory(dest)

    def _escape_point(self, pose: TrackingPose) -> tuple[float, float] | None:
        """An escape waypoint away from the wall(s) within the margin, or None."""
        xmin, ymin, xmax, ymax = self.bounds_m
        m = self.params.wall_margin_m
        nx = (1.0 if pose.x_m < xmin + m else 0.0) - (1.0 if pose.x_m > xmax - m else 0.0)
        ny = (1.0 if pose.y_m < ymin + m else 0.0) - (1.0 if pose.y_m > ymax - m else 0.0)
        if nx == 0.0 and ny == 0.0:
            return None
        norm = math.hypot(nx, ny)
        e = self.params.escape_m
        return pose.x_m + e * nx / norm, pose.y_m + e * ny / norm

    def step(self, obs: Observation) -> StimulationCommand | None:
        pose = obs.tracking if self.pose_source is None else self.pose_source.update(obs)
        if pose is None:
            return None
        self.last_pose = pose
        if obs.t_s < self._busy_until_s:  # never restart the stimulator mid-train
            return None
        if self.pose_source is not None:
            obs = dataclasses.replace(obs, tracking=pose)
        nav = self.navigator
        if nav is None or nav.done:
            self.escaping = False
            self._new_destination(obs.t_s, pose)
        elif not self.escaping:
            dest = self.destinations[-1][1:3]
            if not inside(dest, self.bounds_m, self.params.wall_margin_m):
                escape = self._escape_point(pose)
                if escape is not None:
                    self.escaping = True
                    self._go(obs.t_s, escape, "escape")
        cmd = self.navigator.step(obs)
        if self.navigator.done:  # arrived on this very observation: draw the next at once
            self.escaping = False
            self._new_destination(obs.t_s, pose)
            cmd = self.navigator.step(obs)
        if cmd is not None:
            self._busy_until_s = obs.t_s + cmd.duration_s
        return cmd

