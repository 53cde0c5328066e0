"""Benchmarks (``python -m cyborgsim bench``): throughput and latency figures, never in tests."""

from __future__ import annotations

import math
import time

import mujoco
import numpy as np

from cyborgsim.body.cpg import CpgInput
from cyborgsim.sensors.imu import IdealImu, ImuParams, MemsImu
from cyborgsim.worlds.arenas import InsectArena
from cyborgsim.worlds.physics import InsectPlacement, PhysicsWorld, crowd_placements


def _walking_inputs(n: int, seed: int = 0) -> list[CpgInput]:
    """Piecewise-constant random CPG inputs (new values every 0.5 s), reproducible."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(0, n, 50):
        cmd = CpgInput(rng.uniform(3.0, 9.0), rng.uniform(0.5, 1.5), rng.uniform(0.5, 1.5))
        out.extend([cmd] * 50)
    return out[:n]


class _BackpackStandIn:
    """Minimal on-board work per observation, standing in for a controller: it reads it."""

    def step(self, observation: dict) -> None:
        self.last = observation


def bench_physics(control_steps: int = 3000, repeats: int = 3) -> dict:
    """Raw mj_step throughput vs the closed loop on the same walking motion, steps/s.

    Closed loop, per 10 ms control period: CPG, actuator commands, 10 physics steps with the
    IMU-site readings copied at each, the observables (IMU acceleration, angular velocity and
    orientation, joint positions and velocities, foot contact forces) and a controller call.
    ``..._with_imu_model`` adds the MEMS IMU model (filter, noise, on-chip fusion) that turns
    the readings into backpack samples. The raw figure replays the exact actuator commands of
    the closed loop through a bare ``mj_step`` loop, so all step the same motion. Best of
    ``repeats``, each mode timed in turn.
    """
    world = PhysicsWorld(InsectArena(size_m=(8.0, 8.0), wall_height_m=0.05),
                         [InsectPlacement(x_m=0.0, y_m=0.0)])
    imu = MemsImu(ImuParams(), np.random.default_rng(0), world.physics_timestep_s)
    controller = _BackpackStandIn()
    inputs = _walking_inputs(control_steps)
    n_sub = world.n_substeps
    h = world.handles[0]
    qpos, qvel, sensordata = world.data.qpos, world.data.qvel, world.data.sensordata
    ctrl_log = np.zeros((control_steps, world.model.nu))
    ctrl_view = world.data.ctrl

    def closed_loop(with_imu_model: bool) -> float:
        world.reset()
        imu.reset(world.imu_true_quat_wxyz(0))
        t0 = time.perf_counter()
        for k, cmd in enumerate(inputs):
            world.step([cmd])
            observation = {"joint_positions": qpos[h.joint_qpos_adr],
                           "joint_velocities": qvel[h.joint_qvel_adr],
                           "foot_contacts": sensordata[h.touch_adr]}
            if with_imu_model:
                observation["imu"] = imu.process_block(world.time_s, world.imu_block[0])
            else:
                observation["imu"] = sensordata[h.accel_adr:h.accel_adr + 10].copy()
            controller.step(observation)
            ctrl_log[k] = ctrl_view
        return control_steps * n_sub / (time.perf_counter() - t0)

    def raw_replay() -> float:
        world.reset()
        m, d = world.model, world.data
        t0 = time.perf_counter()
        for k in range(control_steps):
            ctrl_view[:] = ctrl_log[k]
            for _ in range(n_sub):
                mujoco.mj_step(m, d)
        return control_steps * n_sub / (time.perf_counter() - t0)

    closed, closed_imu, raw = [], [], []
    for _ in range(repeats):
        closed.append(closed_loop(False))
        raw.append(raw_replay())
        closed_imu.append(closed_loop(True))
        raw.append(raw_replay())
    raw_sps, closed_sps, imu_sps = max(raw), max(closed), max(closed_imu)
    return {
        "raw_steps_per_s": raw_sps,
        "closed_loop_steps_per_s": closed_sps,
        "ratio": closed_sps / raw_sps,
        "real_time_factor": closed_sps * world.physics_timestep_s,
        "closed_loop_with_imu_model_steps_per_s": imu_sps,
        "ratio_with_imu_model": imu_sps / raw_sps,
        "real_time_factor_with_imu_model": imu_sps * world.physics_timestep_s,
        "raw_real_time_factor": raw_sps * world.physics_timestep_s,
        "timestep_s": world.physics_timestep_s,
        "control_timestep_s": world.control_timestep_s,
        "simulated_s_per_repeat": control_steps * world.control_timestep_s,
        "method": "best of repeats; raw replays the closed loop's actuator commands",
    }


def bench_composer(control_steps: int = 1000) -> dict:
    """The dm_control composer environment on the same kind of motion, steps/s."""
    from cyborgsim.worlds.composer import make_walk_environment

    env = make_walk_environment(arena_size_m=(8.0, 8.0))
    env.reset()
    inputs = _walking_inputs(control_steps)
    actions = [np.array([c.step_frequency_hz, c.amplitude_left, c.amplitude_right,
                         c.lift_scale]) for c in inputs]
    n_sub = round(env.control_timestep() / env.physics.timestep())
    t0 = time.perf_counter()
    for a in actions:
        env.step(a)
    sps = control_steps * n_sub / (time.perf_counter() - t0)
    return {"composer_steps_per_s": sps,
            "composer_real_time_factor": sps * env.physics.timestep()}


def bench_ideal_imu(n: int = 5000) -> dict:
    """Per-sample cost of the IMU models, us."""
    block = np.zeros((10, 3))
    block[:, 2] = 9.81
    out = {}
    for name, imu in (("mems", MemsImu(ImuParams(), np.random.default_rng(0))),
                      ("ideal", IdealImu())):
        q = np.array([1.0, 0.0, 0.0, 0.0])
        imu.reset(q)
        t0 = time.perf_counter()
        for k in range(n):
            imu.process(k * 0.01, block, block * 0.0, q)
        out[f"imu_{name}_us_per_sample"] = (time.perf_counter() - t0) / n * 1e6
    return out


def bench_kinematic(hours: float = 1.0) -> dict:
    """Kinematic world throughput on the strategy study's setting (20 m arena, tracking):
    CPU seconds per simulated insect-hour for a navigated behaviour (Levy) and the natural
    walk, and the full strategy study's CPU time projected from them (30 seeds x (4
    strategies + natural) x 24 h; both scenarios come from one run per seed)."""
    from cyborgsim.studies.strategies import run_episode

    out = {}
    for behaviour in ("levy", "natural"):
        t0 = time.process_time()
        run_episode(behaviour, 1, 0, hours, (4.0, -4.5), stop_on_detection=False)
        out[f"kinematic_{behaviour}_cpu_s_per_insect_hour"] = (time.process_time() - t0) / hours
    per_seed = 24.0 * (4 * out["kinematic_levy_cpu_s_per_insect_hour"]
                       + out["kinematic_natural_cpu_s_per_insect_hour"])
    out["strategy_study_projected_cpu_s"] = 30 * per_seed
    out["strategy_study_projected_wall_s_2_cores"] = 30 * per_seed / 2
    return out


def _scenario_loop_rtf(name: str) -> float:
    """Real-time factor of a scenario's loop as ``run_scenario`` steps it (the simulation and
    the true pose per control period; set-up excluded), on this process's CPU time."""
    from cyborgsim.runs.backpacks import build_simulation
    from cyborgsim.scenario.loader import load

    scenario = load(name)
    sim = build_simulation(scenario)
    n_steps = round(scenario.duration_s / sim.world.control_timestep_s)
    t0 = time.process_time()
    for _ in range(n_steps):
        sim.step()
        for i in range(sim.n_insects):
            sim.true_pose(i)
    return n_steps * sim.world.control_timestep_s / (time.process_time() - t0)


def _full_loop_and_raw_sps(simulated_s: float) -> tuple[float, float, float]:
    """Physics steps per CPU second of the indoor search's full loop (brain, physics, MEMS IMU
    model, camera at 1 Hz, tracking, the explorer) over its first ``simulated_s`` s, and of a bare
    ``mj_step`` loop replaying its actuator commands in the same world; and the physics
    timestep (s)."""
    import dataclasses

    from cyborgsim.runs.backpacks import build_simulation
    from cyborgsim.scenario.loader import load

    scenario = load("indoor")
    scenario = dataclasses.replace(scenario, duration_s=simulated_s)
    sim = build_simulation(scenario)
    n_steps = round(simulated_s / sim.world.control_timestep_s)
    n_sub = sim.world.n_substeps
    ctrl_log = np.zeros((n_steps, sim.world.model.nu))
    ctrl = sim.world.data.ctrl
    t0 = time.process_time()
    for k in range(n_steps):
        sim.step()
        ctrl_log[k] = ctrl
    full_sps = n_steps * n_sub / (time.process_time() - t0)
    world = build_simulation(scenario).world  # the same settled start
    m, d = world.model, world.data
    t0 = time.process_time()
    for k in range(n_steps):
        d.ctrl[:] = ctrl_log[k]
        for _ in range(n_sub):
            mujoco.mj_step(m, d)
    raw_sps = n_steps * n_sub / (time.process_time() - t0)
    return full_sps, raw_sps, world.physics_timestep_s


def bench_sensor_loops(repeats: int = 3, search_s: float = 60.0) -> dict:
    """The loop with its sensors against its bare baseline on CPU time (``process_time``: the
    other work of a shared machine inflates the wall clock far more), best of ``repeats``,
    each pair timed in turn:

    - ``thermal_view_over_walk_rtf_ratio``: real-time factor of ``scenario thermal-view``
      (camera at 2 Hz) over that of ``scenario walk`` (no camera), each on its whole run;
    - ``full_loop_over_mj_step_ratio``: physics steps/s of ``scenario indoor``'s full
      backpack loop over a bare ``mj_step`` replay of the same motion in the same world.
    """
    walk, view, full, raw = [], [], [], []
    timestep_s = 0.0
    for _ in range(repeats):
        walk.append(_scenario_loop_rtf("walk"))
        view.append(_scenario_loop_rtf("thermal_view"))
        full_sps, raw_sps, timestep_s = _full_loop_and_raw_sps(search_s)
        full.append(full_sps)
        raw.append(raw_sps)
    return {
        "walk_cpu_real_time_factor": max(walk),
        "thermal_view_cpu_real_time_factor": max(view),
        "thermal_view_over_walk_rtf_ratio": max(view) / max(walk),
        "indoor_full_loop_steps_per_cpu_s": max(full),
        "indoor_mj_step_steps_per_cpu_s": max(raw),
        "indoor_full_loop_cpu_real_time_factor": max(full) * timestep_s,
        "full_loop_over_mj_step_ratio": max(full) / max(raw),
        "sensor_loops_method": f"CPU time, best of {repeats}; indoor: its first {search_s:g} s",
    }


def bench_multi_insect(counts: tuple[int, ...] = (1, 5, 10, 20), simulated_s: float = 10.0,
                       repeats: int = 3, spacing_m: float = 0.08) -> dict:
    """Insects in one physics world: n cpg-driven insects (each its own random walking inputs,
    new every 0.5 s) starting as a crowd ``spacing_m`` apart in a 3 m x 3 m walled arena, so
    that they walk into each other; ``PhysicsWorld.step`` for ``simulated_s`` after a 0.2 s
    settle, on CPU time (``process_time``), best of ``repeats``. Per n: the real-time factor,
    the CPU cost per insect-step relative to one insect's, the contacts between insects seen
    at the control periods' ends and MuJoCo's warnings (world build included)."""
    rows = {}
    for n in counts:
        world = PhysicsWorld(InsectArena(size_m=(3.0, 3.0)), crowd_placements(n, spacing_m))
        steps = round(simulated_s / world.control_timestep_s)
        inputs = [_walking_inputs(steps, seed=i) for i in range(n)]
        per_step = list(zip(*inputs, strict=True))
        root = world.model.body_rootid[world.model.geom_bodyid]
        best, between = math.inf, 0
        for _ in range(repeats):
            world.reset()
            world.settle(0.2)
            between = 0
            t0 = time.process_time()
            for k, cmds in enumerate(per_step):
                world.step(list(cmds))
                if k % 10 == 0:  # sampled every 0.1 s, outside the timing's concern
                    contact = world.data.contact
                    a, b = root[contact.geom1], root[contact.geom2]
                    between += int(np.sum((a != b) & (a != 0) & (b != 0)))
            best = min(best, time.process_time() - t0)
        rows[str(n)] = {"real_time_factor": simulated_s / best,
                        "cpu_us_per_insect_step": best / (steps * n) * 1e6,
                        "insect_contacts_sampled": between,
                        "mujoco_warnings": world.mujoco_warnings()["total"],
                        "memory_bytes": int(world.model.narena),
                        "peak_memory_use_bytes": int(world.data.maxuse_arena
                                                     + world.data.maxuse_stack)}
    one = rows[str(counts[0])]["cpu_us_per_insect_step"]
    for row in rows.values():
        row["cost_per_insect_step_rel"] = row["cpu_us_per_insect_step"] / one
    return {"multi_insect": rows,
            "multi_insect_method": (f"{simulated_s:g} s simulated per run, CPU time, best of "
                                    f"{repeats}; crowd {spacing_m * 100:g} cm apart in a "
                                    "3 m x 3 m arena; relative to the first count")}
