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
3. Lens blur, from the L2.1 optics (SPEC section 10: f/0.8, pixel pitch 90 um; the pixel's own
   box aperture is step 2's solid-angle average and is not counted again). A circular aperture
   at f-number N images a point as the Airy pattern I(r) = (2 J1(x) / x)^2, x = pi r /
   (lambda N) (Born & Wolf, Principles of Optics, section 8.5), whose core a Gaussian of sigma =
   0.21 lambda / NA = 0.42 lambda N fits (NA = 1 / (2 N); Zhang, Zerubia & Olivo-Marin,
   Appl. Opt. 46, 1819 (2007); a least-squares fit to the peak-normalised 2-D pattern gives
   0.421). The thermopile responds to power at every wavelength of its 8-14 um band, so the
   band's PSF is the mean of the monochromatic ones (each of unit energy) weighted by the
   scene's spectral radiance, taken as a ``PSF_SCENE_C`` = 27 C (300 K) black body (rooms and
   people are 20-37 C). Its core is replaced by the unit-energy Gaussian of the same peak
   height: 1 / sigma^2 = <1 / sigma(lambda)^2>, i.e. sigma = 0.42 N lambda_eff with lambda_eff =
   <lambda^-2>^(-1/2) = 10.48 um (a flat weighting gives 1 % more; a least-squares fit of a
   Gaussian of its peak to the band's Airy pattern 1 % less; the weighted rms of sigma(lambda)
   would be 5 % more, set by the long-wave tails rather than the core). At f/0.8 and 90 um:
   sigma = 3.52 um = 0.039 px. (The formula is paraxial, an approximation at NA ~ 0.6,
   immaterial at this width.) The datasheet gives no MTF, so aberrations and defocus are an open
   ``aberration_sigma_px`` (default 0: diffraction only); the total ``blur_sigma_px`` is the
   root-sum-square. The Gaussian is applied to the pixel image (OpenCV, replicated border) from
   ``MIN_FILTER_SIGMA_PX`` = 0.23 px, where the sampled kernel's neighbour tap reaches 1e-4 of
   its centre. Below that it is skipped: it would change no pixel by more than 4e-4 of the
   contrast around it (an isolated hot pixel, which loses to four neighbours), 8 mK for 20 K, a
   twentieth of the NETD. What a filter on the pixel grid cannot represent, the spill of a
   0.039 px PSF across pixel borders (at most 0.4 sigma = 1.6 % of an edge lying exactly on a
   border, sigma^2 / 4 on average over edge positions), is not modelled.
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
from functools import lru_cache

import cv2
import mujoco
import numpy as np

from cyborgsim.schema import Field, ScenarioError, Section, validate
from cyborgsim.sensors.camera_backends import BACKENDS, Backend, RayGrid, make_backend
from cyborgsim.worlds.thermal.radiometry import (
    apparent_radiance,
    band_spectrum,
    build_inverse_table,
    radiance_slope,
    temperature_from_radiance,
)
from cyborgsim.worlds.thermal.scene import PatchState, ThermalScene

SENSOR_MIN_C = -20.0  # HTPA32x32d object range, Heimann datasheet (SPEC section 10)
SENSOR_MAX_C = 1000.0

# L2.1 lens and pixel (Heimann HTPA32x32dL2.1/0.8 datasheet, SPEC section 10).
F_NUMBER = 0.8
PIXEL_PITCH_UM = 90.0
# Gaussian sigma of the Airy core per lambda * N: 0.21 lambda / NA with NA = 1 / (2 N) (Zhang,
# Zerubia & Olivo-Marin, Appl. Opt. 46, 1819 (2007), paraxial 2-D PSF).
AIRY_SIGMA_PER_LAMBDA_N = 0.42
# The spectrum that weights the band's PSF: a 300 K black body, the temperature of the scenes
# (see the module docstring, step 3).
PSF_SCENE_C = 27.0
# The smallest sigma (px) that is filtered: the sampled Gaussian's neighbour tap,
# exp(-1 / (2 sigma^2)), is NEGLIGIBLE_TAP of its centre there (0.23 px; module docstring).
NEGLIGIBLE_TAP = 1e-4
MIN_FILTER_SIGMA_PX = 1.0 / math.sqrt(2.0 * math.log(1.0 / NEGLIGIBLE_TAP))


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
    "f_number": Field(float, F_NUMBER, 0.5, 32.0),  # 0.5: NA = 1 in air
    "pixel_pitch_um": Field(float, PIXEL_PITCH_UM, 0.0, 1000.0, exclusive_minimum=True),
    "aberration_sigma_px": Field(float, 0.0, 0.0, 10.0),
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


@lru_cache(maxsize=4)
def psf_wavelength_um(scene_c: float = PSF_SCENE_C) -> float:
    """Effective wavelength (um) of the band's PSF: <lambda^-2>^(-1/2) over 8-14 um, weighted
    by the spectral radiance of a black body at ``scene_c`` (C)."""
    lam_m, weights = band_spectrum(scene_c)
    return 1e6 / math.sqrt(float(weights @ lam_m**-2 / weights.sum()))


def diffraction_sigma_um(f_number: float, scene_c: float = PSF_SCENE_C) -> float:
    """Gaussian sigma (um, in the image plane) of the band's diffraction-limited PSF at
    ``f_number``: 0.42 N lambda_eff, the unit-energy Gaussian as high as the weighted mean of
    the monochromatic ones (module docstring, step 3)."""
    return AIRY_SIGMA_PER_LAMBDA_N * f_number * psf_wavelength_um(scene_c)


@dataclass(frozen=True)
class ThermalCameraConfig:
    """Parameters of the thermal camera (SI units; temperatures in C, NETD in K).

    netd_k: noise-equivalent temperature difference at 1 Hz, 140-150 mK in the datasheet.
    fixed_pattern_sd_k: sd of the per-pixel offset left after factory calibration. Open in
    the sources; 0.15 K, about one NETD, keeps it visible but below the temporal noise of a
    single 1 Hz frame.
    f_number, pixel_pitch_um: the lens's f-number and the pixel pitch (um), from the
    datasheet; they set the diffraction blur. aberration_sigma_px: Gaussian sigma (px) of
    the lens's aberrations and defocus, added in quadrature. Open: the datasheet gives no
    MTF, so the default 0 models diffraction only.
    """

    resolution_px: int = 32
    fov_deg: float = 90.0
    supersample: int = 4
    f_number: float = F_NUMBER
    pixel_pitch_um: float = PIXEL_PITCH_UM
    aberration_sigma_px: float = 0.0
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
            (self.f_number >= 0.5, "f_number must be >= 0.5 (NA = 1 / (2 N) <= 1 in air)"),
            (self.pixel_pitch_um > 0.0, "pixel_pitch_um must be > 0"),
            (self.aberration_sigma_px >= 0.0, "aberration_sigma_px must be >= 0"),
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
    def diffraction_sigma_px(self) -> float:
        """Gaussian sigma (px) of the lens's diffraction over the band (module docstring)."""
        return diffraction_sigma_um(self.f_number) / self.pixel_pitch_um

    @property
    def blur_sigma_px(self) -> float:
        """Gaussian sigma (px) of the whole lens blur: diffraction and aberrations in
        quadrature."""
        return math.hypot(self.diffraction_sigma_px, self.aberration_sigma_px)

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
        build_inverse_table()  # set-up work, not the first frame's
        self._noise_sd_radiance = cfg.temporal_noise_sd_k * slope
        fpn_rng = np.random.default_rng(np.random.SeedSequence(camera_seed, spawn_key=(7,)))
        shape = (cfg.resolution_px, cfg.resolution_px)
        self.fixed_pattern_k = fpn_rng.normal(0.0, cfg.fixed_pattern_sd_k, shape)
        self._fixed_pattern_radiance = self.fixed_pattern_k * slope
        self._model: mujoco.MjModel | None = None
        self._backend: Backend | None = None
        self.cam_id = -1
        self.last_capture_t_s: float | None = None
        self._due_for: float | None = None  # the capture time _due_t_s was computed for
        self._due_t_s = 0.0

    # ----------------------------------------------------------------- binding
    def bind(self, model: mujoco.MjModel) -> Backend:
        """Bind to ``model`` (resolve the camera, build the backend) unless already bound;
        a run binds before its clock starts, else the first frame does it."""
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
        if last is None:
            return True
        if last != self._due_for:  # the next due time, computed once per capture
            self._due_for, self._due_t_s = last, last + self.config.period_s - 1e-9
        return t_s >= self._due_t_s

    def radiance_frame(self, model: mujoco.MjModel, data: mujoco.MjData, t_s: float) -> np.ndarray:
        """Noise-free band radiance (W/m^2/sr) per pixel after the optics, (res, res)."""
        backend = self.bind(model)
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
        if sigma >= MIN_FILTER_SIGMA_PX:
            frame = cv2.GaussianBlur(frame, (0, 0), sigma, borderType=cv2.BORDER_REPLICATE)
        return frame

    def coverage(
        self, model: mujoco.MjModel, data: mujoco.MjData, geom_ids: np.ndarray
    ) -> np.ndarray:
        """Solid-angle share (0..1) of each pixel that sees one of ``geom_ids`` (ground truth
        for evaluations; nothing on board sees this)."""
        backend = self.bind(model)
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
            "diffraction_sigma_px": self.config.diffraction_sigma_px,
            "blur_sigma_px": self.config.blur_sigma_px,
            "blur_filtered": self.config.blur_sigma_px >= MIN_FILTER_SIGMA_PX,
        }


def expected_temperature_c(scene: ThermalScene, temperature_c: float, emissivity: float) -> float:
    """Temperature (C) a camera reports for a surface filling its pixel, noise-free."""
    radiance = apparent_radiance(temperature_c, emissivity, scene.reflected_c)
    return float(temperature_from_radiance(radiance))
