"""Natural-walk study, the plots: the first insect's path and the fitted distributions."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from scipy import stats

from cyborgsim.analysis.top_view import draw_arena
from cyborgsim.body.natural_walk import NaturalWalkParams
from cyborgsim.studies.natural.segmentation import (
    MAX_WALK_M,
    MIN_DEPARTURE_DEG,
    MIN_STOP_S,
    MIN_TURN_DEG,
    WALL_BAND_M,
    Measurements,
    Trajectory,
)

PATH_EVERY = 10  # the first insect's path is kept for its plot at 100 Hz / PATH_EVERY


def plot_path(path: Path, tr: Trajectory, m: Measurements) -> None:
    """``tr``: the path one sample in PATH_EVERY; ``m``: measured on the whole trajectory."""
    fig, ax = plt.subplots(figsize=(6.5, 6.5))
    colours = {"walk": "tab:blue", "turn": "tab:green", "still": "k"}
    dt = tr.dt_s / PATH_EVERY
    for r in m.runs:
        i0, i1 = r.i0 // PATH_EVERY, -(-r.i1 // PATH_EVERY)
        if r.label == "still":
            if (r.i1 - r.i0) * dt >= MIN_STOP_S:
                ax.plot(tr.x_m[i0], tr.y_m[i0], "o", ms=3, color="k")
            continue
        sl = slice(i0, min(i1 + 1, len(tr.t_s)))
        ax.plot(tr.x_m[sl], tr.y_m[sl], lw=0.7, color=colours[r.label])
    draw_arena(ax, tr.arena_size_m, wall_lw=2.0, wall_colour="k", band_m=WALL_BAND_M)
    ax.plot(tr.x_m[0], tr.y_m[0], "r*", ms=10)
    exit_i = np.minimum(np.searchsorted(tr.t_s, m.exit_t_s), len(tr.t_s) - 1)
    ax.plot(tr.x_m[exit_i], tr.y_m[exit_i], "v", ms=5, color="tab:red", label="wall exits")
    if len(exit_i):
        ax.legend(fontsize=8, loc="upper right")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"Natural walk, {tr.t_s[-1] / 60:.0f} min: walks (blue), turns (green), "
                 "stops (dots)\n dotted: 4 cm wall band", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_distributions(path: Path, m: Measurements, rec: dict,
                        p: NaturalWalkParams) -> None:
    fig, axes = plt.subplots(2, 3, figsize=(13, 7.5))
    ax = axes[0, 0]
    cm = np.linspace(0, 35, 200)
    ax.hist(100 * m.walk_lengths_m, bins=12, density=True, alpha=0.6, label="complete")
    if len(m.censored_lengths_m):
        ax.hist(100 * m.censored_lengths_m, bins=12, density=True, histtype="step",
                label="censored (ended at a wall)")
    ax.plot(cm, stats.norm.pdf(cm, 100 * p.walk_length_mean_m, 100 * p.walk_length_sd_m),
            "k-", label="specified")
    fit = rec["straight_walk_length_m"]["measured"], rec["straight_walk_length_sd_m"]["measured"]
    if fit[0] is not None:
        ax.plot(cm, stats.norm.pdf(cm, 100 * fit[0], 100 * fit[1]), "r--", label="fitted")
    ax.axvline(100 * MAX_WALK_M, ls=":", color="0.4", label="fitted up to here")
    ax.set_xlabel("straight-walk length (cm)")
    ax.legend(fontsize=7)
    ax = axes[0, 1]
    deg = np.linspace(-180, 180, 361)
    ax.hist(np.degrees(m.turn_angles_rad), bins=np.arange(-180, 181, 20), density=True,
            alpha=0.6)
    ax.plot(deg, stats.vonmises.pdf(np.radians(deg), p.turn_kappa) * math.pi / 180, "k-",
            label=f"specified kappa {p.turn_kappa:g}")
    kappa = rec["turn_angle_kappa"]["measured"]
    if kappa is not None:
        ax.plot(deg, stats.vonmises.pdf(np.radians(deg), kappa) * math.pi / 180, "r--",
                label=f"fitted kappa {kappa:.2f}")
    for sign in (-1, 1):
        ax.axvline(sign * MIN_TURN_DEG, ls=":", color="0.4",
                   label="fitted beyond +-" + f"{MIN_TURN_DEG:g} deg" if sign > 0 else None)
    ax.set_xlabel("turn angle (deg, + CCW)")
    ax.legend(fontsize=7)
    ax = axes[0, 2]
    sec = np.linspace(0, 120, 241)
    ax.hist(m.stop_durations_s, bins=np.arange(0, 121, 10), density=True, alpha=0.6)
    lo = stats.norm.sf(0.0, p.stop_mean_s, p.stop_sd_s)
    ax.plot(sec, stats.norm.pdf(sec, p.stop_mean_s, p.stop_sd_s) / lo, "k-",
            label="specified N(36, 24) s > 0")
    fit = rec["stop_duration_s"]["measured"], rec["stop_duration_sd_s"]["measured"]
    if fit[0] is not None:
        ax.plot(sec, stats.norm.pdf(sec, *fit) / stats.norm.sf(MIN_STOP_S, *fit), "r--",
                label=f"fitted N({fit[0]:.0f}, {fit[1]:.0f}) s > {MIN_STOP_S:g}")
    ax.set_xlabel("stop duration (s)")
    ax.legend(fontsize=7)
    ax = axes[1, 0]
    deg = np.linspace(1, 180, 300)
    if len(m.departures_rad):
        ax.hist(np.degrees(m.departures_rad), bins=np.arange(0, 181, 15), density=True,
                alpha=0.6)
    ax.plot(deg, stats.lognorm.pdf(deg, math.log(p.departure_gsd),
                                   scale=p.departure_median_deg), "k-",
            label="specified (median 36.6, gsd 2.1)")
    fit = (rec["departure_angle_median_deg"]["measured"],
           rec["departure_angle_gsd"]["measured"])
    if fit[1] is not None and fit[1] > 1.0:
        ax.plot(deg, stats.lognorm.pdf(deg, math.log(fit[1]), scale=fit[0]), "r--",
                label=f"fitted (median {fit[0]:.1f}, gsd {fit[1]:.2f})")
    ax.axvline(MIN_DEPARTURE_DEG, ls=":", color="0.4", label="fitted from here")
    ax.set_xlabel("wall-departure angle beta (deg)")
    ax.legend(fontsize=7)
    ax = axes[1, 1]
    keys = ("turn_persistence", "stop_probability", "exit_probability")
    xs = np.arange(len(keys))
    ax.bar(xs - 0.2, [rec[k]["specified"] for k in keys], 0.4, label="specified", color="0.6")
    ax.bar(xs + 0.2, [rec[k]["measured"] or 0.0 for k in keys], 0.4, label="measured")
    ax.set_xticks(xs, ["P_persist", "P_stop", "P_exit"])
    for x, k in zip(xs, keys, strict=True):
        ax.annotate(f"n={rec[k]['n']}", (x + 0.2, (rec[k]["measured"] or 0.0) + 0.01),
                    ha="center", fontsize=7)
    ax.legend(fontsize=7)
    ax = axes[1, 2]
    share = rec["wall_following_share"]["measured"]
    ax.bar(["along walls", "elsewhere"], [share, 1 - share], color=["tab:orange", "tab:blue"])
    ax.set_ylabel("share of time")
    ax.set_ylim(0, 1)
    ax.set_title(f"thorax within {100 * WALL_BAND_M:.0f} cm of a wall", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
