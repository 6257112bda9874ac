"""Faults: SIGKILL, SIGTERM and SIGINT at random moments, two signals at once, two writers of
one target, and the temporaries a killed bake leaves (issue 11).

Seeded runs of the installed command on a small mesh; each checks the contract: exit 130
(SIGINT) or 143 (SIGTERM) and one line that says whether the cache was written; the target either the previous cache byte
for byte or a complete new one; no temporary or lock left behind, except after a SIGKILL,
whose temporary the next bake of the target (or `burnbake clean`) removes.
"""

import os
import random
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import trimesh
from click.testing import CliRunner

import burnbake
from burnbake.base import interrupt
from burnbake.cli.main import cli
from burnbake.outputs.usd import read_cache_info

pytestmark = pytest.mark.skipif(not Path("/proc/self/status").exists(),
                                reason="reads signal masks from /proc")
EXE = shutil.which("burnbake") or str(Path(sys.executable).with_name("burnbake"))
NO_PARTICLES = ["--set", "particles.fire.count=0", "--set", "particles.smoke.count=0"]


@pytest.fixture(scope="module")
def ball(tmp_path_factory):
    """(mesh, previous cache bytes): a small mesh and a 3-frame cache of it, baked in-process
    (which also warms the kernel cache the subprocesses load)."""
    d = tmp_path_factory.mktemp("ball")
    mesh = d / "ball.obj"
    trimesh.creation.icosphere(2).export(mesh)
    burnbake.bake(mesh, output=d / "previous.usdc", frames="1:3", seed=5)
    return mesh, (d / "previous.usdc").read_bytes()


def _handlers_in(pid: int) -> bool:
    """Whether ``pid`` catches SIGTERM yet (burnbake's handler is in), or has exited."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("SigCgt:"):
                    return bool(int(line.split()[1], 16) >> (signal.SIGTERM - 1) & 1)
    except OSError:
        pass
    return True


def _bake(mesh, out, *extra, quiet=True):
    args = [EXE, "bake", str(mesh), "-o", str(out), "--frames", "1:3", "--device", "cpu", *extra]
    return subprocess.Popen(args + (["-q"] if quiet else []), stderr=subprocess.PIPE, text=True)


def _others(folder: Path, *keep: str) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name not in keep)


def _complete(path: Path, frames=(1, 2, 3)) -> bool:
    info = read_cache_info(path)
    return info.frames == list(frames) and info.vertices > 0


# (signal, second signal or None) for each seeded run; delays are drawn from the seed
RUNS = [("SIGTERM", None), ("SIGTERM", "SIGTERM"), ("SIGINT", None), ("SIGINT", "SIGTERM"),
        ("SIGKILL", None), ("SIGKILL", None)]


def test_signals_at_random_moments(ball, tmp_path):
    mesh, previous = ball
    rng = random.Random(11)
    # a run takes 2-5 s here, six at once on two cores: signals land from the start-up to
    # after the commit
    plan = [(first, second, rng.uniform(0.0, 5.0), rng.uniform(0.0, 0.01))
            for first, second in RUNS]
    results = [None] * len(plan)

    def one(i):
        first, second, delay, gap = plan[i]
        folder = tmp_path / f"run{i}"
        folder.mkdir()
        (folder / "t.usdc").write_bytes(previous)
        proc = _bake(mesh, folder / "t.usdc")
        while not _handlers_in(proc.pid):
            time.sleep(0.002)
        time.sleep(delay)
        proc.send_signal(getattr(signal, first))
        if second:
            time.sleep(gap)
            proc.send_signal(getattr(signal, second))
        err = proc.stderr.read()
        results[i] = (proc.wait(timeout=120), err, folder)

    threads = [threading.Thread(target=one, args=(i,)) for i in range(len(plan))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()

    killed = []
    for (first, second, delay, _), (rc, err, folder) in zip(plan, results):
        what = f"{first}+{second} at {delay:.2f}s: rc {rc}, {err!r}"
        target = folder / "t.usdc"
        new = target.read_bytes() != previous
        assert not new or _complete(target), what  # the old cache or a whole new one
        if first == "SIGKILL":
            assert rc == -signal.SIGKILL and err == "", what
            killed.append(folder)
            continue
        lines = err.strip().splitlines()
        if rc == 0:  # done before the signal landed
            assert new and err == "", what
        else:
            assert rc == 128 + getattr(signal, first) and len(lines) == 1, what  # 130 / 143
            word = "terminated" if first == "SIGTERM" else "interrupted"
            if new:
                assert lines[0] == (f"burnbake: {word} after the cache was written: "
                                    f"{target} is complete"), what
            else:
                assert lines[0] == f"burnbake: {word}; nothing was written", what
        assert _others(folder, "t.usdc") == [], what  # no temporary, no lock

    # a SIGKILL's leftovers (if it came late enough to leave any): the next bake of the
    # target removes them, and so does `burnbake clean`
    first_kill, second_kill = killed
    burnbake.bake(mesh, output=first_kill / "t.usdc", frames="1:3")
    assert _others(first_kill, "t.usdc") == [] and _complete(first_kill / "t.usdc")
    kept = (second_kill / "t.usdc").read_bytes()
    assert CliRunner().invoke(cli, ["clean", str(second_kill)]).exit_code == 0
    assert _others(second_kill, "t.usdc") == [] and (second_kill / "t.usdc").read_bytes() == kept


def test_a_killed_bake_is_cleaned_up(ball, tmp_path):
    """SIGKILL once the temporary exists; `burnbake clean` removes it, not a live bake's."""
    mesh, previous = ball
    dead, live = tmp_path / "dead", tmp_path / "live"
    dead.mkdir()
    (dead / "t.usdc").write_bytes(previous)
    proc = _bake(mesh, dead / "t.usdc")
    while not any(p.name.endswith(".tmp.usdc") for p in dead.iterdir()):
        assert proc.poll() is None, proc.stderr.read()
        time.sleep(0.002)
    proc.kill()
    assert proc.wait() == -signal.SIGKILL
    leftovers = _others(dead, "t.usdc")
    temp = next(n for n in leftovers if n.endswith(".tmp.usdc"))
    assert temp == f".t.usdc.{proc.pid}.tmp.usdc"
    r = CliRunner().invoke(cli, ["info", str(dead / temp)])
    assert r.exit_code == 2 and "unfinished temporary" in r.stderr

    live.mkdir()
    writer = subprocess.Popen([EXE, "bake", str(mesh), "-o", str(live / "t.usdc"), "-q",
                               "--frames", "1:4000", *NO_PARTICLES], stderr=subprocess.PIPE)
    try:
        while not any(p.name.endswith(".tmp.usdc") for p in live.iterdir()):
            assert writer.poll() is None
            time.sleep(0.005)
        r = CliRunner().invoke(cli, ["clean", "--dry-run", str(tmp_path)])
        assert r.exit_code == 0 and _others(dead, "t.usdc") == leftovers
        r = CliRunner().invoke(cli, ["clean", str(tmp_path)])
        assert r.exit_code == 0, r.stderr
        assert f"removed {dead / temp}" in r.stdout and "pid" in r.stdout
        assert f"being written by pid {writer.pid}" in r.stdout
        assert _others(dead, "t.usdc") == [] and (dead / "t.usdc").read_bytes() == previous
        assert len(_others(live)) == 2  # the live bake's temporary and lock
    finally:
        writer.send_signal(signal.SIGTERM)
    assert writer.wait(timeout=60) == 143 and _others(live) == []


def test_two_writers_of_one_target(ball, tmp_path):
    """The second fails at once naming the first (--no-wait, the default) or waits (--wait)."""
    mesh, _ = ball
    out = tmp_path / "t.usdc"
    first = subprocess.Popen([EXE, "bake", str(mesh), "-o", str(out), "-q", "--frames", "1:4000",
                              *NO_PARTICLES], stderr=subprocess.PIPE, text=True)
    lock = tmp_path / ".t.usdc.lock"
    while not (lock.exists() and "pid=" in lock.read_text()):
        assert first.poll() is None, first.stderr.read()
        time.sleep(0.005)
    r = CliRunner().invoke(cli, ["bake", str(mesh), "-o", str(out), "-q", "--frames", "1:2"])
    assert r.exit_code == 1 and len(r.stderr.strip().splitlines()) == 1
    assert f"pid {first.pid} on host {socket.gethostname()}" in r.stderr
    assert "another bake" in r.stderr and "--wait" in r.stderr

    second = subprocess.Popen([EXE, "bake", str(mesh), "-o", str(out), "--frames", "1:2",
                               "--wait"], stderr=subprocess.PIPE, text=True)
    for line in second.stderr:  # it loads and prepares, then waits for the lock
        if "waiting for" in line:
            break
    assert f"waiting for pid {first.pid} on host" in line
    first.send_signal(signal.SIGTERM)
    assert first.wait(timeout=60) == 143
    assert first.stderr.read().strip() == "burnbake: terminated; nothing was written"
    assert second.wait(timeout=120) == 0, second.stderr.read()
    assert _complete(out, (1, 2)) and _others(tmp_path, "t.usdc") == []


# ---- the same moments in-process, hit exactly --------------------------------------------


def test_a_signal_at_the_rename_says_the_cache_was_written(ball, tmp_path, monkeypatch):
    from burnbake.outputs.usd import writer as usd_writer

    real = os.replace

    def replace_then_signal(src, dst):
        real(src, dst)
        os.kill(os.getpid(), signal.SIGTERM)  # lands inside the deferred commit

    monkeypatch.setattr(usd_writer.os, "replace", replace_then_signal)
    out = tmp_path / "t.usdc"
    r = CliRunner().invoke(cli, ["bake", str(ball[0]), "-o", str(out), "-q", "--frames", "1:3"])
    assert r.exit_code == 143
    assert r.stderr == f"burnbake: terminated after the cache was written: {out} is complete\n"
    assert _complete(out) and _others(tmp_path, "t.usdc") == []


@pytest.mark.parametrize("swallowed", [False, True])
def test_sigterm_while_loading_is_not_bad_input(ball, tmp_path, monkeypatch, swallowed):
    """trimesh parsing when SIGTERM comes; with ``swallowed`` it turns the signal into its own
    error (as its ``except BaseException`` blocks do): still exit 1, not 2."""
    import trimesh  # the reader imports it when a mesh is read (inputs/mesh/read.py)

    real = trimesh.load

    def load(*a, **k):
        try:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.01)
        except BaseException as e:
            if not swallowed:
                raise
            raise ValueError(f"could not parse: {e!r}") from None
        return real(*a, **k)

    monkeypatch.setattr(trimesh, "load", load)
    out = tmp_path / "t.usdc"
    r = CliRunner().invoke(cli, ["bake", str(ball[0]), "-o", str(out), "-q", "--frames", "1:3"])
    assert (r.exit_code, r.stderr) == (143, "burnbake: terminated; nothing was written\n")
    assert _others(tmp_path) == []


def test_a_second_signal_during_the_cleanup(ball, tmp_path, monkeypatch):
    """SIGTERM mid-bake, then SIGINT while the temporary is being removed: the clean-up ends."""
    from burnbake.outputs.usd.writer import CacheWriter

    write, abort = CacheWriter.write_frame, CacheWriter.abort

    def write_frame(self, frame, **arrays):
        if frame == 2:
            os.kill(os.getpid(), signal.SIGTERM)
        return write(self, frame, **arrays)

    def abort_signalled(self):
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.01)
        abort(self)

    monkeypatch.setattr(CacheWriter, "write_frame", write_frame)
    monkeypatch.setattr(CacheWriter, "abort", abort_signalled)
    out = tmp_path / "t.usdc"
    r = CliRunner().invoke(cli, ["bake", str(ball[0]), "-o", str(out), "-q", "--frames", "1:5"])
    assert (r.exit_code, r.stderr) == (143, "burnbake: terminated; nothing was written\n")
    assert _others(tmp_path) == []


def test_an_import_or_a_ctypes_callback_cannot_swallow_a_signal(tmp_path, monkeypatch, capfd):
    """A module that catches BaseException while importing, and a ctypes callback (which drops
    any exception with a traceback): the signal stays pending for the next checkpoint."""
    import ctypes

    (tmp_path / "greedy_module.py").write_text(
        "import os, signal, time\n"
        "try:\n"
        "    os.kill(os.getpid(), signal.SIGTERM)\n"
        "    time.sleep(0.01)\n"
        "    swallowed = False\n"
        "except BaseException:\n"
        "    swallowed = True\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    restore = interrupt.install()
    try:
        import greedy_module

        assert greedy_module.swallowed is False and interrupt.pending() == signal.SIGTERM
        with pytest.raises(interrupt.Interrupted):
            interrupt.checkpoint()
    finally:
        restore()

    @ctypes.CFUNCTYPE(None)
    def callback():
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.01)

    restore = interrupt.install()
    try:
        callback()  # the handler raises inside it; ctypes drops that
        assert interrupt.pending() == signal.SIGINT
        with pytest.raises(interrupt.Interrupted):
            interrupt.checkpoint()
    finally:
        restore()
    assert "Exception ignored" not in capfd.readouterr().err


# ---- a full disk ---------------------------------------------------------------------------


@pytest.fixture
def small_disk(tmp_path):
    """A 512 kB tmpfs (mounting needs root; skipped elsewhere)."""
    folder = tmp_path / "disk"
    folder.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=512k", "tmpfs", str(folder)],
                       capture_output=True)
    if r.returncode != 0:
        pytest.skip("cannot mount a small tmpfs here")
    try:
        yield folder
    finally:
        subprocess.run(["umount", str(folder)], check=True)


def test_a_full_disk_says_why(ball, small_disk):
    from burnbake.base.errors import BurnbakeError
    from burnbake.outputs.usd import CacheWriter

    mesh = trimesh.creation.icosphere(2)
    faces = mesh.faces.astype("int32")
    (small_disk / "fill").write_bytes(b"\0" * (512 << 10))  # the disk is full before the start
    r = CliRunner().invoke(cli, ["bake", str(ball[0]), "-o", str(small_disk / "t.usdc"), "-q"])
    assert r.exit_code == 2 and len(r.stderr.splitlines()) == 1
    assert "--frames" in r.stderr and "0 bytes free" in r.stderr
    with pytest.raises(BurnbakeError, match="cannot create the temporary .*No space left"):
        CacheWriter(small_disk / "t.usdc", faces=faces, fps=24, start_frame=1, end_frame=9)
    (small_disk / "fill").unlink()

    # the disk fills as frames are saved: the reason, and nothing left behind
    w = CacheWriter(small_disk / "t.usdc", faces=faces, fps=24, start_frame=1, end_frame=999,
                    save_every=1)
    v = len(mesh.vertices)
    arrays = dict(points=mesh.vertices.astype("float32"), normals=mesh.vertex_normals.astype(
        "float32"), colors=mesh.vertices.astype("float32"), temperature=[0.0] * v,
        char=[0.0] * v, state=[0] * v)
    with pytest.raises(BurnbakeError, match="saving the cache failed: .*No space left"):
        for frame in range(1, 1000):
            arrays["points"] = arrays["points"] * 1.001  # new values: nothing to deduplicate
            w.write_frame(frame, **arrays)
    w.abort()
    assert _others(small_disk) == []


# ---- issue 22: what users met --------------------------------------------------------------
def test_sigint_while_the_writer_finishes_the_last_frame_waits_for_it(ball, tmp_path,
                                                                      monkeypatch):
    """SIGINT once the bake is 'writing the last frames and committing', while the writer
    thread is inside the last frame: on Python < 3.13 the signal in Thread.join() marked the
    thread stopped and the abort dropped the layer under it (a USD abort, exit 134, the
    temporary and the lock left). Now the clean-up waits for the frame in hand: exit 130."""
    from burnbake.outputs.usd.writer import CacheWriter
    from burnbake.run import bake as bake_module

    def at_the_last_frame(thread, frame):
        if frame != 3:
            return
        # the main thread has queued the end: it is in finish(), joining this thread
        while None not in list(thread.queue.queue):
            threading.Event().wait(0.001)
        os.kill(os.getpid(), signal.SIGINT)
        while interrupt.pending() is None:  # the handler ran on the main thread
            threading.Event().wait(0.001)
        # give a clean-up that does not wait for us every chance to drop the stage now (it
        # did: then the frame below fails, and `written` misses it)
        for _ in range(200):
            if thread.writer._stage is None:
                break
            threading.Event().wait(0.005)

    monkeypatch.setattr(bake_module, "writer_hook", at_the_last_frame)
    write = CacheWriter.write_frame
    written = []
    monkeypatch.setattr(CacheWriter, "write_frame",
                        lambda self, frame, **a: (write(self, frame, **a), written.append(frame)))
    out = tmp_path / "t.usdc"
    r = CliRunner().invoke(cli, ["bake", str(ball[0]), "-o", str(out), "-q", "--frames", "1:3"])
    assert (r.exit_code, r.stderr) == (130, "burnbake: interrupted; nothing was written\n")
    assert written == [1, 2, 3]  # the last frame was written whole before the abort
    assert _others(tmp_path) == []  # no temporary, no lock


def test_a_lock_held_by_another_bake_is_refused_at_once_in_its_own_words(ball, tmp_path):
    """README's line, not 'bake failed: ...', and before the mesh or preset is loaded (a
    missing mesh would otherwise be the error)."""
    from burnbake.outputs.usd.target import TargetLock

    out = tmp_path / "out.usdc"
    with TargetLock(out):
        r = CliRunner().invoke(cli, ["bake", str(tmp_path / "not-loaded.obj"), "-o", str(out),
                                     "--frames", "1:2"])
    assert r.exit_code == 1
    assert r.stderr.startswith(f"burnbake: {out}: another bake is writing this cache (pid "
                               f"{os.getpid()} on host {socket.gethostname()}, bake since ")
    assert r.stderr.endswith("); nothing was written (--wait waits for it)\n")
    assert _others(tmp_path) == []


def test_an_address_space_limit_too_small_is_one_line(ball, tmp_path):
    """ulimit -v 1.5 GB: the bake segfaulted with nothing on stderr; now one line first."""
    import resource
    limit = int(1.5 * 2**30)
    hard = resource.getrlimit(resource.RLIMIT_AS)[1]
    if hard != resource.RLIM_INFINITY and hard < limit:
        pytest.skip("the hard address-space limit is already below 1.5 GB")
    r = subprocess.run([EXE, "bake", str(ball[0]), "-o", str(tmp_path / "t.usdc"), "-q",
                        "--frames", "1:2", "--threads", "1"],
                       preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_AS, (limit, hard)),
                       capture_output=True, text=True, timeout=300)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 1 and len(lines) == 1, r.stderr
    assert "address space limit (ulimit -v) is 1.50 GiB" in lines[0] and "needs at least" in lines[0]
    assert _others(tmp_path) == []


@pytest.mark.parametrize("how", ["env", "flag"])
def test_more_threads_than_cpus_are_clamped_with_a_warning(ball, tmp_path, how):
    """BURNBAKE_THREADS=100000 segfaulted (exit 139); --threads 1000 failed in libgomp."""
    from burnbake.base.threads import available_cpus

    cpus = available_cpus()
    env = {k: v for k, v in os.environ.items() if k not in ("BURNBAKE_THREADS",
                                                             "NUMBA_NUM_THREADS")}
    extra = []
    if how == "env":
        env["BURNBAKE_THREADS"] = "100000"
    else:
        extra = ["--threads", "1000"]
    r = subprocess.run([EXE, "bake", str(ball[0]), "-o", str(tmp_path / "t.usdc"), "-q",
                        "--frames", "1:2", "--json", *extra], env=env, capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    where, count = ("BURNBAKE_THREADS", "100,000") if how == "env" else ("--threads", "1,000")
    assert r.stderr == (f"burnbake: warning: {where}: {count} threads asked for, but this "
                        f"process may use {cpus} CPU{'s' * (cpus != 1)}; using {cpus}\n")
    assert __import__("json").loads(r.stdout)["threads"] == cpus


def test_an_output_folder_that_cannot_hold_the_cache_is_bad_input(ball):
    r = CliRunner().invoke(cli, ["bake", str(ball[0]), "-o", "/proc/x.usdc", "-q"])
    assert r.exit_code == 2 and len(r.stderr.splitlines()) == 1
    assert r.stderr.startswith("burnbake: /proc/x.usdc: expected a folder that can hold the "
                               "cache, got /proc")


def test_names_no_bake_wrote_are_left_alone_and_pid_0_is_stale(ball, tmp_path):
    """A temporary named with a pid no process can have broke the bake, clean and clean
    --dry-run (OverflowError); one with pid 0 was kept forever ('pid 0 is running')."""
    mesh, previous = ball
    stray = tmp_path / ".out.usdc.99999999999.tmp.usdc"
    zero = tmp_path / ".out.usdc.0.tmp.usdc"
    stray.write_bytes(b"not ours")
    zero.write_bytes(previous)
    r = CliRunner().invoke(cli, ["bake", str(mesh), "-o", str(tmp_path / "out.usdc"),
                                 "--frames", "1:2", "--quiet"])
    assert r.exit_code == 0, r.stderr
    assert not zero.exists() and stray.read_bytes() == b"not ours"
    for args in (["clean", "--dry-run", str(tmp_path)], ["clean", str(tmp_path)]):
        r = CliRunner().invoke(cli, args)
        assert r.exit_code == 0, r.stderr
        assert (f"kept {stray}  (8 bytes, not a bake's: no process has pid 99999999999; left "
                "alone)") in r.stdout
    assert stray.read_bytes() == b"not ours"
    zero.write_bytes(previous)
    r = CliRunner().invoke(cli, ["clean", str(tmp_path)])
    assert f"removed {zero}" in r.stdout and "pid 0 is never a bake's" in r.stdout
    assert not zero.exists()


def test_clean_dry_run_on_a_read_only_mount_writes_nothing(tmp_path, monkeypatch):
    """It opened the lock for writing (EROFS on a read-only mount, exit 1); now it opens
    nothing for writing (every such open fails here) and lists what it would remove."""
    import errno
    temp = tmp_path / ".t.usdc.4194000.tmp.usdc"
    lock = tmp_path / ".t.usdc.lock"
    temp.write_bytes(b"x" * 10)
    lock.write_text("pid=4194000 host=h command=bake since=2026-01-01T00:00:00\n")
    real_open = os.open

    def read_only(path, flags, *args, **kwargs):
        if flags & (os.O_WRONLY | os.O_RDWR | os.O_CREAT):
            raise OSError(errno.EROFS, "Read-only file system", str(path))
        return real_open(path, flags, *args, **kwargs)

    monkeypatch.setattr(os, "open", read_only)
    r = CliRunner().invoke(cli, ["clean", "--dry-run", str(tmp_path)])
    # clean itself cannot take the lock there: one line saying so, not "bake failed: OSError"
    cleaning = CliRunner().invoke(cli, ["clean", str(tmp_path)])
    monkeypatch.undo()
    assert r.exit_code == 0, r.stderr
    assert f"would remove {temp}" in r.stdout and f"would remove {lock}" in r.stdout
    assert _others(tmp_path) == [".t.usdc.4194000.tmp.usdc", ".t.usdc.lock"]
    assert cleaning.exit_code == 1 and cleaning.stdout == ""
    assert cleaning.stderr == (f"burnbake: {tmp_path}: clean stopped: Read-only file system "
                               f"({lock}) (--dry-run lists what it would remove, writing "
                               "nothing)\n")


def test_sigterm_during_a_preview_says_how_many_frames_it_wrote(ball, tmp_path, monkeypatch):
    mesh, previous = ball
    cache = tmp_path / "c.usdc"
    cache.write_bytes(previous)  # 3 frames
    real = interrupt.note_image

    def note_then_signal(target):
        real(target)
        if len(list((tmp_path / "pv").glob("p.*.png"))) == 2:
            os.kill(os.getpid(), signal.SIGTERM)  # lands inside the deferred rename

    monkeypatch.setattr(interrupt, "note_image", note_then_signal)
    r = CliRunner().invoke(cli, ["preview", str(cache), "-o", str(tmp_path / "pv" / "p.#.png"),
                                 "--size", "64x64", "-q"])
    first, second = tmp_path / "pv" / "p.1.png", tmp_path / "pv" / "p.2.png"
    assert r.exit_code == 143
    assert r.stderr == (f"burnbake: terminated after 2 frames were written, each whole "
                        f"({first} ... {second}); no other file was\n")
    assert sorted(p.name for p in (tmp_path / "pv").iterdir()) == ["p.1.png", "p.2.png"]


def test_a_text_cache_counts_its_export_against_the_free_space(ball, tmp_path, monkeypatch):
    """A .usda passed the free-space check on the crate's estimate, then failed writing the
    text ('writing the text cache failed'); its estimate now counts the text export, and is an
    upper bound of what it writes."""
    import json
    from burnbake.run import bake as bake_module
    mesh = ball[0]
    r = CliRunner().invoke(cli, ["bake", str(mesh), "-o", str(tmp_path / "t.usda"), "-q",
                                 "--frames", "1:3", "--json"])
    assert r.exit_code == 0, r.stderr
    estimate = json.loads(r.stdout)["estimated_bytes"]
    assert (tmp_path / "t.usda").stat().st_size <= estimate
    r = CliRunner().invoke(cli, ["bake", str(mesh), "-o", str(tmp_path / "c.usdc"), "-q",
                                 "--frames", "1:3", "--json"])
    crate = json.loads(r.stdout)["estimated_bytes"]
    assert estimate > 2 * crate
    (tmp_path / "t.usda").unlink()
    (tmp_path / "c.usdc").unlink()
    monkeypatch.setattr(bake_module, "_free_bytes", lambda folder: 2 * crate)
    r = CliRunner().invoke(cli, ["bake", str(mesh), "-o", str(tmp_path / "t.usda"), "-q",
                                 "--frames", "1:3"])
    assert r.exit_code == 2 and len(r.stderr.splitlines()) == 1
    assert r.stderr.startswith("burnbake: --frames: 1:3 is 3 frames of about ")
    assert _others(tmp_path) == []


def test_a_killed_batch_workers_lock_is_removed_unless_another_holds_it(tmp_path):
    from burnbake.outputs.usd.target import TargetLock, temp_path
    from burnbake.run.batch import remove_temporaries
    out = tmp_path / "o.usdc"
    dead = 4194001
    temp_path(out, dead).write_bytes(b"partial")
    # USD's save writes a sibling and renames it over the temporary: a kill between leaves it
    (tmp_path / f".o.usdc.{dead}.tmp.9l6b66").write_bytes(b"partial")
    (tmp_path / ".o.usdc.lock").write_text(f"pid={dead} host=h command=bake since=x\n")
    gone = remove_temporaries(str(out), dead)
    assert sorted(p.name for p in gone) == [f".o.usdc.{dead}.tmp.9l6b66",
                                            f".o.usdc.{dead}.tmp.usdc", ".o.usdc.lock"]
    assert _others(tmp_path) == []
    with TargetLock(out):  # a live bake's lock stays
        assert remove_temporaries(str(out), dead) == []
        assert _others(tmp_path) == [".o.usdc.lock"]


def test_a_text_export_that_fills_the_disk_says_so(ball, small_disk, monkeypatch):
    """The free-space check passed (patched, as if the disk filled after it): the crate fits
    the 512 kB disk, its text does not, and the line says why."""
    from burnbake.run import bake as bake_module

    monkeypatch.setattr(bake_module, "_free_bytes", lambda folder: 1 << 40)
    r = CliRunner().invoke(cli, ["bake", str(ball[0]), "-o", str(small_disk / "t.usda"), "-q",
                                 "--frames", "1:10", *NO_PARTICLES, "--set",
                                 "refine.max_edge=null"])
    assert r.exit_code == 1 and len(r.stderr.splitlines()) == 1, r.stderr
    assert "writing the text cache failed: No space left on device" in r.stderr
    assert _others(small_disk) == []


def test_a_bake_says_which_stale_temporaries_it_removed(ball, tmp_path):
    """The command line takes the lock first now; what that removed is still said."""
    mesh, previous = ball
    stale = tmp_path / ".out.usdc.4194100.tmp.usdc"
    stale.write_bytes(previous)
    r = CliRunner().invoke(cli, ["bake", str(mesh), "-o", str(tmp_path / "out.usdc"),
                                 "--frames", "1:2"])
    assert r.exit_code == 0, r.stderr
    assert r.stderr.splitlines()[0].startswith(
        "burnbake: removed the stale temporary .out.usdc.4194100.tmp.usdc (")
    assert r.stderr.splitlines()[0].endswith(", pid 4194100 is not running)")
    assert not stale.exists()


def test_a_save_killed_before_usd_renamed_its_sibling_is_cleaned(ball, tmp_path):
    """USD saves a crate to ``.NAME.PID.tmp.XXXXXX`` and renames it over the temporary; a
    worker killed between the two (CI saw it: SIGKILL during Stage.CreateNew) left the
    sibling, which neither the next bake nor `burnbake clean` knew as a temporary."""
    mesh, previous = ball
    sibling = tmp_path / ".out.usdc.4194100.tmp.9l6b66"
    sibling.write_bytes(previous)
    r = CliRunner().invoke(cli, ["info", str(sibling)])
    assert r.exit_code == 2 and "unfinished temporary" in r.stderr
    r = CliRunner().invoke(cli, ["bake", str(mesh), "-o", str(tmp_path / "out.usdc"),
                                 "--frames", "1:2"])
    assert r.exit_code == 0, r.stderr
    assert r.stderr.splitlines()[0].startswith(
        f"burnbake: removed the stale temporary {sibling.name} (")
    assert not sibling.exists()
    sibling.write_bytes(previous)
    r = CliRunner().invoke(cli, ["clean", str(tmp_path)])
    assert r.exit_code == 0 and f"removed {sibling}" in r.stdout, r.stdout
    assert not sibling.exists() and _others(tmp_path, "out.usdc") == []
