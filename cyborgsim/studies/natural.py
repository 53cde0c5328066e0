"""Natural-walk study: simulate insects walking naturally, then recover the SPEC section 6
parameters from their trajectories alone.

Protocol: each insect of the seed's cohort starts at the arena centre with a random heading and
walks under ``PhysicsWorld`` + ``InsectBrain(NaturalWalk)`` with no stimulation; the true pose
is recorded at 100 Hz. The walks are trials of the study runner (``cyborgsim.studies.runner``,
one per insect, in Dask worker processes; each finished walk is kept, so a rerun resumes); each
is analysed where it ran and the walks, decisions, stops and exits are pooled, the way a lab
pools its animals. Pooling is what makes the rare events measurable: an insect makes
about 7 exits an hour, and beta and P_exit need a few hundred to be known within 15 %.
Default arena 1 m x 1 m (the issue's wall-check box): big enough for free walks of several L
(17.5 cm) between walls, small enough that the insect reaches the walls within minutes and
follows them, so both regimes are measured. In a 2 m box the insect (seed 0), turning
persistently, stayed in the open for the whole 30 min and wall following went unmeasured.

Trajectory analysis (nothing read back from the state machine):
- every sample is labelled *turning* (|yaw rate| over 0.3 s, about one step, above 10 deg/s;
  straight walking wobbles within ~5 deg/s), else *walking* (speed over 0.3 s above 30 % of
  the median walking speed), else *still*; runs under 0.15 s, and "walks" that get less than
  1 cm anywhere (the body rocking in a pause), join the preceding run;
- the *wall band* is the thorax within 4 cm of a wall: capture (an antenna reading of 2 cm)
  happens with the thorax at most ~3.6 cm from the wall, and wall following holds it ~2.5 cm;
  the wall-following share is the share of time in the band;
- free walks are walking runs mostly outside the band. Their length (net displacement) is
  fitted as a normal with right-censoring: a walk that ends in the band was (most likely) cut
  short by wall capture, so it only says L > its length;
- a *decision* in free walking is the pause (turning and still runs) after a free walk that
  ended outside the band; its turn angle is the heading change across it, and it holds a stop
  if it holds a still run of at least 1 s. Persistence: consecutive decisions turning the same
  way. Kappa: von Mises fit (mean 0) of the turn angles of at least 8 deg, conditioned on
  that floor: a turn on the spot of a few degrees lasts a fraction of a second at 20 deg/s and
  often blurs into the walking wobble, so small turns are undercounted and an unconditioned
  fit would read kappa low (checked against the state machine's own log, see below);
- stops are still runs of at least 1 s (the detection floor); their durations are fitted as a
  normal truncated at that floor, which recovers the specified N(36, 24) s truncated at 0;
- along walls one walk of L ends in one decision, so the wall decisions are estimated as the
  distance walked along walls over the fitted mean L. Stop probability pools free and wall
  decisions; exit probability is exits per wall decision. An exit is a pause and the walk
  after it, where the pause starts within 6 cm of a wall after 10 s (90 %) in the band and the
  pause and walk take the thorax more than 4.5 cm from every wall (wall following never took it
  beyond 4.1 cm, and the walk may meet the next wall before it ends). The pause holds the exit
  turn: made in place, it swings the thorax out by up to ~1 cm; made walking along an arc
  (radius = natural speed / turn rate, ~5.7 cm), a steep exit's turn alone carries it ~6 cm
  out, so the walk after it starts well clear of the band;
- beta is the angle from the wall's direction the insect was walking along to the exit walk's
  heading. It is measured only where it is defined and observable whatever its value: the
  exit starts from straight wall following (heading within 15 deg of the wall, thorax within
  3 cm of it, no second wall within 6 cm) with 25 cm of wall clear ahead. Near a corner a
  shallow exit meets the next wall before it clears the band, so it would be missed or read
  as the next turn, and only steep exits would be measured there. The log-normal is fitted to
  the angles of at least 10 deg, conditioned on that floor: a shallower exit gains under
  ~3 cm in one walk and is rarely seen;
- walk lengths are fitted up to 30 cm, conditioned on that: a longer "walk" is two walks
  joined by an unseen small turn (a single L exceeds 30 cm with probability 0.5 %).

Checking the analysis: ``NaturalWalk`` logs what it draws (``DrawLog``); the summary reports,
per parameter, the value of those draws (``realized``, pooled over the insects) and the
analysis's error against it (``error_vs_realized``). The analysis never reads the log. The
floors and thresholds above were set from the log of a development run (seed 0, 24 insects x
60 min): what the trajectory showed of each drawn turn and exit, by angle.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import math
import time
from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from scipy import optimize, special, stats

from cyborgsim.body.brain import InsectBrain
from cyborgsim.body.natural_walk import DrawLog, NaturalWalk, NaturalWalkParams
from cyborgsim.body.profiles import InsectProfile, cohort
from cyborgsim.runs.outputs import write_json
from cyborgsim.studies.runner import RunnerConfig, Trial, TrialResults, run_trials
from cyborgsim.worlds.arenas import InsectArena
from cyborgsim.worlds.physics import InsectPlacement, PhysicsWorld

WALL_BAND_M = 0.04
SMOOTH_S = 0.3
TURNING_DPS = 10.0
WALKING_SHARE = 0.3
MIN_RUN_S = 0.15
MIN_STOP_S = 1.0
MIN_WALK_M = 0.01
MIN_TURN_DEG = 8.0
MAX_WALK_M = 0.30
MIN_DEPARTURE_DEG = 10.0
HEADING_WINDOW_S = 0.5
MIN_WALL_EPISODE_S = 10.0
EXIT_START_M = 0.06
EXIT_CLEAR_M = 0.045
ALIGNED_DEG = 15.0
FOLLOWING_M = 0.03
CLEAR_AHEAD_M = 0.25

MIN_PRECISE_N = 30


@dataclasses.dataclass(frozen=True)
class Trajectory:
    """True thorax pose at a fixed rate: time (s), position (m), unwrapped yaw (rad)."""

    t_s: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    yaw_rad: np.ndarray
    arena_size_m: tuple[float, float]

    @property
    def dt_s(self) -> float:
        return float(self.t_s[1] - self.t_s[0])

    def wall_distance_m(self) -> np.ndarray:
        """Distance of the thorax from the nearest wall of the rectangular arena, m."""
        half_x, half_y = self.arena_size_m[0] / 2, self.arena_size_m[1] / 2
        return np.minimum(half_x - np.abs(self.x_m), half_y - np.abs(self.y_m))


@dataclasses.dataclass(frozen=True)
class Run:
    """A maximal run of samples with one label: [i0, i1)."""

    label: str  # "walk", "turn" or "still"
    i0: int
    i1: int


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


# --------------------------------------------------------------------- segmentation
def _windowed_rates(tr: Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """Speed (m/s) and yaw rate (rad/s) over a centred window of SMOOTH_S."""
    h = max(1, round(SMOOTH_S / tr.dt_s / 2))
    n = len(tr.t_s)
    hi = np.minimum(np.arange(n) + h, n - 1)
    lo = np.maximum(np.arange(n) - h, 0)
    span = (hi - lo) * tr.dt_s
    speed = np.hypot(tr.x_m[hi] - tr.x_m[lo], tr.y_m[hi] - tr.y_m[lo]) / span
    yaw_rate = (tr.yaw_rad[hi] - tr.yaw_rad[lo]) / span
    return speed, yaw_rate


def label_runs(tr: Trajectory) -> list[Run]:
    """Split the trajectory into walking, turning and still runs."""
    speed, yaw_rate = _windowed_rates(tr)
    turning = np.abs(yaw_rate) > math.radians(TURNING_DPS)
    moving = speed[(speed > 0.002) & ~turning]
    threshold = WALKING_SHARE * (float(np.median(moving)) if moving.size else 0.01)
    labels = np.where(turning, 2, np.where(speed > threshold, 1, 0))
    edges = np.flatnonzero(np.diff(labels)) + 1
    starts = np.concatenate([[0], edges])
    ends = np.concatenate([edges, [len(labels)]])
    names = ("still", "walk", "turn")
    min_len = round(MIN_RUN_S / tr.dt_s)
    runs: list[Run] = []
    for i0, i1 in zip(starts, ends, strict=True):
        label = names[labels[i0]]
        if runs and (i1 - i0 < min_len or runs[-1].label == label):
            runs[-1] = Run(runs[-1].label, runs[-1].i0, int(i1))
        else:
            runs.append(Run(label, int(i0), int(i1)))
    # A "walk" that goes nowhere is the body rocking in a pause: join it to the one before
    # (or after, at the start).
    cleaned: list[Run] = []
    for r in runs:
        net = math.hypot(tr.x_m[r.i1 - 1] - tr.x_m[r.i0], tr.y_m[r.i1 - 1] - tr.y_m[r.i0])
        if r.label == "walk" and net < MIN_WALK_M and cleaned:
            r = Run(cleaned[-1].label, r.i0, r.i1)
        if cleaned and cleaned[-1].label == r.label:
            cleaned[-1] = Run(r.label, cleaned[-1].i0, r.i1)
        else:
            cleaned.append(r)
    return cleaned


def _mean_heading(yaw: np.ndarray) -> float:
    return float(np.arctan2(np.mean(np.sin(yaw)), np.mean(np.cos(yaw))))


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


# --------------------------------------------------------------------- fits
def fit_censored_normal(complete: np.ndarray, censored: np.ndarray,
                        upper: float = math.inf) -> tuple[float, float]:
    """ML mean and sd of a normal from complete values and right-censored ones (> value),
    conditioned on values <= ``upper``: complete values above it are dropped, and censored
    ones at or above it say nothing and are dropped too."""
    complete = np.asarray(complete, dtype=float)
    censored = np.asarray(censored, dtype=float)
    complete = complete[complete <= upper]
    censored = censored[censored < upper]

    def nll(theta: np.ndarray) -> float:
        mu, log_sd = theta
        sd = math.exp(log_sd)
        below = stats.norm.logcdf(upper, mu, sd) if math.isfinite(upper) else 0.0
        tail = stats.norm.sf(censored, mu, sd) - stats.norm.sf(upper, mu, sd)
        return -(np.sum(stats.norm.logpdf(complete, mu, sd))
                 + np.sum(np.log(np.maximum(tail, 1e-300)))
                 - (complete.size + censored.size) * below)
    start = np.array([np.mean(complete), math.log(max(np.std(complete), 1e-3))])
    res = optimize.minimize(nll, start, method="Nelder-Mead")
    return float(res.x[0]), float(math.exp(res.x[1]))


def fit_truncated_normal(values: np.ndarray, low: float) -> tuple[float, float]:
    """ML mean and sd of the parent normal of values observed only above ``low``."""
    def nll(theta: np.ndarray) -> float:
        mu, log_sd = theta
        sd = math.exp(log_sd)
        return -(np.sum(stats.norm.logpdf(values, mu, sd))
                 - len(values) * stats.norm.logsf(low, mu, sd))
    start = np.array([np.mean(values), math.log(max(np.std(values), 1e-3))])
    res = optimize.minimize(nll, start, method="Nelder-Mead")
    return float(res.x[0]), float(math.exp(res.x[1]))


def fit_log_normal(values: np.ndarray, low: float) -> tuple[float, float]:
    """ML median and geometric sd of a log-normal from the values >= ``low`` (>0), conditioned
    on that floor; NaN with fewer than two such values."""
    kept = np.asarray(values, dtype=float)
    kept = kept[kept >= low]
    if kept.size < 2:
        return math.nan, math.nan
    mu, sigma = fit_truncated_normal(np.log(kept), math.log(low))
    return math.exp(mu), math.exp(sigma)


def fit_von_mises_kappa(angles_rad: np.ndarray, min_abs_rad: float = 0.0) -> float:
    """ML concentration of a von Mises with mean 0 from the angles with |angle| >= min_abs_rad
    (the others are dropped and the likelihood conditioned on |angle| >= min_abs_rad)."""
    kept = np.abs(np.asarray(angles_rad, dtype=float))
    kept = kept[kept >= min_abs_rad]
    if kept.size == 0:
        return 0.0
    sum_cos = float(np.sum(np.cos(kept)))

    def nll(kappa: float) -> float:
        # log I0(k) = log i0e(k) + k; P(|angle| >= a) = 2 sf(a).
        log_norm = math.log(special.i0e(kappa)) + kappa
        log_kept = math.log(2.0 * stats.vonmises.sf(min_abs_rad, kappa)) if min_abs_rad else 0.0
        return -(kappa * sum_cos - kept.size * (log_norm + log_kept))

    return float(optimize.minimize_scalar(nll, bounds=(0.0, 500.0), method="bounded").x)


# --------------------------------------------------------------------- analysis
@dataclasses.dataclass
class Measurements:
    """What the trajectory shows (angles rad, lengths m, durations s)."""

    runs: list[Run]
    in_band: np.ndarray
    walk_lengths_m: np.ndarray  # free walks that ended outside the wall band
    censored_lengths_m: np.ndarray  # free walks that ended in the band (or at the end)
    walk_speeds_mps: np.ndarray  # of the complete free walks
    turn_angles_rad: np.ndarray  # one per free decision, signed (+ counter-clockwise)
    decision_stopped: np.ndarray  # per free decision: a stop followed the turn
    same_way: np.ndarray  # per pair of consecutive free decisions: turned the same way
    stop_durations_s: np.ndarray
    stop_in_band: np.ndarray
    wall_distance_m: float  # walked along walls (forward odometry in the band)
    exits: int
    departure_angles_rad: np.ndarray  # per exit; NaN for an exit made in a corner
    exit_t_s: np.ndarray  # per exit: when its walk started

    @property
    def departures_rad(self) -> np.ndarray:
        """The departure angles that could be measured (exits not made in a corner)."""
        return self.departure_angles_rad[np.isfinite(self.departure_angles_rad)]


def measure(tr: Trajectory) -> Measurements:
    """Recover walks, turns, stops and wall exits from the trajectory alone."""
    runs = label_runs(tr)
    n = len(tr.t_s)
    dt = tr.dt_s
    wall_m = tr.wall_distance_m()
    in_band = wall_m < WALL_BAND_M
    window = round(HEADING_WINDOW_S / dt)
    yaw = tr.yaw_rad

    def net_m(run: Run) -> float:
        return float(math.hypot(tr.x_m[run.i1 - 1] - tr.x_m[run.i0],
                                tr.y_m[run.i1 - 1] - tr.y_m[run.i0]))

    walks = [k for k, r in enumerate(runs) if r.label == "walk"]
    free = {k for k in walks if np.mean(in_band[runs[k].i0:runs[k].i1]) < 0.5}
    complete = {k for k in free if not in_band[runs[k].i1 - 1] and runs[k].i1 < n}
    lengths = [net_m(runs[k]) for k in sorted(complete)]
    speeds = [net_m(runs[k]) / ((runs[k].i1 - runs[k].i0) * dt) for k in sorted(complete)]
    censored = [net_m(runs[k]) for k in sorted(free - complete)]

    def is_stop(run: Run) -> bool:
        return run.label == "still" and (run.i1 - run.i0) * dt >= MIN_STOP_S and run.i1 < n

    # Free decisions: the pause between a complete free walk and the next walk.
    turns, stopped, decision_after = [], [], {}
    for a, b in itertools.pairwise(walks):
        if a not in complete:
            continue
        before = _mean_heading(yaw[max(runs[a].i0, runs[a].i1 - window):runs[a].i1])
        after = _mean_heading(yaw[runs[b].i0:min(runs[b].i1, runs[b].i0 + window)])
        decision_after[a] = len(turns)
        turns.append(_wrap(after - before))
        stopped.append(any(is_stop(r) for r in runs[a + 1:b]))
    same_way = []
    for a, b in itertools.pairwise(walks):
        if a in decision_after and b in decision_after:
            same_way.append(np.sign(turns[decision_after[a]]) == np.sign(turns[decision_after[b]]))

    stops = [r for r in runs if is_stop(r)]
    durations = [(r.i1 - r.i0) * dt for r in stops]
    stop_in_band = [bool(in_band[(r.i0 + r.i1) // 2]) for r in stops]

    # Along walls: forward odometry of the non-still samples in the band, free walks excluded.
    moving_along_wall = in_band.copy()
    for k, r in enumerate(runs):
        if r.label == "still" or k in free:
            moving_along_wall[r.i0:r.i1] = False
    fwd = (np.diff(tr.x_m) * np.cos(yaw[:-1]) + np.diff(tr.y_m) * np.sin(yaw[:-1]))
    wall_distance = float(np.sum(fwd[moving_along_wall[:-1]]))

    # Exits: a pause (the exit turn, in place or along an arc) that starts near a wall after
    # MIN_WALL_EPISODE_S (mostly) in the band, and the walk after it, taking the insect clear
    # of the band (it may meet the next wall before the walk ends).
    episode = round(MIN_WALL_EPISODE_S / dt)
    exits, departures, exit_t = 0, [], []
    for k in walks:
        r = runs[k]
        pause_start = r.i0
        q = k - 1
        while q >= 0 and runs[q].label != "walk":
            pause_start = runs[q].i0
            q -= 1
        if (pause_start < episode or wall_m[pause_start] > EXIT_START_M
                or np.mean(in_band[pause_start - episode:pause_start]) < 0.9
                or wall_m[pause_start:r.i1].max() < EXIT_CLEAR_M):
            continue
        exits += 1
        exit_t.append(float(tr.t_s[r.i0]))
        # beta: from the wall's direction the insect was walking along to the new heading;
        # not defined in a corner (two walls within EXIT_START_M).
        half_x, half_y = tr.arena_size_m[0] / 2, tr.arena_size_m[1] / 2
        x, y = tr.x_m[pause_start], tr.y_m[pause_start]
        if max(half_x - abs(x), half_y - abs(y)) < EXIT_START_M:
            departures.append(math.nan)
            continue
        tangent = math.pi / 2 if half_x - abs(x) < half_y - abs(y) else 0.0
        before = _mean_heading(yaw[pause_start - window:pause_start])
        if math.cos(before - tangent) < 0.0:
            tangent += math.pi
        ahead = (half_x - math.cos(tangent) * x if abs(math.cos(tangent)) > 0.5
                 else half_y - math.sin(tangent) * y)
        if (abs(_wrap(before - tangent)) > math.radians(ALIGNED_DEG)
                or wall_m[pause_start] > FOLLOWING_M or ahead < CLEAR_AHEAD_M):
            departures.append(math.nan)
            continue
        after = _mean_heading(yaw[r.i0:min(r.i1, r.i0 + window)])
        departures.append(abs(_wrap(after - tangent)))
    return Measurements(runs, in_band, np.array(lengths), np.array(censored), np.array(speeds),
                        np.array(turns), np.array(stopped, dtype=bool),
                        np.array(same_way, dtype=bool), np.array(durations),
                        np.array(stop_in_band, dtype=bool), wall_distance, exits,
                        np.array(departures), np.array(exit_t))


def pool_measurements(parts: list[Measurements]) -> Measurements:
    """The insects' measurements as one sample (arrays joined, counts added; no runs).
    Consecutive-decision pairs stay within each insect."""
    values: dict = {}
    for field in dataclasses.fields(Measurements):
        items = [getattr(m, field.name) for m in parts]
        if field.name == "runs":
            values[field.name] = []
        elif isinstance(items[0], np.ndarray):
            values[field.name] = np.concatenate(items)
        else:
            values[field.name] = sum(items)
    return Measurements(**values)


# --------------------------------------------------------------------- summary
def parameter_entry(measured: float | None, specified: float | None, n: int,
           spread: float = 0.0, ci95: tuple[float, float] | None = None,
           **extra: object) -> dict:
    """One recovered parameter; recovered = within 15 % of the specified value or within its
    stated spread, whichever is wider. ``ci95``: the estimate's 95 % sampling interval;
    consistent = the specified value lies inside it (the estimate differs from it by no more
    than sampling noise allows); precise_enough = the interval is no wider than the tolerance
    on either side, so the study had samples enough to tell a miss from noise (never from
    fewer than MIN_PRECISE_N samples, too few for a bootstrap interval to be trusted)."""
    entry: dict = {"measured": measured, "specified": specified, "n": n}
    if specified is not None:
        tolerance = max(0.15 * abs(specified), spread)
        entry["tolerance"] = tolerance
        entry["recovered"] = measured is not None and abs(measured - specified) <= tolerance
        if ci95 is not None:
            entry["ci95"] = [float(ci95[0]), float(ci95[1])]
            entry["consistent_with_specified"] = bool(ci95[0] <= specified <= ci95[1])
            entry["precise_enough"] = bool(n >= MIN_PRECISE_N
                                           and (ci95[1] - ci95[0]) / 2 <= tolerance)
    entry.update(extra)
    return entry


def _wilson(successes: float, trials: float) -> tuple[float, float] | None:
    """95 % Wilson score interval of a proportion."""
    if trials <= 0:
        return None
    z = 1.96
    p = successes / trials
    centre = (p + z * z / (2 * trials)) / (1 + z * z / trials)
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / (
        1 + z * z / trials)
    return centre - half, centre + half


def _bootstrap(values: np.ndarray, statistic, seed: int = 0,
               resamples: int = 400) -> tuple[float, float] | None:
    """95 % percentile bootstrap interval of ``statistic(values)``."""
    values = np.asarray(values)
    if len(values) < 3:
        return None
    rng = np.random.default_rng(seed)
    stats = [statistic(values[rng.integers(0, len(values), len(values))])
             for _ in range(resamples)]
    return float(np.nanpercentile(stats, 2.5)), float(np.nanpercentile(stats, 97.5))


def summarise(m: Measurements, params: NaturalWalkParams,
               speeds: list[tuple[float, float]]) -> dict:
    """Measured vs specified, per FSM parameter (see the module docstring for the method).
    ``speeds``: per insect with complete free walks, (mean walk speed measured, the profile's
    natural speed), m/s."""
    p = params
    n_walks = len(m.walk_lengths_m) + len(m.censored_lengths_m)
    length_mean = length_sd = None
    # Walks as rows (length m, 1 if censored), so that the bootstrap resamples them together.
    walks = np.concatenate([np.column_stack([m.walk_lengths_m, np.zeros(len(m.walk_lengths_m))]),
                            np.column_stack([m.censored_lengths_m,
                                             np.ones(len(m.censored_lengths_m))])])

    def fit_walks(rows: np.ndarray) -> tuple[float, float]:
        censored = rows[:, 1] > 0
        return fit_censored_normal(rows[~censored, 0], rows[censored, 0], MAX_WALK_M)

    if len(m.walk_lengths_m) >= 3:
        length_mean, length_sd = fit_walks(walks)
    min_turn = math.radians(MIN_TURN_DEG)
    fit_kappa = functools.partial(fit_von_mises_kappa, min_abs_rad=min_turn)
    kappa = fit_kappa(m.turn_angles_rad) if len(m.turn_angles_rad) >= 3 else None
    persistence = float(np.mean(m.same_way)) if len(m.same_way) else None
    free_stops = int(np.sum(m.decision_stopped))
    wall_stops = int(np.sum(m.stop_in_band))
    wall_decisions = m.wall_distance_m / length_mean if length_mean else None
    if wall_decisions is not None and wall_decisions < 1.0:
        wall_decisions = None  # (almost) no walking along walls: nothing to count against
    decisions = len(m.decision_stopped) + (wall_decisions or 0.0)
    stop_probability = (free_stops + wall_stops) / decisions if decisions > 0 else None
    stop_mean = stop_sd = None
    if len(m.stop_durations_s) >= 3:
        stop_mean, stop_sd = fit_truncated_normal(m.stop_durations_s, MIN_STOP_S)
    exit_probability = m.exits / wall_decisions if wall_decisions else None
    n_beta = len(m.departures_rad)
    beta_median = beta_gsd = None
    if np.sum(np.degrees(m.departures_rad) >= MIN_DEPARTURE_DEG) >= 3:
        beta_median, beta_gsd = fit_log_normal(np.degrees(m.departures_rad), MIN_DEPARTURE_DEG)
    speed = float(np.mean([v for v, _ in speeds])) if speeds else None
    own_speed = float(np.mean([v for _, v in speeds])) if speeds else None
    return {
        "straight_walk_length_m": parameter_entry(
            length_mean, p.walk_length_mean_m, n_walks, p.walk_length_sd_m,
            ci95=_bootstrap(walks, lambda v: fit_walks(v)[0]),
            complete=len(m.walk_lengths_m), censored=len(m.censored_lengths_m),
            longer_than_max=int(np.sum(m.walk_lengths_m > MAX_WALK_M)),
            method=f"normal ML fit, walks ending in the wall band right-censored, conditioned "
                   f"on L <= {MAX_WALK_M} m (longer ones: two walks joined by an unseen turn)"),
        "straight_walk_length_sd_m": parameter_entry(
            length_sd, p.walk_length_sd_m, n_walks,
            ci95=_bootstrap(walks, lambda v: fit_walks(v)[1])),
        "turn_angle_kappa": parameter_entry(
            kappa, p.turn_kappa, len(m.turn_angles_rad),
            ci95=_bootstrap(m.turn_angles_rad, fit_kappa),
            fitted_turns=int(np.sum(np.abs(m.turn_angles_rad) >= min_turn)),
            method=f"von Mises ML fit conditioned on |alpha| >= {MIN_TURN_DEG} deg",
            mean_abs_turn_deg=(float(np.degrees(np.mean(np.abs(m.turn_angles_rad))))
                               if len(m.turn_angles_rad) else None),
            note="concentration open in SPEC; specified = the model's chosen value"),
        "turn_persistence": parameter_entry(persistence, p.turn_persistence, len(m.same_way),
                                   ci95=_wilson(float(np.sum(m.same_way)), len(m.same_way))),
        "stop_probability": parameter_entry(
            stop_probability, p.stop_probability, round(decisions),
            ci95=_wilson(free_stops + wall_stops, decisions),
            free_decisions=len(m.decision_stopped), free_stops=free_stops,
            wall_decisions_estimated=wall_decisions, wall_stops=wall_stops,
            method="stops per decision; wall decisions = distance along walls / fitted L"),
        "stop_duration_s": parameter_entry(
            stop_mean, p.stop_mean_s, len(m.stop_durations_s), p.stop_sd_s,
            ci95=_bootstrap(m.stop_durations_s,
                            lambda v: fit_truncated_normal(v, MIN_STOP_S)[0]),
            raw_mean_s=float(np.mean(m.stop_durations_s)) if len(m.stop_durations_s) else None,
            method=f"parent normal of a normal truncated at the {MIN_STOP_S} s detection floor"),
        "stop_duration_sd_s": parameter_entry(stop_sd, p.stop_sd_s, len(m.stop_durations_s)),
        "exit_probability": parameter_entry(exit_probability, p.exit_probability, m.exits,
                                   ci95=_wilson(m.exits, wall_decisions or 0.0),
                                   wall_decisions_estimated=wall_decisions),
        "departure_angle_median_deg": parameter_entry(
            beta_median, p.departure_median_deg, n_beta,
            ci95=_bootstrap(np.degrees(m.departures_rad),
                            lambda v: fit_log_normal(v, MIN_DEPARTURE_DEG)[0]),
            values_deg=np.degrees(m.departures_rad),
            fitted_exits=int(np.sum(np.degrees(m.departures_rad) >= MIN_DEPARTURE_DEG)),
            method=f"log-normal ML fit conditioned on beta >= {MIN_DEPARTURE_DEG} deg",
            note="exits made in a corner have no single wall to measure beta from"),
        "departure_angle_gsd": parameter_entry(
            beta_gsd, p.departure_gsd, n_beta,
            ci95=_bootstrap(np.degrees(m.departures_rad),
                            lambda v: fit_log_normal(v, MIN_DEPARTURE_DEG)[1])),
        "wall_following_share": parameter_entry(
            float(np.mean(m.in_band)), None, len(m.in_band),
            band_m=WALL_BAND_M, criterion="> 0.5 in a 1 m x 1 m box (issue 3); SPEC gives none"),
        "natural_speed_mps": parameter_entry(
            speed, own_speed, len(speeds), 0.0,
            walks=len(m.walk_speeds_mps),
            sd_between_insects=float(np.std([v for v, _ in speeds])) if speeds else None,
            sd_walks=float(np.std(m.walk_speeds_mps)) if len(m.walk_speeds_mps) else None,
            method="mean over insects of the mean speed of complete free walks",
            population="2.0 +- 0.3 cm/s (SPEC); specified = the mean of these insects' own "
                       "natural speeds"),
    }


def realized_parameters(drawn: DrawLog) -> dict[str, float | None]:
    """The parameters of what the state machine actually drew, keyed like the summary: the
    sample the trajectory analysis should recover. It differs from the specified values by
    sampling alone."""
    lengths = np.array(drawn.walk_lengths_m)
    turns = np.array(drawn.free_turns_rad)
    stops = np.array(drawn.stop_durations_s)
    departures = np.degrees(drawn.departures_rad)
    stop_mean = stop_sd = None
    if len(stops) >= 3:
        stop_mean, stop_sd = fit_truncated_normal(stops, 0.0)
    log_beta = np.log(departures)
    return {
        "straight_walk_length_m": float(np.mean(lengths)) if len(lengths) else None,
        "straight_walk_length_sd_m": float(np.std(lengths)) if len(lengths) > 1 else None,
        "turn_angle_kappa": fit_von_mises_kappa(turns) if len(turns) else None,
        "turn_persistence": (float(np.mean(np.sign(turns[1:]) == np.sign(turns[:-1])))
                             if len(turns) > 1 else None),
        "stop_probability": (float(np.mean(drawn.decisions_stopped))
                             if drawn.decisions_stopped else None),
        "stop_duration_s": stop_mean,
        "stop_duration_sd_s": stop_sd,
        "exit_probability": (float(np.mean(drawn.wall_decisions_exit))
                             if drawn.wall_decisions_exit else None),
        "departure_angle_median_deg": float(np.exp(np.mean(log_beta))) if len(log_beta) else None,
        "departure_angle_gsd": (float(np.exp(np.std(log_beta, ddof=1)))
                                if len(log_beta) > 1 else None),
    }


PATH_EVERY = 10  # the first insect's path is kept for its plot at 100 Hz / PATH_EVERY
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
        _plot_path(out_dir / "path.png", first.path, first.measurements)
    _plot_distributions(out_dir / "distributions.png", m, recovered, params)
    return summary


# --------------------------------------------------------------------- plots
def _plot_path(path: Path, tr: Trajectory, m: Measurements) -> None:
    """``tr``: the path one sample in PATH_EVERY; ``m``: measured on the whole trajectory."""
    fig, ax = plt.subplots(figsize=(6.5, 6.5))
    colours = {"walk": "tab:blue", "turn": "tab:green", "still": "k"}
    dt = tr.dt_s / PATH_EVERY
    for r in m.runs:
        i0, i1 = r.i0 // PATH_EVERY, -(-r.i1 // PATH_EVERY)
        if r.label == "still":
            if (r.i1 - r.i0) * dt >= MIN_STOP_S:
                ax.plot(tr.x_m[i0], tr.y_m[i0], "o", ms=3, color="k")
            continue
        sl = slice(i0, min(i1 + 1, len(tr.t_s)))
        ax.plot(tr.x_m[sl], tr.y_m[sl], lw=0.7, color=colours[r.label])
    half_x, half_y = tr.arena_size_m[0] / 2, tr.arena_size_m[1] / 2
    ax.add_patch(plt.Rectangle((-half_x, -half_y), 2 * half_x, 2 * half_y, fill=False, lw=2))
    b = WALL_BAND_M
    ax.add_patch(plt.Rectangle((-half_x + b, -half_y + b), 2 * (half_x - b), 2 * (half_y - b),
                               fill=False, lw=0.6, ls=":", color="0.5"))
    ax.plot(tr.x_m[0], tr.y_m[0], "r*", ms=10)
    exit_i = np.minimum(np.searchsorted(tr.t_s, m.exit_t_s), len(tr.t_s) - 1)
    ax.plot(tr.x_m[exit_i], tr.y_m[exit_i], "v", ms=5, color="tab:red", label="wall exits")
    if len(exit_i):
        ax.legend(fontsize=8, loc="upper right")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"Natural walk, {tr.t_s[-1] / 60:.0f} min: walks (blue), turns (green), "
                 "stops (dots)\n dotted: 4 cm wall band", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _plot_distributions(path: Path, m: Measurements, rec: dict,
                        p: NaturalWalkParams) -> None:
    fig, axes = plt.subplots(2, 3, figsize=(13, 7.5))
    ax = axes[0, 0]
    cm = np.linspace(0, 35, 200)
    ax.hist(100 * m.walk_lengths_m, bins=12, density=True, alpha=0.6, label="complete")
    if len(m.censored_lengths_m):
        ax.hist(100 * m.censored_lengths_m, bins=12, density=True, histtype="step",
                label="censored (ended at a wall)")
    ax.plot(cm, stats.norm.pdf(cm, 100 * p.walk_length_mean_m, 100 * p.walk_length_sd_m),
            "k-", label="specified")
    fit = rec["straight_walk_length_m"]["measured"], rec["straight_walk_length_sd_m"]["measured"]
    if fit[0] is not None:
        ax.plot(cm, stats.norm.pdf(cm, 100 * fit[0], 100 * fit[1]), "r--", label="fitted")
    ax.axvline(100 * MAX_WALK_M, ls=":", color="0.4", label="fitted up to here")
    ax.set_xlabel("straight-walk length (cm)")
    ax.legend(fontsize=7)
    ax = axes[0, 1]
    deg = np.linspace(-180, 180, 361)
    ax.hist(np.degrees(m.turn_angles_rad), bins=np.arange(-180, 181, 20), density=True,
            alpha=0.6)
    ax.plot(deg, stats.vonmises.pdf(np.radians(deg), p.turn_kappa) * math.pi / 180, "k-",
            label=f"specified kappa {p.turn_kappa:g}")
    kappa = rec["turn_angle_kappa"]["measured"]
    if kappa is not None:
        ax.plot(deg, stats.vonmises.pdf(np.radians(deg), kappa) * math.pi / 180, "r--",
                label=f"fitted kappa {kappa:.2f}")
    for sign in (-1, 1):
        ax.axvline(sign * MIN_TURN_DEG, ls=":", color="0.4",
                   label="fitted beyond +-" + f"{MIN_TURN_DEG:g} deg" if sign > 0 else None)
    ax.set_xlabel("turn angle (deg, + CCW)")
    ax.legend(fontsize=7)
    ax = axes[0, 2]
    sec = np.linspace(0, 120, 241)
    ax.hist(m.stop_durations_s, bins=np.arange(0, 121, 10), density=True, alpha=0.6)
    lo = stats.norm.sf(0.0, p.stop_mean_s, p.stop_sd_s)
    ax.plot(sec, stats.norm.pdf(sec, p.stop_mean_s, p.stop_sd_s) / lo, "k-",
            label="specified N(36, 24) s > 0")
    fit = rec["stop_duration_s"]["measured"], rec["stop_duration_sd_s"]["measured"]
    if fit[0] is not None:
        ax.plot(sec, stats.norm.pdf(sec, *fit) / stats.norm.sf(MIN_STOP_S, *fit), "r--",
                label=f"fitted N({fit[0]:.0f}, {fit[1]:.0f}) s > {MIN_STOP_S:g}")
    ax.set_xlabel("stop duration (s)")
    ax.legend(fontsize=7)
    ax = axes[1, 0]
    deg = np.linspace(1, 180, 300)
    if len(m.departures_rad):
        ax.hist(np.degrees(m.departures_rad), bins=np.arange(0, 181, 15), density=True,
                alpha=0.6)
    ax.plot(deg, stats.lognorm.pdf(deg, math.log(p.departure_gsd),
                                   scale=p.departure_median_deg), "k-",
            label="specified (median 36.6, gsd 2.1)")
    fit = (rec["departure_angle_median_deg"]["measured"],
           rec["departure_angle_gsd"]["measured"])
    if fit[1] is not None and fit[1] > 1.0:
        ax.plot(deg, stats.lognorm.pdf(deg, math.log(fit[1]), scale=fit[0]), "r--",
                label=f"fitted (median {fit[0]:.1f}, gsd {fit[1]:.2f})")
    ax.axvline(MIN_DEPARTURE_DEG, ls=":", color="0.4", label="fitted from here")
    ax.set_xlabel("wall-departure angle beta (deg)")
    ax.legend(fontsize=7)
    ax = axes[1, 1]
    keys = ("turn_persistence", "stop_probability", "exit_probability")
    xs = np.arange(len(keys))
    ax.bar(xs - 0.2, [rec[k]["specified"] for k in keys], 0.4, label="specified", color="0.6")
    ax.bar(xs + 0.2, [rec[k]["measured"] or 0.0 for k in keys], 0.4, label="measured")
    ax.set_xticks(xs, ["P_persist", "P_stop", "P_exit"])
    for x, k in zip(xs, keys, strict=True):
        ax.annotate(f"n={rec[k]['n']}", (x + 0.2, (rec[k]["measured"] or 0.0) + 0.01),
                    ha="center", fontsize=7)
    ax.legend(fontsize=7)
    ax = axes[1, 2]
    share = rec["wall_following_share"]["measured"]
    ax.bar(["along walls", "elsewhere"], [share, 1 - share], color=["tab:orange", "tab:blue"])
    ax.set_ylabel("share of time")
    ax.set_ylim(0, 1)
    ax.set_title(f"thorax within {100 * WALL_BAND_M:.0f} cm of a wall", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
