"""Backpack IMU: a low-power 6-axis MEMS part with an on-chip motion processor (world side).

The model follows the InvenSense/TDK ICM-20948 class (datasheet DS-000189 rev. 1.3, tables 1-2;
the MPU-9250 is a close sibling with slightly higher noise):

| quantity | datasheet | default here |
|---|---|---|
| accelerometer range | +-2/4/8/16 g, 16-bit | +-4 g |
| accelerometer noise density | 230 ug/sqrt(Hz) | 230 ug/sqrt(Hz) |
| accelerometer zero-g offset | +-25 mg component level | N(0, 10 mg) per axis at turn-on |
| gyro range | +-250/500/1000/2000 dps, 16-bit | +-500 dps |
| gyro noise density | 0.015 dps/sqrt(Hz) | 0.015 dps/sqrt(Hz) |
| gyro zero-rate offset | +-5 dps raw | N(0, 0.02 dps): the residual after the on-chip run-time |
|  |  | gyro calibration done at rest before use (SPEC section 1: "yaw checked before use") |
| bias instability | not in the datasheet; Allan-deviation | random walks of 2.8e-4 dps/sqrt(s) |
|  | reports for this class: ~5-10 deg/h | and 10 ug/sqrt(s), which reach those |
|  | (gyro), ~0.05-0.1 mg (accel) | levels in ~100 s |
| digital low-pass filter | 5.7-246 Hz selectable | 23.9 Hz (a DLPF setting of both sensors) |

Signal chain per 10 ms control period (1 kHz physics -> 100 Hz output):
true signal + bias (random walk) -> ADC range clip (flagged) -> DLPF, a 2nd-order Butterworth
at the physics rate, stateful across calls -> decimation (the output register holds the latest
filtered value) -> white noise of sd = density * sqrt(ENBW), ENBW = 1.11 * cutoff for a 2nd-order
Butterworth -> 16-bit quantisation and full-scale clip.

Orientation: the on-chip fusion is a Mahony complementary filter on the *simulated* gyro and
accelerometer (6-axis, no magnetometer). The accelerometer corrects roll and pitch and, through
the integral term, the gyro bias about horizontal axes; the bias about the vertical is not
observable, so yaw drifts slowly with the gyro bias, as a 6-axis game-rotation vector does.

Quaternions are (w, x, y, z), rotating the IMU frame (x forward, y left, z up) into the world
frame (z up).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, fields

import numpy as np
from scipy import signal

from controllers.api import ImuSample
from cyborgsim.constants import CONTROL_TIMESTEP_S, GRAVITY_MPS2, PHYSICS_TIMESTEP_S

ACCEL_RANGES_G = (2.0, 4.0, 8.0, 16.0)
GYRO_RANGES_DPS = (250.0, 500.0, 1000.0, 2000.0)
# Equivalent noise bandwidth of a 2nd-order Butterworth low-pass, in units of its cutoff.
BUTTERWORTH2_ENBW_FACTOR = (math.pi / 4.0) / math.sin(math.pi / 4.0)

# (min, max) of each numeric field; ranges are closed intervals.
_FIELD_LIMITS: dict[str, tuple[float, float]] = {
    "accel_noise_density_ug_per_rthz": (0.0, 10_000.0),
    "gyro_noise_density_dps_per_rthz": (0.0, 10.0),
    "accel_turn_on_bias_sd_mg": (0.0, 500.0),
    "gyro_turn_on_bias_sd_dps": (0.0, 50.0),
    "accel_bias_rw_ug_per_rts": (0.0, 10_000.0),
    "gyro_bias_rw_dps_per_rts": (0.0, 1.0),
    "dlpf_cutoff_hz": (5.0, 45.0),
    "adc_bits": (8, 24),
    "fusion_kp_per_s": (0.0, 50.0),
    "fusion_ki_per_s2": (0.0, 10.0),
    "fusion_accel_gate_frac": (0.0, 1.0),
}


@dataclass(frozen=True)
class ImuParams:
    """IMU configuration (see the module docstring for the datasheet source of each default).

    accel_range_g / gyro_range_dps: full-scale ranges (one of the part's settings)
    *_noise_density_*: white-noise spectral densities
    *_turn_on_bias_sd_*: sd of the per-axis bias drawn at each power-on (``reset``)
    *_bias_rw_*_per_rts: bias random-walk intensity (bias instability), per sqrt(second)
    dlpf_cutoff_hz: digital low-pass cutoff of both sensors, before decimation
    adc_bits: output word length (two's complement)
    fusion_kp_per_s / fusion_ki_per_s2: Mahony proportional and integral gains
    fusion_accel_gate_frac: the accelerometer corrects the attitude only while its magnitude is
        within this fraction of g (rejects strong body accelerations and impacts)
    """

    accel_range_g: float = 4.0
    gyro_range_dps: float = 500.0
    accel_noise_density_ug_per_rthz: float = 230.0
    gyro_noise_density_dps_per_rthz: float = 0.015
    accel_turn_on_bias_sd_mg: float = 10.0
    gyro_turn_on_bias_sd_dps: float = 0.02
    accel_bias_rw_ug_per_rts: float = 10.0
    gyro_bias_rw_dps_per_rts: float = 2.8e-4
    dlpf_cutoff_hz: float = 23.9
    adc_bits: int = 16
    fusion_kp_per_s: float = 1.0
    fusion_ki_per_s2: float = 0.02
    fusion_accel_gate_frac: float = 0.15

    def __post_init__(self) -> None:
        if self.accel_range_g not in ACCEL_RANGES_G:
            raise ValueError(f"imu.accel_range_g must be one of {ACCEL_RANGES_G}, "
                             f"got {self.accel_range_g!r}")
        if self.gyro_range_dps not in GYRO_RANGES_DPS:
            raise ValueError(f"imu.gyro_range_dps must be one of {GYRO_RANGES_DPS}, "
                             f"got {self.gyro_range_dps!r}")
        for name, (lo, hi) in _FIELD_LIMITS.items():
            value = getattr(self, name)
            if not (math.isfinite(value) and lo <= value <= hi):
                raise ValueError(f"imu.{name} must be in [{lo}, {hi}], got {value!r}")

    @classmethod
    def from_dict(cls, d: dict) -> ImuParams:
        """Build from a scenario mapping; ValueError names the offending key and its range."""
        if not isinstance(d, dict):
            raise ValueError(f"imu parameters must be a mapping, got {type(d).__name__}")
        known = {f.name: f for f in fields(cls)}
        unknown = sorted(set(d) - set(known))
        if unknown:
            raise ValueError(f"unknown imu parameter(s) {unknown}; allowed: {sorted(known)}")
        for key, value in d.items():
            if key == "adc_bits":
                if isinstance(value, bool) or not isinstance(value, int):
                    raise ValueError(f"imu.adc_bits must be an integer, got {value!r}")
            elif isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(f"imu.{key} must be a number, got {value!r}")
        return cls(**{k: (int(v) if k == "adc_bits" else float(v)) for k, v in d.items()})

    @property
    def accel_range_mps2(self) -> float:
        return self.accel_range_g * GRAVITY_MPS2

    @property
    def gyro_range_radps(self) -> float:
        return math.radians(self.gyro_range_dps)

    @property
    def noise_bandwidth_hz(self) -> float:
        """Equivalent noise bandwidth of the DLPF, Hz."""
        return BUTTERWORTH2_ENBW_FACTOR * self.dlpf_cutoff_hz

    @property
    def accel_noise_sd_mps2(self) -> float:
        """Per-axis white-noise sd of one output sample, m/s^2."""
        density = self.accel_noise_density_ug_per_rthz * 1e-6 * GRAVITY_MPS2
        return density * math.sqrt(self.noise_bandwidth_hz)

    @property
    def gyro_noise_sd_radps(self) -> float:
        """Per-axis white-noise sd of one output sample, rad/s."""
        return math.radians(self.gyro_noise_density_dps_per_rthz) * math.sqrt(
            self.noise_bandwidth_hz)


_clip = np._core.umath.clip  # the ufunc np.clip applies, without its argument handling
# last_flags by (accelerometer saturated, gyro saturated)
_FLAGS = {(False, False): (), (True, False): ("imu_accel_saturated",),
          (False, True): ("imu_gyro_saturated",),
          (True, True): ("imu_accel_saturated", "imu_gyro_saturated")}


def _normalised(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, dtype=float).reshape(4)
    n = float(np.linalg.norm(q))
    if not (math.isfinite(n) and n > 0.0):
        raise ValueError(f"quaternion must be finite and non-zero, got {q}")
    return q / n


def _checked_block(accel_gyro: np.ndarray) -> np.ndarray:
    """A finite (n, 6) block as a new float array (the caller may modify it)."""
    if accel_gyro.ndim != 2 or accel_gyro.shape[1] != 6 or accel_gyro.shape[0] < 1:
        raise ValueError(f"IMU block must have shape (n_substeps, 6), got {accel_gyro.shape}")
    raw = np.array(accel_gyro, dtype=float)
    if not np.isfinite(raw).all():
        raise ValueError("IMU input contains non-finite values (physics diverged?)")
    return raw


def _checked_pair(specific_force_mps2: np.ndarray, gyro_radps: np.ndarray) -> np.ndarray:
    """Both blocks side by side as a new (n, 6) array, after shape and finiteness checks."""
    f = np.asarray(specific_force_mps2, dtype=float)
    w = np.asarray(gyro_radps, dtype=float)
    if f.ndim != 2 or f.shape[1] != 3 or f.shape[0] < 1:
        raise ValueError(f"specific_force_mps2 must have shape (n_substeps, 3), got {f.shape}")
    if w.shape != f.shape:
        raise ValueError(f"accelerometer and gyro blocks differ: {f.shape} vs {w.shape}")
    raw = np.concatenate((f, w), axis=1)
    if not np.isfinite(raw).all():
        raise ValueError("IMU input contains non-finite values (physics diverged?)")
    return raw


class _Dlpf:
    """2nd-order Butterworth low-pass on 6 channels at the physics rate, stateful across calls.

    The filter is advanced a whole block at a time in state space: for a block of n inputs
    the new state, the last output and the block-mean output are fixed linear maps of the old
    state and the inputs, precomputed once per block length (the same numbers a sample-by-
    sample filter gives, without a Python loop).
    """

    def __init__(self, cutoff_hz: float, physics_timestep_s: float):
        b, a = signal.butter(2, cutoff_hz, fs=1.0 / physics_timestep_s)
        self._a, self._b, self._c, self._d = signal.tf2ss(b, a)
        self._maps: dict[int, np.ndarray] = {}
        self._x: np.ndarray | None = None  # state, (2, 6)
        self._buffers: dict[int, np.ndarray] = {}  # per block length: [state; inputs]

    def reset(self) -> None:
        self._x = None

    def _block_maps(self, n: int) -> np.ndarray:
        if n not in self._maps:
            a, b, c, d = self._a, self._b, self._c, self._d
            powers = [np.linalg.matrix_power(a, k) for k in range(n + 1)]
            state_in = np.hstack([powers[n - 1 - j] @ b for j in range(n)])  # (2, n)
            # y_k = C A^k x0 + sum_{j<k} C A^(k-1-j) B u_j + D u_k
            out_state = np.vstack([c @ powers[k] for k in range(n)])  # (n, 2)
            out_in = np.zeros((n, n))
            for k in range(n):
                out_in[k, k] = d[0, 0]
                for j in range(k):
                    out_in[k, j] = (c @ powers[k - 1 - j] @ b)[0, 0]
            # One matrix maps [state; inputs] to [new state; last output; mean output].
            self._maps[n] = np.vstack([
                np.hstack([powers[n], state_in]),
                np.hstack([out_state[-1], out_in[-1]])[None, :],
                np.hstack([out_state.mean(axis=0), out_in.mean(axis=0)])[None, :]])
        return self._maps[n]

    def __call__(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Filter a block x (n, 6); return (last output, mean output), each (6,).

        The first call starts in steady state on its first sample."""
        if self._x is None:
            self._x = np.linalg.solve(np.eye(2) - self._a, self._b) @ x[:1]
        result = self._block_maps(len(x)) @ np.concatenate((self._x, x))
        self._x = result[:2]
        return result[2], result[3]

    def input_rows(self, n: int) -> np.ndarray:
        """The (n, 6) rows of a reused [state; inputs] buffer where the caller writes the next
        block before ``filter_rows`` (the same product as ``__call__``, without building it)."""
        buf = self._buffers.get(n)
        if buf is None:
            buf = self._buffers[n] = np.empty((n + 2, 6))
        return buf[2:]

    def filter_rows(self, n: int) -> np.ndarray:
        """Filter the block written into ``input_rows(n)``; return the (4, 6) result whose rows
        2 and 3 are the last and the mean output (as ``__call__`` returns them)."""
        buf = self._buffers[n]
        if self._x is None:
            self._x = np.linalg.solve(np.eye(2) - self._a, self._b) @ buf[2:3]
        buf[:2] = self._x
        result = self._block_maps(n) @ buf
        self._x = result[:2]
        return result


def _check_rates(cutoff_hz: float, physics_timestep_s: float, output_rate_hz: float) -> None:
    if not (physics_timestep_s > 0.0 and output_rate_hz > 0.0):
        raise ValueError("physics_timestep_s and output_rate_hz must be positive")
    nyquist_out = 0.5 * output_rate_hz
    if cutoff_hz >= nyquist_out or cutoff_hz >= 0.25 / physics_timestep_s:
        raise ValueError(f"imu.dlpf_cutoff_hz {cutoff_hz} must be below the output Nyquist "
                         f"frequency {nyquist_out} Hz and a quarter of the physics rate")


class MemsImu:
    """Noisy, biased, range-limited, filtered IMU with an on-chip Mahony fusion.

    Call ``reset`` at power-on, then ``process`` once per output period with the physics-rate
    true signals of that period. ``last_flags`` tells what happened in the latest period
    ("imu_accel_saturated", "imu_gyro_saturated").
    """

    def __init__(self, params: ImuParams, rng: np.random.Generator,
                 physics_timestep_s: float = PHYSICS_TIMESTEP_S,
                 output_rate_hz: float = 1.0 / CONTROL_TIMESTEP_S):
        _check_rates(params.dlpf_cutoff_hz, physics_timestep_s, output_rate_hz)
        self.params = params
        self.rng = rng
        self.physics_timestep_s = physics_timestep_s
        self.output_rate_hz = output_rate_hz
        self._dlpf = _Dlpf(params.dlpf_cutoff_hz, physics_timestep_s)
        self._range = np.array([params.accel_range_mps2] * 3 + [params.gyro_range_radps] * 3)
        full_code = 2.0 ** (params.adc_bits - 1)
        self._lsb = self._range / full_code
        self._max_out = self._lsb * (full_code - 1.0)
        self._min_out = -self._max_out
        self._range_list = self._range.tolist()
        self._block_consts: dict[int, tuple[float, np.ndarray]] = {}
        self._noise_sd = np.array([params.accel_noise_sd_mps2] * 3
                                  + [params.gyro_noise_sd_radps] * 3)
        self._rw = np.array([params.accel_bias_rw_ug_per_rts * 1e-6 * GRAVITY_MPS2] * 3
                            + [math.radians(params.gyro_bias_rw_dps_per_rts)] * 3)
        self.reset(np.array([1.0, 0.0, 0.0, 0.0]))

    def reset(self, quat_wxyz0: np.ndarray) -> None:
        """Power-on: draw the turn-on biases, start the fusion at the true orientation."""
        p = self.params
        sd = np.array([p.accel_turn_on_bias_sd_mg * 1e-3 * GRAVITY_MPS2] * 3
                      + [math.radians(p.gyro_turn_on_bias_sd_dps)] * 3)
        self._bias = self.rng.normal(0.0, 1.0, 6) * sd
        self._dlpf.reset()
        self._q = tuple(float(v) for v in _normalised(quat_wxyz0))
        self._integral = [0.0, 0.0, 0.0]
        self._pool = np.empty((0, 12))
        self._pool_index = 0
        self.last_flags: tuple[str, ...] = ()

    @property
    def bias_accel_mps2(self) -> np.ndarray:
        """Current accelerometer bias (truth, for analysis), m/s^2."""
        return self._bias[:3].copy()

    @property
    def bias_gyro_radps(self) -> np.ndarray:
        """Current gyro bias (truth, for analysis), rad/s."""
        return self._bias[3:].copy()

    @property
    def quat_wxyz(self) -> np.ndarray:
        return np.array(self._q)

    def _standard_normals(self) -> np.ndarray:
        """12 fresh N(0, 1) draws (bias walk 6, white noise 6), taken from a pre-drawn pool."""
        if self._pool_index >= len(self._pool):
            self._pool = self.rng.standard_normal((1024, 12))
            self._pool_index = 0
        row = self._pool[self._pool_index]
        self._pool_index += 1
        return row

    def process(self, t_s: float, specific_force_mps2: np.ndarray, gyro_radps: np.ndarray,
                true_quat_wxyz: np.ndarray | None = None) -> ImuSample:
        """One output sample from a period of physics-rate true signals (ignores the truth
        quaternion: the orientation comes from the on-chip fusion)."""
        return self.process_block(t_s, _checked_pair(specific_force_mps2, gyro_radps))

    def process_block(self, t_s: float, accel_gyro: np.ndarray,
                      true_quat_wxyz: np.ndarray | None = None) -> ImuSample:
        """As ``process``, with accelerometer and gyro side by side in one (n, 6) block."""
        if accel_gyro.ndim != 2 or accel_gyro.shape[1] != 6 or accel_gyro.shape[0] < 1:
            raise ValueError(f"IMU block must have shape (n_substeps, 6), got {accel_gyro.shape}")
        n = accel_gyro.shape[0]
        consts = self._block_consts.get(n)
        if consts is None:
            period_s = n * self.physics_timestep_s
            consts = self._block_consts[n] = (period_s, self._rw * math.sqrt(period_s))
        period_s, rw_step = consts
        z = self._standard_normals()
        bias = self._bias
        bias += z[:6] * rw_step
        # The biased block goes straight into the filter's input rows (the same sums as a
        # copy of the block plus the bias).
        raw = self._dlpf.input_rows(n)
        np.add(accel_gyro, bias, out=raw)
        peak = np.abs(raw).max(axis=0).tolist()  # NaN and inf propagate into the peaks
        # (a sum of six non-negative peaks is finite unless one is not)
        if not math.isfinite(peak[0] + peak[1] + peak[2] + peak[3] + peak[4] + peak[5]):
            raise ValueError("IMU input contains non-finite values (physics diverged?)")
        rng = self._range_list
        accel_sat = peak[0] > rng[0] or peak[1] > rng[1] or peak[2] > rng[2]
        gyro_sat = peak[3] > rng[3] or peak[4] > rng[4] or peak[5] > rng[5]
        if accel_sat or gyro_sat:
            np.clip(raw, -self._range, self._range, out=raw)
        result = self._dlpf.filter_rows(n)
        noise = z[6:] * self._noise_sd
        # round((last + noise) / lsb) * lsb, clipped to the output range (np.round with no
        # decimals is np.rint; np.clip is the clip ufunc)
        out = np.add(result[2], noise)
        lsb = self._lsb
        np.divide(out, lsb, out=out)
        np.rint(out, out=out)
        np.multiply(out, lsb, out=out)
        _clip(out, self._min_out, self._max_out, out=out)
        self.last_flags = _FLAGS[accel_sat, gyro_sat]
        # The fusion runs inside the chip on full-precision data: the period's mean rate gives
        # the attitude increment over the whole period, not just at its last substep.
        ax, ay, az = out[:3].tolist()
        _, _, _, mx, my, mz = result[3].tolist()
        _, _, _, nx, ny, nz = noise.tolist()
        self._fuse(ax, ay, az, mx + nx, my + ny, mz + nz, period_s)
        return ImuSample(t_s=float(t_s), accel_mps2=out[:3], gyro_radps=out[3:],
                         quat_wxyz=np.array(self._q))

    def _fuse(self, ax: float, ay: float, az: float, gx: float, gy: float, gz: float,
              dt: float) -> None:
        """Mahony update: accelerometer tilt correction (PI) plus exact rate integration.

        Plain float arithmetic, as the chip's motion processor would do it."""
        p = self.params
        w, x, y, z = self._q
        # World z (up) seen in the IMU frame.
        ux, uy, uz = 2.0 * (x * z - w * y), 2.0 * (y * z + w * x), w * w - x * x - y * y + z * z
        norm_a = math.sqrt(ax * ax + ay * ay + az * az)
        if norm_a > 0.0 and abs(norm_a - GRAVITY_MPS2) < p.fusion_accel_gate_frac * GRAVITY_MPS2:
            ax, ay, az = ax / norm_a, ay / norm_a, az / norm_a
            ex, ey, ez = ay * uz - az * uy, az * ux - ax * uz, ax * uy - ay * ux
            ix, iy, iz = self._integral
            ix, iy, iz = ix + ex * dt, iy + ey * dt, iz + ez * dt
            self._integral = [ix, iy, iz]
            kp, ki = p.fusion_kp_per_s, p.fusion_ki_per_s2
            gx, gy, gz = gx + kp * ex + ki * ix, gy + kp * ey + ki * iy, gz + kp * ez + ki * iz
        rate = math.sqrt(gx * gx + gy * gy + gz * gz)
        angle = rate * dt
        if angle > 0.0:
            s = math.sin(0.5 * angle) / rate
            dw, dx, dy, dz = math.cos(0.5 * angle), gx * s, gy * s, gz * s
            qw = w * dw - x * dx - y * dy - z * dz
            qx = w * dx + x * dw + y * dz - z * dy
            qy = w * dy - x * dz + y * dw + z * dx
            qz = w * dz + x * dy - y * dx + z * dw
            n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
            self._q = (qw / n, qx / n, qy / n, qz / n)


class IdealImu:
    """Noise-free reference: the same DLPF and decimation, the true orientation passed in."""

    def __init__(self, params: ImuParams | None = None, rng: np.random.Generator | None = None,
                 physics_timestep_s: float = PHYSICS_TIMESTEP_S,
                 output_rate_hz: float = 1.0 / CONTROL_TIMESTEP_S):
        self.params = params or ImuParams()
        _check_rates(self.params.dlpf_cutoff_hz, physics_timestep_s, output_rate_hz)
        self.physics_timestep_s = physics_timestep_s
        self.output_rate_hz = output_rate_hz
        self._dlpf = _Dlpf(self.params.dlpf_cutoff_hz, physics_timestep_s)
        self.last_flags: tuple[str, ...] = ()
        self._q = np.array([1.0, 0.0, 0.0, 0.0])

    def reset(self, quat_wxyz0: np.ndarray) -> None:
        self._dlpf.reset()
        self._q = _normalised(quat_wxyz0)

    def process(self, t_s: float, specific_force_mps2: np.ndarray, gyro_radps: np.ndarray,
                true_quat_wxyz: np.ndarray | None = None) -> ImuSample:
        """One output sample; ``true_quat_wxyz`` (the orientation at the sample time) is
        required."""
        return self.process_block(t_s, _checked_pair(specific_force_mps2, gyro_radps),
                                  true_quat_wxyz)

    def process_block(self, t_s: float, accel_gyro: np.ndarray,
                      true_quat_wxyz: np.ndarray | None = None) -> ImuSample:
        """As ``process``, with accelerometer and gyro side by side in one (n, 6) block."""
        if true_quat_wxyz is None:
            raise ValueError("IdealImu.process needs true_quat_wxyz")
        out, _ = self._dlpf(_checked_block(accel_gyro))
        self._q = _normalised(true_quat_wxyz)
        return ImuSample(t_s=float(t_s), accel_mps2=out[:3].copy(), gyro_radps=out[3:].copy(),
                         quat_wxyz=self._q.copy())


def synthetic_gait_samples(n: int, step_hz: float = 6.0, amplitude_mps2: float = 1.5,
                           yaw_rate_radps: float = 0.1, seed: int = 0) -> list[ImuSample]:
    """A 100 Hz stream of a level body bobbing at ``step_hz`` while turning slowly: a stand-in
    for walking used by the benchmark (vertical and surge oscillation, small noise)."""
    rng = np.random.default_rng(seed)
    dt = CONTROL_TIMESTEP_S
    out = []
    for k in range(n):
        t = k * dt
        phase = 2.0 * math.pi * step_hz * t
        accel = np.array([0.5 * amplitude_mps2 * math.sin(phase),
                          0.0, GRAVITY_MPS2 + amplitude_mps2 * math.cos(phase)])
        accel += rng.normal(0.0, 0.01, 3)
        half_yaw = 0.5 * yaw_rate_radps * t
        quat = np.array([math.cos(half_yaw), 0.0, 0.0, math.sin(half_yaw)])
        out.append(ImuSample(t, accel, np.array([0.0, 0.0, yaw_rate_radps]), quat))
    return out


def bench_estimators(n: int = 20000) -> dict[str, dict[str, float]]:
    """Mean wall time of one estimator update (us) and estimator state size (bytes) for each
    estimator, plus the IMU model's time per 10 ms period; run by ``python -m cyborgsim bench``."""
    from controllers.localization import (
        DoubleIntegrationEstimator,
        ImprovedVarianceEstimator,
        PlainVarianceEstimator,
    )

    samples = synthetic_gait_samples(n)
    results: dict[str, dict[str, float]] = {}
    for name, cls in (("plain", PlainVarianceEstimator),
                      ("improved", ImprovedVarianceEstimator),
                      ("double_integration", DoubleIntegrationEstimator)):
        for mode in ("2d", "3d"):
            est = cls(mode=mode)
            start = time.perf_counter()
            for sample in samples:
                est.update(sample)
            elapsed = time.perf_counter() - start
            results[f"{name}_{mode}"] = {"update_us": 1e6 * elapsed / n,
                                         "state_bytes": float(est.state_bytes)}
    imu = MemsImu(ImuParams(), np.random.default_rng(0))
    periods = max(1, n // 10)
    substeps = round(CONTROL_TIMESTEP_S / PHYSICS_TIMESTEP_S)
    force = np.tile([0.0, 0.0, GRAVITY_MPS2], (substeps, 1))
    rate = np.zeros((substeps, 3))
    start = time.perf_counter()
    for k in range(periods):
        imu.process(k * CONTROL_TIMESTEP_S, force, rate)
    results["mems_imu"] = {"process_us": 1e6 * (time.perf_counter() - start) / periods}
    return results
