"""What the thermal camera sees on its own: :func:`run_thermal_walk` builds a short camera path
(no insect: a camera rig 20 mm above the floor) past a seated person, an oven and a ceiling
lamp and renders it (``cyborgsim.analysis.thermal_mosaic``), so the camera can be seen and
tested alone.
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
from dm_control import mjcf

from cyborgsim.analysis.thermal_mosaic import render_thermal_mosaic
from cyborgsim.sensors.camera_rig import add_camera_rig, set_rig_pose
from cyborgsim.sensors.thermal_camera import ThermalCamera, ThermalCameraConfig
from cyborgsim.worlds.thermal.objects import add_thermal_object
from cyborgsim.worlds.thermal.scene import ThermalScene


def run_thermal_walk(
    out_dir: Path,
    n_frames: int = 12,
    seed: int = 0,
    *,
    backend: str = "auto",
    speed_mps: float = 0.35,
    ambient_c: float = 25.0,
) -> dict:
    """Walk a camera rig 20 mm above the floor along +x at ``speed_mps`` past a seated person,
    an oven and a ceiling lamp, one frame per second (1 Hz); write the mosaic, the MP4 and
    ``frames.npz`` (frames_c, times_s) to ``out_dir``. Returns paths, frames and times."""
    root = mjcf.RootElement(model="thermal_walk")
    root.worldbody.add("geom", name="floor", type="plane", size=[0, 0, 0.01],
                       contype=1, conaffinity=2)
    scene = ThermalScene(ambient_c)
    scene.set_surface("floor", material="concrete")
    scene.add(add_thermal_object(root, "person_seated", "person", (1.0, 0.9, 0.0),
                                 yaw_rad=-math.pi / 2))
    scene.add(add_thermal_object(root, "oven", "oven", (2.0, -0.7, 0.0), yaw_rad=math.pi / 2))
    scene.add(add_thermal_object(root, "ceiling_lamp", "lamp", (3.5, 0.0, 2.5)))
    add_camera_rig(root, "rig", (-2.0, 0.0, 0.02))
    model = mjcf.Physics.from_mjcf_model(root).model.ptr
    data = mujoco.MjData(model)
    camera = ThermalCamera(scene, "rig_camera", ThermalCameraConfig(), backend=backend,
                           rng=np.random.default_rng(seed), camera_seed=seed)
    frames, times = [], []
    for k in range(n_frames):
        t = k * camera.config.period_s
        set_rig_pose(model, data, "rig", (-2.0 + speed_mps * t, 0.0, 0.02), 0.0)
        frames.append(camera.capture(model, data, t))
        times.append(t)
    out_dir = Path(out_dir)
    paths = render_thermal_mosaic(frames, times, out_dir)
    np.savez_compressed(out_dir / "frames.npz", frames_c=np.stack(frames), times_s=times)
    result = {**paths, "frames_npz": out_dir / "frames.npz", "frames": frames, "times_s": times,
              "backend": camera.backend_name}
    camera.close()
    return result
