"""Training the on-board human classifier (``python -m cyborgsim train classifier``).

1. Generate the training frames (:mod:`cyborgsim.training.thermal_frames`, seed ``data_seed``,
   :data:`~cyborgsim.training.thermal_frames.TRAINING_RANGES`) and compute the on-board features
   (:func:`controllers.classifier.frame_features`, the same code the backpack runs).
2. Split the scenes (not the frames: both frames of a scene go to the same side) into a
   training and a validation part, fit every candidate in :data:`CANDIDATES` with scikit-learn
   on the first and score it on the second; the candidate with the best validation accuracy
   is chosen (ties: the smaller one). The held-out study never feeds back into this.
3. Refit the chosen design on all training frames and export it as plain arrays (npz) with a
   manifest; ``controllers.classifier`` reads them with numpy only.
4. With ``install``: only a model that reaches the accuracy floor on the validation split
   (:data:`INSTALL_MIN_ACCURACY` at 0.5-1.5 m, on at least :data:`INSTALL_MIN_BAND_FRAMES`
   frames) replaces the shipped one, atomically, keeping the one it replaces beside it
   (``human_classifier.previous.npz`` and its manifest); otherwise the run is refused
   (:class:`InstallRefusedError`) before anything is written.

scikit-learn is used for training only: it is the well-kept library for small models
(OpenCV 5's pip wheels no longer have the ``ml`` module), and exporting an MLP's weights to
numpy keeps the backpack free of it.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np

from controllers.classifier import (
    DATA_DIR,
    DEFAULT_MANIFEST_PATH,
    DEFAULT_MODEL_PATH,
    FEATURE_NAMES,
    FORMAT_VERSION,
    FRAME_SHAPE,
    HumanClassifier,
    frame_features,
)
from cyborgsim.runs.interrupts import signals_deferred
from cyborgsim.schema import ScenarioError
from cyborgsim.training.thermal_frames import TRAINING_RANGES, ThermalDataset, generate_dataset

DEFAULT_DATA_SEED = 1
DEFAULT_TRAIN_SCENES = 5000
VALIDATION_SHARE = 0.2
DISTANCE_BANDS_M: dict[str, tuple[float, float]] = {
    "0.5-1.5": (0.5, 1.5), "1.5-3": (1.5, 3.0), "3-5": (3.0, 5.0)}
THRESHOLD = 0.5  # person when p >= 0.5: the classes are balanced and errors weigh the same
# --install: the issue-13 goal at 0.5-1.5 m (above tests/test_classifier.py's 85 % bar for the
# shipped model), on enough validation frames to tell it from chance (sd of 90 %: 1.7 % at 300).
INSTALL_BAND = "0.5-1.5"
INSTALL_MIN_ACCURACY = 0.90
INSTALL_MIN_BAND_FRAMES = 300
INSTALL_MIN_SCENES = 2500  # about 0.15 validation frames per scene fall in the band
PREVIOUS_SUFFIX = ".previous"  # human_classifier.previous.npz: the model an install replaced


class InstallRefusedError(ScenarioError):
    """``--install`` of a model below the accuracy floor, or one that cannot show it."""


@dataclass(frozen=True)
class Candidate:
    """A model design: hidden layer sizes (empty: logistic regression) and L2 penalty."""

    name: str
    hidden: tuple[int, ...]
    l2: float


# Sizes for a 256 kB-SRAM MCU: the largest holds ~4 k parameters (16 kB as float32).
CANDIDATES: tuple[Candidate, ...] = (
    Candidate("logistic", (), 1e-3),
    Candidate("mlp8", (8,), 1e-2),
    Candidate("mlp16", (16,), 1e-3),
    Candidate("mlp16_l2", (16,), 1e-2),
    Candidate("mlp32x16_l2", (32, 16), 1e-2),
)


def dataset_features(ds: ThermalDataset) -> np.ndarray:
    """On-board features of every frame of ``ds`` at its blob centre, (N, n_features)."""
    return np.array([frame_features(f, int(uv[0]), int(uv[1]))
                     for f, uv in zip(ds.frames_c, ds.blob_uv, strict=True)])


def band_mask(distance_m: np.ndarray, band: str) -> np.ndarray:
    """Frames in distance band ``band`` (lower edge included, upper excluded except for the
    last band; NaN distances, the empty scenes, are in none)."""
    lo, hi = DISTANCE_BANDS_M[band]
    last = hi == max(h for _, h in DISTANCE_BANDS_M.values())
    return (distance_m >= lo) & ((distance_m <= hi) if last else (distance_m < hi))


def band_accuracy(correct: np.ndarray, distance_m: np.ndarray) -> dict[str, float | None]:
    """Accuracy per distance band (None where the band is empty)."""
    out: dict[str, float | None] = {}
    for key in DISTANCE_BANDS_M:
        sel = band_mask(distance_m, key)
        out[key] = float(correct[sel].mean()) if sel.any() else None
    return out


def _fit(candidate: Candidate, x: np.ndarray, y: np.ndarray, seed: int) -> list[tuple]:
    """Fit on standardised features; return the layers as (weight (in, out), bias)."""
    if not candidate.hidden:
        from sklearn.linear_model import LogisticRegression

        model = LogisticRegression(C=1.0 / (candidate.l2 * len(y)), max_iter=2000)
        model.fit(x, y)
        return [(model.coef_.T.copy(), model.intercept_.copy())]
    from sklearn.neural_network import MLPClassifier

    model = MLPClassifier(hidden_layer_sizes=candidate.hidden, alpha=candidate.l2,
                          max_iter=1000, random_state=seed, tol=1e-5, n_iter_no_change=20)
    model.fit(x, y)
    return list(zip(model.coefs_, model.intercepts_, strict=True))


def _arrays(mean: np.ndarray, scale: np.ndarray, layers: list[tuple]) -> dict[str, np.ndarray]:
    arrays: dict[str, np.ndarray] = {
        "format_version": np.array(FORMAT_VERSION),
        "feature_names": np.array(FEATURE_NAMES),
        "feature_mean": mean.astype(np.float32),
        "feature_scale": scale.astype(np.float32),
        "n_layers": np.array(len(layers)),
        "threshold": np.array(THRESHOLD, dtype=np.float32),
        "frame_shape": np.array(FRAME_SHAPE),
    }
    for i, (w, b) in enumerate(layers):
        arrays[f"layer{i}_weight"] = np.asarray(w, dtype=np.float32)
        arrays[f"layer{i}_bias"] = np.asarray(b, dtype=np.float32)
    return arrays


def _train_candidate(candidate: Candidate, x: np.ndarray, y: np.ndarray,
                     seed: int) -> HumanClassifier:
    mean = x.mean(axis=0)
    scale = x.std(axis=0)
    scale[scale < 1e-9] = 1.0
    layers = _fit(candidate, (x - mean) / scale, y, seed)
    return HumanClassifier.from_arrays(_arrays(mean, scale, layers), candidate.name)


def _print_progress(label: str) -> Callable[[int, int, float], None]:
    state = {"last": -1.0}

    def report(done: int, total: int, elapsed_s: float) -> None:
        if done == total or elapsed_s - state["last"] >= 5.0:
            state["last"] = elapsed_s
            eta = elapsed_s / done * (total - done)
            print(f"{label}: {done}/{total} scenes, {elapsed_s:.0f} s elapsed, ~{eta:.0f} s "
                  "left", file=sys.stderr, flush=True)
    return report


def _validate_candidates(x: np.ndarray, y: np.ndarray, distance: np.ndarray,
                         is_val: np.ndarray, seed: int) -> dict[str, dict]:
    """Fit every candidate on the training part and score it on the validation part."""
    validation = {}
    for cand in CANDIDATES:
        t0 = time.perf_counter()
        clf = _train_candidate(cand, x[~is_val], y[~is_val], seed)
        correct = (clf.probability_from_features(x[is_val]) >= THRESHOLD) == y[is_val]
        validation[cand.name] = {
            "hidden_layers": list(cand.hidden),
            "l2": cand.l2,
            "parameters": clf.n_parameters,
            "accuracy": float(correct.mean()),
            "accuracy_by_band": band_accuracy(correct, distance[is_val]),
            "band_frames": {k: int(band_mask(distance[is_val], k).sum())
                            for k in DISTANCE_BANDS_M},
            "fit_s": time.perf_counter() - t0,
        }
        print(f"candidate {cand.name}: validation accuracy {correct.mean():.3f}, "
              f"0.5-1.5 m {validation[cand.name]['accuracy_by_band']['0.5-1.5']}",
              file=sys.stderr, flush=True)
    return validation


def _check_installable(name: str, scores: dict) -> None:
    """Refuse (InstallRefusedError) a chosen design below the install floor."""
    accuracy = scores["accuracy_by_band"][INSTALL_BAND]
    frames = scores["band_frames"][INSTALL_BAND]
    if frames < INSTALL_MIN_BAND_FRAMES:
        raise InstallRefusedError(
            f"--install refused: {frames} validation frames at {INSTALL_BAND} m cannot show "
            f"the {INSTALL_MIN_ACCURACY:.0%} floor (at least {INSTALL_MIN_BAND_FRAMES}); "
            "nothing was installed")
    if accuracy < INSTALL_MIN_ACCURACY:
        raise InstallRefusedError(
            f"--install refused: {name} has validation accuracy {accuracy:.3f} at "
            f"{INSTALL_BAND} m, below the floor {INSTALL_MIN_ACCURACY:.2f}; nothing was "
            "installed")


def install_model(model_file: Path, manifest: dict, data_dir: Path = DATA_DIR) -> None:
    """Make ``model_file`` (with ``manifest``) the model in ``data_dir``: each file written
    beside its final name and renamed over it (a Ctrl-C or SIGTERM meanwhile waits for the
    end), the model and manifest it replaces kept as ``human_classifier.previous.npz`` and
    ``human_classifier.previous.manifest.json``."""
    data_dir = Path(data_dir)
    data_dir.mkdir(parents=True, exist_ok=True)
    model, manifest_path = data_dir / DEFAULT_MODEL_PATH.name, data_dir / DEFAULT_MANIFEST_PATH.name
    moves: list[tuple[Path, Path]] = []  # (written beside, final name), renamed in this order
    with signals_deferred():
        try:
            for current in (model, manifest_path):
                if current.exists():
                    previous = current.with_name(
                        current.name.replace(".", PREVIOUS_SUFFIX + ".", 1))
                    moves.append((_beside(previous, partial(shutil.copyfile, current)), previous))
            moves.append((_beside(model, partial(shutil.copyfile, model_file)), model))
            HumanClassifier.load(moves[-1][0])  # the copy reads back
            text = json.dumps(manifest, indent=2)
            moves.append((_beside(manifest_path, lambda temp: temp.write_text(text)),
                          manifest_path))
            for temp, final in moves:
                os.replace(temp, final)
        finally:
            for temp, _ in moves:
                temp.unlink(missing_ok=True)


def _beside(final: Path, write: Callable[[Path], object]) -> Path:
    """A hidden new file next to ``final``, written by ``write(path)`` and synced to disk."""
    temp = final.with_name(f".{final.name}.{os.getpid()}.new")
    write(temp)
    with open(temp, "rb") as f:
        os.fsync(f.fileno())
    return temp


def train_classifier(out_dir: Path, data_seed: int = DEFAULT_DATA_SEED,
                     n_scenes: int = DEFAULT_TRAIN_SCENES, install: bool = False,
                     data_dir: Path = DATA_DIR) -> dict:
    """Generate, validate the candidates, fit the chosen one on all frames, export.

    Writes ``human_classifier.npz``, ``human_classifier.manifest.json`` and
    ``summary.json`` (validation of every candidate, timings) to ``out_dir``; with
    ``install`` also makes them the model in ``data_dir`` (``install_model``), refused
    (InstallRefusedError, before anything is written) below the install floor.
    """
    if install and n_scenes < INSTALL_MIN_SCENES:
        raise InstallRefusedError(
            f"--install needs --scenes >= {INSTALL_MIN_SCENES} (given {n_scenes}): fewer "
            f"cannot show the {INSTALL_MIN_ACCURACY:.0%} floor at {INSTALL_BAND} m; nothing "
            "was installed")
    wall0, cpu0 = time.perf_counter(), time.process_time()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    ds = generate_dataset(n_scenes, data_seed, TRAINING_RANGES,
                          progress=_print_progress("generating training frames"))
    print(f"computing features of {len(ds)} frames", file=sys.stderr, flush=True)
    x = dataset_features(ds)
    y = ds.labels
    distance = ds.column("distance_m")
    scenes = ds.column("scene").astype(int)
    rng = np.random.default_rng(np.random.SeedSequence(data_seed, spawn_key=(17,)))
    val_scenes = rng.permutation(n_scenes)[: round(VALIDATION_SHARE * n_scenes)]
    is_val = np.isin(scenes, val_scenes)
    validation = _validate_candidates(x, y, distance, is_val, data_seed)
    best = max(CANDIDATES, key=lambda c: (round(validation[c.name]["accuracy"], 3),
                                          -validation[c.name]["parameters"]))
    if install:
        _check_installable(best.name, validation[best.name])
    print(f"chosen: {best.name}; refitting on all {len(y)} frames", file=sys.stderr, flush=True)
    final = _train_candidate(best, x, y, data_seed)
    arrays = _arrays(final.feature_mean, final.feature_scale,
                     [(lay.weight, lay.bias) for lay in final.layers])
    model_path = out_dir / DEFAULT_MODEL_PATH.name
    np.savez_compressed(model_path, **arrays)
    HumanClassifier.load(model_path)  # the exported file reads back
    wall_s, cpu_s = time.perf_counter() - wall0, time.process_time() - cpu0
    manifest = {
        "format_version": FORMAT_VERSION,
        "model": best.name,
        "hidden_layers": list(best.hidden),
        "data_seed": data_seed,
        "training_scenes": n_scenes,
        "training_frames": len(y),
        "feature_set": list(FEATURE_NAMES),
        "threshold": THRESHOLD,
        "accuracy": {
            "what": f"validation split ({VALIDATION_SHARE:.0%} of the training scenes) of the "
                    "chosen design, fitted on the rest",
            "overall": validation[best.name]["accuracy"],
            "by_band": validation[best.name]["accuracy_by_band"],
        },
        "size_bytes": model_path.stat().st_size,
        "parameters": final.n_parameters,
        "parameter_bytes_float32": 4 * final.n_parameters,
        "training_wall_s": wall_s,
        "training_cpu_s": cpu_s,
        "command": f"python -m cyborgsim train classifier --seed {data_seed} "
                   f"--scenes {n_scenes}",
    }
    (out_dir / DEFAULT_MANIFEST_PATH.name).write_text(json.dumps(manifest, indent=2))
    summary = {
        "data_seed": data_seed,
        "n_frames": len(y),
        "person_share": float(y.mean()),
        "chosen": best.name,
        "validation": validation,
        "generation_s": ds.generation_s,
        "wall_s": wall_s,
        "cpu_s": cpu_s,
        "model_bytes": manifest["size_bytes"],
        "dataset_info": ds.info,
    }
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
    if install:
        install_model(model_path, manifest, data_dir)
        print(f"installed {model_path.name} and its manifest in {data_dir} (the previous ones "
              f"kept as human_classifier{PREVIOUS_SUFFIX}.*)", file=sys.stderr)
    return summary
