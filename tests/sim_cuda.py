"""The CUDA backend under numba's simulator, against the CPU: run by test_cuda_sim.py as its own
pytest session with NUMBA_ENABLE_CUDASIM=1 (it must be set before numba is imported).

Launch sizes are patched tiny (4 threads a block, at most 3 blocks) so every input crosses
block boundaries and every thread's grid-stride loop runs more than once. Under the simulator
the physics runs as its CPU compilation (jit._simulated): these tests check the launchers,
the step loop's order and syncs, the device memory and the frame pipeline; test_cuda_ptx.py
compiles the kernels for the GPU.
"""

import copy
import inspect
import os

import numpy as np
import pytest
import trimesh

pytestmark = pytest.mark.skipif(os.environ.get("NUMBA_ENABLE_CUDASIM") != "1",
                                reason="run by test_cuda_sim.py with NUMBA_ENABLE_CUDASIM=1")

# a burn fast enough that a few frames see blocks removed and both pools live
FAST = ["burn.burn_time=0.15", "heat.spread_speed=3", "burn.ignition_delay=0",
        "refine.max_edge=null", "particles.fire.count=300", "particles.smoke.count=200",
        "particles.fire.lifetime=0.1", "particles.smoke.lifetime=0.15",
        "particles.smoke.smolder_rate=20"]
TPB, BLOCKS, CHUNK = 4, 3, 16


@pytest.fixture(autouse=True)
def tiny_launches(monkeypatch):
    from burnbake.base import config

    monkeypatch.setattr(config, "CUDA_THREADS_PER_BLOCK", TPB)
    monkeypatch.setattr(config, "CUDA_MAX_BLOCKS", BLOCKS)
    monkeypatch.setattr(config, "CUDA_DEAD_CHUNK", CHUNK)  # pools of several chunks


def _sphere(overrides=(), backend=None, preset="wood", box=False):
    from burnbake.backends.cpu import CpuBackend
    from burnbake.run.bake import prepare
    from burnbake.inputs.preset import load_preset
    from conftest import rest_mesh

    # box: a cube of 386 vertices, whose edges are creases (the output splits its vertices)
    s = trimesh.creation.box().subdivide().subdivide().subdivide() if box else \
        trimesh.creation.icosphere(2)
    p = load_preset(preset, FAST + ["structure.blocks=[2,2,2]"] + list(overrides))
    return prepare(rest_mesh(s.vertices, s.faces), p, backend or CpuBackend(), fps=24.0,
                   substeps=2, seed=3)


def _assert_same(cpu, gpu, what, scale=1.0):
    cpu, gpu = np.asarray(cpu), np.asarray(gpu)
    assert cpu.shape == gpu.shape and cpu.dtype == gpu.dtype, what
    if cpu.dtype.kind == "f":
        np.testing.assert_allclose(gpu, cpu, atol=1e-5 * scale, rtol=0, err_msg=what)
    else:
        assert np.array_equal(cpu, gpu), what


# -- each launcher against its CPU twin ----------------------------------------------------------

def _argnames(fn) -> list[str]:
    return list(inspect.signature(getattr(fn, "py_func", fn)).parameters)


def _changed(before: dict, after: dict) -> bool:
    return any(isinstance(v, np.ndarray) and not np.array_equal(v, after[k])
               for k, v in before.items())


# pure outputs of the recorded launchers, overwritten in full by each call
POISONED = {"world_kernel": ("frames", "mats", "nmats", "squash", "centre"),
            "theta_kernel": ("out",),
            "frame_kernel": ("normals", "colors", "emission", "temp_out", "char_out",
                             "state_out"),
            "skin_kernel": ("points", "normals", "colors", "temp", "char", "state"),
            "output_kernel": ("emission",),  # its normals are its fallback too
            "face_kernel": ("face_normals",),
            "look_noise_kernel": ("noise",),
            "fire_frame_kernel": ("velocities", "scales", "orientations", "temperature",
                                  "colors", "emission"),
            "smoke_frame_kernel": ("velocities", "scales", "opacity", "colors")}


@pytest.fixture(scope="module")
def cases():
    """Per launcher, (inputs by argument name, the CPU twin's results by name).

    Recorded: every CPU launcher called from Python during a short block and particle bake
    of a sphere (the last call of each). Then the last recorded step taken apart pass by pass
    on the CPU, each pass's inputs being the previous pass's results, for the passes the CPU
    runs inside its fused loop (and the CUDA-only ones: a vertex pass, the serial block work,
    the dead slots' chunk counts, the births' prefix sums and chances).
    """
    import burnbake.backends.cpu as cpu
    import burnbake.backends.cpu_particles as cpu_particles
    import burnbake.backends.cuda as K
    from burnbake.physics.particles import birth_chances, block_prefix
    from burnbake.physics.support import pieces_step

    import burnbake.backends.twins as twins

    out = {}
    threads_for = twins.threads_for

    def recording(kernel, parallel):
        # every launch from Python goes through twins.threads_for (a launcher, or the serial
        # twin of one for a small region: the same arguments, the same arrays)
        launch = threads_for(kernel, parallel)
        name = kernel.py_func.__qualname__.split("__")[0]
        names = _argnames(kernel)

        def call(*args):
            for a, v in zip(names, args):  # an element a launcher skips keeps the poison
                if a in POISONED.get(name, ()):
                    v[...] = np.nan if v.dtype.kind == "f" else -7
            before = copy.deepcopy(args)
            launch(*args)
            out[name] = (dict(zip(names, before)), dict(zip(names, copy.deepcopy(args))))
        return call

    twins.threads_for = recording
    try:
        model, sim = _sphere(["heat.metric=surface"])
        for _ in range(10):
            sim.advance(2)
            sim.outputs()
    finally:
        twins.threads_for = threads_for
    assert sim.state.removed().any() and sim.state.pools.fire.alive.any()

    # the recorded step's inputs, then its passes one by one at step n
    s = copy.deepcopy(out["steps_kernel"][0])
    s.update(n=s["n0"] + 1, count=1)

    def run(name, fn, args, renames=None):
        """Run a CPU pass on scope s; record its inputs and results under `name` by the
        pass's argument names (renamed into s's where the pass calls them otherwise)."""
        names = [(a, (renames or {}).get(a, a)) for a in args]
        before = {a: copy.deepcopy(s[k]) for a, k in names}
        fn(*[s[k] for _, k in names])
        out[name] = (before, {a: copy.deepcopy(s[k]) for a, k in names})

    fire = dict(pos="fire_pos", vel="fire_vel", age="fire_age", life="fire_life",
                alive="fire_alive", death_step="fire_death", params="fire_params",
                ids="fire_ids", site="fire_site", clear="fire_clear")
    smoke = {k: v.replace("fire", "smoke") for k, v in fire.items()}
    # the vertex pass: the CPU's steps_kernel with blocks and particles off
    vertex_names = _argnames(K.vertex_kernel)
    vertex_renames = dict(pos_in="pos_a", pos_out="pos_b", drop_in="drop_a", drop_out="drop_b")
    off = dict(s, blocks_on=False, particles_on=False)
    before = {a: copy.deepcopy(off[vertex_renames.get(a, a)]) for a in vertex_names}
    cpu.steps_kernel(*[off[a] for a in _argnames(cpu.steps_kernel)])
    out["vertex_kernel"] = (before, {a: copy.deepcopy(off[vertex_renames.get(a, a)])
                                     for a in vertex_names})
    run("tally_kernel", cpu.tally_kernel, _argnames(cpu.tally_kernel), dict(own="own_b"))
    run("turn_kernel", cpu.turn_kernel, _argnames(cpu.turn_kernel),
        dict(own="own_b", own_prev="own_a"))
    # removal candidates: two standing blocks burnt out, whatever the tally said
    standing = np.nonzero(s["removed_step"] > s["n"])[0]
    s["weight"][standing[:2]] = 0
    s["lost"][standing[:2]] = 1

    run("pieces_kernel", pieces_step, _argnames(pieces_step), dict(pos="pos_b"))
    run("world_kernel_step", cpu.world_kernel, _argnames(cpu.world_kernel), dict(pos="pos_b"))
    s.update(_scratch(s))
    particles = copy.deepcopy(s)
    scene = dict(lookup="live", weight="area_weight", vpos="pos_b")
    run("weights_kernel", cpu_particles.weights_kernel, _argnames(cpu_particles.weights_kernel),
        dict(scene, fire_weight="fire_emitting", smoke_weight="smoke_emitting"))

    def dead_chunks(fire_alive, smoke_alive, fire_dead, smoke_dead):  # chunks of CHUNK slots
        for alive, dead in ((fire_alive, fire_dead), (smoke_alive, smoke_dead)):
            for c in range(len(dead)):
                dead[c] = np.sum(alive[c * CHUNK:(c + 1) * CHUNK] == 0)

    run("dead_kernel", dead_chunks, ["fire_alive", "smoke_alive", "fire_dead", "smoke_dead"])

    def births(fire_emitting, smoke_emitting, fire_prefix, smoke_prefix, fire_dead, smoke_dead,
               fire_params, smoke_params, fire_chance, smoke_chance):  # cpu particles_step's
        fire_total = block_prefix(fire_emitting, fire_prefix)
        if fire_total == 0:
            raise AssertionError("the recorded step burns nothing")
        fire_chance[0], smoke_chance[0] = birth_chances(
            fire_total, block_prefix(smoke_emitting, smoke_prefix), fire_dead.sum(),
            smoke_dead.sum(), fire_params, smoke_params)

    run("prefix_kernel", births, _argnames(births))

    def with_chance(kernel):  # the CPU kernels take the chance the CUDA ones read from (1,)
        at = _argnames(kernel).index("chance")
        return lambda *a: kernel(*a[:at], a[at][0], *a[at + 1:])

    run("fire_kernel", with_chance(cpu_particles.fire_kernel),
        _argnames(cpu_particles.fire_kernel),
        dict(scene, **fire, prefix="fire_prefix", chance="fire_chance"))
    run("smoke_kernel", cpu_particles.smoke_kernel, _argnames(cpu_particles.smoke_kernel),
        dict(scene, **smoke))
    run("smolder_kernel", with_chance(cpu_particles.smolder_kernel),
        _argnames(cpu_particles.smolder_kernel),
        dict(scene, **smoke, prefix="smoke_prefix", chance="smoke_chance"))
    s = particles  # the whole particle step again, from the same inputs
    run("particles_step", cpu_particles.particles_step, _argnames(cpu_particles.particles_step),
        dict(scene, pos="pos_b"))
    return out, model


def _scratch(scope) -> dict:
    """The CUDA launchers' particle scratch (cuda_state.DeviceState's) for a recorded scope."""
    nb = len(scope["member_ptr"]) - 1
    out = {}
    for pool in ("fire", "smoke"):
        chunks = max(1, -(-len(scope[f"{pool}_alive"]) // CHUNK))
        out.update({f"{pool}_emitting": np.zeros(nb, np.int64),
                    f"{pool}_prefix": np.zeros(nb + 1, np.int64),
                    f"{pool}_dead": np.zeros(chunks, np.int32),
                    f"{pool}_chance": np.zeros(1, np.float64)})
    return out


def _cuda_launcher(name):
    import burnbake.backends.cuda as K
    import burnbake.backends.cuda_particles as KP

    return getattr(K, name, None) or getattr(KP, name)


LAUNCHERS = ["steps_kernel", "frame_kernel", "face_kernel", "output_kernel", "skin_kernel",
             "world_kernel", "arrival_kernel", "theta_kernel", "look_noise_kernel", "fire_frame_kernel",
             "smoke_frame_kernel", "vertex_kernel", "tally_kernel", "turn_kernel",
             "pieces_kernel", "world_kernel_step", "weights_kernel", "dead_kernel",
             "prefix_kernel", "fire_kernel", "smoke_kernel", "smolder_kernel", "particles_step"]


@pytest.mark.parametrize("name", LAUNCHERS)
def test_each_cuda_launcher_matches_its_cpu_twin(cases, name):
    from numba import cuda

    recorded, model = cases
    before, cpu_after = recorded[name]
    assert _changed(before, cpu_after), "the case must give the launcher work"
    launcher = _cuda_launcher(name.replace("_step", "") if name != "particles_step" else name)
    names = [a for a in _argnames(launcher) if a != "launch"]
    inputs = dict(before)
    missing = set(names) - set(inputs)  # the GPU's scratch for the particles
    if missing:
        scratch = _scratch(before)
        assert missing <= set(scratch), missing
        inputs.update({a: scratch[a] for a in missing})
    on_device = {}  # an array passed twice (output_kernel's normals, its fallback) stays one

    def to_device(v):
        if id(v) not in on_device:
            on_device[id(v)] = cuda.to_device(v)
        return on_device[id(v)]

    dev = {a: to_device(v) if isinstance(v, np.ndarray) else v
           for a, v in copy.deepcopy(inputs).items()}
    args = [dev[a] for a in names]
    if name == "particles_step":
        launcher(lambda kernel, elements: kernel[BLOCKS, TPB], *args)
    else:
        # cooperative in the simulator: one block, whose grid syncs are block barriers
        launcher[1 if name == "steps_kernel" else BLOCKS, TPB](*args)
    for a, value in cpu_after.items():
        if isinstance(value, np.ndarray):
            _assert_same(value, dev[a].copy_to_host(), f"{name}: {a}", model.diagonal)


# -- the backend: its methods, the frame pipeline, whole bakes ------------------------------------

def _assert_same_frames(a, b, diagonal):
    for f in ("points", "normals", "colors", "emission", "temperature", "char", "state"):
        _assert_same(getattr(a.mesh, f), getattr(b.mesh, f), f"mesh.{f}", diagonal)
    for part in ("faces", "face_ids"):
        assert (getattr(a, part) is None) == (getattr(b, part) is None), part
        if getattr(a, part) is not None:
            _assert_same(getattr(a, part), getattr(b, part), part)
    for part in ("blocks", "fire", "smoke"):
        x, y = getattr(a, part), getattr(b, part)
        assert (x is None) == (y is None), part
        if x is None:
            continue
        assert x.keys() == y.keys(), part
        for k in x:
            _assert_same(x[k], y[k], f"{part}.{k}", diagonal)


@pytest.mark.parametrize("fused,topology,support", [(True, "constant", True),
                                                    (False, "constant", True),
                                                    (True, "varying", False),
                                                    (True, "off", False)])
def test_the_cuda_backend_bakes_what_the_cpu_does(monkeypatch, fused, topology, support):
    from burnbake.base import config
    from burnbake.backends.cuda_backend import CudaBackend
    from burnbake.backends.cuda_state import STATE_ARRAYS

    monkeypatch.setattr(config, "CUDA_FUSED_STEPS", fused)
    # new sources spawn (their arrivals along the surface), so the host's spawn checks read
    # the device's state
    extra = ["heat.spread=multi", "heat.spawn.interval=0.05", "heat.spawn.min_spacing=0.05",
             "heat.metric=surface", f"structure.support={'true' if support else 'false'}"]
    blocks = topology != "off"  # off: the welded mesh, split along the box's creases
    extra += [f"structure.topology={topology}"] if blocks else ["structure.enabled=false"]
    cpu_model, cpu = _sphere(extra, box=not blocks)
    gpu_model, gpu = _sphere(extra, backend=CudaBackend(), box=not blocks)
    _assert_same(cpu_model.theta, gpu_model.theta, "theta")
    _assert_same(cpu_model.noise, gpu_model.noise, "noise")
    glowing = flames = 0
    for count in (1, 2, 3, 5, 9, 10):  # odd and even counts: the ping-pong buffers
        cpu.advance(count)
        gpu.advance(count)
        frame = cpu.outputs()
        _assert_same_frames(frame, gpu.outputs(), cpu_model.diagonal)
        glowing += np.count_nonzero(frame.mesh.emission.max(axis=1) > 0)
        flames += np.count_nonzero(frame.fire["scales"][:, 1] > 0)
    # the look's outputs were compared with something in them
    assert glowing and flames
    assert blocks or cpu_model.topology.vertex_count > cpu_model.vertex_count
    for stage in ("vertex_stage", "blocks_stage", "particles_stage"):  # what bench times
        for sim in (cpu, gpu):
            getattr(sim.backend, stage)(sim.model, sim.state)
    gpu.backend.to_host(gpu.state)
    for name in STATE_ARRAYS:
        _assert_same(getattr(cpu.state, name), getattr(gpu.state, name), name, cpu_model.diagonal)
    for a, b in zip(cpu.state.pools.arrays(), gpu.state.pools.arrays()):
        _assert_same(a, b, "pools", cpu_model.diagonal)
    assert cpu.state.sources == gpu.state.sources and len(cpu.state.sources) > 1
    assert cpu.state.pools.smoke.alive.any() and (cpu.state.removed().any() or not blocks)


def _sphere_file(tmp_path):
    path = tmp_path / "sphere.ply"
    trimesh.creation.icosphere(3).export(path)
    return path


def test_a_cuda_bake_waits_for_the_gpu_once_a_frame(tmp_path, monkeypatch):
    from numba import cuda

    from burnbake.run.bake import bake

    waits = []
    for cls in (type(cuda.stream()), type(cuda.event())):
        monkeypatch.setattr(cls, "synchronize", lambda self: waits.append(type(self).__name__))
    frames = 6
    report = bake(_sphere_file(tmp_path), output=tmp_path / "x.usdc", frames=f"1:{frames}",
                  device="cuda", overrides=FAST + ["heat.spread=single"])
    assert report.device == "cuda" and report.fire_live_max > 0
    # one wait a frame for its copies; one each for Θ and the look's noise before the bake,
    # two for its summary
    assert len(waits) <= frames + 4, waits


RABBIT = FAST + ["structure.blocks=[3,3,3]"]


@pytest.fixture(scope="module")
def rabbit_cpu(tmp_path_factory):
    from burnbake.run.bake import bake
    from conftest import MODELS

    out = tmp_path_factory.mktemp("rabbit") / "cpu.usdc"
    report = bake(MODELS / "rabbit.obj", output=out, frames="1:8", device="cpu",
                  overrides=RABBIT)
    assert report.blocks_removed > 0 and report.smoke_live_max > 0 and report.burnt_fraction > 0
    return out


def test_a_rabbit_bake_on_cuda_writes_the_cpu_cache(rabbit_cpu, tmp_path):
    # the fused step loop (the staged one is checked pass by pass and by the backend test)
    from burnbake.run.bake import bake
    from burnbake.outputs.usd.compare import compare_caches
    from conftest import MODELS

    out = tmp_path / "gpu.usdc"
    bake(MODELS / "rabbit.obj", output=out, frames="1:8", device="cuda", overrides=RABBIT)
    result = compare_caches(rabbit_cpu, out)
    assert result.same, result.differences[:5]
    assert result.samples > 200


def test_the_cuda_bench_runs(tmp_path):
    # what a session with a GPU will run, on tiny inputs (the simulator's times mean nothing)
    from burnbake.tools import bench
    from burnbake.tools.bench import cuda as bench_cuda
    from burnbake.inputs.mesh import from_arrays

    v, f = bench.geodesic_sphere(4)
    mesh = from_arrays(v, f, source="sphere")
    small = ["particles.fire.count=30", "particles.smoke.count=20"]
    cuda = {"gpu": bench_cuda.gpu_info(), "goals": bench_cuda.GOALS,
            "scene": bench_cuda.bench_cuda_scene("tiny", mesh, steps_in=6, repeats=1,
                                                 overrides=small),
            "kernel": bench_cuda.bench_cuda_kernel("sphere", mesh, repeats=1),
            "bake": bench.bench_bake(4, 3, tmp_path, device="cuda")}
    assert cuda["bake"]["bytes_to_host_per_frame"] > 0 and cuda["kernel"]["burning"] == 1.0
    table = bench.format_table({"quick": True, "machine": {"numba_threads": 1}, "kernels": [],
                                "cuda": cuda})
    for words in ("GPU step by stage", "one launch per pass", "MB/frame back", "all burning"):
        assert words in table, table


def test_without_a_cooperative_launch_the_steps_run_one_pass_at_a_time(tmp_path, monkeypatch):
    from burnbake.backends.cuda_backend import CudaBackend
    from burnbake.run.bake import bake
    from burnbake.outputs.usd.compare import compare_caches

    def refuse(self, args, elements):
        raise RuntimeError("cooperative launch not supported")

    reference = tmp_path / "ref.usdc"
    bake(_sphere_file(tmp_path), output=reference, frames="1:4", device="cuda", overrides=FAST)
    monkeypatch.setattr(CudaBackend, "_launch_cooperative", refuse)
    out = tmp_path / "staged.usdc"
    report = bake(_sphere_file(tmp_path), output=out, frames="1:4", device="cuda",
                  overrides=FAST)
    assert report.warnings[-1] == ("the fused CUDA step kernel is unavailable here (RuntimeError:"
                                   " cooperative launch not supported); each step ran as one "
                                   "launch per pass")
    assert compare_caches(reference, out).same
