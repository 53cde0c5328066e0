"""The relation the IMU localization stands on, measured in the physics: body vibration grows
with walking speed and repeats at the stepping frequency."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy import stats

from cyborgsim.analysis.signals import power_share_below, power_spectrum
from cyborgsim.studies.gait import walk_at


@pytest.fixture(scope="module")
def runs():
    return [walk_at(f, duration_s=8.0) for f in (3.0, 5.0, 7.0, 9.0)]


def test_vibration_variance_rises_with_speed(runs) -> None:
    speeds = [r.mean_speed_mps for r in runs]
    variances = [r.accel_variance_m2ps4 for r in runs]
    assert all(b > a for a, b in itertools.pairwise(speeds))
    assert stats.spearmanr(variances, speeds).statistic >= 0.9


def test_body_shakes_at_the_step_frequency(runs) -> None:
    for r in runs:
        assert r.dominant_frequency_hz == pytest.approx(r.step_frequency_hz, abs=0.5)


def test_power_share_below_a_cutoff() -> None:
    freqs = np.linspace(0.0, 50.0, 501)
    flat_to_20 = np.where(freqs <= 20.0, 1.0, 0.0)
    assert power_share_below(freqs, flat_to_20, 10.0) == pytest.approx(0.5, abs=0.01)
    rate, t = 100.0, np.arange(0.0, 20.0, 0.01)
    low, high = np.sin(2 * np.pi * 3.0 * t), np.sin(2 * np.pi * 18.0 * t)
    # equal amplitudes: half the power below 10 Hz; the 18 Hz line alone: none
    assert power_share_below(*power_spectrum(low + high, rate), 10.0) == pytest.approx(
        0.5, abs=0.02)
    assert power_share_below(*power_spectrum(high, rate), 10.0) < 0.02
