"""Ctrl-C and SIGTERM: both stop a run the same way, and neither can break a final write.

``install()`` (called by the CLI) makes SIGINT and SIGTERM raise ``KeyboardInterrupt``
(``Terminated``, a subclass, for SIGTERM), so every ``except KeyboardInterrupt`` that keeps
what was recorded also does so when a job scheduler sends SIGTERM. It is installed explicitly
because a background job in a non-interactive shell inherits SIGINT ignored.

Inside ``signals_deferred()`` (writing the outputs, renaming the output folder) a signal is
only noted; the write completes, and the process still exits with the signal's code
(``exit_code()``: 130 for SIGINT, 143 for SIGTERM, the shell convention 128 + signal number).
Inside ``signals_held()`` (starting or stopping a Dask cluster) a signal is noted silently.
``check()`` raises the interrupt of a signal that was noted but never raised, or that was
swallowed (an exception raised inside a finalizer or a library's callback is printed and
dropped): a checkpoint, so that a Ctrl-C at start-up is never lost.
"""

from __future__ import annotations

import atexit
import contextlib
import signal
import sys
from collections.abc import Iterator
from types import FrameType
from typing import NoReturn

_received: list[int] = []  # signals received, in order
_deferring = 0  # depth of nested signals_deferred() blocks
_holding = 0  # depth of nested signals_held() blocks


class Terminated(KeyboardInterrupt):
    """Raised by SIGTERM: handled like Ctrl-C, reported with exit code 143."""


_retry: list[int] = []  # a signal to raise again shortly (it came where it would be swallowed)
RETRY_S = 0.02
_WEAKREF_FILES = ("/weakref.py", "/_weakrefset.py")  # weak-reference callbacks live there


def _handler(signum: int, frame: FrameType | None) -> None:
    _received.append(signum)
    _stop(signum, frame)


def _stop(signum: int, frame: FrameType | None) -> None:
    if _deferring:
        _cancel_retry()
        print(f"{signal.Signals(signum).name} received: finishing the output first",
              file=sys.stderr)
        return
    if _holding:  # noted: check() raises it after the held step
        _cancel_retry()
        return
    if frame is not None and _swallows(frame):
        _retry[:] = [signum]
        signal.setitimer(signal.ITIMER_REAL, RETRY_S)
        return
    _raise(signum)


def _swallows(frame: FrameType) -> bool:
    """Whether an exception raised in ``frame`` may be printed and dropped ("Exception ignored
    in ..."): the import system's lock callbacks, weak-reference callbacks and finalizers, and
    ``__del__``. A signal that arrives there is raised a moment later, outside them."""
    code = frame.f_code
    return (code.co_filename.startswith("<frozen importlib") or code.co_name == "__del__"
            or code.co_filename.endswith(_WEAKREF_FILES))


def _raise(signum: int) -> None:
    _cancel_retry()  # raised now: a retry still pending would raise it again later
    raise Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()


def _cancel_retry() -> None:
    """Disarm the retry timer: a SIGALRM left pending would kill the process (exit 142) once
    the interpreter, exiting, has put SIGALRM back to its default action."""
    if _retry:
        _retry.clear()
        signal.setitimer(signal.ITIMER_REAL, 0)


def _alarm(signum: int, frame: FrameType | None) -> None:
    if _retry:
        _stop(_retry.pop(), frame)


def install() -> None:
    """Route SIGINT and SIGTERM to ``_handler`` (main thread only, as Python requires); SIGALRM
    serves to raise a signal again that arrived inside the import system. Signals already
    received are forgotten unless the handlers are installed already (``python -m
    cyborgsim`` installs them before its imports, and the CLI's ``main`` again)."""
    if signal.getsignal(signal.SIGINT) is not _handler:
        _received.clear()
        _cancel_retry()
        atexit.unregister(_cancel_retry)  # once, however often install() runs
        atexit.register(_cancel_retry)
    signal.signal(signal.SIGINT, _handler)
    signal.signal(signal.SIGTERM, _handler)
    signal.signal(signal.SIGALRM, _alarm)


@contextlib.contextmanager
def signals_deferred() -> Iterator[None]:
    """While inside, SIGINT and SIGTERM are noted, not raised: the block finishes."""
    global _deferring
    _deferring += 1
    try:
        yield
    finally:
        _deferring -= 1


@contextlib.contextmanager
def signals_held() -> Iterator[None]:
    """While inside, SIGINT and SIGTERM are noted silently, for ``check()`` to raise after the
    block: for a step that must not be cut in half, such as starting or stopping a Dask
    cluster (cut, it leaves its processes behind)."""
    global _holding
    _holding += 1
    try:
        yield
    finally:
        _holding -= 1


def check() -> None:
    """Raise the interrupt of a signal received since ``install()`` (a checkpoint: the signal's
    KeyboardInterrupt may have been swallowed where it was raised). Nothing unless the
    handlers are installed, or inside ``signals_deferred()`` and ``signals_held()``."""
    if _received and signal.getsignal(signal.SIGINT) is _handler and not (_holding
                                                                          or _deferring):
        _raise(_received[0])


def exit_with(code: int) -> NoReturn:
    """``sys.exit(code)``, with ``code`` kept. CPython (3.11) remembers a KeyboardInterrupt that
    escaped any ``exec`` of a string (dataclasses build their methods so), even one caught
    later, and ends a ``python -m`` run by SIGINT (-2, shown as 130 even after SIGTERM) instead
    of its exit code; the next ``exec`` of a string forgets it."""
    exec("None")  # forget it
    sys.exit(code)


def exit_code(default: int = 130) -> int:
    """128 + the first signal received (130 SIGINT, 143 SIGTERM); ``default`` if none."""
    return 128 + _received[0] if _received else default


def received() -> bool:
    """Whether SIGINT or SIGTERM arrived since ``install()``."""
    return bool(_received)
