"""Gait study: does body vibration grow with walking speed, at the stepping frequency?

The insect walks straight at constant CPG input for each stepping frequency. From the IMU
site's true linear acceleration (world frame, gravity's constant +9.81 m/s^2 on z included and
removed by the variance and the mean-removed spectrum; low-passed at 40 Hz and taken
at the IMU's 100 Hz, as an ideal IMU would deliver it) we measure its variance and dominant
frequency, and from the thorax trajectory the mean speed.

Two frequency measures are reported. ``dominant_frequency_hz`` is the rate at which the body
acceleration repeats: the fundamental, from the autocorrelation of the vertical acceleration
(vertical forces dominate in cockroach walking, Full & Tu 1990; the lateral sway repeats per
stride, every second step). ``psd_peak_frequency_hz`` is the largest peak of the Welch spectrum
summed over axes; with impulsive foot contacts it may sit on a harmonic of the step frequency,
and ``psd_peak_harmonic`` says which. ``power_share_below_10hz`` is the share of that
spectrum's power below 10 Hz (SPEC section 2: most of it, for a real insect).
``vertical_peak_to_peak_mps2`` is Full & Tu's accelerometer-backpack measure (SPEC section 10:
~11.5 m/s^2 at 37 cm/s and 24.5 steps/s on a rigid floor). ``transitions``: from natural
walking into a stimulated run, a stimulated turn and a stop, the largest 1 s window variance
around the change against walking before and the new gait's steady state (an onset that
shakes the body more than either is a transient). ``body_mode``: the frequency and damping
ratio of the standing body's vertical bounce on its legs (a kick test), the mode that each
tripod hand-over excites.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from scipy import optimize, stats

from cyborgsim.analysis.signals import (
    dominant_frequency_hz,
    power_share_below,
    power_spectrum,
    repetition_frequency_hz,
    to_imu_rate,
)
from cyborgsim.body.cpg import CpgInput
from cyborgsim.body.locomotion import MotorControl, MotorGoal
from cyborgsim.runs.interrupts import signals_deferred
from cyborgsim.runs.outputs import report_progress, write_json
from cyborgsim.studies.record import Study
from cyborgsim.worlds.arenas import InsectArena
from cyborgsim.worlds.physics import InsectPlacement, PhysicsWorld

DEFAULT_FREQUENCIES_HZ = (3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0)


@dataclasses.dataclass(frozen=True)
class GaitRun:
    step_frequency_hz: float
    mean_speed_mps: float
    accel_variance_m2ps4: float  # sum over the three axes of Var(a), (m/s^2)^2
    dominant_frequency_hz: float  # repetition (fundamental) frequency of the vertical accel
    psd_peak_frequency_hz: float  # largest peak of the PSD summed over axes
    axis_psd_peak_frequency_hz: tuple[float, float, float]
    straightness: float  # net displacement / path length
    vertical_peak_to_peak_mps2: float  # mean over steps of max - min vertical acceleration
    freqs_hz: np.ndarray
    psd: np.ndarray


def walk_at(step_frequency_hz: float, duration_s: float = 20.0, settle_s: float = 2.0,
            amplitude: float = 1.0) -> GaitRun:
    """Walk straight for duration_s at one stepping frequency and measure the body."""
    world = PhysicsWorld(InsectArena(size_m=(6.0, 2.0)),
                         [InsectPlacement(x_m=-2.8, y_m=0.0, yaw_deg=0.0)])
    cmd = CpgInput(step_frequency_hz, amplitude, amplitude)
    n_settle = round(settle_s / world.control_timestep_s)
    n_total = round(duration_s / world.control_timestep_s)
    linacc, positions = [], []
    for k in range(n_total):
        world.step([cmd])
        if k >= n_settle:
            linacc.append(world.linacc_block[0].copy())
            positions.append(world.position_m(0))
    physics_rate_hz = 1.0 / world.physics_timestep_s
    acc = to_imu_rate(np.concatenate(linacc), physics_rate_hz)
    pos = np.array(positions)[:, :2]
    elapsed_s = (len(pos) - 1) * world.control_timestep_s
    net = float(np.linalg.norm(pos[-1] - pos[0]))
    stride_points = np.vstack([pos[::10], pos[-1:]])
    path = float(np.sum(np.linalg.norm(np.diff(stride_points, axis=0), axis=1)))
    freqs, psd = power_spectrum(acc, 100.0)
    per_step = max(1, round(100.0 / step_frequency_hz))
    steps = acc[:len(acc) // per_step * per_step, 2].reshape(-1, per_step)
    axis_peaks = tuple(dominant_frequency_hz(*power_spectrum(acc[:, i], 100.0))
                       for i in range(3))
    return GaitRun(step_frequency_hz, net / elapsed_s, float(acc.var(axis=0).sum()),
                   repetition_frequency_hz(acc[:, 2], 100.0),
                   dominant_frequency_hz(freqs, psd), axis_peaks,
                   net / path if path > 0 else 0.0,
                   float(np.mean(steps.max(axis=1) - steps.min(axis=1))), freqs, psd)


NATURAL_GOAL = MotorGoal(0.02, 0.0)  # the population's natural walking (SPEC section 6)
# From natural walking to each goal (SPEC section 6 population means): a run (both cerci), a
# turn (one cercus, at the natural speed, as cyborgsim.body.stimulation makes it) and a stop.
TRANSITIONS = {"run_8.4cmps": MotorGoal(0.084, 0.0),
               "turn_86.5dps": MotorGoal(0.02, float(np.radians(86.5))),
               "stop": MotorGoal(0.0, 0.0)}
TRANSITION_BEFORE_S = 4.0
TRANSITION_AFTER_S = 4.0


def transition(goal: MotorGoal) -> dict:
    """Natural walking, then the goal (through the motor control, as the brain drives it):
    1 s window variances ((m/s^2)^2) before, around and after the change, and the peak
    |a| (m/s^2, about the natural walk's mean) after the change and while walking before."""
    world = PhysicsWorld(InsectArena(size_m=(4.0, 4.0)),
                         [InsectPlacement(x_m=-1.0, y_m=0.0, yaw_deg=0.0)])
    motor = MotorControl()
    linacc = []
    for g, seconds in ((NATURAL_GOAL, TRANSITION_BEFORE_S), (goal, TRANSITION_AFTER_S)):
        for _ in range(round(seconds / world.control_timestep_s)):
            world.step([motor.command(g)])
            linacc.append(world.linacc_block[0].copy())
    acc = to_imu_rate(np.concatenate(linacc), 1.0 / world.physics_timestep_s)
    change = round(TRANSITION_BEFORE_S * 100)

    def window_var(start: int) -> float:
        return float(acc[start:start + 100].var(axis=0).sum())
    around = [window_var(k) for k in range(change - 50, change + 151, 10)]
    norm = np.linalg.norm(acc - acc[:change].mean(axis=0), axis=1)  # gravity's +9.81 removed
    return {"natural_window_var": float(np.mean([window_var(k) for k in (200, 300)])),
            "max_window_var_around_change": max(around),
            "steady_window_var": float(np.mean([window_var(k) for k in
                                                (change + 200, change + 300)])),
            "peak_abs_accel_after_change_mps2": float(norm[change:change + 150].max()),
            "peak_abs_accel_natural_mps2": float(norm[100:change].max())}


KICK_MPS = 0.02  # upward velocity given to the standing body for the bounce test


def body_mode() -> dict:
    """The standing body's vertical bounce on its six legs: kick it upwards by KICK_MPS and fit
    a damped oscillation a(t) = A exp(-zeta w t) cos(w sqrt(1 - zeta^2) t + phi) + c to its
    vertical acceleration over 0.3 s (1 kHz). The mode a tripod hand-over excites."""
    world = PhysicsWorld(InsectArena(size_m=(1.0, 1.0)), [InsectPlacement()])
    stand = CpgInput(0.0)
    for _ in range(300):  # settle
        world.step([stand])
    world.data.qvel[world.handles[0].qvel_adr + 2] += KICK_MPS
    blocks = []
    for _ in range(30):
        world.step([stand])
        blocks.append(world.linacc_block[0][:, 2].copy())
    a = np.concatenate(blocks)
    a -= a[-50:].mean()  # gravity's +9.81 and any settling offset
    t = np.arange(len(a)) * world.physics_timestep_s

    def damped(t: np.ndarray, amp: float, zeta: float, f: float, phi: float) -> np.ndarray:
        w = 2 * np.pi * f
        return amp * np.exp(-zeta * w * t) * np.cos(w * np.sqrt(max(1 - zeta ** 2, 1e-9)) * t
                                                    + phi)
    best = None
    for f0 in (5.0, 10.0, 20.0, 40.0):
        for zeta0 in (0.2, 0.5, 0.8):
            try:
                p, _ = optimize.curve_fit(damped, t, a, p0=(a[0], zeta0, f0, 0.0),
                                          bounds=([-np.inf, 0.0, 0.5, -np.pi],
                                                  [np.inf, 0.999, 200.0, np.pi]))
            except RuntimeError:
                continue
            residual = float(np.sum((damped(t, *p) - a) ** 2))
            if best is None or residual < best[0]:
                best = (residual, p)
    if best is None:
        return {"frequency_hz": None, "damping_ratio": None}
    residual, p = best
    return {"frequency_hz": float(p[2]), "damping_ratio": float(p[1]),
            "fit_r2": 1.0 - residual / float(np.sum(a ** 2)), "kick_mps": KICK_MPS}


def run_gait_study(out_dir: Path, frequencies_hz: tuple[float, ...] = DEFAULT_FREQUENCIES_HZ,
                   duration_s: float = 20.0) -> dict:
    """Walk at each frequency; write summary.json and gait.png. Ctrl-C or SIGTERM stops it:
    the finished frequencies are kept and the summary says ``"interrupted": true``."""
    runs: list[GaitRun] = []
    transitions: dict[str, dict] = {}
    interrupted = False
    try:
        for f in frequencies_hz:
            runs.append(walk_at(f, duration_s))
            report_progress("gait", len(runs), len(frequencies_hz), "walks")
        for name, goal in TRANSITIONS.items():
            transitions[name] = transition(goal)
            report_progress("gait", len(transitions), len(TRANSITIONS), "transitions")
        mode = body_mode()
    except KeyboardInterrupt:
        interrupted = True
        mode = None
    with signals_deferred():
        return _write(out_dir, runs, transitions, mode, duration_s, interrupted)


def _write(out_dir: Path, runs: list[GaitRun], transitions: dict[str, dict],
           mode: dict | None, duration_s: float, interrupted: bool) -> dict:
    speeds = np.array([r.mean_speed_mps for r in runs])
    variances = np.array([r.accel_variance_m2ps4 for r in runs])
    peak_errors = [abs(r.dominant_frequency_hz - r.step_frequency_hz) for r in runs]
    enough = len(runs) >= 2  # a rank correlation needs two frequencies
    summary = {
        "interrupted": interrupted,
        "frequencies_done": len(runs),
        "protocol": {
            "duration_s": duration_s, "settle_s": 2.0,
            "signal": "IMU-site linear acceleration, world frame (MuJoCo framelinacc: +9.81 "
                      "on z at rest); "
                      "4th-order Butterworth 40 Hz zero-phase low-pass, 100 Hz",
            "variance": "sum over x, y, z of the per-axis variance, (m/s^2)^2",
            "dominant_frequency": "repetition frequency of the vertical acceleration: "
                                  "1 / lag of the highest autocorrelation peak in 1-15 Hz",
            "psd_peak_frequency": "largest peak of the Welch PSD (5 s segments) summed "
                                  "over axes, above 0.5 Hz",
            "power_share_below_10hz": "share of that PSD's power (trapezoidal integral) "
                                      "below 10 Hz",
            "vertical_peak_to_peak": "mean over consecutive step periods of max - min of "
                                     "the vertical acceleration (Full & Tu 1990's measure)",
            "transitions": f"{TRANSITION_BEFORE_S:g} s natural walking at 2 cm/s, then "
                           f"{TRANSITION_AFTER_S:g} s of the goal via the motor control; 1 s "
                           "window variances every 0.1 s from 0.5 s before to 1.5 s after the "
                           "change, steady = windows 2-4 s after it",
        },
        "per_frequency": [{
            "step_frequency_hz": r.step_frequency_hz,
            "mean_speed_mps": r.mean_speed_mps,
            "accel_variance_m2ps4": r.accel_variance_m2ps4,
            "dominant_frequency_hz": r.dominant_frequency_hz,
            "psd_peak_frequency_hz": r.psd_peak_frequency_hz,
            "psd_peak_harmonic": r.psd_peak_frequency_hz / r.step_frequency_hz,
            "power_share_below_10hz": power_share_below(r.freqs_hz, r.psd, 10.0),
            "axis_psd_peak_frequency_hz": {"x": r.axis_psd_peak_frequency_hz[0],
                                           "y": r.axis_psd_peak_frequency_hz[1],
                                           "z": r.axis_psd_peak_frequency_hz[2]},
            "straightness": r.straightness,
            "vertical_peak_to_peak_mps2": r.vertical_peak_to_peak_mps2,
        } for r in runs],
        "transitions": transitions,
        "body_mode": mode,
        "spearman_var_speed": float(stats.spearmanr(variances, speeds).statistic)
        if enough else None,
        "max_peak_error_hz": float(max(peak_errors)) if runs else None,
        "max_psd_peak_error_hz": float(max(abs(r.psd_peak_frequency_hz - r.step_frequency_hz)
                                           for r in runs)) if runs else None,
        "speed_range_mps": [float(speeds.min()), float(speeds.max())] if runs else None,
        "min_power_share_below_10hz": min(power_share_below(r.freqs_hz, r.psd, 10.0)
                                          for r in runs) if runs else None,
    }
    write_json(out_dir / "summary.json", summary)
    if runs:
        _plot(out_dir, runs)
    return summary


def _plot(out_dir: Path, runs: list[GaitRun]) -> None:
    fig, (ax_var, ax_psd) = plt.subplots(1, 2, figsize=(11, 4.2))
    speeds_cm = [100 * r.mean_speed_mps for r in runs]
    ax_var.plot(speeds_cm, [r.accel_variance_m2ps4 for r in runs], "o-")
    for r, v in zip(runs, speeds_cm, strict=True):
        ax_var.annotate(f"{r.step_frequency_hz:g} Hz", (v, r.accel_variance_m2ps4),
                        textcoords="offset points", xytext=(4, -10), fontsize=8)
    ax_var.set_xlabel("mean speed (cm/s)")
    ax_var.set_ylabel("Var(a), sum of axes ((m/s²)²)")
    ax_var.set_title("Body vibration vs walking speed")
    # Spectra as a map (one row per step frequency): a deterministic gait gives line spectra,
    # which overlap unreadably as curves. Dotted: 1x, 2x, 3x the step frequency.
    steps = np.array([r.step_frequency_hz for r in runs])
    band = runs[0].freqs_hz <= 30.0
    image = np.log10(np.array([r.psd[band] for r in runs]) + 1e-12)
    half = (steps[1] - steps[0]) / 2 if len(steps) > 1 else 0.5
    mesh = ax_psd.imshow(image, aspect="auto", origin="lower", cmap="magma",
                         vmin=image.max() - 5, vmax=image.max(),
                         extent=(0.0, float(runs[0].freqs_hz[band][-1]),
                                 steps[0] - half, steps[-1] + half))
    for k in (1, 2, 3):
        ax_psd.plot(k * steps, steps, ":", color="cyan" if k == 1 else "0.7", lw=1.2)
    ax_psd.plot([r.dominant_frequency_hz for r in runs], steps, "c^", ms=5,
                label="repetition frequency")
    ax_psd.set_xlim(0, 30)
    ax_psd.set_xlabel("frequency (Hz)")
    ax_psd.set_ylabel("step frequency (Hz)")
    ax_psd.set_title("Acceleration PSD (log10); dotted: 1x, 2x, 3x step freq.")
    ax_psd.legend(fontsize=7, loc="lower right")
    fig.colorbar(mesh, ax=ax_psd, label="log10 PSD ((m/s²)²/Hz)")
    fig.tight_layout()
    fig.savefig(out_dir / "gait.png", dpi=120)
    plt.close(fig)


STUDY = Study("gait", "walks at 3-9 steps/s: speed, body-vibration variance and its frequency "
              "(deterministic: no seed)", (), lambda out, o, runner: run_gait_study(out))
