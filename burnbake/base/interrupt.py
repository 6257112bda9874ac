"""SIGINT and SIGTERM as one exception, raised only where burnbake can unwind cleanly.

The command line installs the handlers before anything heavy is imported. A handler records
the first signal and raises :class:`Interrupted` in the main thread, except where a raise
would be lost or would tear a half-done step: during an import (trimesh's and USD's module
loaders catch BaseException there) and inside a :func:`deferred` region (the commit rename).
There the signal waits for the region's end or the next :func:`checkpoint`. A second signal
never raises: the first is already unwinding, and its clean-up (joining the writer thread,
removing the temporary) must finish. A raise some library swallows anyway (a ctypes callback
of llvmlite's; trimesh's ``except BaseException``) is caught by the next checkpoint, and the
CLI reports the signal, not whatever error the library made of it.

Stdlib only: the console script imports this before numba, pxr or trimesh.
"""

from __future__ import annotations

import signal
import sys
import threading
from contextlib import contextmanager

SIGNALS = (signal.SIGINT, signal.SIGTERM)
_WORDS = {signal.SIGINT: "interrupted", signal.SIGTERM: "terminated"}


class Interrupted(BaseException):
    """A signal arrived. A BaseException, so ``except Exception`` in a library lets it pass."""

    def __init__(self, signum: int):
        self.signum = signum
        super().__init__(signal.Signals(signum).name)


class _State:
    installs = 0  # nesting depth of install()
    pending: int | None = None  # the first signal since the outermost install()
    deferred = 0  # depth of deferred() regions
    muted = False  # the run is over: a late signal changes nothing
    written: list[str] = []  # targets committed since the outermost install()
    images: list[str] = []  # preview frames written since the outermost install()


_state = _State()


def _importing(frame) -> bool:
    while frame is not None:
        if frame.f_code.co_filename.startswith("<frozen importlib._bootstrap"):
            return True
        frame = frame.f_back
    return False


def _handler(signum, frame):
    first = _state.pending is None
    if first:
        _state.pending = signum
    if first and not _state.muted and not _state.deferred and not _importing(frame):
        raise Interrupted(signum)


def _unraisable(hook):
    def quiet(unraisable):  # a raise a ctypes callback dropped: still pending, not a traceback
        if not isinstance(unraisable.exc_value, Interrupted):
            hook(unraisable)
    return quiet


def install():
    """Handle SIGINT and SIGTERM (main thread only; nested calls share the outermost's state).

    Returns a function that puts the previous handlers back (a host process calling the CLI,
    or click's CliRunner, gets its own again).
    """
    if threading.current_thread() is not threading.main_thread():
        return lambda: None
    if _state.installs == 0:
        _state.pending, _state.deferred, _state.muted, _state.written = None, 0, False, []
        _state.images = []
    previous = {s: signal.signal(s, _handler) for s in SIGNALS}
    hook = sys.unraisablehook
    sys.unraisablehook = _unraisable(hook)
    _state.installs += 1

    def restore():
        _state.installs -= 1
        sys.unraisablehook = hook
        for s, h in previous.items():
            signal.signal(s, h)
    return restore


def mute() -> None:
    """The run's outcome is decided and reported: a later signal changes nothing. For a
    process about to exit: the signals are ignored from here on (the interpreter's shutdown
    would put back the defaults, and a second signal then would kill it)."""
    _state.muted = True
    if threading.current_thread() is threading.main_thread():
        for s in SIGNALS:
            signal.signal(s, signal.SIG_IGN)


def pending() -> int | None:
    """The first signal received since install(), or None."""
    return _state.pending


def checkpoint() -> None:
    """Raise Interrupted if a signal arrived whose raise was deferred or swallowed."""
    if _state.pending is not None and not _state.muted:
        raise Interrupted(_state.pending)


@contextmanager
def deferred():
    """A region no signal interrupts; one that arrived in it is raised at its end."""
    _state.deferred += 1
    try:
        yield
    finally:
        _state.deferred -= 1
    checkpoint()  # reached only when the region ended without an exception


def note_written(target) -> None:
    """Record a committed cache (call inside the deferred region of the commit)."""
    if _state.installs:
        _state.written.append(str(target))


def note_image(target) -> None:
    """Record a preview frame renamed into place (each is whole: see preview/exr.py)."""
    if _state.installs:
        _state.images.append(str(target))


def exit_code(signum: int) -> int:
    """128 + the signal: a run cancelled by SIGINT exits 130, by SIGTERM 143, as shells and
    Python itself report a process those signals end, so a farm tells a cancel from a failure."""
    return 128 + int(signum)


def describe(signum: int | None) -> str:
    """The one line a run ended by ``signum`` reports: what it was and what was written."""
    word = _WORDS.get(signum, "interrupted")
    written, images = _state.written, _state.images
    if images and not written:
        n = len(images)
        span = images[0] if n == 1 else f"{images[0]} ... {images[-1]}"
        return (f"{word} after {n} frame{'s' * (n != 1)} {'were' if n != 1 else 'was'} "
                f"written, each whole ({span}); no other file was")
    if not written:
        return f"{word}; nothing was written"
    if len(written) == 1:
        return f"{word} after the cache was written: {written[0]} is complete"
    return f"{word} after {len(written)} caches were written: {', '.join(written)}"
