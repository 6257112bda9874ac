"""The GPU code is GPU code: every physics function and every CUDA kernel compiles to PTX.

Each registered function (burnbake.physics.jit.PHYSICS) is recompiled with cuda.jit(device=True) and
called from a small kernel, which compile_ptx turns into PTX for sm_80, with the argument types
the CPU kernels actually used. Every kernel of backends/cuda*.py is compiled for sm_80 and
sm_90 with the argument types a short simulated bake launched it with. Needs the `cuda` extra
(numba-cuda with the toolkit wheels); no GPU. Anything CPU-only in shared physics code (object
mode, a numpy allocation, a Python container) fails here.
"""

import importlib.util
import os

import pytest

pytestmark = pytest.mark.skipif(
    importlib.util.find_spec("numba_cuda") is None and importlib.util.find_spec("numba.cuda") is None,
    reason="the cuda extra (numba-cuda) is not installed",
)


@pytest.fixture(scope="module")
def cuda_mod():
    if os.environ.get("NUMBA_ENABLE_CUDASIM") == "1":
        pytest.skip("compile_ptx needs the real CUDA target, not the simulator")
    try:
        from numba import cuda
        import numba.cuda.dispatcher  # noqa: F401
    except Exception as e:  # no toolkit wheels
        pytest.skip(f"numba.cuda is not usable here: {e}")
    return cuda


class _FakeDevice:
    compute_capability = (8, 0)


def _exercise_cpu_kernels():
    """Run a tiny bake step so every physics function has its CPU signature."""
    import trimesh

    from burnbake.model.build import FrameOutputs
    from burnbake.physics.noise import value_noise
    from burnbake.physics.rng import uniform
    from conftest import make_sim, rest_mesh

    s = trimesh.creation.icosphere(1)
    for freq in ("0", "2"):
        model, sim = make_sim(rest_mesh(s.vertices, s.faces), [
            f"heat.irregularity.frequency={freq}", "refine.max_edge=null",
            "burn.ignition_delay=0"])
        for _ in range(3):
            sim.step()
        sim.frame(FrameOutputs.empty(model.vertex_count))
    # blocks: a burn long and fast enough that blocks turn, are removed and are skinned
    model, sim = make_sim(rest_mesh(s.vertices, s.faces), [
        "refine.max_edge=null", "burn.burn_time=0.2", "heat.spread_speed=1.0",
        "structure.blocks=[2,2,2]"])
    sim.advance(60)
    sim.outputs()
    uniform(1, 2, 3, 4)
    value_noise(1, 0.5, 0.5, 0.5)
    _exercise_preview()


def _exercise_preview():
    """Render a tiny frame (mesh, ground, fire, smoke) and tone-map it: every preview kernel."""
    import numpy as np
    import trimesh

    from burnbake.preview.camera import key_light, look_camera
    from burnbake.preview.frames import MeshFrame, SpriteFrame
    from burnbake.preview.render import Ground, Renderer

    s = trimesh.creation.icosphere(1)
    up = np.array([0.0, 1.0, 0.0])
    mesh = MeshFrame.from_arrays(s.vertices, s.faces, normals=s.vertex_normals,
                                 temperature=np.linspace(0, 1, len(s.vertices)))
    sprites = SpriteFrame.from_arrays(
        fire={"positions": np.zeros((2, 3)), "temperature": np.ones(2)},
        smoke={"positions": np.ones((2, 3))})
    cam = look_camera([0, 1, 4], [0, 0, 0], up, width=32, height=32, fov=40.0)
    light = key_light(cam, np.array([[-1.0] * 3, [1.0] * 3]), "Y")
    ground = Ground(-1.0, np.zeros(3), 5.0, 0.5, np.array([1.0, 0, 0]), np.array([0, 0, 1.0]))
    r = Renderer(32, 32, shadow_size=64)
    r.tonemap(r.render(mesh, sprites, cam, light, ground, up))


# per-vertex function -> (its CPU launcher, launcher arguments before the function's own), or
# (launcher, None, renames): each argument takes the launcher's argument of the same name (after
# renames), the first (the element index) int64
LAUNCHERS = {
    "burnbake.physics.vertex.step_vertex": ("steps_kernel", None, {
        "n": "n0", "pos_in": "pos_a", "pos_out": "pos_b", "drop_in": "drop_a",
        "drop_out": "drop_b"}),
    "burnbake.physics.vertex.frame_vertex": ("frame_kernel", 0),
    "burnbake.physics.vertex.arrival_vertex": ("arrival_kernel", 0),
    "burnbake.physics.vertex.theta_vertex": ("theta_kernel", 0),
    "burnbake.physics.blocks.tally_block": ("tally_kernel", 0),
    "burnbake.physics.blocks.turn_block": ("turn_kernel", 0),
    "burnbake.physics.blocks.skin_vertex": ("skin_kernel", 0),
    "burnbake.physics.vertex.face_normal": ("face_kernel", 0),
    "burnbake.physics.vertex.output_vertex": ("output_kernel", 0),
    "burnbake.physics.look.look_noise_vertex": ("look_noise_kernel", 0),
    "burnbake.physics.particles.emission_weights": ("cpu_particles:weights_kernel", 0),
    "burnbake.physics.particles.move_slot": ("cpu_particles:smoke_kernel", None, {}),
    "burnbake.physics.particles.fire_slot": ("cpu_particles:fire_kernel", 0),
    "burnbake.physics.particles.handoff_slot": ("cpu_particles:smoke_kernel", 0),
    "burnbake.physics.particles.smolder_slot": ("cpu_particles:smolder_kernel", 0),
    "burnbake.physics.particles.fire_look": ("cpu_particles:fire_frame_kernel", 0),
    "burnbake.physics.particles.smoke_look": ("cpu_particles:smoke_frame_kernel", 0),
    "burnbake.preview.raster.project_vertex": ("burnbake.preview.kernels:project_kernel", 0),
    "burnbake.preview.raster.triangle_rect": ("burnbake.preview.kernels:rect_kernel", 0),
    "burnbake.preview.raster.raster_tile": ("burnbake.preview.kernels:raster_kernel", 0),
    "burnbake.preview.shade.shade_pixel": ("burnbake.preview.kernels:shade_kernel", 0),
    "burnbake.preview.sprites.instance_axes": ("burnbake.preview.kernels:axes_kernel", 0),
    "burnbake.preview.sprites.project_sprite": ("burnbake.preview.kernels:sprite_kernel", 0),
    "burnbake.preview.sprites.flame_look": ("burnbake.preview.kernels:flame_kernel", 0),
    "burnbake.preview.sprites.puff_look": ("burnbake.preview.kernels:puff_kernel", 0),
    "burnbake.preview.sprites.splat_tile": ("burnbake.preview.kernels:splat_kernel", 0),
    "burnbake.preview.tonemap.tonemap_pixel": ("burnbake.preview.kernels:tonemap_kernel", 0),
}


def _compile_all_to_ptx():
    """Runs in a fresh process (see the test): returns {function name: PTX bytes} per signature."""
    import numba.cuda.dispatcher
    from numba import cuda

    from burnbake.physics.jit import PHYSICS, cuda_device

    _exercise_cpu_kernels()
    # compile_ptx of a kernel that calls a device function asks for the current device
    numba.cuda.dispatcher.get_current_device = lambda: _FakeDevice()
    import burnbake.backends.cpu as cpu
    from burnbake.backends import twins
    from numba import types

    compiled = {}
    for name, dispatcher in sorted(PHYSICS.items()):
        signatures = list(dispatcher.signatures)
        if not signatures and name in LAUNCHERS:
            # per-vertex compositions are inlined into their launcher, so they have no signature
            # of their own: take the launcher's, with the vertex index in front
            kernel, drop, *renames = LAUNCHERS[name]
            module, _, kernel = kernel.rpartition(":")
            launchers = (importlib.import_module(module if "." in module else f"burnbake.backends.{module}")
                         if module else cpu)
            kernel = getattr(launchers, kernel)
            code = dispatcher.py_func.__code__
            arity = code.co_argcount
            if drop is None:
                names = kernel.py_func.__code__.co_varnames[:kernel.py_func.__code__.co_argcount]
                where = [names.index(renames[0].get(a, a)) for a in code.co_varnames[1:arity]]
                signatures = [(types.int64,) + tuple(tuple(sig)[i] for i in where)
                              for sig in twins.signatures(kernel)]
            else:
                # the launcher's arguments after `drop` start with the function's own, in order;
                # small bakes ran its serial twins (burnbake.backends.twins), which count too
                signatures = [((types.int64,) + tuple(sig)[drop:])[:arity]
                              for sig in twins.signatures(kernel)]
        if not signatures:
            compiled[name] = 0
            continue
        dev = cuda_device(dispatcher)
        for sig in signatures:
            args = ", ".join(f"a{i}" for i in range(len(sig)))
            scope = {"dev": dev}
            exec(f"def kernel({args}):\n    dev({args})\n", scope)
            ptx, _ = cuda.compile_ptx(scope["kernel"], sig, cc=(8, 0))
            assert ".entry" in ptx and ".target sm_80" in ptx, name
            compiled[name] = compiled.get(name, 0) + len(ptx)
    # inlined helpers (the renderer's per-pixel ones) have no launcher and no signature of
    # their own: they were compiled to PTX inside the callers above
    from burnbake.physics.jit import _CUDA_CACHE

    for name in compiled:
        if not compiled[name] and name in _CUDA_CACHE:
            compiled[name] = -1
    return compiled


def test_every_physics_function_compiles_to_ptx(cuda_mod, tmp_path):
    # A fresh process with an empty numba cache: cached CPU kernels would not compile (and so
    # not type) the physics functions they call, and their signatures are what we compile.
    import json
    import subprocess
    import sys

    tests = os.path.dirname(os.path.abspath(__file__))
    code = ("import json, sys; sys.path.insert(0, %r); import test_cuda_ptx as t; "
            "print(json.dumps(t._compile_all_to_ptx()))" % tests)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    env.pop("NUMBA_ENABLE_CUDASIM", None)
    # cwd away from the checkout, so the installed package is imported, not the source tree
    run = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         timeout=900, cwd=tmp_path)
    assert run.returncode == 0, run.stderr[-3000:]
    compiled = json.loads(run.stdout.strip().splitlines()[-1])
    from burnbake.physics.jit import PHYSICS

    import burnbake.backends.cpu  # noqa: F401  (registers every physics module)
    import burnbake.preview.kernels  # noqa: F401  (and the renderer's)

    assert set(compiled) == set(PHYSICS)
    never = [n for n, size in compiled.items() if not size]
    assert not never, f"never called by the CPU kernels, so not checked: {never}"
    # the whole step is among them: what the CUDA launchers will call
    assert {"burnbake.physics.vertex.step_vertex", "burnbake.physics.vertex.frame_vertex",
            "burnbake.physics.vertex.arrival_vertex"} <= set(compiled)


# -- the CUDA kernels ------------------------------------------------------------------------------

CCS = ((8, 0), (9, 0))


def _record_kernel_signatures(mesh_path, out_dir):
    """Runs under NUMBA_ENABLE_CUDASIM=1 (see the test): short bakes on both step loops,
    recording every kernel launch's argument types. Returns {"module:kernel": [signature]}, a
    signature a list of "int64" / "float64" / "bool" or [dtype, ndim, layout] per argument,
    and every kernel the modules define (launched or not) as an empty list."""
    import json

    import numba

    import burnbake.backends.cuda as K
    import burnbake.backends.cuda_particles as KP
    from burnbake.base import config
    from burnbake.run.bake import bake

    config.CUDA_THREADS_PER_BLOCK, config.CUDA_MAX_BLOCKS = 4, 2
    signatures = {}

    def spec(value):
        if isinstance(value, tuple):  # model.melt, support_params
            return {"tuple": [spec(v) for v in value]}
        t = numba.typeof(value)
        return [str(t.dtype), t.ndim, t.layout] if hasattr(t, "ndim") else str(t)

    class Recorder:
        def __init__(self, key, kernel):
            self.key, self.kernel = key, kernel

        def __getitem__(self, launch):
            configured = self.kernel[launch]

            def call(*args):
                signatures[self.key].add(json.dumps([spec(a) for a in args]))
                return configured(*args)
            return call

    for module in (K, KP):
        for name, obj in list(vars(module).items()):
            if type(obj).__name__ == "FakeCUDAKernel" and not obj._device:
                key = f"{module.__name__}:{name}"
                signatures[key] = set()
                setattr(module, name, Recorder(key, obj))
    # both step loops with blocks, and the fused one without (the output vertices gathered)
    for fused, blocks in ((True, "structure.blocks=[2,2,2]"), (False, "structure.blocks=[2,2,2]"),
                          (True, "structure.enabled=false")):
        config.CUDA_FUSED_STEPS = fused
        bake(mesh_path, output=f"{out_dir}/sig{fused}{len(blocks)}.usdc", frames="1:3",
             device="cuda", overrides=["refine.max_edge=null", "heat.metric=surface", blocks,
                                       "particles.fire.count=20", "particles.smoke.count=10"])
    return {k: [json.loads(s) for s in sorted(v)] for k, v in signatures.items()}


def _compile_kernels_to_ptx(signatures):
    """Runs without the simulator: {"module:kernel": PTX bytes} over every recorded signature
    and both CCS targets."""
    import numba.cuda.dispatcher
    import numpy as np
    from numba import cuda, types
    from numba.np.numpy_support import from_dtype

    numba.cuda.dispatcher.get_current_device = lambda: _FakeDevice()
    scalars = {"int64": types.int64, "float64": types.float64, "bool": types.boolean}

    def typ(s):
        if isinstance(s, dict):
            return types.Tuple.from_types([typ(t) for t in s["tuple"]])
        return types.Array(from_dtype(np.dtype(s[0])), s[1], s[2]) if isinstance(s, list) \
            else scalars[s]

    sizes = {}
    for key, sigs in signatures.items():
        module, _, name = key.partition(":")
        kernel = getattr(importlib.import_module(module), name)
        sizes[key] = 0
        for sig in sigs:
            argtypes = tuple(typ(s) for s in sig)
            for cc in CCS:
                ptx, _ = cuda.compile_ptx(kernel.py_func, argtypes, cc=cc)
                assert ".entry" in ptx and f".target sm_{cc[0]}{cc[1]}" in ptx, (key, cc)
                sizes[key] += len(ptx)
    return sizes


def test_every_cuda_kernel_compiles_to_ptx(cuda_mod, tmp_path):
    import json
    import subprocess
    import sys

    import trimesh

    mesh = tmp_path / "sphere.ply"
    trimesh.creation.icosphere(2).export(mesh)
    tests = os.path.dirname(os.path.abspath(__file__))
    record = ("import json, sys; sys.path.insert(0, %r); import test_cuda_ptx as t; "
              "print(json.dumps(t._record_kernel_signatures(%r, %r)))" % (tests, str(mesh),
                                                                         str(tmp_path)))
    env = dict(os.environ, NUMBA_ENABLE_CUDASIM="1", NUMBA_NUM_THREADS="1")
    run = subprocess.run([sys.executable, "-c", record], env=env, capture_output=True, text=True,
                         timeout=600, cwd=tmp_path)
    assert run.returncode == 0, run.stderr[-3000:]
    signatures = json.loads(run.stdout.strip().splitlines()[-1])
    never = [k for k, sigs in signatures.items() if not sigs]
    assert not never, f"kernels no bake launched, so not compiled: {never}"
    assert len(signatures) >= 21
    (tmp_path / "signatures.json").write_text(json.dumps(signatures))
    compile_ = ("import json, sys; sys.path.insert(0, %r); import test_cuda_ptx as t; "
                "print(json.dumps(t._compile_kernels_to_ptx(json.load(open(%r)))))"
                % (tests, str(tmp_path / "signatures.json")))
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    env.pop("NUMBA_ENABLE_CUDASIM", None)
    run = subprocess.run([sys.executable, "-c", compile_], env=env, capture_output=True,
                         text=True, timeout=900, cwd=tmp_path)
    assert run.returncode == 0, run.stderr[-3000:]
    sizes = json.loads(run.stdout.strip().splitlines()[-1])
    assert set(sizes) == set(signatures) and all(sizes.values())
