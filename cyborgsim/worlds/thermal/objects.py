"""Library of thermal objects built as MJCF bodies (dm_control.mjcf), and placement checks.

Every object is one static body added to ``mjcf_root.worldbody`` whose geoms are named
``{name}_{part}``. Solid objects occlude and are occluded: their geoms use ``contype=1
conaffinity=2`` (the insect's geoms use contype=2 conaffinity=1, so the insect collides with
them while static objects never collide with each other) and geom group 0, which the thermal
camera sees. Warm-air patches are diffuse, non-colliding ellipsoids (``contype=0
conaffinity=0``) in geom group 5: hidden from the default viewer, from the camera's rays and
from its segmentation render; the camera composites them analytically (see
``cyborgsim.sensors.thermal_camera``).

Object frames: origin on the floor below the object's centre (ceiling lamp: at the ceiling
mount point; warm-air patch: at the patch centre), +x is the object's front (a person faces
+x), +z up. ``yaw_rad`` turns the object counter-clockwise about world z.

Default temperatures, C, with reasons:
- exposed skin 34.0 (face, neck) and 32.5 (hands): mean skin temperature at thermal comfort
  is 33-34 C (ISO 9886:2004); extremities run 1-2 K cooler (P. Webb, Eur. J. Appl. Physiol.
  64 (1992) 471-476).
- clothing surface 31.0 (shirt), 29.5 (trousers), 27.0 (shoes) at 25 C air: the clothing
  surface temperature of Fanger's comfort model (ISO 7730:2005, t_cl for 0.5-1 clo) lies
  between skin and air, about 28-32 C; thicker/less perfused layers run cooler.
- oven 40 (parameter, 28-50 C in the SPEC oven experiment); laptop 35 (base) and 31
  (screen); ceiling lamp 55 (diffuser) and 45 (shade); air-conditioning condenser 40
  (housing) and 45 (fan exhaust grille): SPEC section 4 says lamps and AC units are hotter
  than people.
- warm-air patch 31 with peak opacity 0.5: inside the 29-35 C human range (SPEC section 4).
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from dm_control import mjcf

from cyborgsim.worlds.thermal.materials import (
    emissivity_of,
    validate_emissivity,
    validate_temperature_c,
)

SOLID_GROUP = 0  # geom group of solid thermal objects (seen by the thermal camera)
PATCH_GROUP = 5  # geom group of warm-air patches (composited analytically, never ray-hit)
SOLID_CONTYPE = 1
SOLID_CONAFFINITY = 2

_RGBA: dict[str, tuple[float, float, float, float]] = {
    "skin": (0.87, 0.68, 0.56, 1.0),
    "clothing": (0.20, 0.30, 0.55, 1.0),
    "trousers": (0.15, 0.15, 0.20, 1.0),
    "leather": (0.25, 0.15, 0.10, 1.0),
    "wood": (0.55, 0.40, 0.25, 1.0),
    "metal": (0.70, 0.70, 0.72, 1.0),
    "glass": (0.10, 0.10, 0.12, 1.0),
    "plastic": (0.30, 0.30, 0.30, 1.0),
    "lamp": (1.0, 0.95, 0.80, 1.0),
    "patch": (1.0, 0.55, 0.20, 0.15),
}


@dataclass(frozen=True)
class Box:
    """A box standing upright, turned by ``yaw_rad`` about z: centre and half sizes in m."""

    center_m: tuple[float, float, float]
    half_size_m: tuple[float, float, float]
    yaw_rad: float = 0.0

    def corners_xy(self) -> np.ndarray:
        """The four footprint corners (4 x 2, m) in world x, y."""
        hx, hy, _ = self.half_size_m
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
        rot = np.array([[c, -s], [s, c]])
        return local @ rot.T + np.asarray(self.center_m[:2])

    def z_range_m(self) -> tuple[float, float]:
        """Lowest and highest z (m)."""
        return self.center_m[2] - self.half_size_m[2], self.center_m[2] + self.half_size_m[2]


@dataclass(frozen=True)
class PatchSchedule:
    """How a warm-air patch appears and fades.

    The level s(t) in [0, 1] rises over ``rise_s`` from ``t_start_s`` (smoothstep), holds for
    ``hold_s`` and falls over ``fall_s``; with ``period_s`` the episode repeats. At level s
    the patch has opacity (effective emissivity) ``peak_opacity * s`` and temperature
    ``ambient + s * (temperature_c - ambient)``.
    """

    temperature_c: float
    peak_opacity: float
    t_start_s: float
    rise_s: float
    hold_s: float
    fall_s: float
    period_s: float | None

    def level(self, t_s: float) -> float:
        """Patch level s in [0, 1] at time ``t_s`` (s)."""
        t = t_s - self.t_start_s
        if t < 0.0:
            return 0.0
        if self.period_s is not None:
            t = math.fmod(t, self.period_s)
        if t < self.rise_s:
            return _smoothstep(t / self.rise_s)
        t -= self.rise_s
        if t < self.hold_s:
            return 1.0
        t -= self.hold_s
        if t < self.fall_s:
            return _smoothstep(1.0 - t / self.fall_s)
        return 0.0


def _smoothstep(x: float) -> float:
    return x * x * (3.0 - 2.0 * x)


@dataclass(frozen=True)
class ThermalPart:
    """One geom of a thermal object: temperature (C, None = ambient) and emissivity."""

    part: str
    geom: mjcf.Element
    temperature_c: float | None
    emissivity: float


@dataclass(frozen=True)
class ThermalObject:
    """A placed thermal object: its MJCF body, thermal parts and world bounding box."""

    kind: str
    name: str
    body: mjcf.Element
    parts: tuple[ThermalPart, ...]
    bounds: Box
    solid: bool
    patch: PatchSchedule | None = None


@dataclass
class _Builder:
    """Collects the geoms of one object and their local axis-aligned bounds."""

    body: mjcf.Element
    prefix: str
    solid: bool = True
    parts: list[ThermalPart] = field(default_factory=list)
    lo: np.ndarray = field(default_factory=lambda: np.full(3, np.inf))
    hi: np.ndarray = field(default_factory=lambda: np.full(3, -np.inf))

    def geom(
        self,
        part: str,
        *,
        temperature_c: float | None,
        emissivity: float,
        look: str,
        type: str,
        size: Sequence[float],
        pos: Sequence[float] = (0.0, 0.0, 0.0),
        quat: Sequence[float] = (1.0, 0.0, 0.0, 0.0),
        fromto: Sequence[float] | None = None,
    ) -> None:
        what = f"{self.prefix}_{part}"
        if temperature_c is not None:
            temperature_c = validate_temperature_c(temperature_c, what)
        emissivity = validate_emissivity(emissivity, what)
        attrs: dict = {
            "name": what,
            "type": type,
            "size": list(size),
            "rgba": list(_RGBA[look]),
        }
        if self.solid:
            attrs |= {"contype": SOLID_CONTYPE, "conaffinity": SOLID_CONAFFINITY}
            attrs["group"] = SOLID_GROUP
        else:
            attrs |= {"contype": 0, "conaffinity": 0, "group": PATCH_GROUP, "mass": 0.0}
        if fromto is not None:
            attrs["fromto"] = list(fromto)
            a, b = np.asarray(fromto[:3]), np.asarray(fromto[3:])
            r = size[0]
            lo, hi = np.minimum(a, b) - r, np.maximum(a, b) + r
        else:
            attrs["pos"] = list(pos)
            attrs["quat"] = list(quat)
            half = _half_extent(type, size)
            rot = np.abs(_quat_to_mat(np.asarray(quat, dtype=float)))
            ext = rot @ half
            lo, hi = np.asarray(pos) - ext, np.asarray(pos) + ext
        self.lo = np.minimum(self.lo, lo)
        self.hi = np.maximum(self.hi, hi)
        geom = self.body.add("geom", **attrs)
        self.parts.append(ThermalPart(part, geom, temperature_c, emissivity))


def _half_extent(geom_type: str, size: Sequence[float]) -> np.ndarray:
    if geom_type == "box" or geom_type == "ellipsoid":
        return np.asarray(size[:3], dtype=float)
    if geom_type == "sphere":
        return np.full(3, float(size[0]))
    if geom_type == "cylinder":
        return np.array([size[0], size[0], size[1]], dtype=float)
    raise ValueError(f"unsupported geom type {geom_type!r}")


def _quat_to_mat(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _quat_axis(axis: str, angle_rad: float) -> tuple[float, float, float, float]:
    c, s = math.cos(angle_rad / 2.0), math.sin(angle_rad / 2.0)
    return {"x": (c, s, 0.0, 0.0), "y": (c, 0.0, s, 0.0), "z": (c, 0.0, 0.0, s)}[axis]


# --------------------------------------------------------------------------------------------
# Object kinds. Each builder takes keyword parameters with defaults; they are the scenario's
# allowed per-object fields.


def _person_seated(
    b: _Builder,
    *,
    skin_c: float = 34.0,
    hands_c: float = 32.5,
    clothing_c: float = 31.0,
    trousers_c: float = 29.5,
    shoes_c: float = 27.0,
    chair_c: float | None = None,
) -> None:
    """Adult (~1.75 m) on a chair (seat 0.45 m), hands on the thighs, facing +x."""
    skin, cloth = emissivity_of("skin"), emissivity_of("clothing")
    shoe, wood = emissivity_of("leather"), emissivity_of("wood")
    for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        b.geom(f"chair_leg{i}", temperature_c=chair_c, emissivity=wood, look="wood",
               type="box", size=(0.015, 0.015, 0.205), pos=(0.18 * sx, 0.18 * sy, 0.205))
    b.geom("chair_seat", temperature_c=chair_c, emissivity=wood, look="wood", type="box",
           size=(0.21, 0.21, 0.02), pos=(0.0, 0.0, 0.43))
    b.geom("chair_back", temperature_c=chair_c, emissivity=wood, look="wood", type="box",
           size=(0.015, 0.20, 0.22), pos=(-0.215, 0.0, 0.70))
    b.geom("pelvis", temperature_c=trousers_c, emissivity=cloth, look="trousers", type="box",
           size=(0.12, 0.17, 0.07), pos=(-0.05, 0.0, 0.52))
    for side, y in (("left", 0.095), ("right", -0.095)):
        b.geom(f"thigh_{side}", temperature_c=trousers_c, emissivity=cloth, look="trousers",
               type="capsule", size=(0.075,), fromto=(0.0, y, 0.53, 0.40, y, 0.53))
        b.geom(f"shin_{side}", temperature_c=trousers_c, emissivity=cloth, look="trousers",
               type="capsule", size=(0.055,), fromto=(0.44, y, 0.50, 0.46, y, 0.13))
        b.geom(f"foot_{side}", temperature_c=shoes_c, emissivity=shoe, look="leather",
               type="box", size=(0.13, 0.05, 0.04), pos=(0.52, y, 0.04))
    b.geom("torso", temperature_c=clothing_c, emissivity=cloth, look="clothing", type="box",
           size=(0.11, 0.18, 0.24), pos=(-0.06, 0.0, 0.83))
    b.geom("neck", temperature_c=skin_c, emissivity=skin, look="skin", type="capsule",
           size=(0.055,), fromto=(-0.05, 0.0, 1.07, -0.05, 0.0, 1.15))
    b.geom("head", temperature_c=skin_c, emissivity=skin, look="skin", type="ellipsoid",
           size=(0.10, 0.08, 0.12), pos=(-0.04, 0.0, 1.26))
    for side, s in (("left", 1.0), ("right", -1.0)):
        b.geom(f"upper_arm_{side}", temperature_c=clothing_c, emissivity=cloth,
               look="clothing", type="capsule", size=(0.045,),
               fromto=(-0.06, 0.22 * s, 1.03, 0.02, 0.23 * s, 0.76))
        b.geom(f"forearm_{side}", temperature_c=clothing_c, emissivity=cloth, look="clothing",
               type="capsule", size=(0.037,),
               fromto=(0.02, 0.23 * s, 0.76, 0.27, 0.16 * s, 0.64))
        b.geom(f"hand_{side}", temperature_c=hands_c, emissivity=skin, look="skin",
               type="ellipsoid", size=(0.08, 0.045, 0.025), pos=(0.35, 0.14 * s, 0.63))


def _person_standing(
    b: _Builder,
    *,
    skin_c: float = 34.0,
    hands_c: float = 32.5,
    clothing_c: float = 31.0,
    trousers_c: float = 29.5,
    shoes_c: float = 27.0,
) -> None:
    """Adult standing (1.75 m), arms hanging, facing +x."""
    skin, cloth, shoe = emissivity_of("skin"), emissivity_of("clothing"), emissivity_of("leather")
    for side, y in (("left", 0.1), ("right", -0.1)):
        b.geom(f"foot_{side}", temperature_c=shoes_c, emissivity=shoe, look="leather",
               type="box", size=(0.13, 0.05, 0.04), pos=(0.06, y, 0.04))
        b.geom(f"shin_{side}", temperature_c=trousers_c, emissivity=cloth, look="trousers",
               type="capsule", size=(0.055,), fromto=(0.0, y, 0.12, 0.0, y, 0.48))
        b.geom(f"thigh_{side}", temperature_c=trousers_c, emissivity=cloth, look="trousers",
               type="capsule", size=(0.075,), fromto=(0.0, y, 0.50, 0.0, y, 0.86))
    b.geom("pelvis", temperature_c=trousers_c, emissivity=cloth, look="trousers", type="box",
           size=(0.11, 0.17, 0.09), pos=(0.0, 0.0, 0.93))
    b.geom("torso", temperature_c=clothing_c, emissivity=cloth, look="clothing", type="box",
           size=(0.11, 0.18, 0.24), pos=(0.0, 0.0, 1.26))
    b.geom("neck", temperature_c=skin_c, emissivity=skin, look="skin", type="capsule",
           size=(0.055,), fromto=(0.0, 0.0, 1.50, 0.0, 0.0, 1.56))
    b.geom("head", temperature_c=skin_c, emissivity=skin, look="skin", type="ellipsoid",
           size=(0.10, 0.08, 0.12), pos=(0.01, 0.0, 1.64))
    for side, s in (("left", 1.0), ("right", -1.0)):
        b.geom(f"upper_arm_{side}", temperature_c=clothing_c, emissivity=cloth,
               look="clothing", type="capsule", size=(0.045,),
               fromto=(0.0, 0.23 * s, 1.46, 0.0, 0.25 * s, 1.17))
        b.geom(f"forearm_{side}", temperature_c=clothing_c, emissivity=cloth, look="clothing",
               type="capsule", size=(0.037,),
               fromto=(0.0, 0.25 * s, 1.17, 0.03, 0.26 * s, 0.92))
        b.geom(f"hand_{side}", temperature_c=hands_c, emissivity=skin, look="skin",
               type="ellipsoid", size=(0.03, 0.045, 0.08), pos=(0.04, 0.26 * s, 0.82))


def _person_lying(
    b: _Builder,
    *,
    skin_c: float = 34.0,
    hands_c: float = 32.5,
    clothing_c: float = 31.0,
    trousers_c: float = 29.5,
    shoes_c: float = 27.0,
) -> None:
    """Adult lying on the back on the floor, head toward +x."""
    skin, cloth, shoe = emissivity_of("skin"), emissivity_of("clothing"), emissivity_of("leather")
    for side, y in (("left", 0.1), ("right", -0.1)):
        b.geom(f"leg_{side}", temperature_c=trousers_c, emissivity=cloth, look="trousers",
               type="capsule", size=(0.07,), fromto=(-0.12, y, 0.075, -0.82, y, 0.07))
        b.geom(f"foot_{side}", temperature_c=shoes_c, emissivity=shoe, look="leather",
               type="box", size=(0.04, 0.05, 0.12), pos=(-0.93, y, 0.12))
    b.geom("pelvis", temperature_c=trousers_c, emissivity=cloth, look="trousers", type="box",
           size=(0.10, 0.17, 0.10), pos=(0.0, 0.0, 0.10))
    b.geom("torso", temperature_c=clothing_c, emissivity=cloth, look="clothing", type="box",
           size=(0.24, 0.18, 0.11), pos=(0.34, 0.0, 0.11))
    b.geom("neck", temperature_c=skin_c, emissivity=skin, look="skin", type="capsule",
           size=(0.055,), fromto=(0.58, 0.0, 0.10, 0.66, 0.0, 0.10))
    b.geom("head", temperature_c=skin_c, emissivity=skin, look="skin", type="ellipsoid",
           size=(0.12, 0.08, 0.10), pos=(0.78, 0.0, 0.10))
    for side, s in (("left", 1.0), ("right", -1.0)):
        b.geom(f"arm_{side}", temperature_c=clothing_c, emissivity=cloth, look="clothing",
               type="capsule", size=(0.045,),
               fromto=(0.55, 0.23 * s, 0.06, 0.02, 0.24 * s, 0.05))
        b.geom(f"hand_{side}", temperature_c=hands_c, emissivity=skin, look="skin",
               type="ellipsoid", size=(0.08, 0.045, 0.025), pos=(-0.08, 0.25 * s, 0.03))


def _oven(
    b: _Builder,
    *,
    surface_c: float = 40.0,
    width_m: float = 0.50,
    depth_m: float = 0.40,
    height_m: float = 0.35,
    housing_emissivity: float = 0.92,
) -> None:
    """Bench-top oven on the floor, glass door on the +x face in a brushed-steel frame."""
    hx, hy, hz = depth_m / 2.0, width_m / 2.0, height_m / 2.0
    b.geom("housing", temperature_c=surface_c, emissivity=housing_emissivity, look="metal",
           type="box", size=(hx, hy, hz), pos=(0.0, 0.0, hz))
    b.geom("door_frame", temperature_c=surface_c, emissivity=emissivity_of("stainless_steel"),
           look="metal", type="box", size=(0.004, hy * 0.95, hz * 0.95),
           pos=(hx + 0.004, 0.0, hz))
    b.geom("door_glass", temperature_c=surface_c, emissivity=emissivity_of("glass"),
           look="glass", type="box", size=(0.003, hy * 0.75, hz * 0.6),
           pos=(hx + 0.011, 0.0, hz))


def _laptop(b: _Builder, *, base_c: float = 35.0, screen_c: float = 31.0) -> None:
    """Open laptop (0.32 x 0.23 m base) resting at the given height, screen at the back."""
    plastic = emissivity_of("plastic")
    b.geom("base", temperature_c=base_c, emissivity=plastic, look="plastic", type="box",
           size=(0.115, 0.16, 0.01), pos=(0.0, 0.0, 0.01))
    tilt = math.radians(15.0)  # screen opened to 105 deg
    b.geom("screen", temperature_c=screen_c, emissivity=plastic, look="plastic", type="box",
           size=(0.004, 0.16, 0.11), quat=_quat_axis("y", -tilt),
           pos=(-0.115 - 0.11 * math.sin(tilt), 0.0, 0.02 + 0.11 * math.cos(tilt)))


def _ceiling_lamp(
    b: _Builder, *, lamp_c: float = 55.0, shade_c: float = 45.0, drop_m: float = 0.3
) -> None:
    """Pendant lamp hanging ``drop_m`` below its ceiling mount (origin), diffuser facing down."""
    metal = emissivity_of("painted_metal")
    b.geom("rod", temperature_c=None, emissivity=metal, look="metal", type="capsule",
           size=(0.006,), fromto=(0.0, 0.0, 0.0, 0.0, 0.0, -drop_m))
    b.geom("shade", temperature_c=shade_c, emissivity=metal, look="metal", type="cylinder",
           size=(0.17, 0.05), pos=(0.0, 0.0, -drop_m - 0.05))
    b.geom("diffuser", temperature_c=lamp_c, emissivity=emissivity_of("glass"), look="lamp",
           type="cylinder", size=(0.15, 0.005), pos=(0.0, 0.0, -drop_m - 0.105))


def _ac_unit(
    b: _Builder,
    *,
    housing_c: float = 40.0,
    grille_c: float = 45.0,
    width_m: float = 0.80,
    depth_m: float = 0.30,
    height_m: float = 0.55,
) -> None:
    """Air-conditioning condenser standing on the ground, fan exhaust grille on the +x face."""
    metal = emissivity_of("painted_metal")
    hx, hy, hz = depth_m / 2.0, width_m / 2.0, height_m / 2.0
    b.geom("housing", temperature_c=housing_c, emissivity=metal, look="metal", type="box",
           size=(hx, hy, hz), pos=(0.0, 0.0, hz))
    radius = 0.8 * min(hy, hz)
    b.geom("grille", temperature_c=grille_c, emissivity=metal, look="plastic", type="cylinder",
           size=(radius, 0.005), quat=_quat_axis("y", math.pi / 2.0), pos=(hx + 0.005, 0.0, hz))


def _box(
    b: _Builder,
    *,
    size_m: Sequence[float] = (0.5, 0.5, 0.5),
    temperature_c: float | None = None,
    emissivity: float | None = None,
    material: str = "painted_wall",
) -> None:
    """A plain box (full sizes x, y, z in m) standing on the floor; ``emissivity`` overrides
    the material's; temperature None = ambient."""
    if len(size_m) != 3 or min(size_m) <= 0.0:
        raise ValueError(f"box size_m must be three positive lengths in m, got {size_m!r}")
    eps = emissivity_of(material) if emissivity is None else emissivity
    hx, hy, hz = (float(s) / 2.0 for s in size_m)
    b.geom("box", temperature_c=temperature_c, emissivity=eps, look="metal", type="box",
           size=(hx, hy, hz), pos=(0.0, 0.0, hz))


def _warm_air_patch(
    b: _Builder,
    *,
    temperature_c: float = 31.0,
    peak_opacity: float = 0.5,
    radii_m: Sequence[float] = (0.5, 0.5, 0.35),
    t_start_s: float = 0.0,
    rise_s: float = 2.0,
    hold_s: float = 1.0,
    fall_s: float = 2.0,
    period_s: float | None = None,
) -> PatchSchedule:
    """Diffuse ellipsoid of warm air centred at the origin; see :class:`PatchSchedule`."""
    if len(radii_m) != 3 or min(radii_m) <= 0.0:
        raise ValueError(
            f"warm_air_patch radii_m must be three positive radii in m, got {radii_m!r}"
        )
    if not 0.0 < peak_opacity <= 1.0:
        raise ValueError(f"warm_air_patch peak_opacity must be in (0, 1], got {peak_opacity!r}")
    if min(rise_s, fall_s) <= 0.0 or hold_s < 0.0:
        raise ValueError("warm_air_patch rise_s and fall_s must be > 0 s and hold_s >= 0 s")
    duration = rise_s + hold_s + fall_s
    if period_s is not None and period_s < duration:
        raise ValueError(
            f"warm_air_patch period_s must be >= rise_s + hold_s + fall_s = {duration:g} s, "
            f"got {period_s!r}"
        )
    b.geom("air", temperature_c=temperature_c, emissivity=peak_opacity, look="patch",
           type="ellipsoid", size=tuple(float(r) for r in radii_m))
    return PatchSchedule(
        temperature_c=validate_temperature_c(temperature_c, f"{b.prefix} (warm-air patch)"),
        peak_opacity=float(peak_opacity),
        t_start_s=float(t_start_s),
        rise_s=float(rise_s),
        hold_s=float(hold_s),
        fall_s=float(fall_s),
        period_s=None if period_s is None else float(period_s),
    )


_KINDS: dict[str, Callable[..., PatchSchedule | None]] = {
    "person_seated": _person_seated,
    "person_standing": _person_standing,
    "person_lying": _person_lying,
    "oven": _oven,
    "laptop": _laptop,
    "ceiling_lamp": _ceiling_lamp,
    "ac_unit": _ac_unit,
    "box": _box,
    "warm_air_patch": _warm_air_patch,
}
PATCH_KINDS = frozenset({"warm_air_patch"})
THERMAL_OBJECT_KINDS: tuple[str, ...] = tuple(_KINDS)


def object_parameters(kind: str) -> dict[str, object]:
    """The allowed keyword parameters of ``kind`` and their defaults."""
    builder = _kind_builder(kind)
    return {
        name: p.default
        for name, p in inspect.signature(builder).parameters.items()
        if p.kind is inspect.Parameter.KEYWORD_ONLY
    }


def _kind_builder(kind: str) -> Callable[..., PatchSchedule | None]:
    try:
        return _KINDS[kind]
    except KeyError:
        raise ValueError(
            f"unknown thermal object kind {kind!r}; allowed kinds: {', '.join(_KINDS)}"
        ) from None


def add_thermal_object(
    mjcf_root: mjcf.RootElement,
    kind: str,
    name: str,
    pos_m: Sequence[float],
    yaw_rad: float = 0.0,
    **params: object,
) -> ThermalObject:
    """Add a thermal object as a static body ``name`` to ``mjcf_root.worldbody``.

    pos_m: (x, y, z) of the object origin in m (see the module docstring); yaw_rad: turn
    about world z. ``params`` are the kind's parameters (:func:`object_parameters`).
    Raises ``ValueError`` for an unknown kind or parameter, a bad name or pose, an emissivity
    outside (0, 1] or a temperature below absolute zero.
    """
    builder = _kind_builder(kind)
    allowed = object_parameters(kind)
    unknown = sorted(set(params) - set(allowed))
    if unknown:
        raise ValueError(
            f"thermal object {name!r} ({kind}): unknown parameter(s) {', '.join(unknown)}; "
            f"allowed: {', '.join(allowed) or 'none'}"
        )
    if not name or "/" in name:
        raise ValueError(f"thermal object name must be non-empty without '/', got {name!r}")
    pos = np.asarray(pos_m, dtype=float)
    if pos.shape != (3,) or not np.all(np.isfinite(pos)) or not math.isfinite(yaw_rad):
        raise ValueError(
            f"thermal object {name!r}: pos_m must be three finite numbers (m) and yaw_rad "
            f"finite, got pos_m={pos_m!r}, yaw_rad={yaw_rad!r}"
        )
    body = mjcf_root.worldbody.add(
        "body", name=name, pos=pos.tolist(), quat=list(_quat_axis("z", yaw_rad))
    )
    b = _Builder(body=body, prefix=name, solid=kind not in PATCH_KINDS)
    try:
        schedule = builder(b, **params)
    except (ValueError, TypeError):
        body.remove()  # leave the MJCF tree as it was
        raise
    center_local = (b.lo + b.hi) / 2.0
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    center = pos + np.array(
        [c * center_local[0] - s * center_local[1], s * center_local[0] + c * center_local[1],
         center_local[2]]
    )
    bounds = Box(
        center_m=tuple(center.tolist()),
        half_size_m=tuple(((b.hi - b.lo) / 2.0).tolist()),
        yaw_rad=float(yaw_rad),
    )
    return ThermalObject(
        kind=kind, name=name, body=body, parts=tuple(b.parts), bounds=bounds,
        solid=b.solid, patch=schedule,
    )


def box_overlap_m(a: Box, b: Box) -> float:
    """Penetration depth (m) of two upright boxes; <= 0 when they do not overlap."""
    za, zb = a.z_range_m(), b.z_range_m()
    depth = min(za[1], zb[1]) - max(za[0], zb[0])
    ca, cb = a.corners_xy(), b.corners_xy()
    for box in (a, b):
        c, s = math.cos(box.yaw_rad), math.sin(box.yaw_rad)
        for axis in ((c, s), (-s, c)):
            pa, pb = ca @ axis, cb @ axis
            depth = min(depth, min(pa.max(), pb.max()) - max(pa.min(), pb.min()))
    return depth


def validate_placement(
    obj: ThermalObject,
    arena_xy_m: tuple[tuple[float, float], tuple[float, float]] | None = None,
    walls: Mapping[str, Box] | None = None,
    *,
    tolerance_m: float = 1e-6,
) -> None:
    """Raise ``ValueError`` if ``obj`` leaves the arena or overlaps a wall.

    arena_xy_m: ((x_min, x_max), (y_min, y_max)) in m; a solid object's whole footprint
    must lie inside, a warm-air patch's centre. walls: named wall boxes; solid objects may
    touch a wall (within ``tolerance_m``) but not overlap it; warm air may.
    """
    box = obj.bounds
    label = f"thermal object {obj.name!r} ({obj.kind})"
    if arena_xy_m is not None:
        points = box.corners_xy() if obj.solid else np.asarray([box.center_m[:2]])
        what = "footprint" if obj.solid else "centre"
        for axis, (lo, hi) in zip("xy", arena_xy_m, strict=True):
            values = points[:, "xy".index(axis)]
            if values.min() < lo - tolerance_m or values.max() > hi + tolerance_m:
                bad = values.min() if values.min() < lo - tolerance_m else values.max()
                raise ValueError(
                    f"{label} reaches {axis} = {bad:.3f} m, outside the arena's {axis} range "
                    f"[{lo:.3f}, {hi:.3f}] m; its whole {what} must lie inside the arena "
                    f"(footprint {2 * box.half_size_m[0]:.2f} x {2 * box.half_size_m[1]:.2f} m "
                    f"around ({box.center_m[0]:.3f}, {box.center_m[1]:.3f}) m)"
                )
    if obj.solid:
        for wall_name, wall in (walls or {}).items():
            depth = box_overlap_m(box, wall)
            if depth > tolerance_m:
                raise ValueError(
                    f"{label} overlaps wall {wall_name!r} by {depth:.3f} m; thermal objects "
                    "may touch a wall but must lie clear of it (move it out of the wall)"
                )
