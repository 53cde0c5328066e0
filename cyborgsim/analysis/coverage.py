"""Coverage of an arena by a path, on a grid of square cells.

Two definitions, both from the path's first-visit times:
- *crossed cells* (SPEC section 8): a cell counts once the thorax path crosses it (the path is
  sampled every cell/5 along its length, so no crossed cell is skipped by more than a corner);
- *detector coverage* (SPEC section 7): a cell counts once its centre has been within the
  detection radius (0.5 m) of a crossed cell's centre -- the area the 0.5 m human detector has
  swept. Centres are compared on the grid, so the swept radius is exact to +-cell/sqrt(2).
"""

from __future__ import annotations

import math

import numpy as np


def resample(path: np.ndarray, spacing_m: float) -> np.ndarray:
    """Points (t, x, y) every spacing_m along a path of rows (t, x, y, ...), endpoints kept."""
    t, x, y = path[:, 0], path[:, 1], path[:, 2]
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    grid = np.append(np.arange(0.0, s[-1], spacing_m), s[-1])
    # np.interp needs increasing s: standing still repeats s, and interp takes the first
    # such sample, so the first time at a point is kept.
    return np.column_stack([np.interp(grid, s, t), np.interp(grid, s, x),
                            np.interp(grid, s, y)])


def first_visits(path: np.ndarray, bounds_m: tuple[float, float, float, float],
                 cell_m: float = 0.1, drop_outside: bool = False) -> np.ndarray:
    """Grid (ny, nx) of the time each cell was first crossed, s (inf: never). Points outside
    the bounds count for the nearest edge cell, or for nothing with ``drop_outside``."""
    xmin, ymin, xmax, ymax = bounds_m
    nx, ny = round((xmax - xmin) / cell_m), round((ymax - ymin) / cell_m)
    pts = resample(path, cell_m / 5.0)
    if drop_outside:
        pts = pts[(pts[:, 1] >= xmin) & (pts[:, 1] <= xmax) & (pts[:, 2] >= ymin)
                  & (pts[:, 2] <= ymax)]
    ix = np.clip(((pts[:, 1] - xmin) / cell_m).astype(int), 0, nx - 1)
    iy = np.clip(((pts[:, 2] - ymin) / cell_m).astype(int), 0, ny - 1)
    cells, first = np.unique(iy * nx + ix, return_index=True)
    grid = np.full(nx * ny, np.inf)
    grid[cells] = pts[first, 0]
    return grid.reshape(ny, nx)


def swept(first: np.ndarray, radius_m: float, cell_m: float = 0.1) -> np.ndarray:
    """First time each cell's centre came within radius_m of a crossed cell's centre, s."""
    reach = math.floor(radius_m / cell_m + 1e-9)
    ny, nx = first.shape
    out = np.full_like(first, np.inf)
    for dy in range(-reach, reach + 1):
        for dx in range(-reach, reach + 1):
            if math.hypot(dx, dy) * cell_m > radius_m + 1e-9:
                continue
            src = first[max(0, -dy):ny - max(0, dy), max(0, -dx):nx - max(0, dx)]
            dst = out[max(0, dy):ny - max(0, -dy), max(0, dx):nx - max(0, -dx)]
            np.minimum(dst, src, out=dst)
    return out


def coverage_pct(first: np.ndarray, times_s: np.ndarray) -> np.ndarray:
    """Percentage of cells first visited by each time."""
    visited = np.sort(first[np.isfinite(first)].ravel())
    return 100.0 * np.searchsorted(visited, times_s, side="right") / first.size
