"""Timing of the thermal camera and the blob detector on an indoor reference scene.

The reference scene is the SPEC's indoor region (4.8 m x 6.6 m, ambient 25 C, walls 2.5 m
high) with a seated person, an oven, a laptop on a box, a ceiling lamp, an air-conditioning
unit and a warm-air patch, and one insect whose backpack camera looks at them, so the ray
count and the geom count (insect geoms included, excluded by group) are those of a real run.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import mujoco
import numpy as np
from dm_control import mjcf

from controllers.blob import detect_blob
from cyborgsim.body.entity import Cockroach
from cyborgsim.sensors.camera_rig import add_camera_rig
from cyborgsim.sensors.thermal_camera import ThermalCamera, ThermalCameraConfig
from cyborgsim.worlds.thermal.objects import add_thermal_object
from cyborgsim.worlds.thermal.scene import ThermalScene

ROOM_SIZE_M = (4.8, 6.6)
ROOM_HEIGHT_M = 2.5
INSECT_CAMERA = "cockroach/thermal_camera"


@dataclass(frozen=True)
class ReferenceScene:
    """A compiled reference scene: model, data at t = 0, thermal registry, camera name."""

    model: mujoco.MjModel
    data: mujoco.MjData
    scene: ThermalScene
    camera: str


def reference_scene(ambient_c: float = 25.0, with_insect: bool = True) -> ReferenceScene:
    """Build the indoor reference scene; the insect (or, without it, a camera at the same
    height) sits at (-1.8, -2.8) m facing the objects (yaw 60 deg)."""
    root = mjcf.RootElement(model="thermal_reference")
    half_x, half_y = ROOM_SIZE_M[0] / 2.0, ROOM_SIZE_M[1] / 2.0
    root.worldbody.add("geom", name="floor", type="plane", size=[half_x, half_y, 0.01],
                       contype=1, conaffinity=2)
    for name, pos, size in (
        ("wall_px", (half_x + 0.05, 0, 1.25), (0.05, half_y + 0.1, 1.25)),
        ("wall_nx", (-half_x - 0.05, 0, 1.25), (0.05, half_y + 0.1, 1.25)),
        ("wall_py", (0, half_y + 0.05, 1.25), (half_x, 0.05, 1.25)),
        ("wall_ny", (0, -half_y - 0.05, 1.25), (half_x, 0.05, 1.25)),
    ):
        root.worldbody.add("geom", name=name, type="box", pos=pos, size=size,
                           contype=1, conaffinity=2)
    scene = ThermalScene(ambient_c)
    for geom in ("floor", "wall_px", "wall_nx", "wall_py", "wall_ny"):
        scene.set_surface(geom, material="concrete" if geom == "floor" else "painted_wall")
    scene.add(add_thermal_object(root, "person_seated", "person", (0.6, 1.2, 0.0),
                                 yaw_rad=-2.2))
    scene.add(add_thermal_object(root, "oven", "oven", (1.6, -0.4, 0.0), yaw_rad=math.pi))
    scene.add(add_thermal_object(root, "box", "table", (-0.8, 0.8, 0.0),
                                 size_m=(0.6, 0.8, 0.72), material="wood"))
    scene.add(add_thermal_object(root, "laptop", "laptop", (-0.8, 0.8, 0.72), yaw_rad=-1.0))
    scene.add(add_thermal_object(root, "ceiling_lamp", "lamp", (0.0, 0.5, ROOM_HEIGHT_M)))
    scene.add(add_thermal_object(root, "ac_unit", "ac", (2.0, 2.5, 0.0), yaw_rad=math.pi))
    scene.add(add_thermal_object(root, "warm_air_patch", "air", (-0.2, -1.2, 0.4),
                                 period_s=8.0))
    start, yaw = (-1.8, -2.8), math.radians(60.0)
    if with_insect:
        insect = Cockroach()
        frame = root.attach(insect.mjcf_model)
        frame.pos = (start[0], start[1], insect.home_height_m)
        frame.quat = (math.cos(yaw / 2.0), 0.0, 0.0, math.sin(yaw / 2.0))
        frame.add("freejoint")
        camera = INSECT_CAMERA
    else:
        add_camera_rig(root, "rig", (start[0], start[1], 0.02), yaw)
        camera = "rig_camera"
    model = mjcf.Physics.from_mjcf_model(root).model.ptr
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return ReferenceScene(model, data, scene, camera)


def _median_ms(fn, repeats: int) -> float:
    fn()  # warm-up (binding, caches)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times) * 1e3)


def bench_thermal(repeats: int = 50, seed: int = 0) -> dict:
    """Median wall times (ms) of a supersampled frame per backend (and which one 'auto'
    picks) and of one blob detection, plus the backends' agreement (% of pixels within
    0.5 C, noise off) on the reference scene. ``render_frame_ms`` and the agreement are None
    where no EGL context can be created."""
    ref = reference_scene()
    cfg = ThermalCameraConfig()
    t_s = 3.0  # the warm-air patch is fully up
    rng = np.random.default_rng(seed)
    ray = ThermalCamera(ref.scene, ref.camera, cfg, backend="raycast", rng=rng)
    result: dict = {
        "raycast_frame_ms": _median_ms(lambda: ray.capture(ref.model, ref.data, t_s), repeats),
        "n_rays": ray.grid.side**2,
        "n_geoms": int(ref.model.ngeom),
    }
    frame = ray.capture(ref.model, ref.data, t_s)
    result["blob_detect_ms"] = _median_ms(lambda: detect_blob(frame), repeats * 4)
    auto = ThermalCamera(ref.scene, ref.camera, cfg, backend="auto", rng=rng)
    auto.capture(ref.model, ref.data, t_s)
    result["auto_backend"] = auto.backend_name
    auto.close()
    render = ThermalCamera(ref.scene, ref.camera, cfg, backend="render", rng=rng)
    try:
        render.capture(ref.model, ref.data, t_s)
    except Exception:  # no EGL device/driver here
        result["render_frame_ms"] = None
        result["backend_agreement_pct"] = None
        return result
    result["render_frame_ms"] = _median_ms(
        lambda: render.capture(ref.model, ref.data, t_s), max(5, repeats // 5)
    )
    render.close()
    quiet = ThermalCameraConfig(noise=False)
    a = ThermalCamera(ref.scene, ref.camera, quiet, backend="raycast")
    b = ThermalCamera(ref.scene, ref.camera, quiet, backend="render")
    diff = np.abs(a.capture(ref.model, ref.data, t_s) - b.capture(ref.model, ref.data, t_s))
    result["backend_agreement_pct"] = float(100.0 * np.mean(diff <= 0.5))
    b.close()
    return result
