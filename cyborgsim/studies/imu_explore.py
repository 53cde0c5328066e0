"""IMU-only exploration on the hexapod physics (SPEC section 8), trials on the runner.

Region: a 2.0 m x 3.0 m walled arena = 600 cells of 10 cm x 10 cm; a cell counts as covered
once crossed. Each insect is first calibrated (``cyborgsim.studies.imu.calibrate``: 5 s free
walk on the floor, gain of the improved variance estimator and its pitch offset), then runs
``trials`` trials of ``minutes`` each, from the centre with a heading drawn per trial, no
tracking: the backpack's ``Explorer`` draws Levy-walk destinations (``controllers.exploration``)
from the pose of its own IMU estimator (``ImprovedVarianceEstimator``, 2D, started from the
known start position; heading from the IMU orientation) and the waypoint follower steers on
that estimate; the wall rule uses the arena rectangle as on-board map. The improved estimator
is used because the linear law (plain) calibrated on a slow free walk over-reads stimulated
runs several times (see ``controllers.localization``).

Reported: coverage (% of the 600 cells) against time from the true thorax path, beside the
coverage the insect believes from its IMU path (estimate points outside the region cover
nothing), and the final position error of the estimate.
"""

from __future__ import annotations

import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from controllers.exploration import Explorer, ImuPose
from controllers.localization import ImprovedVarianceEstimator
from cyborgsim.analysis import coverage
from cyborgsim.analysis.top_view import draw_arena
from cyborgsim.runs.outputs import write_json
from cyborgsim.studies.record import (
    Study,
    insects_option,
    minutes_option,
    seed_option,
    trials_option,
)
from cyborgsim.studies.runner import RunnerConfig, Trial, run_trials

ARENA_M = (2.0, 3.0)
CELL_M = 0.1
CURVE_STEP_S = 10.0
BOUNDS_M = (-ARENA_M[0] / 2, -ARENA_M[1] / 2, ARENA_M[0] / 2, ARENA_M[1] / 2)


def calibration_trial(params: dict) -> dict:
    """Runner function: calibrate insect ``insect`` on the floor (seed ``seed``)."""
    from cyborgsim.studies.imu import calibrate

    return calibrate(params["insect"], params["seed"], "floor")["improved"]


def explore_trial(params: dict) -> dict:
    """Runner function: one IMU-steered Levy exploration on the physics."""
    from cyborgsim.runs.simulation import Simulation
    from cyborgsim.studies.imu import _insect, _scenario

    t0 = time.process_time()
    seed, minutes = params["seed"], params["minutes"]
    yaw_deg = float(np.random.default_rng([seed, 0xE7]).uniform(-180.0, 180.0))
    data = {"name": "imu-explore", "duration_s": minutes * 60.0, "seed": seed,
            "arena": {"size_m": list(ARENA_M)},
            "insects": [_insect(params["insect"], 0.0, 0.0, yaw_deg, "natural")]}
    estimator = ImprovedVarianceEstimator(gain=params["gain"], mode="2d",
                                          pitch_offset_rad=params["pitch_offset_rad"])
    explorer = Explorer("levy", BOUNDS_M, np.random.default_rng([seed, 0xC7]),
                        pose=ImuPose(estimator, (0.0, 0.0)))
    sim = Simulation(_scenario("imu-explore", data), controllers=[explorer])
    n = round(minutes * 60.0 / sim.world.control_timestep_s)
    x0, y0 = sim.true_pose(0)[:2]
    truth, belief = [(0.0, x0, y0)], [(0.0, 0.0, 0.0)]
    for k in range(1, n + 1):
        sim.step()
        if k % 10 == 0:
            x, y = sim.true_pose(0)[:2]
            truth.append((sim.time_s, x, y))
            pose = explorer.last_pose
            belief.append((sim.time_s, pose.x_m, pose.y_m))
    truth_a, belief_a = np.array(truth), np.array(belief)
    times = np.arange(0.0, minutes * 60.0 + 1e-9, CURVE_STEP_S)
    believed = coverage.first_visits(belief_a, BOUNDS_M, CELL_M, drop_outside=True)
    true_cov = coverage.coverage_pct(coverage.first_visits(truth_a, BOUNDS_M, CELL_M), times)
    stride = 10  # 1 s
    return {"curve_t_s": times.tolist(), "true_coverage_pct": true_cov.tolist(),
            "believed_coverage_pct": coverage.coverage_pct(believed, times).tolist(),
            "final_error_m": float(np.hypot(*(truth_a[-1, 1:] - belief_a[-1, 1:]))),
            "true_distance_m": float(np.hypot(np.diff(truth_a[:, 1]),
                                              np.diff(truth_a[:, 2])).sum()),
            "imu_distance_m": estimator.distance_m,
            "destinations": len(explorer.destinations),
            "truth": truth_a[::stride].round(4).tolist(),
            "belief": belief_a[::stride].round(4).tolist(),
            "cpu_s": time.process_time() - t0}


def run_imu_explore_study(out_dir: Path, insects: int = 3, trials: int = 3,
                          minutes: float = 10.0, seed: int = 0,
                          config: RunnerConfig | None = None) -> dict:
    if not (insects >= 1 and trials >= 1 and minutes > 0):
        raise ValueError(f"need insects >= 1, trials >= 1, minutes > 0; got {insects}, "
                         f"{trials}, {minutes}")
    config = config or RunnerConfig()
    t0 = time.perf_counter()
    cal_jobs = [Trial(f"calibration-i{k}", {"insect": k, "seed": seed}) for k in range(insects)]
    cal = run_trials(calibration_trial, cal_jobs, out_dir / "trials" / "calibration", config,
                     desc="calibration")
    if cal.interrupted:
        return {"interrupted": True}
    jobs = [Trial(f"levy-i{k}-t{t}", {
        "insect": k, "seed": seed * 1000 + 10 * k + t, "minutes": minutes,
        "gain": cal.results[f"calibration-i{k}"]["gain"],
        "pitch_offset_rad": cal.results[f"calibration-i{k}"]["pitch_offset_rad"]})
        for k in range(insects) for t in range(trials)]
    done = run_trials(explore_trial, jobs, out_dir / "trials" / "explore", config,
                      desc="imu-explore")
    res = [done.results[j.key] for j in jobs if j.key in done.results]
    summary: dict = {
        "protocol": {"region_m": list(ARENA_M), "cells": round(ARENA_M[0] * ARENA_M[1]
                                                              / CELL_M ** 2),
                     "cell_m": CELL_M, "insects": insects, "trials_per_insect": trials,
                     "minutes": minutes, "seed": seed, "strategy": "levy",
                     "estimator": "improved (2d)", "tracking": False,
                     "coverage": "cells crossed (true path) / cells crossed by the IMU path "
                                 "inside the region (believed)"},
        "runner": {"calibration": cal.summary(), "explore": done.summary()},
        "study_wall_clock_s": time.perf_counter() - t0,
        "calibration": cal.results}
    if res:
        t = res[0]["curve_t_s"]
        for name in ("true", "believed"):
            c = np.array([r[f"{name}_coverage_pct"] for r in res])
            summary[f"{name}_coverage_pct_at_min"] = {
                str(m): {"mean": float(c[:, i].mean()), "sd": float(c[:, i].std(ddof=1))
                         if len(c) > 1 else 0.0}
                for m in (1, 2, 5, 10) if m * 60.0 <= minutes * 60.0 + 1e-9
                for i in [int(np.searchsorted(t, m * 60.0 - 1e-6))]}
        summary["final_error_m"] = {"mean": float(np.mean([r["final_error_m"] for r in res])),
                                    "max": float(np.max([r["final_error_m"] for r in res]))}
        summary["distance_error_pct"] = float(np.mean(
            [100.0 * abs(r["imu_distance_m"] - r["true_distance_m"]) / r["true_distance_m"]
             for r in res]))
        summary["cpu_s_per_trial"] = float(np.mean([r["cpu_s"] for r in res]))
        _plot(out_dir, res)
    if done.interrupted:
        summary["interrupted"] = True
    write_json(out_dir / "summary.json", summary)
    return summary


def _plot(out_dir: Path, res: list[dict]) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    t = np.array(res[0]["curve_t_s"]) / 60.0
    for name, colour in (("true", "C0"), ("believed", "C1")):
        c = np.array([r[f"{name}_coverage_pct"] for r in res])
        m, s = c.mean(axis=0), c.std(axis=0, ddof=1) if len(c) > 1 else np.zeros(len(t))
        axes[0].plot(t, m, colour, label=f"{name} (mean +- sd)")
        axes[0].fill_between(t, m - s, m + s, color=colour, alpha=0.2)
    axes[0].set_xlabel("time (min)")
    axes[0].set_ylabel("coverage (% of 600 cells)")
    axes[0].legend()
    axes[0].set_title("IMU-steered Levy exploration")
    truth, belief = np.array(res[0]["truth"]), np.array(res[0]["belief"])
    axes[1].plot(truth[:, 1], truth[:, 2], lw=0.8, label="true path")
    axes[1].plot(belief[:, 1], belief[:, 2], lw=0.8, label="IMU estimate")
    draw_arena(axes[1], ARENA_M, wall_lw=1.0, wall_colour="k")
    axes[1].set_aspect("equal")
    axes[1].legend(fontsize=8)
    axes[1].set_title("trial 0: path and its estimate")
    fig.tight_layout()
    fig.savefig(out_dir / "imu_explore.png", dpi=120)
    plt.close(fig)


STUDY = Study(
    "imu-explore", "SPEC 8: IMU-steered Levy exploration on the physics, true vs believed "
    "coverage of 600 cells",
    (seed_option(), insects_option(3), trials_option(3, "trials per insect"),
     minutes_option(10.0)),
    lambda out, o, runner: run_imu_explore_study(out, o["insects"], o["trials"], o["minutes"],
                                                 o["seed"], runner),
    on_runner=True, bad_input=(ValueError,))
