"""Thermal objects as MJCF bodies, the thermal registry, and the scenario checks."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from dm_control import mjcf

from cyborgsim.worlds.thermal.materials import validate_emissivity, validate_temperature_c
from cyborgsim.worlds.thermal.objects import (
    PATCH_GROUP,
    SOLID_GROUP,
    THERMAL_OBJECT_KINDS,
    Box,
    add_thermal_object,
    object_parameters,
    validate_placement,
)
from cyborgsim.worlds.thermal.scene import ThermalScene


def _compile(root: mjcf.RootElement) -> mujoco.MjModel:
    return mjcf.Physics.from_mjcf_model(root).model.ptr


@pytest.mark.parametrize("kind", THERMAL_OBJECT_KINDS)
def test_every_kind_compiles_with_named_geoms_and_contact_classes(kind: str) -> None:
    root = mjcf.RootElement()
    obj = add_thermal_object(root, kind, "thing", (0.5, -0.2, 0.0), yaw_rad=0.3)
    model = _compile(root)
    scene = ThermalScene(25.0)
    scene.add(obj)
    scene.bind(model)
    assert obj.parts
    for part in obj.parts:
        gid = scene.geom_id(model, f"thing_{part.part}")
        assert mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, gid) == f"thing_{part.part}"
        if obj.solid:
            assert (model.geom_contype[gid], model.geom_conaffinity[gid]) == (1, 2)
            assert model.geom_group[gid] == SOLID_GROUP
        else:
            assert (model.geom_contype[gid], model.geom_conaffinity[gid]) == (0, 0)
            assert model.geom_group[gid] == PATCH_GROUP
        # Every geom lies inside the object's bounding box (checked at the geom centre).
        local = model.geom_pos[gid]
        c, s = math.cos(0.3), math.sin(0.3)
        world = np.array([0.5 + c * local[0] - s * local[1], -0.2 + s * local[0] + c * local[1],
                          local[2]])
        delta = world - np.asarray(obj.bounds.center_m)
        rel = np.array([c * delta[0] + s * delta[1], -s * delta[0] + c * delta[1], delta[2]])
        assert np.all(np.abs(rel) <= np.asarray(obj.bounds.half_size_m) + 1e-9)


def test_people_have_skin_and_clothing_temperatures() -> None:
    root = mjcf.RootElement()
    for kind in ("person_seated", "person_standing", "person_lying"):
        obj = add_thermal_object(root, kind, kind, (0.0, 0.0, 0.0))
        temps = {p.part: p.temperature_c for p in obj.parts if p.temperature_c is not None}
        assert 33.0 <= temps["head"] <= 34.5
        assert 32.0 <= temps["hand_left"] <= 34.0
        assert 28.0 <= temps["torso"] <= 32.0
        skin_eps = {p.emissivity for p in obj.parts if p.part in ("head", "neck", "hand_left")}
        assert skin_eps == {0.98}


def test_lamp_and_ac_are_hotter_than_people() -> None:
    root = mjcf.RootElement()
    lamp = add_thermal_object(root, "ceiling_lamp", "lamp", (0.0, 0.0, 2.5))
    ac = add_thermal_object(root, "ac_unit", "ac", (1.0, 0.0, 0.0))
    hottest_person = 35.0
    assert max(p.temperature_c or 0 for p in lamp.parts) > hottest_person
    assert max(p.temperature_c or 0 for p in ac.parts) > hottest_person


@pytest.mark.parametrize("bad", [0.0, -0.1, 1.01, float("nan"), float("inf")])
def test_emissivity_outside_unit_interval_is_a_clear_error(bad: float) -> None:
    with pytest.raises(ValueError, match=r"\(0, 1\]"):
        validate_emissivity(bad, "oven housing")
    root = mjcf.RootElement()
    with pytest.raises(ValueError, match=r"emissivity of oven_housing must be in \(0, 1\]"):
        add_thermal_object(root, "oven", "oven", (0, 0, 0), housing_emissivity=bad)
    assert root.find("body", "oven") is None  # nothing half-built is left behind


def test_temperature_below_absolute_zero_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="below absolute zero"):
        validate_temperature_c(-300.0, "the oven")
    assert validate_temperature_c(-273.15, "x") == -273.15
    root = mjcf.RootElement()
    with pytest.raises(ValueError, match="below absolute zero"):
        add_thermal_object(root, "oven", "oven", (0, 0, 0), surface_c=-274.0)
    with pytest.raises(ValueError, match="below absolute zero"):
        ThermalScene(ambient_c=-280.0)


def test_unknown_kind_and_parameter_name_what_is_allowed() -> None:
    root = mjcf.RootElement()
    with pytest.raises(ValueError, match="allowed kinds: person_seated"):
        add_thermal_object(root, "fireplace", "f", (0, 0, 0))
    with pytest.raises(ValueError, match="allowed: surface_c, width_m"):
        add_thermal_object(root, "oven", "o", (0, 0, 0), temperature=40.0)
    assert "surface_c" in object_parameters("oven")
    with pytest.raises(ValueError, match="three finite numbers"):
        add_thermal_object(root, "oven", "o", (0, 0))


ARENA = ((-2.4, 2.4), (-3.3, 3.3))


def test_object_outside_the_arena_is_rejected_with_the_allowed_range() -> None:
    root = mjcf.RootElement()
    inside = add_thermal_object(root, "oven", "in", (2.0, 0.0, 0.0))
    validate_placement(inside, ARENA)
    outside = add_thermal_object(root, "oven", "out", (2.3, 0.0, 0.0))
    with pytest.raises(ValueError, match=r"outside the arena's x range \[-2.400, 2.400\] m"):
        validate_placement(outside, ARENA)
    # A 1.0 x 0.2 m bench fits along the x wall only when turned by 90 deg.
    bench = {"size_m": (1.0, 0.2, 0.45)}
    validate_placement(
        add_thermal_object(root, "box", "turned", (2.2, 0.0, 0.0), math.pi / 2, **bench), ARENA
    )
    straight = add_thermal_object(root, "box", "straight", (2.2, 0.0, 0.0), **bench)
    with pytest.raises(ValueError, match=r"reaches x = 2\.700 m"):
        validate_placement(straight, ARENA)


def test_object_inside_a_wall_is_rejected_but_touching_is_allowed() -> None:
    wall = {"wall_px": Box(center_m=(2.45, 0.0, 1.25), half_size_m=(0.05, 3.4, 1.25))}
    root = mjcf.RootElement()
    ac = add_thermal_object(root, "ac_unit", "ac", (0.0, 0.0, 0.0), yaw_rad=math.pi)
    # Back of the unit against the wall face at x = 2.4: touching is allowed.
    x_touch = 2.4 - ac.bounds.center_m[0] - ac.bounds.half_size_m[0]
    touching = add_thermal_object(root, "ac_unit", "ac2", (x_touch, 0.0, 0.0), math.pi)
    validate_placement(touching, ARENA, wall)
    pushed = add_thermal_object(root, "ac_unit", "ac3", (x_touch + 0.01, 0.0, 0.0), math.pi)
    with pytest.raises(ValueError, match=r"overlaps wall 'wall_px' by 0\.010 m"):
        validate_placement(pushed, None, wall)
    into = add_thermal_object(root, "box", "crate", (2.3, 0.0, 0.0), size_m=(0.4, 0.4, 0.4))
    with pytest.raises(ValueError, match=r"overlaps wall 'wall_px' by 0\.100 m"):
        validate_placement(into, None, wall)
    # A rotated wall, and an object above a low wall, do not overlap.
    low = {"low": Box(center_m=(0.0, 0.0, 0.025), half_size_m=(1.0, 0.01, 0.025))}
    lamp = add_thermal_object(root, "ceiling_lamp", "lamp", (0.0, 0.0, 2.5))
    validate_placement(lamp, ARENA, low)
    slanted = {"slant": Box(center_m=(1.0, 1.0, 0.5), half_size_m=(1.0, 0.02, 0.5),
                            yaw_rad=math.pi / 4)}
    near = add_thermal_object(root, "box", "near", (1.6, 0.4, 0.0), size_m=(0.2, 0.2, 0.2))
    validate_placement(near, ARENA, slanted)
    on = add_thermal_object(root, "box", "on", (1.0, 1.0, 0.0), size_m=(0.2, 0.2, 0.2))
    with pytest.raises(ValueError, match="overlaps wall 'slant'"):
        validate_placement(on, ARENA, slanted)


def test_warm_air_is_checked_by_its_centre_and_may_touch_walls() -> None:
    root = mjcf.RootElement()
    wall = {"w": Box(center_m=(2.45, 0.0, 1.25), half_size_m=(0.05, 3.4, 1.25))}
    air = add_thermal_object(root, "warm_air_patch", "air", (2.2, 0.0, 0.4))
    validate_placement(air, ARENA, wall)
    away = add_thermal_object(root, "warm_air_patch", "away", (2.6, 0.0, 0.4))
    with pytest.raises(ValueError, match="whole centre must lie inside"):
        validate_placement(away, ARENA)


def test_patch_schedule_rises_holds_and_fades() -> None:
    root = mjcf.RootElement()
    air = add_thermal_object(root, "warm_air_patch", "air", (0, 0, 0.3), t_start_s=10.0,
                             rise_s=2.0, hold_s=1.0, fall_s=2.0, period_s=20.0)
    s = air.patch
    assert s.level(9.99) == 0.0
    assert 0.0 < s.level(10.5) < s.level(11.5) < 1.0
    assert s.level(12.5) == 1.0
    assert 0.0 < s.level(14.0) < 1.0
    assert s.level(15.5) == 0.0
    assert s.level(32.5) == 1.0  # next episode
    with pytest.raises(ValueError, match="period_s must be >="):
        add_thermal_object(root, "warm_air_patch", "bad", (0, 0, 0.3), period_s=1.0)


def test_scene_registry_defaults_surfaces_and_errors() -> None:
    root = mjcf.RootElement()
    root.worldbody.add("geom", name="floor", type="plane", size=[1, 1, 0.01])
    root.worldbody.add("geom", name="crate", type="box", size=[0.1, 0.1, 0.1], pos=[1, 0, 0.1])
    scene = ThermalScene(25.0)
    oven = scene.add(add_thermal_object(root, "oven", "oven", (0, 1, 0), surface_c=45.0))
    scene.set_surface("crate", temperature_c=30.0, material="wood")
    model = _compile(root)
    temps, eps = scene.geom_temperature_c(model), scene.geom_emissivity(model)
    floor, crate = 0, 1  # geom ids in declaration order
    assert temps[floor] == 25.0 and eps[floor] == scene.default_emissivity
    assert temps[crate] == 30.0 and eps[crate] == 0.90
    assert temps[scene.geom_id(model, "oven_housing")] == 45.0
    scene.set_object_temperature("oven", 30.0)
    assert scene.geom_temperature_c(model)[scene.geom_id(model, "oven_door_glass")] == 30.0
    with pytest.raises(ValueError, match="already registered"):
        scene.add(oven)
    with pytest.raises(ValueError, match="unknown material 'lava'; known materials"):
        scene.set_surface("crate", material="lava")
    with pytest.raises(ValueError, match="no part 'lid'"):
        scene.set_object_temperature("oven", 30.0, part="lid")
    scene.set_surface("no_such_geom", temperature_c=40.0)
    with pytest.raises(ValueError, match="no geom named 'no_such_geom'"):
        scene.bind(model)
