"""The CUDA backend on a machine without a GPU: every CPU launcher has a CUDA twin, the
simulator parity session (tests/sim_cuda.py) passes, the device is chosen once and a CPU bake
never imports numba.cuda, and the cache comparison `burnbake compare` relies on."""

import importlib
import importlib.util
import inspect
import os
import pathlib
import pkgutil
import subprocess
import sys
import types

import numpy as np
import pytest
import trimesh

TESTS = pathlib.Path(__file__).resolve().parent
HAS_CUDA = importlib.util.find_spec("numba_cuda") is not None
needs_cuda = pytest.mark.skipif(not HAS_CUDA, reason="the cuda extra (numba-cuda) is not installed")

# arguments a CUDA twin takes that its CPU launcher does not: its launch helper (a host driver)
# and the particles' scratch, which the CPU allocates (device code allocates nothing)
CUDA_ONLY_ARGS = {"launch", "fire_emitting", "smoke_emitting", "fire_prefix", "smoke_prefix",
                  "fire_dead", "smoke_dead", "fire_chance", "smoke_chance"}
# backends/cpu*.py modules that are not a bake's step loop, and why they have no CUDA twin
# backends/cpu*.py modules with no CUDA twin (the preview renderer, CPU only, keeps its kernels in
# burnbake/preview/kernels.py)
CPU_ONLY: dict[str, str] = {}


def _cpu_launchers():
    """{(module, name): dispatcher} of every numba kernel defined in backends/cpu*.py (but
    the CPU_ONLY modules)."""
    import numba

    import burnbake.backends as backends

    found = {}
    for info in pkgutil.iter_modules(backends.__path__):
        if not info.name.startswith("cpu") or info.name in CPU_ONLY:
            continue
        module = importlib.import_module(f"burnbake.backends.{info.name}")
        for name, obj in vars(module).items():
            if (isinstance(obj, numba.core.registry.CPUDispatcher)
                    and obj.py_func.__module__ == module.__name__):
                found[info.name, name] = obj
    return found


def _physics_reached(fn, seen=None) -> set[str]:
    """Qualified names of the registered physics functions ``fn`` calls, through the other
    launchers, host drivers and device helpers of burnbake.backends it calls."""
    from burnbake.physics.jit import PHYSICS

    seen = set() if seen is None else seen
    py = getattr(fn, "py_func", fn)
    if id(py) in seen:
        return set()
    seen.add(id(py))
    reached = set()
    codes = [py.__code__]
    while codes:
        code = codes.pop()
        codes += [c for c in code.co_consts if isinstance(c, types.CodeType)]
        for name in code.co_names:
            obj = py.__globals__.get(name)
            inner = getattr(obj, "py_func", obj)
            if not callable(inner) or not hasattr(inner, "__code__"):
                continue
            key = f"{inner.__module__}.{inner.__qualname__}"
            if key in PHYSICS:
                reached.add(key)
            elif inner.__module__.startswith("burnbake.backends."):
                reached |= _physics_reached(obj, seen)
    return reached


def _args(fn) -> list[str]:
    return list(inspect.signature(getattr(fn, "py_func", fn)).parameters)


@needs_cuda
def test_every_cpu_launcher_has_a_cuda_twin():
    launchers = _cpu_launchers()
    assert len(launchers) >= 14
    missing = []
    for (module, name), cpu in sorted(launchers.items()):
        twin_module = importlib.import_module(
            f"burnbake.backends.{module.replace('cpu', 'cuda', 1)}")
        twin = getattr(twin_module, name, None)
        if twin is None:
            missing.append(f"{module}.{name}")
            continue
        # the same arguments, in order, and the same physics
        assert [a for a in _args(twin) if a not in CUDA_ONLY_ARGS] == _args(cpu), name
        assert _physics_reached(twin) == _physics_reached(cpu), name
        assert _physics_reached(cpu), name
    assert not missing, f"CPU launchers without a CUDA twin: {missing}"


@needs_cuda
def test_the_cuda_backend_matches_the_cpu_under_the_simulator(tmp_path):
    # its own pytest session: NUMBA_ENABLE_CUDASIM must be set before numba is imported
    env = dict(os.environ, NUMBA_ENABLE_CUDASIM="1", NUMBA_NUM_THREADS="1")
    run = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                          str(TESTS / "sim_cuda.py")], env=env, capture_output=True, text=True,
                         timeout=900, cwd=tmp_path)  # not the checkout: see test_package
    assert run.returncode == 0, run.stdout[-4000:] + run.stderr[-2000:]
    assert " passed" in run.stdout and "skipped" not in run.stdout, run.stdout[-2000:]


@pytest.fixture(scope="module")
def sphere_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("mesh") / "sphere.ply"
    trimesh.creation.icosphere(2).export(path)
    return path


@pytest.mark.parametrize("device", ["cpu", "auto"])
def test_a_cpu_bake_never_imports_numba_cuda(sphere_path, tmp_path, device):
    if device == "auto" and HAS_CUDA:
        from burnbake.backends import cuda_problem

        if cuda_problem(simulator=False) is None:
            pytest.skip("a GPU is usable here: auto picks CUDA")
    code = ("import sys; from burnbake.cli.main import main\n"
            "try:\n    main(sys.argv[1:])\nexcept SystemExit as e:\n    assert not e.code, e.code\n"
            "bad = [m for m in sys.modules if m.startswith(('numba.cuda', 'numba_cuda'))]\n"
            "print(bad); sys.exit(1 if bad else 0)")
    run = subprocess.run([sys.executable, "-c", code, "bake", str(sphere_path), "--output",
                          str(tmp_path / "x.usdc"), "--frames", "1:2", "--device", device],
                         capture_output=True, text=True, cwd=tmp_path)
    assert run.returncode == 0, run.stdout + run.stderr
    if device == "auto":  # says which backend, and why not CUDA
        assert "device auto: using the CPU backend (no GPU:" in run.stderr


def test_device_cuda_without_a_gpu_is_one_line(monkeypatch, capsys):
    import burnbake.backends as backends
    from burnbake.base.errors import InputError

    monkeypatch.setattr(backends, "cuda_problem", lambda simulator: "no CUDA driver found")
    with pytest.raises(InputError) as e:
        backends.select_backend("cuda")
    assert str(e.value) == "--device cuda: no usable GPU: no CUDA driver found; use --device cpu"
    backend = backends.select_backend("auto")
    assert backend.name == "cpu"
    assert capsys.readouterr().err == ("burnbake: device auto: using the CPU backend "
                                       "(no GPU: no CUDA driver found)\n")


def test_auto_never_picks_the_simulator(monkeypatch):
    from burnbake.backends import cuda_problem

    monkeypatch.setenv("NUMBA_ENABLE_CUDASIM", "1")
    problem = cuda_problem(simulator=False)
    assert problem is not None and ("NUMBA_ENABLE_CUDASIM" in problem or "numba-cuda" in problem)


# -- the cache comparison ------------------------------------------------------------------------

FAST = ["burn.burn_time=0.2", "heat.spread_speed=2", "refine.max_edge=null",
        "structure.blocks=[2,2,2]", "particles.fire.count=50", "particles.smoke.count=30"]


@pytest.fixture(scope="module")
def two_bakes(sphere_path, tmp_path_factory):
    from burnbake.run.bake import bake

    d = tmp_path_factory.mktemp("compare")
    for name, seed in (("a", 1), ("b", 1), ("c", 2)):
        bake(sphere_path, output=d / f"{name}.usdc", frames="1:12", seed=seed, overrides=FAST,
             device="cpu")
    return d


def test_compare_finds_the_same_bake_the_same(two_bakes):
    from burnbake.outputs.usd.compare import compare_caches

    r = compare_caches(two_bakes / "a.usdc", two_bakes / "b.usdc")
    assert r.same and r.samples > 100
    assert max(r.worst.values()) == 0.0


def test_compare_names_what_differs(two_bakes, tmp_path):
    from pxr import Usd, UsdGeom

    from burnbake.outputs.usd.compare import compare_caches

    r = compare_caches(two_bakes / "a.usdc", two_bakes / "c.usdc")  # another seed
    assert not r.same
    assert any("/Burn/Mesh.primvars:burn:state" in d or "/Burn/Fire" in d for d in r.differences)
    # a point moved by 2e-5 D differs; by 5e-6 D it does not
    stage = Usd.Stage.Open(str(two_bakes / "a.usdc"))
    diagonal = stage.GetPrimAtPath("/Burn").GetCustomDataByKey("burnbake")["diagonal"]
    for shift, same in ((5e-6, True), (2e-5, False)):
        copy = tmp_path / f"moved{shift}.usdc"
        stage.Export(str(copy))
        moved = Usd.Stage.Open(str(copy))
        points = UsdGeom.Mesh(moved.GetPrimAtPath("/Burn/Mesh")).GetPointsAttr()
        p = np.array(points.Get(5), np.float32)
        p[0, 0] += shift * diagonal
        points.Set(p, 5)
        moved.Save()
        r = compare_caches(two_bakes / "a.usdc", copy)
        assert r.same == same, r.differences
        if not same:
            assert r.differences == [f"/Burn/Mesh.points at frame 5: differs by "
                                     f"{r.worst['/Burn/Mesh.points']:.3g} D > 1e-05"]
