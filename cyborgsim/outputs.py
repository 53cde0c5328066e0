"""Output folders that are never left half-written, and small writers (JSON, CSV)."""

from __future__ import annotations

import contextlib
import datetime
import json
import shutil
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np

from cyborgsim.constants import REPO_ROOT
from cyborgsim.interrupts import signals_deferred


def default_out_dir(kind: str) -> Path:
    """A new folder under runs/ named after what runs and when (UTC)."""
    stamp = datetime.datetime.now(datetime.UTC).strftime("%Y%m%d-%H%M%S-%f")
    return REPO_ROOT / "runs" / f"{kind}-{stamp}"


@contextlib.contextmanager
def staged_output(out_dir: Path) -> Iterator[Path]:
    """Yield a staging folder that becomes ``out_dir`` only when the block finishes.

    On an exception the staging folder is removed, so a failed run leaves nothing behind.
    A run interrupted with Ctrl-C is expected to catch the interrupt itself, write what it
    recorded and finish the block, so that what it recorded is kept.
    """
    out_dir = Path(out_dir)
    if out_dir.exists() and any(out_dir.iterdir()):
        raise FileExistsError(f"{out_dir}: output folder exists and is not empty")
    staging = out_dir.with_name(out_dir.name + ".partial")
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir(parents=True)
    try:
        yield staging
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    with signals_deferred():  # a signal now would lose a finished output
        if out_dir.exists():
            out_dir.rmdir()
        staging.rename(out_dir)


def _jsonable(value):
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, np.floating | float):
        v = float(value)
        return v if np.isfinite(v) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, Path):
        return str(value)
    return value


def write_json(path: Path, data: dict) -> None:
    path.write_text(json.dumps(_jsonable(data), indent=2) + "\n")


def write_csv(path: Path, header: Sequence[str], rows: np.ndarray) -> None:
    """Write a float table with a header line (``%.9g``)."""
    np.savetxt(path, np.asarray(rows, dtype=float), delimiter=",", header=",".join(header),
               comments="", fmt="%.9g")
