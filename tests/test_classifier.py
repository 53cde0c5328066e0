"""The Phase III human classifier: data-set generator, training, shipped model, bad input."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from controllers.classifier import (
    BAD_CENTRE,
    BAD_SHAPE,
    DEFAULT_MANIFEST_PATH,
    DEFAULT_MODEL_PATH,
    FEATURE_NAMES,
    FORMAT_VERSION,
    NO_MODEL,
    NOT_FINITE_NAN,
    ClassifierInputError,
    ClassifierModelError,
    HumanClassifier,
    OnBoardHumanCheck,
    frame_features,
)
from cyborgsim.training import human_classifier as training
from cyborgsim.training.human_classifier import (
    CANDIDATES,
    DISTANCE_BANDS_M,
    InstallRefusedError,
    dataset_features,
    train_classifier,
)
from cyborgsim.training.thermal_frames import generate_dataset

ROOT = Path(__file__).resolve().parents[1]
# A fixed held-out set for the shipped model: a seed the training (seed 1) and the study
# (1000 + seed, 2000 + seed) never use, at the 0.5-1.5 m band of the issue's >= 90 % goal.
TEST_SEED = 4242
TEST_SCENES = 200
# About 370 frames (200 scenes): the sampling sd of a 90 % classifier's accuracy is then 1.6 %,
# so one at the study's held-out accuracy passes 85 % with a 3-sd margin (the former 60 scenes,
# 111 frames, left 1.7 sd: the retrained model scored 84.7 % there and 91.5 % on the study's
# 1420 frames); one at chance (50 %) or a broken feature pipeline cannot.
MIN_TEST_ACCURACY = 0.85


@pytest.fixture(scope="module")
def small_set():
    return generate_dataset(8, seed=3)


def test_generator_gives_labelled_capture_frames(small_set):
    ds = small_set
    assert ds.frames_c.shape == (len(ds), 32, 32)
    assert len(ds) == 16  # 2 frames per scene
    assert set(ds.labels.tolist()) <= {0, 1}
    assert np.all(np.isfinite(ds.frames_c))
    for m, label, uv in zip(ds.meta, ds.labels, ds.blob_uv, strict=True):
        assert (m["class"] == "person") == bool(label)
        assert 0.0 <= m["thermal_info_pct"] <= 100.0
        assert 1 <= uv[0] <= 32 and 1 <= uv[1] <= 32
        if m["kind"] != "empty":
            assert 0.25 <= m["distance_m"] <= 5.2
            assert -50.0 <= m["bearing_deg"] <= 50.0
        assert 0.0 <= m["occlusion"] <= 1.0
        assert m["posture"] == (m["kind"].removeprefix("person_") if label else None)
        assert 0.01 < m["camera_height_m"] < 0.03  # the backpack camera of the walk
    # the two frames of a scene differ (pose, sensor noise)
    assert not np.array_equal(ds.frames_c[0], ds.frames_c[1])


def test_generator_is_deterministic_per_seed(small_set):
    again = generate_dataset(8, seed=3)
    assert np.array_equal(again.frames_c, small_set.frames_c)
    assert again.meta == small_set.meta
    other = generate_dataset(2, seed=4)
    assert not np.array_equal(other.frames_c, small_set.frames_c[:len(other)])


@pytest.mark.filterwarnings("ignore:Stochastic Optimizer")  # 16 frames: no convergence
def test_training_exports_a_model_that_reads_back(tmp_path, small_set):
    summary = train_classifier(tmp_path, data_seed=3, n_scenes=8)
    manifest = json.loads((tmp_path / DEFAULT_MANIFEST_PATH.name).read_text())
    model_file = tmp_path / DEFAULT_MODEL_PATH.name
    assert manifest["format_version"] == FORMAT_VERSION
    assert manifest["data_seed"] == 3
    assert manifest["size_bytes"] == model_file.stat().st_size
    assert summary["chosen"] == manifest["model"]
    clf = HumanClassifier.load(model_file)
    p = clf.probability_from_features(dataset_features(small_set))
    assert p.shape == (len(small_set),) and np.all((p >= 0) & (p <= 1))


def test_shipped_model_accuracy_on_a_fixed_held_out_set():
    manifest = json.loads(DEFAULT_MANIFEST_PATH.read_text())
    assert manifest["data_seed"] != TEST_SEED
    assert manifest["feature_set"] == list(FEATURE_NAMES)
    assert manifest["size_bytes"] == DEFAULT_MODEL_PATH.stat().st_size <= 100_000
    clf = HumanClassifier.load()
    ds = generate_dataset(TEST_SCENES, TEST_SEED, distance_m=(0.5, 1.5))
    decisions = [clf.classify(f, int(u), int(v)) for f, (u, v) in zip(ds.frames_c, ds.blob_uv,
                                                                       strict=True)]
    correct = np.array([d.is_person == bool(y) for d, y in zip(decisions, ds.labels,
                                                               strict=True)])
    assert 0.3 < ds.labels.mean() < 0.7
    assert correct.mean() >= MIN_TEST_ACCURACY


def _frame() -> np.ndarray:
    rng = np.random.default_rng(0)
    frame = 25.0 + rng.normal(0.0, 0.15, (32, 32))
    frame[8:28, 12:20] += 7.0
    return frame


def test_missing_and_corrupt_model_files_name_the_file(tmp_path):
    missing = tmp_path / "nope.npz"
    with pytest.raises(ClassifierModelError, match=r"nope\.npz"):
        HumanClassifier.load(missing)
    corrupt = tmp_path / "corrupt.npz"
    corrupt.write_bytes(b"PK\x03\x04 not really a zip file")
    with pytest.raises(ClassifierModelError, match=r"corrupt\.npz"):
        HumanClassifier.load(corrupt)
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(DEFAULT_MODEL_PATH.read_bytes()[:200])
    with pytest.raises(ClassifierModelError, match=r"truncated\.npz"):
        HumanClassifier.load(truncated)


def test_other_format_version_is_refused(tmp_path):
    with np.load(DEFAULT_MODEL_PATH) as npz:
        arrays = {k: npz[k] for k in npz.files}
    arrays["format_version"] = np.array(FORMAT_VERSION + 1)
    path = tmp_path / "future.npz"
    np.savez(path, **arrays)
    with pytest.raises(ClassifierModelError, match=rf"future\.npz.*version {FORMAT_VERSION + 1}"):
        HumanClassifier.load(path)


def test_bad_frames_raise_naming_the_problem():
    clf = HumanClassifier.load()
    frame = _frame()
    assert clf.classify(frame, 16, 16).decided
    with pytest.raises(ClassifierInputError, match=r"\(31, 32\)") as err:
        clf.classify(frame[:31], 16, 16)
    assert err.value.flag == BAD_SHAPE
    bad = frame.copy()
    bad[3, 4] = np.nan
    with pytest.raises(ClassifierInputError, match="NaN") as err:
        clf.classify(bad, 16, 16)
    assert err.value.flag == NOT_FINITE_NAN
    with pytest.raises(ClassifierInputError, match=r"1\.\.32"):
        clf.classify(frame, 0, 16)
    with pytest.raises(ClassifierInputError, match="shape"):
        frame_features(np.zeros(1024), 16, 16)


def test_on_board_check_never_raises(tmp_path):
    check = OnBoardHumanCheck()
    frame = _frame()
    ok = check.decide(frame, 16, 16)
    assert ok.decided and 0.0 <= ok.person_probability <= 1.0 and ok.flag is None
    bad = frame.copy()
    bad[0, 0] = np.nan
    assert check.decide(bad, 16, 16) == check.decide(bad, 16, 16)
    no = check.decide(bad, 16, 16)
    assert not no.decided and no.flag == NOT_FINITE_NAN and no.person_probability is None
    assert check.decide(frame[:, :20], 16, 16).flag == BAD_SHAPE
    assert check.decide(frame, 40, 16).flag == BAD_CENTRE
    missing = OnBoardHumanCheck(tmp_path / "missing.npz")
    assert missing.decide(frame, 16, 16).flag == NO_MODEL
    assert "missing.npz" in missing.error


def test_on_board_module_imports_no_simulator_or_sklearn():
    source = (ROOT / "controllers" / "classifier.py").read_text()
    imported = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            imported |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            imported.add(node.module.split(".")[0])
    assert imported <= {"__future__", "json", "math", "zipfile", "dataclasses", "pathlib",
                        "cv2", "numpy"}
    code = ("import sys, controllers.classifier as c; c.HumanClassifier.load(); "
            "bad = [m for m in sys.modules if m.split('.')[0] in "
            "('sklearn', 'mujoco', 'dm_control', 'cyborgsim', 'scipy')]; print(bad)")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, check=True)
    assert out.stdout.strip() == "[]"


def _fake_validation(accuracy: float, frames: int):
    """Stands in for the candidates' fit and validation (minutes on real data)."""
    def validate(x, y, distance, is_val, seed):
        return {c.name: {"hidden_layers": list(c.hidden), "parameters": 10 + i,
                         "accuracy": accuracy,
                         "accuracy_by_band": dict.fromkeys(DISTANCE_BANDS_M, accuracy),
                         "band_frames": dict.fromkeys(DISTANCE_BANDS_M, frames)}
                for i, c in enumerate(CANDIDATES)}
    return validate


def _old_data_dir(tmp_path: Path) -> tuple[Path, dict[str, bytes]]:
    data = tmp_path / "data"
    data.mkdir()
    for path in (DEFAULT_MODEL_PATH, DEFAULT_MANIFEST_PATH):
        (data / path.name).write_bytes(path.read_bytes())
    return data, {p.name: p.read_bytes() for p in data.iterdir()}


def test_install_needs_enough_scenes_and_writes_nothing(tmp_path):
    data, before = _old_data_dir(tmp_path)
    with pytest.raises(InstallRefusedError, match="--install needs --scenes >= 2500"):
        train_classifier(tmp_path / "out", n_scenes=10, install=True, data_dir=data)
    assert {p.name: p.read_bytes() for p in data.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["data"]


@pytest.mark.parametrize(("accuracy", "frames", "words"), [
    (0.5, 400, "below the floor 0.90"), (0.99, 40, "40 validation frames")])
def test_install_below_the_floor_is_refused_before_anything_is_written(
        tmp_path, monkeypatch, small_set, accuracy, frames, words):
    data, before = _old_data_dir(tmp_path)
    monkeypatch.setattr(training, "INSTALL_MIN_SCENES", 8)
    monkeypatch.setattr(training, "generate_dataset", lambda *a, **k: small_set)
    monkeypatch.setattr(training, "_validate_candidates", _fake_validation(accuracy, frames))
    with pytest.raises(InstallRefusedError, match=words):
        train_classifier(tmp_path / "out", data_seed=3, n_scenes=8, install=True,
                         data_dir=data)
    assert {p.name: p.read_bytes() for p in data.iterdir()} == before
    assert not list((tmp_path / "out").iterdir())


@pytest.mark.filterwarnings("ignore:Stochastic Optimizer")
def test_install_replaces_the_model_atomically_and_keeps_the_previous(
        tmp_path, monkeypatch, small_set):
    data, before = _old_data_dir(tmp_path)
    monkeypatch.setattr(training, "INSTALL_MIN_SCENES", 8)
    monkeypatch.setattr(training, "generate_dataset", lambda *a, **k: small_set)
    monkeypatch.setattr(training, "_validate_candidates", _fake_validation(0.95, 400))
    train_classifier(tmp_path / "out", data_seed=3, n_scenes=8, install=True, data_dir=data)
    out = tmp_path / "out"
    assert sorted(p.name for p in data.iterdir()) == [
        "human_classifier.manifest.json", "human_classifier.npz",
        "human_classifier.previous.manifest.json", "human_classifier.previous.npz"]
    for name in (DEFAULT_MODEL_PATH.name, DEFAULT_MANIFEST_PATH.name):
        assert (data / name).read_bytes() == (out / name).read_bytes()
        assert (data / name.replace(".", ".previous.", 1)).read_bytes() == before[name]
    assert json.loads((data / DEFAULT_MANIFEST_PATH.name).read_text())["data_seed"] == 3
    HumanClassifier.load(data / DEFAULT_MODEL_PATH.name)
