"""Stimulation-response study: linear and angular speed of stimulated insects (SPEC 1, 6).

Protocol, per insect and per stimulus kind (left cercus, right cercus, both), ``trials`` times:
the insect walks straight at its natural speed (a trial's own speed around the insect's mean)
from standing for 1.5 s; a default pulse train (2 V, 50 Hz, 0.5 s) starts at t_on = 1.5 s.
- natural speed: mean forward speed over [0.5, 1.5] s (before the stimulus);
- response window: from latency + 0.1 s (past the onset transient) to the end of the train;
- linear speed: mean forward speed in the window (both cerci);
- angular speed: mean |yaw rate| in the window (one cercus); its sign says the direction.
Trials follow each other with 60 s of rest (not simulated: the insect's habituation recovers
over it), so the response state carries from trial to trial as in a lab session.
All speeds come from the true thorax motion of the physics model.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from controllers.api import Channel, StimulationCommand
from cyborgsim.body.brain import InsectBrain, SteadyWalk
from cyborgsim.body.profiles import (
    ANGULAR_SPEED_DPS,
    NATURAL_SPEED_MPS,
    STIMULATED_SPEED_MPS,
    InsectProfile,
    cohort,
    save_profiles,
)
from cyborgsim.runs.interrupts import signals_deferred
from cyborgsim.runs.outputs import report_progress, write_json
from cyborgsim.studies.record import Study, insects_option, seed_option, trials_option
from cyborgsim.worlds.arenas import InsectArena
from cyborgsim.worlds.physics import InsectPlacement, PhysicsWorld

STIMULUS_ON_S = 1.5
SETTLE_S = 0.5
ONSET_TRANSIENT_S = 0.1
REST_BETWEEN_TRIALS_S = 60.0
KINDS = (Channel.LEFT, Channel.RIGHT, Channel.BOTH)


def run_trial(world: PhysicsWorld, brain: InsectBrain, channel: Channel,
              natural_speed_mps: float, rest_before_s: float) -> dict:
    """One trial from standing after a rest; returns natural speed, linear speed, yaw rate."""
    world.reset()
    brain.behaviour = SteadyWalk(natural_speed_mps)
    brain.responder.rest_for(rest_before_s, clock_s=world.time_s)
    dt = world.control_timestep_s
    cmd = StimulationCommand(channel)
    latency = brain.profile.latency_s
    window = (STIMULUS_ON_S + latency + ONSET_TRANSIENT_S,
              STIMULUS_ON_S + latency + cmd.duration_s)
    n = round((window[1] + 0.2) / dt)
    speed, yaw_rate, times = np.zeros(n), np.zeros(n), np.zeros(n)
    delivered = False
    for k in range(n):
        body = world.body_state(0)
        t = body.t_s
        if not delivered and t >= STIMULUS_ON_S - 1e-9:
            brain.receive(cmd, t)
            delivered = True
        world.step([brain.step(body, dt)])
        state = world.body_state(0)
        speed[k], yaw_rate[k], times[k] = (state.forward_speed_mps, state.yaw_rate_radps,
                                           state.t_s)
    before = (times > SETTLE_S) & (times <= STIMULUS_ON_S)
    during = (times > window[0]) & (times <= window[1])
    return {
        "channel": channel.value,
        "natural_speed_mps": float(speed[before].mean()),
        "linear_speed_mps": float(speed[during].mean()),
        "yaw_rate_dps": float(np.degrees(yaw_rate[during].mean())),
        "angular_speed_dps": float(np.degrees(np.abs(yaw_rate[during]).mean())),
        "responsiveness": brain.responder.responsiveness,
    }


def _stats(values: list[float], spec_mean: float, spec_sd: float) -> dict:
    a = np.asarray(values)
    mean, sd = _mean(values), float(a.std(ddof=1)) if len(a) > 1 else 0.0
    return {"mean": mean, "sd": sd, "specified_mean": spec_mean, "specified_sd": spec_sd,
            "mean_within_15pct": abs(mean - spec_mean) <= 0.15 * spec_mean,
            "sd_within_15pct_of_mean": abs(sd - spec_sd) <= 0.15 * spec_mean, "n": len(a)}


def run_response_study(out_dir: Path, n_insects: int = 4, trials: int = 20,
                       seed: int = 0, profiles: list[InsectProfile] | None = None) -> dict:
    """Run the trials; write summary.json, profiles.json and response.png. Ctrl-C or SIGTERM
    stops it: the finished trials are kept and the summary says ``"interrupted": true``."""
    profiles = profiles or cohort(n_insects, seed)
    rows: list[dict] = []
    interrupted = False
    try:
        for k, profile in enumerate(profiles):
            world = PhysicsWorld(InsectArena(size_m=(3.0, 3.0)),
                                 [InsectPlacement(name=profile.name)])
            rng = np.random.default_rng(np.random.SeedSequence([seed, k, 0x5E5]))
            brain = InsectBrain(profile, SteadyWalk(profile.natural_speed_mps), rng)
            order = [kind for _ in range(trials) for kind in KINDS]
            for trial, channel in enumerate(order):
                natural = max(0.005, rng.normal(profile.natural_speed_mps,
                                                profile.natural_speed_trial_sd_mps))
                row = run_trial(world, brain, channel, natural, REST_BETWEEN_TRIALS_S)
                rows.append({"insect": profile.name, "trial": trial // len(KINDS), **row})
                report_progress("response", len(rows), len(profiles) * len(order), "trials")
    except KeyboardInterrupt:
        interrupted = True
    with signals_deferred():
        return _write(out_dir, rows, profiles, trials, interrupted)


def _mean(values: list[float]) -> float:
    """The mean, NaN (written as null) for no values."""
    return float(np.mean(values)) if values else math.nan


def _write(out_dir: Path, rows: list[dict], profiles: list[InsectProfile], trials: int,
           interrupted: bool) -> dict:
    both = [r["linear_speed_mps"] for r in rows if r["channel"] == "both"]
    turns = [r["angular_speed_dps"] for r in rows if r["channel"] != "both"]
    natural = [r["natural_speed_mps"] for r in rows]
    by_kind = {kind.value: {
        "linear_speed_mps_mean": _mean([r["linear_speed_mps"] for r in rows
                                        if r["channel"] == kind.value]),
        "yaw_rate_dps_mean": _mean([r["yaw_rate_dps"] for r in rows
                                    if r["channel"] == kind.value]),
    } for kind in KINDS}
    stimulated = _stats(both, STIMULATED_SPEED_MPS.mean, STIMULATED_SPEED_MPS.sd)
    angular = _stats(turns, ANGULAR_SPEED_DPS.mean, ANGULAR_SPEED_DPS.sd)
    natural_stats = _stats(natural, NATURAL_SPEED_MPS.mean, NATURAL_SPEED_MPS.sd)
    summary = {
        "interrupted": interrupted,
        "trials_done": len(rows),
        "protocol": {"insects": len(profiles), "trials_per_kind": trials,
                     "stimulus": "2 V, 50 Hz, 0.5 s", "stimulus_on_s": STIMULUS_ON_S,
                     "window": "latency + 0.1 s to the end of the pulse train",
                     "rest_between_trials_s": REST_BETWEEN_TRIALS_S},
        "stimulated_speed_mps_mean": stimulated["mean"],
        "stimulated_speed_mps_sd": stimulated["sd"],
        "angular_speed_dps_mean": angular["mean"],
        "angular_speed_dps_sd": angular["sd"],
        "natural_speed_mps_mean": natural_stats["mean"],
        "natural_speed_mps_sd": natural_stats["sd"],
        "comparison": {"stimulated_speed_mps": stimulated, "angular_speed_dps": angular,
                       "natural_speed_mps": natural_stats},
        "by_kind": by_kind,
        "left_turns_clockwise": by_kind["left"]["yaw_rate_dps_mean"] < 0,
        "right_turns_counter_clockwise": by_kind["right"]["yaw_rate_dps_mean"] > 0,
        "both_speeds_up": by_kind["both"]["linear_speed_mps_mean"] > _mean(natural),
        "trials": rows,
    }
    write_json(out_dir / "summary.json", summary)
    save_profiles(out_dir / "profiles.json", profiles)
    if rows:
        _plot(out_dir / "response.png", rows, profiles)
    return summary


def _plot(path: Path, rows: list[dict], profiles: list[InsectProfile]) -> None:
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    panels = (
        ("natural speed (cm/s)", [100 * r["natural_speed_mps"] for r in rows],
         [r["insect"] for r in rows], NATURAL_SPEED_MPS, 100),
        ("stimulated speed, both cerci (cm/s)",
         [100 * r["linear_speed_mps"] for r in rows if r["channel"] == "both"],
         [r["insect"] for r in rows if r["channel"] == "both"], STIMULATED_SPEED_MPS, 100),
        ("angular speed, one cercus (deg/s)",
         [r["angular_speed_dps"] for r in rows if r["channel"] != "both"],
         [r["insect"] for r in rows if r["channel"] != "both"], ANGULAR_SPEED_DPS, 1),
    )
    names = [p.name for p in profiles]
    for ax, (title, values, insects, spec, scale) in zip(axes, panels, strict=True):
        for k, name in enumerate(names):
            v = [x for x, i in zip(values, insects, strict=True) if i == name]
            jitter = np.random.default_rng(k).uniform(-0.15, 0.15, len(v))
            ax.plot(k + jitter, v, "o", alpha=0.6, ms=4)
        ax.axhspan(scale * (spec.mean - spec.sd), scale * (spec.mean + spec.sd), color="0.85",
                   label="specified mean ± sd")
        ax.axhline(scale * spec.mean, color="0.4", ls="--")
        ax.axhline(float(np.mean(values)), color="C3", label=f"measured mean "
                   f"{np.mean(values):.3g} ± {np.std(values, ddof=1):.2g}")
        ax.set_xticks(range(len(names)), names)
        ax.set_title(title)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


STUDY = Study(
    "response", "stimulated linear/angular and natural speeds of the cohort against SPEC "
    "section 6", (seed_option(), insects_option(4),
                  trials_option(20, "trials per stimulus kind and insect")),
    lambda out, o, runner: run_response_study(out, o["insects"], o["trials"], o["seed"]))
