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

scikit-learn is used for training only: it is the well-kept library for small models
(OpenCV 5's pip wheels no longer have the ``ml`` module), and exporting an MLP's weights to
numpy keeps the backpack free of it.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from controllers.classifier import (
    DEFAULT_MANIFEST_PATH,
    DEFAULT_MODEL_PATH,
    FEATURE_NAMES,
    FORMAT_VERSION,
    FRAME_SHAPE,
    HumanClassifier,
    frame_features,
)
from cyborgsim.training.thermal_frames import TRAINING_RANGES, ThermalDataset, generate_dataset

DEFAULT_DATA_SEED = 1
DEFAULT_TRAIN_SCENES = 5000
VALIDATION_SHARE = 0.2
DISTANCE_BANDS_M: dict[str, tuple[float, float]] = {
    "0.5-1.5": (0.5, 1.5), "1.5-3": (1.5, 3.0), "3-5": (3.0, 5.0)}
THRESHOLD = 0.5  # person when p >= 0.5: the classes are balanced and errors weigh the same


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


def train_classifier(out_dir: Path, data_seed: int = DEFAULT_DATA_SEED,
                     n_scenes: int = DEFAULT_TRAIN_SCENES, install: bool = False) -> dict:
    """Generate, validate the candidates, fit the chosen one on all frames, export.

    Writes ``human_classifier.npz``, ``human_classifier.manifest.json`` and
    ``summary.json`` (validation of every candidate, timings) to ``out_dir``; with
    ``install`` also copies the model and manifest into ``controllers/data``.
    """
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
    validation = {}
    for cand in CANDIDATES:
        t0 = time.perf_counter()
        clf = _train_candidate(cand, x[~is_val], y[~is_val], data_seed)
        correct = (clf.probability_from_features(x[is_val]) >= THRESHOLD) == y[is_val]
        validation[cand.name] = {
            "hidden_layers": list(cand.hidden),
            "l2": cand.l2,
            "parameters": clf.n_parameters,
            "accuracy": float(correct.mean()),
            "accuracy_by_band": band_accuracy(correct, distance[is_val]),
            "fit_s": time.perf_counter() - t0,
        }
        print(f"candidate {cand.name}: validation accuracy {correct.mean():.3f}, "
              f"0.5-1.5 m {validation[cand.name]['accuracy_by_band']['0.5-1.5']}",
              file=sys.stderr, flush=True)
    best = max(CANDIDATES, key=lambda c: (round(validation[c.name]["accuracy"], 3),
                                          -validation[c.name]["parameters"]))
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
        DEFAULT_MODEL_PATH.parent.mkdir(parents=True, exist_ok=True)
        DEFAULT_MODEL_PATH.write_bytes(model_path.read_bytes())
        DEFAULT_MANIFEST_PATH.write_text(json.dumps(manifest, indent=2))
        print(f"installed {DEFAULT_MODEL_PATH} and {DEFAULT_MANIFEST_PATH}", file=sys.stderr)
    return summary

