"""Shared fixtures: short physics rollouts used by several tests."""

from __future__ import annotations

import numpy as np

from cyborgsim.body.cpg import CpgInput
from cyborgsim.worlds.arenas import InsectArena
from cyborgsim.worlds.physics import InsectPlacement, PhysicsWorld


def walk(cmd: CpgInput, duration_s: float, arena_size_m: tuple[float, float] = (4.0, 4.0),
         x_m: float = -1.0, yaw_deg: float = 0.0) -> PhysicsWorld:
    """A fresh world with one insect that follows ``cmd`` for ``duration_s``.

    ``world.turned_rad`` holds the unwrapped heading change over the walk.
    """
    world = PhysicsWorld(InsectArena(size_m=arena_size_m), [InsectPlacement(x_m=x_m,
                                                                            yaw_deg=yaw_deg)])
    yaw = [world.yaw_rad()]
    for _ in range(round(duration_s / world.control_timestep_s)):
        world.step([cmd])
        yaw.append(world.yaw_rad())
    world.turned_rad = float(np.unwrap(yaw)[-1] - yaw[0])
    return world


def random_inputs(seed: int, n: int, hold: int = 20) -> list[CpgInput]:
    """Random CPG inputs over the whole range, each held for ``hold`` control steps."""
    rng = np.random.default_rng(seed)
    out: list[CpgInput] = []
    while len(out) < n:
        cmd = CpgInput(rng.uniform(0.0, 12.0), rng.uniform(-1.0, 2.0), rng.uniform(-1.0, 2.0),
                       rng.uniform(0.0, 2.0))
        out.extend([cmd] * hold)
    return out[:n]
