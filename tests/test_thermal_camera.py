"""The HTPA32x32d camera model: image convention, physical temperatures, noise, backends."""

from __future__ import annotations

import itertools
import json
import math
import os
import subprocess
import sys
import textwrap

import mujoco
import numpy as np
import pytest
from dm_control import mjcf
from scipy.optimize import curve_fit
from scipy.special import j1

from controllers.blob import thermal_info_pct
from cyborgsim.bench.thermal import reference_scene
from cyborgsim.constants import REPO_ROOT
from cyborgsim.sensors.camera_backends import egl_selected
from cyborgsim.sensors.camera_rig import add_camera_rig, set_rig_pose
from cyborgsim.sensors.thermal_camera import (
    AIRY_SIGMA_PER_LAMBDA_N,
    MIN_FILTER_SIGMA_PX,
    ThermalCamera,
    ThermalCameraConfig,
    expected_temperature_c,
)
from cyborgsim.worlds.thermal.objects import add_thermal_object
from cyborgsim.worlds.thermal.scene import ThermalScene

# Noise-free. Its lens blur (diffraction at f/0.8, 0.04 px) is below the filter threshold, so
# its frames are the sharp pixel averages.
QUIET = ThermalCameraConfig(noise=False)


def _world(build, ambient_c: float = 25.0, rig_pos=(0.0, 0.0, 1.0), **scene_kw):
    """Compile a scene with a floor, what ``build(root, scene)`` adds, and a camera rig."""
    root = mjcf.RootElement()
    root.worldbody.add("geom", name="floor", type="plane", size=[0, 0, 0.01])
    scene = ThermalScene(ambient_c, **scene_kw)
    build(root, scene)
    add_camera_rig(root, "rig", rig_pos, 0.0)
    model = mjcf.Physics.from_mjcf_model(root).model.ptr
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data, scene


def _hot_sphere(pos, temperature_c=60.0, radius=0.05):
    def build(root, scene):
        root.worldbody.add("geom", name="ball", type="sphere", size=[radius], pos=list(pos))
        scene.set_surface("ball", temperature_c=temperature_c, emissivity=1.0)
    return build


def _centroid(frame: np.ndarray, ambient_c: float = 25.0) -> tuple[float, float]:
    """(u, v) of the excess-temperature centroid, 1-based."""
    w = np.where(frame - ambient_c > 1e-6, frame - ambient_c, 0.0)
    rows, cols = np.indices(frame.shape)
    return float((w * cols).sum() / w.sum() + 1), float((w * rows).sum() / w.sum() + 1)


@pytest.mark.parametrize(("y", "z", "expect"), [
    (1.0, 1.0, "left"), (-1.0, 1.0, "right"), (0.0, 2.0, "top"), (0.0, 0.3, "bottom"),
])
def test_image_convention_left_is_left_and_row_zero_is_up(y, z, expect) -> None:
    model, data, scene = _world(_hot_sphere((3.0, y, z)))
    frame = ThermalCamera(scene, "rig_camera", QUIET, backend="raycast").capture(model, data, 0)
    u, v = _centroid(frame)
    assert {"left": u < 16, "right": u > 17, "top": v < 16, "bottom": v > 17}[expect]


@pytest.mark.parametrize("angle_deg", [-40.0, -20.0, 0.0, 10.0, 30.0])
def test_pinhole_projection_puts_a_point_at_the_predicted_column(angle_deg: float) -> None:
    a = math.radians(angle_deg)
    model, data, scene = _world(_hot_sphere((4.0, 4.0 * math.tan(a), 1.0), radius=0.1))
    frame = ThermalCamera(scene, "rig_camera", QUIET, backend="raycast").capture(model, data, 0)
    u, v = _centroid(frame)
    # Image x = -tan(bearing) (left of the axis is negative x); column centres at u = 1..32.
    u_expected = (-math.tan(a) + 1.0) * 16.0 + 0.5
    assert u == pytest.approx(u_expected, abs=0.3)
    assert v == pytest.approx(16.5, abs=0.3)


def test_a_person_filling_pixels_reads_within_the_skin_and_clothing_range() -> None:
    def build(root, scene):
        scene.add(add_thermal_object(root, "person_standing", "p", (1.2, 0.0, 0.0), math.pi))
    model, data, scene = _world(build, rig_pos=(0.0, 0.0, 1.1))
    cam = ThermalCamera(scene, "rig_camera", QUIET, backend="raycast")
    frame = cam.capture(model, data, 0.0)
    person = scene.objects["p"]
    ids = [scene.geom_id(model, f"p_{part.part}") for part in person.parts]
    full = cam.coverage(model, data, np.array(ids)) > 0.999
    assert full.sum() > 50
    apparent = [expected_temperature_c(scene, p.temperature_c, p.emissivity) for p in person.parts]
    assert np.all(frame[full] >= min(apparent) - 0.05)
    assert np.all(frame[full] <= max(apparent) + 0.05)
    assert min(apparent) > 26.0 and max(apparent) < 34.5
    head = cam.coverage(model, data, np.array([scene.geom_id(model, "p_head")])) > 0.999
    assert head.any()
    assert np.allclose(frame[head], expected_temperature_c(scene, 34.0, 0.98), atol=0.02)


def test_person_blends_toward_ambient_as_it_shrinks_below_a_pixel() -> None:
    def build(root, scene):
        scene.add(add_thermal_object(root, "person_standing", "p", (0.0, 0.0, 0.0)))
    model, data, scene = _world(build, rig_pos=(1.0, 0.0, 0.02))
    cam = ThermalCamera(scene, "rig_camera", QUIET, backend="raycast")
    info, peak = [], []
    distances = np.arange(1.0, 9.01, 0.5)
    for d in distances:
        set_rig_pose(model, data, "rig", (d, 0.0, 0.02), math.pi)
        frame = cam.capture(model, data, 0.0)
        info.append(thermal_info_pct(frame))
        peak.append(frame.max())
    # Monotonic on average: means over successive 2 m bands strictly decrease.
    bands = [np.mean(info[i:i + 4]) for i in range(0, 16, 4)]
    assert all(a > b for a, b in itertools.pairwise(bands))
    assert info[0] > 4.0 and info[-1] < 0.5
    assert peak[-1] < peak[2] - 2.0  # a sub-pixel person is diluted toward 25 C


def test_noise_netd_fixed_pattern_and_reproducibility() -> None:
    model, data, scene = _world(lambda root, scene: None)
    cfg = ThermalCameraConfig(fixed_pattern_sd_k=0.0)
    cam = ThermalCamera(scene, "rig_camera", cfg, backend="raycast", rng=np.random.default_rng(1))
    frames = np.stack([cam.capture(model, data, t) for t in range(200)])
    assert np.std(frames, axis=0).mean() == pytest.approx(0.145, rel=0.05)
    assert np.mean(frames) == pytest.approx(25.0, abs=0.01)
    fast = ThermalCamera(scene, "rig_camera", ThermalCameraConfig(fixed_pattern_sd_k=0.0,
                         frame_rate_hz=4.0), backend="raycast", rng=np.random.default_rng(2))
    fast_frames = np.stack([fast.capture(model, data, t / 4) for t in range(200)])
    assert np.std(fast_frames, axis=0).mean() == pytest.approx(0.29, rel=0.05)
    # Fixed pattern: per camera seed, constant over time.
    a = ThermalCamera(scene, "rig_camera", backend="raycast", camera_seed=5)
    b = ThermalCamera(scene, "rig_camera", backend="raycast", camera_seed=5)
    c = ThermalCamera(scene, "rig_camera", backend="raycast", camera_seed=6)
    assert np.array_equal(a.fixed_pattern_k, b.fixed_pattern_k)
    assert not np.allclose(a.fixed_pattern_k, c.fixed_pattern_k)
    assert np.std(a.fixed_pattern_k) == pytest.approx(0.15, rel=0.2)
    # Same rng seed, same frames.
    r1 = ThermalCamera(scene, "rig_camera", backend="raycast", rng=np.random.default_rng(9))
    r2 = ThermalCamera(scene, "rig_camera", backend="raycast", rng=np.random.default_rng(9))
    assert np.array_equal(r1.capture(model, data, 0), r2.capture(model, data, 0))


def test_sensor_range_is_clipped() -> None:
    model, data, scene = _world(_hot_sphere((0.5, 0.0, 1.0), temperature_c=1500.0, radius=0.3),
                                background_c=-60.0)
    frame = ThermalCamera(scene, "rig_camera", QUIET, backend="raycast").capture(model, data, 0)
    assert frame.max() == 1000.0
    assert frame[0, 0] == -20.0  # sky above the horizon at -60 C


def test_frame_shows_the_world_at_capture_time() -> None:
    model, data, scene = _world(_hot_sphere((3.0, 1.0, 1.0)))
    cam = ThermalCamera(scene, "rig_camera", QUIET, backend="raycast")
    assert cam.is_due(0.0)
    before = cam.capture(model, data, 0.0)
    assert not cam.is_due(0.5) and cam.is_due(1.0)
    set_rig_pose(model, data, "rig", (0.0, 0.0, 1.0), math.radians(30.0))  # turn left
    after = cam.capture(model, data, 1.0)
    assert _centroid(after)[0] > _centroid(before)[0] + 5  # the target moved right in the image


def test_warm_air_patch_fades_in_and_out_and_is_occluded() -> None:
    def build(root, scene):
        scene.add(add_thermal_object(root, "warm_air_patch", "air", (2.0, 0.0, 1.0),
                                     temperature_c=31.0, peak_opacity=0.6, t_start_s=1.0,
                                     rise_s=2.0, hold_s=1.0, fall_s=2.0))
    model, data, scene = _world(build)
    cam = ThermalCamera(scene, "rig_camera", QUIET, backend="raycast")
    frames = {t: cam.capture(model, data, t) for t in (0.0, 2.0, 3.5, 6.5)}
    assert np.allclose(frames[0.0], 25.0) and np.allclose(frames[6.5], 25.0)
    centre = frames[3.5][15:17, 15:17]
    assert np.all(centre > 27.5) and np.all(centre < 31.0)
    assert 25.0 < frames[2.0][16, 16] < frames[3.5][16, 16]
    assert frames[3.5][16, 0] == pytest.approx(25.0, abs=1e-6)  # diffuse: edges stay ambient

    def walled(root, scene):
        build(root, scene)
        root.worldbody.add("geom", name="screen", type="box", size=[0.05, 2, 2], pos=[1, 0, 1])
    model, data, scene = _world(walled)
    hidden = ThermalCamera(scene, "rig_camera", QUIET, backend="raycast").capture(model, data, 3.5)
    assert np.allclose(hidden, 25.0)


def test_insect_camera_resolves_and_never_sees_the_insect() -> None:
    ref = reference_scene()
    cam = ThermalCamera(ref.scene, "thermal_camera", QUIET, backend="raycast")
    cam.capture(ref.model, ref.data, 0.0)
    assert mujoco.mj_id2name(ref.model, mujoco.mjtObj.mjOBJ_CAMERA, cam.cam_id) == (
        "cockroach/thermal_camera")
    insect = np.flatnonzero(np.isin(ref.model.geom_group, (1, 2)))
    assert insect.size > 20
    assert cam.coverage(ref.model, ref.data, insect).max() == 0.0
    # Height about 20 mm, looking forward (horizon across the middle rows).
    assert ref.data.cam_xpos[cam.cam_id][2] == pytest.approx(0.02, abs=0.003)
    with pytest.raises(ValueError, match="no camera 'eye'"):
        ThermalCamera(ref.scene, "eye").capture(ref.model, ref.data, 0.0)
    with pytest.raises(ValueError, match="fovy 90 deg in the model"):
        ThermalCamera(ref.scene, "thermal_camera",
                      ThermalCameraConfig(fov_deg=60.0)).capture(ref.model, ref.data, 0.0)


def test_config_validation_names_the_allowed() -> None:
    with pytest.raises(ValueError, match="frame_rate_hz must be in"):
        ThermalCameraConfig(frame_rate_hz=0.0)
    with pytest.raises(ValueError, match=r"unknown key 'netd'; allowed keys here: .*resolution_px"):
        ThermalCameraConfig.from_mapping({"netd": 0.1})
    with pytest.raises(ValueError, match="'frame_rate_hz' = 'fast' has the wrong type"):
        ThermalCameraConfig.from_mapping({"frame_rate_hz": "fast"})
    with pytest.raises(ValueError, match=r"'resolution_px' = 32\.5 must be an integer"):
        ThermalCameraConfig.from_mapping({"resolution_px": 32.5})
    with pytest.raises(ValueError, match="resolution_px must be in"):
        ThermalCameraConfig(resolution_px=100000)  # each frame would trace 10^11 rays
    assert ThermalCameraConfig.from_mapping({"visible_groups": [0]}).visible_groups == (0,)
    with pytest.raises(ValueError, match="may not include 1 or 2"):
        ThermalCameraConfig(visible_groups=(0, 2))
    with pytest.raises(ValueError, match=r"f_number must be >= 0\.5"):
        ThermalCameraConfig(f_number=0.3)
    with pytest.raises(ValueError, match="pixel_pitch_um must be > 0"):
        ThermalCameraConfig(pixel_pitch_um=0.0)
    with pytest.raises(ValueError, match="aberration_sigma_px must be >= 0"):
        ThermalCameraConfig(aberration_sigma_px=-0.1)
    with pytest.raises(ValueError, match="unknown key 'blur_sigma_px'"):  # derived, not set
        ThermalCameraConfig.from_mapping({"blur_sigma_px": 0.5})
    with pytest.raises(ValueError, match=r"'f_number' = 0\.3 is out of range"):
        ThermalCameraConfig.from_mapping({"f_number": 0.3})
    with pytest.raises(ValueError, match="unknown thermal backend"):
        ThermalCamera(ThermalScene(), backend="vulkan")


# Physical constants for the independent PSF computation below (CODATA 2018, exact).
PLANCK_J_S, LIGHT_M_S, BOLTZMANN_J_K = 6.62607015e-34, 299_792_458.0, 1.380649e-23


def _airy(r: np.ndarray, lambda_n: np.ndarray) -> np.ndarray:
    """Unit-energy Airy pattern (per unit area) at radius ``r`` for wavelength * f-number
    ``lambda_n`` (same length unit; broadcasts)."""
    x = np.pi * np.maximum(r, 1e-9) / lambda_n
    return np.pi / (4.0 * lambda_n**2) * (2.0 * j1(x) / x) ** 2


def _band_airy(r_um: np.ndarray, f_number: float, scene_k: float = 300.15) -> np.ndarray:
    """The 8-14 um band's diffraction PSF: Airy patterns weighted by a black body's spectral
    radiance (Planck's law written out here, not the project's radiometry)."""
    lam_um = np.linspace(8.0, 14.0, 61)
    c2_um_k = PLANCK_J_S * LIGHT_M_S / BOLTZMANN_J_K * 1e6
    planck = 1.0 / (lam_um**5 * np.expm1(c2_um_k / (lam_um * scene_k)))
    return _airy(r_um[..., None], lam_um * f_number) @ planck / planck.sum()


def _fitted_sigma(psf, half_width: float, guess: float) -> float:
    """Sigma of the Gaussian of the same peak fitted by least squares to ``psf(r)`` on a 2-D
    grid of +- half_width."""
    axis = np.linspace(-half_width, half_width, 201)
    r = np.hypot(*np.meshgrid(axis, axis)).ravel()
    values = psf(r)
    peak = values.max()
    (sigma,), _ = curve_fit(lambda rr, s: peak * np.exp(-rr**2 / (2.0 * s**2)), r, values,
                            p0=[guess])
    return float(sigma)


def test_airy_core_gaussian_is_042_lambda_n() -> None:
    # The textbook constant (0.21 lambda / NA) against a fit to the Airy pattern (lambda N = 1).
    sigma = _fitted_sigma(lambda r: _airy(r, 1.0), 4.0, 0.5)
    assert sigma == pytest.approx(AIRY_SIGMA_PER_LAMBDA_N, rel=0.01)


@pytest.mark.parametrize("f_number", [0.8, 2.0])
def test_diffraction_blur_matches_a_fit_to_the_band_airy_pattern(f_number: float) -> None:
    cfg = ThermalCameraConfig(f_number=f_number)
    fitted_um = _fitted_sigma(lambda r: _band_airy(r, f_number), 50.0 * f_number, 4.0 * f_number)
    assert cfg.diffraction_sigma_px == pytest.approx(fitted_um / 90.0, rel=0.02)
    assert cfg.blur_sigma_px == cfg.diffraction_sigma_px  # no aberrations by default


def test_datasheet_optics_give_a_blur_of_four_hundredths_of_a_pixel() -> None:
    cfg = ThermalCameraConfig()
    assert (cfg.f_number, cfg.pixel_pitch_um, cfg.aberration_sigma_px) == (0.8, 90.0, 0.0)
    # 0.42 * 0.8 * 10.48 um (band's effective wavelength at 300 K) / 90 um.
    assert cfg.blur_sigma_px == pytest.approx(0.0391, abs=0.0005)


def test_f_number_pitch_and_aberrations_set_the_blur() -> None:
    base = ThermalCameraConfig()
    assert ThermalCameraConfig(f_number=1.6).blur_sigma_px == pytest.approx(
        2.0 * base.blur_sigma_px)
    assert ThermalCameraConfig(pixel_pitch_um=45.0).blur_sigma_px == pytest.approx(
        2.0 * base.blur_sigma_px)
    assert ThermalCameraConfig(aberration_sigma_px=0.3).blur_sigma_px == pytest.approx(
        math.hypot(base.diffraction_sigma_px, 0.3))
    model, data, scene = _world(_hot_sphere((3.0, 0.0, 1.0), radius=0.1))

    def frame(**optics) -> np.ndarray:
        cfg = ThermalCameraConfig(noise=False, **optics)
        return ThermalCamera(scene, "rig_camera", cfg, backend="raycast").radiance_frame(
            model, data, 0.0)

    sharp, slow = frame(), frame(f_number=16.0)  # f/16: 0.78 px
    assert slow.max() < sharp.max() - 0.2 * (sharp.max() - sharp.min())
    assert slow.sum() == pytest.approx(sharp.sum(), rel=1e-6)  # the blur moves, keeps power


def test_blur_below_the_threshold_is_skipped_and_would_be_negligible() -> None:
    model, data, scene = _world(_hot_sphere((3.0, 0.0, 1.0), radius=0.1))
    diffraction = ThermalCameraConfig().diffraction_sigma_px

    def camera(total_sigma_px: float) -> ThermalCamera:
        aberration = math.sqrt(total_sigma_px**2 - diffraction**2)
        cfg = ThermalCameraConfig(noise=False, aberration_sigma_px=aberration)
        return ThermalCamera(scene, "rig_camera", cfg, backend="raycast")

    sharp_cam = ThermalCamera(scene, "rig_camera", QUIET, backend="raycast")
    sharp = sharp_cam.radiance_frame(model, data, 0.0)
    assert sharp_cam.describe()["blur_filtered"] is False
    below = camera(0.99 * MIN_FILTER_SIGMA_PX).radiance_frame(model, data, 0.0)
    assert np.array_equal(below, sharp)
    above_cam = camera(1.001 * MIN_FILTER_SIGMA_PX)
    above = above_cam.radiance_frame(model, data, 0.0)
    assert above_cam.describe()["blur_filtered"] is True
    change = np.abs(above - sharp).max() / (sharp.max() - sharp.min())
    assert 0.0 < change < 4.1e-4  # the documented bound, 4e-4 of the contrast


def _agreement(model, data, scene, camera: str, t_s: float) -> float:
    a = ThermalCamera(scene, camera, QUIET, backend="raycast").capture(model, data, t_s)
    render = ThermalCamera(scene, camera, QUIET, backend="render")
    try:
        b = render.capture(model, data, t_s)
    except Exception as err:  # no EGL device here: nothing to compare against
        pytest.skip(f"render backend unavailable: {err}")
    finally:
        render.close()
    return float(np.mean(np.abs(a - b) <= 0.5))


@pytest.mark.skipif(not egl_selected(), reason="MuJoCo was not started with MUJOCO_GL=egl")
def test_backends_agree_on_the_reference_scene() -> None:
    ref = reference_scene()
    # t = 3 s: the warm-air patch is up, so depth compositing is compared too.
    assert _agreement(ref.model, ref.data, ref.scene, ref.camera, 3.0) >= 0.98


@pytest.mark.skipif(not egl_selected(), reason="MuJoCo was not started with MUJOCO_GL=egl")
def test_backends_agree_with_a_visible_mesh_without_the_proxy() -> None:
    def build(root, scene):
        scene.add(add_thermal_object(root, "person_seated", "p", (2.5, 0.3, 0.0), math.pi))
        mesh = root.asset.add("mesh", name="tetra", vertex=[0, 0, 0, 0.6, 0, 0, 0, 0.6, 0,
                                                            0, 0, 0.6])
        root.worldbody.add("geom", name="rock", type="mesh", mesh=mesh, pos=[2.0, -1.0, 0.0])
        scene.set_surface("rock", temperature_c=40.0, emissivity=0.9)
    model, data, scene = _world(build, rig_pos=(0.0, 0.0, 0.3))
    cam = ThermalCamera(scene, "rig_camera", QUIET, backend="raycast")
    frame = cam.capture(model, data, 0.0)
    assert not cam.backend.uses_proxy
    assert frame.max() > 35.0
    assert _agreement(model, data, scene, "rig_camera", 0.0) >= 0.98


def test_raycast_needs_no_opengl() -> None:
    script = textwrap.dedent("""
        import json, sys
        import numpy as np
        from cyborgsim.sensors.thermal_camera import ThermalCamera, ThermalCameraConfig
        from cyborgsim.bench.thermal import reference_scene
        ref = reference_scene()
        cam = ThermalCamera(ref.scene, ref.camera, ThermalCameraConfig(noise=False),
                            backend="auto")
        frame = cam.capture(ref.model, ref.data, 3.0)
        gl = sorted(m for m in sys.modules
                    if m.split(".")[0] == "OpenGL" or m in ("mujoco.egl", "mujoco.glfw",
                                                           "mujoco.osmesa", "glfw"))
        print(json.dumps({"backend": cam.backend_name, "gl_modules": gl,
                          "frame": frame.tolist()}))
    """)
    env = {**os.environ, "MUJOCO_GL": "disable", "PYTHONPATH": str(REPO_ROOT)}
    out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                         text=True, check=True, cwd=REPO_ROOT, timeout=120)
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["backend"] == "raycast"
    assert result["gl_modules"] == []
    ref = reference_scene()
    here = ThermalCamera(ref.scene, ref.camera, QUIET, backend="raycast")
    assert np.allclose(result["frame"], here.capture(ref.model, ref.data, 3.0), atol=1e-9)
