"""How well the shipped human classifier works, and where it breaks (Phase III, SPEC section 4).

The shipped model (``controllers/data/human_classifier.npz``, as the backpack loads it) is
evaluated on

- a held-out set: scenes generated with another data seed (``HELD_OUT_SEED_BASE + seed``,
  never the training seed in the manifest), so other placements, poses, temperatures, camera
  fixed patterns and a walk of its own for the camera poses, from the training ranges;
- a shifted domain (seed ``SHIFTED_SEED_BASE + seed``): ambient, clothing and sensor noise
  outside the training ranges (:data:`cyborgsim.training.thermal_frames.SHIFTED_RANGES`).

Each frame is classified at the blob centre the on-board detector finds. Distance bands use
the horizontal distance to the target's nearest point; empty scenes have no distance and count
only in the false-positive rates and the confusion matrix. ``summary.json`` holds exactly the
issue's keys; ``details.json`` the rest (per kind, Phase III-gated frames, seeds, timings).
"""

from __future__ import annotations

import itertools
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from controllers.classifier import (
    DEFAULT_MODEL_PATH,
    ClassifierModelError,
    HumanClassifier,
    read_manifest,
)
from cyborgsim.schema import ScenarioError
from cyborgsim.studies.record import Option, Study, number, seed_option
from cyborgsim.training.human_classifier import (
    DISTANCE_BANDS_M,
    band_accuracy,
    band_mask,
    dataset_features,
)
from cyborgsim.training.thermal_frames import (
    OTHER_KINDS,
    SHIFTED_RANGES,
    TRAINING_RANGES,
    ThermalDataset,
    generate_dataset,
)

HELD_OUT_SEED_BASE = 1000
SHIFTED_SEED_BASE = 2000
PHASE_III_INFO_PCT = 4.9  # SPEC section 4: Phase II -> III at >= 4.9 % thermal information


def _load(model_path: Path) -> tuple[HumanClassifier, dict]:
    try:
        clf = HumanClassifier.load(model_path)
        manifest_path = model_path.with_name(model_path.stem + ".manifest.json")
        manifest = read_manifest(manifest_path)
    except ClassifierModelError as err:
        raise ScenarioError(str(err)) from None
    return clf, manifest


def _evaluate(clf: HumanClassifier, ds: ThermalDataset) -> dict:
    x = dataset_features(ds)
    p = clf.probability_from_features(x)
    predicted = p >= clf.threshold
    correct = predicted == ds.labels.astype(bool)
    return {"p": p, "predicted": predicted, "correct": correct,
            "distance": ds.column("distance_m"), "kind": ds.column("kind"),
            "info": ds.column("thermal_info_pct")}


def _by_kind(ev: dict) -> dict[str, dict]:
    out = {}
    for kind in sorted(set(ev["kind"])):
        sel = ev["kind"] == kind
        out[kind] = {"n": int(sel.sum()), "accuracy": float(ev["correct"][sel].mean())}
    return out


def _confusion(ev: dict, labels: np.ndarray) -> dict:
    truth = labels.astype(bool)
    pred = ev["predicted"]
    return {
        "true_not_person": {"predicted_not_person": int(np.sum(~truth & ~pred)),
                            "predicted_person": int(np.sum(~truth & pred))},
        "true_person": {"predicted_not_person": int(np.sum(truth & ~pred)),
                        "predicted_person": int(np.sum(truth & pred))},
    }


def _band_counts(distance: np.ndarray) -> dict[str, int]:
    return {k: int(np.sum(band_mask(distance, k))) for k in DISTANCE_BANDS_M}


def _inference_us(clf: HumanClassifier, ds: ThermalDataset, n: int = 400) -> float:
    """Median wall time (us) of one decision (features + model) on the study's frames."""
    times = []
    for i in range(min(n, len(ds))):
        frame, (u, v) = ds.frames_c[i], ds.blob_uv[i]
        t0 = time.perf_counter()
        clf.classify(frame, int(u), int(v))
        times.append(time.perf_counter() - t0)
    return float(np.median(times) * 1e6)


def _plot_accuracy(held: dict, shifted: dict, path: Path) -> None:
    edges = np.array([0.3, 0.5, 0.75, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0])
    fig = Figure(figsize=(7.5, 4.2))
    ax = fig.subplots()
    for ev, label, style in ((held, "held out", "o-"), (shifted, "shifted domain", "s--")):
        d, ok = ev["distance"], ev["correct"]
        mids, acc = [], []
        for lo, hi in itertools.pairwise(edges):
            sel = (d >= lo) & (d < hi)
            if sel.sum() >= 5:
                mids.append((lo + hi) / 2.0)
                acc.append(100.0 * ok[sel].mean())
        ax.plot(mids, acc, style, label=label)
    ax.axhline(90.0, color="grey", ls=":", label="90 %")
    ax.axvspan(0.5, 1.5, color="tab:green", alpha=0.08, label="0.5-1.5 m")
    ax.set_xlabel("distance to the object's nearest point (m)")
    ax.set_ylabel("frames classified correctly (%)")
    ax.set_ylim(0, 102)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left")
    ax.set_title("Shipped human classifier: accuracy against distance")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def _plot_confusion(confusion: dict, path: Path) -> None:
    m = np.array([[confusion["true_not_person"]["predicted_not_person"],
                   confusion["true_not_person"]["predicted_person"]],
                  [confusion["true_person"]["predicted_not_person"],
                   confusion["true_person"]["predicted_person"]]])
    fig = Figure(figsize=(4.2, 3.8))
    ax = fig.subplots()
    ax.imshow(m, cmap="Blues")
    for i in range(2):
        for j in range(2):
            ax.text(j, i, str(m[i, j]), ha="center", va="center",
                    color="white" if m[i, j] > m.max() / 2 else "black")
    ax.set_xticks([0, 1], ["not person", "person"])
    ax.set_yticks([0, 1], ["not person", "person"])
    ax.set_xlabel("predicted")
    ax.set_ylabel("true")
    ax.set_title("Held-out confusion matrix")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def _plot_misclassified(ds: ThermalDataset, ev: dict, path: Path, n_max: int = 24) -> None:
    wrong = np.flatnonzero(~ev["correct"])
    pick = wrong[np.linspace(0, wrong.size - 1, min(n_max, wrong.size)).astype(int)] if (
        wrong.size) else wrong
    cols = 6
    rows = max(1, -(-pick.size // cols))
    fig = Figure(figsize=(2.0 * cols, 2.25 * rows))
    axes = np.atleast_1d(fig.subplots(rows, cols)).ravel()
    for ax in axes:
        ax.axis("off")
    for ax, i in zip(axes, pick, strict=False):
        frame = ds.frames_c[i]
        ax.imshow(frame, cmap="inferno", extent=(0.5, 32.5, 32.5, 0.5))
        u, v = ds.blob_uv[i]
        ax.plot(u, v, "+", color="cyan", ms=8, mew=1.5)
        d = ev["distance"][i]
        where = "" if np.isnan(d) else f" {d:.1f} m"
        ax.set_title(f"{ev['kind'][i]}{where}\np(person)={ev['p'][i]:.2f} "
                     f"{frame.min():.0f}-{frame.max():.0f} C", fontsize=7)
    fig.suptitle(f"Misclassified held-out frames ({pick.size} of {wrong.size}); + blob centre",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def _progress(label: str) -> Callable[[int, int, float], None]:
    state = {"last": -1.0}

    def report(done: int, total: int, elapsed_s: float) -> None:
        if done == total or elapsed_s - state["last"] >= 10.0:
            state["last"] = elapsed_s
            print(f"{label}: {done}/{total} scenes, {elapsed_s:.0f} s", file=sys.stderr,
                  flush=True)
    return report


def run_classifier_study(out_dir: Path, seed: int = 0, n_scenes: int = 2000,
                         model_path: Path = DEFAULT_MODEL_PATH) -> dict:
    """Evaluate the model at ``model_path`` (default: the shipped one); write ``summary.json``,
    ``details.json`` and the plots to ``out_dir``; return the summary."""
    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    model_path = Path(model_path)
    clf, manifest = _load(model_path)
    held_seed, shifted_seed = HELD_OUT_SEED_BASE + seed, SHIFTED_SEED_BASE + seed
    train_seed = manifest.get("data_seed")
    if train_seed in (held_seed, shifted_seed):
        raise ScenarioError(f"--seed {seed} gives evaluation data seed {train_seed}, the "
                            f"model's training seed ({model_path}); choose another --seed")
    held_ds = generate_dataset(n_scenes, held_seed, TRAINING_RANGES,
                               progress=_progress("held-out scenes"))
    shifted_ds = generate_dataset(max(1, n_scenes // 2), shifted_seed, SHIFTED_RANGES,
                                  progress=_progress("shifted-domain scenes"))
    held, shifted = _evaluate(clf, held_ds), _evaluate(clf, shifted_ds)
    confusion = _confusion(held, held_ds.labels)
    fpr = {}
    for kind in OTHER_KINDS:
        sel = held["kind"] == kind
        fpr[kind] = float(held["predicted"][sel].mean()) if sel.any() else None
    summary = {
        "accuracy_by_band": band_accuracy(held["correct"], held["distance"]),
        "shifted_accuracy_by_band": band_accuracy(shifted["correct"], shifted["distance"]),
        "false_positive_rate_by_class": fpr,
        "confusion_matrix": confusion,
        "model_bytes": model_path.stat().st_size,
        "inference_us": _inference_us(clf, held_ds),
    }
    gated = held["info"] >= PHASE_III_INFO_PCT
    shifted_gated = shifted["info"] >= PHASE_III_INFO_PCT
    details = {
        "model": str(model_path),
        "manifest": manifest,
        "seed": seed,
        "held_out_data_seed": held_seed,
        "shifted_data_seed": shifted_seed,
        "held_out_frames": len(held_ds),
        "shifted_frames": len(shifted_ds),
        "held_out_frames_by_band": _band_counts(held["distance"]),
        "shifted_frames_by_band": _band_counts(shifted["distance"]),
        "held_out_accuracy": float(held["correct"].mean()),
        "shifted_accuracy": float(shifted["correct"].mean()),
        "held_out_accuracy_by_kind": _by_kind(held),
        "shifted_accuracy_by_kind": _by_kind(shifted),
        "phase_iii_gate": f"frames with thermal information >= {PHASE_III_INFO_PCT} %",
        "held_out_gated_frames": int(gated.sum()),
        "held_out_gated_accuracy_by_band": band_accuracy(held["correct"][gated],
                                                         held["distance"][gated]),
        "shifted_gated_accuracy_by_band": band_accuracy(shifted["correct"][shifted_gated],
                                                        shifted["distance"][shifted_gated]),
        "shifted_false_positive_rate_by_class": {
            k: float(shifted["predicted"][shifted["kind"] == k].mean())
            for k in OTHER_KINDS if np.any(shifted["kind"] == k)},
        "model_parameters": clf.n_parameters,
        "inference_us_note": "median of one classify() call (features + model) here, Python",
        "held_out_ranges": held_ds.info["ranges"],
        "shifted_ranges": shifted_ds.info["ranges"],
        "gait_camera_poses": {k: v for k, v in held_ds.info.items() if k.startswith("gait")},
        "runtime_s": time.perf_counter() - t0,
    }
    _plot_accuracy(held, shifted, out_dir / "accuracy_vs_distance.png")
    _plot_confusion(confusion, out_dir / "confusion_matrix.png")
    _plot_misclassified(held_ds, held, out_dir / "misclassified_frames.png")
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    (out_dir / "details.json").write_text(json.dumps(details, indent=2, default=str))
    return summary


def bench_classifier(n_scenes: int = 20, repeats: int = 20, seed: int = 5000) -> dict:
    """Inference time of the shipped classifier (median us per frame, features + model) on
    generated frames, and its file size in bytes."""
    clf, _ = _load(DEFAULT_MODEL_PATH)
    ds = generate_dataset(n_scenes, seed, TRAINING_RANGES)
    times = []
    for _ in range(repeats):
        for frame, (u, v) in zip(ds.frames_c, ds.blob_uv, strict=True):
            t0 = time.perf_counter()
            clf.classify(frame, int(u), int(v))
            times.append(time.perf_counter() - t0)
    return {"classifier_inference_us": float(np.median(times) * 1e6),
            "classifier_inference_p95_us": float(np.percentile(times, 95) * 1e6),
            "classifier_model_bytes": DEFAULT_MODEL_PATH.stat().st_size}


STUDY = Study(
    "classifier", "the shipped human classifier on held-out scenes (other seeds) and on a "
    "shifted domain, by distance band",
    (seed_option(), Option("scenes", 2000, "held-out scenes (the shifted domain gets half as "
                           "many)", number(int, 10, 1000000))),
    lambda out, o, runner: run_classifier_study(out, seed=o["seed"], n_scenes=o["scenes"]))
