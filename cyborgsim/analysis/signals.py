"""Signal analysis shared by the studies: IMU-rate resampling, spectra, gravity removal."""

from __future__ import annotations

import numpy as np
from scipy import signal


def to_imu_rate(x: np.ndarray, physics_rate_hz: float, imu_rate_hz: float = 100.0,
                cutoff_hz: float = 40.0) -> np.ndarray:
    """Zero-phase 4th-order Butterworth low-pass, then decimate to the IMU rate (axis 0)."""
    sos = signal.butter(4, cutoff_hz, fs=physics_rate_hz, output="sos")
    factor = round(physics_rate_hz / imu_rate_hz)
    return signal.sosfiltfilt(sos, x, axis=0)[::factor]


def power_spectrum(x: np.ndarray, rate_hz: float, segment_s: float = 5.0
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Welch PSD summed over the columns of x (mean removed): (frequencies Hz, PSD)."""
    x = np.atleast_2d(x.T).T
    nperseg = min(len(x), round(segment_s * rate_hz))
    freqs, psd = signal.welch(x - x.mean(axis=0), fs=rate_hz, nperseg=nperseg, axis=0,
                              detrend="constant")
    return freqs, psd.sum(axis=1) if psd.ndim == 2 else psd


def power_share_below(freqs: np.ndarray, psd: np.ndarray, cutoff_hz: float) -> float:
    """Share (0-1) of a PSD's power at frequencies below cutoff_hz (SPEC section 2: most of
    the walking body's acceleration energy lies below 10 Hz)."""
    total = float(np.trapezoid(psd, freqs))
    below = freqs < cutoff_hz
    return float(np.trapezoid(psd[below], freqs[below])) / total if total > 0 else float("nan")


def dominant_frequency_hz(freqs: np.ndarray, psd: np.ndarray, min_hz: float = 0.5) -> float:
    """Frequency of the largest spectral peak above min_hz, refined by a parabola (Hz)."""
    band = np.flatnonzero(freqs >= min_hz)
    k = band[np.argmax(psd[band])]
    if 0 < k < len(psd) - 1:
        a, b, c = np.log(psd[k - 1:k + 2] + 1e-300)
        denom = a - 2 * b + c
        shift = 0.5 * (a - c) / denom if denom != 0 else 0.0
        return float(freqs[k] + np.clip(shift, -0.5, 0.5) * (freqs[1] - freqs[0]))
    return float(freqs[k])


def repetition_frequency_hz(x: np.ndarray, rate_hz: float, min_hz: float = 1.0,
                            max_hz: float = 15.0) -> float:
    """Frequency at which a signal repeats: 1 / lag of its first strong autocorrelation peak.

    A periodic signal's autocorrelation peaks at every multiple of its period with nearly the
    same height, so the period is the shortest lag whose peak reaches ``0.8`` of the highest
    one (as pitch detectors do), searched in [1/max_hz, 1/min_hz] and refined by a parabola.
    For a signal whose energy sits in harmonics this is its fundamental, where the largest
    PSD peak may be a harmonic.
    """
    x = np.asarray(x, dtype=float) - np.mean(x)
    n = len(x)
    spectrum = np.fft.rfft(x, 2 * n)
    acf = np.fft.irfft(spectrum * np.conj(spectrum))[:n]
    acf /= acf[0] if acf[0] > 0 else 1.0
    lo, hi = int(rate_hz / max_hz), min(n - 2, int(np.ceil(rate_hz / min_hz)))
    inner = acf[lo:hi + 1]
    peaks = np.flatnonzero((inner[1:-1] > inner[:-2]) & (inner[1:-1] >= inner[2:])) + lo + 1
    if len(peaks) == 0:
        return float("nan")
    k = peaks[np.flatnonzero(acf[peaks] >= 0.8 * acf[peaks].max())[0]]
    a, b, c = acf[k - 1:k + 2]
    denom = a - 2 * b + c
    shift = 0.5 * (a - c) / denom if denom != 0 else 0.0
    return float(rate_hz / (k + shift))
