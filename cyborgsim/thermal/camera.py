"""The backpack's thermopile camera, modelled on the Heimann HTPA32x32d with the L2.1 lens.

Pipeline of one frame (SPEC sections 1 and 10):

1. Optics: a square rectilinear (pinhole) camera of 90 x 90 deg, 32 x 32 pixels, matching the
   pose of a named MuJoCo camera (``data.cam_xpos``/``cam_xmat``, fovy 90; MuJoCo cameras look
   along local -z, image right = local +x, image up = local +y). Row 0 is the top of the image,
   column 0 its left as seen looking forward through the camera; pixel u = column + 1 (1..32,
   left to right), v = row + 1 (1..32, top to bottom).
2. Radiometry: each pixel integrates band radiance (8-14 um) over its solid angle with
   ``supersample`` x ``supersample`` sub-pixels. A surface leaves eps * L(T) + (1 - eps) *
   L(T_reflected); a ray that hits nothing sees the background. Warm-air patches (geom group 5)
   are composited analytically in front of the surface behind them: along a ray through the
   patch ellipsoid with normalised impact parameter b (0 at the centre, 1 at the rim) the patch
   opacity is opacity(t) * (1 - b^2)^2, scaled by the share of the chord that lies in front of
   the surface; patches blend back to front in order of centre distance.
3. A small optical blur: Gaussian of ``blur_sigma_px`` on the radiance image (OpenCV,
   replicated border).
4. Sensor: a fixed-pattern offset per pixel (drawn once from ``camera_seed``) and temporal
   white noise, both added in radiance and expressed in kelvin at ``netd_reference_c``. The
   temporal sd is NETD * sqrt(frame_rate_hz / 1 Hz): NETD is quoted at 1 Hz and thermopile
   noise is white, so its sd grows with the square root of the bandwidth (= frame rate).
   Radiance converts back to temperature by the inverted Planck table and is clipped to the
   sensor range (-20 to 1000 C).

The frame shows the world at its capture instant: ``capture(model, data, t_s)`` reads the poses
in ``data`` as they are when it is called (call ``mj_forward``/``mj_step`` first).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import cv2
import mujoco
import numpy as np

from cyborgsim.schema import Field, ScenarioError, Section, validate
from cyborgsim.thermal.backends import BACKENDS, Backend, RayGrid, make_backend
from cyborgsim.thermal.radiometry import (
    apparent_radiance,
    radiance_slope,
    temperature_from_radiance,
)
from cyborgsim.thermal.scene import PatchState, ThermalScene

SENSOR_MIN_C = -20.0  # HTPA32x32d object range, Heimann datasheet (SPEC section 10)
SENSOR_MAX_C = 1000.0


# The largest camera the model allows (px a side). The modelled sensor has 32; the largest
# thermopile arrays made have about 120 x 84 px, and each frame traces (resolution_px *
# supersample)^2 rays, so 128 px (with supersample <= 8: 1 M rays, tens of MB) bounds both the
# physics being modelled and the memory a frame needs.
MAX_RESOLUTION_PX = 128
MAX_SUPERSAMPLE = 8

# Type and range of every field a scenario may set in [thermal.camera] (cross-field rules, such
# as sensor_min_c < sensor_max_c, are checked by ThermalCameraConfig itself).
CAMERA_SECTION = Section({
    "resolution_px": Field(int, 32, 3, MAX_RESOLUTION_PX),
    "fov_deg": Field(float, 90.0, 0.0, 179.0, exclusive_minimum=True),
    "supersample": Field(int, 4, 1, MAX_SUPERSAMPLE),
    "blur_sigma_px": Field(float, 0.5, 0.0, 10.0),
    "netd_k": Field(float, 0.145, 0.0, 10.0),
    "netd_reference_rate_hz": Field(float, 1.0, 0.0, 1000.0, exclusive_minimum=True),
    "netd_reference_c": Field(float, 25.0, -50.0, 200.0),
    "fixed_pattern_sd_k": Field(float, 0.15, 0.0, 10.0),
    "frame_rate_hz": Field(float, 1.0, 0.0, 60.0, exclusive_minimum=True),
    "noise": Field(bool, True),
    "sensor_min_c": Field(float, SENSOR_MIN_C, -273.15, 3000.0),
    "sensor_max_c": Field(float, SENSOR_MAX_C, -273.15, 3000.0),
    "visible_groups": Field("floats", [0.0, 3.0], 0.0, 5.0),  # whole numbers, checked below
    "near_clip_m": Field(float, 0.005, 0.0, 10.0, exclusive_minimum=True),
    "far_clip_m": Field(float, 200.0, 0.0, 10000.0, exclusive_minimum=True),
})


def validate_camera_table(where: str, values: dict, prefix: str = "") -> dict:
    """Type- and range-check the given [thermal.camera] keys (ScenarioError naming the key);
    return them converted (visible_groups as a tuple of ints)."""
    checked = validate(where, values, CAMERA_SECTION, prefix)
    out = {k: checked[k] for k in values}
    if "visible_groups" in out:
        groups = out["visible_groups"]
        if any(g != int(g) for g in groups):
            raise ScenarioError(f"{where}: key '{prefix}visible_groups' = "
                                f"{values['visible_groups']!r} must be whole numbers (geom "
                                f"groups 0-5)")
        out["visible_groups"] = tuple(int(g) for g in groups)
    return out


@dataclass(frozen=True)
class ThermalCameraConfig:
    """Parameters of the thermal camera (SI units; temperatures in C, NETD in K).

    netd_k: noise-equivalent temperature difference at 1 Hz, 140-150 mK in the datasheet.
    fixed_pattern_sd_k: sd of the per-pixel offset left after factory calibration. Open in
    the sources; 0.15 K, about one NETD, keeps it visible but below the temporal noise of a
    single 1 Hz frame.
    """

    resolution_px: int = 32
    fov_deg: float = 90.0
    supersample: int = 4
    blur_sigma_px: float = 0.5
    netd_k: float = 0.145
    netd_reference_rate_hz: float = 1.0
    netd_reference_c: float = 25.0
    fixed_pattern_sd_k: float = 0.15
    frame_rate_hz: float = 1.0
    noise: bool = True
    sensor_min_c: float = SENSOR_MIN_C
    sensor_max_c: float = SENSOR_MAX_C
    visible_groups: tuple[int, ...] = (0, 3)  # geom groups the camera sees
    near_clip_m: float = 0.005
    far_clip_m: float = 200.0

    def __post_init__(self) -> None:
        checks = [
            (3 <= self.resolution_px <= MAX_RESOLUTION_PX,
             f"resolution_px must be in [3, {MAX_RESOLUTION_PX}]"),
            (self.supersample <= MAX_SUPERSAMPLE, f"supersample must be <= {MAX_SUPERSAMPLE}"),
            (self.supersample >= 1, "supersample must be >= 1 (the SPEC asks for >= 4)"),
            (0.0 < self.fov_deg < 180.0, "fov_deg must be in (0, 180)"),
            (self.blur_sigma_px >= 0.0, "blur_sigma_px must be >= 0"),
            (self.netd_k >= 0.0 and self.fixed_pattern_sd_k >= 0.0, "noise sds must be >= 0"),
            (0.0 < self.frame_rate_hz <= 60.0, "frame_rate_hz must be in (0, 60] Hz "
             "(the HTPA32x32d runs at up to 60 Hz full frame)"),
            (self.netd_reference_rate_hz > 0.0, "netd_reference_rate_hz must be > 0"),
            (self.sensor_min_c < self.sensor_max_c, "sensor_min_c must be < sensor_max_c"),
            (0.0 < self.near_clip_m < self.far_clip_m, "need 0 < near_clip_m < far_clip_m"),
            (not set(self.visible_groups) & {1, 2, 5}, "visible_groups may not include 1 or 2 "
             "(the insects' geoms) or 5 (warm-air patches, composited separately)"),
        ]
        for ok, message in checks:
            if not ok:
                raise ValueError(f"thermal camera: {message}")

    @classmethod
    def from_mapping(cls, values: dict) -> ThermalCameraConfig:
        """Build from a scenario mapping; unknown keys raise ``ValueError`` naming the allowed."""
        try:
            return cls(**validate_camera_table("thermal camera", dict(values)))
        except ScenarioError as err:  # a plain ValueError: callers add the file and key
            raise ValueError(str(err)) from None

    @property
    def temporal_noise_sd_k(self) -> float:
        """Temporal noise sd (K) at the configured frame rate: NETD * sqrt(rate / 1 Hz)."""
        return self.netd_k * math.sqrt(self.frame_rate_hz / self.netd_reference_rate_hz)

    @property
    def period_s(self) -> float:
        """Time between frames (s)."""
        return 1.0 / self.frame_rate_hz


def resolve_camera_id(model: mujoco.MjModel, camera: int | str) -> int:
    """Camera id from an id, a full name, or a unique name suffix (``thermal_camera`` finds
    ``cockroach/thermal_camera``)."""
    if isinstance(camera, int | np.integer):
        if not 0 <= int(camera) < model.ncam:
            raise ValueError(f"camera id {camera} out of range 0..{model.ncam - 1}")
        return int(camera)
    cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    if cid >= 0:
        return cid
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, i) for i in range(model.ncam)]
    matches = [i for i, n in enumerate(names) if n.endswith("/" + camera)]
    if len(matches) == 1:
        return matches[0]
    if matches:
        raise ValueError(f"camera name {camera!r} is ambiguous: {[names[i] for i in matches]}")
    raise ValueError(f"no camera {camera!r} in the model; cameras: {names}")


def composite_patches(
    radiance: np.ndarray,
    depth: np.ndarray,
    patches: list[PatchState],
    data: mujoco.MjData,
    model: mujoco.MjModel,
    origin: np.ndarray,
    directions: np.ndarray,
    direction_norms: np.ndarray,
) -> np.ndarray:
    """Blend warm-air patches into sub-pixel ``radiance`` (see the module docstring).

    directions: world ray directions with unit axial component (ray parameter = depth) and
    their lengths. Only rays inside the cone around a patch's bounding sphere are evaluated.
    """
    order = sorted(patches, key=lambda p: -np.linalg.norm(data.geom_xpos[p.geom_id] - origin))
    out = radiance.copy()
    for p in order:
        centre = data.geom_xpos[p.geom_id]
        radii = model.geom_size[p.geom_id]
        to_centre = centre - origin
        dist = float(np.linalg.norm(to_centre))
        r_max = float(radii.max())
        if dist > r_max:
            cos_limit = math.sqrt(1.0 - (r_max / dist) ** 2)
            rays = np.flatnonzero(directions @ to_centre >= cos_limit * dist * direction_norms)
            if rays.size == 0:
                continue
        else:
            rays = np.arange(directions.shape[0])
        rot = data.geom_xmat[p.geom_id].reshape(3, 3)
        to_local = rot / radii[None, :]  # row vectors: v @ to_local = (R^T v) / radii
        o = -to_centre @ to_local
        d = directions[rays] @ to_local
        a = np.einsum("ij,ij->i", d, d)
        b = d @ o
        disc = b * b - a * (o @ o - 1.0)  # quarter discriminant
        hit = disc > 0.0
        root = np.sqrt(np.where(hit, disc, 0.0))
        t0, t1 = (-b - root) / a, (-b + root) / a
        span = np.where(hit, t1 - t0, 1.0)
        front = np.clip((np.minimum(t1, depth[rays]) - np.maximum(t0, 0.0)) / span, 0.0, 1.0)
        closeness = np.where(hit, disc / a, 0.0)  # 1 - b^2, b = closest approach in radii
        alpha = p.opacity * closeness**2 * front
        out[rays] = alpha * p.radiance + (1.0 - alpha) * out[rays]
    return out


class ThermalCamera:
    """A thermal camera bound to a named MuJoCo camera; see the module docstring.

    scene: the world's thermal registry; camera: a camera id or (suffix of a) name; backend:
    'auto', 'raycast' or 'render'; rng: source of temporal noise (reproducible when seeded);
    camera_seed: seeds this camera's fixed-pattern offsets.
    """

    def __init__(
        self,
        scene: ThermalScene,
        camera: int | str = "thermal_camera",
        config: ThermalCameraConfig | None = None,
        *,
        backend: str = "auto",
        rng: np.random.Generator | None = None,
        camera_seed: int = 0,
    ) -> None:
        if backend not in BACKENDS:
            raise ValueError(f"unknown thermal backend {backend!r}; choose one of {BACKENDS}")
        self.scene = scene
        self.camera = camera
        self.config = config or ThermalCameraConfig()
        self.backend_request = backend
        self.rng = rng if rng is not None else np.random.default_rng(camera_seed)
        cfg = self.config
        self.grid = RayGrid(cfg.resolution_px, cfg.supersample, cfg.fov_deg)
        slope = radiance_slope(cfg.netd_reference_c)
        self._noise_sd_radiance = cfg.temporal_noise_sd_k * slope
        fpn_rng = np.random.default_rng(np.random.SeedSequence(camera_seed, spawn_key=(7,)))
        shape = (cfg.resolution_px, cfg.resolution_px)
        self.fixed_pattern_k = fpn_rng.normal(0.0, cfg.fixed_pattern_sd_k, shape)
        self._fixed_pattern_radiance = self.fixed_pattern_k * slope
        self._model: mujoco.MjModel | None = None
        self._backend: Backend | None = None
        self.cam_id = -1
        self.last_capture_t_s: float | None = None

    # ----------------------------------------------------------------- binding
    def _bind(self, model: mujoco.MjModel) -> Backend:
        if self._model is model and self._backend is not None:
            return self._backend
        self.close()
        cam_id = resolve_camera_id(model, self.camera)
        fovy = float(model.cam_fovy[cam_id])
        if abs(fovy - self.config.fov_deg) > 1e-6:
            raise ValueError(
                f"camera {self.camera!r} has fovy {fovy:g} deg in the model but the thermal "
                f"camera is configured for {self.config.fov_deg:g} deg; make them equal"
            )
        if np.any(model.cam_sensorsize[cam_id] != 0):
            raise ValueError(
                f"camera {self.camera!r} sets sensorsize/focal intrinsics; the thermal camera "
                "needs a plain fovy camera"
            )
        cfg = self.config
        self._backend = make_backend(
            self.backend_request, model, self.grid, cfg.visible_groups,
            cfg.near_clip_m, cfg.far_clip_m,
        )
        self._model, self.cam_id = model, cam_id
        return self._backend

    @property
    def backend(self) -> Backend | None:
        """The backend in use once bound to a model, else None."""
        return self._backend

    @property
    def backend_name(self) -> str | None:
        """'raycast' or 'render' once bound to a model, else None."""
        return None if self._backend is None else self._backend.name

    def close(self) -> None:
        """Release the backend (GL context of the render backend)."""
        if self._backend is not None:
            self._backend.close()
        self._backend, self._model = None, None

    # ----------------------------------------------------------------- frames
    def is_due(self, t_s: float) -> bool:
        """True if a frame should be captured at ``t_s`` (s) at the configured frame rate."""
        last = self.last_capture_t_s
        return last is None or t_s >= last + self.config.period_s - 1e-9

    def radiance_frame(self, model: mujoco.MjModel, data: mujoco.MjData, t_s: float) -> np.ndarray:
        """Noise-free band radiance (W/m^2/sr) per pixel after the optics, (res, res)."""
        backend = self._bind(model)
        patches = self.scene.patch_states(model, t_s)
        rot = data.cam_xmat[self.cam_id].reshape(3, 3)
        dirs = self.grid.directions_cam @ rot.T
        ids, depth = backend.trace(data, self.cam_id, dirs, need_depth=bool(patches))
        sub = self.scene.geom_radiance(model)[ids]
        if patches:
            origin = data.cam_xpos[self.cam_id].copy()
            sub = composite_patches(
                sub, depth, patches, data, model, origin, dirs, self.grid.direction_norms
            )
        frame = self.grid.pixel_average(sub)
        sigma = self.config.blur_sigma_px
        if sigma > 0.0:
            frame = cv2.GaussianBlur(frame, (0, 0), sigma, borderType=cv2.BORDER_REPLICATE)
        return frame

    def coverage(
        self, model: mujoco.MjModel, data: mujoco.MjData, geom_ids: np.ndarray
    ) -> np.ndarray:
        """Solid-angle share (0..1) of each pixel that sees one of ``geom_ids`` (ground truth
        for evaluations; nothing on board sees this)."""
        backend = self._bind(model)
        dirs = self.grid.directions_cam @ data.cam_xmat[self.cam_id].reshape(3, 3).T
        ids, _ = backend.trace(data, self.cam_id, dirs, need_depth=False)
        return self.grid.pixel_average(np.isin(ids, geom_ids).astype(np.float64))

    def read_sensor(self, radiance: np.ndarray) -> np.ndarray:
        """Temperatures (C) the sensor reports for a radiance image: fixed pattern + temporal
        noise when ``config.noise``, then the inverse Planck table and range clipping."""
        cfg = self.config
        if cfg.noise:
            noise = self.rng.normal(0.0, 1.0, radiance.shape) * self._noise_sd_radiance
            radiance = radiance + self._fixed_pattern_radiance + noise
        temps = temperature_from_radiance(radiance)
        return np.clip(temps, cfg.sensor_min_c, cfg.sensor_max_c)

    def capture(self, model: mujoco.MjModel, data: mujoco.MjData, t_s: float) -> np.ndarray:
        """One frame: (res, res) float array of temperatures in C as seen at ``t_s``."""
        frame = self.read_sensor(self.radiance_frame(model, data, t_s))
        self.last_capture_t_s = float(t_s)
        return frame

    def describe(self) -> dict:
        """Configuration and state, for logs and summaries."""
        return {
            **asdict(self.config),
            "backend": self.backend_name,
            "backend_request": self.backend_request,
            "camera": self.camera,
            "temporal_noise_sd_k": self.config.temporal_noise_sd_k,
        }


def expected_temperature_c(scene: ThermalScene, temperature_c: float, emissivity: float) -> float:
    """Temperature (C) a camera reports for a surface filling its pixel, noise-free."""
    radiance = apparent_radiance(temperature_c, emissivity, scene.reflected_c)
    return float(temperature_from_radiance(radiance))
