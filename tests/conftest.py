"""Shared fixtures: short physics rollouts used by several tests; every test leaves the signal
handlers as it found them."""

from __future__ import annotations

import signal
from collections.abc import Iterator

import numpy as np
import pytest

from cyborgsim.body.cpg import CpgInput
from cyborgsim.runs import interrupts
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


@pytest.fixture(autouse=True)
def _own_signal_handlers() -> Iterator[None]:
    """``cli.main`` installs the CLI's SIGINT/SIGTERM/SIGALRM handlers and notes the signals it
    gets: put pytest's back after each test and forget them, so no test sees another's."""
    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGALRM)}
    yield
    signal.setitimer(signal.ITIMER_REAL, 0)
    interrupts._retry.clear()
    interrupts._received.clear()
    for s, handler in saved.items():
        signal.signal(s, handler)
