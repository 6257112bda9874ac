"""Thread counts (burnbake.base.threads) and the serial twins of small kernel regions (backends.twins).

The default follows what this process may use (affinity, cgroup quota), not the host; small
regions run serially and give the same arrays as the parallel launchers.
"""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
import trimesh

from burnbake.base.errors import InputError
from burnbake.base.threads import cgroup_cpus, resolve_threads


def test_the_flag_wins_then_burnbake_threads_then_numba_num_threads(monkeypatch):
    from burnbake.base import threads

    monkeypatch.setattr(threads, "available_cpus", lambda: 8)  # room for every count below
    env = {"BURNBAKE_THREADS": "3", "NUMBA_NUM_THREADS": "5"}
    assert resolve_threads(2, env) == 2
    assert resolve_threads(None, env) == 3
    assert resolve_threads(None, {"NUMBA_NUM_THREADS": "5"}) == 5
    assert resolve_threads(None, {}) == 8


@pytest.mark.parametrize("value, where", [(0, "--threads"), ("two", "--threads"),
                                          ("1.5", "--threads")])
def test_a_bad_count_names_the_flag(value, where):
    with pytest.raises(InputError, match=f"^{where}: expected a whole number of threads >= 1"):
        resolve_threads(value, {})


def test_a_bad_environment_value_names_the_variable():
    with pytest.raises(InputError, match="^BURNBAKE_THREADS: .* got '-2'"):
        resolve_threads(None, {"BURNBAKE_THREADS": "-2"})


def _fake(files: dict):
    return lambda path: files.get(str(path))


def test_cgroup_v2_quota_takes_the_tightest_of_the_group_and_its_parents():
    files = {
        "/proc/self/cgroup": "0::/ci/job7\n",
        "/proc/self/mountinfo": "30 23 0:26 / /sys/fs/cgroup rw - cgroup2 cgroup2 rw\n",
        "/sys/fs/cgroup/ci/job7/cpu.max": "max 100000\n",
        "/sys/fs/cgroup/ci/cpu.max": "150000 100000\n",  # 1.5 CPUs for the whole CI slice
        "/sys/fs/cgroup/cpu.max": "400000 100000\n",
    }
    assert cgroup_cpus(read=_fake(files)) == pytest.approx(1.5)


def test_cgroup_v1_cfs_quota_and_an_unlimited_one():
    mountinfo = ("33 32 0:30 /docker/abc /sys/fs/cgroup/cpu,cpuacct rw - cgroup cgroup "
                 "rw,cpu,cpuacct\n34 32 0:31 / /sys/fs/cgroup/memory rw - cgroup cgroup rw,memory\n")
    files = {
        "/proc/self/cgroup": "4:memory:/docker/abc\n3:cpu,cpuacct:/docker/abc\n",
        "/proc/self/mountinfo": mountinfo,
        "/sys/fs/cgroup/cpu,cpuacct/cpu.cfs_quota_us": "200000\n",
        "/sys/fs/cgroup/cpu,cpuacct/cpu.cfs_period_us": "100000\n",
    }
    assert cgroup_cpus(read=_fake(files)) == pytest.approx(2.0)
    files["/sys/fs/cgroup/cpu,cpuacct/cpu.cfs_quota_us"] = "-1\n"
    assert cgroup_cpus(read=_fake(files)) is None
    assert cgroup_cpus(read=_fake({})) is None


@pytest.mark.skipif(not hasattr(os, "sched_setaffinity"), reason="needs Linux affinity")
def test_the_default_follows_a_restricted_affinity(tmp_path):
    mesh = tmp_path / "ball.obj"
    trimesh.creation.icosphere(1).export(mesh)
    env = {k: v for k, v in os.environ.items() if k not in ("BURNBAKE_THREADS", "NUMBA_NUM_THREADS")}
    one_cpu = lambda: os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # noqa: E731
    code = ("import json, os, sys; from burnbake.base.threads import resolve_threads; "
            "from burnbake.cli.main import main; print(resolve_threads()); sys.argv[1:] = "
            "['bake', sys.argv[1], '-o', sys.argv[2], '--frames', '1:2', '--json', '-q']; main()")
    run = subprocess.run([sys.executable, "-c", code, str(mesh), str(tmp_path / "b.usdc")],
                         preexec_fn=one_cpu, env=env, capture_output=True, text=True,
                         timeout=600, cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    first, rest = run.stdout.split("\n", 1)
    assert first == "1"
    report = json.loads(rest)
    assert report["threads"] == 1


def _bake_arrays(mesh_path, tmp_path, tag, monkeypatch, parallel):
    from burnbake.backends import twins
    from burnbake.run.bake import bake
    from burnbake.outputs.usd import read_instancer_frame, read_mesh_frame

    monkeypatch.setattr(twins, "worth_parallel", lambda n: parallel)
    out = tmp_path / f"{tag}.usdc"
    bake(mesh_path, output=out, frames="1:12", overrides=["heat.spread_speed=1.0",
                                                           "burn.burn_time=0.2"])
    return [read_mesh_frame(out, 12), read_instancer_frame(out, "Fire", 12),
            read_instancer_frame(out, "Blocks", 12)]


def test_parallel_launchers_and_their_serial_twins_give_the_same_cache(tmp_path, monkeypatch):
    mesh = tmp_path / "ball.ply"
    trimesh.creation.icosphere(3).export(mesh)
    serial = _bake_arrays(mesh, tmp_path, "serial", monkeypatch, False)
    parallel = _bake_arrays(mesh, tmp_path, "parallel", monkeypatch, True)
    for a, b in zip(serial, parallel):
        assert a.keys() == b.keys()
        for k in a:
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    assert (serial[0]["state"] == 2).any()  # something was burning at the compared frame


def test_small_regions_run_on_one_thread_or_a_serial_twin():
    import numba

    from burnbake.base import config
    from burnbake.backends import twins
    from burnbake.backends.cpu import (frame_kernel, steps_kernel, steps_variant, tally_kernel,
                                       turn_kernel)

    small = twins.pick(frame_kernel, 10)
    assert small is twins.serial(frame_kernel)  # the twin the fused step's variants call
    many = numba.get_num_threads() > 1
    assert (twins.pick(frame_kernel, config.PARALLEL_MIN_ITEMS) is frame_kernel) == many
    twin = twins.serial(tally_kernel)
    assert twin.targetoptions["parallel"] is False and twin is twins.serial(tally_kernel)
    assert steps_variant(True, True, True, True) is steps_kernel
    lean = steps_variant(True, False, False, False)
    assert lean is not steps_kernel and lean.py_func.__globals__["tally_kernel"] is tally_kernel
    assert lean.py_func.__globals__["turn_kernel"] is twins.serial(turn_kernel)


def test_a_cap_runs_a_parallel_launcher_on_fewer_threads_and_restores_the_count():
    import numba

    from burnbake.backends import twins

    top = numba.config.NUMBA_NUM_THREADS
    if top < 2:
        pytest.skip("numba's pool has one thread here")
    seen = []

    def kernel(tag):  # stands for a launcher: what numba's count is during the call
        seen.append((tag, numba.get_num_threads()))

    before = numba.get_num_threads()
    numba.set_num_threads(2)
    try:
        assert twins.threads_for(kernel, True) is kernel  # no cap: the launcher itself
        with twins.cap_threads(1):
            twins.threads_for(kernel, True)("capped")
            twins.threads_for(kernel, False)("serial")
            with twins.cap_threads(5):  # a cap above the count leaves it
                twins.threads_for(kernel, True)("wide")
            twins.threads_for(kernel, True)("capped again")
        twins.threads_for(kernel, True)("after")
        assert numba.get_num_threads() == 2
    finally:
        numba.set_num_threads(before)
    assert seen == [("capped", 1), ("serial", 1), ("wide", 2), ("capped again", 1),
                    ("after", 2)]


def test_a_bake_leaves_one_core_to_its_writer_while_the_writer_is_busy():
    from types import SimpleNamespace

    from burnbake.backends import twins
    from burnbake.run.bake import _beside

    for busy, threads, cap in ((True, 2, 1), (True, 4, 3), (False, 2, None), (True, 1, None)):
        with _beside(SimpleNamespace(busy=busy), threads):
            assert getattr(twins._CAP, "threads", None) == cap, (busy, threads)
    assert getattr(twins._CAP, "threads", None) is None


def test_a_count_is_asked_for_by_the_flag_or_the_environment_not_by_burnbake_itself(monkeypatch):
    from burnbake.base import threads as th

    assert th.asked_for(3, environ={})
    assert not th.asked_for(None, environ={})
    assert th.asked_for(None, environ={"BURNBAKE_THREADS": "2"})
    assert th.asked_for(None, environ={"NUMBA_NUM_THREADS": "2"})
    assert not th.asked_for(None, environ={"BURNBAKE_THREADS": " "})
    # the NUMBA_NUM_THREADS prepare_environment set where nobody had is not a count asked for
    monkeypatch.setattr(th, "_OURS", "2")
    monkeypatch.setenv("NUMBA_NUM_THREADS", "2")
    monkeypatch.delenv("BURNBAKE_THREADS", raising=False)
    assert not th.asked_for(None)
    monkeypatch.setenv("NUMBA_NUM_THREADS", "3")  # someone else's
    assert th.asked_for(None)


def test_a_small_mesh_leaves_its_writer_a_core_and_a_big_one_does_not(monkeypatch):
    import numba

    from burnbake.base import config
    from burnbake.run import bake as baking

    set_to = []
    monkeypatch.setattr(numba, "set_num_threads", set_to.append)
    small, big = config.WRITER_CORE_VERTICES - 1, config.WRITER_CORE_VERTICES
    assert [baking._writer_core(t, v) for t, v in ((2, small), (4, small), (1, small),
                                                    (2, big), (4, 10**6))] == [1, 3, 1, 2, 4]
    assert set_to == [1, 3]  # numba's count on this thread, which picks the kernels' variants


def test_a_default_bake_of_a_small_mesh_runs_one_thread_fewer_and_writes_the_same_cache(
        tmp_path, monkeypatch):
    import numba

    from burnbake.base.threads import available_cpus
    from burnbake.run.bake import bake

    cpus = available_cpus()
    if cpus < 2 or numba.config.NUMBA_NUM_THREADS < cpus:
        pytest.skip("needs 2 CPUs and numba's pool over all of them")
    for name in ("BURNBAKE_THREADS", "NUMBA_NUM_THREADS"):
        monkeypatch.delenv(name, raising=False)
    mesh = tmp_path / "ball.ply"
    trimesh.creation.icosphere(3).export(mesh)
    before = numba.get_num_threads()
    try:
        default = bake(mesh, output=tmp_path / "d.usdc", frames="1:6", device="cpu")
        asked = bake(mesh, output=tmp_path / "a.usdc", frames="1:6", device="cpu",
                     threads=cpus)
    finally:
        numba.set_num_threads(before)
    assert (default.threads, asked.threads) == (cpus - 1, cpus)
    assert (tmp_path / "d.usdc").read_bytes() == (tmp_path / "a.usdc").read_bytes()
