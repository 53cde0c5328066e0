"""Gait-adaptive IMU localization (SPEC section 2), as it runs on the backpack.

Per 100 Hz ``ImuSample``: the specific force is rotated into the world frame with the IMU
quaternion and gravity (9.81 m/s^2 along world z) is subtracted, leaving the body's linear
acceleration ``a`` (m/s^2). A sliding window gives its variance, the walking speed is
``v = K * Var(a)`` and the position integrates ``v`` along the heading.

Units: Var(a) in (m/s^2)^2, K in m/s per (m/s^2)^2 (the improved estimator's power law has its
own unit, see there), speed in m/s, position in m, heading in rad (counter-clockwise from world
x, seen from above). K_SEED = 3.5 is the source's seed gain, used here in these units; the
calibration (``controllers.calibration``) rescales it per insect and surface.

Variance definition: the trace of the window's covariance of the 3-D world-frame linear
acceleration, Var = var(a_x) + var(a_y) + var(a_z) (population variance over the window). It
is invariant to the heading and to how the body's shaking splits between the axes, and a
constant error in the gravity subtraction (a tilt error of the fused quaternion, an
accelerometer bias) only shifts the window mean, which the variance removes. The variance of
the magnitude |a| was rejected: |a| of a zero-mean oscillation is rectified (frequency doubled,
its variance is a fraction of the signal power that depends on the waveform).

Window length: 1.0 s (100 samples), a parameter. It spans 3 steps at the slowest stepping of
SPEC section 2 (3 Hz) and 9 at the fastest (9 Hz), and 2 steps of the simulator's slow natural
gait (~2 Hz for 2 cm/s). The window variance of a periodic bobbing then ripples by about
1 / (2 pi n) for n periods in the window (5 % at 3, 8 % at 2), and the ripple is zero-mean, so
it integrates out. A longer window lags starts and stops more: the distance error of one
start-stop pair is of the order of v * window / 2 with the linear law and cancels between start
and stop; at 2-8 cm/s that is 1-4 cm per pair at most.

Streaming: every estimator holds constant state (scalars and one preallocated ring buffer of
3 * window floats, ``array('d')``), updates the window sums incrementally and recomputes them
exactly once per window to bound rounding drift; no numpy array is created per sample.

Bad input (never NaN in the position; each case is counted in ``flags``):
- a sample whose arrays do not have 3 / 3 / 4 elements: skipped (``malformed``)
- NaN or inf anywhere in the sample, the timestamp included: skipped (``nonfinite``)
- a saturated sample (any accelerometer or gyro axis at >= 99.9 % of the configured full
  scale, which is how a clipped reading shows in the data): skipped (``saturated``)
- a quaternion whose norm is off 1 by more than ``quat_norm_tol`` (a zero one included):
  skipped (``bad_quaternion``); a smaller deviation is normalised (``renormalised``)
- a timestamp not after the previous one: skipped, and the clock resynchronises to it so a
  restarted clock recovers (``non_monotonic``)
- a gap (dt over ``gap_periods`` sample periods, default 3): the motion during the gap is
  unknown, so the position advances by one nominal period at the current speed only, the
  window keeps its samples, and the clock resynchronises (``gaps``)
Skipped samples leave the state untouched; the next good sample integrates over the time since
the last good one, up to the gap limit.

Modes: "2d" moves along the heading in the plane (z stays at its reset value); "3d" moves along
the body's forward axis, so walking up a slope adds z (and so does any nose-up posture).
"""

from __future__ import annotations

import math
from array import array
from dataclasses import dataclass, fields

import numpy as np

from controllers.api import ImuSample

GRAVITY_MPS2 = 9.81
K_SEED = 3.5  # m/s per (m/s^2)^2; the source's seed gain (SPEC section 2)
SAMPLE_RATE_HZ = 100.0
DEFAULT_WINDOW_S = 1.0
SATURATION_FRACTION = 0.999  # a reading at >= 99.9 % of full scale counts as clipped
# Full scales of the default IMU configuration (cyborgsim.sensors.imu.ImuParams: +-4 g, +-500 dps).
DEFAULT_ACCEL_RANGE_MPS2 = 4.0 * GRAVITY_MPS2
DEFAULT_GYRO_RANGE_RADPS = math.radians(500.0)
# Trace of the accelerometer noise covariance of the default IMU configuration: 3 axes of
# (230 ug/sqrt(Hz) * g)^2 * ENBW, ENBW = 1.11 * 23.9 Hz for its 2nd-order DLPF; in (m/s^2)^2.
DEFAULT_NOISE_VARIANCE_MPS2_SQ = 3.0 * (230e-6 * GRAVITY_MPS2) ** 2 * 1.1107 * 23.9
_MODES = ("2d", "3d")


@dataclass
class EstimatorFlags:
    """Per-sample counters since the last ``reset``."""

    accepted: int = 0
    malformed: int = 0
    nonfinite: int = 0
    saturated: int = 0
    bad_quaternion: int = 0
    renormalised: int = 0
    non_monotonic: int = 0
    gaps: int = 0
    posture_gated: int = 0  # improved estimator: speed zeroed by the posture rule
    stopped: int = 0  # improved estimator: speed zeroed by the noise floor

    @property
    def skipped(self) -> int:
        return (self.malformed + self.nonfinite + self.saturated + self.bad_quaternion
                + self.non_monotonic)

    @property
    def state_bytes(self) -> int:
        return 8 * len(fields(self))


def _triple(x: object, n: int) -> list | None:
    """The n elements of a 1-D sample array as Python floats, or None if malformed."""
    if isinstance(x, np.ndarray):
        if x.shape != (n,):
            return None
        return x.tolist()
    try:
        values = [float(v) for v in x]  # type: ignore[union-attr]
    except (TypeError, ValueError):
        return None
    return values if len(values) == n else None


class TraceVarianceWindow:
    """Sliding-window trace of the covariance of a 3-vector (population variance), streaming
    with a preallocated ring buffer. Units: those of the input, squared."""

    __slots__ = ("_buf", "_count", "_i", "_n", "_sq", "_sx", "_sy", "_sz")

    def __init__(self, length: int):
        if length < 2:
            raise ValueError(f"variance window must hold at least 2 samples, got {length}")
        self._n = length
        self._buf = array("d", bytes(8 * 3 * length))
        self.clear()

    def clear(self) -> None:
        self._i = 0
        self._count = 0
        self._sx = self._sy = self._sz = self._sq = 0.0

    @property
    def count(self) -> int:
        return self._count

    @property
    def state_bytes(self) -> int:
        return self._buf.itemsize * len(self._buf) + 8 * 7

    def push(self, x: float, y: float, z: float) -> float:
        """Add one sample (dropping the oldest once full); return the current variance."""
        buf = self._buf
        j = 3 * self._i
        if self._count == self._n:
            ox, oy, oz = buf[j], buf[j + 1], buf[j + 2]
            self._sx -= ox
            self._sy -= oy
            self._sz -= oz
            self._sq -= ox * ox + oy * oy + oz * oz
        else:
            self._count += 1
        buf[j] = x
        buf[j + 1] = y
        buf[j + 2] = z
        self._sx += x
        self._sy += y
        self._sz += z
        self._sq += x * x + y * y + z * z
        self._i += 1
        if self._i == self._n:
            self._i = 0
            self._resum()
        c = self._count
        var = self._sq / c - (self._sx * self._sx + self._sy * self._sy
                              + self._sz * self._sz) / (c * c)
        return var if var > 0.0 else 0.0

    def _resum(self) -> None:
        """Exact sums over the full buffer: bounds the rounding drift of the running sums."""
        buf = self._buf
        sx = sy = sz = sq = 0.0
        for j in range(0, 3 * self._n, 3):
            x, y, z = buf[j], buf[j + 1], buf[j + 2]
            sx += x
            sy += y
            sz += z
            sq += x * x + y * y + z * z
        self._sx, self._sy, self._sz, self._sq = sx, sy, sz, sq


class _ImuEstimator:
    """Input checks, gravity removal and dead-reckoning integration shared by the estimators.

    Subclasses implement ``_step``, which receives the world-frame linear acceleration, the
    forward axis (world frame), the world-vertical rate and dt, and sets ``_vx, _vy, _vz``
    (m/s) for the interval just ended.
    """

    __slots__ = ("_accel_sat", "_distance", "_gap_s", "_gyro_sat", "_hx", "_hy", "_period_s",
                 "_px", "_py", "_pz", "_quat_tol", "_t_prev", "_three_d", "_vx", "_vy", "_vz",
                 "flags")

    def __init__(self, mode: str = "2d", sample_rate_hz: float = SAMPLE_RATE_HZ,
                 gap_periods: float = 3.0, accel_range_mps2: float = DEFAULT_ACCEL_RANGE_MPS2,
                 gyro_range_radps: float = DEFAULT_GYRO_RANGE_RADPS,
                 quat_norm_tol: float = 0.1):
        if mode not in _MODES:
            raise ValueError(f"mode must be one of {_MODES}, got {mode!r}")
        for name, value in (("sample_rate_hz", sample_rate_hz), ("gap_periods", gap_periods),
                            ("accel_range_mps2", accel_range_mps2),
                            ("gyro_range_radps", gyro_range_radps)):
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be finite and positive, got {value!r}")
        if not 0.0 < quat_norm_tol < 1.0:
            raise ValueError(f"quat_norm_tol must be in (0, 1), got {quat_norm_tol!r}")
        if gap_periods < 1.5:
            raise ValueError(f"gap_periods must be at least 1.5, got {gap_periods!r}")
        self._three_d = mode == "3d"
        self._period_s = 1.0 / sample_rate_hz
        self._gap_s = gap_periods * self._period_s
        self._accel_sat = SATURATION_FRACTION * accel_range_mps2
        self._gyro_sat = SATURATION_FRACTION * gyro_range_radps
        self._quat_tol = quat_norm_tol
        self.reset()

    def reset(self, position_m: tuple[float, float, float] | np.ndarray = (0.0, 0.0, 0.0),
              t_s: float | None = None) -> None:
        """Restart at ``position_m`` (m); ``t_s`` is the time of the last sample before the
        start, or None to start integrating from the first sample's time."""
        p = _triple(position_m, 3)
        if p is None or not all(math.isfinite(v) for v in p):
            raise ValueError(f"position_m must be 3 finite numbers, got {position_m!r}")
        if t_s is not None and not math.isfinite(t_s):
            raise ValueError(f"t_s must be finite or None, got {t_s!r}")
        self._px, self._py, self._pz = p
        self._t_prev = None if t_s is None else float(t_s)
        self._vx = self._vy = self._vz = 0.0
        self._hx, self._hy = 1.0, 0.0
        self._distance = 0.0
        self.flags = EstimatorFlags()
        self._reset_state()

    def _reset_state(self) -> None:
        """Subclass state reset."""

    @property
    def position_m(self) -> np.ndarray:
        """Estimated position (x, y, z), m (a new array)."""
        return np.array([self._px, self._py, self._pz])

    @property
    def speed_mps(self) -> float:
        """Speed of the latest sample, m/s."""
        return math.sqrt(self._vx * self._vx + self._vy * self._vy + self._vz * self._vz)

    @property
    def heading_rad(self) -> float:
        """Heading in the plane (the direction the estimator moves along), rad."""
        return math.atan2(self._hy, self._hx)

    @property
    def distance_m(self) -> float:
        """Path length integrated since ``reset``, m."""
        return self._distance

    @property
    def state_bytes(self) -> int:
        """Size of the estimator state as the MCU holds it: 8 bytes per scalar (float64 or a
        counter), plus ring buffers; Python object overhead is not state."""
        total = self.flags.state_bytes
        for cls in type(self).__mro__:
            for name in getattr(cls, "__slots__", ()):
                value = getattr(self, name)
                if isinstance(value, TraceVarianceWindow):
                    total += value.state_bytes
                elif isinstance(value, bool | int | float) or value is None:
                    total += 8
        return total

    def update(self, sample: ImuSample) -> None:
        """Consume one IMU sample (see the module docstring for the bad-input rules)."""
        flags = self.flags
        a = _triple(sample.accel_mps2, 3)
        g = _triple(sample.gyro_radps, 3)
        q = _triple(sample.quat_wxyz, 4)
        if a is None or g is None or q is None:
            flags.malformed += 1
            return
        ax, ay, az = a
        gx, gy, gz = g
        qw, qx, qy, qz = q
        t = sample.t_s
        isf = math.isfinite
        if not (isf(ax) and isf(ay) and isf(az) and isf(gx) and isf(gy) and isf(gz)
                and isf(qw) and isf(qx) and isf(qy) and isf(qz) and isf(t)):
            flags.nonfinite += 1
            return
        sa, sg = self._accel_sat, self._gyro_sat
        if (abs(ax) >= sa or abs(ay) >= sa or abs(az) >= sa
                or abs(gx) >= sg or abs(gy) >= sg or abs(gz) >= sg):
            flags.saturated += 1
            return
        norm = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        if abs(norm - 1.0) > self._quat_tol:
            flags.bad_quaternion += 1
            return
        if abs(norm - 1.0) > 1e-9:
            flags.renormalised += 1
            inv = 1.0 / norm
            qw, qx, qy, qz = qw * inv, qx * inv, qy * inv, qz * inv
        if self._t_prev is None:
            dt = 0.0
        else:
            dt = t - self._t_prev
            if not dt > 0.0:
                flags.non_monotonic += 1
                self._t_prev = t
                return
            if dt > self._gap_s:
                flags.gaps += 1
                dt = self._period_s
        self._t_prev = t
        # Rotation matrix (IMU -> world) entries from the unit quaternion.
        xx, yy, zz = qx * qx, qy * qy, qz * qz
        xy, xz, yz = qx * qy, qx * qz, qy * qz
        wx, wy, wz = qw * qx, qw * qy, qw * qz
        r00, r01, r02 = 1.0 - 2.0 * (yy + zz), 2.0 * (xy - wz), 2.0 * (xz + wy)
        r10, r11, r12 = 2.0 * (xy + wz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - wx)
        r20, r21, r22 = 2.0 * (xz - wy), 2.0 * (yz + wx), 1.0 - 2.0 * (xx + yy)
        lin_x = r00 * ax + r01 * ay + r02 * az
        lin_y = r10 * ax + r11 * ay + r12 * az
        lin_z = r20 * ax + r21 * ay + r22 * az - GRAVITY_MPS2
        yaw_rate = r20 * gx + r21 * gy + r22 * gz  # world-vertical component of the body rate
        # The forward axis is the first column of R.
        self._step(lin_x, lin_y, lin_z, r00, r10, r20, yaw_rate, dt)
        self._px += self._vx * dt
        self._py += self._vy * dt
        self._pz += self._vz * dt
        self._distance += dt * math.sqrt(self._vx * self._vx + self._vy * self._vy
                                         + self._vz * self._vz)
        flags.accepted += 1

    def _step(self, lin_x: float, lin_y: float, lin_z: float, fx: float, fy: float, fz: float,
              yaw_rate: float, dt: float) -> None:
        raise NotImplementedError

    def _heading_from(self, fx: float, fy: float) -> None:
        """Unit heading in the plane from the forward axis; held while the body points
        (nearly) vertically and the heading is undefined."""
        h = math.sqrt(fx * fx + fy * fy)
        if h > 1e-3:
            self._hx, self._hy = fx / h, fy / h


def _check_gain(gain: float) -> float:
    if not (math.isfinite(gain) and gain > 0.0):
        raise ValueError(f"gain must be finite and positive, got {gain!r}")
    return float(gain)


def _window_length(window_s: float, sample_rate_hz: float) -> int:
    if not (math.isfinite(window_s) and window_s > 0.0):
        raise ValueError(f"window_s must be finite and positive, got {window_s!r}")
    return max(2, round(window_s * sample_rate_hz))


class PlainVarianceEstimator(_ImuEstimator):
    """The source's method: v = K * Var(a) along the IMU heading (2D) or forward axis (3D).

    gain: K, m/s per (m/s^2)^2; window_s: variance window, s. Other arguments: see
    ``_ImuEstimator`` (mode "2d"/"3d", sample rate, gap threshold, full scales, quaternion
    norm tolerance).
    """

    __slots__ = ("_window", "gain")

    def __init__(self, gain: float = K_SEED, window_s: float = DEFAULT_WINDOW_S,
                 mode: str = "2d", sample_rate_hz: float = SAMPLE_RATE_HZ, **kwargs: float):
        self.gain = _check_gain(gain)
        self._window = TraceVarianceWindow(_window_length(window_s, sample_rate_hz))
        super().__init__(mode=mode, sample_rate_hz=sample_rate_hz, **kwargs)

    def _reset_state(self) -> None:
        self._window.clear()

    def _step(self, lin_x: float, lin_y: float, lin_z: float, fx: float, fy: float, fz: float,
              yaw_rate: float, dt: float) -> None:
        speed = self.gain * self._window.push(lin_x, lin_y, lin_z)
        self._heading_from(fx, fy)
        if self._three_d:
            self._vx, self._vy, self._vz = speed * fx, speed * fy, speed * fz
        else:
            self._vx, self._vy = speed * self._hx, speed * self._hy


class ImprovedVarianceEstimator(_ImuEstimator):
    """Variance-based speed with rules that reject what is not walking.

    Rules, each with its parameter:
    1. Posture gate (``pitch_gate_rad``, ``gate_hold_s``): the body pitch, smoothed over
       ``pitch_smoothing_s`` (0.2 s: removes the stepping oscillation of a few degrees), is
       compared with a slow baseline (``pitch_baseline_tau_s``, 3 s). More than 8 deg away,
       the insect is rearing or trying to climb an obstacle: its legs shake the body but it
       hardly advances. Speed is zero while gated and for 0.2 s after, and those samples stay
       out of the variance window so the shaking does not inflate the speed once the gate
       opens. The rule catches *transient* posture changes; a lasting one is taken as the
       terrain and the baseline follows it, so walking onto a slope costs a second or two of
       gating, not the whole climb. In the simulator, level walking at 1-12 steps/s, stride
       amplitudes 0.5-2 and turns keep the smoothed pitch within 3.5 deg of the baseline; a
       rearing stall at a 15 mm step and the walk up the 7.9 deg ramp both hold the body
       ~11-15 deg nose-up, so pitch alone cannot tell a long stall from a slope. The pitch
       *rate* is not used: in the simulator the stepping itself produces smoothed pitch rates
       of 25-70 deg/s, as large as a slow rearing.
    2. Noise floor (``noise_variance_mps2_sq``, ``stop_factor``): the accelerometer's own
       noise adds its variance (3 sd^2 for the part's density and DLPF bandwidth) to every
       window. It is subtracted, and a window variance below ``stop_factor`` times it means
       the insect stands still: speed zero, so stops add no distance.
    3. Power law (``variance_exponent``): v = K * Var_walk^p, default p = 0.5, i.e. speed in
       proportion to the RMS dynamic body acceleration. Walking animals' dynamic body
       acceleration (ODBA/VeDBA, an RMS measure) grows linearly with speed (Bidder et al.,
       "The need for speed", Zoology 2015), so its square, the variance, grows quadratically.
       In the simulator's tripod gait, steady runs at 1-12 steps/s and stride amplitudes
       0.5-2 (1.1-17 cm/s) keep v / sqrt(Var) within about +-25 %, where v / Var changes
       tenfold: once calibrated on a slow free walk, the linear law over-reads fast
       stimulated runs several times over. K is then in m/s per (m/s^2). p = 1 gives back
       the SPEC law.
    4. Yaw-rate consistency (``turn_rate_limit_radps``): a turn on the spot shakes the body
       like walking but hardly translates. The speed is scaled by 1 - (r / r_max)^2 (floored
       at 0), r the gyro's world-vertical rate smoothed over 0.25 s, r_max = 165 deg/s: in the
       simulator an on-the-spot turn (one side stepping backwards) runs at ~140 deg/s, its
       thorax circling a pivot a couple of cm away. None disables the rule.
    5. Mounting and posture offsets (``pitch_offset_rad``, ``yaw_offset_rad``, from the
       calibration run): the body walks nose-up by a few degrees and the backpack may sit
       askew, so the forward axis is not the walking direction. In 3D the walking direction
       is the forward axis with the level-ground pitch offset removed (otherwise every metre
       walked on the flat adds sin(offset) metres of z); the yaw offset rotates the heading.
    """

    __slots__ = ("_alpha_base", "_alpha_pitch", "_alpha_yrate", "_cos_yaw",
                 "_have_base", "_hold_left", "_hold_n", "_pitch_base", "_pitch_gate", "_pitch_lp",
                 "_pitch_offset", "_sin_yaw", "_stop_var", "_turn_limit", "_window", "_yrate",
                 "exponent", "gain", "noise_variance")

    def __init__(self, gain: float = K_SEED, window_s: float = DEFAULT_WINDOW_S,
                 mode: str = "2d", sample_rate_hz: float = SAMPLE_RATE_HZ,
                 variance_exponent: float = 0.5,
                 noise_variance_mps2_sq: float = DEFAULT_NOISE_VARIANCE_MPS2_SQ,
                 stop_factor: float = 4.0,
                 pitch_gate_rad: float = math.radians(8.0),
                 gate_hold_s: float = 0.2,
                 pitch_smoothing_s: float = 0.2,
                 pitch_baseline_tau_s: float = 3.0,
                 turn_rate_limit_radps: float | None = math.radians(165.0),
                 pitch_offset_rad: float = 0.0,
                 yaw_offset_rad: float = 0.0,
                 **kwargs: float):
        self.gain = _check_gain(gain)
        if not (math.isfinite(variance_exponent) and 0.0 < variance_exponent <= 2.0):
            raise ValueError(f"variance_exponent must be in (0, 2], got {variance_exponent!r}")
        for name, value in (("noise_variance_mps2_sq", noise_variance_mps2_sq),
                            ("stop_factor", stop_factor), ("gate_hold_s", gate_hold_s)):
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {value!r}")
        for name, value in (("pitch_gate_rad", pitch_gate_rad),
                            ("pitch_smoothing_s", pitch_smoothing_s),
                            ("pitch_baseline_tau_s", pitch_baseline_tau_s)):
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be finite and positive, got {value!r}")
        if turn_rate_limit_radps is not None and not (
                math.isfinite(turn_rate_limit_radps) and turn_rate_limit_radps > 0.0):
            raise ValueError(f"turn_rate_limit_radps must be positive or None, "
                             f"got {turn_rate_limit_radps!r}")
        for name, value in (("pitch_offset_rad", pitch_offset_rad),
                            ("yaw_offset_rad", yaw_offset_rad)):
            if not (math.isfinite(value) and abs(value) < 0.5 * math.pi):
                raise ValueError(f"{name} must be finite and within +-pi/2, got {value!r}")
        self.exponent = float(variance_exponent)
        self.noise_variance = float(noise_variance_mps2_sq)
        self._stop_var = stop_factor * self.noise_variance
        self._pitch_gate = float(pitch_gate_rad)
        period = 1.0 / sample_rate_hz
        self._hold_n = round(gate_hold_s * sample_rate_hz)
        self._alpha_pitch = 1.0 - math.exp(-period / pitch_smoothing_s)
        self._alpha_base = 1.0 - math.exp(-period / pitch_baseline_tau_s)
        self._alpha_yrate = 1.0 - math.exp(-period / 0.25)
        self._turn_limit = turn_rate_limit_radps
        self._pitch_offset = float(pitch_offset_rad)
        self._cos_yaw, self._sin_yaw = math.cos(yaw_offset_rad), math.sin(yaw_offset_rad)
        self._window = TraceVarianceWindow(_window_length(window_s, sample_rate_hz))
        super().__init__(mode=mode, sample_rate_hz=sample_rate_hz, **kwargs)

    def _reset_state(self) -> None:
        self._window.clear()
        self._pitch_lp = 0.0
        self._pitch_base = 0.0
        self._have_base = False
        self._yrate = 0.0
        self._hold_left = 0

    def _step(self, lin_x: float, lin_y: float, lin_z: float, fx: float, fy: float, fz: float,
              yaw_rate: float, dt: float) -> None:
        pitch = math.asin(fz if -1.0 <= fz <= 1.0 else math.copysign(1.0, fz))
        if not self._have_base:
            self._pitch_lp = self._pitch_base = pitch
            self._have_base = True
        else:
            self._pitch_lp += (pitch - self._pitch_lp) * self._alpha_pitch
            self._pitch_base += (pitch - self._pitch_base) * self._alpha_base
        self._yrate += (yaw_rate - self._yrate) * self._alpha_yrate
        if abs(self._pitch_lp - self._pitch_base) > self._pitch_gate:
            self._hold_left = self._hold_n + 1
        if self._hold_left > 0:
            self._hold_left -= 1
            self.flags.posture_gated += 1
            speed = 0.0
        else:
            var = self._window.push(lin_x, lin_y, lin_z)
            if var < self._stop_var or var <= self.noise_variance:
                self.flags.stopped += 1
                speed = 0.0
            else:
                speed = self.gain * (var - self.noise_variance) ** self.exponent
                if self._turn_limit is not None:
                    r = self._yrate / self._turn_limit
                    speed *= max(0.0, 1.0 - r * r)
        self._heading_from(fx, fy)
        hx = self._hx * self._cos_yaw - self._hy * self._sin_yaw
        hy = self._hx * self._sin_yaw + self._hy * self._cos_yaw
        if self._three_d:
            walk_pitch = pitch - self._pitch_offset
            c = math.cos(walk_pitch)
            self._vx, self._vy = speed * c * hx, speed * c * hy
            self._vz = speed * math.sin(walk_pitch)
        else:
            self._vx, self._vy = speed * hx, speed * hy

    @property
    def heading_rad(self) -> float:
        """Heading of the walking direction (the IMU heading plus the yaw offset), rad."""
        return math.atan2(self._hx * self._sin_yaw + self._hy * self._cos_yaw,
                          self._hx * self._cos_yaw - self._hy * self._sin_yaw)


class DoubleIntegrationEstimator(_ImuEstimator):
    """Baseline: integrate the world-frame linear acceleration twice (velocity, then position).

    Any accelerometer bias or tilt error (a 1 mrad tilt leaks ~1 cm/s^2 of gravity) grows as
    t^2 in the position: this is what the variance method avoids. In "2d" the vertical is not
    integrated.
    """

    __slots__ = ()

    def _step(self, lin_x: float, lin_y: float, lin_z: float, fx: float, fy: float, fz: float,
              yaw_rate: float, dt: float) -> None:
        self._heading_from(fx, fy)
        self._vx += lin_x * dt
        self._vy += lin_y * dt
        if self._three_d:
            self._vz += lin_z * dt
