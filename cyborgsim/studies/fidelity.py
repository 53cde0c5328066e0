"""Fidelity of the kinematic world against the hexapod physics (same controllers, insects, seeds).

One trial = world x behaviour x insect x seed: the insect starts at the centre of a 3 m x 3 m
arena (small enough that walls are met within minutes) with a heading drawn from the seed, and
walks ``minutes`` simulated minutes under the behaviour: ``natural`` (no controller) or an
exploration strategy (``controllers.exploration.Explorer`` driving the waypoint follower on
the tracking pose). The physics trial runs ``cyborgsim.simulation.Simulation`` (MuJoCo, 100 Hz
controller); the kinematic one ``cyborgsim.kinematic.KinematicWorld``. The same controller
class, insect profile and seed number are used in both; the random streams cannot coincide
(the worlds draw at different instants), so distributions are compared, not paths.

Metrics, from each path resampled at 1 s: speed (m/s, per 1 s interval), turn rate (deg/s,
|heading change| per 1 s), coverage (% of the arena's 10 cm cells crossed by the end, one per
trial), wall share (share of time with the thorax within ``WALL_BAND_M`` of a wall, one per
trial) and arrival time (s from each destination's draw to the next, strategies only).
Per behaviour and pooled: the means in both worlds, the relative difference
(kinematic - physics) / physics, and a two-sample Mann-Whitney U test (scipy).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from scipy import stats

from controllers.exploration import Explorer
from cyborgsim.insect import LAB_COHORT_SIZE
from cyborgsim.kinematic import KinematicArena
from cyborgsim.outputs import write_json
from cyborgsim.studies import coverage
from cyborgsim.studies.runner import RunnerConfig, Trial, run_trials
from cyborgsim.studies.strategies import BEHAVIOURS, check_behaviour, run_episode

ARENA_M = (3.0, 3.0)
START_M = (0.0, 0.0)
WALL_BAND_M = 0.06  # wall following holds the thorax ~2.5 cm from the wall
METRICS = ("speed_mps", "turn_rate_dps", "coverage_pct", "wall_share", "arrival_time_s")
TOLERANCE = 0.15


def _start_yaw(seed: int) -> float:
    return float(np.random.default_rng([seed, 0xE7]).uniform(-math.pi, math.pi))


def _physics_path(behaviour: str, seed: int, insect: int, minutes: float
                  ) -> tuple[np.ndarray, Explorer | None]:
    from cyborgsim.simulation import Simulation
    from cyborgsim.studies.imu import _insect, _scenario

    data = {"name": "fidelity", "duration_s": minutes * 60.0, "seed": seed,
            "arena": {"size_m": list(ARENA_M)},
            "insects": [_insect(insect, START_M[0], START_M[1],
                                math.degrees(_start_yaw(seed)), "natural", tracking=True)]}
    half = (ARENA_M[0] / 2, ARENA_M[1] / 2)
    explorer = None
    if behaviour != "natural":
        explorer = Explorer(behaviour, (-half[0], -half[1], half[0], half[1]),
                            np.random.default_rng([seed, 0xC7]))
    sim = Simulation(_scenario("fidelity", data), controllers=[explorer])
    n = round(minutes * 60.0 / sim.world.control_timestep_s)
    rows = [(0.0, *sim.true_pose(0)[:2], sim.true_pose(0)[3])]
    for k in range(1, n + 1):
        sim.step()
        if k % 10 == 0:
            x, y, _, yaw, _, _ = sim.true_pose(0)
            rows.append((sim.time_s, x, y, yaw))
    return np.array(rows), explorer


def fidelity_trial(params: dict) -> dict:
    """One trial (runner function): params world, behaviour, seed, insect, minutes."""
    t0 = time.process_time()
    b, seed, insect, minutes = (params["behaviour"], params["seed"], params["insect"],
                                params["minutes"])
    if params["world"] == "physics":
        path, explorer = _physics_path(b, seed, insect, minutes)
    else:
        _, ins, explorer = run_episode(b, seed, insect, minutes / 60.0, None, ARENA_M,
                                       START_M)
        path = np.array(ins.path)
    return {**metrics(path, explorer), "cpu_s": time.process_time() - t0,
            "path": path[np.searchsorted(path[:, 0], np.arange(0.0, path[-1, 0], 2.0)),
                         :3].round(4).tolist()}


def metrics(path: np.ndarray, explorer: Explorer | None) -> dict:
    """The compared metrics of one path (rows t, x, y, yaw)."""
    t = np.arange(0.0, path[-1, 0] + 1e-9, 1.0)
    x, y = np.interp(t, path[:, 0], path[:, 1]), np.interp(t, path[:, 0], path[:, 2])
    yaw = np.interp(t, path[:, 0], np.unwrap(path[:, 3]))
    half = (ARENA_M[0] / 2, ARENA_M[1] / 2)
    wall = np.minimum(half[0] - np.abs(x), half[1] - np.abs(y)) < WALL_BAND_M
    crossed = coverage.first_visits(path, (-half[0], -half[1], half[0], half[1]))
    out = {"speed_mps": np.hypot(np.diff(x), np.diff(y)).tolist(),
           "turn_rate_dps": np.degrees(np.abs(np.diff(yaw))).tolist(),
           "coverage_pct": [float(coverage.coverage_pct(crossed, np.array([t[-1]]))[0])],
           "wall_share": [float(wall.mean())]}
    if explorer is not None:
        times = [d[0] for d in explorer.destinations]
        out["arrival_time_s"] = np.diff(times).tolist()
    return out


def _compare(phys: list[float], kin: list[float]) -> dict:
    if len(phys) < 2 or len(kin) < 2:
        return {"physics_mean": float(np.mean(phys)) if phys else None,
                "kinematic_mean": float(np.mean(kin)) if kin else None, "n": [len(phys),
                                                                              len(kin)]}
    pm, km = float(np.mean(phys)), float(np.mean(kin))
    test = stats.mannwhitneyu(phys, kin)
    rel = (km - pm) / pm if pm != 0 else None
    return {"physics_mean": pm, "kinematic_mean": km, "relative_difference": rel,
            "within_15pct": rel is not None and abs(rel) <= TOLERANCE,
            "mannwhitney_p": float(test.pvalue), "n": [len(phys), len(kin)]}


def run_fidelity_study(out_dir: Path, minutes: float = 10.0, insects: int = 3, seeds: int = 1,
                       seed: int = 0, config: RunnerConfig | None = None,
                       behaviours: tuple[str, ...] = BEHAVIOURS) -> dict:
    for b in behaviours:
        check_behaviour(b)
    if not KinematicArena(ARENA_M).contains(*START_M):
        raise ValueError(f"start {START_M} m is outside the {ARENA_M} m arena")
    jobs = [Trial(f"{w}-{b}-i{k}-s{s}", {"world": w, "behaviour": b, "insect": k % LAB_COHORT_SIZE,
                                         "seed": seed * 1000 + 10 * k + s, "minutes": minutes})
            for w in ("physics", "kinematic") for b in behaviours for k in range(insects)
            for s in range(seeds)]
    t0 = time.perf_counter()
    done = run_trials(fidelity_trial, jobs, out_dir / "trials", config or RunnerConfig(),
                      desc="fidelity")
    res = done.results
    summary: dict = {
        "protocol": {"arena_m": list(ARENA_M), "start_m": list(START_M), "minutes": minutes,
                     "insects": insects, "seeds_per_insect": seeds, "seed": seed,
                     "wall_band_m": WALL_BAND_M, "test": "two-sample Mann-Whitney U",
                     "resample_s": 1.0},
        "runner": done.summary(), "study_wall_clock_s": time.perf_counter() - t0,
        "behaviours": {}, "pooled": {}}
    pooled: dict = {m: {"physics": [], "kinematic": []} for m in METRICS}
    for b in behaviours:
        entry = {}
        for m in METRICS:
            vals = {w: [v for j in jobs if j.key in res and j.params["world"] == w
                        and j.params["behaviour"] == b for v in res[j.key].get(m, [])]
                    for w in ("physics", "kinematic")}
            if vals["physics"] or vals["kinematic"]:
                entry[m] = _compare(vals["physics"], vals["kinematic"])
                for w in vals:
                    pooled[m][w].extend(vals[w])
        summary["behaviours"][b] = entry
    summary["pooled"] = {m: _compare(v["physics"], v["kinematic"]) for m, v in pooled.items()}
    summary["cpu_s_per_trial"] = {w: float(np.mean([res[j.key]["cpu_s"] for j in jobs
                                                    if j.key in res and j.params["world"] == w]))
                                  for w in ("physics", "kinematic")}
    if done.interrupted:
        summary["interrupted"] = True
    write_json(out_dir / "summary.json", summary)
    _plot(out_dir, jobs, res, behaviours)
    return summary


def _plot(out_dir: Path, jobs: list[Trial], res: dict, behaviours: tuple[str, ...]) -> None:
    fig, axes = plt.subplots(2, len(behaviours), figsize=(3.0 * len(behaviours), 6.0),
                             squeeze=False)
    half = (ARENA_M[0] / 2, ARENA_M[1] / 2)
    for col, b in enumerate(behaviours):
        for row, w in enumerate(("physics", "kinematic")):
            ax = axes[row, col]
            ex = [res[j.key] for j in jobs if j.key in res and j.params["world"] == w
                  and j.params["behaviour"] == b]
            if ex:
                p = np.array(ex[0]["path"])
                ax.plot(p[:, 1], p[:, 2], lw=0.6)
            ax.set_xlim(-half[0], half[0])
            ax.set_ylim(-half[1], half[1])
            ax.set_aspect("equal")
            ax.set_title(f"{b} / {w}", fontsize=9)
    fig.tight_layout()
    fig.savefig(out_dir / "paths.png", dpi=110)
    plt.close(fig)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, m, label in ((axes[0], "speed_mps", "speed (m/s, 1 s)"),
                         (axes[1], "turn_rate_dps", "turn rate (deg/s, 1 s)")):
        for w in ("physics", "kinematic"):
            v = [x for j in jobs if j.key in res and j.params["world"] == w
                 for x in res[j.key][m]]
            if v:
                ax.hist(v, bins=60, histtype="step", density=True, label=w)
        ax.set_xlabel(label)
        ax.legend()
    fig.tight_layout()
    fig.savefig(out_dir / "distributions.png", dpi=110)
    plt.close(fig)
