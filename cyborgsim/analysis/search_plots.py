"""The search run's map (``map.png``): the top view with the path coloured by phase, the
detections and the victim report."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from controllers.explorer import FOUND, PHASE1, PHASE2, PHASE3_CHECK, PHASES, HumanSearch
from cyborgsim.analysis.top_view import BY_KIND, draw_arena
from cyborgsim.scenario.spec import Scenario

PHASE_COLOURS = {PHASE1: "tab:blue", PHASE2: "tab:orange", PHASE3_CHECK: "tab:red",
                 FOUND: "tab:green"}


def plot_map(path: Path, scenario: Scenario, table: np.ndarray, explorer: HumanSearch,
             summary: dict) -> None:
    """Top view: trajectory coloured by phase, walls/buildings, heat sources, detections and
    the victim report. ``table``: the run's rows (``SEARCH_COLUMNS``: time, true pose, the
    explorer's estimate, phase code)."""
    sx, sy = scenario.arena.size_m
    fig, ax = plt.subplots(figsize=(6.5, 6.5 * max(sy / sx, 0.6)))
    draw_arena(ax, (sx, sy), scenario.arena.boxes, scenario.arena.ramp,
               scenario.thermal.objects, BY_KIND)
    for code, phase in enumerate(PHASES):
        sel = table[:, 8] == code
        if sel.any():
            xy = np.where(sel[:, None], table[:, 1:3], np.nan)
            ax.plot(xy[:, 0], xy[:, 1], lw=1.3, color=PHASE_COLOURS[phase], label=f"{phase}")
    if len(table) and explorer.uses_tracking is False:
        ax.plot(table[:, 5], table[:, 6], lw=0.8, ls=":", color="0.4",
                label="IMU position estimate")
    for d in explorer.detections:
        c = "tab:orange" if d["phase"] == PHASE1 else "tab:red"
        ax.plot(d["x_m"], d["y_m"], "x", color=c, ms=5)
    if explorer.detections:
        ax.plot([], [], "x", color="tab:orange", label="Phase I trigger (own pose)")
        ax.plot([], [], "x", color="tab:red", label="Phase III frame (own pose)")
    report = explorer.report
    if report is not None and report["position_m"] is not None:
        ax.plot(*report["position_m"], "D", color="tab:green", ms=9, mec="k",
                label="reported victim")
        ax.plot([report["explorer_pose_m"][0], report["position_m"][0]],
                [report["explorer_pose_m"][1], report["position_m"][1]], "--", color="tab:green",
                lw=0.8)
    if len(table):
        ax.plot(table[0, 1], table[0, 2], "go", ms=6, mec="k")
        ax.plot(table[-1, 1], table[-1, 2], "ks", ms=5)
    ax.set_aspect("equal")
    ax.set_xlim(-sx / 2 - 0.05, sx / 2 + 0.05)
    ax.set_ylim(-sy / 2 - 0.05, sy / 2 + 0.05)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    err = summary["victim_error_m"]
    title = (f"{scenario.name} (seed {scenario.seed}): "
             + (f"found at {summary['time_to_find_s']:.0f} s, report error {err:.2f} m"
                if summary["found"] else
                ("confirmed a non-person" if summary["confirmed"] else "not found")))
    ax.set_title(title, fontsize=9)
    ax.legend(loc="best", fontsize=6.5)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
