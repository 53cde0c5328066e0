"""The tripod CPG on its own: phase relations, smoothness, range, inverse kinematics."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from cyborgsim.body.cpg import MAX_STEP_FREQUENCY_HZ, CpgInput, TripodCpg
from cyborgsim.body.entity import Cockroach
from cyborgsim.constants import LEGS, TRIPOD_A


@pytest.fixture(scope="module")
def geometry():
    return Cockroach().leg_geometry


def test_inverse_kinematics_keeps_stance_feet_on_the_ground_plane(geometry) -> None:
    cpg = TripodCpg(geometry)
    ground = [TripodCpg._foot_in_leg_plane(g, 0.0, 0.0)[1] for g in geometry]
    for phase in np.linspace(0.0, 2 * math.pi, 13):
        cpg.reset(phase)  # standing: no lift, no push, feet swept along the stance line
        targets = cpg.joint_targets()
        for i, g in enumerate(geometry):
            _, height = TripodCpg._foot_in_leg_plane(g, targets[3 * i + 1], targets[3 * i + 2])
            assert height == pytest.approx(ground[i], abs=1e-9)


def test_tripods_step_in_anti_phase(geometry) -> None:
    cpg = TripodCpg(geometry)
    cpg.set_input(CpgInput(6.0))
    swing = []
    for _ in range(300):
        cpg.advance(0.01)
        swing.append(cpg.in_swing())
    swing = np.array(swing[20:])
    a = [LEGS.index(leg) for leg in TRIPOD_A]
    b = [i for i in range(len(LEGS)) if i not in a]
    assert np.all(swing[:, a] == swing[:, [a[0]]])  # a tripod swings together
    assert np.all(swing[:, b] == swing[:, [b[0]]])
    assert not np.any(swing[:, a[0]] & swing[:, b[0]])  # never both tripods in the air
    # Alternating: each tripod is in the air for the swing share of the stride, and both are
    # down (double support) for the rest of it.
    duty = cpg.params.duty_factor(6.0)
    assert np.mean(swing[:, a[0]]) == pytest.approx(1.0 - duty, abs=0.03)
    assert np.mean(swing[:, a[0]] != swing[:, b[0]]) == pytest.approx(2 * (1 - duty), abs=0.05)


def test_duty_factor_falls_with_step_frequency_at_a_constant_swing_time(geometry) -> None:
    params = TripodCpg(geometry).params
    duty = [params.duty_factor(f) for f in (3.0, 5.0, 7.0, 9.0, 12.0)]
    assert all(d1 > d2 for d1, d2 in itertools.pairwise(duty[:4]))
    assert duty[3] == duty[4] == params.min_duty_factor  # the tripods keep overlapping
    swing_s = [(1 - d) / (0.5 * f) for d, f in zip(duty[:4], (3.0, 5.0, 7.0, 9.0), strict=True)]
    assert swing_s == pytest.approx([params.swing_duration_s] * 4)


def test_a_swinging_leg_finishes_its_swing_when_the_frequency_drops(geometry) -> None:
    # Slowing down raises the duty factor: a leg in the air must not drop back into stance,
    # so no swing is cut shorter than the swing time.
    cpg = TripodCpg(geometry)
    cpg.set_input(CpgInput(9.0))
    for _ in range(100):
        cpg.advance(0.01)
    while not cpg.in_swing()[0]:
        cpg.advance(0.01)
    cpg.set_input(CpgInput(3.0))
    swings, in_air = [], 0
    for _ in range(300):
        cpg.advance(0.01)
        if cpg.in_swing()[0]:
            in_air += 1
        elif in_air:
            swings.append(in_air * 0.01)
            in_air = 0
    assert len(swings) >= 3
    assert min(swings) >= cpg.params.swing_duration_s - 0.015


def _largest_target_step(geometry, dt_s: float) -> float:
    """Largest joint-target change per call while the command jumps between extremes."""
    cpg = TripodCpg(geometry)
    previous = cpg.joint_targets().copy()
    largest = 0.0
    for k in range(round(4.0 / dt_s)):
        t = k * dt_s
        cpg.set_input(CpgInput(10.0, 2.0, -1.0) if t % 0.5 < 0.25 else CpgInput(2.0, -1.0, 2.0))
        targets = cpg.advance(dt_s).copy()
        largest = max(largest, float(np.abs(targets - previous).max()))
        previous = targets
    return largest


def test_targets_change_smoothly_when_the_command_jumps(geometry) -> None:
    # A continuous target moves ~10x less in a 10x shorter period; a jump would not shrink.
    assert _largest_target_step(geometry, 0.001) < 0.2 * _largest_target_step(geometry, 0.01)


def test_zero_frequency_freezes_the_legs(geometry) -> None:
    cpg = TripodCpg(geometry)
    cpg.set_input(CpgInput(0.0))
    first = cpg.advance(0.01).copy()
    for _ in range(100):
        last = cpg.advance(0.01).copy()
    assert np.array_equal(first, last)


def test_phase_advances_at_half_the_step_frequency(geometry) -> None:
    cpg = TripodCpg(geometry)
    cpg.set_input(CpgInput(8.0))
    for _ in range(100):  # let the lag settle
        cpg.advance(0.01)
    start = cpg.phase_rad
    total = 0.0
    for _ in range(100):
        before = cpg.phase_rad
        cpg.advance(0.01)
        total += (cpg.phase_rad - before) % (2 * math.pi)
    assert total / (2 * math.pi) == pytest.approx(4.0, rel=1e-3)  # strides in 1 s
    assert start != cpg.phase_rad or total > 0


def test_inputs_are_clipped_to_range_and_nan_rejected() -> None:
    assert CpgInput(50.0).validated().step_frequency_hz == MAX_STEP_FREQUENCY_HZ
    assert CpgInput(-3.0, 9.0, -9.0).validated() == CpgInput(0.0, 2.0, -1.0)
    with pytest.raises(ValueError, match="finite"):
        CpgInput(float("nan")).validated()
