"""The experimenter's hands (world side): guiding a naturally walking insect along a path.

SPEC section 2, 3D protocol: the insects were guided up the slope along a predetermined path by
the experimenter, by hand, without stimulation, making sure they did not fall off. The hand does
not steer: when the insect strays from the path, or heads away from it, the hand is put in its
way and the insect turns by itself, as it makes its own turns (``NaturalWalk.blocked``: its own
turning rate and step pattern), then walks on at its own pace. The hand acts on the insect's
behaviour only, through the block; it exerts no force on the body, so the backpack's IMU
records nothing but the insect's own motion. The backpack never sees the experimenter.

Rule, each control period, on the insect's true pose (the experimenter watches the insect):
with d the signed distance from the path (+ left of its direction of travel), phi the path's
direction at the nearest point and psi the insect's heading, a walking insect (forward speed
above ``moving_speed_mps``) is blocked when

- it is outside the corridor, |d| > ``corridor_half_width_m``, and heads further out
  (sign(d) sin(psi - phi) > 0), or
- it heads away along the path, |psi - phi| > ``away_heading_deg``.

It is then made to turn to the heading phi - sign(d) min(|d| / w, 1) ``return_angle_deg``:
along the path, angled back toward it in proportion to how far out it is. After a block the
hand waits until the insect has turned to within ``settle_tolerance_deg`` of that heading, or
``max_wait_s`` has passed (it may have stopped, or met a wall), before it blocks again.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cyborgsim.body.brain import InsectBrain
from cyborgsim.body.locomotion import BodyState
from cyborgsim.body.natural_walk import NaturalWalk


def _wrap(angle_rad: float) -> float:
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class HandParams:
    """The guiding rule's parameters (see the module docstring)."""

    # Corridor half-width, m: about one natural walk's sideways wander (a 17.5 cm walk after a
    # median 36.6 deg turn drifts ~10 cm sideways), so the hand steps in every few walks rather
    # than at every turn, and the insect stays ~40 cm (one hand's width and more) inside the
    # 1.2 m slope's edges on the study's path (at most 0.4 m off the centre line).
    corridor_half_width_m: float = 0.10
    # Largest angle back toward the path, deg: from the corridor's edge the insect is back on
    # the path within ~20 cm, about one natural walk.
    return_angle_deg: float = 30.0
    # Heading away along the path, deg: beyond this the insect is walking back down the path.
    away_heading_deg: float = 90.0
    # Only a walking insect is blocked, m/s: the natural walks' speed floor
    # (NaturalWalkParams.min_walk_speed_mps); a stopped or turning insect is left alone.
    moving_speed_mps: float = 0.005
    # After a block: turned to within this of the new heading, deg, or this long passed, s.
    settle_tolerance_deg: float = 20.0
    max_wait_s: float = 10.0
    # The guided walk ends this close to the path's end, m (the waypoint follower's arrival
    # radius, so both 3D protocols end their trials alike).
    arrival_radius_m: float = 0.10


class GuidingHand:
    """Keeps one naturally walking insect on a polyline path (waypoints in m) by blocking it.

    ``blocks`` counts the blocks and ``block_times_s`` records when; ``target_heading_rad`` is
    the heading the last block turns the insect to (None once it has settled); ``done`` is True
    once the insect has come within the arrival radius of the path's end (along the path).
    """

    def __init__(self, path_m: Sequence[tuple[float, float]], params: HandParams | None = None):
        points = np.asarray(path_m, dtype=float)
        if points.ndim != 2 or points.shape[1] != 2 or len(points) < 2:
            raise ValueError("a path needs at least two (x, y) points")
        self.params = params or HandParams()
        self._a = points[:-1]
        seg = np.diff(points, axis=0)
        self._len = np.linalg.norm(seg, axis=1)
        if np.any(self._len <= 0.0):
            raise ValueError("path points must be distinct")
        self._dir = seg / self._len[:, None]
        self._start_s = np.concatenate([[0.0], np.cumsum(self._len)[:-1]])
        self.length_m = float(self._len.sum())
        self.blocks = 0
        self.block_times_s: list[float] = []
        self.done = False
        self.target_heading_rad: float | None = None
        self._since_s = -math.inf

    def locate(self, x_m: float, y_m: float) -> tuple[float, float, float]:
        """(s, d, phi): distance along the path, m; signed offset (+ left), m; direction, rad."""
        rel = np.array([x_m, y_m]) - self._a
        t = np.clip(np.einsum("ij,ij->i", rel, self._dir), 0.0, self._len)
        offset = rel - t[:, None] * self._dir
        k = int(np.argmin(np.einsum("ij,ij->i", offset, offset)))
        u = self._dir[k]
        d = float(u[0] * rel[k, 1] - u[1] * rel[k, 0])
        return float(self._start_s[k] + t[k]), d, math.atan2(u[1], u[0])

    def step(self, body: BodyState, brain: InsectBrain) -> None:
        """Watch the insect for one control period; block it if it strays or heads away."""
        p = self.params
        s, d, phi = self.locate(body.x_m, body.y_m)
        if s >= self.length_m - p.arrival_radius_m:
            self.done = True
        if self.target_heading_rad is not None:
            settled = abs(_wrap(body.yaw_rad - self.target_heading_rad)) <= math.radians(
                p.settle_tolerance_deg)
            if not settled and body.t_s - self._since_s < p.max_wait_s:
                return
            self.target_heading_rad = None
        behaviour = brain.behaviour
        if not isinstance(behaviour, NaturalWalk):
            raise TypeError("the guiding hand needs a naturally walking insect "
                            "(behaviour 'natural')")
        if brain.responding or body.forward_speed_mps <= p.moving_speed_mps:
            return
        off = _wrap(body.yaw_rad - phi)
        w = p.corridor_half_width_m
        straying = abs(d) > w and math.copysign(1.0, d) * math.sin(off) > 0.0
        if not (straying or abs(off) > math.radians(p.away_heading_deg)):
            return
        target = phi - math.copysign(min(abs(d) / w, 1.0), d) * math.radians(p.return_angle_deg)
        behaviour.blocked(_wrap(target - body.yaw_rad))
        self.target_heading_rad = target
        self._since_s = body.t_s
        self.blocks += 1
        self.block_times_s.append(body.t_s)
