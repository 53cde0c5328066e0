"""Band radiance of a grey body in the thermopile's 8-14 um window (Planck's law).

Radiance is in W m^-2 sr^-1 (integrated over the band), temperatures in degrees Celsius.
The forward map integrates Planck's law numerically; the inverse map interpolates a
monotonic lookup table built with the same quadrature, so the two round-trip exactly up to
the table's interpolation error (well under 1 mK).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

# CODATA 2018 exact values.
PLANCK_J_S = 6.62607015e-34
LIGHT_SPEED_MPS = 299_792_458.0
BOLTZMANN_J_PER_K = 1.380649e-23
ABSOLUTE_ZERO_C = -273.15

# Heimann HTPA32x32d: thermopile pixels behind a silicon lens with an 8-14 um long-wave filter.
BAND_LOW_M = 8.0e-6
BAND_HIGH_M = 14.0e-6

# Lookup-table range for the inverse map. The sensor reports -20 to 1000 C, so the table
# covers that with margin; radiances outside the table clamp to its end temperatures.
_LUT_LOW_C = -100.0
_LUT_HIGH_C = 1200.0
_LUT_STEP_K = 0.1
_N_WAVELENGTHS = 401  # odd: composite Simpson rule; relative error < 1e-9 over the band


def _planck_spectral_radiance(wavelength_m: NDArray, temperature_k: NDArray) -> NDArray:
    """Spectral radiance B(lambda, T) in W m^-2 sr^-1 m^-1; broadcasts its arguments."""
    c1 = 2.0 * PLANCK_J_S * LIGHT_SPEED_MPS**2
    c2 = PLANCK_J_S * LIGHT_SPEED_MPS / BOLTZMANN_J_PER_K
    with np.errstate(over="ignore"):
        return c1 / wavelength_m**5 / np.expm1(c2 / (wavelength_m * temperature_k))


@lru_cache(maxsize=4)
def _quadrature(low_m: float, high_m: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Wavelength nodes (m) and composite Simpson weights over [low_m, high_m]."""
    lam = np.linspace(low_m, high_m, _N_WAVELENGTHS)
    weights = np.ones(_N_WAVELENGTHS)
    weights[1:-1:2] = 4.0
    weights[2:-1:2] = 2.0
    weights *= (high_m - low_m) / (_N_WAVELENGTHS - 1) / 3.0
    return lam, weights


def band_radiance(
    temperature_c: ArrayLike, low_m: float = BAND_LOW_M, high_m: float = BAND_HIGH_M
) -> NDArray[np.float64]:
    """Black-body radiance in W m^-2 sr^-1 integrated over [low_m, high_m] (metres).

    Composite Simpson quadrature over wavelength. Temperatures at or below absolute zero
    radiate nothing.
    """
    t_k = np.asarray(temperature_c, dtype=np.float64) - ABSOLUTE_ZERO_C
    flat = np.atleast_1d(t_k).ravel()
    lam, weights = _quadrature(low_m, high_m)
    out = np.zeros_like(flat)
    hot = flat > 0.0
    out[hot] = _planck_spectral_radiance(lam[None, :], flat[hot, None]) @ weights
    return out.reshape(t_k.shape)


def band_spectrum(
    temperature_c: float, low_m: float = BAND_LOW_M, high_m: float = BAND_HIGH_M
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Wavelength nodes (m) and weights (W m^-2 sr^-1) of a black body's band radiance:
    ``sum(f(lam) * w)`` is the integral of f(lambda) B(lambda, T) over [low_m, high_m], the
    same quadrature as :func:`band_radiance` (so ``w.sum()`` is the band radiance)."""
    lam, weights = _quadrature(low_m, high_m)
    t_k = float(temperature_c) - ABSOLUTE_ZERO_C
    if t_k <= 0.0:
        raise ValueError(f"temperature {temperature_c} C is at or below absolute zero")
    return lam, weights * _planck_spectral_radiance(lam, np.float64(t_k))


@lru_cache(maxsize=4)
def _lut(low_m: float, high_m: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    temps_c = np.arange(_LUT_LOW_C, _LUT_HIGH_C + 0.5 * _LUT_STEP_K, _LUT_STEP_K)
    radiance = band_radiance(temps_c, low_m, high_m)
    temps_c.setflags(write=False)
    radiance.setflags(write=False)
    return temps_c, radiance


def build_inverse_table(low_m: float = BAND_LOW_M, high_m: float = BAND_HIGH_M) -> None:
    """Build the inverse map's lookup table now (once per process and band: about 0.25 s of
    Planck quadrature), so that a camera made before a run does not pay it in its first frame."""
    _lut(low_m, high_m)


def temperature_from_radiance(
    radiance: ArrayLike, low_m: float = BAND_LOW_M, high_m: float = BAND_HIGH_M
) -> NDArray[np.float64]:
    """Inverse of :func:`band_radiance`: black-body temperature (C) of a band radiance.

    Linear interpolation in the lookup table; values beyond the table (-100 to 1200 C)
    clamp to its ends.
    """
    temps_c, table = _lut(low_m, high_m)
    return np.interp(np.asarray(radiance, dtype=np.float64), table, temps_c)


def radiance_slope(
    temperature_c: float, low_m: float = BAND_LOW_M, high_m: float = BAND_HIGH_M
) -> float:
    """dL/dT in W m^-2 sr^-1 K^-1 at ``temperature_c`` (central difference, 10 mK)."""
    step = 0.01
    hi, lo = band_radiance([temperature_c + step, temperature_c - step], low_m, high_m)
    return float((hi - lo) / (2.0 * step))


def apparent_radiance(
    temperature_c: ArrayLike, emissivity: ArrayLike, reflected_c: float
) -> NDArray[np.float64]:
    """Radiance leaving an opaque grey surface: eps * L(T) + (1 - eps) * L(T_reflected).

    Opaque means transmittance 0, so reflectance is 1 - eps (Kirchhoff); the surroundings
    reflected in the surface are taken as a black body at ``reflected_c``.
    """
    eps = np.asarray(emissivity, dtype=np.float64)
    return eps * band_radiance(temperature_c) + (1.0 - eps) * band_radiance(reflected_c)
