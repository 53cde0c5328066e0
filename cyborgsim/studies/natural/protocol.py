"""Natural-walk study, the protocol: walk each insect (runner trials), analyse each walk where
it ran, pool, write summary.json and the plots."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from cyborgsim.body.brain import InsectBrain
from cyborgsim.body.natural_walk import DrawLog, NaturalWalk, NaturalWalkParams
from cyborgsim.body.profiles import InsectProfile, cohort
from cyborgsim.runs.outputs import write_json
from cyborgsim.schema import ScenarioError
from cyborgsim.studies.natural.fitting import realized_parameters, summarise
from cyborgsim.studies.natural.plots import PATH_EVERY, plot_distributions, plot_path
from cyborgsim.studies.natural.segmentation import (
    MIN_RUN_S,
    MIN_STOP_S,
    SMOOTH_S,
    TURNING_DPS,
    WALKING_SHARE,
    WALL_BAND_M,
    Measurements,
    Run,
    Trajectory,
    measure,
    pool_measurements,
)
from cyborgsim.studies.record import Study, insects_option, minutes_option, seed_option
from cyborgsim.studies.runner import RunnerConfig, Trial, TrialResults, run_trials
from cyborgsim.worlds.arenas import InsectArena
from cyborgsim.worlds.physics import InsectPlacement, PhysicsWorld


@dataclasses.dataclass(frozen=True)
class WalkTask:
    """One insect's natural walk: insect ``insect`` of a cohort of ``cohort_size`` (seed)."""

    minutes: float
    seed: int
    insect: int
    cohort_size: int
    arena_size_m: tuple[float, float]
    params: NaturalWalkParams


@dataclasses.dataclass(frozen=True)
class InsectWalk:
    """A simulated natural walk: the insect's index and profile, its trajectory, what its state
    machine drew and the loop's wall-clock time (s); ``interrupted``: Ctrl-C ended it early
    (the trajectory holds what was recorded)."""

    insect: int
    trajectory: Trajectory
    profile: InsectProfile
    drawn: DrawLog
    wall_clock_s: float
    interrupted: bool = False


def simulate_natural_walk(task: WalkTask) -> InsectWalk:
    """Walk one insect naturally from the arena centre, heading drawn from the seed."""
    profile = cohort(task.cohort_size, task.seed)[task.insect]
    behaviour_seed, brain_seed, start_seed = np.random.SeedSequence(
        [task.seed, 0x4E47, task.insect]).spawn(3)
    heading_deg = float(np.random.default_rng(start_seed).uniform(0.0, 360.0))
    world = PhysicsWorld(InsectArena(size_m=task.arena_size_m),
                         [InsectPlacement(x_m=0.0, y_m=0.0, yaw_deg=heading_deg)])
    walker = NaturalWalk(profile, np.random.default_rng(behaviour_seed), task.params)
    brain = InsectBrain(profile, walker, np.random.default_rng(brain_seed))
    n = round(task.minutes * 60.0 / world.control_timestep_s)
    pose = np.empty((n, 4))
    dt = world.control_timestep_s
    recorded, interrupted = 0, False
    start = time.perf_counter()
    try:
        while recorded < n:
            body = world.body_state(0)
            pose[recorded] = body.t_s, body.x_m, body.y_m, body.yaw_rad
            world.step([brain.step(body, dt)])
            recorded += 1
    except KeyboardInterrupt:
        interrupted = True
    elapsed = time.perf_counter() - start
    pose = pose[:recorded]
    trajectory = Trajectory(pose[:, 0], pose[:, 1], pose[:, 2], np.unwrap(pose[:, 3]),
                            (float(task.arena_size_m[0]), float(task.arena_size_m[1])))
    return InsectWalk(task.insect, trajectory, profile, walker.drawn, elapsed, interrupted)


def walk_task_params(task: WalkTask) -> dict:
    """A walk as the JSON parameters of a runner trial (what a trial file is checked against)."""
    return {"minutes": task.minutes, "seed": task.seed, "insect": task.insect,
            "cohort_size": task.cohort_size, "arena_size_m": list(task.arena_size_m),
            "params": dataclasses.asdict(task.params)}


def walk_task(params: dict) -> WalkTask:
    """The walk of a runner trial's parameters (``walk_task_params``' inverse)."""
    return WalkTask(params["minutes"], params["seed"], params["insect"], params["cohort_size"],
                    (float(params["arena_size_m"][0]), float(params["arena_size_m"][1])),
                    NaturalWalkParams(**params["params"]))


def simulate_cohort(tasks: list[WalkTask], trial: Callable[[dict], dict], trial_dir: Path,
                    config: RunnerConfig, desc: str) -> TrialResults:
    """Run ``trial`` (a module-level function of ``walk_task_params``, simulating and analysing
    one walk) for every walk on the study runner, keeping each finished one in ``trial_dir``;
    walks finished there by an earlier run with the same parameters are reused. ``results``
    in task order; ``interrupted``: Ctrl-C or SIGTERM stopped the run."""
    trials = [Trial(f"insect-{task.insect:03d}", walk_task_params(task)) for task in tasks]
    return run_trials(trial, trials, trial_dir, config, desc)


def cohort_tasks(minutes: float, seed: int, insects: int, arena_size_m: tuple[float, float],
                 params: NaturalWalkParams) -> list[WalkTask]:
    return [WalkTask(minutes, seed, k, insects, arena_size_m, params) for k in range(insects)]



BOOL_FIELDS = ("decision_stopped", "same_way", "stop_in_band")


@dataclasses.dataclass(frozen=True)
class InsectResult:
    """What one insect's walk shows; the first insect's trajectory is kept for its plot, one
    sample in ``PATH_EVERY``."""

    insect: int
    measurements: Measurements
    profile: InsectProfile
    drawn: DrawLog
    simulated_s: float
    wall_clock_s: float
    path: Trajectory | None


def natural_trial(params: dict) -> dict:
    """Runner trial of the natural study: one walk (``walk_task_params``), measured where it
    ran; the ``InsectResult`` as JSON (``insect_result`` reads it back)."""
    walk = simulate_natural_walk(walk_task(params))
    tr = walk.trajectory
    m = measure(tr)
    result = {"insect": walk.insect, "measurements": _measurements_json(m),
              "profile": dataclasses.asdict(walk.profile),
              "drawn": {k: [v.item() if isinstance(v, np.generic) else v for v in values]
                        for k, values in dataclasses.asdict(walk.drawn).items()},
              "simulated_s": float(len(tr.t_s) * tr.dt_s), "wall_clock_s": walk.wall_clock_s,
              "path": None}
    if walk.insect == 0:
        result["path"] = {name: getattr(tr, name)[::PATH_EVERY].tolist()
                          for name in ("t_s", "x_m", "y_m", "yaw_rad")}
        result["path"]["arena_size_m"] = list(tr.arena_size_m)
    return result


def insect_result(found: dict) -> InsectResult:
    """An ``InsectResult`` from ``natural_trial``'s JSON."""
    path = found["path"]
    trajectory = None
    if path is not None:
        trajectory = Trajectory(*(np.array(path[name], dtype=float)
                                  for name in ("t_s", "x_m", "y_m", "yaw_rad")),
                                arena_size_m=(path["arena_size_m"][0], path["arena_size_m"][1]))
    return InsectResult(found["insect"], _measurements_from_json(found["measurements"]),
                        InsectProfile(**found["profile"]), DrawLog(**found["drawn"]),
                        found["simulated_s"], found["wall_clock_s"], trajectory)


def _measurements_json(m: Measurements) -> dict:
    """Measurements as JSON: runs as [label, i0, i1], the wall band as run lengths."""
    out: dict = {}
    for field in dataclasses.fields(Measurements):
        value = getattr(m, field.name)
        if field.name == "runs":
            out["runs"] = [[r.label, r.i0, r.i1] for r in value]
        elif field.name == "in_band":
            out["in_band_run_lengths"] = _run_lengths(value)
        elif isinstance(value, np.ndarray):
            out[field.name] = value.tolist()
        else:
            out[field.name] = value
    return out


def _measurements_from_json(found: dict) -> Measurements:
    values: dict = {}
    for field in dataclasses.fields(Measurements):
        if field.name == "runs":
            values["runs"] = [Run(label, i0, i1) for label, i0, i1 in found["runs"]]
        elif field.name == "in_band":
            values["in_band"] = _from_run_lengths(found["in_band_run_lengths"])
        elif field.name in ("wall_distance_m", "exits"):
            values[field.name] = found[field.name]
        else:
            values[field.name] = np.array(found[field.name],
                                          dtype=bool if field.name in BOOL_FIELDS else float)
    return Measurements(**values)


def _run_lengths(flags: np.ndarray) -> list[int]:
    """Lengths of the alternating runs of a bool array, the first one of False (maybe 0)."""
    edges = np.flatnonzero(np.diff(flags.astype(np.int8))) + 1
    bounds = np.concatenate([[0], edges, [len(flags)]])
    lengths = np.diff(bounds).tolist()
    return [0, *lengths] if len(flags) and flags[0] else lengths


def _from_run_lengths(lengths: list[int]) -> np.ndarray:
    return np.repeat(np.arange(len(lengths)) % 2 == 1, lengths)


def run_natural_study(out_dir: Path, minutes: float = 30.0, seed: int = 0, insects: int = 4,
                      arena_size_m: tuple[float, float] = (1.0, 1.0),
                      runner: RunnerConfig | None = None) -> dict:
    """Walk each insect of the seed's cohort ``minutes`` (runner trials, kept in
    ``out_dir/trials``), recover the FSM parameters from the trajectories, pooled, and write
    summary.json and plots."""
    params = NaturalWalkParams()
    tasks = cohort_tasks(minutes, seed, insects, arena_size_m, params)
    start = time.perf_counter()
    done = simulate_cohort(tasks, natural_trial, out_dir / "trials", runner or RunnerConfig(),
                           "natural walks")
    results = [insect_result(found) for found in done.results.values()]
    interrupted = done.interrupted
    elapsed = time.perf_counter() - start
    if not results:
        raise KeyboardInterrupt  # nothing recorded: leave no output folder
    m = pool_measurements([r.measurements for r in results])
    speeds = [(float(np.mean(r.measurements.walk_speeds_mps)), r.profile.natural_speed_mps)
              for r in results if len(r.measurements.walk_speeds_mps)]
    recovered = summarise(m, params, speeds)
    drawn = DrawLog()
    for r in results:
        drawn.extend(r.drawn)
    for key, value in realized_parameters(drawn).items():
        entry = recovered[key]
        entry["realized"] = value
        if value and entry["measured"] is not None:
            entry["error_vs_realized"] = (entry["measured"] - value) / value
    simulated = sum(r.simulated_s for r in results)
    loop_s = sum(r.wall_clock_s for r in results)
    summary = {
        "protocol": {
            "minutes_per_insect": minutes, "seed": seed, "insects": insects,
            "arena_size_m": list(arena_size_m),
            "start": "arena centre, random heading", "record": "true thorax pose at 100 Hz",
            "labels": f"turning: |yaw rate| over {SMOOTH_S} s > {TURNING_DPS} deg/s; walking: "
                      f"speed over {SMOOTH_S} s > {WALKING_SHARE} x median walking speed; "
                      f"runs < {MIN_RUN_S} s merged; stops: still >= {MIN_STOP_S} s",
            "wall_band_m": WALL_BAND_M,
            "pooling": "each insect's walk analysed alone; decisions, walks, stops and exits "
                       "pooled",
            "realized": "the parameters of what the state machines drew in this run (logged "
                        "by them, never read by the analysis): the sample the analysis should "
                        "recover; error_vs_realized = the analysis's own error",
        },
        "interrupted": interrupted,
        "insects_completed": len(results),
        "simulated_s": simulated,
        "real_time_factor": simulated / loop_s,
        "wall_clock_s": elapsed,
        "runner": done.summary(),
        "recovered_all": all(v.get("recovered", True) for v in recovered.values()),
        "consistent_all": all(v.get("consistent_with_specified", True)
                              for v in recovered.values()),
        "precise_all": all(v.get("precise_enough", True) for v in recovered.values()),
        **recovered,
        "per_insect": [{"insect": r.profile.name, "simulated_s": r.simulated_s,
                        "wall_share": float(np.mean(r.measurements.in_band)),
                        "free_decisions": len(r.measurements.turn_angles_rad),
                        "exits": r.measurements.exits} for r in results],
    }
    write_json(out_dir / "summary.json", summary)
    first = results[0]
    if first.path is not None:
        plot_path(out_dir / "path.png", first.path, first.measurements)
    plot_distributions(out_dir / "distributions.png", m, recovered, params)
    return summary


MIN_MINUTES = 1.0 / 60.0  # the shortest walk analysed: its 0.3 s windows and 1 s stop floor


def check_minutes(options: dict[str, object]) -> dict[str, object]:
    """Refuse walks too short to analyse (before a cluster starts)."""
    if options["minutes"] < MIN_MINUTES:
        raise ScenarioError(f"study natural: --minutes {options['minutes']:g} is too short to "
                            f"analyse; allowed: >= {MIN_MINUTES:.4f} (1 s per insect)")
    return options


STUDY = Study(
    "natural", "natural-walk state machine parameters recovered from simulated walks",
    (seed_option(), minutes_option(30.0), insects_option(4)),
    lambda out, o, runner: run_natural_study(out, minutes=o["minutes"], seed=o["seed"],
                                             insects=o["insects"], runner=runner),
    on_runner=True, check=check_minutes)
