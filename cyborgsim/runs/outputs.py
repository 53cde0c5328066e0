"""Output folders that are never left half-written, and small writers (JSON, CSV)."""

from __future__ import annotations

import contextlib
import dataclasses
import datetime
import fcntl
import json
import os
import re
import shutil
import signal
import stat
import sys
import tempfile
import threading
import uuid
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np

from cyborgsim.constants import REPO_ROOT
from cyborgsim.runs.interrupts import signals_deferred
from cyborgsim.schema import ScenarioError


def default_out_dir(kind: str) -> Path:
    """A new folder under runs/ named after what runs (``kind``, e.g. a scenario's name: any
    character but letters, digits, '.', '_' and '-' becomes '_', so it stays in runs/) and
    when (UTC)."""
    stamp = datetime.datetime.now(datetime.UTC).strftime("%Y%m%d-%H%M%S-%f")
    return REPO_ROOT / "runs" / (re.sub(r"[^A-Za-z0-9._-]", "_", kind).lstrip(".") + f"-{stamp}")


class OutputInUseError(FileExistsError):
    """Another live run holds the output folder's lock."""


LOCK_TEXT = "cyborgsim output lock pid {pid}\n"  # what a lock file of this program holds
_LOCK_PATTERN = re.compile(r"cyborgsim output lock pid (\d+)\n")
RESERVED_SUFFIXES = (".partial", ".lock")  # a run's staging folder and lock beside its --out


class OutputLock:
    """Exclusive use of an output folder by one run: the lock file ``<folder>.lock`` beside it,
    holding ``LOCK_TEXT`` (the owner's pid), locked with ``flock`` while the run writes.

    The lock file is made whole under a temporary name, locked, then linked into place
    (``link`` never replaces a file and never follows a symlink), so a lock file is never
    seen empty or unlocked while its run lives. A lock file of ours that no process holds
    (the kernel drops a ``flock`` when its process ends however it ends, so a reused pid
    cannot keep it) was left by a dead run and is taken over; a live one is refused with
    OutputInUseError (reentry from the same process too). Anything else of that name (a
    user's file, a folder, a symlink) is never read past its first bytes, written or removed:
    refused with FileExistsError. Release removes only the lock file this run holds."""

    def __init__(self, folder: Path):
        folder = Path(folder)
        self.folder = folder
        self.path = folder.with_name(folder.name + ".lock")
        self._fd: int | None = None
        self._id: tuple[int, int] | None = None

    def acquire(self) -> OutputLock:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = None
        while fd is None:  # None: the name was taken or freed meanwhile; look again
            fd = self._create()
            if fd is None:
                fd = self._take_over()
        self._fd = fd
        st = os.fstat(fd)
        self._id = (st.st_dev, st.st_ino)
        return self

    def _create(self) -> int | None:
        """A new lock file in place, locked (its descriptor); None if the name is taken."""
        temp = self.path.with_name(f".{self.path.name}.{os.getpid()}-{uuid.uuid4().hex[:8]}")
        fd = os.open(temp, os.O_RDWR | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            os.write(fd, LOCK_TEXT.format(pid=os.getpid()).encode())
            os.link(temp, self.path, follow_symlinks=False)
        except BaseException as err:
            os.close(fd)
            if isinstance(err, FileExistsError):
                return None
            raise
        finally:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(temp)
        return fd

    def _take_over(self) -> int | None:
        """The existing lock file, if it is ours and no live run holds it (its descriptor,
        locked, now naming this process); None if it vanished meanwhile."""
        foreign = FileExistsError(f"{self.path}: exists and was not made by cyborgsim (the "
                                  f"lock of --out {self.folder} would be there); move it away "
                                  "or choose another --out")
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_NOFOLLOW | os.O_NONBLOCK)
        except FileNotFoundError:
            return None
        except OSError:  # a symlink, a folder, a file this user may not write
            raise foreign from None
        try:
            st = os.fstat(fd)
            found = _LOCK_PATTERN.fullmatch(os.read(fd, 64).decode(errors="replace")) \
                if stat.S_ISREG(st.st_mode) else None
            if found is None:
                raise foreign
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise OutputInUseError(
                    f"{self.folder}: in use by another run (process {found[1]}; lock file "
                    f"{self.path}); wait for it to end or choose another --out") from None
            if not _same_file(self.path, st):  # unlinked by its owner while this run looked
                os.close(fd)
                return None
            os.ftruncate(fd, 0)
            os.pwrite(fd, LOCK_TEXT.format(pid=os.getpid()).encode(), 0)
        except BaseException:
            os.close(fd)
            raise
        return fd

    def release(self) -> None:
        if self._fd is None:
            return
        with contextlib.suppress(FileNotFoundError):
            st = os.lstat(self.path)
            if (st.st_dev, st.st_ino) == self._id:
                self.path.unlink()
        os.close(self._fd)
        self._fd = None

    def __enter__(self) -> OutputLock:
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()


def _same_file(path: Path, st: os.stat_result) -> bool:
    try:
        now = os.lstat(path)
    except FileNotFoundError:
        return False
    return (now.st_dev, now.st_ino) == (st.st_dev, st.st_ino)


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


PARTIAL_MARKER = ".cyborgsim-partial"  # in every staging folder from its creation: ours, in use


def check_out(out: Path) -> None:
    """Refuse, in one line (ScenarioError), an ``--out`` that cannot become a new output
    folder: '', '.', '..' or '/'; a name ending in ``.partial`` or ``.lock`` (a run's staging
    folder and lock are named so); one inside a run's staging folder or inside the output
    folder of a live run; a file; one where nothing can be written."""
    _refuse_reserved(out)
    if out.exists() and not out.is_dir():
        raise ScenarioError(f"--out {out}: exists and is not a folder")
    parent = out.parent
    while not parent.exists():
        parent = parent.parent
    try:  # os.access is no proof (root, read-only mounts, /proc): try writing there
        if not parent.is_dir():
            raise NotADirectoryError
        tempfile.TemporaryFile(dir=parent).close()
    except OSError:
        raise ScenarioError(f"--out {out}: cannot create it ({parent} is not a writable "
                            f"folder)") from None


def _refuse_reserved(out: Path) -> None:
    """The part of ``check_out`` that every output context checks again."""
    absolute = Path(os.path.abspath(out))
    if out.name in ("", "..") or absolute == Path(absolute.anchor):
        raise ScenarioError(f"--out {str(out)!r}: name a new folder to write into (not '', "
                            "'.', '..' or '/')")
    if out.name.endswith(RESERVED_SUFFIXES):
        raise ScenarioError(f"--out {out}: names ending in .partial or .lock are those of the "
                            "staging folders and locks of runs; choose another --out")
    try:
        resolved = out.resolve()
    except (OSError, RuntimeError):  # a symlink loop: nothing to resolve
        resolved = absolute
    for folder in {*absolute.parents, *resolved.parents}:
        if os.path.isfile(folder / PARTIAL_MARKER):
            raise ScenarioError(f"--out {out}: inside {folder}, the staging folder of a run; "
                                "choose another --out")
        if folder.name and _held(folder.with_name(folder.name + ".lock")):
            raise ScenarioError(f"--out {out}: inside {folder}, the output folder of a run "
                                "still going; choose another --out")


def _held(lock: Path) -> bool:
    """Whether ``lock`` is a lock file of ours that a live run holds."""
    try:
        fd = os.open(lock, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
    except OSError:
        return False
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode) or not _LOCK_PATTERN.fullmatch(
                os.read(fd, 64).decode(errors="replace")):
            return False
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        return False
    except BlockingIOError:
        return True
    finally:
        os.close(fd)


def _check_out_dir(out_dir: Path) -> None:
    _refuse_reserved(out_dir)
    if out_dir.is_symlink() or (out_dir.exists() and not out_dir.is_dir()):
        raise FileExistsError(f"{out_dir}: exists and is not a folder")
    if out_dir.exists() and any(out_dir.iterdir()):
        raise FileExistsError(f"{out_dir}: output folder exists and is not empty")


def _make_staging(staging: Path, marker: dict) -> None:
    """Make the staging folder, marked as ours from the start (``PARTIAL_MARKER``)."""
    staging.mkdir(parents=True)  # never an existing one
    (staging / PARTIAL_MARKER).write_text(json.dumps(marker) + "\n")


def _publish(staging: Path, out_dir: Path) -> None:
    """Unmark the finished staging folder and rename it to ``out_dir``, whole."""
    with signals_deferred():  # a signal now would lose a finished output
        (staging / PARTIAL_MARKER).unlink()
        if out_dir.exists():
            out_dir.rmdir()
        staging.rename(out_dir)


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
    _refuse_reserved(out_dir)
    with OutputLock(out_dir), sigterm_as_interrupt():
        _check_out_dir(out_dir)
        if staging.exists() or staging.is_symlink():
            raise FileExistsError(f"{staging}: exists and was not made by this run (left by "
                                  "an interrupted one?); move it away or choose another --out")
        _make_staging(staging, {"resumable": False})
        try:
            yield staging
        except BaseException:
            shutil.rmtree(staging, ignore_errors=True)
            raise
        _publish(staging, out_dir)


@dataclasses.dataclass
class ResumableStage:
    """The staging folder of a resumable run: ``path`` (``<out>.partial``); ``resumed``: it was
    left by an earlier run of the same command; set ``finished`` when the run is complete."""

    path: Path
    resumed: bool
    finished: bool = False


@contextlib.contextmanager
def resumable_output(out_dir: Path, kind: str,
                     options: dict | None = None) -> Iterator[ResumableStage]:
    """Like ``staged_output``, for runs whose trial files must survive an interruption
    (studies on ``cyborgsim.studies.runner``). The staging folder ``<out_dir>.partial`` is
    marked as made by a ``kind`` run (e.g. ``"study natural"``) with ``options`` (those that
    shape its results); given the same ``out_dir`` again, a ``kind`` run with the same options
    resumes in it (a folder marked before options were recorded resumes with any). It becomes
    ``out_dir`` when the block ends with ``finished`` set; otherwise (interrupted, failed) it
    stays as ``<out_dir>.partial``, unless this run made it and wrote nothing into it, in which
    case it is removed. A ``.partial`` folder without the marker, or made by another kind of
    run or with other options, is never touched: refused."""
    out_dir = Path(out_dir)
    staging = out_dir.with_name(out_dir.name + ".partial")
    options = json.loads(json.dumps(_jsonable(options or {})))
    _refuse_reserved(out_dir)
    with OutputLock(out_dir), sigterm_as_interrupt():
        _check_out_dir(out_dir)
        created = not (staging.exists() or staging.is_symlink())
        if created:
            _make_staging(staging, {"resumable": True, "kind": kind, "options": options})
        else:
            _check_resumable(staging, kind, options)
        stage = ResumableStage(staging, resumed=not created)
        try:
            yield stage
        except BaseException:
            _keep_or_remove(staging, created, out_dir)
            raise
        if not stage.finished:
            _keep_or_remove(staging, created, out_dir)
            return
        _publish(staging, out_dir)


def _check_resumable(staging: Path, kind: str, options: dict) -> None:
    """Refuse to resume in ``staging`` unless a ``kind`` run with ``options`` made it."""
    try:
        marker = json.loads((staging / PARTIAL_MARKER).read_text())
        made_by = marker["kind"] if marker.get("resumable", True) else None
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        raise FileExistsError(f"{staging}: exists and was not made by cyborgsim; "
                              "move it away or choose another --out") from None
    if made_by is None:
        raise FileExistsError(f"{staging}: left by a stopped run that cannot be resumed; move "
                              "it away or choose another --out")
    if made_by != kind:
        raise FileExistsError(f"{staging}: holds an unfinished {made_by!r} run, not {kind!r}; "
                              "choose another --out")
    made_with = marker.get("options", options)
    if made_with != options:
        differ = ", ".join(f"--{k.replace('_', '-')} {made_with.get(k)!r} (given: "
                           f"{options.get(k)!r})" for k in sorted({*made_with, *options})
                           if made_with.get(k) != options.get(k))
        raise FileExistsError(f"{staging}: holds an unfinished {kind!r} run made with {differ}; "
                              "resume it with those options or choose another --out")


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
