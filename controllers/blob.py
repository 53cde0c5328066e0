"""On-board hot-spot (blob) detection and thermal-information measures (SPEC sections 3, 4).

Input: a 2-D frame of temperatures in C (the backpack camera gives 32 x 32), row 0 at the top,
column 0 at the left as seen looking forward; pixel u = column + 1 (1..32 left to right),
v = row + 1 (1..32 top to bottom).

Blob detector, exactly as SPEC section 3: median 3x3 -> Gaussian smoothing -> Laplacian 3x3,
at three Gaussian scales (33x33 sigma 5, 27x27 sigma 4, 21x21 sigma 3). Candidates are the
Laplacian's local minima (a pixel no larger than its 8 neighbours) with a negative response;
the blob centre is the candidate with the lowest (most negative) response over all scales.
The response is not scale-normalised (the SPEC compares raw responses). Ties go to the
larger scale, then to the first pixel in row-major order.

Border handling: mirror without repeating the edge pixel (``cv2.BORDER_REFLECT_101``, ...cba|abcd)
for all three filters (the frame is padded by one pixel for the median, since OpenCV's
``medianBlur`` itself always replicates); the local-minimum test ignores pixels outside the
frame. Why not BORDER_REPLICATE: with 21-33 px kernels on a 32 px frame, replication lets one
edge pixel stand for a whole strip (a corner pixel for a whole quadrant) outside the frame, so
single-pixel noise at the corners survives the smoothing and yields spurious Laplacian minima
there whenever the true hot spot is weak. In the blob study (``cyborgsim.studies.blob``) a
seated person at 5.4 m was found in 31 % of the frames with BORDER_REPLICATE and 100 % with
BORDER_REFLECT_101. The price of mirroring: a hot spot within about 3 px of the frame edge
merges with its mirror image and is reported up to 2 px closer to the edge (it stays in the
same steering zone). ``border`` selects another OpenCV border mode.

Bad frames never raise: a frame that is not a 2-D numeric array of at least 3 x 3, holds NaN or
inf, is constant, or has values outside the sensor range (-20 to 1000 C) gives "no blob" and a
flag naming the reason.

Pure numpy/OpenCV: no simulator imports (this runs on the backpack).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

SENSOR_MIN_C = -20.0  # HTPA32x32d object range (SPEC section 10)
SENSOR_MAX_C = 1000.0
GAUSSIAN_SCALES: tuple[tuple[int, float], ...] = ((33, 5.0), (27, 4.0), (21, 3.0))
_LAPLACIAN_3X3 = np.array([[0.0, 1.0, 0.0], [1.0, -4.0, 1.0], [0.0, 1.0, 0.0]], np.float32)
_NEIGHBOURHOOD = np.ones((3, 3), np.uint8)
BORDER = cv2.BORDER_REFLECT_101

INDOOR_RANGE_C = (28.0, 38.0)  # SPEC section 4: indoor "thermal information"
OUTDOOR_RANGE_C = (29.0, 35.0)  # outdoor: human skin/clothing range
OUTDOOR_MIN_PIXELS = 25  # more than this many pixels in range ...
OUTDOOR_WINDOW_PX = 5  # ... and at least OUTDOOR_MIN_IN_WINDOW of them in the 5 x 5 window
OUTDOOR_MIN_IN_WINDOW = 12  # centred on the blob

# Flags
BAD_SHAPE = "bad_shape"
NOT_FINITE_NAN = "nan"
NOT_FINITE_INF = "inf"
CONSTANT = "constant"
OUT_OF_RANGE = "out_of_range"
NO_CANDIDATE = "no_candidate"


@dataclass(frozen=True)
class Blob:
    """Result of :func:`detect_blob`.

    u, v: blob centre in pixels (1-based: u = column + 1 left to right, v = row + 1 top to
    bottom), None when no blob. response: the Laplacian there (C per pixel^2; negative), NaN
    when no blob. scale_sigma_px: the Gaussian sigma of the winning scale. flags: reasons
    for "no blob" (empty when a blob was found).
    """

    u: int | None
    v: int | None
    response: float
    scale_sigma_px: float | None
    flags: tuple[str, ...] = ()

    @property
    def found(self) -> bool:
        """True when the frame has a blob."""
        return self.u is not None


def _no_blob(*flags: str) -> Blob:
    return Blob(None, None, float("nan"), None, tuple(flags))


def check_frame(frame_c: object) -> tuple[np.ndarray | None, tuple[str, ...]]:
    """The frame as float32 and the list of problems found (empty: usable)."""
    try:
        arr = np.asarray(frame_c, dtype=np.float64)
    except (TypeError, ValueError):
        return None, (BAD_SHAPE,)
    if arr.ndim != 2 or min(arr.shape) < 3:
        return None, (BAD_SHAPE,)
    flags = []
    if np.isnan(arr).any():
        flags.append(NOT_FINITE_NAN)
    if np.isinf(arr).any():
        flags.append(NOT_FINITE_INF)
    finite = arr[np.isfinite(arr)]
    if finite.size and (finite.min() < SENSOR_MIN_C or finite.max() > SENSOR_MAX_C):
        flags.append(OUT_OF_RANGE)
    if not flags and arr.max() == arr.min():
        flags.append(CONSTANT)
    return (None if flags else arr.astype(np.float32)), tuple(flags)


def laplacian_responses(frame_c: np.ndarray, border: int = BORDER) -> list[np.ndarray]:
    """Laplacian of the median-filtered, Gaussian-smoothed frame at each of the SPEC's scales
    (float32 frames, C per pixel^2), in the order of :data:`GAUSSIAN_SCALES`."""
    frame = np.ascontiguousarray(frame_c, dtype=np.float32)
    padded = cv2.copyMakeBorder(frame, 1, 1, 1, 1, border)
    median = cv2.medianBlur(padded, 3)[1:-1, 1:-1]
    out = []
    for ksize, sigma in GAUSSIAN_SCALES:
        smooth = cv2.GaussianBlur(median, (ksize, ksize), sigma, borderType=border)
        out.append(cv2.filter2D(smooth, -1, _LAPLACIAN_3X3, borderType=border))
    return out


def detect_blob(frame_c: object, border: int = BORDER) -> Blob:
    """Find the hottest blob of a temperature frame (C); see the module docstring.

    border: OpenCV border mode of the filters (default BORDER_REFLECT_101)."""
    frame, flags = check_frame(frame_c)
    if frame is None:
        return _no_blob(*flags)
    best: tuple[float, int, int, float] | None = None
    for (_, sigma), lap in zip(GAUSSIAN_SCALES, laplacian_responses(frame, border), strict=True):
        # Erosion = 3x3 minimum; its default border value (+max) ignores outside pixels.
        is_min = (lap <= cv2.erode(lap, _NEIGHBOURHOOD)) & (lap < 0.0)
        if not is_min.any():
            continue
        masked = np.where(is_min, lap, np.inf)
        idx = int(np.argmin(masked))
        value = float(masked.flat[idx])
        if best is None or value < best[0]:
            row, col = divmod(idx, lap.shape[1])
            best = (value, row, col, sigma)
    if best is None:
        return _no_blob(NO_CANDIDATE)
    value, row, col, sigma = best
    return Blob(u=col + 1, v=row + 1, response=value, scale_sigma_px=sigma)


def pixels_in_range(frame_c: object, low_c: float, high_c: float) -> np.ndarray:
    """Boolean mask of pixels with low_c <= T <= high_c (NaN never in range)."""
    arr = np.asarray(frame_c, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        return (arr >= low_c) & (arr <= high_c)


def thermal_info_pct(frame_c: object, range_c: tuple[float, float] = INDOOR_RANGE_C) -> float:
    """Indoor "thermal information": share (%) of the frame's pixels within ``range_c`` (C),
    28-38 C by default. Bad pixels (NaN, inf) count as out of range."""
    _, flags = check_frame(frame_c)
    if BAD_SHAPE in flags:
        return 0.0
    arr = np.asarray(frame_c, dtype=np.float64)
    return float(100.0 * pixels_in_range(arr, *range_c).sum() / arr.size)


@dataclass(frozen=True)
class OutdoorCheck:
    """Outdoor rule (SPEC section 4): more than ``OUTDOOR_MIN_PIXELS`` pixels in 29-35 C and at
    least ``OUTDOOR_MIN_IN_WINDOW`` of them in the 5 x 5 window centred on the blob."""

    passed: bool
    n_in_range: int
    n_in_window: int


def outdoor_rule(
    frame_c: object,
    blob: Blob,
    range_c: tuple[float, float] = OUTDOOR_RANGE_C,
    min_pixels: int = OUTDOOR_MIN_PIXELS,
    window_px: int = OUTDOOR_WINDOW_PX,
    min_in_window: int = OUTDOOR_MIN_IN_WINDOW,
) -> OutdoorCheck:
    """Apply the outdoor rule; the window is clipped at the frame border. No blob: fails."""
    _, flags = check_frame(frame_c)
    if flags or not blob.found:
        return OutdoorCheck(False, 0, 0)
    mask = pixels_in_range(frame_c, *range_c)
    n_total = int(mask.sum())
    half = window_px // 2
    row, col = blob.v - 1, blob.u - 1
    window = mask[max(row - half, 0): row + half + 1, max(col - half, 0): col + half + 1]
    n_window = int(window.sum())
    return OutdoorCheck(n_total > min_pixels and n_window >= min_in_window, n_total, n_window)


BEARING_MODELS = ("linear", "pinhole")


@dataclass(frozen=True)
class CameraGeometry:
    """The thermal camera as the on-board software models it: ``n_px`` columns (and rows) over
    a square ``fov_deg`` field of view (deg), and the ``bearing`` model that maps a column to
    a bearing: "linear" (the SPEC's alpha = (u - 1) * fov / (n - 1), ``blob_bearing_rad``) or
    "pinhole" (the angle of the column's centre on the image plane)."""

    n_px: int = 32
    fov_deg: float = 90.0
    bearing: str = "linear"

    def __post_init__(self) -> None:
        if self.bearing not in BEARING_MODELS:
            raise ValueError(f"bearing model {self.bearing!r}; allowed: "
                             + ", ".join(BEARING_MODELS))

    def column_tan(self, col_edge: float) -> float:
        """Image-plane coordinate (tan of the angle, positive to the RIGHT) of a column edge
        position ``col_edge`` in 0..n_px (0: the left image border)."""
        return math.tan(math.radians(self.fov_deg / 2.0)) * (2.0 * col_edge / self.n_px - 1.0)

    def bearing_rad(self, u: float) -> float:
        """Bearing of pixel column ``u`` (1-based) from the optical axis, rad, positive to the
        LEFT (counter-clockwise, as world yaw), in this camera's bearing model."""
        if self.bearing == "linear":
            return blob_bearing_rad(u, self)
        return -math.atan(self.column_tan(u - 0.5))


CAMERA = CameraGeometry()  # the backpack's camera: 32 x 32 px, 90 deg, the SPEC's linear model


def blob_bearing_rad(u: float, camera: CameraGeometry = CAMERA) -> float:
    """Bearing of image column ``u`` relative to the optical axis, rad, positive to the LEFT
    (counter-clockwise seen from above, as world yaw), in the SPEC's linear model.

    The SPEC's linear mapping alpha = (u - 1) * fov / (n - 1) runs from the image's left edge;
    with u growing to the right (clockwise), the bearing is fov/2 - alpha, so the world
    bearing of the blob is yaw + fov/2 - alpha (the SPEC's "theta - 45 deg + alpha" holds
    for an image whose u grows counter-clockwise).
    """
    alpha_deg = (u - 1.0) * camera.fov_deg / (camera.n_px - 1.0)
    return float(np.radians(camera.fov_deg / 2.0 - alpha_deg))
