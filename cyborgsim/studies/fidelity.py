"""Fidelity of the kinematic world against the hexapod physics (same controllers, insects, seeds).

One trial = world x behaviour x insect x seed: the insect starts at the centre of a 3 m x 3 m
arena (small enough that walls are met within minutes) with a heading drawn from the seed, and
walks ``minutes`` simulated minutes under the behaviour: ``natural`` (no controller) or an
exploration strategy (``controllers.exploration.Explorer`` driving the waypoint follower on
the tracking pose). The physics trial runs ``cyborgsim.runs.simulation.Simulation`` (MuJoCo, 100 Hz
controller); the kinematic one ``cyborgsim.worlds.kinematic.KinematicWorld``. The same controller
class, insect profile and seed number are used in both; the random streams cannot coincide
(the worlds draw at different instants), so distributions are compared, not paths.

Metrics, from each path resampled at 1 s: speed (m/s, per 1 s interval), moving speed (the
same over the intervals faster than ``STOP_SPEED_MPS``), turn rate (deg/s, |heading change|
per 1 s), stop share (share of intervals slower than ``STOP_SPEED_MPS``, one per trial),
coverage (% of the arena's 10 cm cells crossed by the end, one per trial), wall share
(share of time with the thorax within ``WALL_BAND_M`` of a wall, one per trial) and arrival
time (s from each destination's draw to the next, strategies only). Per behaviour and
pooled: the means in both worlds, the relative difference (kinematic - physics) / physics,
and a two-sample Mann-Whitney U test (scipy).

Per behaviour and world, ``motion_by_state``: the share of time in each of the insect's
states (``cyborgsim.worlds.kinematic.motion_state``: stimulated, or the natural walk's state)
and the
mean speed and yaw rate in it, the physics' from every 10 ms step (body sway included).

Wall pins (see ``cyborgsim.worlds.kinematic``): from the full-resolution path, a wall contact is an
entry of the thorax into ``WALL_CONTACT_BAND_M`` of a wall, and a pin a contact that lasts
``PIN_MIN_S`` or longer. The pin probability per stimulated contact is measured on the
physics trials of the strategies (stimulated throughout), and the kinematic trials are run
twice: with the body sliding along walls (the default world) and with that measured pin
probability (``kinematic_pin``), each compared with the physics.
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
from cyborgsim.analysis import coverage
from cyborgsim.body.profiles import LAB_COHORT_SIZE
from cyborgsim.runs.outputs import write_json
from cyborgsim.studies.record import (
    Study,
    insects_option,
    minutes_option,
    seed_option,
    trials_option,
)
from cyborgsim.studies.runner import RunnerConfig, Trial, run_trials
from cyborgsim.studies.strategies import BEHAVIOURS, check_behaviour, run_episode
from cyborgsim.worlds.kinematic import (
    WALL_CONTACT_BAND_M,
    KinematicArena,
    KinematicParams,
    motion_state,
)

ARENA_M = (3.0, 3.0)
START_M = (0.0, 0.0)
WALL_BAND_M = 0.06  # wall following holds the thorax ~2.5 cm from the wall
STOP_SPEED_MPS = 0.002  # slower over 1 s: stopped (a tenth of the natural walking speed)
PIN_MIN_S = 60.0  # a wall contact this long is a pin (walking along a 3 m wall takes ~2 min,
# but a stimulated insect is never left at a wall that long by the exploration controller)
METRICS = ("speed_mps", "moving_speed_mps", "turn_rate_dps", "stop_share", "coverage_pct",
           "wall_share", "arrival_time_s")
KINEMATIC_WORLDS = ("kinematic", "kinematic_pin")
TOLERANCE = 0.15


def _start_yaw(seed: int) -> float:
    return float(np.random.default_rng([seed, 0xE7]).uniform(-math.pi, math.pi))


def _physics_path(behaviour: str, seed: int, insect: int, minutes: float
                  ) -> tuple[np.ndarray, Explorer | None, dict[str, list[float]]]:
    """The physics trial: path rows (t, x, y, yaw) every 0.1 s, the controller, and per
    ``motion_state`` [time s, distance m, |turned| rad] from every 10 ms step."""
    from cyborgsim.runs.simulation import Simulation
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
    dt = sim.world.control_timestep_s
    n = round(minutes * 60.0 / dt)
    x0, y0, _, yaw0, _, _ = sim.true_pose(0)
    rows = [(0.0, x0, y0, yaw0)]
    motion: dict[str, list[float]] = {}
    brain = sim.rigs[0].brain
    for k in range(1, n + 1):
        state = motion_state(brain)  # what the brain drives during this step
        sim.step()
        x, y, _, yaw, _, _ = sim.true_pose(0)
        acc = motion.setdefault(state, [0.0, 0.0, 0.0])
        acc[0] += dt
        acc[1] += math.hypot(x - x0, y - y0)
        acc[2] += abs((yaw - yaw0 + math.pi) % (2.0 * math.pi) - math.pi)
        x0, y0, yaw0 = x, y, yaw
        if k % 10 == 0:
            rows.append((sim.time_s, x, y, yaw))
    return np.array(rows), explorer, motion


def fidelity_trial(params: dict) -> dict:
    """One trial (runner function): params world, behaviour, seed, insect, minutes."""
    t0 = time.process_time()
    b, seed, insect, minutes = (params["behaviour"], params["seed"], params["insect"],
                                params["minutes"])
    if params["world"] == "physics":
        path, explorer, motion = _physics_path(b, seed, insect, minutes)
    else:
        kp = KinematicParams(wall_pin_probability=params.get("wall_pin_probability", 0.0))
        _, ins, explorer = run_episode(b, seed, insect, minutes / 60.0, None, ARENA_M,
                                       START_M, params=kp)
        path, motion = np.array(ins.path), ins.motion
    return {**metrics(path, explorer), **wall_contacts(path), "motion_by_state": motion,
            "cpu_s": time.process_time() - t0,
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
    speed = np.hypot(np.diff(x), np.diff(y))
    moving = speed >= STOP_SPEED_MPS
    out = {"speed_mps": speed.tolist(), "moving_speed_mps": speed[moving].tolist(),
           "stop_share": [float(1.0 - moving.mean())],
           "turn_rate_dps": np.degrees(np.abs(np.diff(yaw))).tolist(),
           "coverage_pct": [float(coverage.coverage_pct(crossed, np.array([t[-1]]))[0])],
           "wall_share": [float(wall.mean())]}
    if explorer is not None:
        times = [d[0] for d in explorer.destinations]
        out["arrival_time_s"] = np.diff(times).tolist()
    return out


def wall_contacts(path: np.ndarray) -> dict:
    """Wall contacts and pins of one full-resolution path (rows t, x, y, yaw)."""
    half = (ARENA_M[0] / 2, ARENA_M[1] / 2)
    t = path[:, 0]
    band = np.minimum(half[0] - np.abs(path[:, 1]), half[1] - np.abs(path[:, 2])) \
        < WALL_CONTACT_BAND_M
    edges = np.diff(np.r_[0, band.astype(np.int8), 0])
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    lasted = t[np.minimum(ends, len(t) - 1)] - t[starts]
    return {"wall_contacts": len(starts), "wall_pins": int(np.sum(lasted >= PIN_MIN_S)),
            "pinned_s": float(lasted[lasted >= PIN_MIN_S].sum())}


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
    """Run both worlds (then the pinned kinematic world with the pin probability measured
    on the physics); write summary.json, paths.png and distributions.png."""
    for b in behaviours:
        check_behaviour(b)
    if not KinematicArena(ARENA_M).contains(*START_M):
        raise ValueError(f"start {START_M} m is outside the {ARENA_M} m arena")
    config = config or RunnerConfig()

    def jobs_of(worlds: tuple[str, ...], extra: dict) -> list[Trial]:
        return [Trial(f"{w}-{b}-i{k}-s{s}", {"world": w, "behaviour": b,
                                              "insect": k % LAB_COHORT_SIZE,
                                              "seed": seed * 1000 + 10 * k + s,
                                              "minutes": minutes, **extra})
                for w in worlds for b in behaviours for k in range(insects)
                for s in range(seeds)]

    t0 = time.perf_counter()
    jobs = jobs_of(("physics", "kinematic"), {})
    done = run_trials(fidelity_trial, jobs, out_dir / "trials", config, desc="fidelity")
    res = dict(done.results)
    stimulated = [res[j.key] for j in jobs if j.key in res and j.params["world"] == "physics"
                  and j.params["behaviour"] != "natural"]
    contacts = sum(r["wall_contacts"] for r in stimulated)
    pins = sum(r["wall_pins"] for r in stimulated)
    p_pin = pins / contacts if contacts else 0.0
    interrupted = done.interrupted
    runners = {"physics_and_kinematic": done.summary()}
    if not interrupted:
        pinned_jobs = jobs_of(("kinematic_pin",), {"wall_pin_probability": p_pin})
        done_pin = run_trials(fidelity_trial, pinned_jobs, out_dir / "trials", config,
                              desc="fidelity (pins)")
        res.update(done_pin.results)
        jobs += pinned_jobs
        interrupted = done_pin.interrupted
        runners["kinematic_pin"] = done_pin.summary()

    def values(w: str, b: str | None, m: str) -> list[float]:
        return [v for j in jobs if j.key in res and j.params["world"] == w
                and (b is None or j.params["behaviour"] == b) for v in res[j.key].get(m, [])]

    def compare_all(b: str | None) -> dict:
        entry = {}
        for m in METRICS:
            phys = values("physics", b, m)
            if phys:
                entry[m] = {w: _compare(phys, values(w, b, m)) for w in KINEMATIC_WORLDS
                            if values(w, b, m)}
        return entry

    def by_state(w: str, b: str) -> dict:
        total: dict[str, np.ndarray] = {}
        for j in jobs:
            if j.key in res and j.params["world"] == w and j.params["behaviour"] == b:
                for state, acc in res[j.key]["motion_by_state"].items():
                    total[state] = total.get(state, np.zeros(3)) + np.asarray(acc)
        t_all = sum(a[0] for a in total.values())
        return {state: {"time_share": a[0] / t_all, "speed_mps": a[1] / a[0],
                        "yaw_rate_dps": math.degrees(a[2] / a[0])}
                for state, a in sorted(total.items()) if a[0] > 0}

    def pin_counts(w: str) -> dict:
        rs = [res[j.key] for j in jobs if j.key in res and j.params["world"] == w
              and j.params["behaviour"] != "natural"]
        c, n = sum(r["wall_contacts"] for r in rs), sum(r["wall_pins"] for r in rs)
        return {"stimulated_wall_contacts": c, "pins": n,
                "pins_per_contact": n / c if c else None, "trials": len(rs),
                "trials_with_a_pin": sum(r["wall_pins"] > 0 for r in rs),
                "pinned_share_of_time": (sum(r["pinned_s"] for r in rs)
                                         / (len(rs) * minutes * 60.0)) if rs else None}

    summary: dict = {
        "protocol": {"arena_m": list(ARENA_M), "start_m": list(START_M), "minutes": minutes,
                     "insects": insects, "seeds_per_insect": seeds, "seed": seed,
                     "wall_band_m": WALL_BAND_M, "stop_speed_mps": STOP_SPEED_MPS,
                     "wall_contact_band_m": WALL_CONTACT_BAND_M, "pin_min_s": PIN_MIN_S,
                     "test": "two-sample Mann-Whitney U", "resample_s": 1.0},
        "wall_pin_probability_measured": p_pin,
        "wall_pins": {w: pin_counts(w) for w in ("physics", *KINEMATIC_WORLDS)},
        "runner": runners, "study_wall_clock_s": time.perf_counter() - t0,
        "behaviours": {b: compare_all(b) for b in behaviours},
        "motion_by_state": {b: {w: by_state(w, b) for w in ("physics", *KINEMATIC_WORLDS)}
                            for b in behaviours},
        "pooled": compare_all(None)}
    summary["cpu_s_per_trial"] = {
        w: float(np.mean(cpu)) for w in ("physics", *KINEMATIC_WORLDS)
        if (cpu := [res[j.key]["cpu_s"] for j in jobs if j.key in res
                    and j.params["world"] == w])}
    if interrupted:
        summary["interrupted"] = True
    write_json(out_dir / "summary.json", summary)
    _plot(out_dir, jobs, res, behaviours)
    return summary


def _plot(out_dir: Path, jobs: list[Trial], res: dict, behaviours: tuple[str, ...]) -> None:
    worlds = ("physics", *KINEMATIC_WORLDS)
    fig, axes = plt.subplots(len(worlds), len(behaviours),
                             figsize=(3.0 * len(behaviours), 3.0 * len(worlds)), squeeze=False)
    half = (ARENA_M[0] / 2, ARENA_M[1] / 2)
    for col, b in enumerate(behaviours):
        for row, w in enumerate(worlds):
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
        for w in worlds:
            v = [x for j in jobs if j.key in res and j.params["world"] == w
                 for x in res[j.key][m]]
            if v:
                ax.hist(v, bins=60, histtype="step", density=True, label=w)
        ax.set_xlabel(label)
        ax.legend()
    fig.tight_layout()
    fig.savefig(out_dir / "distributions.png", dpi=110)
    plt.close(fig)


STUDY = Study(
    "fidelity", "the same controllers, insects and seeds in the physics and the kinematic "
    "world (sliding along walls, and with the physics' wall pins): speed, turn rate, stops, "
    "coverage, wall share, arrival time",
    (seed_option(), insects_option(3), trials_option(2, "seeds per insect and behaviour"),
     minutes_option(10.0)),
    lambda out, o, runner: run_fidelity_study(out, o["minutes"], o["insects"], seeds=o["trials"],
                                              seed=o["seed"], config=runner),
    on_runner=True, bad_input=(ValueError,))
