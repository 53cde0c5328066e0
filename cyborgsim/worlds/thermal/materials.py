"""Long-wave (8-14 um) emissivities by material and the scenario checks on thermal values.

Values are grey-body emissivities in the thermopile's band. Sources:
[S73] J. Steketee, "Spectral emissivity of skin and pericardium", Phys. Med. Biol. 18 (1973)
      686-694: human skin 0.98 +- 0.01, independent of pigmentation, 3-14 um.
[ET]  The Engineering ToolBox, "Emissivity Coefficients of some common Materials" (2003):
      cotton cloth 0.77, concrete 0.85-0.95, glass 0.92-0.94, oxidised/rough stainless
      steel 0.85 vs polished 0.075, anodised aluminium 0.77, plaster 0.98, wood 0.82-0.94.
[FL]  FLIR Systems, emissivity tables of the ThermaCAM user manuals (after M. A. Bramson,
      "Infrared Radiation: A Handbook for Applications", 1968), 8-14 um column: paint
      (oil, most colours) 0.92-0.96, plastics 0.91-0.95, leather (tanned) 0.75-0.80,
      asphalt paving 0.96-0.97, rubber 0.95, paper 0.93, brick 0.93, water 0.96.
"""

from __future__ import annotations

import math
from types import MappingProxyType

from cyborgsim.worlds.thermal.radiometry import ABSOLUTE_ZERO_C

MATERIAL_EMISSIVITY: MappingProxyType[str, float] = MappingProxyType(
    {
        "skin": 0.98,  # [S73]
        "cotton": 0.77,  # [ET] cotton cloth
        # Dyed/woven everyday clothing: between cotton cloth 0.77 [ET] and the ~0.9 of most
        # dyed textiles in thermographic practice; 0.85 as the middle of that range.
        "clothing": 0.85,
        "leather": 0.78,  # [FL] tanned leather 0.75-0.80 (shoes)
        "painted_wall": 0.94,  # [FL] oil paint 0.92-0.96
        "plaster": 0.98,  # [ET]
        "concrete": 0.92,  # [ET] 0.85-0.95
        "asphalt": 0.96,  # [FL] asphalt paving
        "brick": 0.93,  # [FL]
        "wood": 0.90,  # [ET] 0.82-0.94
        "glass": 0.92,  # [ET] 0.92-0.94
        "painted_metal": 0.92,  # [FL] enamel/oil paint on steel
        "stainless_steel": 0.30,  # [ET] between polished 0.075 and oxidised 0.85: brushed
        "anodised_aluminium": 0.77,  # [ET]
        "plastic": 0.92,  # [FL] 0.91-0.95
        "rubber": 0.95,  # [FL]
        "paper": 0.93,  # [FL]
        "water": 0.96,  # [FL]
    }
)

# Unregistered geoms (walls, floor, obstacles of an arena) are painted/concrete-like.
DEFAULT_EMISSIVITY = 0.94


def emissivity_of(material: str) -> float:
    """Emissivity of a named material; ``ValueError`` naming the known materials otherwise."""
    try:
        return MATERIAL_EMISSIVITY[material]
    except KeyError:
        known = ", ".join(sorted(MATERIAL_EMISSIVITY))
        raise ValueError(f"unknown material {material!r}; known materials: {known}") from None


def validate_emissivity(emissivity: float, what: str) -> float:
    """Return ``emissivity`` as float if it lies in (0, 1], else raise ``ValueError``."""
    value = float(emissivity)
    if not (math.isfinite(value) and 0.0 < value <= 1.0):
        raise ValueError(
            f"emissivity of {what} must be in (0, 1] (0 excluded: a surface that emits "
            f"nothing), got {emissivity!r}"
        )
    return value


def validate_temperature_c(temperature_c: float, what: str) -> float:
    """Return ``temperature_c`` as float if finite and >= -273.15 C, else raise ``ValueError``."""
    value = float(temperature_c)
    if not math.isfinite(value):
        raise ValueError(
            f"temperature of {what} must be a finite number in C, got {temperature_c!r}"
        )
    if value < ABSOLUTE_ZERO_C:
        raise ValueError(
            f"temperature of {what} is {value:g} C, below absolute zero ({ABSOLUTE_ZERO_C} C); "
            "temperatures are in degrees Celsius and must be >= -273.15"
        )
    return value
