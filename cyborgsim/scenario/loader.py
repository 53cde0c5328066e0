"""Scenario files (TOML): schema, loading by name or path, and building the world they describe.

A scenario names the arena, its obstacles, the insects (placement, body, drive), the sensors
and the controller. All values are SI (m, kg, s, Hz) or degrees in keys ending ``_deg``.
"""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
from pathlib import Path
from typing import Any

from cyborgsim.body.cpg import (
    MAX_LIFT_SCALE,
    MAX_STEP_FREQUENCY_HZ,
    MAX_STRIDE_AMPLITUDE,
    MIN_STRIDE_AMPLITUDE,
    CpgInput,
)
from cyborgsim.body.profiles import InsectProfile, cohort, load_profiles
from cyborgsim.constants import SCENARIO_DIR
from cyborgsim.scenario.placement import check_placements, check_thermal_clearance
from cyborgsim.schema import Field, ScenarioError, Section, checked, validate
from cyborgsim.sensors.imu import ImuParams
from cyborgsim.sensors.thermal_camera import ThermalCameraConfig, validate_camera_table
from cyborgsim.worlds.arenas import (
    DEFAULT_FLOOR_FRICTION,
    DEFAULT_WALL_FRICTION,
    Box,
    InsectArena,
    Ramp,
    thermal_box_of,
)
from cyborgsim.worlds.physics import InsectPlacement
from cyborgsim.worlds.thermal.objects import (
    THERMAL_OBJECT_KINDS,
    add_thermal_object,
    box_overlap_m,
    validate_placement,
)
from cyborgsim.worlds.thermal.scene import ThermalScene

NAME_PATTERN = re.compile(r"[A-Za-z0-9_-]{1,64}")  # insect names: MJCF prefixes, file names

CPG_SECTION = Section({
    "step_frequency_hz": Field(float, 0.0, 0.0, MAX_STEP_FREQUENCY_HZ),
    "amplitude_left": Field(float, 1.0, MIN_STRIDE_AMPLITUDE, MAX_STRIDE_AMPLITUDE),
    "amplitude_right": Field(float, 1.0, MIN_STRIDE_AMPLITUDE, MAX_STRIDE_AMPLITUDE),
    "lift_scale": Field(float, 1.0, 0.0, MAX_LIFT_SCALE),
})

SCHEMA = Section({
    "name": Field(str, ""),
    "description": Field(str, ""),
    "duration_s": Field(float, 10.0, 0.0, 86400.0, exclusive_minimum=True),
    "seed": Field(int, 0, 0, 2**31 - 1),
    "arena": Section({
        "size_m": Field("floats", [1.0, 1.0], 0.05, 100.0, length=2),
        "wall_height_m": Field(float, 0.05, 0.0, 2.0),
        "floor_friction": Field(float, DEFAULT_FLOOR_FRICTION, 0.0, 5.0, exclusive_minimum=True),
        "wall_friction": Field(float, DEFAULT_WALL_FRICTION, 0.0, 5.0),
        "boxes": Section({
            "x_m": Field(float, required=True, minimum=-50.0, maximum=50.0),
            "y_m": Field(float, required=True, minimum=-50.0, maximum=50.0),
            "length_m": Field(float, required=True, minimum=0.0, maximum=20.0,
                              exclusive_minimum=True),
            "width_m": Field(float, required=True, minimum=0.0, maximum=20.0,
                             exclusive_minimum=True),
            "height_m": Field(float, required=True, minimum=0.0, maximum=2.0,
                              exclusive_minimum=True),
            "yaw_deg": Field(float, 0.0, -360.0, 360.0),
        }, many=True),
        "ramp": Section({
            "x_start_m": Field(float, 0.0, -50.0, 50.0),
            "y_center_m": Field(float, 0.0, -50.0, 50.0),
            "length_m": Field(float, 0.0, 0.0, 50.0),  # 0: no ramp
            "width_m": Field(float, 0.5, 0.0, 20.0, exclusive_minimum=True),
            "incline_deg": Field(float, 7.9, 0.0, 45.0),
        }),
    }),
    "insects": Section({
        "name": Field(str, "cockroach"),
        "x_m": Field(float, 0.0, -50.0, 50.0),
        "y_m": Field(float, 0.0, -50.0, 50.0),
        "yaw_deg": Field(float, 0.0, -360.0, 360.0),
        "backpack_mass_kg": Field(float, 0.003, 0.0, 0.02, exclusive_minimum=True),
        "foot_friction": Field(float, 1.0, 0.0, 5.0, exclusive_minimum=True),
        # "cpg": the legs follow [insects.cpg] (no behaviour, no stimulation);
        # "insect": the insect's own behaviour, steered by the backpack's stimulation.
        "drive": Field(str, "insect", choices=("cpg", "insect")),
        "behaviour": Field(str, "natural", choices=("natural", "steady")),
        "profile": Field(int, -1, -1, 1000),  # index in the cohort; -1: the insect's position
        "cohort_seed": Field(int, 0, 0, 2**31 - 1),
        "profile_file": Field(str, ""),  # a saved profile list; overrides the cohort
        "tracking": Field(bool, False),  # external tracking (motion capture) for the backpack
        "camera": Field(bool, False),  # the backpack's thermal camera delivers frames
        "cpg": CPG_SECTION,
        "controller": Section({
            "kind": Field(str, "none", choices=("none", "waypoints", "oven_tracking",
                                                "oven_imu", "search")),
            "mode": Field(str, "plain", choices=("plain", "predictive")),  # steering rule
            "waypoints_m": Field("points", [[0.0, 0.0]], -50.0, 50.0),
            "arrival_radius_m": Field(float, 0.10, 0.0, 5.0, exclusive_minimum=True),
            "heading_tolerance_deg": Field(float, 20.0, 0.0, 180.0, exclusive_minimum=True),
            "amplitude_v": Field(float, 2.0, 0.0, 5.0),
            "pulse_frequency_hz": Field(float, 50.0, 1.0, 200.0),
            "duration_s": Field(float, 0.5, 0.01, 5.0),
            # oven_tracking / oven_imu (controllers.thermal_nav)
            "step_m": Field(float, 1.5, 0.0, 10.0, exclusive_minimum=True),  # L
            "dither_m": Field(float, 0.2, 0.0, 2.0, exclusive_minimum=True),  # dL
            "stop_at_phase3": Field(bool, False),
            # oven_imu: estimator gain; 0: the profile's "improved/floor" gain, calibrated by
            # a 5 s free run when the profile has none
            "imu_gain": Field(float, 0.0, 0.0, 1e6),
            # search (controllers.explorer): the SPEC section 4 switching rules to use
            "environment": Field(str, "indoor", choices=("indoor", "outdoor")),
        }),
    }, many=True),
    "thermal": Section({
        "ambient_c": Field(float, 25.0, -50.0, 80.0),
        "backend": Field(str, "auto", choices=("auto", "raycast", "render")),
        "camera": Field("table", {}),  # ThermalCameraConfig fields, e.g. frame_rate_hz
    }),
    "objects": Section({
        "kind": Field(str, required=True, choices=THERMAL_OBJECT_KINDS),
        "name": Field(str, required=True),
        "x_m": Field(float, required=True, minimum=-50.0, maximum=50.0),
        "y_m": Field(float, required=True, minimum=-50.0, maximum=50.0),
        "z_m": Field(float, 0.0, -1.0, 20.0),  # ceiling mount height for lamps, centre of air
        "yaw_deg": Field(float, 0.0, -360.0, 360.0),
        "params": Field("table", {}),  # the kind's parameters (temperatures in C, ...)
    }, many=True),
    "imu": Section({
        "model": Field(str, "mems", choices=("mems", "ideal")),
        "params": Field("table", {}),
    }),
    "outputs": Section({
        "plot": Field(bool, True),
        "video": Field(bool, True),  # thermal frames as a PNG mosaic and an MP4
    }),
})


@dataclasses.dataclass(frozen=True)
class Scenario:
    """A validated scenario: the raw table with defaults, plus where it came from."""

    path: Path
    data: dict[str, Any]

    @property
    def name(self) -> str:
        return self.data["name"] or self.path.stem

    @property
    def duration_s(self) -> float:
        return self.data["duration_s"]

    @property
    def seed(self) -> int:
        return self.data["seed"]

    def build_arena(self) -> InsectArena:
        a = self.data["arena"]
        ramp = a["ramp"]
        return InsectArena(
            size_m=tuple(a["size_m"]), wall_height_m=a["wall_height_m"],
            floor_friction=a["floor_friction"], wall_friction=a["wall_friction"],
            boxes=tuple(Box(**b) for b in a["boxes"]),
            ramp=Ramp(**ramp) if ramp["length_m"] > 0 else None)

    def build_thermal_world(self, arena: InsectArena) -> ThermalScene:
        """Add the scenario's thermal objects to the arena (before compiling); their registry.

        Placement is checked against the arena and its walls and boxes; errors name the key.
        """
        where = str(self.path)
        scene = checked(where, "thermal.ambient_c",
                        lambda: ThermalScene(self.data["thermal"]["ambient_c"]))
        sx, sy = self.data["arena"]["size_m"]
        bounds = ((-sx / 2, sx / 2), (-sy / 2, sy / 2))
        solids = {g.name: thermal_box_of(g) for g in arena.walls + arena.boxes}
        objects = []
        for i, o in enumerate(self.data["objects"]):
            key = f"objects[{i}]"
            obj = checked(where, key, lambda o=o: add_thermal_object(
                arena.mjcf_model, o["kind"], o["name"], (o["x_m"], o["y_m"], o["z_m"]),
                math.radians(o["yaw_deg"]), **o["params"]))
            checked(where, key, lambda obj=obj: validate_placement(obj, bounds, solids))
            for j, other in enumerate(objects):
                if obj.solid and other.solid and box_overlap_m(obj.bounds, other.bounds) > 1e-3:
                    raise ScenarioError(f"{where}: key '{key}': thermal object {obj.name!r} "
                                        f"overlaps objects[{j}] {other.name!r}; allowed: "
                                        f"solid objects apart (they may touch)")
            checked(where, key, lambda obj=obj: scene.add(obj))
            objects.append(obj)
        check_thermal_clearance(self.path, self.data, objects)
        return scene

    def placements(self) -> list[InsectPlacement]:
        return [InsectPlacement(name=i["name"], x_m=i["x_m"], y_m=i["y_m"],
                                yaw_deg=i["yaw_deg"], backpack_mass_kg=i["backpack_mass_kg"],
                                foot_friction=i["foot_friction"])
                for i in self.data["insects"]]

    def cpg_inputs(self) -> list[CpgInput]:
        return [CpgInput(**i["cpg"]) for i in self.data["insects"]]

    def profiles(self) -> list[InsectProfile]:
        """Each insect's individual: from its profile file, else from the cohort."""
        out = []
        for i, insect in enumerate(self.data["insects"]):
            index = insect["profile"] if insect["profile"] >= 0 else i
            where = f"{self.path}: key 'insects[{i}].profile'"
            if insect["profile_file"]:
                pool = checked(str(self.path), f"insects[{i}].profile_file",
                               lambda f=insect["profile_file"]: load_profiles(Path(f)))
            else:
                pool = cohort(index + 1, insect["cohort_seed"])
            if index >= len(pool):
                raise ScenarioError(f"{where} = {index} is out of range; allowed: 0.."
                                    f"{len(pool) - 1}")
            out.append(pool[index])
        return out


def resolve(name_or_path: str) -> Path:
    """A scenario name (a file in scenarios/) or a path to a TOML file."""
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        if not path.is_file():
            raise ScenarioError(f"{path}: no such scenario file")
        return path
    candidate = SCENARIO_DIR / f"{name_or_path.replace('-', '_')}.toml"
    if not candidate.is_file():
        names = sorted(p.stem.replace("_", "-") for p in SCENARIO_DIR.glob("*.toml"))
        raise ScenarioError(f"unknown scenario '{name_or_path}'; allowed: {', '.join(names)}")
    return candidate


def load(name_or_path: str, schema: Section = SCHEMA) -> Scenario:
    """Read and validate a scenario; raises ScenarioError with a one-line message."""
    path = resolve(name_or_path)
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError as err:
        raise ScenarioError(f"{path}: not a UTF-8 text file (byte {err.start}: "
                            f"{err.object[err.start:err.start + 1]!r}); TOML files are UTF-8"
                            ) from None
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(f"{path}: not valid TOML: {err}") from None
    except OSError as err:
        raise ScenarioError(f"{path}: cannot read: {err.strerror}") from None
    data = validate(str(path), raw, schema)
    if not data["insects"]:
        raise ScenarioError(f"{path}: key 'insects': at least one [[insects]] table is needed")
    half = [s / 2 for s in data["arena"]["size_m"]]
    for i, insect in enumerate(data["insects"]):
        if abs(insect["x_m"]) >= half[0] or abs(insect["y_m"]) >= half[1]:
            raise ScenarioError(f"{path}: key 'insects[{i}].x_m/y_m' = "
                                f"({insect['x_m']}, {insect['y_m']}) is outside the arena; "
                                f"allowed: |x| < {half[0]}, |y| < {half[1]}")
    for i, insect in enumerate(data["insects"]):
        kind = insect["controller"]["kind"]
        if kind in ("waypoints", "oven_tracking") and not insect["tracking"]:
            raise ScenarioError(f"{path}: key 'insects[{i}].tracking': the {kind} "
                                f"controller needs external tracking; allowed: true")
        if (kind.startswith("oven_") or kind == "search") and not insect["camera"]:
            raise ScenarioError(f"{path}: key 'insects[{i}].camera': the {kind} "
                                f"controller needs the thermal camera; allowed: true")
        if insect["profile_file"] and not Path(insect["profile_file"]).is_file():
            raise ScenarioError(f"{path}: key 'insects[{i}].profile_file': no such file "
                                f"{insect['profile_file']!r}")
    names = [i["name"] for i in data["insects"]]
    for i, name in enumerate(names):
        if not NAME_PATTERN.fullmatch(name):
            raise ScenarioError(f"{path}: key 'insects[{i}].name' = {name!r} is not allowed; "
                                f"allowed: letters, digits, '_' and '-' (1-64; it names files)")
    if len(set(names)) != len(names):
        raise ScenarioError(f"{path}: key 'insects[].name': names must be unique, got {names}")
    validate_camera_table(str(path), data["thermal"]["camera"], "thermal.camera.")
    checked(str(path), "thermal.camera",
            lambda: ThermalCameraConfig.from_mapping(data["thermal"]["camera"]))
    checked(str(path), "imu.params", lambda: ImuParams.from_dict(data["imu"]["params"]))
    check_placements(path, data)
    return Scenario(path, data)
