"""The IMU calibration run (SPEC section 2): a released insect walking steadily, recorded once
it walks (the walk-in dropped); what the oven study's gain calibration
(``cyborgsim.runs.backpacks.calibrate_imu_gain``) and the IMU studies' calibration and check
(``cyborgsim.studies.imu.calibrate``) fit their gains on."""

from __future__ import annotations

import dataclasses

import numpy as np

from controllers.api import ImuSample
from cyborgsim.body.profiles import InsectProfile
from cyborgsim.runs.simulation import Simulation
from cyborgsim.scenario.spec import Scenario

WALK_IN_S = 2.0  # the released insect is walking before the timed run starts


@dataclasses.dataclass(frozen=True)
class CalibrationRun:
    """The IMU samples after the walk-in and the true (t s, x m, y m, z m, pitch rad) at the
    walk-in's end and after each sample (one row more than samples)."""

    samples: list[ImuSample]
    truth: np.ndarray


def calibration_run(scenario: Scenario, profiles: list[InsectProfile] | None = None,
                    walk_in_s: float = WALK_IN_S) -> CalibrationRun:
    """Run ``scenario`` (one insect, no backpack program; its individual from ``profiles`` if
    given, else the scenario's) for its duration; drop the first ``walk_in_s`` (s)."""
    sim = Simulation(scenario, controllers=[None], profiles=profiles)
    n = round(scenario.duration_s / sim.world.control_timestep_s)
    skip = round(walk_in_s / sim.world.control_timestep_s)
    samples, truth = [], np.zeros((n + 1, 5))
    x, y, z, _, pitch, _ = sim.true_pose(0)
    truth[0] = (0.0, x, y, z, pitch)
    for k in range(1, n + 1):
        samples.append(sim.step()[0])
        x, y, z, _, pitch, _ = sim.true_pose(0)
        truth[k] = (sim.time_s, x, y, z, pitch)
    return CalibrationRun(samples[skip:], truth[skip:])
