"""Placement checks for a scenario: every insect, box, waypoint and thermal object where it can be.

The insect's footprint is measured on the compiled model
(``cyborgsim.worlds.physics.insect_footprint``:
every geom, legs included, in the home posture) and turned by the insect's yaw, so the checks
follow the model when it changes. A failed check raises ``ScenarioError`` naming the file, the
key and what is allowed, in one line.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from cyborgsim.constants import CONTROL_TIMESTEP_S
from cyborgsim.scenario.spec import Scenario, WaypointsSpec
from cyborgsim.schema import ScenarioError
from cyborgsim.worlds.arenas import Ramp
from cyborgsim.worlds.physics import Footprint, insect_footprint
from cyborgsim.worlds.thermal.objects import Box, ThermalObject, box_overlap_m

# Gap kept between an insect's footprint and a wall or box at the start (m). Two millimetres,
# about a foot's diameter (2.4 mm): the insect starts clear, not in contact, and a footprint
# that only touches a wall is refused.
CLEARANCE_M = 0.002


def _cm(footprint: Footprint) -> str:
    return (f"{100 * (footprint.x_max_m - footprint.x_min_m):.1f} x "
            f"{100 * (footprint.y_max_m - footprint.y_min_m):.1f} cm")


def _ground_m(ramp: Ramp | None, x_m: float, y_m: float) -> float:
    if ramp is None or abs(y_m - ramp.y_center_m) > ramp.width_m / 2:
        return 0.0
    run = x_m - ramp.x_start_m
    theta = math.radians(ramp.incline_deg)
    return run * math.tan(theta) if 0.0 <= run <= ramp.length_m * math.cos(theta) else 0.0


def insect_boxes(scenario: Scenario) -> list[Box]:
    """Each insect's footprint box in the world at its placement (m)."""
    footprint = insect_footprint()
    ramp = scenario.arena.ramp
    return [footprint.box_at(p.x_m, p.y_m, p.yaw_deg, _ground_m(ramp, p.x_m, p.y_m))
            for p in scenario.placements()]


def check_placements(path: Path, scenario: Scenario) -> None:
    """Duration, arena size, boxes, waypoints and insects (against the arena, its walls,
    boxes, the ramp and each other); raise ScenarioError on the first problem."""
    if scenario.duration_s < CONTROL_TIMESTEP_S:
        raise ScenarioError(f"{path}: key 'duration_s' = {scenario.duration_s!r} is shorter than "
                            f"one control step; allowed: >= {CONTROL_TIMESTEP_S} s")
    footprint = insect_footprint()
    arena = scenario.arena
    sx, sy = arena.size_m
    half = (sx / 2, sy / 2)
    need = footprint.length_m + 2 * CLEARANCE_M
    if min(sx, sy) < need:
        raise ScenarioError(f"{path}: key 'arena.size_m' = {list(arena.size_m)!r} is smaller than "
                            f"the insect (footprint {_cm(footprint)}, {100 * need:.1f} cm to "
                            f"turn around); allowed: both sides >= {need:.3f} m")
    for k, b in enumerate(arena.boxes):
        box = Box((b.x_m, b.y_m, b.height_m / 2), (b.length_m / 2, b.width_m / 2, b.height_m / 2),
                  math.radians(b.yaw_deg))
        corners = box.corners_xy()
        if np.any(np.abs(corners) > np.asarray(half) + 1e-9):
            raise ScenarioError(f"{path}: key 'arena.boxes[{k}]' reaches outside the arena; "
                                f"allowed: the whole box within |x| <= {half[0]}, "
                                f"|y| <= {half[1]} m")
    for i, insect in enumerate(scenario.insects):
        points = insect.controller.waypoints_m if isinstance(insect.controller, WaypointsSpec) \
            else ()
        for k, (x, y) in enumerate(points):
            if abs(x) >= half[0] or abs(y) >= half[1]:
                raise ScenarioError(f"{path}: key 'insects[{i}].controller.waypoints_m[{k}]' = "
                                    f"[{x}, {y}] is outside the arena; allowed: |x| < {half[0]}, "
                                    f"|y| < {half[1]} m")
    ramp = arena.ramp
    boxes = insect_boxes(scenario)
    inner = (half[0] - CLEARANCE_M, half[1] - CLEARANCE_M)
    for i, (p, box) in enumerate(zip(scenario.placements(), boxes, strict=True)):
        key = f"{path}: key 'insects[{i}].x_m/y_m' = ({p.x_m}, {p.y_m})"
        corners = box.corners_xy()
        reach = np.abs(corners).max(axis=0)
        if reach[0] > inner[0] or reach[1] > inner[1]:
            raise ScenarioError(f"{key}: the insect's footprint ({_cm(footprint)} at yaw "
                                f"{p.yaw_deg} deg) touches or crosses a wall; allowed: "
                                f"the footprint within |x| <= {inner[0]:.3f}, |y| <= "
                                f"{inner[1]:.3f} m ({1000 * CLEARANCE_M:.0f} mm from the walls)")
        for k, b in enumerate(arena.boxes):
            obstacle = Box((b.x_m, b.y_m, b.height_m / 2),
                           (b.length_m / 2 + CLEARANCE_M, b.width_m / 2 + CLEARANCE_M,
                            b.height_m / 2), math.radians(b.yaw_deg))
            if box_overlap_m(box, obstacle) > 0:
                raise ScenarioError(f"{key}: the insect's footprint ({_cm(footprint)}) overlaps "
                                    f"arena.boxes[{k}]; allowed: at least "
                                    f"{1000 * CLEARANCE_M:.0f} mm clear of every box")
        if ramp is not None:
            _check_ramp(key, corners, ramp)
        for j in range(i):
            if box_overlap_m(box, boxes[j]) > 0:
                raise ScenarioError(f"{key}: the insect's footprint ({_cm(footprint)}) overlaps "
                                    f"that of insects[{j}]; allowed: footprints apart")


def _check_ramp(key: str, corners: np.ndarray, ramp: Ramp) -> None:
    """An insect stands fully off the ramp or on its slope (it may cross the ramp's foot,
    where slope and floor meet), never across its sides or its raised top end."""
    theta = math.radians(ramp.incline_deg)
    x_top = ramp.x_start_m + ramp.length_m * math.cos(theta) + ramp.thickness_m * math.sin(theta)
    y_lo, y_hi = ramp.y_center_m - ramp.width_m / 2, ramp.y_center_m + ramp.width_m / 2
    xs, ys = corners[:, 0], corners[:, 1]
    apart = xs.max() <= ramp.x_start_m or xs.min() >= x_top or ys.max() <= y_lo or \
        ys.min() >= y_hi
    on_slope = ys.min() >= y_lo and ys.max() <= y_hi and xs.max() <= x_top
    if not (apart or on_slope):
        raise ScenarioError(f"{key}: the insect's footprint straddles a side or the top end of "
                            f"the ramp; allowed: fully on the slope (y in [{y_lo:.3f}, "
                            f"{y_hi:.3f}], x <= {x_top:.3f} m) or fully off the ramp")


def check_thermal_clearance(path: Path, scenario: Scenario,
                            objects: list[ThermalObject]) -> None:
    """No insect starts inside or under a solid thermal object (its bounding box)."""
    placements = scenario.placements()
    for i, box in enumerate(insect_boxes(scenario)):
        for k, obj in enumerate(objects):
            if obj.solid and box_overlap_m(box, obj.bounds) > 0:
                raise ScenarioError(
                    f"{path}: key 'insects[{i}].x_m/y_m' = ({placements[i].x_m}, "
                    f"{placements[i].y_m}): the insect's footprint overlaps the solid "
                    f"thermal object objects[{k}] ({obj.name!r}, {obj.kind}); allowed: clear "
                    f"of every solid object's bounding box")
