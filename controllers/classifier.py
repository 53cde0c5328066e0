"""On-board human classifier (Phase III, SPEC section 4): person or everyday hot object?

Input: one 32 x 32 thermal frame (temperatures in C, row 0 at the top, as ``controllers.blob``)
and the blob centre (u, v), 1-based pixel coordinates as returned by
:func:`controllers.blob.detect_blob`. Output: the probability that the hot spot at the blob is a
person, and the decision ``probability >= threshold``.

Features (:data:`FEATURE_NAMES`, computed by :func:`frame_features`), all from the frame and the
blob centre only, in a handful of passes over the 1024 pixels (cheap on a 48 MHz MCU):

- temperatures: the 3x3-mean peak next to the blob (within 2 px), the frame's 10th percentile
  (the cool surroundings: floor, walls, sky; a near person can fill more than half the frame,
  so the median is no background) and median, the peak's contrast over the background;
- the hot region: the 8-connected pixels around the peak at or above half the contrast
  (half maximum) and, separately, at or above background + 1.5 K: areas, bounding box, fill,
  the second moments (size, elongation, vertical vs horizontal spread), the centroid's offset
  from the blob, whether the region touches the frame edge;
- the temperature structure inside the half-maximum region: mean, spread, range, quantiles,
  top-minus-bottom and left-right differences, the spread of its row and column means (a body
  is skin, shirt, trousers and shoes at different temperatures; an oven, a box or a wall is
  one surface), peak minus median and the share within 1 K of the peak, mean gradient, the
  shares of region pixels in 28-38 C, 29-35 C and above 38 C (lamps, AC units and ovens run
  hotter than skin);
- the radial fall-off of the smoothed frame around the peak (rings at 1, 2, 3-4 and 5-7 px,
  relative to the contrast): sharp small sources vs broad bodies;
- a thumbnail: the 3x3-smoothed frame in the 16 x 16 px window centred on the peak, averaged
  to 8 x 8 and expressed relative to background and contrast (the silhouette: a standing or
  seated body rising out of the top of the frame, a body lying along the floor, a box);
- the frame's indoor thermal information (share in 28-38 C) and share above 38 C; the blob's
  row (a ceiling lamp sits high in the image).

Model: a small fully connected network (``layer{i}_weight``/``layer{i}_bias``, ReLU hidden
layers, logistic output; zero hidden layers = logistic regression) over the standardised
features, trained with scikit-learn (``cyborgsim.training.human_classifier``) and shipped as
plain arrays in
``controllers/data/human_classifier.npz``. Inference is plain numpy (and OpenCV's connected
components): no scikit-learn, no simulator, no ground truth.

Errors: :meth:`HumanClassifier.load` raises :class:`ClassifierModelError` naming the file for a
missing, corrupt or wrong-version model; :meth:`HumanClassifier.classify` raises
:class:`ClassifierInputError` naming the problem for a frame of the wrong shape, with NaN or
inf, or a blob centre outside the frame. :class:`OnBoardHumanCheck` never raises: it answers
"no decision" with a flag (for use inside a running simulation).
"""

from __future__ import annotations

import json
import math
import zipfile
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

FORMAT_VERSION = 1
FRAME_SHAPE = (32, 32)
DATA_DIR = Path(__file__).resolve().parent / "data"
DEFAULT_MODEL_PATH = DATA_DIR / "human_classifier.npz"
DEFAULT_MANIFEST_PATH = DATA_DIR / "human_classifier.manifest.json"

INDOOR_RANGE_C = (28.0, 38.0)  # SPEC section 4, indoor thermal information
OUTDOOR_RANGE_C = (29.0, 35.0)  # SPEC section 4, human skin/clothing range
HOT_OBJECT_C = 38.0  # above the indoor human range: lamps, AC units, hot ovens
PEAK_SEARCH_PX = 2  # the peak is looked for within this many pixels of the blob centre
WARM_CONTRAST_K = 1.5  # "warm" region threshold over the background, ~10 x the NETD
BACKGROUND_PERCENTILE = 10.0
RING_EDGES_PX = (0.5, 1.5, 2.5, 4.5, 7.5)

THUMB_WINDOW_PX = 16  # the thumbnail covers 16 x 16 px around the peak ...
THUMB_SIDE = 8  # ... averaged down to 8 x 8 (2 x 2 pixel means)

FEATURE_NAMES: tuple[str, ...] = (
    "peak_c", "background_c", "median_c", "contrast_k",
    "log_area_half", "log_area_warm", "height_px", "width_px", "log_aspect", "fill",
    "sd_major_px", "sd_minor_px", "elongation", "vertical_spread", "offset_u_px",
    "offset_v_px", "touches_edge",
    "region_mean_rel", "region_sd_k", "region_range_k", "top_minus_bottom_k",
    "left_right_abs_k", "mean_gradient_rel", "q10_rel", "q25_rel", "q50_rel", "q75_rel",
    "q90_rel", "peak_minus_median_k", "share_near_peak", "row_profile_sd_k",
    "column_profile_sd_k", "share_indoor_range", "share_outdoor_range", "share_hot",
    "ring1_rel", "ring2_rel", "ring3_rel", "ring4_rel",
    "frame_thermal_info", "frame_share_hot", "blob_row",
    *(f"thumb_{i}_{j}" for i in range(THUMB_SIDE) for j in range(THUMB_SIDE)),
)

# Flags of a "no decision"
NO_MODEL = "no_model"
BAD_SHAPE = "bad_shape"
NOT_FINITE_NAN = "nan"
NOT_FINITE_INF = "inf"
BAD_CENTRE = "bad_centre"


class ClassifierError(ValueError):
    """Base of the classifier's errors."""


class ClassifierModelError(ClassifierError):
    """The model file is missing, corrupt, of another format version or inconsistent."""


class ClassifierInputError(ClassifierError):
    """The frame or blob centre cannot be classified; ``flag`` names the reason."""

    def __init__(self, message: str, flag: str) -> None:
        super().__init__(message)
        self.flag = flag


@dataclass(frozen=True)
class HumanDecision:
    """A Phase III decision: person probability (0..1) and label, or None with a flag."""

    person_probability: float | None
    is_person: bool | None
    flag: str | None = None

    @property
    def decided(self) -> bool:
        """True when the classifier gave an answer."""
        return self.is_person is not None


def check_input(frame_c: object, u: object, v: object) -> tuple[np.ndarray, int, int]:
    """The frame as a float64 (32, 32) array and the centre as ints; raises
    :class:`ClassifierInputError` for a wrong shape, NaN/inf or a centre off the frame."""
    try:
        arr = np.asarray(frame_c, dtype=np.float64)
    except (TypeError, ValueError):
        raise ClassifierInputError(
            f"frame must be a numeric {FRAME_SHAPE[0]} x {FRAME_SHAPE[1]} array of temperatures "
            f"(C), got {type(frame_c).__name__}", BAD_SHAPE) from None
    if arr.shape != FRAME_SHAPE:
        raise ClassifierInputError(
            f"frame must have shape {FRAME_SHAPE} (32 x 32 pixels), got shape {arr.shape}",
            BAD_SHAPE)
    if np.isnan(arr).any():
        raise ClassifierInputError(
            f"frame holds {int(np.isnan(arr).sum())} NaN pixel(s); no decision on a broken "
            "frame", NOT_FINITE_NAN)
    if np.isinf(arr).any():
        raise ClassifierInputError(
            f"frame holds {int(np.isinf(arr).sum())} infinite pixel(s); no decision on a "
            "broken frame", NOT_FINITE_INF)
    rows, cols = FRAME_SHAPE
    ok = (isinstance(u, int | np.integer) and isinstance(v, int | np.integer)
          and 1 <= u <= cols and 1 <= v <= rows)
    if not ok:
        raise ClassifierInputError(
            f"blob centre (u, v) must be integers in 1..{cols} and 1..{rows}, got ({u!r}, "
            f"{v!r})", BAD_CENTRE)
    return arr, int(u), int(v)


def _smooth3(frame: np.ndarray) -> np.ndarray:
    """3 x 3 mean with replicated border."""
    return cv2.blur(frame, (3, 3), borderType=cv2.BORDER_REPLICATE)


def _region(mask: np.ndarray, row: int, col: int) -> np.ndarray:
    """The 8-connected component of ``mask`` holding (row, col) (empty if it is not set)."""
    if not mask[row, col]:
        return np.zeros_like(mask)
    _, labels = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)
    return labels == labels[row, col]


def _order_statistic(sorted_values: np.ndarray, share: float) -> float:
    """The value at rank ``share`` (0..1) of an ascending array (no interpolation)."""
    return float(sorted_values[round(share * (sorted_values.size - 1))])


def _ring_template(n: int) -> np.ndarray:
    """Ring index (0..len(RING_EDGES_PX) - 1; the last = outside every ring) of each pixel of a
    (2n - 1)^2 image by its distance from the centre; sliced to put the centre on the peak."""
    rr, cc = np.indices((2 * n - 1, 2 * n - 1)) - (n - 1)
    dist = np.hypot(rr, cc)
    index = np.full(dist.shape, len(RING_EDGES_PX) - 1, dtype=np.intp)
    for k in range(len(RING_EDGES_PX) - 2, -1, -1):
        index[(dist > RING_EDGES_PX[k]) & (dist <= RING_EDGES_PX[k + 1])] = k
    index[dist <= RING_EDGES_PX[0]] = len(RING_EDGES_PX) - 1
    return index


_RINGS = _ring_template(FRAME_SHAPE[0])


def frame_features(frame_c: object, u: int, v: int) -> np.ndarray:
    """The feature vector (:data:`FEATURE_NAMES`, float64) of the hot spot at blob (u, v)."""
    frame, u, v = check_input(frame_c, u, v)
    n_rows, n_cols = frame.shape
    smooth = _smooth3(frame)
    ordered = np.sort(frame, axis=None)
    background = _order_statistic(ordered, BACKGROUND_PERCENTILE / 100.0)
    median = _order_statistic(ordered, 0.5)
    r0, c0 = v - 1, u - 1
    rlo, clo = max(r0 - PEAK_SEARCH_PX, 0), max(c0 - PEAK_SEARCH_PX, 0)
    window = smooth[rlo:r0 + PEAK_SEARCH_PX + 1, clo:c0 + PEAK_SEARCH_PX + 1]
    wr, wc = np.unravel_index(int(np.argmax(window)), window.shape)
    pr, pc = rlo + int(wr), clo + int(wc)
    peak = float(smooth[pr, pc])
    contrast = max(peak - background, 0.0)
    scale = contrast + 0.1  # K; keeps relative features finite on flat frames
    relative = (smooth - background) / scale

    # The hot region (half maximum) and the warm region (background + 1.5 K) at the peak.
    half = _region(smooth >= background + 0.5 * contrast, pr, pc)
    half[pr, pc] = True
    warm = _region(smooth >= background + WARM_CONTRAST_K, pr, pc)
    rows, cols = np.nonzero(half)
    area = rows.size
    height = float(rows.max() - rows.min() + 1)
    width = float(cols.max() - cols.min() + 1)
    rc, cc = float(rows.mean()), float(cols.mean())
    var_r, var_c = float(np.var(rows)), float(np.var(cols))
    cov = float(np.mean((rows - rc) * (cols - cc)))
    spread = math.sqrt(((var_r - var_c) / 2.0) ** 2 + cov**2)
    lam1 = (var_r + var_c) / 2.0 + spread
    lam2 = max((var_r + var_c) / 2.0 - spread, 0.0)
    touches = float(rows.min() == 0 or cols.min() == 0 or rows.max() == n_rows - 1
                    or cols.max() == n_cols - 1)

    # Temperature structure inside the hot region.
    temps = frame[rows, cols]
    temps_sorted = np.sort(temps)
    t_max, t_median = float(temps_sorted[-1]), _order_statistic(temps_sorted, 0.5)
    quantiles = [(_order_statistic(temps_sorted, q) - background) / scale
                 for q in (0.1, 0.25, 0.5, 0.75, 0.9)]
    above, below = rows < rc, rows > rc
    top_minus_bottom = (float(temps[above].mean() - temps[below].mean())
                        if above.any() and below.any() else 0.0)
    left, right = cols < cc, cols > cc
    left_right = (abs(float(temps[left].mean() - temps[right].mean()))
                  if left.any() and right.any() else 0.0)
    row_means = _profile_means(rows - rows.min(), temps)
    col_means = _profile_means(cols - cols.min(), temps)
    grad_rows = np.abs(np.diff(smooth, axis=0, append=smooth[-1:]))
    grad_cols = np.abs(np.diff(smooth, axis=1, append=smooth[:, -1:]))
    gradient = float((grad_rows[rows, cols] + grad_cols[rows, cols]).mean()) / scale
    lo_in, hi_in = INDOOR_RANGE_C
    lo_out, hi_out = OUTDOOR_RANGE_C

    # Radial fall-off around the peak and the thumbnail.
    n = n_rows
    ring_index = _RINGS[n - 1 - pr:2 * n - 1 - pr, n - 1 - pc:2 * n - 1 - pc].ravel()
    n_rings = len(RING_EDGES_PX)
    ring_sum = np.bincount(ring_index, weights=relative.ravel(), minlength=n_rings)
    ring_count = np.bincount(ring_index, minlength=n_rings)
    rings = ring_sum[:-1] / np.maximum(ring_count[:-1], 1)
    half_window = THUMB_WINDOW_PX // 2
    padded = cv2.copyMakeBorder(relative, half_window, half_window, half_window, half_window,
                                cv2.BORDER_REPLICATE)
    block = THUMB_WINDOW_PX // THUMB_SIDE
    thumb = padded[pr:pr + THUMB_WINDOW_PX, pc:pc + THUMB_WINDOW_PX].reshape(
        THUMB_SIDE, block, THUMB_SIDE, block).mean(axis=(1, 3))

    return np.array([
        peak, background, median, contrast,
        math.log1p(area), math.log1p(int(warm.sum())), height, width,
        math.log(height / width), area / (height * width),
        math.sqrt(lam1), math.sqrt(lam2), 1.0 - math.sqrt(lam2 / lam1) if lam1 > 0 else 0.0,
        (var_r - var_c) / (var_r + var_c) if var_r + var_c > 0 else 0.0,
        cc - c0, rc - r0, touches,
        (float(temps.mean()) - background) / scale, float(temps.std()),
        t_max - float(temps_sorted[0]), top_minus_bottom, left_right, gradient, *quantiles,
        t_max - t_median, float(np.mean(temps >= t_max - 1.0)),
        float(row_means.std()), float(col_means.std()),
        float(np.mean((temps >= lo_in) & (temps <= hi_in))),
        float(np.mean((temps >= lo_out) & (temps <= hi_out))),
        float(np.mean(temps > HOT_OBJECT_C)),
        *rings,
        float(np.mean((frame >= lo_in) & (frame <= hi_in))),
        float(np.mean(frame > HOT_OBJECT_C)),
        (r0 - (n_rows - 1) / 2.0) / (n_rows / 2.0),
        *thumb.ravel(),
    ], dtype=np.float64)


def _profile_means(index: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Mean of ``values`` per (0-based, contiguous) row or column ``index``."""
    counts = np.bincount(index)
    sums = np.bincount(index, weights=values)
    return sums[counts > 0] / counts[counts > 0]


@dataclass(frozen=True)
class _Layer:
    weight: np.ndarray  # (inputs, outputs)
    bias: np.ndarray  # (outputs,)


class HumanClassifier:
    """The shipped model: standardisation, dense ReLU layers, logistic output."""

    def __init__(self, feature_mean: np.ndarray, feature_scale: np.ndarray,
                 layers: list[_Layer], threshold: float, source: str) -> None:
        self.feature_mean = feature_mean
        self.feature_scale = feature_scale
        self.layers = layers
        self.threshold = threshold
        self.source = source

    @classmethod
    def load(cls, path: Path | str = DEFAULT_MODEL_PATH) -> HumanClassifier:
        """Load a model file; :class:`ClassifierModelError` naming the file if it is missing,
        unreadable, of another format version, for another feature set or inconsistent."""
        path = Path(path)
        if not path.is_file():
            raise ClassifierModelError(
                f"human classifier model file {path} does not exist (train one with "
                "'python -m cyborgsim train classifier --out DIR')")
        try:
            with np.load(path, allow_pickle=False) as npz:
                arrays = {k: npz[k] for k in npz.files}
        except (OSError, ValueError, zipfile.BadZipFile, EOFError) as err:
            raise ClassifierModelError(
                f"human classifier model file {path} is corrupt or not a model file ({err})"
            ) from None
        return cls.from_arrays(arrays, str(path))

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], source: str) -> HumanClassifier:
        """Build from the arrays of a model file (``source`` names it in errors)."""
        def fail(what: str) -> ClassifierModelError:
            return ClassifierModelError(f"human classifier model file {source}: {what}")

        if "format_version" not in arrays:
            raise fail("no format_version; not a human classifier model")
        version = int(arrays["format_version"])
        if version != FORMAT_VERSION:
            raise fail(f"format version {version}, but this code reads version "
                       f"{FORMAT_VERSION}; retrain with 'python -m cyborgsim train classifier'")
        needed = ("feature_names", "feature_mean", "feature_scale", "n_layers", "threshold")
        missing = [k for k in needed if k not in arrays]
        if missing:
            raise fail(f"missing array(s) {', '.join(missing)}")
        names = tuple(str(s) for s in arrays["feature_names"])
        if names != FEATURE_NAMES:
            raise fail("built for another feature set; retrain with this code")
        n = len(FEATURE_NAMES)
        mean = np.asarray(arrays["feature_mean"], dtype=np.float64)
        scale = np.asarray(arrays["feature_scale"], dtype=np.float64)
        if mean.shape != (n,) or scale.shape != (n,) or not np.all(scale > 0):
            raise fail(f"feature_mean/feature_scale must be {n} numbers, the scales > 0")
        layers, width = [], n
        for i in range(int(arrays["n_layers"])):
            try:
                w = np.asarray(arrays[f"layer{i}_weight"], dtype=np.float64)
                b = np.asarray(arrays[f"layer{i}_bias"], dtype=np.float64)
            except KeyError:
                raise fail(f"missing layer{i}_weight or layer{i}_bias") from None
            if w.ndim != 2 or w.shape[0] != width or b.shape != (w.shape[1],):
                raise fail(f"layer {i} has weight {w.shape} and bias {b.shape}; expected "
                           f"({width}, k) and (k,)")
            layers.append(_Layer(w, b))
            width = w.shape[1]
        if width != 1:
            raise fail(f"the last layer must have one output, has {width}")
        arrays_ok = all(np.all(np.isfinite(a)) for lay in layers for a in (lay.weight, lay.bias))
        if not (arrays_ok and np.all(np.isfinite(mean)) and np.all(np.isfinite(scale))):
            raise fail("holds NaN or inf parameters")
        threshold = float(arrays["threshold"])
        if not 0.0 < threshold < 1.0:
            raise fail(f"threshold must be in (0, 1), got {threshold}")
        return cls(mean, scale, layers, threshold, source)

    @property
    def n_parameters(self) -> int:
        """Number of stored numbers (weights, biases, standardisation)."""
        return int(2 * self.feature_mean.size
                   + sum(lay.weight.size + lay.bias.size for lay in self.layers))

    def probability_from_features(self, features: np.ndarray) -> np.ndarray:
        """Person probability for feature rows (..., n_features)."""
        x = (np.asarray(features, dtype=np.float64) - self.feature_mean) / self.feature_scale
        for lay in self.layers[:-1]:
            x = np.maximum(x @ lay.weight + lay.bias, 0.0)
        last = self.layers[-1]
        logit = (x @ last.weight + last.bias)[..., 0]
        return 1.0 / (1.0 + np.exp(-np.clip(logit, -60.0, 60.0)))

    def classify(self, frame_c: object, u: int, v: int) -> HumanDecision:
        """Decide for one frame and blob centre; raises :class:`ClassifierInputError`."""
        p = float(self.probability_from_features(frame_features(frame_c, u, v)))
        return HumanDecision(p, p >= self.threshold)


class OnBoardHumanCheck:
    """The non-raising variant for a running simulation: loads the model once; every
    :meth:`decide` returns a decision, or "no decision" with a flag (``no_model``,
    ``bad_shape``, ``nan``, ``inf``, ``bad_centre``); ``error`` keeps the model's load error."""

    def __init__(self, path: Path | str = DEFAULT_MODEL_PATH) -> None:
        self.classifier: HumanClassifier | None = None
        self.error: str | None = None
        try:
            self.classifier = HumanClassifier.load(path)
        except ClassifierModelError as err:
            self.error = str(err)

    def decide(self, frame_c: object, u: object, v: object) -> HumanDecision:
        """The classifier's decision, or no decision with a flag; never raises."""
        if self.classifier is None:
            return HumanDecision(None, None, NO_MODEL)
        try:
            return self.classifier.classify(frame_c, u, v)  # type: ignore[arg-type]
        except ClassifierInputError as err:
            return HumanDecision(None, None, err.flag)


def read_manifest(path: Path | str = DEFAULT_MANIFEST_PATH) -> dict:
    """The shipped model's manifest (format version, data seed, features, accuracy, bytes)."""
    path = Path(path)
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as err:
        raise ClassifierModelError(f"human classifier manifest {path}: {err}") from None
