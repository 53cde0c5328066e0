"""Band radiance (Planck, 8-14 um), its inverse, and grey-body surfaces."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate

from cyborgsim.worlds.thermal.radiometry import (
    ABSOLUTE_ZERO_C,
    BAND_HIGH_M,
    BAND_LOW_M,
    BOLTZMANN_J_PER_K,
    LIGHT_SPEED_MPS,
    PLANCK_J_S,
    apparent_radiance,
    band_radiance,
    radiance_slope,
    temperature_from_radiance,
)


def _planck_quad(temperature_c: float) -> float:
    t_k = temperature_c - ABSOLUTE_ZERO_C
    c1 = 2 * PLANCK_J_S * LIGHT_SPEED_MPS**2
    c2 = PLANCK_J_S * LIGHT_SPEED_MPS / BOLTZMANN_J_PER_K
    value, _ = integrate.quad(lambda lam: c1 / lam**5 / np.expm1(c2 / (lam * t_k)),
                              BAND_LOW_M, BAND_HIGH_M, epsabs=0, epsrel=1e-12)
    return value


@pytest.mark.parametrize("temperature_c", [-20.0, 0.0, 25.0, 34.0, 100.0, 500.0, 1000.0])
def test_band_radiance_matches_adaptive_quadrature(temperature_c: float) -> None:
    assert band_radiance(temperature_c) == pytest.approx(_planck_quad(temperature_c), rel=1e-7)


def test_band_radiance_known_value_and_units() -> None:
    # About 53.4 W m^-2 sr^-1 at 25 C in 8-14 um: roughly a third of sigma T^4 / pi.
    total = 5.670374419e-8 * (25.0 - ABSOLUTE_ZERO_C) ** 4 / np.pi
    assert 0.3 < band_radiance(25.0) / total < 0.4
    assert band_radiance(ABSOLUTE_ZERO_C) == 0.0


def test_radiance_is_strictly_increasing() -> None:
    temps = np.linspace(-20.0, 1000.0, 2000)
    assert np.all(np.diff(band_radiance(temps)) > 0)
    assert radiance_slope(25.0) > 0


@settings(max_examples=200, deadline=None)
@given(st.floats(min_value=-20.0, max_value=1000.0))
def test_inverse_round_trips_within_a_millikelvin(temperature_c: float) -> None:
    assert temperature_from_radiance(band_radiance(temperature_c)) == pytest.approx(
        temperature_c, abs=1e-3
    )


def test_grey_body_blends_emission_and_reflected_ambient() -> None:
    hot, ambient = 40.0, 25.0
    assert apparent_radiance(hot, 1.0, ambient) == pytest.approx(band_radiance(hot))
    # A surface at the temperature of its surroundings reads that temperature whatever eps.
    for eps in (0.1, 0.5, 0.95):
        assert apparent_radiance(ambient, eps, ambient) == pytest.approx(band_radiance(ambient))
    # Lower emissivity reads colder than the true temperature of a hot surface.
    shiny = temperature_from_radiance(apparent_radiance(hot, 0.3, ambient))
    assert ambient < shiny < hot - 5.0
