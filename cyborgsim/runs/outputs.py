"""Output folders that are never left half-written, and small writers (JSON, CSV)."""

from __future__ import annotations

import contextlib
import dataclasses
import datetime
import fcntl
import json
import os
import shutil
import signal
import sys
import threading
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np

from cyborgsim.constants import REPO_ROOT
from cyborgsim.runs.interrupts import signals_deferred


def default_out_dir(kind: str) -> Path:
    """A new folder under runs/ named after what runs and when (UTC)."""
    stamp = datetime.datetime.now(datetime.UTC).strftime("%Y%m%d-%H%M%S-%f")
    return REPO_ROOT / "runs" / f"{kind}-{stamp}"


class OutputInUseError(FileExistsError):
    """Another live run holds the output folder's lock."""


class OutputLock:
    """Exclusive use of an output folder by one run: the lock file ``<folder>.lock`` beside it,
    holding the owner's pid, locked with ``flock`` while the run writes the folder.

    The kernel drops the lock when its process ends however it ends, so a lock file left by a
    dead (killed) run is taken over; a live one is refused with OutputInUseError. Reentry from
    the same process on the same folder is refused too. The lock file is removed on release."""

    def __init__(self, folder: Path):
        folder = Path(folder)
        self.folder = folder
        self.path = folder.with_name(folder.name + ".lock")
        self._fd: int | None = None

    def acquire(self) -> OutputLock:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        while True:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                owner = os.read(fd, 32).decode(errors="replace").strip() or "unknown"
                os.close(fd)
                raise OutputInUseError(
                    f"{self.folder}: in use by another run (process {owner}; lock file "
                    f"{self.path}); wait for it to end or choose another --out") from None
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if same:  # not a file its last owner unlinked while this run waited to lock it
                break
            os.close(fd)
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self._fd = fd
        return self

    def release(self) -> None:
        if self._fd is None:
            return
        with contextlib.suppress(FileNotFoundError):
            self.path.unlink()
        os.close(self._fd)
        self._fd = None

    def __enter__(self) -> OutputLock:
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()


def _raise_interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """While the block runs, SIGTERM (what job schedulers send) raises KeyboardInterrupt like
    Ctrl-C, so the block's clean-up runs. Only where SIGTERM still has its default action and
    in the main thread; anyone who installed their own handler keeps it."""
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL):
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        yield
    finally:
        if signal.getsignal(signal.SIGTERM) is _raise_interrupt:  # not replaced meanwhile
            signal.signal(signal.SIGTERM, previous)


def _check_out_dir(out_dir: Path) -> None:
    if out_dir.is_symlink() or (out_dir.exists() and not out_dir.is_dir()):
        raise FileExistsError(f"{out_dir}: exists and is not a folder")
    if out_dir.exists() and any(out_dir.iterdir()):
        raise FileExistsError(f"{out_dir}: output folder exists and is not empty")


@contextlib.contextmanager
def staged_output(out_dir: Path) -> Iterator[Path]:
    """Yield a staging folder ``<out_dir>.partial`` that becomes ``out_dir`` only when the
    block finishes, holding ``OutputLock(out_dir)`` throughout.

    On an exception (SIGTERM included: it raises KeyboardInterrupt here) the staging folder
    this run made is removed, so a failed run leaves nothing behind. An existing
    ``<out_dir>.partial`` is never touched: the run is refused. A run interrupted with Ctrl-C
    is expected to catch the interrupt itself, write what it recorded and finish the block, so
    that what it recorded is kept.
    """
    out_dir = Path(out_dir)
    staging = out_dir.with_name(out_dir.name + ".partial")
    with OutputLock(out_dir), sigterm_as_interrupt():
        _check_out_dir(out_dir)
        if staging.exists() or staging.is_symlink():
            raise FileExistsError(f"{staging}: exists and was not made by this run (left by "
                                  "an interrupted one?); move it away or choose another --out")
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


PARTIAL_MARKER = ".cyborgsim-partial"


@dataclasses.dataclass
class ResumableStage:
    """The staging folder of a resumable run: ``path`` (``<out>.partial``); ``resumed``: it was
    left by an earlier run of the same command; set ``finished`` when the run is complete."""

    path: Path
    resumed: bool
    finished: bool = False


@contextlib.contextmanager
def resumable_output(out_dir: Path, kind: str) -> Iterator[ResumableStage]:
    """Like ``staged_output``, for runs whose trial files must survive an interruption
    (studies on ``cyborgsim.studies.runner``). The staging folder ``<out_dir>.partial`` is
    marked as made by a ``kind`` run (e.g. ``"study natural"``); given the same ``out_dir``
    again, a ``kind`` run resumes in it. It becomes ``out_dir`` when the block ends with
    ``finished`` set; otherwise (interrupted, failed) it stays as ``<out_dir>.partial``, unless
    this run made it and wrote nothing into it, in which case it is removed. A ``.partial``
    folder without the marker, or made by another kind of run, is never touched: refused."""
    out_dir = Path(out_dir)
    staging = out_dir.with_name(out_dir.name + ".partial")
    marker = staging / PARTIAL_MARKER
    with OutputLock(out_dir), sigterm_as_interrupt():
        _check_out_dir(out_dir)
        created = not (staging.exists() or staging.is_symlink())
        if created:
            staging.mkdir(parents=True)
            marker.write_text(json.dumps({"kind": kind}) + "\n")
        else:
            try:
                made_by = json.loads(marker.read_text())["kind"]
            except (OSError, ValueError, KeyError, TypeError):
                raise FileExistsError(f"{staging}: exists and was not made by cyborgsim; "
                                      "move it away or choose another --out") from None
            if made_by != kind:
                raise FileExistsError(f"{staging}: holds an unfinished {made_by!r} run, not "
                                      f"{kind!r}; choose another --out")
        stage = ResumableStage(staging, resumed=not created)
        try:
            yield stage
        except BaseException:
            _keep_or_remove(staging, created, out_dir)
            raise
        if not stage.finished:
            _keep_or_remove(staging, created, out_dir)
            return
        with signals_deferred():  # a signal now would lose a finished output
            marker.unlink()
            if out_dir.exists():
                out_dir.rmdir()
            staging.rename(out_dir)


def _keep_or_remove(staging: Path, created: bool, out_dir: Path) -> None:
    written = [p for p in staging.rglob("*") if p.is_file() and p.name != PARTIAL_MARKER]
    if created and not written:
        shutil.rmtree(staging, ignore_errors=True)
        return
    print(f"kept {staging}: to resume, run the same command with --out {out_dir}",
          file=sys.stderr)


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


def report_progress(label: str, done: int, total: int, unit: str) -> None:
    """One line on stderr after each finished item of a study, e.g. ``gait: 3/7 walks``."""
    print(f"{label}: {done}/{total} {unit}", file=sys.stderr, flush=True)
