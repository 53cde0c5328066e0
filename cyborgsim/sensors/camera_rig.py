"""A free-standing thermal camera mount: a mocap body carrying a MuJoCo camera.

Used by the studies, the benchmark and the tests to look at thermal scenes without an insect.
The camera looks along the body's +x (image right = body -y, image up = body +z), like the
backpack's ``thermal_camera``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np
from dm_control import mjcf

CAMERA_XYAXES = (0.0, -1.0, 0.0, 0.0, 0.0, 1.0)  # camera x = body -y, camera y = body +z


def add_camera_rig(
    mjcf_root: mjcf.RootElement,
    name: str = "rig",
    pos_m: Sequence[float] = (0.0, 0.0, 0.02),
    yaw_rad: float = 0.0,
    fov_deg: float = 90.0,
) -> mjcf.Element:
    """Add mocap body ``name`` with camera ``{name}_camera`` (square, ``fov_deg``) at ``pos_m``
    (m) looking along world yaw ``yaw_rad``. Returns the camera element."""
    body = mjcf_root.worldbody.add(
        "body", name=name, mocap=True, pos=list(pos_m), quat=list(yaw_quat(yaw_rad))
    )
    return body.add("camera", name=f"{name}_camera", xyaxes=list(CAMERA_XYAXES), fovy=fov_deg)


def yaw_quat(yaw_rad: float) -> np.ndarray:
    """Quaternion (w, x, y, z) of a turn by ``yaw_rad`` about world z."""
    return np.array([math.cos(yaw_rad / 2.0), 0.0, 0.0, math.sin(yaw_rad / 2.0)])


def set_rig_pose(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    name: str,
    pos_m: Sequence[float],
    yaw_rad: float,
    pitch_rad: float = 0.0,
) -> None:
    """Move rig ``name`` to ``pos_m`` (m), heading ``yaw_rad``, nose-down ``pitch_rad``, and
    update the kinematics (``mj_forward``)."""
    body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
    if body_id < 0 or model.body_mocapid[body_id] < 0:
        raise ValueError(f"no camera rig (mocap body) named {name!r}")
    mocap = model.body_mocapid[body_id]
    quat = np.empty(4)
    pitch = np.array([math.cos(pitch_rad / 2.0), 0.0, math.sin(pitch_rad / 2.0), 0.0])
    mujoco.mju_mulQuat(quat, yaw_quat(yaw_rad), pitch)
    data.mocap_pos[mocap] = pos_m
    data.mocap_quat[mocap] = quat
    mujoco.mj_forward(model, data)
