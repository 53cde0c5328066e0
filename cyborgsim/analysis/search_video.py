"""The search run's overhead video (``search.mp4``): a MuJoCo offscreen render of the arena from
above (EGL), or where no OpenGL context can be made the same view drawn with OpenCV, with the
insect's trail coloured by phase and a side panel (time, phase, the latest thermal frame); one
video frame per ``VIDEO_PERIOD_S`` of simulated time, played at ``VIDEO_FPS``."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import mujoco
import numpy as np

from controllers.explorer import FOUND, PHASE1, PHASE2, PHASE3_CHECK
from cyborgsim.scenario.spec import Scenario

PHASE_BGR = {PHASE1: (180, 119, 31), PHASE2: (14, 127, 255), PHASE3_CHECK: (40, 39, 214),
             FOUND: (44, 160, 44)}
# One video frame per simulated second (the camera's 1 Hz), played at 8 frames per second: a
# software (EGL) render costs about 0.1 s of CPU per 480 px frame, twice the physics of that
# second.
VIDEO_PERIOD_S = 1.0
VIDEO_FPS = 8.0
PANEL_PX = 176  # the side panel: time, phase, the latest thermal frame


class VideoWriter:
    """The overhead video (module docstring): MuJoCo offscreen render where an OpenGL context
    can be made, else an OpenCV drawing of the same top view."""

    def __init__(self, path: Path, scenario: Scenario, width: int = 480):
        self.path, self.scenario = path, scenario
        sx, sy = scenario.arena.size_m
        self.width = width - width % 2
        self.height = round(self.width * sy / sx) // 2 * 2
        self.next_t_s = 0.0
        self.count = 0
        self.renderer_name: str | None = None
        self._renderer = None
        self._camera = None
        self._writer: cv2.VideoWriter | None = None
        self._trail: list[tuple[float, float, str]] = []

    def _start(self, model: mujoco.MjModel) -> None:
        try:
            model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
            model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
            self._renderer = mujoco.Renderer(model, self.height, self.width)
            cam = mujoco.MjvCamera()
            cam.type = mujoco.mjtCamera.mjCAMERA_FREE
            cam.lookat[:] = (0.0, 0.0, 0.0)
            cam.elevation, cam.azimuth = -90.0, 90.0
            # Orthographic: the free camera's fovy is then the view's height in m.
            sy = self.scenario.arena.size_m[1]
            cam.orthographic = 1
            model.vis.global_.fovy = 1.08 * sy
            cam.distance = 10.0
            self._camera = cam
            self.renderer_name = "mujoco"
        except Exception as err:  # no OpenGL context here: draw the view instead
            self._renderer = None
            self.renderer_name = f"opencv (no OpenGL: {type(err).__name__})"
        self._writer = cv2.VideoWriter(str(self.path), cv2.VideoWriter_fourcc(*"mp4v"),
                                       VIDEO_FPS, (self.width + PANEL_PX, self.height))

    def _to_px(self, x: float, y: float) -> tuple[int, int]:
        sx, sy = self.scenario.arena.size_m
        if self._renderer is not None:  # the render's scale: the arena height fills 1/1.08
            scale = self.height / (1.08 * sy)
        else:
            scale = min(self.width / sx, self.height / sy)
        return (round(self.width / 2 + x * scale), round(self.height / 2 - y * scale))

    def _drawn_view(self, pose: tuple[float, float, float]) -> np.ndarray:
        img = np.full((self.height, self.width, 3), 235, np.uint8)
        for b in self.scenario.arena.boxes:
            hx, hy = b.length_m / 2, b.width_m / 2
            c, s = math.cos(math.radians(b.yaw_deg)), math.sin(math.radians(b.yaw_deg))
            corners = [self._to_px(b.x_m + c * px - s * py, b.y_m + s * px + c * py)
                       for px, py in ((hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy))]
            cv2.fillPoly(img, [np.array(corners, np.int32)], (150, 150, 150))
        for o in self.scenario.thermal.objects:
            colour = (40, 40, 220) if o.kind.startswith("person") else (0, 140, 255)
            cv2.circle(img, self._to_px(o.x_m, o.y_m), 6, colour, -1)
        x, y, yaw = pose
        tip = self._to_px(x + 0.08 * math.cos(yaw), y + 0.08 * math.sin(yaw))
        cv2.arrowedLine(img, self._to_px(x, y), tip, (20, 20, 20), 2, tipLength=0.5)
        return img

    def add(self, model: mujoco.MjModel, data: mujoco.MjData, time_s: float,
            pose: tuple[float, float, float], phase: str, frame: np.ndarray | None) -> None:
        """One video frame at ``time_s`` (s): the view of the physics (``model``, ``data``), the
        insect's true ``pose`` (x, y m, yaw rad) and trail in its ``phase``, and the latest
        thermal ``frame`` (C; None before the first)."""
        if self._writer is None:
            self._start(model)
        x, y, _ = pose
        self._trail.append((x, y, phase))
        if self._renderer is not None:
            self._renderer.update_scene(data, camera=self._camera)
            img = cv2.cvtColor(self._renderer.render(), cv2.COLOR_RGB2BGR)
        else:
            img = self._drawn_view(pose)
        for (x0, y0, _), (x1, y1, phase) in zip(self._trail, self._trail[1:], strict=False):
            cv2.line(img, self._to_px(x0, y0), self._to_px(x1, y1), PHASE_BGR[phase], 2)
        cv2.circle(img, self._to_px(x, y), 12, PHASE_BGR[phase], 2)  # the insect
        panel = np.zeros((self.height, PANEL_PX, 3), np.uint8)  # beside the view: hides nothing
        cv2.putText(panel, f"t = {time_s:.1f} s", (8, 24), cv2.FONT_HERSHEY_SIMPLEX, 0.6,
                    (255, 255, 255), 1, cv2.LINE_AA)
        cv2.putText(panel, phase, (8, 52), cv2.FONT_HERSHEY_SIMPLEX, 0.8,
                    PHASE_BGR[phase], 2, cv2.LINE_AA)
        if frame is not None:
            lo, hi = float(frame.min()), float(frame.max())
            norm = np.uint8(255 * np.clip((frame - lo) / max(hi - lo, 1e-6), 0, 1))
            inset = cv2.resize(cv2.applyColorMap(norm, cv2.COLORMAP_INFERNO), (160, 160),
                               interpolation=cv2.INTER_NEAREST)
            panel[70:230, 8:168] = inset
            cv2.putText(panel, f"thermal {lo:.0f}-{hi:.0f} C", (8, 250),
                        cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
        self._writer.write(np.hstack([img, panel]))
        self.count += 1
        self.next_t_s += VIDEO_PERIOD_S

    def close(self) -> None:
        if self._writer is not None:
            self._writer.release()
        if self._renderer is not None:
            self._renderer.close()
