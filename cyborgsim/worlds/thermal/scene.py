"""The thermal registry of a world: surface temperature and emissivity of every geom.

Registered geoms are the parts of thermal objects (:mod:`cyborgsim.worlds.thermal.objects`) and any
arena geom given a surface with :meth:`ThermalScene.set_surface`. Every other geom is at the
ambient temperature with :data:`~cyborgsim.worlds.thermal.materials.DEFAULT_EMISSIVITY`; since its
reflection is of ambient surroundings too, it reads ambient whatever its emissivity. The
insect's own geoms are never seen by the camera (geom groups 1 and 2 are excluded).

Geoms are registered by name before compilation and resolved to MuJoCo ids with
:meth:`ThermalScene.bind` (done automatically by the camera on first use of a model).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from cyborgsim.worlds.thermal.materials import (
    DEFAULT_EMISSIVITY,
    emissivity_of,
    validate_emissivity,
    validate_temperature_c,
)
from cyborgsim.worlds.thermal.objects import ThermalObject
from cyborgsim.worlds.thermal.radiometry import apparent_radiance, band_radiance


@dataclass(frozen=True)
class PatchState:
    """A warm-air patch at one instant: its geom id, opacity and band radiance (W/m^2/sr)."""

    geom_id: int
    opacity: float
    radiance: float


@dataclass(frozen=True)
class _Surface:
    temperature_c: float | None  # None: ambient
    emissivity: float


def resolve_geom_id(model: mujoco.MjModel, name: str) -> int:
    """Id of geom ``name``: exact full name, else the unique geom whose name ends in '/name'."""
    gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
    if gid >= 0:
        return gid
    matches = [
        i for i in range(model.ngeom)
        if mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, i).endswith("/" + name)
    ]
    if len(matches) == 1:
        return matches[0]
    if not matches:
        raise ValueError(f"no geom named {name!r} in the compiled model")
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, i) for i in matches]
    raise ValueError(f"geom name {name!r} is ambiguous; give one of {names}")


class ThermalScene:
    """Surface temperatures (C) and emissivities of a world's geoms, possibly time-varying.

    ambient_c: air and default surface temperature; background_c: what a ray that hits
    nothing sees (sky/far ceiling), default ambient; reflected_c: black-body temperature of
    the surroundings reflected by surfaces, default ambient.
    """

    def __init__(
        self,
        ambient_c: float = 25.0,
        *,
        background_c: float | None = None,
        reflected_c: float | None = None,
        default_emissivity: float = DEFAULT_EMISSIVITY,
    ) -> None:
        self.ambient_c = validate_temperature_c(ambient_c, "the ambient air")
        self.background_c = validate_temperature_c(
            self.ambient_c if background_c is None else background_c, "the background"
        )
        self.reflected_c = validate_temperature_c(
            self.ambient_c if reflected_c is None else reflected_c, "the reflected surroundings"
        )
        self.default_emissivity = validate_emissivity(default_emissivity, "unregistered geoms")
        self.objects: dict[str, ThermalObject] = {}
        self._surfaces: dict[str, _Surface] = {}  # by geom name (full or suffix)
        self._elements: dict[str, object] = {}  # geom name -> mjcf element (objects' parts)
        self._version = 0
        # Cache of the last bind: the model itself (held, so it cannot be confused with a
        # later model) and the registry version it was built from.
        self._bound_model: mujoco.MjModel | None = None
        self._bound_version = -1
        self._ids: dict[str, int] = {}
        self._radiance: np.ndarray = np.empty(0)
        self._temperatures_c: np.ndarray = np.empty(0)
        self._emissivities: np.ndarray = np.empty(0)
        self._patch_ids: list[tuple[int, ThermalObject]] = []

    # ----------------------------------------------------------------- registration
    def add(self, obj: ThermalObject) -> ThermalObject:
        """Register a thermal object's parts (call before or after compiling)."""
        if obj.name in self.objects:
            raise ValueError(f"thermal object {obj.name!r} is already registered")
        self.objects[obj.name] = obj
        for part in obj.parts:
            key = f"{obj.name}_{part.part}"
            self._surfaces[key] = _Surface(part.temperature_c, part.emissivity)
            self._elements[key] = part.geom
        self._version += 1
        return obj

    def set_surface(
        self,
        geom_name: str,
        *,
        temperature_c: float | None = None,
        emissivity: float | None = None,
        material: str | None = None,
    ) -> None:
        """Give geom ``geom_name`` a surface: temperature (C, None = ambient) and emissivity
        (explicit, or from ``material``, or the default). Also changes object parts."""
        if emissivity is not None and material is not None:
            raise ValueError(f"geom {geom_name!r}: give emissivity or material, not both")
        if temperature_c is not None:
            temperature_c = validate_temperature_c(temperature_c, f"geom {geom_name!r}")
        if material is not None:
            eps = emissivity_of(material)
        elif emissivity is not None:
            eps = validate_emissivity(emissivity, f"geom {geom_name!r}")
        else:
            old = self._surfaces.get(geom_name)
            eps = self.default_emissivity if old is None else old.emissivity
        self._surfaces[geom_name] = _Surface(temperature_c, eps)
        self._version += 1

    def set_object_temperature(
        self, object_name: str, temperature_c: float, part: str | None = None
    ) -> None:
        """Set the temperature (C) of one part, or of all parts, of a registered object."""
        obj = self.objects.get(object_name)
        if obj is None:
            raise ValueError(
                f"no thermal object {object_name!r}; registered: {sorted(self.objects)}"
            )
        parts = [p.part for p in obj.parts if part is None or p.part == part]
        if not parts:
            raise ValueError(
                f"thermal object {object_name!r} has no part {part!r}; parts: "
                f"{[p.part for p in obj.parts]}"
            )
        for name in parts:
            self.set_surface(f"{object_name}_{name}", temperature_c=temperature_c)

    # ----------------------------------------------------------------- compiled model
    def bind(self, model: mujoco.MjModel) -> None:
        """Resolve registered geom names to ids in ``model`` (ValueError if one is missing)."""
        if self._bound_model is model and self._bound_version == self._version:
            return
        ids: dict[str, int] = {}
        for name in self._surfaces:
            element = self._elements.get(name)
            full = element.full_identifier if element is not None else name
            ids[name] = resolve_geom_id(model, full)
        temps = np.full(model.ngeom, self.ambient_c)
        eps = np.full(model.ngeom, self.default_emissivity)
        for name, surface in self._surfaces.items():
            gid = ids[name]
            if surface.temperature_c is not None:
                temps[gid] = surface.temperature_c
            eps[gid] = surface.emissivity
        self._temperatures_c, self._emissivities = temps, eps
        radiance = np.empty(model.ngeom + 1)
        radiance[:-1] = apparent_radiance(temps, eps, self.reflected_c)
        radiance[-1] = band_radiance(self.background_c)
        self._radiance = radiance
        self._patch_ids = [
            (ids[f"{obj.name}_{obj.parts[0].part}"], obj)
            for obj in self.objects.values()
            if obj.patch is not None
        ]
        self._ids = ids
        self._bound_model, self._bound_version = model, self._version

    def geom_id(self, model: mujoco.MjModel, name: str) -> int:
        """Id of a registered geom (e.g. ``'person_head'``) in ``model``."""
        self.bind(model)
        return self._ids[name]

    def geom_radiance(self, model: mujoco.MjModel) -> np.ndarray:
        """Band radiance (W/m^2/sr) leaving each geom, length ngeom + 1; the last entry is the
        background, so index -1 (MuJoCo's "no geom") maps to it. Warm-air patches excluded."""
        self.bind(model)
        return self._radiance

    def geom_temperature_c(self, model: mujoco.MjModel) -> np.ndarray:
        """Surface temperature (C) of each geom of ``model``."""
        self.bind(model)
        return self._temperatures_c.copy()

    def geom_emissivity(self, model: mujoco.MjModel) -> np.ndarray:
        """Emissivity of each geom of ``model``."""
        self.bind(model)
        return self._emissivities.copy()

    def patch_states(self, model: mujoco.MjModel, t_s: float) -> list[PatchState]:
        """The warm-air patches visible at ``t_s`` (opacity > 0)."""
        self.bind(model)
        states = []
        for gid, obj in self._patch_ids:
            schedule = obj.patch
            level = schedule.level(t_s)
            if level <= 0.0:
                continue
            temp = self.ambient_c + level * (schedule.temperature_c - self.ambient_c)
            states.append(
                PatchState(gid, schedule.peak_opacity * level, float(band_radiance(temp)))
            )
        return states
