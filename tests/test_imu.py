"""Backpack IMU model: parameters, DLPF, noise, saturation, on-chip fusion, benchmark."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from cyborgsim.sensors.imu import IdealImu, ImuParams, MemsImu, bench_estimators

G = 9.81
SUB = 10  # physics substeps per 10 ms output period
DT_PHYS = 0.001
LEVEL = np.array([1.0, 0.0, 0.0, 0.0])

QUIET = ImuParams(accel_noise_density_ug_per_rthz=0.0, gyro_noise_density_dps_per_rthz=0.0,
                  accel_turn_on_bias_sd_mg=0.0, gyro_turn_on_bias_sd_dps=0.0,
                  accel_bias_rw_ug_per_rts=0.0, gyro_bias_rw_dps_per_rts=0.0)


def yaw_of(q: np.ndarray) -> float:
    w, x, y, z = q
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def tilt_of(q: np.ndarray) -> float:
    """Angle between the body z axis and the world vertical, rad."""
    x, y = q[1], q[2]
    return math.acos(max(-1.0, min(1.0, 1 - 2 * (x * x + y * y))))


def stream(imu, periods: int, force_fn, gyro_fn=lambda t: np.zeros(3), quat_fn=None):
    """Feed periods of 1 kHz signals; returns the output samples."""
    out = []
    for k in range(periods):
        t = (k * SUB + np.arange(1, SUB + 1)) * DT_PHYS
        f = np.array([force_fn(ti) for ti in t])
        w = np.array([gyro_fn(ti) for ti in t])
        q = quat_fn(t[-1]) if quat_fn else None
        out.append(imu.process(t[-1], f, w, q))
    return out


# ----------------------------------------------------------------- parameters
def test_defaults_match_the_datasheet_class():
    p = ImuParams()
    assert p.accel_noise_density_ug_per_rthz == 230.0
    assert p.gyro_noise_density_dps_per_rthz == 0.015
    assert p.accel_range_g == 4.0 and p.gyro_range_dps == 500.0
    assert p.noise_bandwidth_hz == pytest.approx(1.1107 * 23.9, rel=1e-3)


def test_from_dict_round_trip_and_errors():
    p = ImuParams.from_dict({"accel_range_g": 8, "dlpf_cutoff_hz": 20.0, "adc_bits": 12})
    assert p.accel_range_g == 8.0 and p.adc_bits == 12
    assert ImuParams.from_dict(dataclasses.asdict(ImuParams())) == ImuParams()
    with pytest.raises(ValueError, match=r"unknown imu parameter.*noise"):
        ImuParams.from_dict({"noise": 1.0})
    with pytest.raises(ValueError, match="gyro_noise_density_dps_per_rthz must be a number"):
        ImuParams.from_dict({"gyro_noise_density_dps_per_rthz": "low"})
    with pytest.raises(ValueError, match=r"accel_noise_density_ug_per_rthz must be in \[0.0"):
        ImuParams.from_dict({"accel_noise_density_ug_per_rthz": -1.0})
    with pytest.raises(ValueError, match="accel_range_g must be one of"):
        ImuParams.from_dict({"accel_range_g": 3.0})
    with pytest.raises(ValueError, match="adc_bits must be an integer"):
        ImuParams.from_dict({"adc_bits": 16.5})
    with pytest.raises(ValueError, match="must be a number"):
        ImuParams.from_dict({"fusion_kp_per_s": True})
    with pytest.raises(ValueError, match=r"dlpf_cutoff_hz must be in"):
        ImuParams.from_dict({"dlpf_cutoff_hz": math.nan})
    with pytest.raises(ValueError, match="mapping"):
        ImuParams.from_dict([("adc_bits", 16)])  # type: ignore[arg-type]


def test_process_rejects_bad_blocks():
    imu = MemsImu(ImuParams(), np.random.default_rng(0))
    with pytest.raises(ValueError, match="shape"):
        imu.process(0.01, np.zeros((10, 2)), np.zeros((10, 3)))
    with pytest.raises(ValueError, match="differ"):
        imu.process(0.01, np.zeros((10, 3)), np.zeros((9, 3)))
    with pytest.raises(ValueError, match="non-finite"):
        imu.process(0.01, np.full((10, 3), np.nan), np.zeros((10, 3)))
    with pytest.raises(ValueError, match="true_quat_wxyz"):
        IdealImu().process(0.01, np.zeros((10, 3)), np.zeros((10, 3)))


# ----------------------------------------------------------------- DLPF and decimation
def test_dlpf_removes_high_frequency_and_passes_gait_band():
    # 310 Hz (a foot-impact ringing band) would alias to 10 Hz at 100 Hz without the DLPF.
    def amplitude(freq_hz: float) -> float:
        imu = IdealImu()
        imu.reset(LEVEL)
        out = stream(imu, 300, lambda t: [10.0 * math.sin(2 * math.pi * freq_hz * t), 0, G],
                     quat_fn=lambda t: LEVEL)
        x = np.array([s.accel_mps2[0] for s in out[100:]])
        return float(np.max(np.abs(x)))

    naive = max(abs(10.0 * math.sin(2 * math.pi * 310 * k * 0.01)) for k in range(100, 300))
    assert naive > 9.0
    assert amplitude(310.0) < 0.1  # > 40 dB down
    assert amplitude(5.0) > 9.9 * 0.99


def test_ideal_imu_passes_true_quaternion_and_static_signal():
    imu = IdealImu()
    q = np.array([0.9, 0.1, 0.0, 0.2])
    imu.reset(q)
    s = stream(imu, 5, lambda t: [0.0, 0.0, G], lambda t: [0.0, 0.0, 0.3], lambda t: 2 * q)[-1]
    assert np.allclose(s.quat_wxyz, q / np.linalg.norm(q))
    assert np.allclose(s.accel_mps2, [0, 0, G]) and np.allclose(s.gyro_radps, [0, 0, 0.3])


# ----------------------------------------------------------------- noise, bias, range
def test_noise_sd_matches_density_times_sqrt_bandwidth():
    p = dataclasses.replace(ImuParams(), accel_turn_on_bias_sd_mg=0.0,
                            gyro_turn_on_bias_sd_dps=0.0, accel_bias_rw_ug_per_rts=0.0,
                            gyro_bias_rw_dps_per_rts=0.0)
    imu = MemsImu(p, np.random.default_rng(3))
    imu.reset(LEVEL)
    out = stream(imu, 3000, lambda t: [0.0, 0.0, G])
    a = np.array([s.accel_mps2 for s in out])
    w = np.array([s.gyro_radps for s in out])
    expected_a = 230e-6 * G * math.sqrt(1.1107 * 23.9)  # ~0.0116 m/s^2
    expected_w = math.radians(0.015) * math.sqrt(1.1107 * 23.9)
    assert a.std(axis=0) == pytest.approx([expected_a] * 3, rel=0.08)
    assert w.std(axis=0) == pytest.approx([expected_w] * 3, rel=0.08)
    assert a.mean(axis=0) == pytest.approx([0.0, 0.0, G], abs=5 * expected_a / math.sqrt(3000))


def test_turn_on_bias_is_drawn_per_power_on_and_reproducible():
    a, b = (MemsImu(ImuParams(), np.random.default_rng(7)) for _ in range(2))
    assert np.array_equal(a.bias_gyro_radps, b.bias_gyro_radps)
    first = a.bias_accel_mps2
    a.reset(LEVEL)
    assert not np.array_equal(first, a.bias_accel_mps2)
    assert np.all(np.abs(a.bias_accel_mps2) < 5 * 10e-3 * G)


def test_saturation_is_flagged_and_clipped_at_full_scale():
    imu = MemsImu(QUIET, np.random.default_rng(0))
    imu.reset(LEVEL)
    s = stream(imu, 20, lambda t: [5.0 * G, 0.0, G], lambda t: [0.0, 0.0, math.radians(600)])
    assert set(imu.last_flags) == {"imu_accel_saturated", "imu_gyro_saturated"}
    lsb = 4.0 * G / 32768
    assert s[-1].accel_mps2[0] == pytest.approx(4.0 * G - lsb)
    assert s[-1].gyro_radps[2] == pytest.approx(math.radians(500.0) * 32767 / 32768)
    stream(imu, 1, lambda t: [0.0, 0.0, G])
    assert imu.last_flags == ()


def test_quantisation_step():
    imu = MemsImu(dataclasses.replace(QUIET, adc_bits=8), np.random.default_rng(0))
    imu.reset(LEVEL)
    s = stream(imu, 50, lambda t: [0.3, 0.0, G])[-1]
    lsb = 4.0 * G / 128
    assert s.accel_mps2[0] / lsb == pytest.approx(round(0.3 / lsb))


# ----------------------------------------------------------------- on-chip fusion
def test_fusion_yaw_drifts_with_gyro_bias_but_tilt_stays_bounded():
    # Biases fed as a constant true rate on a motionless, level body.
    bias = np.radians([0.5, -0.5, 0.1])
    imu = MemsImu(QUIET, np.random.default_rng(0))
    imu.reset(LEVEL)
    out = stream(imu, 6000, lambda t: [0.0, 0.0, G], lambda t: bias)
    yaw = np.unwrap([yaw_of(s.quat_wxyz) for s in out])
    tilt = [tilt_of(s.quat_wxyz) for s in out]
    assert yaw[-1] == pytest.approx(bias[2] * 60.0, rel=0.05)  # slow drift, 6 deg per minute
    assert max(tilt) < math.radians(1.0)
    # The integral term learns the horizontal bias (slow pole: Ki / Kp = 0.02 / s).
    assert tilt[-1] < 0.4 * max(tilt)


def test_fusion_drift_with_drawn_bias_and_noise():
    imu = MemsImu(dataclasses.replace(ImuParams(), gyro_turn_on_bias_sd_dps=0.05),
                  np.random.default_rng(11))
    imu.reset(LEVEL)
    bz = imu.bias_gyro_radps[2]
    out = stream(imu, 3000, lambda t: [0.0, 0.0, G])
    assert yaw_of(out[-1].quat_wxyz) == pytest.approx(bz * 30.0, abs=math.radians(0.3))
    assert max(tilt_of(s.quat_wxyz) for s in out) < math.radians(1.0)


def test_fusion_follows_true_rotation_and_corrects_initial_tilt():
    imu = MemsImu(QUIET, np.random.default_rng(0))
    wrong = np.array([math.cos(0.05), math.sin(0.05), 0.0, 0.0])  # 5.7 deg of roll
    imu.reset(wrong)
    rate = math.radians(30.0)
    out = stream(imu, 500, lambda t: [0.0, 0.0, G], lambda t: [0.0, 0.0, rate])
    assert tilt_of(out[-1].quat_wxyz) < math.radians(0.2)
    assert yaw_of(out[-1].quat_wxyz) == pytest.approx(rate * 5.0, abs=math.radians(1.0))


def test_fusion_ignores_accelerometer_during_strong_acceleration():
    imu = MemsImu(QUIET, np.random.default_rng(0))
    imu.reset(LEVEL)
    out = stream(imu, 100, lambda t: [3.0, 0.0, G])  # |a| 4 % above g: accepted, tilts
    tilted = tilt_of(out[-1].quat_wxyz)
    imu.reset(LEVEL)
    out = stream(imu, 100, lambda t: [6.0, 0.0, G])  # 17 % above g: gated out
    assert tilted > math.radians(5.0)
    assert tilt_of(out[-1].quat_wxyz) < 1e-9


# ----------------------------------------------------------------- benchmark
def test_bench_reports_every_estimator():
    res = bench_estimators(300)
    for name in ("plain", "improved", "double_integration"):
        for mode in ("2d", "3d"):
            entry = res[f"{name}_{mode}"]
            assert entry["update_us"] > 0.0
            assert 0 < entry["state_bytes"] <= 16 * 1024
    assert res["mems_imu"]["process_us"] > 0.0
