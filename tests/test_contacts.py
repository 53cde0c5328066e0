"""Contacts: insects collide with each other, never with themselves."""

from __future__ import annotations

import itertools

import mujoco
import numpy as np

from cyborgsim.body.cpg import CpgInput
from cyborgsim.worlds.arenas import InsectArena
from cyborgsim.worlds.physics import InsectPlacement, PhysicsWorld, insect_footprint


def _can_collide(m: mujoco.MjModel, a: int, b: int) -> bool:
    return bool(m.geom_contype[a] & m.geom_conaffinity[b]
                or m.geom_contype[b] & m.geom_conaffinity[a])


def test_an_insect_never_collides_with_itself_but_with_another() -> None:
    world = PhysicsWorld(InsectArena(size_m=(1.0, 1.0)),
                         [InsectPlacement("a", -0.2), InsectPlacement("b", 0.2)])
    m = world.model
    excluded = {tuple(sorted(divmod(int(s), 1 << 16))) for s in m.exclude_signature}
    roots = {h.root_body_id: [] for h in world.handles}
    for g in range(m.ngeom):
        root = m.body_rootid[m.geom_bodyid[g]]
        for r in roots:
            if m.body_rootid[r] == root and (m.geom_contype[g] or m.geom_conaffinity[g]):
                roots[r].append(g)
    a, b = roots.values()
    for g1, g2 in itertools.combinations(a, 2):
        b1, b2 = int(m.geom_bodyid[g1]), int(m.geom_bodyid[g2])
        if b1 == b2 or not _can_collide(m, g1, g2):
            continue
        parent_child = m.body_parentid[b1] == b2 or m.body_parentid[b2] == b1
        assert parent_child or tuple(sorted((b1, b2))) in excluded, (g1, g2)
    assert all(_can_collide(m, g1, g2) for g1 in a for g2 in b)


def test_two_insects_walking_head_on_do_not_pass_through_each_other() -> None:
    world = PhysicsWorld(InsectArena(size_m=(1.0, 1.0)),
                         [InsectPlacement("a", -0.1, 0.0, 0.0), InsectPlacement("b", 0.1, 0.0,
                                                                                180.0)])
    closest = np.inf
    for _ in range(300):  # 3 s at 6 steps/s: about 7 cm/s each, they meet after ~1.3 s
        world.step([CpgInput(6.0)] * 2)
        closest = min(closest, float(np.linalg.norm(world.position_m(0)[:2]
                                                    - world.position_m(1)[:2])))
    assert np.all(np.isfinite(world.data.qpos))
    # Head to head the thoraces stay about two head lengths apart (2 x 1.9 cm); passing
    # through each other would bring them to ~0.
    assert closest > 0.015, closest


def test_footprint_is_measured_on_the_model() -> None:
    f = insect_footprint()
    assert -0.05 < f.x_min_m < -0.04 and 0.015 < f.x_max_m < 0.03  # abdomen tip, head, legs
    assert 0.02 < f.y_max_m < 0.03 and -0.03 < f.y_min_m < -0.02  # leg spread
    assert 0.015 < f.height_m < 0.03
    box = f.box_at(0.1, 0.0, 90.0)
    corners = box.corners_xy()
    assert abs(np.ptp(corners[:, 1]) - (f.x_max_m - f.x_min_m)) < 1e-12  # turned by 90 deg


def _highest_thorax_walking_into_a_corner_m(wall_friction: float) -> float:
    world = PhysicsWorld(InsectArena(size_m=(0.3, 0.3), wall_friction=wall_friction),
                         [InsectPlacement(x_m=0.08, y_m=0.08, yaw_deg=45.0)])
    highest = 0.0
    for _ in range(1000):  # 10 s at 4 steps/s, straight into the corner at (0.15, 0.15)
        world.step([CpgInput(4.0)])
        highest = max(highest, float(world.position_m(0)[2]))
    return highest


def test_arena_walls_are_too_slippery_to_climb() -> None:
    # Pushed into a corner the insect pitches up against the walls; with the coated arena's
    # slippery walls it slides back (thorax ~13 mm up when walking), with grippy ones it climbs.
    assert _highest_thorax_walking_into_a_corner_m(0.1) < 0.018
    assert _highest_thorax_walking_into_a_corner_m(1.0) > 0.02
