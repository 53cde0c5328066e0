"""Blob-detection accuracy and thermal information against distance (SPEC section 4).

Protocol: the camera stands on the floor, 20 mm high, ambient 25 C; a person, seated or
standing (``POSTURES``), faces it at distances 0.6 to 5.4 m in 0.6 m steps and at bearings
-30, -15, 0, 15, 30 deg across the field of view (positive = left of the optical axis). The
distance is measured two ways (``REFERENCES``): to the person's nearest point, the toes,
and to the front of the body (the torso), which for a seated person lies ~0.6 m behind the
toes and for a standing one ~0.08 m. At each distance ``frames_per_distance`` noisy frames
are taken, spread evenly over the bearings. The scene is static, so each position's
noise-free radiance image is rendered once and every frame is a fresh sensor read of it
(fixed pattern + temporal noise), exactly what ``ThermalCamera.capture`` does.

A detection is correct when the blob centre lies in the frame's hottest region. Segmentation
(of the noisy frame, after a 3x3 median to drop single-pixel noise): pixels at or above half
way from the frame's median to its maximum, and of those the 8-connected component holding
the hottest pixel. Also reported: how often the blob centre lies on a pixel that actually sees
the person (ground truth from the ray cast), the indoor thermal information (share of pixels
in 28-38 C) and the outdoor rule pass rate.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import cv2
import mujoco
import numpy as np
from dm_control import mjcf
from matplotlib.figure import Figure
from scipy import ndimage

from controllers.blob import Blob, detect_blob, outdoor_rule, thermal_info_pct
from cyborgsim.runs.interrupts import signals_deferred
from cyborgsim.runs.outputs import report_progress
from cyborgsim.sensors.camera_rig import add_camera_rig, set_rig_pose
from cyborgsim.sensors.thermal_camera import ThermalCamera, ThermalCameraConfig
from cyborgsim.studies.record import Option, Study, number, seed_option
from cyborgsim.worlds.thermal.objects import add_thermal_object
from cyborgsim.worlds.thermal.scene import ThermalScene

DISTANCES_M: tuple[float, ...] = tuple(round(0.6 * k, 1) for k in range(1, 10))
POSTURES: tuple[str, ...] = ("seated", "standing")
REFERENCES: tuple[str, ...] = ("toes", "body")
BEARINGS_DEG: tuple[float, ...] = (-30.0, -15.0, 0.0, 15.0, 30.0)
CAMERA_HEIGHT_M = 0.02
RIG = "rig"


def hottest_region(frame_c: np.ndarray) -> np.ndarray:
    """Boolean mask of the frame's hottest region (see the module docstring)."""
    smooth = cv2.medianBlur(frame_c.astype(np.float32), 3)
    background, peak = float(np.median(smooth)), float(smooth.max())
    hot = smooth >= background + 0.5 * (peak - background)
    labels, _ = ndimage.label(hot, structure=np.ones((3, 3), dtype=int))
    hottest = np.unravel_index(int(np.argmax(smooth)), smooth.shape)
    return labels == labels[hottest]


def _build(ambient_c: float, posture: str) -> tuple[mujoco.MjModel, mujoco.MjData,
                                                   ThermalScene, dict[str, float], np.ndarray]:
    """The scene with one person (``person_<posture>``) facing +x at the origin; returns the
    model, data, thermal scene, the x (m) of each distance reference, and the person's geoms
    (the chair excluded)."""
    root = mjcf.RootElement(model="blob_study")
    root.worldbody.add("geom", name="floor", type="plane", size=[0, 0, 0.01],
                       contype=1, conaffinity=2)
    scene = ThermalScene(ambient_c)
    scene.set_surface("floor", material="concrete")
    person = scene.add(add_thermal_object(root, f"person_{posture}", "person", (0.0, 0.0, 0.0)))
    add_camera_rig(root, RIG, (1.0, 0.0, CAMERA_HEIGHT_M), math.pi)
    model = mjcf.Physics.from_mjcf_model(root).model.ptr
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    torso = scene.geom_id(model, "person_torso")  # a box facing +x
    fronts = {"toes": person.bounds.center_m[0] + person.bounds.half_size_m[0],
              "body": float(data.geom_xpos[torso][0] + model.geom_size[torso][0])}
    body_parts = [p.part for p in person.parts if not p.part.startswith("chair")]
    person_geoms = np.array([scene.geom_id(model, f"person_{p}") for p in body_parts])
    return model, data, scene, fronts, person_geoms


def _plot_vs_distance(rows: list[dict], path: Path) -> None:
    fig = Figure(figsize=(13, 4.2))
    axes = fig.subplots(1, 3)
    conditions = dict.fromkeys((r["posture"], r["reference"]) for r in rows)
    for (posture, reference), color in zip(conditions, ("C0", "C1", "C2", "C3"), strict=False):
        sel = [r for r in rows if (r["posture"], r["reference"]) == (posture, reference)]
        d = [r["distance_m"] for r in sel]
        style = "-" if reference == "toes" else "--"
        label = f"{posture}, to the {reference}"
        axes[0].plot(d, [100 * r["accuracy"] for r in sel], "o" + style, color=color,
                     label=f"{label}: in hottest region")
        axes[0].plot(d, [100 * r["person_hit_rate"] for r in sel], "x" + style, color=color,
                     alpha=0.5)
        axes[1].errorbar(d, [r["thermal_info_pct"] for r in sel],
                         yerr=[r["thermal_info_pct_sd"] for r in sel], fmt="o" + style,
                         color=color, capsize=3, label=label)
        axes[2].plot(d, [100 * r["outdoor_rule_pass_rate"] for r in sel], "o" + style,
                     color=color, label=label)
    axes[0].set_ylabel("blob detections (%): o in hottest region, x on the person")
    axes[0].set_ylim(0, 105)
    axes[1].axhline(0.8, color="grey", ls=":", label="Phase I->II 0.8 %")
    axes[1].axhline(4.9, color="grey", ls="-.", label="Phase II->III 4.9 %")
    axes[1].set_yscale("log")
    axes[1].set_ylabel("thermal information, 28-38 C (% of pixels)")
    axes[1].legend(fontsize=7)
    axes[2].set_ylabel("outdoor rule passed (%)")
    axes[2].set_ylim(-5, 105)
    axes[2].legend(fontsize=7)
    for ax in axes:
        ax.set_xlabel("distance to the person's toes (-) or body (--) (m)")
        ax.grid(alpha=0.3)
    fig.suptitle("Seated and standing person, camera 20 mm above the floor, ambient 25 C")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def _plot_examples(examples: dict[str, list[tuple[float, float, np.ndarray, Blob, np.ndarray]]],
                   path: Path) -> None:
    """One row of example frames per posture (distance to the toes)."""
    ncols = max(len(v) for v in examples.values())
    fig = Figure(figsize=(2.1 * ncols, 2.5 * len(examples) + 0.3))
    axes = fig.subplots(len(examples), ncols, squeeze=False)
    frames = [f for v in examples.values() for _, _, f, _, _ in v]
    vmax, vmin = max(float(f.max()) for f in frames), min(float(f.min()) for f in frames)
    for row, (posture, shots) in zip(axes, examples.items(), strict=True):
        for ax in row[len(shots):]:
            ax.set_axis_off()
        for ax, (dist, bearing, frame, blob, region) in zip(row, shots, strict=False):
            ax.imshow(frame, cmap="inferno", vmin=vmin, vmax=vmax,
                      extent=(0.5, frame.shape[1] + 0.5, frame.shape[0] + 0.5, 0.5))
            ax.contour(np.arange(1, frame.shape[1] + 1), np.arange(1, frame.shape[0] + 1),
                       region.astype(float), levels=[0.5], colors="cyan", linewidths=0.8)
            if blob.found:
                ax.plot(blob.u, blob.v, "+", color="lime", ms=10, mew=2)
            ax.set_title(f"{posture} {dist:.1f} m, {bearing:+.0f} deg", fontsize=8)
            ax.set_xticks([1, 16, 32])
            ax.set_yticks([1, 16, 32])
            ax.tick_params(labelsize=6)
    fig.suptitle(f"Example frames ({vmin:.1f}-{vmax:.1f} C; distance to the toes); + blob "
                 "(u, v), cyan: hottest region", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=130)


def run_blob_study(
    out_dir: Path,
    frames_per_distance: int = 200,
    seed: int = 0,
    *,
    ambient_c: float = 25.0,
    distances_m: tuple[float, ...] = DISTANCES_M,
    bearings_deg: tuple[float, ...] = BEARINGS_DEG,
    backend: str = "raycast",
    postures: tuple[str, ...] = POSTURES,
    references: tuple[str, ...] = REFERENCES,
) -> dict:
    """Run the protocol; write ``summary.json``, ``blob_vs_distance.png`` and
    ``example_frames.png`` to ``out_dir``; return the summary."""
    if frames_per_distance < len(bearings_deg):
        raise ValueError(
            f"frames_per_distance must be >= the number of bearings ({len(bearings_deg)})"
        )
    for name, given, allowed in (("posture", postures, POSTURES),
                                 ("reference", references, REFERENCES)):
        if not given or any(g not in allowed for g in given):
            raise ValueError(f"{name}s must be some of {allowed}, got {given!r}")
    t_start = time.perf_counter()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows: list[dict] = []
    examples: dict[str, list] = {}
    cameras: list[ThermalCamera] = []
    total = len(postures) * len(references) * len(distances_m)
    interrupted = False
    try:
        for posture in postures:
            model, data, scene, fronts, person_geoms = _build(ambient_c, posture)
            # the same seed per posture: its first reference repeats the same noise draws
            camera = ThermalCamera(scene, f"{RIG}_camera", ThermalCameraConfig(),
                                   backend=backend, rng=np.random.default_rng(seed),
                                   camera_seed=seed)
            cameras.append(camera)
            for reference in references:
                for k, dist in enumerate(distances_m):
                    row, example = _measure(camera, model, data, person_geoms,
                                            fronts[reference] + dist, bearings_deg,
                                            frames_per_distance, k)
                    rows.append({"posture": posture, "reference": reference,
                                 "distance_m": dist, **row})
                    if reference == references[0]:
                        examples.setdefault(posture, []).append((dist, *example))
                    report_progress("blob", len(rows), total, "distances")
    except KeyboardInterrupt:  # keep the finished distances
        interrupted = True
    with signals_deferred():
        return _write(out_dir, rows, examples, cameras, interrupted, t_start, ambient_c,
                      bearings_deg, frames_per_distance, seed)


def _measure(camera: ThermalCamera, model: mujoco.MjModel, data: mujoco.MjData,
             person_geoms: np.ndarray, camera_x_m: float, bearings_deg: tuple[float, ...],
             frames_per_distance: int, k: int) -> tuple[dict, tuple]:
    """The frames at one camera position (x in m, facing -x); returns the row's figures and
    one example (bearing, frame, blob, hottest region)."""
    radiance, coverage = [], []
    for bearing in bearings_deg:
        set_rig_pose(model, data, RIG, (camera_x_m, 0.0, CAMERA_HEIGHT_M),
                     math.pi - math.radians(bearing))
        radiance.append(camera.radiance_frame(model, data, 0.0))
        coverage.append(camera.coverage(model, data, person_geoms) > 0.0)
    correct = on_person = outdoor = 0
    info = []
    example = None
    for i in range(frames_per_distance):
        j = i % len(bearings_deg)
        frame = camera.read_sensor(radiance[j])
        blob = detect_blob(frame)
        region = hottest_region(frame)
        if blob.found:
            correct += bool(region[blob.v - 1, blob.u - 1])
            on_person += bool(coverage[j][blob.v - 1, blob.u - 1])
        outdoor += outdoor_rule(frame, blob).passed
        info.append(thermal_info_pct(frame))
        if i == k % len(bearings_deg):
            example = (bearings_deg[j], frame, blob, region)
    n = frames_per_distance
    return {
        "accuracy": correct / n,
        "person_hit_rate": on_person / n,
        "thermal_info_pct": float(np.mean(info)),
        "thermal_info_pct_sd": float(np.std(info)),
        "outdoor_rule_pass_rate": outdoor / n,
        "n_frames": n,
    }, example


def _write(out_dir: Path, rows: list[dict], examples: dict[str, list],
           cameras: list[ThermalCamera], interrupted: bool, t_start: float, ambient_c: float,
           bearings_deg: tuple[float, ...], frames_per_distance: int, seed: int) -> dict:
    """Write the summary and plots of the distances done."""
    if rows:
        _plot_vs_distance(rows, out_dir / "blob_vs_distance.png")
    if sum(len(v) for v in examples.values()) > 1:  # a single panel is no comparison
        _plot_examples(examples, out_dir / "example_frames.png")
    camera = cameras[0] if cameras else None
    summary = {
        "interrupted": interrupted,
        "protocol": {
            "ambient_c": ambient_c,
            "camera_height_m": CAMERA_HEIGHT_M,
            "person": "person_seated / person_standing facing the camera",
            "postures": sorted({r["posture"] for r in rows}, key=POSTURES.index),
            "distance_references": {"toes": "the person's nearest point (the toes)",
                                    "body": "the front of the torso"},
            "bearings_deg": list(bearings_deg),
            "frames_per_distance": frames_per_distance,
            "seed": seed,
            "backend": camera.backend_name if camera else None,
            "camera": camera.describe() if camera else None,
            "segmentation": "3x3 median, then pixels >= median + 0.5 * (max - median); the "
                            "8-connected component holding the hottest pixel",
        },
        "per_distance": rows,
        "runtime_s": time.perf_counter() - t_start,
    }
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    for c in cameras:
        c.close()
    return summary


STUDY = Study(
    "blob", "blob-detection accuracy and thermal information vs distance, seated and standing "
    "person, distance to the toes and to the body",
    (seed_option(), Option("frames", 200, "noisy frames per distance",
                           number(int, len(BEARINGS_DEG), 100000))),
    lambda out, o, runner: run_blob_study(out, frames_per_distance=o["frames"], seed=o["seed"]))
