"""Natural-walk study, trajectory analysis: thresholds, labelled runs and what one walk shows
(``measure``); see the package docstring for the method."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np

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
