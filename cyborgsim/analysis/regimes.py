"""Motion regimes of an insect and what the IMU estimators make of each (world side, studies).

A regime is what the insect's own control is doing at a control step, read from its brain:
``stimulated`` (a stimulation response drives it), ``stopped`` (a natural stop, including the
deceleration into it), ``turning_in_place``, ``walking_turn`` (a natural turn made while
walking on), and ``walking`` (straight walks, along walls too). The labels are ground truth
for analysis only; no backpack code sees them.

Two analyses over a recorded trial (100 Hz IMU samples and the true pose at each):
- per-regime over-read: the distance an estimator moved during a regime over the true distance
  the thorax moved in it, both summed over 0.1 s blocks (the study's path-length sampling);
- the speed-variance relation over 1 s windows (the estimators' window): true mean speed
  against Var(a), the trace of the covariance of the gravity-free world-frame acceleration
  (as ``controllers.localization`` computes it), per regime, with v/Var and a power-law fit
  v = c Var^p in log-log space.
"""

from __future__ import annotations

import math

import numpy as np

from controllers.api import ImuSample
from controllers.localization import GRAVITY_MPS2

REGIMES = ("walking", "walking_turn", "turning_in_place", "stopped", "stimulated")
BLOCK_SAMPLES = 10  # 0.1 s at 100 Hz: the path-length sampling of the IMU studies
WINDOW_SAMPLES = 100  # 1 s at 100 Hz: the estimators' variance window
PURE_SHARE = 0.9  # a window counts for a regime when this share of its samples is in it


def linear_acceleration(samples: list[ImuSample]) -> np.ndarray:
    """Gravity-free world-frame acceleration (m/s^2) per sample, (n, 3)."""
    acc = np.array([s.accel_mps2 for s in samples], dtype=float)
    q = np.array([s.quat_wxyz for s in samples], dtype=float)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    rot = np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], axis=1)
    lin = np.einsum("nij,nj->ni", rot, acc)
    lin[:, 2] -= GRAVITY_MPS2
    return lin


def _majority(labels: np.ndarray) -> tuple[str, float]:
    values, counts = np.unique(labels, return_counts=True)
    k = int(np.argmax(counts))
    return str(values[k]), float(counts[k] / len(labels))


def overread_by_regime(labels: list[str], truth_xyz: np.ndarray,
                       tracks: dict[str, np.ndarray], dims: int) -> dict:
    """Per regime: time (s), true distance (m) and each estimator's distance (m) and over-read
    (estimated / true; None when the true distance is under 1 mm).

    labels[k] is the regime during sample k, truth_xyz[k] the true position at its start
    (n + 1 rows), tracks[name][k] an estimator's position after it (n rows)."""
    n = len(labels)
    lab = np.asarray(labels)
    out: dict[str, dict] = {}
    for start in range(0, n - BLOCK_SAMPLES + 1, BLOCK_SAMPLES):
        end = start + BLOCK_SAMPLES
        regime, _ = _majority(lab[start:end])
        entry = out.setdefault(regime, {"time_s": 0.0, "true_distance_m": 0.0,
                                        **{f"{name}_distance_m": 0.0 for name in tracks}})
        entry["time_s"] += BLOCK_SAMPLES / 100.0
        entry["true_distance_m"] += float(np.linalg.norm(
            truth_xyz[end, :dims] - truth_xyz[start, :dims]))
        for name, track in tracks.items():
            before = truth_xyz[0] if start == 0 else track[start - 1]
            entry[f"{name}_distance_m"] += float(np.linalg.norm(
                track[end - 1, :dims] - before[:dims]))
    for entry in out.values():
        true = entry["true_distance_m"]
        for name in tracks:
            entry[f"{name}_overread"] = (entry[f"{name}_distance_m"] / true
                                         if true > 1e-3 else None)
    return dict(sorted(out.items(), key=lambda kv: REGIMES.index(kv[0])))


def speed_variance_windows(samples: list[ImuSample], truth_xyz: np.ndarray,
                           labels: list[str], dims: int) -> list[tuple[str, float, float]]:
    """(regime, true mean speed m/s, Var(a) (m/s^2)^2) of each non-overlapping 1 s window whose
    samples are at least PURE_SHARE in one regime."""
    lin = linear_acceleration(samples)
    lab = np.asarray(labels)
    rows = []
    for start in range(0, len(samples) - WINDOW_SAMPLES + 1, WINDOW_SAMPLES):
        end = start + WINDOW_SAMPLES
        regime, share = _majority(lab[start:end])
        if share < PURE_SHARE:
            continue
        points = truth_xyz[start:end + 1:BLOCK_SAMPLES, :dims]
        speed = float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum()
                      / (WINDOW_SAMPLES / 100.0))
        var = float(lin[start:end].var(axis=0).sum())
        rows.append((regime, speed, var))
    return rows


def speed_variance_summary(rows: list[tuple[str, float, float]]) -> dict:
    """Per regime: window count, mean and sd of v (m/s), Var(a), v/Var (m/s per (m/s^2)^2), and
    the power-law fit v = coefficient * Var^exponent over windows with v > 1 mm/s (log-log least
    squares, with its r^2)."""
    out = {}
    for regime in REGIMES:
        sel = [(v, var) for r, v, var in rows if r == regime and var > 0.0]
        if not sel:
            continue
        v, var = np.array(sel).T
        ratio = v / var
        entry = {"windows": len(sel), "speed_mps_mean": float(v.mean()),
                 "speed_mps_sd": float(v.std()), "var_mean": float(var.mean()),
                 "var_sd": float(var.std()), "v_over_var_mean": float(ratio.mean()),
                 "v_over_var_sd": float(ratio.std()), "power_law": None}
        moving = v > 1e-3
        if moving.sum() >= 3 and np.ptp(np.log(var[moving])) > 0:
            lx, ly = np.log(var[moving]), np.log(v[moving])
            slope, intercept = np.polyfit(lx, ly, 1)
            resid = ly - (slope * lx + intercept)
            total = float(((ly - ly.mean()) ** 2).sum())
            entry["power_law"] = {"coefficient": float(math.exp(intercept)),
                                  "exponent": float(slope), "windows": int(moving.sum()),
                                  "r2": 1.0 - float((resid ** 2).sum()) / total
                                  if total > 0 else None}
        out[regime] = entry
    return out


REGIME_COLORS = {"walking": "C0", "walking_turn": "C1", "turning_in_place": "C3",
                 "stopped": "C7", "stimulated": "C2"}


def plot_speed_variance(ax, rows: list[tuple[str, float, float]], summary: dict,
                        title: str) -> None:
    """Log-log scatter of 1 s windows (true speed against Var(a)) per regime, with the fits."""
    for regime in REGIMES:
        sel = np.array([(v, var) for r, v, var in rows if r == regime and var > 0.0])
        if not len(sel):
            continue
        v = np.maximum(sel[:, 0], 1e-4)  # a stopped window's speed on the axis floor
        ax.scatter(sel[:, 1], v, s=5, alpha=0.5, color=REGIME_COLORS[regime],
                   label=f"{regime} ({len(sel)})")
        fit = summary.get(regime, {}).get("power_law")
        if fit:
            xs = np.geomspace(sel[:, 1].min(), sel[:, 1].max(), 20)
            ax.plot(xs, fit["coefficient"] * xs ** fit["exponent"],
                    color=REGIME_COLORS[regime], lw=1)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("Var(a) over 1 s, (m/s$^2$)$^2$")
    ax.set_ylabel("true speed over 1 s, m/s (floor 0.1 mm/s)")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, markerscale=2)


SPECTRUM_SEGMENT_SAMPLES = 256  # 2.56 s Welch segments: 0.39 Hz resolution at 100 Hz


def walking_spectrum(samples: list[ImuSample], labels: list[str], regime: str = "walking"
                     ) -> tuple[np.ndarray, np.ndarray, int] | None:
    """Welch PSD of the gravity-free acceleration (summed over the axes) in one regime:
    averaged over every stretch of consecutive samples in it at least one segment long,
    weighted by its segment count. (frequencies Hz, PSD (m/s^2)^2/Hz, segments), or None."""
    from scipy import signal

    lin = linear_acceleration(samples)
    lab = np.asarray(labels) == regime
    edges = np.flatnonzero(np.diff(np.concatenate([[0], lab.astype(int), [0]])))
    total, segments, freqs = None, 0, None
    for start, end in zip(edges[::2], edges[1::2], strict=True):
        if end - start < SPECTRUM_SEGMENT_SAMPLES:
            continue
        freqs, psd = signal.welch(lin[start:end], fs=100.0, nperseg=SPECTRUM_SEGMENT_SAMPLES,
                                  axis=0, detrend="constant")
        n = 1 + (end - start - SPECTRUM_SEGMENT_SAMPLES) // (SPECTRUM_SEGMENT_SAMPLES // 2)
        total = psd.sum(axis=1) * n if total is None else total + psd.sum(axis=1) * n
        segments += n
    if total is None:
        return None
    return freqs, total / segments, segments
