"""Building the backpacks: the on-board program each scenario insect carries, from its
``[insects.controller]`` table, and the simulation that runs them.

The simulation itself takes built controllers; this module (above it) knows the program kinds.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from controllers import classifier
from controllers.api import Controller
from controllers.calibration import calibrate_gain
from controllers.exploration import ExplorationParams
from controllers.explorer import HumanSearch, SearchParams
from controllers.localization import K_SEED, ImprovedVarianceEstimator
from controllers.thermal_nav import ImuNavigator, ThermalNavParams, TrackingNavigator
from controllers.waypoints import WaypointFollower, WaypointParams
from cyborgsim.body.profiles import InsectProfile
from cyborgsim.runs.calibration import calibration_run
from cyborgsim.runs.simulation import SETTLE_S, Simulation
from cyborgsim.scenario.loader import SCHEMA, Scenario
from cyborgsim.schema import ScenarioError, validate

IMU_GAIN_KEY = "improved/floor"  # the gain variant B's estimator uses (InsectProfile.imu_gains)


def make_controller(insect: dict, profile: InsectProfile, seed: int = 0,
                    arena_size_m: tuple[float, float] = (1.0, 1.0)) -> Controller | None:
    """The backpack program named by an insect's ``[insects.controller]`` table."""
    cfg = insect["controller"]
    if cfg["kind"] == "none":
        return None
    if cfg["kind"] == "search":
        # With tracking the IMU estimate is not used: skip the calibration run.
        gain = K_SEED if insect["tracking"] else _imu_gain(cfg, profile, seed)
        return make_search(insect, profile, seed, arena_size_m, gain)
    params = WaypointParams(cfg["arrival_radius_m"], cfg["heading_tolerance_deg"],
                            cfg["amplitude_v"], cfg["pulse_frequency_hz"], cfg["duration_s"],
                            cfg["mode"])
    if cfg["kind"] == "waypoints":
        return WaypointFollower([tuple(p) for p in cfg["waypoints_m"]], params)
    nav = ThermalNavParams(steering=params.steering(), step_m=cfg["step_m"],
                           dither_m=cfg["dither_m"], arrival_radius_m=cfg["arrival_radius_m"],
                           stop_at_phase3=cfg["stop_at_phase3"])
    if cfg["kind"] == "oven_tracking":
        return TrackingNavigator(nav)
    return ImuNavigator(_imu_gain(cfg, profile, seed), (insect["x_m"], insect["y_m"]), nav)


def _imu_gain(cfg: dict, profile: InsectProfile, seed: int) -> float:
    """The controller's IMU gain: given, the profile's calibrated one, or a 5 s calibration."""
    gain = cfg["imu_gain"] or profile.imu_gains.get(IMU_GAIN_KEY)
    if gain is None:
        gain = calibrate_imu_gain(profile, seed)
    return gain


def make_search(insect: dict, profile: InsectProfile, seed: int,
                arena_size_m: tuple[float, float], imu_gain: float) -> HumanSearch:
    """The ``search`` controller of a scenario insect (:func:`make_controller`)."""
    check = classifier.OnBoardHumanCheck()  # looked up at call time (tests stand it in)
    if check.error is not None:
        raise ScenarioError(f"insect {insect['name']!r}: the search controller needs the "
                            f"on-board human classifier: {check.error}")
    cfg = insect["controller"]
    sx, sy = arena_size_m
    params = SearchParams(environment=cfg["environment"], steering_mode=cfg["mode"],
                          exploration=ExplorationParams(navigator=WaypointParams(
                              cfg["arrival_radius_m"], cfg["heading_tolerance_deg"],
                              cfg["amplitude_v"], cfg["pulse_frequency_hz"], cfg["duration_s"],
                              cfg["mode"])))
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(12,)))
    return HumanSearch((-sx / 2, -sy / 2, sx / 2, sy / 2), rng, check, imu_gain,
                       (insect["x_m"], insect["y_m"]), params)


def calibrate_imu_gain(profile: InsectProfile, seed: int = 0) -> float:
    """The 5 s free-run gain calibration (SPEC section 2) of the improved estimator (2D) for
    one insect on the floor: released walking straight at its natural speed, timed from 2 s
    after release, its tracked path length compared with the estimator's."""
    data = {"name": "imu-calibration", "duration_s": 7.0, "seed": seed,
            "arena": {"size_m": [8.0, 8.0]},
            "insects": [{"x_m": -3.0, "y_m": 0.0, "behaviour": "steady"}]}
    scenario = Scenario(Path("<oven calibration>"), validate("oven calibration", data, SCHEMA))
    run = calibration_run(scenario, [profile])
    points = run.truth[1:, 1:3][::10]  # the path after each sample, every 0.1 s
    distance = float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())
    factory = functools.partial(ImprovedVarianceEstimator, mode="2d")
    return calibrate_gain(run.samples, distance, factory).gain


def build_simulation(scenario: Scenario, settle_s: float = SETTLE_S,
                     profiles: list[InsectProfile] | None = None) -> Simulation:
    """The scenario's simulation with each insect's backpack program built from its table."""
    profiles = profiles if profiles is not None else scenario.profiles()
    controllers = [make_controller(cfg, profile, scenario.seed, scenario.data["arena"]["size_m"])
                   for cfg, profile in zip(scenario.data["insects"], profiles, strict=True)]
    return Simulation(scenario, controllers, settle_s=settle_s, profiles=profiles)
