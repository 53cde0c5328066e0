"""Measure the gait tables of ``cyborgsim.body.locomotion`` on the physics.

``python -m cyborgsim.studies.gait_tables`` walks the insect from standing at each table
frequency, straight at stride amplitude 1 (forward speed per Hz) and turning in place at
amplitudes -0.5 / +0.5 (yaw rate per Hz per unit amplitude difference), and prints both tables
(m/s per Hz and deg/s per Hz) to paste into locomotion.py. Each walk lasts ``WALK_S`` and is
measured over its last ``MEASURE_S``, after the start ramp and the input lag.
"""

from __future__ import annotations

import math

from cyborgsim.body.cpg import CpgInput
from cyborgsim.body.locomotion import GAIT_TABLE_FREQUENCY_HZ
from cyborgsim.worlds.arenas import InsectArena
from cyborgsim.worlds.physics import InsectPlacement, PhysicsWorld

WALK_S = 4.0
MEASURE_S = 2.0


def measure(frequency_hz: float, left: float, right: float) -> tuple[float, float]:
    """(mean forward speed m/s, mean yaw rate rad/s) over the last MEASURE_S of a walk."""
    world = PhysicsWorld(InsectArena(size_m=(4.0, 4.0)), [InsectPlacement(x_m=-1.5)])
    n = round(WALK_S / world.control_timestep_s)
    start = n - round(MEASURE_S / world.control_timestep_s)
    cmd = CpgInput(frequency_hz, left, right)
    turned, yaw = 0.0, 0.0
    for k in range(n):
        world.step([cmd])
        previous, yaw = yaw, world.body_state(0).yaw_rad
        if k == start:
            x0, y0, _ = world.position_m()
        elif k > start:  # unwrapped: a fast turn passes +-180 deg within the window
            turned += (yaw - previous + math.pi) % (2 * math.pi) - math.pi
    x1, y1, _ = world.position_m()
    return math.hypot(x1 - x0, y1 - y0) / MEASURE_S, turned / MEASURE_S


def main() -> None:
    speed, yaw = [], []
    for f in GAIT_TABLE_FREQUENCY_HZ:
        v, _ = measure(float(f), 1.0, 1.0)
        _, w = measure(float(f), -0.5, 0.5)
        speed.append(round(float(100 * v / f), 3))
        yaw.append(round(float(math.degrees(w) / f), 2))
        print(f"{f:5.1f} Hz: {100 * v:6.2f} cm/s straight, {math.degrees(w):7.2f} deg/s in place",
              flush=True)
    print(f"K_SPEED_MPS_PER_HZ = 0.01 * np.array({speed})")
    print(f"K_YAW_RADPS_PER_HZ = np.radians({yaw})")


if __name__ == "__main__":
    main()
