"""Natural walking: the state machine on a kinematic body (fast, statistical), and the innate
behaviours on the physics model (wall following, climbing a low box, turning from a tall one)."""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from cyborgsim.body.brain import InsectBrain
from cyborgsim.body.locomotion import BodyState, MotorGoal
from cyborgsim.body.natural_walk import (
    DrawLog,
    NaturalWalk,
    NaturalWalkParams,
    State,
    draw_departure_angle,
)
from cyborgsim.body.profiles import draw_cohort
from cyborgsim.studies.natural import (
    PATH_EVERY,
    Trajectory,
    WalkTask,
    cohort_tasks,
    fit_censored_normal,
    fit_log_normal,
    fit_truncated_normal,
    fit_von_mises_kappa,
    insect_result,
    measure,
    natural_trial,
    parameter_entry,
    pool_measurements,
    realized_parameters,
    run_natural_study,
    simulate_cohort,
    simulate_natural_walk,
    walk_task,
    walk_task_params,
)
from cyborgsim.studies.runner import RunnerConfig
from cyborgsim.worlds.arenas import Box, InsectArena
from cyborgsim.worlds.physics import InsectPlacement, PhysicsWorld

ROOT = Path(__file__).resolve().parents[1]
PROFILE = draw_cohort(1, seed=0)[0]
CUTOFF_M = 0.1
ANTENNA_BASE_M = (0.0175, 0.003)  # forward, lateral offset of the antenna rays (cockroach.xml)
ANTENNA_ANGLE_RAD = math.radians(30.0)


class KinematicBody:
    """A body that does exactly what the goal asks (unicycle), in an optional square box whose
    walls the antennae sense by ray casting like the model's rangefinders."""

    def __init__(self, half_size_m: float = math.inf, x_m: float = 0.0, yaw_rad: float = 0.0,
                 dt_s: float = 0.1):
        self.half = half_size_m
        self.x, self.y, self.yaw = x_m, 0.0, yaw_rad
        self.t = 0.0
        self.dt = dt_s
        self.goal = MotorGoal()

    def _ray_m(self, side: int) -> float:
        fx, lat = ANTENNA_BASE_M
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        bx = self.x + c * fx - s * side * lat
        by = self.y + s * fx + c * side * lat
        a = self.yaw + side * ANTENNA_ANGLE_RAD
        dx, dy = math.cos(a), math.sin(a)
        hits = [(math.copysign(self.half, d) - b) / d for b, d in ((bx, dx), (by, dy))
                if abs(d) > 1e-12]
        distance = min((h for h in hits if h >= 0), default=math.inf)
        return distance if distance < CUTOFF_M else CUTOFF_M

    def state(self) -> BodyState:
        return BodyState(self.t, self.x, self.y, self.yaw, 0.0, self.goal.forward_speed_mps,
                         self.goal.yaw_rate_radps, self._ray_m(1), self._ray_m(-1), CUTOFF_M)

    def step(self, goal: MotorGoal) -> None:
        self.goal = goal
        self.x += goal.forward_speed_mps * math.cos(self.yaw) * self.dt
        self.y += goal.forward_speed_mps * math.sin(self.yaw) * self.dt
        self.yaw = (self.yaw + goal.yaw_rate_radps * self.dt + math.pi) % (2 * math.pi) - math.pi
        self.t += self.dt

    def wall_distance_m(self) -> float:
        return self.half - max(abs(self.x), abs(self.y))


@dataclasses.dataclass
class Segment:
    kind: str  # "walk", "turn", "stop"
    duration_s: float
    distance_m: float
    turned_rad: float


def run_free(seed: int, duration_s: float) -> list[Segment]:
    """Run the machine on a kinematic body in open space; its goals split into segments."""
    walker = NaturalWalk(PROFILE, np.random.default_rng(seed))
    body = KinematicBody()
    segments: list[Segment] = []
    while body.t < duration_s:
        goal = walker.step(body.state())
        kind = {State.WALK: "walk", State.TURN: "turn", State.STOP: "stop"}[walker.state]
        if not segments or segments[-1].kind != kind:
            segments.append(Segment(kind, 0.0, 0.0, 0.0))
        seg = segments[-1]
        seg.duration_s += body.dt
        seg.distance_m += goal.forward_speed_mps * body.dt
        seg.turned_rad += goal.yaw_rate_radps * body.dt
        body.step(goal)
    return segments[:-1]  # the last one is cut by the end of the run


@pytest.fixture(scope="module")
def free_segments() -> list[Segment]:
    return run_free(seed=3, duration_s=8000.0)


def test_walks_have_the_specified_length(free_segments: list[Segment]) -> None:
    lengths = np.array([s.distance_m for s in free_segments if s.kind == "walk"])
    assert len(lengths) > 300
    assert lengths.mean() == pytest.approx(0.175, abs=0.01)
    assert lengths.std() == pytest.approx(0.048, abs=0.008)


def test_turns_are_von_mises_with_persistence(free_segments: list[Segment]) -> None:
    turns = np.array([s.turned_rad for s in free_segments if s.kind == "turn"])
    assert len(turns) > 300
    assert fit_von_mises_kappa(turns) == pytest.approx(1.5, abs=0.3)
    same = np.sign(turns[1:]) == np.sign(turns[:-1])
    assert same.mean() == pytest.approx(0.71, abs=0.07)
    # Both signs equally often overall (persistence is symmetric).
    assert (turns > 0).mean() == pytest.approx(0.5, abs=0.1)


def test_stops_follow_turns_with_p_stop_and_last_as_specified(
        free_segments: list[Segment]) -> None:
    kinds = [s.kind for s in free_segments]
    after_turn = [b for a, b in itertools.pairwise(kinds) if a == "turn"]
    assert after_turn.count("stop") / len(after_turn) == pytest.approx(0.21, abs=0.06)
    assert all(b == "walk" for a, b in itertools.pairwise(kinds) if a == "stop")
    durations = np.array([s.duration_s for s in free_segments if s.kind == "stop"])
    truncated = stats.truncnorm(-36.0 / 24.0, np.inf, loc=36.0, scale=24.0)
    assert durations.mean() == pytest.approx(truncated.mean(), abs=8.0)
    assert durations.min() > 0


def test_departure_angle_is_lognormal_median_36_6_gsd_2_1() -> None:
    rng = np.random.default_rng(0)
    p = NaturalWalkParams()
    beta = np.degrees([draw_departure_angle(rng, p) for _ in range(20000)])
    assert np.median(beta) == pytest.approx(36.6, rel=0.04)
    assert math.exp(np.std(np.log(beta))) == pytest.approx(2.1, rel=0.05)
    assert beta.max() <= 180.0


def _walk_to_wall(params: NaturalWalkParams, seed: int = 0, duration_s: float = 60.0,
                  ) -> tuple[NaturalWalk, KinematicBody, list[tuple[BodyState, State, bool]]]:
    """Toward the +x wall of a 1 m box, 8 cm from it, heading 11 deg left of its normal (so
    the right antenna meets it first); log (body, state, following_wall) per step."""
    walker = NaturalWalk(PROFILE, np.random.default_rng(seed), params)
    body = KinematicBody(half_size_m=0.5, x_m=0.42, yaw_rad=0.2, dt_s=0.02)
    log = []
    while body.t < duration_s:
        sensed = body.state()
        goal = walker.step(sensed)
        log.append((sensed, walker.state, walker.following_wall))
        body.step(goal)
    return walker, body, log


def test_draw_log_holds_what_the_machine_did() -> None:
    walker = NaturalWalk(PROFILE, np.random.default_rng(5))
    body = KinematicBody()
    turned, turns, stops, stop_s = 0.0, [], 0, []
    previous = None
    while body.t < 3000.0:
        goal = walker.step(body.state())
        kind = {State.WALK: "walk", State.TURN: "turn", State.STOP: "stop"}[walker.state]
        if kind != previous and previous == "turn":
            turns.append(turned)
        if kind != previous and kind == "stop":
            stops += 1
            stop_s.append(0.0)
        turned = turned + goal.yaw_rate_radps * body.dt if kind == "turn" else 0.0
        if kind == "stop":
            stop_s[-1] += body.dt
        previous = kind
        body.step(goal)
    drawn = walker.drawn
    n = len(turns)
    assert n > 100
    # Each turn is executed as drawn, to within one 0.1 s step at 20 deg/s.
    np.testing.assert_allclose(turns, drawn.free_turns_rad[:n], atol=math.radians(2.1))
    assert sum(drawn.decisions_stopped) in (stops, stops + 1)  # the last may be under way
    np.testing.assert_allclose(stop_s[:-1], drawn.stop_durations_s[:stops - 1], atol=0.11)
    assert not drawn.wall_decisions_exit and not drawn.departures_rad  # open space


def test_wall_capture_at_2_cm_then_follows_the_wall() -> None:
    walker, body, log = _walk_to_wall(NaturalWalkParams(stop_probability=0.0,
                                                        exit_probability=0.0))
    first = next(k for k, (_, _, following) in enumerate(log) if following)
    sensed = [min(s.antenna_left_m, s.antenna_right_m) for s, _, _ in log]
    assert sensed[first] <= 0.02
    assert all(r > 0.02 for r in sensed[:first])
    assert walker.following_wall and walker.wall_side == -1  # the wall on its right
    # Then it walks along the wall: held in the 1.5-4 cm band, roughly parallel, far along.
    along = [s for s, _, _ in log[first + round(15 / body.dt):]]
    distances = np.array([0.5 - max(abs(s.x_m), abs(s.y_m)) for s in along])
    assert distances.min() > 0.015
    assert distances.max() < 0.04
    assert abs(along[-1].y_m - along[0].y_m) + abs(along[-1].x_m - along[0].x_m) > 0.3


def test_exit_turns_away_from_the_wall_and_leaves() -> None:
    _, body, log = _walk_to_wall(NaturalWalkParams(stop_probability=0.0, exit_probability=1.0),
                                 duration_s=40.0)
    exit_steps = [k for k, (_, state, _) in enumerate(log) if state is State.WALL_EXIT]
    assert exit_steps  # it captured the wall, walked one L along it, then left
    turned = math.remainder(log[exit_steps[-1] + 1][0].yaw_rad - log[exit_steps[0]][0].yaw_rad,
                            2 * math.pi)
    assert turned > 0  # counter-clockwise: away from the wall on its right
    # It walks away from the wall and is not captured again at once.
    assert not any(f for _, _, f in log[exit_steps[-1] + 1:])
    assert body.wall_distance_m() > 0.05


def test_interrupt_drops_the_segment_and_resumes_with_a_fresh_walk() -> None:
    params = NaturalWalkParams(stop_probability=1.0)  # every decision brings a long stop
    walker = NaturalWalk(PROFILE, np.random.default_rng(0), params)
    body = KinematicBody()
    walker.step(body.state())
    assert walker.state is State.STOP
    walker.interrupt(body.state())
    # The stimulus ran the insect forward fast for 5 s; none of that counts as walking.
    body.t += 5.0
    body.goal = MotorGoal(0.08, 0.0)
    goals = []
    for _ in range(20):
        goal = walker.step(body.state())
        goals.append(goal)
        body.step(goal)
    assert walker.state is State.WALK
    assert all(g.forward_speed_mps > 0 and g.yaw_rate_radps == 0 for g in goals)


def test_reproducible_given_the_rng() -> None:
    a = run_free(seed=5, duration_s=600.0)
    b = run_free(seed=5, duration_s=600.0)
    c = run_free(seed=6, duration_s=600.0)
    assert a == b
    assert a != c


def test_palp_alone_raises_the_lift_antennae_capture() -> None:
    p = NaturalWalkParams(stop_probability=0.0)
    walker = NaturalWalk(PROFILE, np.random.default_rng(0), p)

    def body(t: float, palp: float, antenna: float) -> BodyState:
        return BodyState(t, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, antenna, antenna, palp)

    assert walker.step(body(0.0, CUTOFF_M, CUTOFF_M)).lift_scale == 1.0
    assert walker.step(body(0.1, 0.025, CUTOFF_M)).lift_scale == p.climb_lift_scale
    assert walker.state is State.WALK
    walker.step(body(0.2, 0.015, 0.019))
    assert walker.following_wall


@pytest.mark.parametrize("bad", [{"stop_probability": 1.2}, {"turn_kappa": -1.0},
                                 {"departure_gsd": 0.5}, {"walk_length_mean_m": 0.0},
                                 {"stop_mean_s": math.nan}, {"wall_follow_reading_m": 0.01}])
def test_bad_params_are_rejected(bad: dict) -> None:
    with pytest.raises(ValueError):
        NaturalWalkParams(**bad)


# ------------------------------------------------------------------ trajectory analysis
def _synthetic_trajectory(plan: list[tuple[str, float]], speed_mps: float = 0.02,
                          turn_dps: float = 20.0, start: tuple[float, float] = (0.0, 0.0),
                          box_m: float = 4.0) -> Trajectory:
    """100 Hz pose of a body executing (walk metres | turn deg in place | arc deg, turning
    while walking | stop s) from ``start`` (m, heading +x), with a 3 Hz gait wobble of 1 deg in
    yaw and 1 mm sideways while it steps, in a ``box_m`` square box centred on the origin."""
    t, x, y, yaw, stepping = [0.0], [start[0]], [start[1]], [0.0], [0.0]
    heading = 0.0
    dt = 0.01
    for kind, amount in plan:
        if kind == "walk":
            n, v, w = round(amount / speed_mps / dt), speed_mps, 0.0
        elif kind in ("turn", "arc"):
            n, v = round(abs(amount) / turn_dps / dt), speed_mps if kind == "arc" else 0.0
            w = math.copysign(math.radians(turn_dps), amount)
        else:
            n, v, w = round(amount / dt), 0.0, 0.0
        for _ in range(n):
            heading += w * dt
            x.append(x[-1] + v * math.cos(heading) * dt)
            y.append(y[-1] + v * math.sin(heading) * dt)
            t.append(t[-1] + dt)
            yaw.append(heading)
            stepping.append(float(kind != "stop"))
    tt = np.array(t)
    wobble = np.sin(2 * math.pi * 3.0 * tt) * np.array(stepping)
    yaw_arr = np.array(yaw) + math.radians(1.0) * wobble
    xs = np.array(x) - 0.001 * wobble * np.sin(yaw_arr)
    ys = np.array(y) + 0.001 * wobble * np.cos(yaw_arr)
    return Trajectory(tt, xs, ys, yaw_arr, (box_m, box_m))


def test_trajectory_analysis_recovers_known_walks_turns_and_stops() -> None:
    walks = [0.15, 0.22, 0.18, 0.12, 0.2, 0.17]
    turns = [40.0, 75.0, -30.0, -110.0, 12.0]
    stops = [0.0, 30.0, 0.0, 5.0, 0.0]
    plan: list[tuple[str, float]] = [("walk", walks[0])]
    for length, turn, stop in zip(walks[1:], turns, stops, strict=True):
        plan.append(("turn", turn))
        if stop:
            plan.append(("stop", stop))
        plan.append(("walk", length))
    plan.append(("turn", 50.0))  # ends the last walk
    m = measure(_synthetic_trajectory(plan))
    np.testing.assert_allclose(m.walk_lengths_m, walks, atol=0.006)
    np.testing.assert_allclose(np.degrees(m.turn_angles_rad), turns, atol=3.0)
    assert m.decision_stopped.tolist() == [s > 0 for s in stops]
    np.testing.assert_allclose(m.stop_durations_s, [s for s in stops if s], atol=0.6)
    assert m.same_way.tolist() == [True, False, True, False]
    assert len(m.censored_lengths_m) == 0 and m.wall_distance_m == 0.0


@pytest.mark.parametrize("exit_turn", ["turn", "arc"])
def test_an_exit_is_found_whether_its_turn_is_made_in_place_or_walking(exit_turn: str) -> None:
    # 12 s along the top wall of a 1 m box (thorax 2.5 cm from it), a 90 deg exit turn away
    # from it, in place or along an arc (which alone carries the thorax ~6 cm out), a walk.
    plan = [("walk", 0.24), (exit_turn, -90.0), ("walk", 0.15), ("turn", 50.0)]
    m = measure(_synthetic_trajectory(plan, start=(-0.3, 0.475), box_m=1.0))
    assert m.exits == 1
    np.testing.assert_allclose(np.degrees(m.departure_angles_rad), [90.0], atol=5.0)


def test_fits_recover_censored_and_truncated_normals() -> None:
    rng = np.random.default_rng(1)
    lengths = rng.normal(0.175, 0.048, 4000)
    limits = rng.uniform(0.05, 0.4, 4000)  # walks cut short by walls at random distances
    mean, sd = fit_censored_normal(lengths[lengths < limits], limits[lengths >= limits])
    assert mean == pytest.approx(0.175, abs=0.004) and sd == pytest.approx(0.048, abs=0.004)
    stops = rng.normal(36.0, 24.0, 20000)
    mean, sd = fit_truncated_normal(stops[stops > 1.0], 1.0)
    assert mean == pytest.approx(36.0, abs=1.5) and sd == pytest.approx(24.0, abs=1.0)


def test_length_fit_conditioned_on_a_maximum_ignores_joined_walks() -> None:
    rng = np.random.default_rng(4)
    lengths = rng.normal(0.175, 0.048, 6000)
    joined = lengths[:300] + lengths[300:600]  # 5 % of walks merged by an unseen small turn
    seen = np.concatenate([joined, lengths[600:]])
    mean, sd = fit_censored_normal(seen, np.array([]))
    assert sd > 0.055  # the joined walks widen an unconditioned fit
    mean, sd = fit_censored_normal(seen, np.array([]), upper=0.30)
    assert mean == pytest.approx(0.175, abs=0.003) and sd == pytest.approx(0.048, abs=0.003)


def test_log_normal_fit_conditioned_on_a_floor() -> None:
    rng = np.random.default_rng(6)
    beta = rng.lognormal(math.log(36.6), math.log(2.1), 20000)
    seen = beta[(beta >= 10.0) | (rng.random(beta.size) < 0.3)]  # shallow exits mostly missed
    median, gsd = fit_log_normal(seen, 10.0)
    assert median == pytest.approx(36.6, rel=0.03) and gsd == pytest.approx(2.1, rel=0.03)
    assert math.isnan(fit_log_normal(np.array([5.0, 50.0]), 10.0)[0])  # one value: no fit


def test_realized_parameters_of_a_draw_log() -> None:
    drawn = DrawLog(walk_lengths_m=[0.1, 0.2, 0.3], free_turns_rad=[0.5, 0.4, -0.3, -0.2],
                    decisions_stopped=[True, False, False, False],
                    stop_durations_s=[10.0, 20.0, 30.0],
                    wall_decisions_exit=[False] * 19 + [True], departures_rad=[0.5, 0.7])
    realized = realized_parameters(drawn)
    assert realized["straight_walk_length_m"] == pytest.approx(0.2)
    assert realized["turn_persistence"] == pytest.approx(2 / 3)
    assert realized["stop_probability"] == 0.25 and realized["exit_probability"] == 0.05
    assert realized["departure_angle_median_deg"] == pytest.approx(
        math.degrees(math.sqrt(0.5 * 0.7)))
    assert realized["turn_angle_kappa"] > 0


def test_kappa_fit_conditioned_on_a_detection_floor_undoes_lost_small_turns() -> None:
    rng = np.random.default_rng(2)
    angles = rng.vonmises(0.0, 1.5, 20000)
    floor = math.radians(8.0)
    small = np.abs(angles) < floor
    seen = angles[~small | (rng.random(angles.size) < 0.4)]  # most small turns go unseen
    assert fit_von_mises_kappa(seen) < 1.4  # read low, as an unconditioned fit would
    assert fit_von_mises_kappa(seen, floor) == pytest.approx(1.5, abs=0.06)
    assert fit_von_mises_kappa(angles) == pytest.approx(1.5, abs=0.05)


def test_study_writes_measured_and_specified_per_parameter(tmp_path: Path) -> None:
    summary = run_natural_study(tmp_path, minutes=0.75, seed=0, insects=2,
                                runner=RunnerConfig(workers=1, progress=False))
    written = json.loads((tmp_path / "summary.json").read_text())
    for key in ("straight_walk_length_m", "turn_angle_kappa", "turn_persistence",
                "stop_probability", "stop_duration_s", "exit_probability",
                "departure_angle_median_deg", "wall_following_share", "natural_speed_mps"):
        assert {"measured", "specified", "n"} <= set(written[key])
    assert written["stop_probability"]["specified"] == 0.21
    assert [p["insect"] for p in written["per_insect"]] == ["insect0", "insect1"]
    assert summary["simulated_s"] == pytest.approx(90.0, abs=0.1)
    assert summary["real_time_factor"] > 1.0 and not summary["interrupted"]
    assert (tmp_path / "path.png").stat().st_size > 0
    assert (tmp_path / "distributions.png").stat().st_size > 0
    assert sorted(p.name for p in (tmp_path / "trials").iterdir()) == [
        "_runs.json", "insect-000.json", "insect-001.json"]
    assert summary["runner"]["workers"] == 1


def test_entry_flags_recovery_consistency_and_precision() -> None:
    tight = parameter_entry(1.40, 1.5, 300, ci95=(1.30, 1.50))
    assert tight["recovered"] and tight["consistent_with_specified"] and tight["precise_enough"]
    wide = parameter_entry(1.0, 1.5, 20, ci95=(0.4, 1.9))
    assert not wide["recovered"] and wide["consistent_with_specified"]
    assert not wide["precise_enough"]  # 20 samples cannot tell a 15 % miss from noise
    few = parameter_entry(1.7, 2.1, 9, ci95=(1.5, 1.9))
    assert not few["precise_enough"]  # 9 values: the bootstrap interval is not trusted
    spread = parameter_entry(0.20, 0.175, 50, spread=0.048)
    assert spread["recovered"] and spread["tolerance"] == 0.048


def _short_tasks(insects: int, minutes: float = 0.1) -> list[WalkTask]:
    return cohort_tasks(minutes, 3, insects, (1.0, 1.0), NaturalWalkParams())


def end_pose_trial(params: dict) -> dict:
    """A runner trial: the walk's insect and end position."""
    walk = simulate_natural_walk(walk_task(params))
    return {"insect": walk.insect, "x_m": float(walk.trajectory.x_m[-1]),
            "y_m": float(walk.trajectory.y_m[-1])}


def test_cohort_walks_on_the_runner_are_the_walks_of_their_seeds(tmp_path: Path) -> None:
    tasks = _short_tasks(3)
    direct = [end_pose_trial(walk_task_params(task)) for task in tasks]
    two = simulate_cohort(tasks, end_pose_trial, tmp_path,
                          RunnerConfig(workers=2, progress=False), "walks")
    assert list(two.results.values()) == direct
    assert list(two.results) == ["insect-000", "insect-001", "insect-002"]  # in task order
    assert len({(r["x_m"], r["y_m"]) for r in direct}) == 3  # different insects, walks


def test_insect_result_survives_its_trial_file() -> None:
    task = _short_tasks(1, minutes=0.3)[0]
    walk = simulate_natural_walk(task)
    m = measure(walk.trajectory)
    back = insect_result(json.loads(json.dumps(natural_trial(walk_task_params(task)))))
    for field in dataclasses.fields(m):
        mine, theirs = getattr(m, field.name), getattr(back.measurements, field.name)
        if isinstance(mine, np.ndarray):
            assert mine.dtype == theirs.dtype and np.array_equal(mine, theirs, equal_nan=True)
        else:
            assert mine == theirs
    assert back.profile == walk.profile and back.drawn == walk.drawn
    assert np.array_equal(back.path.x_m, walk.trajectory.x_m[::PATH_EVERY])


def _ctrl_c_enabled() -> None:
    """In the child before it starts: Ctrl-C as in a terminal, even where this test runs in
    the background (a shell starts background jobs with SIGINT ignored, and children inherit
    that)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


HANG_GUARD_S = 900.0  # s, wall clock

STUDY = ["-m", "cyborgsim", "study", "natural", "--insects", "4", "--minutes", "0.1",
         "--workers", "2", "--out"]


def test_ctrl_c_keeps_the_finished_walks_and_the_same_command_resumes(tmp_path: Path) -> None:
    out = tmp_path / "natural"
    trials = tmp_path / "natural.partial" / "trials"
    run = subprocess.Popen([sys.executable, *STUDY, str(out)], cwd=ROOT,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                           preexec_fn=_ctrl_c_enabled)
    # The time limits are hang guards only, wide enough for a 2-core machine shared with
    # other heavy jobs.
    deadline = time.monotonic() + HANG_GUARD_S
    while not list(trials.glob("insect-*.json")) and time.monotonic() < deadline:
        time.sleep(0.05)
    run.send_signal(signal.SIGINT)
    _, stderr = run.communicate(timeout=HANG_GUARD_S)
    assert run.returncode == 130, stderr
    kept = {p.name: p.stat().st_mtime_ns for p in trials.glob("insect-*.json")}
    assert kept, "no walk finished before the interrupt"
    partial = json.loads((trials.parent / "summary.json").read_text())
    assert partial["interrupted"] and partial["insects_completed"] == len(kept) < 4
    assert not out.exists() and f"--out {out}" in stderr
    again = subprocess.run([sys.executable, *STUDY, str(out)], cwd=ROOT, capture_output=True,
                           text=True, timeout=HANG_GUARD_S)
    assert again.returncode == 0, again.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert not summary["interrupted"] and summary["insects_completed"] == 4
    assert summary["runner"]["trials_reused"] == len(kept)
    assert summary["runner"]["trials_computed"] == 4 - len(kept)
    assert all((out / "trials" / name).stat().st_mtime_ns == t for name, t in kept.items())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["natural"]


def test_pooling_joins_samples_and_adds_counts() -> None:
    plan = [("walk", 0.15), ("turn", 40.0), ("stop", 5.0), ("walk", 0.2), ("turn", -60.0)]
    one = measure(_synthetic_trajectory(plan))
    both = pool_measurements([one, one])
    assert len(both.turn_angles_rad) == 2 * len(one.turn_angles_rad)
    assert len(both.same_way) == 2 * len(one.same_way)  # no pair across insects
    assert both.exits == 2 * one.exits and both.runs == []
    assert both.in_band.size == 2 * one.in_band.size


# ------------------------------------------------------------------ physics
def _physics_walk(arena: InsectArena, placement: InsectPlacement, duration_s: float,
                  params: NaturalWalkParams, seed: int = 0,
                  ) -> tuple[np.ndarray, NaturalWalk, list[bool]]:
    """Natural walking on the physics model; rows (t, x, y, z, yaw, pitch) per control step."""
    world = PhysicsWorld(arena, [placement])
    walker = NaturalWalk(PROFILE, np.random.default_rng(seed), params)
    brain = InsectBrain(PROFILE, walker, np.random.default_rng(seed + 1))
    rows, following = [], []
    for _ in range(round(duration_s / world.control_timestep_s)):
        body = world.body_state(0)
        rows.append((body.t_s, body.x_m, body.y_m, world.position_m(0)[2], body.yaw_rad,
                     body.pitch_rad))
        following.append(walker.following_wall)
        world.step([brain.step(body, world.control_timestep_s)])
    return np.array(rows), walker, following


def test_physics_walk_in_a_1m_box_stays_mostly_along_walls() -> None:
    # Without stops: two 36 +- 24 s stops would fill most of the 150 s with standing still.
    rows, _, following = _physics_walk(InsectArena(size_m=(1.0, 1.0)),
                                       InsectPlacement(x_m=0.3, y_m=0.1, yaw_deg=20.0),
                                       150.0, NaturalWalkParams(stop_probability=0.0))
    wall_distance = 0.5 - np.maximum(np.abs(rows[:, 1]), np.abs(rows[:, 2]))
    assert np.mean(wall_distance < 0.04) > 0.5
    assert np.mean(following) > 0.5
    assert wall_distance.min() > 0.01  # the legs' sprawl; it never rams the wall
    moved = np.sum(np.hypot(np.diff(rows[:, 1]), np.diff(rows[:, 2]))[wall_distance[1:] < 0.04])
    assert moved > 0.3  # it walks along the walls, not just sits at one


LONG_WALK = NaturalWalkParams(stop_probability=0.0, walk_length_mean_m=0.4,
                              walk_length_sd_m=0.01)


NO_CLIMBING = {"climb_lift_scale": 1.0, "climb_speed_mps": 0.0}


@pytest.mark.parametrize(("changes", "crosses"), [({}, True), (NO_CLIMBING, False)])
def test_physics_climbs_a_10mm_box(changes: dict, crosses: bool) -> None:
    """10 mm: seen by the palp, not by the antennae. The innate climbing response (raised
    lift, full strides) gets the insect over it, body rising and pitching up; without it the
    same walk stalls at the face."""
    box = Box(x_m=0.08, y_m=0.0, length_m=0.06, width_m=0.3, height_m=0.010)
    rows, _, following = _physics_walk(
        InsectArena(size_m=(1.0, 1.0), boxes=(box,)), InsectPlacement(yaw_deg=0.0), 16.0,
        dataclasses.replace(LONG_WALK, **changes))
    assert not any(following)  # never taken for a wall
    far_edge = box.x_m + box.length_m / 2
    if crosses:
        assert rows[:, 3].max() - rows[0, 3] > 0.008  # the body rose onto the box
        assert -np.degrees(rows[:, 5]).min() > 15.0  # nose up
        assert rows[-1, 1] > far_edge + 0.02
    else:
        assert rows[-1, 1] < far_edge - 0.02


def test_physics_turns_away_from_a_30mm_box_and_walks_around_it() -> None:
    box = Box(x_m=0.10, y_m=0.0, length_m=0.06, width_m=0.3, height_m=0.030)
    rows, _, following = _physics_walk(
        InsectArena(size_m=(1.0, 1.0), boxes=(box,)), InsectPlacement(yaw_deg=0.0), 25.0,
        LONG_WALK)
    assert any(following)  # the antennae took it for a wall
    assert rows[:, 3].max() - rows[0, 3] < 0.004  # no climbing
    over = ((np.abs(rows[:, 1] - box.x_m) < box.length_m / 2)
            & (np.abs(rows[:, 2] - box.y_m) < box.width_m / 2))
    assert not over.any()
    turned = np.abs(np.unwrap(rows[:, 4]) - rows[0, 4])
    assert turned.max() > math.radians(60.0)  # it turned away to put the face on one side
    assert np.ptp(rows[:, 2]) > 0.1  # and walked along it
