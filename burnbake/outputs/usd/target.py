"""The files beside a cache: the temporary a bake writes, the lock it holds, and stale ones.

    .NAME.PID.tmp.usdc   the temporary, renamed onto NAME when complete (PID: its writer)
    .NAME.PID.tmp.XXXXXX USD's own sibling of the temporary while it saves (Sdf writes the crate
                         there and renames it over the temporary); one stays if the save is killed
    .NAME.lock           held with fcntl.flock by the one writer of NAME; says who holds it

Where ``.NAME.PID.tmp.usdc`` would pass the file system's 255-byte limit, NAME in both is
a prefix of the name, ``~`` and a hash of the whole, so every legal target name works.

A temporary exists only while its writer holds the lock, so the next writer of a target,
once it holds the lock, removes the temporaries of writers that no longer run (a SIGKILL
leaves its temporary behind). ``clean_tree`` does the same for a folder tree. A temporary
whose lock is held, or whose process still runs on this host, is never removed.
"""

from __future__ import annotations

import errno
import fcntl
import hashlib
import os
import pathlib
import re
import socket
import time
from dataclasses import dataclass

from burnbake.base.errors import InputError, TargetBusy

_NAME_MAX = 255
_PID_DIGITS = 10  # room for any pid, so a name's form does not depend on the pid
# Linux's PID_MAX_LIMIT (4M): no process, hence no bake, has a pid above it, and none has pid 0
PID_LIMIT = 1 << 22
# the temporary, or USD's save sibling of it (TfSafeOutputFile: the name less its suffix, then
# mkstemp's six letters and digits)
_TEMP = re.compile(r"^\.(?P<stem>.+\.usd[ac]?)\.(?P<pid>\d+)\.tmp\.(usd[ac]?|[A-Za-z0-9]{6})$",
                   re.IGNORECASE)
_LOCK = re.compile(r"^\.(?P<stem>.+\.usd[ac]?)\.lock$", re.IGNORECASE)
# flock errors of a file system without locks (some network and FUSE mounts)
_NO_LOCKS = (errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOSYS, errno.EINVAL)


_SUFFIXES = (".usdc", ".usd", ".usda")  # as names._SUFFIXES (which needs pxr)


def check_target(path) -> pathlib.Path:
    """The output path, refused (InputError) before any work if it cannot be written."""
    target = pathlib.Path(path)
    if target.suffix.lower() not in _SUFFIXES:
        raise InputError(target, "output must end with .usdc, .usd (both written as a USD crate) "
                         "or .usda (text)")
    if len(target.name.encode("utf-8", "surrogateescape")) > 255:
        raise InputError(target.name[:40] + "...", f"file name of {len(target.name.encode())} "
                         "bytes; expected at most 255 (the file system's limit)")
    folder = target.parent
    if not folder.is_dir():
        raise InputError(target, "output folder does not exist")
    if target.is_dir():
        raise InputError(target, "output is a folder, expected a .usdc file")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(target, "output folder is not writable")
    return target


def _temp_suffix(target: pathlib.Path) -> str:
    return ".tmp.usda" if target.suffix.lower() == ".usda" else ".tmp.usdc"


def stem(target) -> str:
    """NAME in the temporary's and the lock's names: the target's name, or a short form."""
    target = pathlib.Path(target)
    name = target.name
    longest = len(f".{name}.{'9' * _PID_DIGITS}{_temp_suffix(target)}".encode())
    if longest <= _NAME_MAX:
        return name
    digest = hashlib.sha256(name.encode("utf-8", "surrogateescape")).hexdigest()[:12]
    room = _NAME_MAX - len(f".~{digest}{target.suffix}.{'9' * _PID_DIGITS}{_temp_suffix(target)}")
    prefix = name.encode("utf-8", "surrogateescape")[:room].decode("utf-8", "ignore")
    return f"{prefix}~{digest}{target.suffix}"


def temp_path(target, pid: int | None = None) -> pathlib.Path:
    """The temporary a writer with ``pid`` (default: this process) writes ``target`` to."""
    target = pathlib.Path(target)
    pid = os.getpid() if pid is None else pid
    return target.with_name(f".{stem(target)}.{pid}{_temp_suffix(target)}")


def parse_temp(path) -> tuple[str, int] | None:
    """(NAME, pid) when ``path`` is named like a burnbake temporary (or USD's save sibling of
    one), else None."""
    m = _TEMP.match(pathlib.Path(path).name)
    return (m["stem"], int(m["pid"])) if m else None


def save_siblings(temp) -> list[pathlib.Path]:
    """The siblings USD's save of ``temp`` left beside it (a save killed before its rename)."""
    temp = pathlib.Path(temp)
    prefix = temp.name[:-len(temp.suffix)] + "."
    try:
        names = os.listdir(temp.parent)
    except OSError:
        return []
    return [temp.parent / n for n in sorted(names)
            if n.startswith(prefix) and re.fullmatch(r"[A-Za-z0-9]{6}", n[len(prefix):])]


def size_text(n: int) -> str:
    """A byte count for people: 718.2 MB."""
    for unit, scale in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:.1f} {unit}"
    return f"{n} bytes"


def bake_pid(pid: int) -> bool:
    """Whether ``pid`` could be a process's (1..PID_LIMIT): a temporary named with another
    was not written by a bake."""
    return 0 < pid <= PID_LIMIT


def pid_alive(pid: int) -> bool:
    """Whether a process ``pid`` runs on this host (one we may not signal counts; pid 0 or
    below never does: os.kill would signal a process group)."""
    if not bake_pid(pid):
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _holder_text(path: pathlib.Path) -> str:
    for _ in range(20):  # the holder writes its line just after taking the lock
        try:
            text = path.read_text(errors="replace").strip()
        except OSError:
            text = ""
        if text:
            fields = dict(f.split("=", 1) for f in text.split() if "=" in f)
            if "pid" in fields:
                return (f"pid {fields['pid']} on host {fields.get('host', '?')}, "
                        f"{fields.get('command', 'bake')} since {fields.get('since', '?')}")
        time.sleep(0.01)
    return "a process that has not said who it is"


class _Busy(Exception):
    def __init__(self, holder: str):
        self.holder = holder


def _lock_fd(path: pathlib.Path, wait: bool, on_wait=None) -> int | None:
    """An open descriptor of ``path`` with an exclusive flock on it, or None where the file
    system has no locks. _Busy when another holds it and ``wait`` is False."""
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = _holder_text(path)
                if not wait:
                    raise _Busy(holder) from None
                if on_wait is not None:
                    on_wait(holder)
                fcntl.flock(fd, fcntl.LOCK_EX)
        except OSError as e:
            os.close(fd)
            if e.errno in _NO_LOCKS:
                return None
            raise
        except BaseException:
            os.close(fd)
            raise
        # the previous holder removes the file as it lets go: we may hold a lock on a name
        # that is gone, or now names a newer file; then take the lock again
        try:
            st, now = os.fstat(fd), os.stat(path)
            if (st.st_dev, st.st_ino) == (now.st_dev, now.st_ino):
                return fd
        except FileNotFoundError:
            pass
        os.close(fd)


def _peek_lock(path: pathlib.Path) -> int | None:
    """For a dry run: whether a writer holds ``path`` (_Busy), creating and writing nothing (a
    read-only mount works). A descriptor holding the lock, or None (no lock file, or no locks)."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_CLOEXEC)
    except OSError:
        return None  # no lock file: no writer holds one
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # flock needs no write access
    except BlockingIOError:
        os.close(fd)
        raise _Busy(_holder_text(path)) from None
    except OSError:
        os.close(fd)
        return None
    return fd


def _unlock(path: pathlib.Path, fd: int | None, remove: bool = True) -> None:
    if fd is None:
        return
    if remove:
        try:
            os.unlink(path)  # while still holding it: see _lock_fd
        except FileNotFoundError:
            pass
    os.close(fd)


@dataclass
class Removed:
    """A stale file removed (or, with dry_run, that would be) or kept, and why."""

    path: pathlib.Path
    size: int
    removed: bool
    reason: str


class TargetLock:
    """The lock of one target: ``acquire()`` takes it and removes the stale temporaries of
    earlier writers (``self.removed``); ``release()`` lets go and deletes the lock file.

    wait: block until the holder lets go (``on_wait(holder)`` is called first), or raise
    TargetBusy naming the holder. A context manager; release() is safe to repeat. Where the
    file system has no locks, acquire() succeeds without one and removes nothing.
    """

    def __init__(self, target, *, command: str = "bake"):
        self.target = pathlib.Path(target)
        self.path = target_files(self.target)[1]
        self.command = command
        self.fd: int | None = None
        self.held = False
        self.removed: list[Removed] = []

    def acquire(self, *, wait: bool = False, on_wait=None) -> TargetLock:
        try:
            self.fd = _lock_fd(self.path, wait, on_wait)
        except _Busy as e:
            raise TargetBusy(f"{self.target}: another bake is writing this cache ({e.holder}); "
                             "nothing was written (--wait waits for it)") from None
        except OSError as e:  # /proc, a mount that refuses new files: nothing can be written
            raise InputError(self.target, f"expected a folder that can hold the cache, got "
                             f"{self.target.parent} (creating {self.path.name} there: "
                             f"{e.strerror or e})") from None
        self.held = True
        if self.fd is not None:
            since = time.strftime("%Y-%m-%dT%H:%M:%S")
            line = (f"pid={os.getpid()} host={socket.gethostname()} command={self.command} "
                    f"since={since}\n")
            try:
                os.ftruncate(self.fd, 0)
                os.pwrite(self.fd, line.encode(), 0)
            except OSError:  # a full disk: the lock holds all the same, only unnamed
                pass
            try:
                self.removed = _remove_stale(self.target.parent, stem(self.target))
            except BaseException:
                self.release()
                raise
        return self

    def release(self) -> None:
        if self.held:
            self.held = False
            fd, self.fd = self.fd, None
            _unlock(self.path, fd)

    def __enter__(self) -> TargetLock:
        return self if self.held else self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


def removed_lines(removed: list[Removed]) -> list[str]:
    """What a bake says of the stale temporaries taking the lock removed, one line each."""
    return [f"removed the stale temporary {r.path.name} ({size_text(r.size)}, {r.reason})"
            for r in removed if r.removed]


def refuse_if_busy(target) -> list[Removed]:
    """Check the target (check_target), take its lock and let go at once: TargetBusy now,
    before anything is loaded, when another bake writes it. Returns the stale temporaries that
    taking it removed."""
    peek = TargetLock(check_target(target)).acquire()
    peek.release()
    return peek.removed


def target_files(target) -> tuple[str, pathlib.Path]:
    """(NAME, the lock's path) of ``target``."""
    target = pathlib.Path(target)
    name = stem(target)
    return name, target.with_name(f".{name}.lock")


def _size(path: pathlib.Path) -> int:
    try:
        return path.stat().st_size
    except OSError:
        return 0


def _remove_stale(folder: pathlib.Path, name: str, dry_run: bool = False,
                  report_strays: bool = False) -> list[Removed]:
    """Remove the temporaries named for NAME ``name`` in ``folder`` whose process is gone.

    Call it holding the lock: then no writer of the target runs, and a temporary whose pid is
    alive here belongs to a program that reuses the pid; it is kept, to be safe. A name with
    a pid no process can have (above PID_LIMIT) was written by something else: it is left
    alone, and reported as kept with ``report_strays`` (clean). Pid 0 is nobody's: stale.
    """
    out = []
    try:
        entries = sorted(os.scandir(folder), key=lambda e: e.name)
    except OSError:
        return out
    for entry in entries:
        parsed = parse_temp(entry.name)
        if parsed is None or parsed[0] != name or parsed[1] == os.getpid():
            continue
        path, pid = pathlib.Path(entry.path), parsed[1]
        size = _size(path)
        if pid > PID_LIMIT:
            if report_strays:
                out.append(Removed(path, size, False,
                                   f"not a bake's: no process has pid {pid}; left alone"))
            continue
        if pid_alive(pid):
            out.append(Removed(path, size, False, f"pid {pid} is running"))
            continue
        if not dry_run:
            try:
                path.unlink()
            except FileNotFoundError:
                continue
        out.append(Removed(path, size, True, f"pid {pid} is not running" if pid > 0
                           else f"pid {pid} is never a bake's"))
    return out


def clean_tree(root, *, dry_run: bool = False) -> list[Removed]:
    """The stale temporaries and locks under ``root`` (a folder, walked; or one such file),
    removed unless ``dry_run``.

    Each target's lock is taken without waiting: a held one means a live writer, whose files
    are kept. A lock file that nobody holds is removed too.
    """
    root = pathlib.Path(root)
    found: set[tuple[pathlib.Path, str]] = set()
    if root.is_dir():
        for folder, _, files in os.walk(root):
            for f in files:
                m = _TEMP.match(f) or _LOCK.match(f)
                if m:
                    found.add((pathlib.Path(folder), m["stem"]))
    else:
        m = _TEMP.match(root.name) or _LOCK.match(root.name)
        if m:
            found.add((root.parent, m["stem"]))
    out: list[Removed] = []
    for folder, name in sorted(found):
        lock = folder / f".{name}.lock"
        had_lock, lock_size = lock.exists(), _size(lock)
        try:
            fd = _peek_lock(lock) if dry_run else _lock_fd(lock, wait=False)
        except _Busy as e:
            temps = [folder / f for f in sorted(os.listdir(folder))
                     if (parse_temp(f) or ("", 0))[0] == name]
            out += [Removed(p, _size(p), False, f"being written by {e.holder}") for p in temps]
            continue
        try:
            out += _remove_stale(folder, name, dry_run, report_strays=True)
        finally:
            _unlock(lock, fd, remove=not dry_run)
        if had_lock and (fd is not None or dry_run):
            out.append(Removed(lock, lock_size, True, "no bake holds it"))
    return out

