"""Thermal frames as a PNG mosaic and an MP4: any sequence of 32 x 32 temperature frames (the
``thermal-view`` scenario, a study, a test)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import cv2
import imageio.v2 as imageio
import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure

COLORMAP = "inferno"


def _limits(frames: Sequence[np.ndarray], vmin_c: float | None,
            vmax_c: float | None) -> tuple[float, float]:
    stack = np.stack([np.asarray(f, dtype=float) for f in frames])
    lo = float(np.nanmin(stack)) if vmin_c is None else vmin_c
    hi = float(np.nanmax(stack)) if vmax_c is None else vmax_c
    return lo, max(hi, lo + 1e-3)


def render_thermal_mosaic(
    frames: Sequence[np.ndarray],
    times_s: Sequence[float],
    out_dir: Path,
    *,
    vmin_c: float | None = None,
    vmax_c: float | None = None,
    fps: float = 2.0,
    scale: int = 10,
    stem: str = "thermal_view",
) -> dict[str, Path]:
    """Write ``{stem}_mosaic.png`` (all frames, one colour scale) and ``{stem}.mp4`` (each frame
    upscaled ``scale`` times, nearest neighbour, with its time) to ``out_dir``.

    frames: temperature images in C (row 0 = top); times_s: capture times (s); vmin_c/vmax_c:
    colour range in C (default: the frames' min/max); fps: video frame rate. Returns the paths.
    """
    if len(frames) == 0 or len(frames) != len(times_s):
        raise ValueError(
            f"need one capture time per frame and at least one frame, got {len(frames)} "
            f"frames and {len(times_s)} times"
        )
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    lo, hi = _limits(frames, vmin_c, vmax_c)
    cols = min(len(frames), 6)
    rows = math.ceil(len(frames) / cols)
    fig = Figure(figsize=(2.0 * cols + 0.8, 2.1 * rows))
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel()
    image = None
    for ax, frame, t in zip(axes, frames, times_s, strict=False):
        image = ax.imshow(frame, cmap=COLORMAP, vmin=lo, vmax=hi)
        ax.set_title(f"t = {t:.1f} s", fontsize=8)
        ax.set_xticks([])
        ax.set_yticks([])
    for ax in axes[len(frames):]:
        ax.axis("off")
    fig.colorbar(image, ax=list(axes), shrink=0.8, label="temperature (C)")
    mosaic = out_dir / f"{stem}_mosaic.png"
    fig.savefig(mosaic, dpi=110)

    cmap = colormaps[COLORMAP]
    video = out_dir / f"{stem}.mp4"
    with imageio.get_writer(video, fps=fps, codec="libx264", macro_block_size=1,
                            quality=8) as writer:
        for frame, t in zip(frames, times_s, strict=True):
            norm = np.clip((np.nan_to_num(np.asarray(frame, float), nan=lo) - lo) / (hi - lo),
                           0.0, 1.0)
            rgb = (cmap(norm)[..., :3] * 255).astype(np.uint8)
            rgb = np.ascontiguousarray(np.repeat(np.repeat(rgb, scale, 0), scale, 1))
            cv2.putText(rgb, f"t={t:.1f}s", (4, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                        (255, 255, 255), 1, cv2.LINE_AA)
            writer.append_data(rgb)
    return {"mosaic_png": mosaic, "mp4": video}
