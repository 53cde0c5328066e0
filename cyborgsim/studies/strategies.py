"""Exploration-strategy study (SPEC section 7) in the kinematic world, trials on the runner.

Arena 20 m x 20 m, start (-9.5, -9.5) m with a heading drawn per trial, 24 simulated hours,
five behaviours: ``natural`` (the natural-walk state machine, no stimulation) and the four
strategies of ``controllers.exploration`` driving the waypoint follower with the tracking pose
(the source's wheeled robot in ARGoS knew its position). Two scenarios: ``coverage`` (no
target; coverage % over time) and ``target`` (one target at (4.0, -4.5) m, detected within
0.5 m; search time, success within the run). Trial k of a behaviour and scenario uses insect
k mod 4 of the lab cohort (``cyborgsim.body.profiles.cohort``) and its own seed; both scenarios use
the same insects and seeds. The target is passive -- nothing the insect or the backpack does
depends on it before it is detected, and detection ends a target trial -- so the target trial
of a seed is exactly the prefix of its coverage trial up to the first detection. Each seed is
therefore run once for the full time with the detector watching, and gives both: the coverage
curve (no target) and the first detection time (target; no detection within the run = failure).
This halves the work and changes no result.

Coverage definition (``cyborgsim.analysis.coverage``): the share of the arena's 10 cm cells
whose centre has come within the 0.5 m detection radius of the insect -- the area the human
detector has swept, which is what a search needs; ``cell_coverage_pct_at_h`` also gives the
SPEC section 8 definition (cells of 10 cm crossed by the thorax).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from scipy import stats

from controllers.exploration import (
    STRATEGIES,
    ExplorationParams,
    Explorer,
    StrategyParams,
    check_strategy,
)
from cyborgsim.analysis import coverage
from cyborgsim.body.profiles import LAB_COHORT_SIZE, cohort
from cyborgsim.runs.outputs import write_json
from cyborgsim.schema import ScenarioError
from cyborgsim.studies.record import Option, Study, number, seed_option, trials_option
from cyborgsim.studies.runner import RunnerConfig, Trial, run_trials
from cyborgsim.worlds.kinematic import KinematicArena, KinematicParams, KinematicWorld

BEHAVIOURS = ("natural", *STRATEGIES)
ARENA_M = (20.0, 20.0)
START_M = (-9.5, -9.5)
TARGET_M = (4.0, -4.5)
REPORT_HOURS = (1, 6, 12, 24)
CURVE_STEP_S = 900.0  # coverage curves every 15 min
EXAMPLE_STEP_S = 20.0  # decimation of the example trajectory


def check_behaviour(name: str) -> str:
    if name != "natural":
        check_strategy(name)
    return name


def run_episode(behaviour: str, seed: int, insect: int, hours: float,
                target_m: tuple[float, float] | None, arena_m: tuple[float, float] = ARENA_M,
                start_m: tuple[float, float] = START_M,
                params: KinematicParams | None = None, stop_on_detection: bool = True,
                steps: StrategyParams | None = None):
    """One insect in the kinematic arena; returns (world, insect, explorer or None). steps:
    the strategies' step lengths (None: SPEC section 5's)."""
    check_behaviour(behaviour)
    arena = KinematicArena(arena_m)
    world = KinematicWorld(arena, params)
    rng = np.random.default_rng([seed, 0xE7])
    yaw = float(rng.uniform(-math.pi, math.pi))
    explorer = None
    if behaviour != "natural":
        explorer = Explorer(behaviour, arena.bounds_m(), np.random.default_rng([seed, 0xC7]),
                            ExplorationParams(steps=steps or StrategyParams()))
    profile = cohort(max(insect + 1, LAB_COHORT_SIZE), 0)[insect]
    ins = world.add_insect(profile, start_m[0], start_m[1], yaw, seed, "natural", explorer,
                           tracking=True, target_m=target_m)
    world.run(hours * 3600.0, stop_on_detection=stop_on_detection and target_m is not None)
    return world, ins, explorer


def strategy_trial(params: dict) -> dict:
    """One seed of both scenarios (runner function): params behaviour, seed, insect, hours,
    example, arena_m, start_m, target_m, wall_pin_probability, and optionally steps (the
    ``StrategyParams`` fields: levy_mu, levy_min_m, uniform_m)."""
    t0 = time.process_time()
    world, ins, _ = run_episode(params["behaviour"], params["seed"], params["insect"],
                                params["hours"], tuple(params["target_m"]),
                                tuple(params["arena_m"]), tuple(params["start_m"]),
                                KinematicParams(wall_pin_probability=params.get(
                                    "wall_pin_probability", 0.0)),
                                stop_on_detection=False, steps=_steps(params.get("steps")))
    path = np.array(ins.path)
    out = {"detected_s": ins.detected_t, "end_s": float(path[-1, 0]),
           "distance_m": float(np.hypot(np.diff(path[:, 1]), np.diff(path[:, 2])).sum()),
           "events": len(path), "controller_calls": ins.controller_calls,
           "pinned_t_s": ins.pinned_t}
    crossed = coverage.first_visits(path, world.arena.bounds_m())
    end = params["hours"] * 3600.0
    times = np.append(np.arange(0.0, end - 1e-6, CURVE_STEP_S), end)
    out["curve_t_s"] = times.tolist()
    out["coverage_pct"] = coverage.coverage_pct(
        coverage.swept(crossed, world.params.detection_radius_m), times).tolist()
    out["cell_coverage_pct"] = coverage.coverage_pct(crossed, times).tolist()
    if params["example"]:
        keep = np.searchsorted(path[:, 0], np.arange(0.0, path[-1, 0], EXAMPLE_STEP_S))
        out["example_path"] = path[np.append(keep, len(path) - 1), :3].round(3).tolist()
    out["cpu_s"] = time.process_time() - t0
    return out


def _mean_sd(values: list[float]) -> dict:
    a = np.asarray(values, dtype=float)
    if a.size == 0:
        return {"mean": None, "sd": None, "n": 0}
    return {"mean": float(a.mean()), "sd": float(a.std(ddof=1)) if a.size > 1 else 0.0,
            "n": int(a.size)}


def run_strategy_study(out_dir: Path, trials: int = 30, hours: float = 24.0, seed: int = 0,
                       config: RunnerConfig | None = None,
                       behaviours: tuple[str, ...] = BEHAVIOURS,
                       start_m: tuple[float, float] = START_M,
                       target_m: tuple[float, float] = TARGET_M,
                       wall_pin_probability: float = 0.0,
                       steps: StrategyParams | None = None,
                       levy_mu_sweep: tuple[float, ...] = ()) -> dict:
    """SPEC section 7 study; writes summary.json and plots into out_dir. wall_pin_probability:
    the kinematic world's wall pins (0: none; see ``cyborgsim.worlds.kinematic``); steps: the
    strategies' step lengths; levy_mu_sweep: Levy exponents to run the levy strategy at too,
    with the same seeds and insects (``levy_mu_sweep`` in the summary, ``levy_mu_sweep.png``;
    the exponent of ``steps`` reuses the levy behaviour's trials)."""
    for b in behaviours:
        check_behaviour(b)
    if not (trials >= 1 and hours > 0):
        raise ValueError(f"need trials >= 1 and hours > 0, got {trials}, {hours}")
    KinematicParams(wall_pin_probability=wall_pin_probability)  # checks it
    steps = steps or StrategyParams()
    sweep = tuple(dict.fromkeys(float(mu) for mu in levy_mu_sweep))
    for mu in sweep:
        dataclasses.replace(steps, levy_mu=mu)  # checks it
    arena = KinematicArena(ARENA_M)
    for name, point in (("start", start_m), ("target", target_m)):
        if not arena.contains(*point):
            raise ValueError(f"{name} {point} m is outside the {ARENA_M} m arena")
    jobs = [Trial(f"{b}-{k:03d}", {
        "behaviour": b, "seed": seed * 100000 + k, "insect": k % LAB_COHORT_SIZE,
        "hours": hours, "example": k == 0, "arena_m": list(ARENA_M), "start_m": list(start_m),
        "target_m": list(target_m), "wall_pin_probability": wall_pin_probability,
        "steps": _steps_dict(steps)})
        for k in range(trials) for b in behaviours]
    sweep_keys = {mu: [_sweep_key(mu, steps, behaviours, k) for k in range(trials)]
                  for mu in sweep}
    extra = [Trial(sweep_keys[mu][k], {
        "behaviour": "levy", "seed": seed * 100000 + k, "insect": k % LAB_COHORT_SIZE,
        "hours": hours, "example": False, "arena_m": list(ARENA_M), "start_m": list(start_m),
        "target_m": list(target_m), "wall_pin_probability": wall_pin_probability,
        "steps": _steps_dict(dataclasses.replace(steps, levy_mu=mu))})
        for k in range(trials) for mu in sweep if sweep_keys[mu][k] != f"levy-{k:03d}"]
    if extra:  # seed by seed: the behaviours' trials of seed k, then its sweep trials
        per_seed = len(behaviours)
        extra_per_seed = len(extra) // trials
        jobs_all = []
        for k in range(trials):
            jobs_all += jobs[k * per_seed:(k + 1) * per_seed]
            jobs_all += extra[k * extra_per_seed:(k + 1) * extra_per_seed]
    else:
        jobs_all = jobs
    # Seed by seed across behaviours, so an interrupted study has every behaviour alike.
    t0 = time.perf_counter()
    done = run_trials(strategy_trial, jobs_all, out_dir / "trials", config or RunnerConfig(),
                      desc="strategies")
    wall = time.perf_counter() - t0
    res = done.results
    summary: dict = {
        "protocol": {"arena_m": list(ARENA_M), "start_m": list(start_m),
                     "target_m": list(target_m), "detection_radius_m": 0.5,
                     "hours": hours, "trials_per_behaviour_and_scenario": trials,
                     "scenarios": "one run per seed serves both (the target is passive)",
                     "seed": seed, "world": "kinematic (cyborgsim.worlds.kinematic)",
                     "wall_pin_probability": wall_pin_probability,
                     "steps": _steps_dict(steps),
                     "coverage": "share of 10 cm cells whose centre came within 0.5 m of the "
                                 "insect (detector swept); cell_coverage: 10 cm cells crossed",
                     "pose": "tracking (as the source's robot)", "navigator":
                         "controllers.waypoints.WaypointFollower"},
        "runner": done.summary(), "study_wall_clock_s": wall,
        "cpu_s_per_trial": _mean_sd([r["cpu_s"] for r in res.values()]),
        "behaviours": {}}
    for b in behaviours:
        cov = tgt = [res[j.key] for j in jobs if j.key in res and j.params["behaviour"] == b]
        entry: dict = {"coverage_pct_at_h": {}, "cell_coverage_pct_at_h": {}}
        for h in REPORT_HOURS:
            if h <= hours + 1e-9 and cov:
                i = int(np.searchsorted(cov[0]["curve_t_s"], h * 3600.0 - 1e-6))
                entry["coverage_pct_at_h"][str(h)] = _mean_sd([c["coverage_pct"][i]
                                                               for c in cov])
                entry["cell_coverage_pct_at_h"][str(h)] = _mean_sd(
                    [c["cell_coverage_pct"][i] for c in cov])
        found = [r["detected_s"] / 60.0 for r in tgt if r["detected_s"] is not None]
        entry["search_time_min"] = _mean_sd(found)
        entry["success_rate"] = len(found) / len(tgt) if tgt else None
        entry["distance_m_per_h"] = _mean_sd([c["distance_m"] / (c["end_s"] / 3600.0)
                                              for c in cov])
        entry["cpu_s_per_trial"] = _mean_sd([r["cpu_s"] for r in cov])
        pinned = [r["pinned_t_s"] / 3600.0 for r in cov if r.get("pinned_t_s") is not None]
        entry["pinned_trials"] = len(pinned)
        entry["pinned_after_h"] = _mean_sd(pinned)
        summary["behaviours"][b] = entry
    summary["ranking"] = _ranking(summary["behaviours"], hours)
    if sweep:
        summary["levy_mu_sweep"] = _sweep_summary(sweep, sweep_keys, res, hours, steps,
                                                  summary["behaviours"])
    if done.interrupted:
        summary["interrupted"] = True
    write_json(out_dir / "summary.json", summary)
    _plot(out_dir, jobs, res, behaviours, hours, start_m, target_m)
    if sweep:
        _plot_sweep(out_dir, summary["levy_mu_sweep"], hours)
    return summary


def _steps_dict(steps: StrategyParams) -> dict:
    return {"levy_mu": steps.levy_mu, "levy_min_m": steps.levy_min_m,
            "uniform_m": list(steps.uniform_m)}


def _steps(d: dict | None) -> StrategyParams | None:
    if d is None:
        return None
    return StrategyParams(levy_mu=d["levy_mu"], levy_min_m=d["levy_min_m"],
                          uniform_m=tuple(d["uniform_m"]))


def _sweep_key(mu: float, steps: StrategyParams, behaviours: tuple[str, ...], k: int) -> str:
    """The trial of seed k at Levy exponent mu: the levy behaviour's own at its exponent."""
    if mu == steps.levy_mu and "levy" in behaviours:
        return f"levy-{k:03d}"
    return f"levy-mu{mu:g}-{k:03d}"


def _t_interval(values: list[float], level: float = 0.95) -> dict:
    """Mean, sd, n and the t interval of the mean (None where n < 2)."""
    out = _mean_sd(values)
    n = out["n"]
    if n >= 2:
        half = float(stats.t.ppf(0.5 + level / 2, n - 1)) * out["sd"] / math.sqrt(n)
        out["ci95"] = [out["mean"] - half, out["mean"] + half]
    else:
        out["ci95"] = None
    return out


def _wilson(successes: int, n: int, z: float = 1.959964) -> list[float] | None:
    """The Wilson 95 % interval of a share."""
    if n == 0:
        return None
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return [max(0.0, centre - half), min(1.0, centre + half)]


def _sweep_summary(sweep: tuple[float, ...], keys: dict, res: dict, hours: float,
                   steps: StrategyParams, behaviours: dict) -> dict:
    """Per Levy exponent: search time (successes) mean, sd, t 95 % interval; success share
    with its Wilson interval; coverage at the end of the run with its t interval."""
    points = []
    for mu in sweep:
        rs = [res[k] for k in keys[mu] if k in res]
        found = [r["detected_s"] / 60.0 for r in rs if r["detected_s"] is not None]
        points.append({
            "levy_mu": mu, "trials": len(rs),
            "search_time_min": _t_interval(found),
            "search_time_median_min": float(np.median(found)) if found else None,
            "success_rate": len(found) / len(rs) if rs else None,
            "success_ci95": _wilson(len(found), len(rs)),
            "coverage_pct_at_end": _t_interval([r["coverage_pct"][-1] for r in rs])})
    out = {"hours": hours, "levy_min_m": steps.levy_min_m,
           "seeds": "the same seeds and insects at every exponent (as the behaviours)",
           "intervals": "95 %: t interval of the mean (search time over successes, coverage at "
                        "the end of the run); Wilson interval of the success share",
           "points": points}
    uniform = behaviours.get("uniform")
    if uniform is not None:
        out["uniform_reference"] = {"uniform_m": list(steps.uniform_m),
                                    "search_time_min": uniform["search_time_min"],
                                    "success_rate": uniform["success_rate"]}
    return out


def _plot_sweep(out_dir: Path, sweep: dict, hours: float) -> None:
    pts = sweep["points"]
    mu = np.array([p["levy_mu"] for p in pts])
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, key, label in ((axes[0], "search_time_min", "search time (min), successes"),
                           (axes[1], "coverage_pct_at_end",
                            f"coverage at {hours:g} h (% of arena)")):
        m = np.array([p[key]["mean"] if p[key]["mean"] is not None else np.nan for p in pts])
        lo = np.array([m[i] - p[key]["ci95"][0] if p[key]["ci95"] else 0.0
                       for i, p in enumerate(pts)])
        hi = np.array([p[key]["ci95"][1] - m[i] if p[key]["ci95"] else 0.0
                       for i, p in enumerate(pts)])
        ax.errorbar(mu, m, yerr=[lo, hi], fmt="o-", capsize=4, label="levy (95 % CI)")
        ax.set_xlabel("Levy exponent mu")
        ax.set_ylabel(label)
    ref = sweep.get("uniform_reference")
    if ref is not None and ref["search_time_min"]["mean"] is not None:
        axes[0].axhline(ref["search_time_min"]["mean"], color="grey", ls="--",
                        label=f"uniform {ref['uniform_m'][0]:g}-{ref['uniform_m'][1]:g} m "
                              f"(mean)")
    axes[0].legend()
    for p in pts:  # the share found beside each point (none found: no point)
        if p["success_rate"] is not None and p["search_time_min"]["mean"] is not None:
            axes[0].annotate(f"{p['success_rate']:.0%}",
                             (p["levy_mu"], p["search_time_min"]["mean"]),
                             textcoords="offset points", xytext=(6, 6), fontsize=8)
    n = max((p["trials"] for p in pts), default=0)
    fig.suptitle(f"Levy exponent sweep: {n} seeds per exponent, {hours:g} h "
                 f"(labels: share found)")
    fig.tight_layout()
    fig.savefig(out_dir / "levy_mu_sweep.png", dpi=120)
    plt.close(fig)


def _ranking(behaviours: dict, hours: float) -> dict:
    """Behaviours best first: by mean coverage at the last reported hour, and by success
    rate then mean search time."""
    last = max((h for h in REPORT_HOURS if h <= hours + 1e-9), default=None)
    out = {}
    if last is not None:
        cov = {b: e["coverage_pct_at_h"].get(str(last), {}).get("mean")
               for b, e in behaviours.items()}
        out[f"by_coverage_at_{last}h"] = sorted((b for b in cov if cov[b] is not None),
                                                key=lambda b: -cov[b])
    out["by_success_then_search_time"] = sorted(
        behaviours, key=lambda b: (-(behaviours[b]["success_rate"] or 0.0),
                                   behaviours[b]["search_time_min"].get("mean") or math.inf))
    return out


def _plot(out_dir: Path, jobs: list[Trial], res: dict, behaviours: tuple[str, ...],
          hours: float, start_m: tuple[float, float], target_m: tuple[float, float]) -> None:
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for b in behaviours:
        cov = [res[j.key] for j in jobs if j.key in res and j.params["behaviour"] == b]
        if not cov:
            continue
        t = np.array(cov[0]["curve_t_s"]) / 3600.0
        c = np.array([r["coverage_pct"] for r in cov])
        m, s = c.mean(axis=0), c.std(axis=0, ddof=1) if len(c) > 1 else np.zeros(len(t))
        ax.plot(t, m, label=b)
        ax.fill_between(t, m - s, m + s, alpha=0.2)
    ax.set_xlabel("time (h)")
    ax.set_ylabel("coverage (% of arena swept by the 0.5 m detector)")
    ax.legend()
    ax.set_title("Coverage, 20 m x 20 m arena (mean +- sd)")
    fig.tight_layout()
    fig.savefig(out_dir / "coverage.png", dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 4.5))
    data, labels = [], []
    for b in behaviours:
        found = [res[j.key]["detected_s"] / 60.0 for j in jobs if j.key in res
                 and j.params["behaviour"] == b and res[j.key]["detected_s"] is not None]
        data.append(found if found else [np.nan])
        tried = sum(1 for j in jobs if j.key in res and j.params["behaviour"] == b)
        labels.append(f"{b}\n{len(found)}/{tried} found")
    ax.boxplot(data, showfliers=False)
    for i, d in enumerate(data, start=1):
        ax.plot(np.full(len(d), i) + np.random.default_rng(i).uniform(-0.15, 0.15, len(d)),
                d, ".", alpha=0.6)
    ax.set_xticks(range(1, len(labels) + 1), labels)
    ax.set_ylabel("search time (min), successes only")
    ax.set_title(f"Target at {tuple(target_m)} m within {hours:g} h")
    fig.tight_layout()
    fig.savefig(out_dir / "search_time.png", dpi=120)
    plt.close(fig)

    fig, axes = plt.subplots(1, len(behaviours), figsize=(3.2 * len(behaviours), 3.4))
    for ax, b in zip(np.atleast_1d(axes), behaviours, strict=True):
        ex = [res[j.key] for j in jobs if j.key in res and j.params["behaviour"] == b
              and j.params["example"]]
        if ex:
            p = np.array(ex[0]["example_path"])
            ax.plot(p[:, 1], p[:, 2], lw=0.4)
        ax.plot(*start_m, "go", ms=4)
        ax.plot(*target_m, "r*", ms=6)
        ax.set_xlim(-10, 10)
        ax.set_ylim(-10, 10)
        ax.set_aspect("equal")
        ax.set_title(b)
    fig.suptitle("Example trajectory per behaviour (trial 0, 24 h)")
    fig.tight_layout()
    fig.savefig(out_dir / "trajectories.png", dpi=120)
    plt.close(fig)


def _mu_list(text: str) -> tuple[float, ...]:
    """An argparse type: comma-separated Levy exponents, each in (1, 3]."""
    allowed = "comma-separated numbers, each > 1 and <= 3 (e.g. 1.5,2.0,2.5,3.0)"
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a list of numbers; allowed: "
                                         f"{allowed}") from None
    if not values or not all(1.0 < v <= 3.0 for v in values):
        raise argparse.ArgumentTypeError(f"{text!r} is out of range; allowed: {allowed}")
    return values


def _steps_of(o: dict) -> StrategyParams:
    return StrategyParams(levy_min_m=o["levy_min_step_m"], levy_mu=o["levy_mu"],
                          uniform_m=(o["uniform_min_m"], o["uniform_max_m"]))


def _check(o: dict) -> dict:
    if not o["uniform_max_m"] > o["uniform_min_m"]:
        raise ScenarioError(f"study strategies: --uniform-max-m {o['uniform_max_m']:g} is not "
                            f"above --uniform-min-m {o['uniform_min_m']:g}; allowed: "
                            f"--uniform-max-m > --uniform-min-m")
    return o


STUDY = Study(
    "strategies", "SPEC 7: natural walk and the four Phase I strategies in a 20 m x 20 m arena "
    "(kinematic world), coverage and search time; --levy-mu-sweep: the Levy strategy at each "
    "exponent",
    (seed_option(), trials_option(30, "trials per behaviour and scenario"),
     Option("hours", 24.0, "simulated hours per trial",
            number(float, 0.0, 240.0, exclusive_low=True)),
     Option("wall_pin_probability", 0.0, "the kinematic world's wall pins, per stimulated wall "
            "contact (default 0: the body slides; study fidelity measures the hexapod's)",
            number(float, 0.0, 1.0)),
     Option("levy_mu", 2.0, "Levy exponent mu, P(l) ~ l^-mu (default 2)",
            number(float, 1.0, 3.0, exclusive_low=True)),
     Option("levy_min_step_m", 0.5, "Levy minimum step l_min, m (default 0.5)",
            number(float, 0.0, 10.0, exclusive_low=True)),
     Option("uniform_min_m", 0.5, "uniform strategy's shortest step, m (default 0.5)",
            number(float, 0.0, 100.0, exclusive_low=True)),
     Option("uniform_max_m", 20.0, "uniform strategy's longest step, m (default 20)",
            number(float, 0.0, 100.0, exclusive_low=True)),
     Option("levy_mu_sweep", None, "Levy exponents to run the levy strategy at as well, same "
            "seeds (e.g. 1.5,2.0,2.5,3.0): search time, success and coverage per exponent with "
            "confidence intervals, levy_mu_sweep.png", _mu_list, default_text="none",
            metavar="MU,MU,...")),
    lambda out, o, runner: run_strategy_study(
        out, o["trials"], o["hours"], o["seed"], runner,
        wall_pin_probability=o["wall_pin_probability"], steps=_steps_of(o),
        levy_mu_sweep=o["levy_mu_sweep"] or ()),
    on_runner=True, check=_check, bad_input=(ValueError,))
