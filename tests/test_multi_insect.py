"""Many insects in one world: the physics' memory sized for them, no MuJoCo warning in a dense
crowd; the kinematic world's insects never interpenetrate."""

from __future__ import annotations

import numpy as np

from cyborgsim.body.cpg import CpgInput
from cyborgsim.worlds.arenas import InsectArena
from cyborgsim.worlds.physics import (
    MEMORY_BASE_BYTES,
    InsectPlacement,
    PhysicsWorld,
    crowd_placements,
    memory_bytes,
)


def test_twenty_colliding_insects_raise_no_mujoco_warning():
    world = PhysicsWorld(InsectArena(size_m=(3.0, 3.0)), crowd_placements(20, 0.06))
    assert world.model.narena == memory_bytes(20, 5)  # floor and four walls
    world.settle(0.2)
    rng = np.random.default_rng(0)
    cmds = [CpgInput(rng.uniform(3.0, 9.0), rng.uniform(0.5, 1.5), rng.uniform(0.5, 1.5))
            for _ in range(20)]
    root = world.model.body_rootid[world.model.geom_bodyid]  # each geom's insect (0: world)
    between = 0
    for _ in range(200):  # 2 s
        world.step(cmds)
        contact = world.data.contact
        a, b = root[contact.geom1], root[contact.geom2]
        between += int(np.sum((a != b) & (a != 0) & (b != 0)))
    assert between > 100  # they did collide (1549 insect-insect contacts at the periods' ends)
    assert world.mujoco_warnings()["total"] == 0
    assert world.data.maxuse_arena + world.data.maxuse_stack < world.model.narena / 10


def test_one_insect_keeps_mujocos_default_memory():
    world = PhysicsWorld(InsectArena(size_m=(3.0, 3.0)), [InsectPlacement()])
    assert world.model.narena == MEMORY_BASE_BYTES


def _kinematic_crowd(n: int, size_m: float, collide: bool, behaviour: str = "natural"):
    from cyborgsim.body.profiles import cohort
    from cyborgsim.worlds.kinematic import KinematicArena, KinematicParams, KinematicWorld

    world = KinematicWorld(KinematicArena((size_m, size_m)), KinematicParams(collide=collide))
    profiles = cohort(4)
    for (x, y, yaw), i in zip(_grid(n, 0.06), range(n), strict=True):
        world.add_insect(profiles[i % 4], x, y, yaw, seed=i, behaviour=behaviour)
    return world


def _grid(n: int, spacing: float):
    rng = np.random.default_rng(0)
    return [(p.x_m, p.y_m, float(rng.uniform(-np.pi, np.pi)))
            for p in crowd_placements(n, spacing)]


def _min_distance(world) -> float:
    xy = np.array([(ins.x, ins.y) for ins in world.insects])
    d = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
    return float(d[np.triu_indices(len(xy), 1)].min())


def test_kinematic_insects_never_interpenetrate():
    world = _kinematic_crowd(20, 1.0, collide=True)
    contact = 2 * world.params.clearance_m
    for k in range(1, 121):  # 60 s, checked every 0.5 s
        world.run(0.5 * k)
        assert _min_distance(world) >= contact - 1e-6
        assert all(world.arena.contains(ins.x, ins.y, world.params.clearance_m - 1e-9)
                   for ins in world.insects)
    assert world.insect_contacts > 0
    assert all(abs(ins.t - 60.0) < 1e-6 for ins in world.insects)
    without = _kinematic_crowd(20, 1.0, collide=False)
    without.run(60.0)
    assert _min_distance(without) < contact  # without the model they overlap


def test_kinematic_head_on_insects_stop_at_contact():
    from cyborgsim.body.profiles import cohort
    from cyborgsim.worlds.kinematic import KinematicArena, KinematicParams, KinematicWorld

    world = KinematicWorld(KinematicArena((2.0, 2.0)), KinematicParams(collide=True))
    a = world.add_insect(cohort(4)[0], -0.2, 0.0, 0.0, seed=0, behaviour="steady")
    b = world.add_insect(cohort(4)[1], 0.2, 0.0, np.pi, seed=1, behaviour="steady")
    world.run(10.0)
    assert a.x < b.x  # they did not pass through each other
    assert abs(b.x - a.x) >= 2 * world.params.clearance_m - 1e-6


def test_cast_rays_read_as_the_rangefinder_sensors():
    """Several insects: body_state casts the antennae and palp once per control period; the
    readings are the rangefinder sensors' to the bit (a world of the same insects compiled
    with its sensors, in the same state, near walls, a box and each other)."""
    import mujoco
    from dm_control import mjcf

    from cyborgsim.worlds.arenas import Box
    from cyborgsim.worlds.physics import attach_insects

    def arena():
        return InsectArena(size_m=(0.5, 0.5), boxes=(Box(0.2, 0.2, 0.05, 0.05, 0.005),))
    placements = crowd_placements(9, 0.07)
    world = PhysicsWorld(arena(), placements)
    assert world.handles[0].palp_adr is None and world.model.nsensor == 9 * 10
    reference = arena()
    insects = attach_insects(reference, placements)
    physics = mjcf.Physics.from_mjcf_model(reference.mjcf_model)
    m, d = physics.model.ptr, physics.data.ptr
    adr = [[int(physics.bind(s).adr) for s in (*ins.antenna_sensors, ins.palp_sensor)]
           for ins in insects]
    world.settle(0.2)
    rng = np.random.default_rng(0)
    cmds = [CpgInput(rng.uniform(3.0, 9.0), rng.uniform(0.5, 1.5), rng.uniform(0.5, 1.5))
            for _ in range(9)]
    hits = 0
    for _ in range(150):
        world.step(cmds)
        d.qpos[:], d.qvel[:], d.act[:] = world.data.qpos, world.data.qvel, world.data.act
        mujoco.mj_forward(m, d)
        mujoco.mj_kinematics(world.model, world.data)  # the same poses in both
        for i in range(9):
            want = tuple(float(d.sensordata[a]) for a in adr[i])
            assert world.rangefinders(i) == want
            hits += sum(0 <= v < 0.1 for v in want)
    assert hits > 500
