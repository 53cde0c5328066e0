"""The oven experiment (SPEC section 3): Phase II navigation to a heat source, both variants.

Protocol: arena 4.8 m x 6.6 m, ambient 25 C; an oven (``oven_c``) on the floor, its door
facing the start, 4 m from the start; the insect released with a random heading; 180 s per
trial; success when the thorax comes within 0.5 m of the oven. Distances to the oven are to
the nearest point of its footprint (the start is 4 m from its door). 3 insects x 10 trials
with external tracking (variant A, ``controllers.thermal_nav.TrackingNavigator``) and 3 x 3
= 9 with the IMU (variant B, ``ImuNavigator``); trial k of insect i has the same seed and
start heading in both variants, so ``--variant both`` compares them trial by trial.

Before its trials each insect's IMU gain (improved estimator, floor) is calibrated by the 5 s
free-run protocol (SPEC section 2; as in the IMU studies) and stored in its profile; variant B
uses it. The insects walk naturally between stimuli (``NaturalWalk``) on the hexapod physics
with the MEMS IMU and the noisy thermal camera (1 frame/s).

Oven temperature (open: "28-50 C" in the SPEC): 36 C by default. Thermal information and
the estimate rule count pixels in 28-38 C; a 40 C oven reads ~39 C where it fills a pixel, so
it would vanish from the measure at close range and only its blurred rim would count. 36 C
lies inside both ranges. ``--oven-c`` changes it.

Per trial the result holds the outcome, the reason of every failure (the navigator's give-up
reason, or at a timeout what it was doing and whether the insect still responded), a
decimated path, every frame's thermal information and sighting, the destinations (A), the
events log, and the CPU time of the trial. Trials run on the shared study runner
(``cyborgsim.studies.runner``), one per insect x trial index.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from controllers.navigation import SteeringParams
from controllers.thermal_nav import ImuNavigator, ThermalNavParams, TrackingNavigator
from cyborgsim.analysis.top_view import draw_arena
from cyborgsim.body.profiles import InsectProfile, cohort, save_profiles
from cyborgsim.runs.backpacks import IMU_GAIN_KEY, calibrate_imu_gain
from cyborgsim.runs.outputs import write_json
from cyborgsim.runs.simulation import Simulation
from cyborgsim.scenario.loader import from_dict
from cyborgsim.studies.record import (
    Option,
    Study,
    insects_option,
    number,
    seed_option,
    trials_option,
)
from cyborgsim.studies.runner import RunnerConfig, Trial, run_trials

VARIANTS = ("tracking", "imu")
ARENA_M = (4.8, 6.6)
AMBIENT_C = 25.0
OVEN_SIZE_M = (0.40, 0.50)  # depth (door axis) x width, the thermal object's defaults
OVEN_XY_M = (0.0, 2.6)  # its back 0.5 m from the far wall
START_DISTANCE_M = 4.0
SUCCESS_RADIUS_M = 0.5
TRIAL_S = 180.0
TRIALS_PER_INSECT = {"tracking": 10, "imu": 3}
PATH_DT_S = 0.2  # decimation of the path in the trial result
WALL_BAND_M = 0.05  # thorax this close to a wall: against it


def start_xy_m() -> tuple[float, float]:
    """Release point: START_DISTANCE_M in front of the oven's door."""
    return OVEN_XY_M[0], OVEN_XY_M[1] - OVEN_SIZE_M[0] / 2.0 - START_DISTANCE_M


def oven_distance_m(x_m: float, y_m: float) -> float:
    """Distance (m) from a point to the oven's footprint (0 inside)."""
    hx, hy = OVEN_SIZE_M[1] / 2.0, OVEN_SIZE_M[0] / 2.0  # the door faces -y
    dx = max(abs(x_m - OVEN_XY_M[0]) - hx, 0.0)
    dy = max(abs(y_m - OVEN_XY_M[1]) - hy, 0.0)
    return math.hypot(dx, dy)


def oven_scenario(variant: str, start_yaw_deg: float, seed: int, oven_c: float,
                  duration_s: float = TRIAL_S, mode: str = "predictive") -> dict:
    """The scenario table of one trial (also the base of ``scenarios/oven_*.toml``)."""
    x0, y0 = start_xy_m()
    return {
        "name": f"oven-{variant}", "duration_s": duration_s, "seed": seed,
        "arena": {"size_m": list(ARENA_M), "wall_height_m": 0.5},
        "insects": [{"name": "cockroach", "x_m": x0, "y_m": y0, "yaw_deg": start_yaw_deg,
                     "behaviour": "natural", "camera": True, "tracking": variant == "tracking",
                     "controller": {"kind": f"oven_{variant}", "mode": mode}}],
        "thermal": {"ambient_c": AMBIENT_C, "backend": "raycast",
                    "camera": {"frame_rate_hz": 1.0}},
        # yaw -90 deg: the door (the object's +x face) looks toward -y, at the start.
        "objects": [{"kind": "oven", "name": "oven", "x_m": OVEN_XY_M[0],
                     "y_m": OVEN_XY_M[1], "yaw_deg": -90.0,
                     "params": {"surface_c": oven_c}}],
    }


def _navigator(variant: str, gain: float | None, mode: str):
    params = ThermalNavParams(steering=SteeringParams(mode=mode))
    if variant == "tracking":
        return TrackingNavigator(params)
    return ImuNavigator(gain, start_xy_m(), params)


def oven_trial(params: dict) -> dict:
    """One trial (the runner's trial function): see the module docstring."""
    cpu0 = time.process_time()
    wall0 = time.perf_counter()
    variant, mode = params["variant"], params["mode"]
    profile = InsectProfile.from_dict(params["profile"])
    data = oven_scenario(variant, params["start_yaw_deg"], params["seed"], params["oven_c"],
                         params["duration_s"], mode)
    scenario = from_dict(data, Path(f"<oven {variant}>"))
    nav = _navigator(variant, profile.imu_gains.get(IMU_GAIN_KEY), mode)
    sim = Simulation(scenario, controllers=[nav], profiles=[profile])
    dt = sim.world.control_timestep_s
    n = round(params["duration_s"] / dt)
    every = round(PATH_DT_S / dt)
    path, frame_distance = [], {}
    half = np.array(ARENA_M) / 2.0
    wall_s, success_s, min_d = 0.0, None, math.inf
    rig = sim.rigs[0]
    for k in range(1, n + 1):
        sim.step()
        x, y, _, yaw, _, _ = sim.true_pose(0)
        d = oven_distance_m(x, y)
        min_d = min(min_d, d)
        if min(half[0] - abs(x), half[1] - abs(y)) < WALL_BAND_M:
            wall_s += dt
        if rig.observation.thermal_frame_t_s is not None:
            frame_distance[round(rig.observation.thermal_frame_t_s, 3)] = d
        if k % every == 0 or d < SUCCESS_RADIUS_M or nav.done:
            st = nav.status
            path.append([round(sim.time_s, 2), round(x, 4), round(y, 4), round(yaw, 4),
                         round(st.position_m[0], 4), round(st.position_m[1], 4),
                         round(d, 4)])
        if d < SUCCESS_RADIUS_M:
            success_s = sim.time_s
            break
        if nav.done:
            break
    status = nav.status
    steering = nav.steering.describe()
    frames = [[round(f.t_s, 2), round(f.thermal_info_pct, 3), f.u, f.sighted,
               round(frame_distance.get(round(f.t_s, 3), math.nan), 3)] for f in nav.frames]
    reason = None
    if success_s is None:
        reason = _failure_reason(nav, status, steering, min_d, wall_s, sim.time_s)
    result = {
        "variant": variant, "mode": mode, "insect": profile.name, "trial": params["trial"],
        "seed": params["seed"], "start_yaw_deg": params["start_yaw_deg"],
        "success": success_s is not None, "time_s": sim.time_s, "nav_time_s": success_s,
        "failure_reason": reason, "final_phase": status.phase, "final_state": status.state,
        "min_distance_m": min_d, "final_distance_m": path[-1][6] if path else None,
        "path_length_m": _path_length(path), "estimates": nav.estimates,
        "sightings": nav.sightings, "frames": frames, "bad_frames": nav.bad_frames,
        "switch_to_phase3": nav.switch_to_phase3, "switch_time_s": nav.switch_time_s,
        "stimuli_delivered": rig.delivered, "stimuli_rejected": len(rig.brain.responder.log),
        "responsiveness_end": rig.brain.responder.responsiveness,
        "steering": steering, "wall_contact_s": wall_s,
        "destinations": _destinations(nav, path), "overshoots": _passes(path),
        "events": nav.events, "path": path,
        "cpu_s": time.process_time() - cpu0, "wall_s": time.perf_counter() - wall0,
    }
    if variant == "tracking":
        result["estimates_behind_source"] = sum(
            1 for dst in result["destinations"] if dst["kind"] == "estimate"
            and dst["behind_source"])
    return result


def _failure_reason(nav, status, steering: dict, min_d: float, wall_s: float,
                    t_s: float) -> str:
    if status.phase == "gave_up":
        return f"gave up at {t_s:.0f} s: {status.reason}"
    parts = [f"timeout ({t_s:.0f} s) in state '{status.state}'",
             f"closest {min_d:.2f} m"]
    if not steering["responsive"]:
        parts.append(f"insect stopped turning (learned rate {steering['turn_rate_dps']:.0f} "
                     "deg/s: habituation)")
    if wall_s > 10.0:
        parts.append(f"{wall_s:.0f} s against a wall")
    if nav.sightings == 0:
        parts.append("source never sighted")
    return "; ".join(parts)


def _path_length(path: list) -> float:
    if len(path) < 2:
        return 0.0
    xy = np.array([p[1:3] for p in path])
    return float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum())


def _destinations(nav, path: list) -> list[dict]:
    """Variant A's destinations with the true distance to the oven when each leg ended (the
    next destination, or the trial's end) and whether the estimate lay behind the source
    (farther from where it was made than the oven is: the fixed step L overshoots)."""
    if not hasattr(nav, "destinations") or not path:
        return []
    out = []
    dests = nav.destinations
    times = np.array([p[0] for p in path])
    for i, dst in enumerate(dests):
        end_t = dests[i + 1]["t_s"] if i + 1 < len(dests) else path[-1][0]
        j = min(int(np.searchsorted(times, end_t)), len(path) - 1)
        from_d = oven_distance_m(dst["from_x_m"], dst["from_y_m"])
        step = math.hypot(dst["x_m"] - dst["from_x_m"], dst["y_m"] - dst["from_y_m"])
        out.append({**dst, "distance_after_m": path[j][6],
                    "destination_to_oven_m": oven_distance_m(dst["x_m"], dst["y_m"]),
                    "behind_source": step > from_d})
    return out


def _passes(path: list) -> int:
    """Times the insect walked past the oven: the oven's bearing from the insect's heading
    went from ahead (within 45 deg) to behind (beyond 90 deg) while within 1.5 m of it."""
    count, ahead = 0, False
    cx, cy = OVEN_XY_M
    for _, x, y, yaw, _, _, d in path:
        rel = abs(math.atan2(math.sin(math.atan2(cy - y, cx - x) - yaw),
                             math.cos(math.atan2(cy - y, cx - x) - yaw)))
        if d > 1.5:
            ahead = False
            continue
        if rel < math.radians(45.0):
            ahead = True
        elif rel > math.radians(90.0) and ahead:
            count += 1
            ahead = False
    return count


def _mean_sd(values: list[float]) -> dict:
    arr = np.array(values, dtype=float)
    return {"mean": float(arr.mean()) if arr.size else None,
            "sd": float(arr.std(ddof=1)) if arr.size > 1 else None, "n": int(arr.size)}


def summarize(results: list[dict]) -> dict:
    """The SPEC's figures for one variant's trials."""
    ok = [r for r in results if r["success"]]
    by_index: dict[int, list[float]] = {}
    for r in results:
        for i, dst in enumerate(d for d in r["destinations"] if d["kind"] == "estimate"):
            by_index.setdefault(i, []).append(dst["distance_after_m"])
    variant = results[0]["variant"] if results else None
    cpu = [r["cpu_s"] for r in results]
    return {
        "trials": len(results),
        "success_rate": len(ok) / len(results) if results else None,
        "successes": len(ok),
        "nav_time_s": _mean_sd([r["nav_time_s"] for r in ok]),
        "mean_speed_mps": _mean_sd([r["path_length_m"] / r["nav_time_s"] for r in ok]),
        "mean_speed_all_trials_mps": _mean_sd([r["path_length_m"] / r["time_s"]
                                               for r in results if r["time_s"] > 0]),
        "estimates_per_trial": _mean_sd([r["estimates"] for r in results]),
        "distance_after_destination_m": (
            [{"destination": i + 1, **_mean_sd(v)} for i, v in sorted(by_index.items())]
            if variant == "tracking" else None),
        "distance_after_destination_note": (
            "variant B has no destinations: it steers on every frame" if variant == "imu"
            else "true distance to the oven when the leg to estimate k ended"),
        "estimates_behind_source": (sum(r["estimates_behind_source"] for r in results)
                                    if variant == "tracking" else None),
        "overshoots": sum(r["overshoots"] for r in results),
        "overshoots_per_trial": _mean_sd([r["overshoots"] for r in results]),
        "switch_to_phase3_rate": (sum(r["switch_to_phase3"] for r in results) / len(results)
                                  if results else None),
        "min_distance_m": _mean_sd([r["min_distance_m"] for r in results]),
        "imu_position_error_end_m": (_mean_sd([math.hypot(r["path"][-1][1] - r["path"][-1][4],
                                                          r["path"][-1][2] - r["path"][-1][5])
                                               for r in results if r["path"]])
                                     if variant == "imu" else None),
        "stimuli_per_trial": _mean_sd([r["stimuli_delivered"] for r in results]),
        "stimuli_rejected": sum(r["stimuli_rejected"] for r in results),
        "bad_frames": sum(r["bad_frames"] for r in results),
        "failures": [{"insect": r["insect"], "trial": r["trial"],
                      "reason": r["failure_reason"]} for r in results if not r["success"]],
        "cpu_s_per_trial": _mean_sd(cpu),
        "learned": {"latency_s": _mean_sd([r["steering"]["latency_s"] for r in results]),
                    "turn_rate_dps": _mean_sd([r["steering"]["turn_rate_dps"]
                                               for r in results])},
    }


def run_oven_study(out_dir: Path, variant: str = "tracking", insects: int = 3,
                   trials: int | None = None, seed: int = 0, oven_c: float = 36.0,
                   mode: str = "predictive", runner: RunnerConfig | None = None,
                   duration_s: float = TRIAL_S) -> dict:
    """Run the oven experiment for ``variant`` ("tracking", "imu" or "both") and write
    summary.json, profiles.json, the trial files and the plots into ``out_dir``."""
    variants = VARIANTS if variant == "both" else (variant,)
    profiles = cohort(insects, seed)
    t0 = time.perf_counter()
    profiles = [p.with_imu_gain("improved", "floor", calibrate_imu_gain(p, seed * 100 + k))
                for k, p in enumerate(profiles)]
    calibration_s = time.perf_counter() - t0
    save_profiles(out_dir / "profiles.json", profiles)
    specs = []
    for v in variants:
        per_insect = trials or TRIALS_PER_INSECT[v]
        for k, profile in enumerate(profiles):
            for trial in range(per_insect):
                trial_seed = seed * 1000 + 10 * k + trial
                start_yaw = float(np.random.default_rng([trial_seed, 0x0FE]).uniform(0, 360))
                specs.append(Trial(f"{v}-{profile.name}-{trial:02d}", {
                    "variant": v, "mode": mode, "profile": profile.to_dict(), "trial": trial,
                    "seed": trial_seed, "start_yaw_deg": start_yaw, "oven_c": oven_c,
                    "duration_s": duration_s}))
    done = run_trials(oven_trial, specs, out_dir / "trials", runner or RunnerConfig(),
                      desc="oven trials")
    by_variant = {v: [done.results[s.key] for s in specs
                      if s.params["variant"] == v and s.key in done.results] for v in variants}
    summary: dict = {
        "protocol": {"arena_m": list(ARENA_M), "ambient_c": AMBIENT_C, "oven_c": oven_c,
                     "oven_xy_m": list(OVEN_XY_M), "start_xy_m": list(start_xy_m()),
                     "start_distance_m": START_DISTANCE_M, "success_radius_m": SUCCESS_RADIUS_M,
                     "trial_s": duration_s, "insects": insects, "steering_mode": mode,
                     "trials_per_insect": {v: trials or TRIALS_PER_INSECT[v] for v in variants},
                     "seed": seed},
        "runner": done.summary(), "calibration_s": calibration_s,
        "imu_gains": {p.name: p.imu_gains[IMU_GAIN_KEY] for p in profiles},
        "interrupted": done.interrupted,
    }
    for v in variants:
        summary[v] = summarize(by_variant[v])
    if len(variants) == 1:
        summary.update(summary.pop(variants[0]))
    else:
        summary["side_by_side"] = _side_by_side(by_variant)
    write_json(out_dir / "summary.json", summary)
    for v in variants:
        if by_variant[v]:
            suffix = "" if len(variants) == 1 else f"_{v}"
            plot_trajectories(out_dir / f"trajectories{suffix}.png", by_variant[v])
            plot_thermal_and_distance(out_dir / f"thermal_distance{suffix}.png",
                                      by_variant[v])
    return summary


def _side_by_side(by_variant: dict[str, list[dict]]) -> list[dict]:
    """The trials both variants ran (same insect, seed and start heading), outcome by
    outcome."""
    imu = {(r["insect"], r["trial"]): r for r in by_variant.get("imu", [])}
    rows = []
    for r in by_variant.get("tracking", []):
        b = imu.get((r["insect"], r["trial"]))
        if b is None:
            continue
        rows.append({"insect": r["insect"], "trial": r["trial"],
                     "start_yaw_deg": r["start_yaw_deg"],
                     **{f"{name}_{key}": run[key] for name, run in (("tracking", r), ("imu", b))
                        for key in ("success", "nav_time_s", "min_distance_m",
                                    "failure_reason")}})
    return rows


def _arena_axes(ax) -> None:
    sx, sy = ARENA_M
    draw_arena(ax, ARENA_M, wall_lw=1.0)
    d, w = OVEN_SIZE_M
    ax.add_patch(plt.Rectangle((OVEN_XY_M[0] - w / 2, OVEN_XY_M[1] - d / 2), w, d,
                               color="tab:red"))
    hx, hy = w / 2 + SUCCESS_RADIUS_M, d / 2 + SUCCESS_RADIUS_M
    ax.add_patch(plt.Rectangle((OVEN_XY_M[0] - hx, OVEN_XY_M[1] - hy), 2 * hx, 2 * hy,
                               fill=False, ls=":", color="tab:red"))
    ax.set_aspect("equal")
    ax.set_xlim(-sx / 2 - 0.1, sx / 2 + 0.1)
    ax.set_ylim(-sy / 2 - 0.1, sy / 2 + 0.1)


def plot_trajectories(path: Path, results: list[dict], n_max: int = 6) -> None:
    """Typical trajectories: the first trials of each insect, with the destinations (A) and
    their arrival circles, the frames with sightings, the IMU estimate (B)."""
    chosen = sorted(results, key=lambda r: (r["trial"], r["insect"]))[:n_max]
    cols = min(3, len(chosen))
    rows = math.ceil(len(chosen) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 4.6 * rows), squeeze=False)
    for ax, r in zip(axes.flat, chosen, strict=False):
        _arena_axes(ax)
        p = np.array([q[:6] for q in r["path"]], dtype=float)
        ax.plot(p[:, 1], p[:, 2], "k-", lw=1, label="true path", zorder=3)
        if r["variant"] == "imu":
            ax.plot(p[:, 4], p[:, 5], "-", color="tab:purple", lw=0.8, label="IMU estimate",
                    zorder=3)
        times = p[:, 0]
        for f in r["frames"]:
            j = min(int(np.searchsorted(times, f[0])), len(p) - 1)
            ax.plot(p[j, 1], p[j, 2], ".", ms=2.5, alpha=0.6, zorder=2,
                    color="tab:orange" if f[3] else "0.6")
        for i, dst in enumerate(r["destinations"]):
            color = "tab:blue" if dst["kind"] == "estimate" else "tab:green"
            ax.add_patch(plt.Circle((dst["x_m"], dst["y_m"]), 0.1, fill=False, color=color))
            ax.annotate(str(i + 1), (dst["x_m"], dst["y_m"]), fontsize=6, ha="center",
                        va="center", color=color)
        ax.plot(p[0, 1], p[0, 2], "go", ms=4)
        outcome = f"{r['nav_time_s']:.0f} s" if r["success"] else "failed"
        ax.set_title(f"{r['insect']} #{r['trial']}: {outcome}", fontsize=8)
        ax.tick_params(labelsize=6)
    for ax in list(axes.flat)[len(chosen):]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=6, loc="lower left")
    fig.suptitle(f"oven, variant {results[0]['variant']}: destinations (blue: estimates, "
                 "green: dither) with 10 cm arrival circles, frames (orange: sighting)",
                 fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_thermal_and_distance(path: Path, results: list[dict]) -> None:
    """Thermal information (share of pixels in 28-38 C) and true distance to the oven
    against time, every trial."""
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for r in results:
        color = "tab:green" if r["success"] else "tab:red"
        f = np.array([[q[0], q[1]] for q in r["frames"]], dtype=float)
        if f.size:
            a1.plot(f[:, 0], f[:, 1], "-", lw=0.7, color=color, alpha=0.6)
        p = np.array([[q[0], q[6]] for q in r["path"]], dtype=float)
        a2.plot(p[:, 0], p[:, 1], "-", lw=0.7, color=color, alpha=0.6)
    for y, label in ((0.2, "estimate 0.2 %"), (4.9, "phase III 4.9 %")):
        a1.axhline(y, ls="--", color="0.4", lw=0.8)
        a1.annotate(label, (1, y), fontsize=7, va="bottom")
    a1.set_yscale("symlog", linthresh=0.2)
    a1.set_ylim(bottom=0.0)
    a1.set_ylabel("thermal information (%)")
    a2.axhline(SUCCESS_RADIUS_M, ls="--", color="0.4", lw=0.8)
    a2.set_ylabel("distance to oven (m)")
    a2.set_xlabel("time (s)")
    a1.set_title(f"oven, variant {results[0]['variant']} (green: success, red: failure)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


STUDY = Study(
    "oven", "SPEC 3 oven experiment: thermal-source navigation with tracking (variant A) or "
    "the IMU (variant B)",
    (seed_option(), insects_option(3),
     trials_option(None, "trials per insect", default_text="10 tracking / 3 imu per insect"),
     Option("variant", "tracking", "navigation variant (both: same insects and seeds, side by "
            "side)", choices=("tracking", "imu", "both")),
     Option("mode", "predictive", "steering rule", choices=("plain", "predictive")),
     Option("oven_c", 36.0, "oven surface temperature, C (SPEC 3: 28-50)",
            number(float, 28.0, 50.0))),
    lambda out, o, runner: run_oven_study(out, o["variant"], o["insects"], o["trials"],
                                          o["seed"], o["oven_c"], o["mode"], runner),
    on_runner=True)
