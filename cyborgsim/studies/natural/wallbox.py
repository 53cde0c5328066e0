"""Wallbox study: natural walks in a 1 m x 1 m walled box; real-time factor and share of time
along the walls."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from cyborgsim.body.natural_walk import NaturalWalkParams
from cyborgsim.runs.interrupts import signals_deferred
from cyborgsim.runs.outputs import write_json
from cyborgsim.studies.natural.protocol import (
    cohort_tasks,
    simulate_cohort,
    simulate_natural_walk,
    walk_task,
)
from cyborgsim.studies.natural.segmentation import WALL_BAND_M
from cyborgsim.studies.record import Study, insects_option, minutes_option, seed_option
from cyborgsim.studies.runner import RunnerConfig


@dataclasses.dataclass(frozen=True)
class WallShare:
    """One insect's share of time along walls, and its walk's simulated and loop time (s)."""

    share: float
    simulated_s: float
    wall_clock_s: float


def wall_share_trial(params: dict) -> dict:
    """Runner trial of the wall check: one walk's ``WallShare`` (as a dict)."""
    walk = simulate_natural_walk(walk_task(params))
    tr = walk.trajectory
    return dataclasses.asdict(WallShare(float(np.mean(tr.wall_distance_m() < WALL_BAND_M)),
                                        float(len(tr.t_s) * tr.dt_s), walk.wall_clock_s))


def run_wall_check(trial_dir: Path, minutes: float = 10.0, seed: int = 0, insects: int = 5,
                   runner: RunnerConfig | None = None) -> dict:
    """The issue's check: natural walks of ``minutes`` in a 1 m x 1 m walled box, one per
    insect of the seed's cohort, each from the centre; the real-time factor (simulated time
    over the loop's time, per insect) and the share of time along walls (thorax within the
    4 cm wall band), mean and per insect. The walks are runner trials kept in ``trial_dir``.

    Several insects, because one 10 min walk is short next to a wall episode (~5 min at
    P_exit 5 %): how soon an insect first meets a wall from the centre sways its share."""
    tasks = cohort_tasks(minutes, seed, insects, (1.0, 1.0), NaturalWalkParams())
    done = simulate_cohort(tasks, wall_share_trial, trial_dir, runner or RunnerConfig(),
                           "wallbox walks")
    shares = [WallShare(**r) for r in done.results.values()]
    simulated = sum(s.simulated_s for s in shares)
    elapsed = sum(s.wall_clock_s for s in shares)
    return {"real_time_factor": simulated / elapsed if elapsed else None,
            "wall_share": float(np.mean([s.share for s in shares])) if shares else None,
            "wall_share_per_insect": [s.share for s in shares],
            "insects_completed": len(shares), "interrupted": done.interrupted,
            "runner": done.summary()}


def run_wallbox_study(out_dir: Path, minutes: float = 10.0, seed: int = 0, insects: int = 5,
                      runner: RunnerConfig | None = None) -> dict:
    """``run_wall_check`` with its trials in ``out_dir/trials``; writes summary.json."""
    summary = run_wall_check(out_dir / "trials", minutes, seed, insects, runner)
    with signals_deferred():
        write_json(out_dir / "summary.json", summary)
    return summary


STUDY = Study(
    "wallbox", "natural walks in a 1 m x 1 m walled box: real-time factor, time along walls",
    (seed_option(), minutes_option(10.0), insects_option(5)),
    lambda out, o, runner: run_wallbox_study(out, o["minutes"], o["seed"], o["insects"],
                                             runner),
    on_runner=True)
