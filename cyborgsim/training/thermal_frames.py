"""Labelled thermal frames for the on-board human classifier (Phase III, SPEC section 4).

Every sample is one frame exactly as :meth:`ThermalCamera.capture` gives it to the backpack
(ray-cast optics, blur, fixed pattern, temporal noise) with its metadata. A *scene* is one
target object (or none) at the world origin, facing +x, an optional occluder, a floor and a
camera rig; it is compiled once (about 15 ms) and ``frames_per_scene`` frames are taken from
slightly different camera poses (the rig is a mocap body, moved for free).

Targets (class ``person``): ``person_seated``, ``person_standing``, ``person_lying`` (as under
rubble). Class ``other``: ``oven``, ``laptop`` (on a table or on the floor), ``ceiling_lamp``,
``ac_unit``, ``warm_air_patch``, ``warm_wall``, ``box`` and ``empty`` scenes. Half of the scenes
hold a person.

Geometry. The camera stands at horizontal distance ``distance_m`` from the target's nearest
point (the nearest point of its footprint, as in the blob study), seen from direction
``facing_deg`` (0: in front of the target, +-90: side-on, 180: from behind), with the target's
footprint centre at bearing ``bearing_deg`` from the optical axis (positive to the left). Camera
height above the floor, pitch and roll are drawn from a physics walk (:func:`gait_camera_poses`:
the backpack camera of a hexapod walking with random CPG commands in ``PhysicsWorld``), so they
are those a walking insect really has. An occluder (a box of rubble/furniture, or a wall edge)
stands between camera and target in ``occluder_share`` of the scenes; ``occlusion`` is the share
of the target's visible pixels it hides (from the ray cast, ground truth for evaluation only).
Targets that leave the frame edge are kept (bearings run past the 45 deg half field of view);
frames where a solid target covers less than one pixel are redrawn.

Temperatures. :class:`DataRanges` holds every range, with reasons; :data:`TRAINING_RANGES` are
the documented training ranges (indoor ambient 20-30 C, outdoor 28-29 C at night with a cold
sky), :data:`SHIFTED_RANGES` the shifted domain (ambient, clothing and sensor noise outside
them). Clothing surfaces lie between skin and air (ISO 7730 clothing temperature):
``ambient + share * (skin - ambient)``.

Deterministic per seed: scene ``i`` of seed ``s`` draws from ``SeedSequence(s, spawn_key=(i,))``
and the walk of the camera poses from the seed too, so a data set depends only on (seed, ranges,
number of scenes).
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

import mujoco
import numpy as np
from dm_control import mjcf

from controllers.blob import detect_blob, thermal_info_pct
from cyborgsim.sensors.camera_rig import CAMERA_XYAXES
from cyborgsim.sensors.thermal_camera import ThermalCamera, ThermalCameraConfig
from cyborgsim.worlds.thermal.objects import add_thermal_object
from cyborgsim.worlds.thermal.scene import ThermalScene

PERSON_KINDS: tuple[str, ...] = ("person_seated", "person_standing", "person_lying")
OTHER_KINDS: tuple[str, ...] = ("oven", "laptop", "ceiling_lamp", "ac_unit", "warm_air_patch",
                                "warm_wall", "box", "empty")
TARGET = "target"
OCCLUDER = "occluder"
RIG = "rig"
FAR_AWAY_M = (1.0e4, 1.0e4, 0.0)  # beyond the camera's far clip: hides a body from rays
MAX_SCENE_DRAWS = 10  # placements tried per scene before giving up on it
TRIES_PER_FRAME = 5  # camera poses tried per frame of a placement

Interval = tuple[float, float]


@dataclass(frozen=True)
class DataRanges:
    """Ranges (uniform draws) of a data set; temperatures in C, differences in K, m, deg.

    Fields given as tuples of intervals draw from their union (weighted by length), so the
    shifted domain can lie on both sides of the training range.
    """

    # Ambient air: indoors 20-30 C, outdoors at night 28-29 C (SPEC section 4 / the issue).
    ambient_indoor_c: tuple[Interval, ...] = ((20.0, 30.0),)
    ambient_outdoor_c: tuple[Interval, ...] = ((28.0, 29.0),)
    outdoor_share: float = 0.25
    # What rays that hit nothing see: a ceiling slightly warmer or cooler than the air
    # (stratification) indoors; outdoors a clear night sky, 5-20 K below the air.
    ceiling_offset_k: Interval = (-1.0, 2.0)
    sky_below_ambient_k: Interval = (5.0, 20.0)
    floor_offset_k: Interval = (-1.0, 1.0)
    # People: mean skin 32-35.5 C (ISO 9886; never below ambient + 1 K, sweating), hands
    # 0.5-2.5 K cooler (Webb 1992), clothing share of the skin-air difference 0.35-0.75
    # (0.5-1 clo, ISO 7730), trousers 0.05-0.2 lower share, shoes 0.5-3 K above ambient.
    skin_c: Interval = (32.0, 35.5)
    hands_below_skin_k: Interval = (0.5, 2.5)
    clothing_share: tuple[Interval, ...] = ((0.35, 0.75),)
    trousers_share_drop: Interval = (0.05, 0.2)
    shoes_above_ambient_k: Interval = (0.5, 3.0)
    # Hot objects (SPEC sections 3, 4: oven 28-50 C; lamps and AC units hotter than people).
    oven_c: Interval = (28.0, 50.0)
    laptop_base_c: Interval = (30.0, 42.0)
    laptop_screen_c: Interval = (27.0, 34.0)
    lamp_c: Interval = (40.0, 70.0)
    lamp_shade_below_k: Interval = (5.0, 20.0)
    ceiling_height_m: Interval = (2.4, 3.0)
    ac_housing_c: Interval = (35.0, 50.0)
    ac_grille_above_k: Interval = (2.0, 8.0)
    patch_c: Interval = (29.0, 35.0)  # warm air inside the human range (SPEC section 4)
    patch_opacity: Interval = (0.3, 0.8)
    warm_wall_above_ambient_k: Interval = (2.0, 10.0)  # sun-warmed wall, wall by a radiator
    box_above_ambient_k: Interval = (0.0, 8.0)  # a crate in the sun, warm electronics inside
    # Sensor: NETD 140-150 mK (datasheet); fixed pattern 0.1-0.2 K around the camera
    # model's 0.15 K default.
    netd_k: tuple[Interval, ...] = ((0.14, 0.15),)
    fixed_pattern_sd_k: tuple[Interval, ...] = ((0.1, 0.2),)
    # Geometry: distances 0.3-5 m drawn log-uniformly (close range, where Phase III runs,
    # gets more frames), bearings past the 45 deg half field of view (frame-edge cuts).
    distance_m: Interval = (0.3, 5.0)
    bearing_deg: Interval = (-50.0, 50.0)
    occluder_share: float = 0.3


TRAINING_RANGES = DataRanges()
SHIFTED_RANGES = DataRanges(
    ambient_indoor_c=((14.0, 19.0), (31.0, 35.0)),
    ambient_outdoor_c=((25.0, 27.0), (30.0, 32.0)),
    clothing_share=((0.1, 0.3), (0.8, 0.95)),
    netd_k=((0.25, 0.45),),
    fixed_pattern_sd_k=((0.3, 0.5),),
)


@dataclass
class ThermalDataset:
    """Frames (N, 32, 32) in C, labels (1 = person), blob centres and per-frame metadata."""

    frames_c: np.ndarray
    labels: np.ndarray
    blob_uv: np.ndarray  # (N, 2) int, 1-based (u, v) from controllers.blob.detect_blob
    meta: list[dict]
    seed: int
    ranges: DataRanges
    generation_s: float = 0.0
    info: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.meta)

    def subset(self, index: np.ndarray) -> ThermalDataset:
        """The frames at ``index`` (array of ints or a boolean mask)."""
        idx = np.flatnonzero(index) if np.asarray(index).dtype == bool else np.asarray(index)
        return ThermalDataset(self.frames_c[idx], self.labels[idx], self.blob_uv[idx],
                              [self.meta[i] for i in idx], self.seed, self.ranges,
                              self.generation_s, dict(self.info))

    def column(self, key: str) -> np.ndarray:
        """One metadata field of every frame (None -> NaN for numbers)."""
        values = [m[key] for m in self.meta]
        if all(isinstance(x, int | float) or x is None for x in values):
            return np.array([np.nan if x is None else x for x in values], dtype=np.float64)
        return np.array(values, dtype=object)


# ----------------------------------------------------------------------------- gait poses
@functools.lru_cache(maxsize=8)
def gait_camera_poses(seed: int, walk_s: float = 30.0, sample_hz: float = 20.0) -> np.ndarray:
    """Backpack-camera poses of a walking insect: rows (height above the floor m, pitch rad
    nose-down positive, roll rad right-side-down positive), sampled at ``sample_hz``.

    One cockroach walks ``walk_s`` s on a flat floor in ``PhysicsWorld`` with piecewise
    constant random CPG commands (new every 0.5 s: 3-9 steps/s, side amplitudes 0.5-1.5, so it
    walks straight and turns); the thermal camera's pose is read from the physics. Cached per
    process (about 1 s to compute).
    """
    from cyborgsim.body.cpg import CpgInput
    from cyborgsim.worlds.arenas import InsectArena
    from cyborgsim.worlds.physics import InsectPlacement, PhysicsWorld, quat_to_euler_zyx

    world = PhysicsWorld(InsectArena(size_m=(20.0, 20.0), wall_height_m=0.05),
                         [InsectPlacement()])
    world.settle(0.5)
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(1_000_003,)))
    cam = world.handles[0].camera_id
    every = max(1, round(1.0 / (sample_hz * world.control_timestep_s)))
    steps = round(walk_s / world.control_timestep_s)
    poses, quat = [], np.empty(4)
    for k in range(steps):
        if k % 50 == 0:
            cmd = CpgInput(rng.uniform(3.0, 9.0), rng.uniform(0.5, 1.5), rng.uniform(0.5, 1.5))
        world.step([cmd])
        if k % every == 0 and k * world.control_timestep_s >= 1.0:  # skip the start-up
            rot = world.data.cam_xmat[cam].reshape(3, 3)
            # camera axes: x = image right = body -y, y = image up = body +z, -z = forward
            body = np.column_stack([-rot[:, 2], -rot[:, 0], rot[:, 1]])
            mujoco.mju_mat2Quat(quat, body.reshape(-1))
            _, pitch, roll = quat_to_euler_zyx(quat)
            ground = world.arena.ground_height_m(*world.data.cam_xpos[cam][:2])
            poses.append((float(world.data.cam_xpos[cam][2] - ground), pitch, roll))
    out = np.array(poses)
    out.setflags(write=False)
    return out


# ----------------------------------------------------------------------------- drawing
def _uniform(rng: np.random.Generator, interval: Interval) -> float:
    return float(rng.uniform(*interval))


def _union(rng: np.random.Generator, intervals: tuple[Interval, ...]) -> float:
    lengths = np.array([hi - lo for lo, hi in intervals])
    k = int(rng.choice(len(intervals), p=lengths / lengths.sum()))
    return _uniform(rng, intervals[k])


def _facing_deg(rng: np.random.Generator, kind: str) -> float:
    """Direction the camera sees the target from: facing, side-on or (people) from behind."""
    if kind == "warm_wall":
        return float(rng.uniform(-60.0, 60.0))
    x = rng.uniform()
    if x < 0.4:
        return float(rng.uniform(-30.0, 30.0))
    if x < 0.8:
        return float(rng.choice([-1.0, 1.0]) * rng.uniform(60.0, 120.0))
    return float(rng.uniform(150.0, 210.0))


@dataclass(frozen=True)
class _Setting:
    """Temperatures and parameters of one scene."""

    ambient_c: float
    outdoor: bool
    background_c: float
    floor_c: float
    params: dict
    posture: str | None
    netd_k: float
    fixed_pattern_sd_k: float


def _draw_setting(rng: np.random.Generator, kind: str, r: DataRanges) -> _Setting:
    outdoor = bool(rng.uniform() < r.outdoor_share)
    ambient = _union(rng, r.ambient_outdoor_c if outdoor else r.ambient_indoor_c)
    background = ambient - _uniform(rng, r.sky_below_ambient_k) if outdoor else (
        ambient + _uniform(rng, r.ceiling_offset_k))
    floor = ambient + _uniform(rng, r.floor_offset_k)
    params: dict = {}
    posture = None
    if kind in PERSON_KINDS:
        posture = kind.removeprefix("person_")
        skin = max(_uniform(rng, r.skin_c), ambient + 1.0)
        share = _union(rng, r.clothing_share)
        trousers_share = max(share - _uniform(rng, r.trousers_share_drop), 0.0)
        params = {
            "skin_c": skin,
            "hands_c": skin - _uniform(rng, r.hands_below_skin_k),
            "clothing_c": ambient + share * (skin - ambient),
            "trousers_c": ambient + trousers_share * (skin - ambient),
            "shoes_c": ambient + _uniform(rng, r.shoes_above_ambient_k),
        }
    elif kind == "oven":
        params = {"surface_c": _uniform(rng, r.oven_c)}
    elif kind == "laptop":
        params = {"base_c": _uniform(rng, r.laptop_base_c),
                  "screen_c": _uniform(rng, r.laptop_screen_c)}
    elif kind == "ceiling_lamp":
        lamp = _uniform(rng, r.lamp_c)
        params = {"lamp_c": lamp, "shade_c": lamp - _uniform(rng, r.lamp_shade_below_k),
                  "drop_m": float(rng.uniform(0.1, 0.6))}
    elif kind == "ac_unit":
        housing = _uniform(rng, r.ac_housing_c)
        params = {"housing_c": housing, "grille_c": housing + _uniform(rng, r.ac_grille_above_k)}
    elif kind == "warm_air_patch":
        params = {"temperature_c": _uniform(rng, r.patch_c),
                  "peak_opacity": _uniform(rng, r.patch_opacity),
                  "radii_m": (float(rng.uniform(0.3, 0.7)), float(rng.uniform(0.3, 0.7)),
                              float(rng.uniform(0.2, 0.5)))}
    elif kind == "warm_wall":
        params = {"size_m": (float(rng.uniform(0.1, 0.2)), float(rng.uniform(1.5, 4.0)),
                             float(rng.uniform(2.0, 2.6))),
                  "temperature_c": ambient + _uniform(rng, r.warm_wall_above_ambient_k),
                  "material": "painted_wall"}
    elif kind == "box":
        params = {"size_m": tuple(float(s) for s in rng.uniform(0.3, 0.8, 3)),
                  "temperature_c": ambient + _uniform(rng, r.box_above_ambient_k),
                  "material": "painted_wall"}
    return _Setting(ambient, outdoor, background, floor, params, posture,
                    _union(rng, r.netd_k), _union(rng, r.fixed_pattern_sd_k))


# ----------------------------------------------------------------------------- one scene
@dataclass
class _Scene:
    model: mujoco.MjModel
    data: mujoco.MjData
    camera: ThermalCamera
    camera_xy: np.ndarray  # nominal camera position (m)
    target_geoms: np.ndarray  # geoms of the target proper (no chair, no table)
    footprint: tuple[np.ndarray, np.ndarray] | None  # (lo, hi) in x, y at the origin
    centre_xy: np.ndarray
    occluder_body: int
    occluder: str


def _build_scene(rng: np.random.Generator, kind: str, setting: _Setting, distance_m: float,
                 facing_rad: float, occluder: str, r: DataRanges) -> _Scene:
    """Compile one scene: the target at the origin, the camera rig ``distance_m`` from its
    footprint seen from ``facing_rad``, the occluder between them."""
    root = mjcf.RootElement(model="classifier_scene")
    root.worldbody.add("geom", name="floor", type="plane", size=[0, 0, 0.01],
                       contype=1, conaffinity=2)
    scene = ThermalScene(setting.ambient_c, background_c=setting.background_c)
    scene.set_surface("floor", temperature_c=setting.floor_c, material="concrete")
    target_parts: list[str] = []
    footprint, centre = None, np.zeros(2)
    if kind != "empty":
        object_kind = "box" if kind == "warm_wall" else kind
        z = 0.0
        if kind == "ceiling_lamp":
            z = _uniform(rng, r.ceiling_height_m)
        elif kind == "warm_air_patch":
            z = float(rng.uniform(setting.params["radii_m"][2], 1.0))
        elif kind == "laptop" and rng.uniform() < 0.5:
            z = float(rng.uniform(0.45, 0.75))
            scene.add(add_thermal_object(root, "box", "table", (0.0, 0.0, 0.0),
                                         size_m=(0.6, 0.8, z), material="wood"))
        obj = scene.add(add_thermal_object(root, object_kind, TARGET, (0.0, 0.0, z),
                                           **setting.params))
        target_parts = [p.part for p in obj.parts if not p.part.startswith(("chair", "rod"))]
        b = obj.bounds
        centre = np.array(b.center_m[:2])
        footprint = (centre - np.array(b.half_size_m[:2]), centre + np.array(b.half_size_m[:2]))
    camera_xy = _camera_xy(distance_m, facing_rad, centre, footprint)
    if occluder != "none":
        _add_occluder(root, scene, rng, occluder, camera_xy, centre, footprint)
    body = root.worldbody.add("body", name=RIG, mocap=True, pos=[*camera_xy, 0.02])
    body.add("camera", name=f"{RIG}_camera", xyaxes=list(CAMERA_XYAXES), fovy=90.0)
    # Plain MuJoCo compile of the MJCF text: a dm_control Physics costs more than the frames.
    model = mujoco.MjModel.from_xml_string(root.to_xml_string())
    data = mujoco.MjData(model)
    cfg = ThermalCameraConfig(netd_k=setting.netd_k, fixed_pattern_sd_k=setting.fixed_pattern_sd_k)
    camera = ThermalCamera(scene, f"{RIG}_camera", cfg, backend="raycast",
                           rng=np.random.default_rng(rng.integers(2**63)),
                           camera_seed=int(rng.integers(2**31)))
    geoms = np.array([scene.geom_id(model, f"{TARGET}_{p}") for p in target_parts], dtype=int)
    occ_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, OCCLUDER)
    return _Scene(model, data, camera, camera_xy, geoms, footprint, centre, occ_body, occluder)


def _add_occluder(root: mjcf.RootElement, scene: ThermalScene, rng: np.random.Generator,
                  occluder: str, camera_xy: np.ndarray, centre: np.ndarray,
                  footprint: tuple[np.ndarray, np.ndarray] | None) -> None:
    """An ambient-temperature box (rubble, furniture) or wall panel between camera and target,
    offset sideways so it hides part of the target."""
    to_target = centre - camera_xy
    gap = (_footprint_distance(camera_xy, *footprint) if footprint is not None
           else float(np.linalg.norm(to_target)))
    heading = math.atan2(to_target[1], to_target[0])
    along = np.array([math.cos(heading), math.sin(heading)])
    side = np.array([-along[1], along[0]])
    if occluder == "box":
        depth = float(rng.uniform(0.1, min(0.4, 0.5 * gap)))
        size = (depth, float(rng.uniform(0.3, 0.8)), float(rng.uniform(0.15, 0.9)))
        lateral = float(rng.uniform(-0.5, 0.5)) * size[1]
    else:
        depth = float(rng.uniform(0.05, min(0.15, 0.5 * gap)))
        size = (depth, 1.5, float(rng.uniform(2.0, 2.6)))
        lateral = float(rng.choice([-1.0, 1.0])) * (size[1] / 2.0 + float(rng.uniform(-0.4, 0.3)))
    s = float(rng.uniform(0.25, 0.75))
    pos_xy = camera_xy + along * (0.1 + s * (gap - 0.1 - depth) + depth / 2.0) + side * lateral
    scene.add(add_thermal_object(root, "box", OCCLUDER, (*pos_xy, 0.0), yaw_rad=heading,
                                 size_m=size, material="painted_wall"))


def _footprint_distance(point: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    """Horizontal distance (m) from ``point`` to the axis-aligned footprint [lo, hi]."""
    return float(np.linalg.norm(np.maximum(np.maximum(lo - point, point - hi), 0.0)))


def _camera_xy(distance_m: float, facing_rad: float, centre: np.ndarray,
               footprint: tuple[np.ndarray, np.ndarray] | None) -> np.ndarray:
    """Camera position at ``distance_m`` from the footprint, seen from ``facing_rad``."""
    direction = np.array([math.cos(facing_rad), math.sin(facing_rad)])
    if footprint is None:
        return centre + direction * distance_m
    lo, hi = footprint
    reach = distance_m + float(np.max(hi - lo))
    for _ in range(20):  # distance to the footprint grows 1:1 with reach once outside it
        gap = _footprint_distance(centre + direction * reach, lo, hi)
        reach += distance_m - gap
        if abs(distance_m - gap) < 1e-6:
            break
    return centre + direction * reach


def _set_camera(sc: _Scene, xy: np.ndarray, height_m: float, yaw: float, pitch: float,
                roll: float) -> None:
    mocap = sc.model.body_mocapid[mujoco.mj_name2id(sc.model, mujoco.mjtObj.mjOBJ_BODY, RIG)]
    q = np.empty(4)
    qz = np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
    qy = np.array([math.cos(pitch / 2), 0.0, math.sin(pitch / 2), 0.0])
    qx = np.array([math.cos(roll / 2), math.sin(roll / 2), 0.0, 0.0])
    qzy = np.empty(4)
    mujoco.mju_mulQuat(qzy, qz, qy)
    mujoco.mju_mulQuat(q, qzy, qx)
    sc.data.mocap_pos[mocap] = (xy[0], xy[1], height_m)
    sc.data.mocap_quat[mocap] = q
    mujoco.mj_forward(sc.model, sc.data)


def _visible_px(sc: _Scene) -> tuple[float, bool]:
    """Pixel-equivalent coverage of the target and whether it touches the frame edge."""
    cov = sc.camera.coverage(sc.model, sc.data, sc.target_geoms)
    edge = bool(cov[0].any() or cov[-1].any() or cov[:, 0].any() or cov[:, -1].any())
    return float(cov.sum()), edge


def _hidden_share(sc: _Scene, visible: float) -> float:
    """Share of the target's pixels the occluder hides (occluder moved out and back)."""
    if sc.occluder_body < 0:
        return 0.0
    saved = sc.model.body_pos[sc.occluder_body].copy()
    sc.model.body_pos[sc.occluder_body] = FAR_AWAY_M
    mujoco.mj_forward(sc.model, sc.data)
    unoccluded, _ = _visible_px(sc)
    sc.model.body_pos[sc.occluder_body] = saved
    mujoco.mj_forward(sc.model, sc.data)
    return 0.0 if unoccluded <= 0.0 else float(max(0.0, 1.0 - visible / unoccluded))


def _scene_frames(seed: int, index: int, r: DataRanges, frames_per_scene: int,
                  poses: np.ndarray, distance_m: Interval | None
                  ) -> list[tuple[np.ndarray, tuple[int, int], dict]]:
    """Frames of scene ``index``: (frame C, blob (u, v), metadata)."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index,)))
    person = bool(rng.uniform() < 0.5)
    kind = str(rng.choice(PERSON_KINDS if person else OTHER_KINDS))
    setting = _draw_setting(rng, kind, r)
    out: list[tuple[np.ndarray, tuple[int, int], dict]] = []
    for _ in range(MAX_SCENE_DRAWS):  # a ceiling lamp seen from close by is out of view
        out += _placement_frames(rng, r, kind, person, setting, frames_per_scene - len(out),
                                 poses, distance_m)
        if len(out) == frames_per_scene:
            break
    return [(f, uv, {"scene": index, **m}) for f, uv, m in out]


def _placement_frames(rng: np.random.Generator, r: DataRanges, kind: str, person: bool,
                      setting: _Setting, n_frames: int, poses: np.ndarray,
                      distance_m: Interval | None
                      ) -> list[tuple[np.ndarray, tuple[int, int], dict]]:
    """Up to ``n_frames`` frames of one placement (distance, facing, occluder) of a scene."""
    d_lo, d_hi = distance_m or r.distance_m
    distance = float(math.exp(rng.uniform(math.log(d_lo), math.log(d_hi))))
    facing = _facing_deg(rng, kind)
    occluder = "none"
    solid = kind not in ("empty", "warm_air_patch")
    if solid and distance >= 0.6 and rng.uniform() < r.occluder_share:
        occluder = str(rng.choice(["box", "wall"]))
    sc = _build_scene(rng, kind, setting, distance, math.radians(facing), occluder, r)
    centre, footprint = sc.centre_xy, sc.footprint
    out = []
    tries = 0
    while len(out) < n_frames and tries < TRIES_PER_FRAME * n_frames:
        tries += 1
        height, pitch, roll = poses[int(rng.integers(len(poses)))]
        bearing = _uniform(rng, r.bearing_deg)
        xy = sc.camera_xy + rng.normal(0.0, 0.02, 2)  # a step or two of the walk
        to_centre = centre - xy
        yaw = math.atan2(to_centre[1], to_centre[0]) - math.radians(bearing)
        _set_camera(sc, xy, float(height), yaw, float(pitch), float(roll))
        visible, edge, hidden = 0.0, False, 0.0
        if solid:
            visible, edge = _visible_px(sc)
            if visible < 1.0:
                continue  # the target is out of view or hidden: draw another pose
            if sc.occluder != "none":
                hidden = _hidden_share(sc, visible)
        t_s = float(rng.uniform(1.0, 4.0))  # warm-air patch at least half up (rise 2 s)
        frame = sc.camera.capture(sc.model, sc.data, t_s)
        blob = detect_blob(frame)
        if blob.found:
            uv = (int(blob.u), int(blob.v))
        else:  # no Laplacian minimum: take the hottest pixel (never seen in practice)
            row, col = np.unravel_index(int(np.argmax(frame)), frame.shape)
            uv = (int(col) + 1, int(row) + 1)
        nearest = (None if footprint is None
                   else _footprint_distance(xy, *footprint))
        out.append((frame, uv, {
            "class": "person" if person else "other",
            "kind": kind,
            "posture": setting.posture,
            "distance_m": nearest,
            "bearing_deg": None if kind == "empty" else bearing,
            "facing_deg": None if kind == "empty" else facing,
            "thermal_info_pct": thermal_info_pct(frame),
            "occluder": sc.occluder,
            "occlusion": hidden,
            "visible_px": visible,
            "touches_edge": edge,
            "ambient_c": setting.ambient_c,
            "outdoor": setting.outdoor,
            "background_c": setting.background_c,
            "netd_k": setting.netd_k,
            "fixed_pattern_sd_k": setting.fixed_pattern_sd_k,
            "camera_height_m": float(height),
            "camera_pitch_deg": math.degrees(pitch),
            "camera_roll_deg": math.degrees(roll),
            "blob_found": blob.found,
            "params": {k: list(v) if isinstance(v, tuple) else v
                       for k, v in setting.params.items()},
        }))
    sc.camera.close()
    return out


def generate_dataset(
    n_scenes: int,
    seed: int,
    ranges: DataRanges = TRAINING_RANGES,
    *,
    frames_per_scene: int = 2,
    distance_m: Interval | None = None,
    progress: Callable[[int, int, float], None] | None = None,
) -> ThermalDataset:
    """Generate ``n_scenes`` scenes (``frames_per_scene`` frames each) from ``seed``.

    distance_m: override of ``ranges.distance_m`` (e.g. a fixed test band). progress: called
    as ``progress(done_scenes, n_scenes, elapsed_s)`` after every scene.
    """
    if n_scenes < 1 or frames_per_scene < 1:
        raise ValueError("n_scenes and frames_per_scene must be >= 1")
    t0 = time.perf_counter()
    poses = gait_camera_poses(seed)
    frames, uvs, meta = [], [], []
    for i in range(n_scenes):
        for frame, uv, m in _scene_frames(seed, i, ranges, frames_per_scene, poses, distance_m):
            frames.append(frame)
            uvs.append(uv)
            meta.append(m)
        if progress is not None:
            progress(i + 1, n_scenes, time.perf_counter() - t0)
    labels = np.array([m["class"] == "person" for m in meta], dtype=np.int64)
    info = {
        "n_scenes": n_scenes,
        "frames_per_scene": frames_per_scene,
        "gait_pose_samples": len(poses),
        "gait_height_m_mean_sd": [float(poses[:, 0].mean()), float(poses[:, 0].std())],
        "gait_pitch_deg_mean_sd": [math.degrees(poses[:, 1].mean()),
                                   math.degrees(poses[:, 1].std())],
        "gait_roll_deg_mean_sd": [math.degrees(poses[:, 2].mean()),
                                  math.degrees(poses[:, 2].std())],
        "ranges": asdict(ranges),
    }
    return ThermalDataset(np.array(frames), labels, np.array(uvs, dtype=np.int64), meta, seed,
                          ranges, time.perf_counter() - t0, info)
