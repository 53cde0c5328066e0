"""Plain vs predictive steering on ``scenario waypoints`` (SPEC section 5).

Each trial runs the waypoints scenario file (its arena, start and waypoints) for one insect of
the cohort and one seed, once with each steering mode (``controllers.navigation``); the pair
shares insect, seed and start. Reported per mode: waypoints reached, arrival times, time to
the last waypoint, stimuli delivered (by channel) and stimulation time, true path length,
and the learned latency and turn rate. Trials run on the shared study runner.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

from controllers.navigation import MODES
from cyborgsim.runs.backpacks import build_simulation
from cyborgsim.runs.outputs import write_json
from cyborgsim.scenario import loader as scenario_mod
from cyborgsim.studies.record import Study, insects_option, seed_option, trials_option
from cyborgsim.studies.runner import RunnerConfig, Trial, run_trials

SCENARIO = "waypoints"


def steering_trial(params: dict) -> dict:
    """One insect, one seed, one mode on the waypoints scenario."""
    cpu0 = time.process_time()
    base = scenario_mod.load(params["scenario"])
    insect = base.insects[0]
    spec = insect.controller
    insect = dataclasses.replace(
        insect, profile=dataclasses.replace(insect.profile, index=params["insect"]),
        controller=dataclasses.replace(spec, navigator=dataclasses.replace(
            spec.navigator, mode=params["mode"])))
    scenario = dataclasses.replace(base, seed=params["seed"], insects=(insect, *base.insects[1:]))
    sim = build_simulation(scenario)
    follower = sim.rigs[0].controller
    n = round(scenario.duration_s / sim.world.control_timestep_s)
    xy = [sim.true_pose(0)[:2]]
    for k in range(1, n + 1):
        sim.step()
        if k % 10 == 0:
            xy.append(sim.true_pose(0)[:2])
        if follower.done:
            break
    xy.append(sim.true_pose(0)[:2])
    path = float(np.linalg.norm(np.diff(np.array(xy), axis=0), axis=1).sum())
    steering = follower.steering.describe()
    return {"mode": params["mode"], "insect": params["insect"], "seed": params["seed"],
            "reached": follower.index, "waypoints": len(follower.waypoints_m),
            "arrival_times_s": follower.arrival_times_s,
            "finish_s": follower.arrival_times_s[-1] if follower.done else None,
            "stimuli_delivered": sim.rigs[0].delivered, "issued": steering["issued"],
            "stimulation_s": steering["stimulation_s"], "path_length_m": path,
            "learned_latency_s": steering["latency_s"],
            "learned_turn_rate_dps": steering["turn_rate_dps"],
            "cpu_s": time.process_time() - cpu0}


def _stats(values: list[float]) -> dict:
    arr = np.array([v for v in values if v is not None], dtype=float)
    return {"mean": float(arr.mean()) if arr.size else None,
            "sd": float(arr.std(ddof=1)) if arr.size > 1 else None, "n": int(arr.size)}


def run_steering_study(out_dir: Path, insects: int = 3, trials: int = 3, seed: int = 0,
                       runner: RunnerConfig | None = None,
                       scenario_name: str = SCENARIO) -> dict:
    """Both modes on ``insects`` x ``trials`` seeds; writes summary.json."""
    specs = [Trial(f"{mode}-insect{k}-{t:02d}",
                   {"mode": mode, "insect": k, "seed": seed * 1000 + t,
                    "scenario": scenario_name})
             for mode in MODES for k in range(insects) for t in range(trials)]
    done = run_trials(steering_trial, specs, out_dir / "trials", runner or RunnerConfig(),
                      desc="steering trials")
    summary: dict = {"scenario": scenario_name, "insects": insects, "trials_per_insect": trials,
                     "seed": seed, "runner": done.summary(), "interrupted": done.interrupted}
    for mode in MODES:
        rows = [done.results[s.key] for s in specs
                if s.params["mode"] == mode and s.key in done.results]
        summary[mode] = {
            "runs": len(rows),
            "all_reached": sum(r["reached"] == r["waypoints"] for r in rows),
            "finish_s": _stats([r["finish_s"] for r in rows]),
            "stimuli_delivered": _stats([r["stimuli_delivered"] for r in rows]),
            "turn_stimuli": _stats([r["issued"]["left"] + r["issued"]["right"] for r in rows]),
            "stimulation_s": _stats([r["stimulation_s"] for r in rows]),
            "path_length_m": _stats([r["path_length_m"] for r in rows]),
            "learned_latency_s": _stats([r["learned_latency_s"] for r in rows]),
            "learned_turn_rate_dps": _stats([r["learned_turn_rate_dps"] for r in rows]),
            "cpu_s_per_run": _stats([r["cpu_s"] for r in rows]),
            "runs_detail": rows,
        }
    write_json(out_dir / "summary.json", summary)
    return summary


STUDY = Study(
    "steering", "plain vs predictive SPEC 5 steering on the waypoints course",
    (seed_option(), insects_option(3), trials_option(3, "trials per insect and steering rule")),
    lambda out, o, runner: run_steering_study(out, o["insects"], o["trials"], o["seed"], runner),
    on_runner=True)
