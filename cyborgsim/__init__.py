"""cyborgsim: MuJoCo simulator of cyborg Madagascar hissing cockroaches (the world side).

Subpackages, bottom to top; each imports only those before it (``tests/test_architecture.py``):
``constants`` and ``schema`` (names, units, the declarative checks), ``body`` (the insect),
``worlds`` (physics, kinematic, arenas, thermal world, the experimenter), ``sensors`` (IMU,
thermal camera), ``scenario`` (TOML files), ``analysis`` (shared signal and plot code), ``runs``
(the simulation and the backpacks it carries), ``training``, ``studies``, ``bench``, and the
CLI (``cli``). ``controllers`` (the backpack) stands beside them and imports none of them.
"""

import os

# Off-screen rendering goes through EGL unless the user chose another backend; code that needs
# OpenGL always has a GL-free path (see cyborgsim.sensors.thermal_camera).
os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
