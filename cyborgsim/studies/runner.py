"""One study runner for every study: trials on Dask distributed, each kept on disk as it ends.

A study lists its trials (``Trial``: a filesystem-safe key and the JSON parameters of one call of
a module-level trial function) and hands them to ``run_trials``. The trials run in Dask worker
processes: by default on an embedded ``LocalCluster`` (``workers`` processes, one thread each),
or on an existing cluster (``scheduler``: its address, e.g. ``tcp://10.0.0.5:8786``).

Each finished trial is written at once and atomically (a temporary file, then ``os.replace``) to
``trial_dir/<key>.json``, with the trial function's name, the parameters it ran with and the
fingerprint of the code that made it (``code_fingerprint``: the package version and SHA-256
hashes of the model files and of the source; source files rather than the git commit, so that
it works in an install without git and counts uncommitted edits). A rerun reuses a trial file
only when all three match; one made with other parameters, or by other code (one line says how
many), or one that cannot be read (corrupt, truncated), is computed again (the latter with a
warning). So an
interrupted study loses only the trials under way: Ctrl-C or SIGTERM stops the run, keeps what
finished and returns ``interrupted=True``. Two runs writing to one trial folder at once are
refused (the folder's lock, ``cyborgsim.runs.outputs.OutputLock``). Each run that computed trials
adds its ``TrialResults.summary()`` (workers, trials computed and reused, wall-clock time) to
``trial_dir/_runs.json``.

Worker processes are started by ``spawn``: a script that calls ``run_trials`` must do so under
``if __name__ == "__main__":`` (``python -m cyborgsim`` does). They ignore Ctrl-C, which the
calling process handles.

Trial files are Python's JSON, which keeps NaN and infinities (as ``NaN``, ``Infinity``), so a
result read back from its file equals the one just computed; results are always handed back
as read from JSON, whether computed now or earlier.
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import datetime
import functools
import hashlib
import json
import logging
import os
import re
import signal
import socket
import sys
import time
import uuid
import warnings
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

from cyborgsim import __version__
from cyborgsim.constants import REPO_ROOT
from cyborgsim.runs import interrupts
from cyborgsim.runs.outputs import OutputLock, sigterm_as_interrupt
from cyborgsim.runs.progress import Progress
from cyborgsim.schema import ScenarioError

CONNECT_TIMEOUT_S = 5.0  # an existing scheduler that does not answer within this is an error
TRIAL_FILE_FORMAT = 1
# What the trials' results depend on besides their parameters (REPO_ROOT-relative globs).
MODEL_FILES = ("models/cockroach/*.xml", "controllers/data/*")
SOURCE_FILES = ("cyborgsim/**/*.py", "controllers/**/*.py")
KEY_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")
RUN_LOG = "_runs.json"  # beside the trial files (no key starts with "_"): one entry per run


class RunnerError(ScenarioError):
    """A runner input that cannot be used (bad worker count, unreachable scheduler): one line
    for the user; the CLI exits 2."""


class TrialFileWarning(UserWarning):
    """A trial file that could not be read and is computed again."""


@dataclasses.dataclass(frozen=True)
class RunnerConfig:
    """Where trials run: ``workers`` processes of an embedded LocalCluster (None: one per CPU
    core, never more than there are trials to compute), or the existing cluster whose scheduler
    is at ``scheduler``. ``progress``: a progress bar on stderr."""

    workers: int | None = None
    scheduler: str | None = None
    progress: bool = True


@dataclasses.dataclass(frozen=True)
class Trial:
    """One trial: ``key`` names its file (letters, digits, ``.``, ``_``, ``-``; unique within a
    study); ``params`` are the JSON-serialisable arguments of the trial function."""

    key: str
    params: dict


@dataclasses.dataclass
class TrialResults:
    """What ``run_trials`` got: ``results`` (key -> the trial function's dict, for every
    finished trial, in the order the trials were given); ``interrupted`` (Ctrl-C or SIGTERM
    stopped the run); ``recomputed`` (keys computed by this run, in the order they finished:
    new trials, and trials whose file was stale or unreadable); ``skipped`` (keys whose file
    from an earlier run was reused). ``workers``: the worker processes (threads for an existing
    cluster) that ran them (0: none were needed); ``scheduler``: ``"local"`` or the address;
    ``wall_clock_s``: the whole call, cluster start included; ``cluster_start_s``: the part
    spent starting or connecting to the cluster; ``trial_s``: key -> seconds the trial function
    ran in its worker (for every finished trial, earlier runs' included)."""

    results: dict[str, dict]
    interrupted: bool
    recomputed: list[str]
    skipped: list[str]
    workers: int = 0
    scheduler: str = "local"
    wall_clock_s: float = 0.0
    cluster_start_s: float = 0.0
    trial_s: dict[str, float] = dataclasses.field(default_factory=dict)

    def summary(self) -> dict:
        """The runner's part of a study's summary.json: how many trials, where and how long
        (the speed-up of N workers over 1 is the ratio of two runs' ``wall_clock_s``)."""
        return {"workers": self.workers, "scheduler": self.scheduler,
                "trials_finished": len(self.results), "trials_computed": len(self.recomputed),
                "trials_reused": len(self.skipped), "interrupted": self.interrupted,
                "wall_clock_s": self.wall_clock_s, "cluster_start_s": self.cluster_start_s,
                "trial_s_total": sum(self.trial_s.values())}


def _files_hash(patterns: Sequence[str]) -> str:
    """SHA-256 over the files matching ``patterns`` under REPO_ROOT, each by its relative path
    and its bytes, in sorted order."""
    digest = hashlib.sha256()
    files = sorted({f for p in patterns for f in REPO_ROOT.glob(p) if f.is_file()})
    for f in files:
        digest.update(f.relative_to(REPO_ROOT).as_posix().encode() + b"\0")
        digest.update(f.read_bytes() + b"\0")
    return digest.hexdigest()


@functools.cache
def code_fingerprint() -> dict[str, str]:
    """What made a trial's result, stored in its file: the package version, and SHA-256
    hashes of the model files (``MODEL_FILES``: the MJCF models and the backpack's shipped
    data) and of every .py file of ``cyborgsim`` and ``controllers`` (``SOURCE_FILES``).
    Computed once per process (tens of ms)."""
    return {"version": __version__, "models_sha256": _files_hash(MODEL_FILES),
            "source_sha256": _files_hash(SOURCE_FILES)}


def run_trials(fn: Callable[[dict], dict], trials: Sequence[Trial], trial_dir: Path,
               config: RunnerConfig = RunnerConfig(), desc: str = "trials") -> TrialResults:
    """Run ``fn(trial.params)`` for every trial without a valid file in ``trial_dir``, on
    Dask, writing each result to ``trial_dir/<key>.json`` as it finishes (see the module
    docstring). ``fn`` must be a module-level function returning a JSON-serialisable dict.
    An exception in a trial stops the run and is raised here (finished trials are kept)."""
    started = time.perf_counter()
    _check(trials, config)
    trial_dir = Path(trial_dir)
    trial_dir.mkdir(parents=True, exist_ok=True)
    function = f"{fn.__module__}.{fn.__qualname__}"
    with OutputLock(trial_dir), sigterm_as_interrupt():
        out = TrialResults({}, False, [], [], scheduler=config.scheduler or "local")
        try:
            interrupts.check()  # a Ctrl-C at start-up may have been swallowed on the way here
            pending = _reuse_finished(trials, trial_dir, function, out)
            if pending:
                _compute(fn, pending, trial_dir, function, config, out,
                         (len(trials), len(out.skipped), desc), started)
        except KeyboardInterrupt:
            out.interrupted = True
        ordered = {t.key: out.results[t.key] for t in trials if t.key in out.results}
        out.results = ordered
        out.wall_clock_s = time.perf_counter() - started
        if out.recomputed:
            _log_run(trial_dir / RUN_LOG, out, desc)
        return out


def _reuse_finished(trials: Sequence[Trial], trial_dir: Path, function: str,
                    out: TrialResults) -> list[Trial]:
    """Put the trials with a valid file into ``out`` (results, trial_s, skipped); the others,
    to compute."""
    pending: list[Trial] = []
    stale = {"stale": 0, "outdated": 0}
    for trial in trials:
        found = _read_trial(trial_dir / f"{trial.key}.json", function, trial.params)
        if found is None or isinstance(found, str):
            if found is not None:
                stale[found] += 1
            pending.append(trial)
        else:
            out.results[trial.key], out.trial_s[trial.key] = found
            out.skipped.append(trial.key)
    if stale["stale"]:
        print(f"{trial_dir}: {stale['stale']} trial file(s) were made with other parameters; "
              "computing them again", file=sys.stderr)
    if stale["outdated"]:
        print(f"{trial_dir}: {stale['outdated']} trial file(s) were made by other code "
              f"(cyborgsim version, model or source hash differs); computing them again",
              file=sys.stderr)
    return pending


def _check(trials: Sequence[Trial], config: RunnerConfig) -> None:
    if config.workers is not None and (isinstance(config.workers, bool)
                                       or not isinstance(config.workers, int)
                                       or config.workers < 1):
        raise RunnerError(f"workers must be an integer >= 1, got {config.workers!r}")
    if config.workers is not None and config.scheduler is not None:
        raise RunnerError("workers applies to the embedded cluster only; an existing cluster "
                          "(scheduler) has the workers it was started with")
    seen: set[str] = set()
    for trial in trials:
        if not KEY_PATTERN.fullmatch(trial.key):
            raise ValueError(f"trial key {trial.key!r}: use letters, digits, '.', '_', '-' "
                             "(not first)")
        if trial.key in seen:
            raise ValueError(f"trial key {trial.key!r} given twice")
        seen.add(trial.key)
        try:
            json.dumps(trial.params)
        except (TypeError, ValueError) as err:
            raise ValueError(f"trial {trial.key}: params are not JSON-serialisable: "
                             f"{err}") from None


def _read_trial(path: Path, function: str,
                params: dict) -> tuple[dict, float] | str | None:
    """A trial file's (result, seconds); ``"stale"`` if made by another function or with
    other parameters, ``"outdated"`` if by other code (``code_fingerprint``); None if there is
    none or it cannot be read (with a warning)."""
    if not path.exists():
        return None
    try:
        stored = json.loads(path.read_text())
        if stored.get("format") != TRIAL_FILE_FORMAT:
            raise ValueError(f"format {stored.get('format')!r}, not {TRIAL_FILE_FORMAT}")
        if stored["function"] != function or stored["params"] != json.loads(json.dumps(params)):
            return "stale"
        if stored.get("code") != code_fingerprint():
            return "outdated"
        result, seconds = stored["result"], float(stored["trial_s"])
        if not isinstance(result, dict):
            raise ValueError("result is not an object")
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError, AttributeError) as err:
        # Shown as "<trial file>:0: TrialFileWarning: ..." (line 0: no source line shown).
        warnings.warn_explicit(f"unreadable trial file ({type(err).__name__}: {err}); "
                               "computing it again", TrialFileWarning, str(path), 0)
        return None
    return result, seconds


def _write_trial(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically: a reader sees the old file or the whole new one."""
    temp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        temp.write_text(text)
        os.replace(temp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            temp.unlink()


def _log_run(path: Path, out: TrialResults, desc: str) -> None:
    """Append this run's ``TrialResults.summary()`` (with its UTC start) to the folder's run
    log, so that every run of a study, resumed ones too, says how many trials it computed
    with how many workers in what time, whatever the study's own summary holds."""
    try:
        runs = json.loads(path.read_text())["runs"]
    except (OSError, ValueError, KeyError, TypeError):
        runs = []
    finished = datetime.datetime.now(datetime.UTC)
    start = finished - datetime.timedelta(seconds=out.wall_clock_s)
    runs.append({"desc": desc, "started_utc": start.isoformat(timespec="seconds"),
                 **out.summary()})
    _write_trial(path, json.dumps({"runs": runs}, indent=1))


def _call_trial(fn: Callable[[dict], dict], key: str, params: dict) -> tuple[str, float]:
    """Run in a worker: the result as JSON text (so that the worker finds what does not
    serialise) and the seconds it took."""
    start = time.perf_counter()
    result = fn(params)
    seconds = time.perf_counter() - start
    if not isinstance(result, dict):
        raise TypeError(f"trial {key}: the trial function returned {type(result).__name__}, "
                        "not a dict")
    try:
        return json.dumps(result), seconds
    except (TypeError, ValueError) as err:
        raise TypeError(f"trial {key}: result is not JSON-serialisable: {err}") from None


def _compute(fn: Callable[[dict], dict], pending: list[Trial], trial_dir: Path, function: str,
             config: RunnerConfig, out: TrialResults, bar: tuple[int, int, str],
             started: float) -> None:
    from distributed import as_completed

    with _client(config, len(pending)) as (client, workers), _progress_bar(
            *bar, config.progress) as progress:
        out.workers = workers
        out.cluster_start_s = time.perf_counter() - started
        # Unique task keys: a shared scheduler must never take another run's trial for ours.
        run_id = uuid.uuid4().hex
        futures = {client.submit(_call_trial, fn, t.key, t.params, key=f"{t.key}-{run_id}"): t
                   for t in pending}
        try:
            for future in as_completed(futures, loop=client.loop):
                interrupts.check()
                trial = futures[future]
                text, seconds = future.result()
                result = json.loads(text)
                _write_trial(trial_dir / f"{trial.key}.json", json.dumps(
                    {"format": TRIAL_FILE_FORMAT, "key": trial.key, "function": function,
                     "params": trial.params, "code": code_fingerprint(), "trial_s": seconds,
                     "result": result}))
                out.results[trial.key] = result
                out.trial_s[trial.key] = seconds
                out.recomputed.append(trial.key)
                progress.update(1)
        finally:
            client.cancel(list(futures))


@contextlib.contextmanager
def _client(config: RunnerConfig, pending: int) -> Iterator[tuple[object, int]]:
    """A Dask client and its worker count: on a new LocalCluster, or connected to
    ``config.scheduler`` (a RunnerError if it does not answer within CONNECT_TIMEOUT_S)."""
    import dask
    from distributed import Client, LocalCluster

    with _quiet_dask(), dask.config.set({"distributed.comm.timeouts.connect":
                                         f"{CONNECT_TIMEOUT_S}s"}):
        if config.scheduler is not None:
            _probe_scheduler(config.scheduler)
            client = Client(config.scheduler, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
            try:
                workers = sum(client.nthreads().values())
                if not workers:
                    print(f"scheduler {config.scheduler}: no workers yet; the trials wait for "
                          "them", file=sys.stderr)
                yield client, workers
            finally:
                client.close()
            return
        workers = min(config.workers or len(os.sched_getaffinity(0)), pending)
        # A signal while the cluster starts or stops is noted and raised after (check()):
        # cutting either half-way leaves worker processes and threads behind.
        try:
            with interrupts.signals_held():
                # Workers log nothing below CRITICAL: a trial's error comes back to the caller
                # through its future, and a run stopped mid-trial would otherwise print the
                # workers' heartbeat tracebacks as the scheduler closes before them.
                cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                       dashboard_address=None, silence_logs=logging.CRITICAL,
                                       preload=[__name__])
        except Exception:
            interrupts.check()  # a terminal's Ctrl-C also stopped a worker as it started
            raise
        try:
            with interrupts.signals_held():
                client = Client(cluster, set_as_default=False)
            try:
                interrupts.check()
                yield client, workers
            finally:
                with interrupts.signals_held():
                    client.close()
        finally:
            with interrupts.signals_held():
                cluster.close()


def dask_setup(worker: object) -> None:
    """Run by each embedded-cluster worker process as it starts (a Dask preload): Ctrl-C is
    left to the parent, which keeps the finished trials and stops the cluster; a worker that
    took it too would only print its own traceback."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _probe_scheduler(address: str) -> None:
    """Ask ``address`` who it is before a Client is made (a Client that fails to connect
    lingers on exit), so that a wrong or dead address is one clear RunnerError in seconds."""
    from distributed.comm.addressing import parse_address, parse_host_port
    from distributed.core import rpc

    try:
        scheme, location = parse_address(address)
        if scheme in ("tcp", "tls"):  # refused at once, rather than retried until the timeout
            socket.create_connection(parse_host_port(location), CONNECT_TIMEOUT_S).close()
    except (TimeoutError, OSError) as err:
        raise RunnerError(f"scheduler {address}: cannot connect ({type(err).__name__}: "
                          f"{err})") from None
    except (ValueError, TypeError) as err:
        raise RunnerError(f"scheduler {address}: not a Dask scheduler address "
                          f"({err})") from None

    async def identity() -> dict:
        remote = rpc(address, timeout=CONNECT_TIMEOUT_S)
        try:
            return await remote.identity()
        finally:
            await remote.close_rpc()

    try:
        who = asyncio.run(asyncio.wait_for(identity(), CONNECT_TIMEOUT_S))
    except (TimeoutError, OSError) as err:
        raise RunnerError(f"scheduler {address}: no answer within {CONNECT_TIMEOUT_S:g} s "
                          f"({type(err).__name__})") from None
    except Exception as err:  # a server that answers, but not in Dask's protocol
        raise RunnerError(f"scheduler {address}: answers, but not as a Dask scheduler "
                          f"({type(err).__name__})") from None
    if not isinstance(who, dict) or who.get("type") != "Scheduler":
        raise RunnerError(f"scheduler {address}: answers, but is not a Dask scheduler")


@contextlib.contextmanager
def _quiet_dask() -> Iterator[None]:
    """Dask's own log lines (worker start and stop, shutdown chatter) are not the user's."""
    loggers = [logging.getLogger(name) for name in ("distributed", "bokeh", "tornado")]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.ERROR)
    try:
        with warnings.catch_warnings():
            # The scheduler's HTTP server (no dashboard) moves off a busy port by itself.
            warnings.filterwarnings("ignore", message="Port .* is already in use",
                                    category=UserWarning)
            yield
    finally:
        for lg, level in zip(loggers, levels, strict=True):
            lg.setLevel(level)


def _progress_bar(total: int, done: int, desc: str, enabled: bool) -> Progress:
    """Trials done of ``total`` on stderr (``cyborgsim.runs.progress``: a bar on a terminal,
    else a line every few percent)."""
    return Progress(total, desc, "trial", initial=done, enabled=enabled)
