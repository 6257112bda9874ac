"""One body of physics, two compilations.

Per-element physics functions are plain Python, decorated with :func:`device`. The decorator
registers the function and returns its CPU compilation (``numba.njit``), so CPU launchers and
other physics functions call it directly. :func:`cuda_device` recompiles the same Python source
with ``numba.cuda.jit(device=True)``, swapping every physics function it calls for that callee's
CUDA compilation. The formula is therefore written exactly once.

Convention that makes the swap work: a physics function calls other physics functions by their
bare name (``from .rng import uniform``), never as ``module.attribute``.
"""

from __future__ import annotations

import types

import numba

# LLVM may contract a*b+c into FMAs and use reciprocals; no NaN/inf assumptions ("nnan",
# "ninf" are left out: a NaN must stay visible rather than be optimised into garbage)
FASTMATH = {"contract", "arcp", "nsz", "reassoc"}

# qualified name -> CPU dispatcher of every registered per-element function
PHYSICS: dict[str, numba.core.registry.CPUDispatcher] = {}
_CUDA_CACHE: dict[str, object] = {}


def device(fn=None, *, inline: bool = False):
    """Register ``fn`` as a per-element physics function; return its CPU compilation.

    ``inline=True`` inlines the function into its caller in numba's IR: for the per-vertex
    compositions a prange loop calls, whose two dozen array arguments would otherwise be
    marshalled on every call, and for the hot callees LLVM's inliner leaves as calls (a loop
    over blocks or a fan: the skinning's blend ran 10.5 ms a frame at 100 K output vertices as
    a call, 6.6 inlined). Small leaf functions are left to LLVM's inliner (cheaper to compile).
    cuda_device compiles the same source as a plain CUDA device function: the flag is the CPU's.
    """
    if fn is None:
        return lambda f: device(f, inline=inline)
    # error_model="numpy": no ZeroDivisionError branch on every division (callers guard the
    # divisors that matter)
    compiled = numba.njit(cache=True, nogil=True, error_model="numpy", fastmath=FASTMATH,
                          inline="always" if inline else "never")(fn)
    _typed_without_literals(compiled)
    PHYSICS[f"{fn.__module__}.{fn.__qualname__}"] = compiled
    return compiled


def _typed_without_literals(dispatcher) -> None:
    """Compile ``dispatcher`` for its callers' argument types with constants as plain
    integers and booleans (``Literal[int](2)`` -> ``int64``).

    numba otherwise compiles a physics function once per distinct constant a caller passes
    (``hash4(seed, 2, v, 0)``, ``hash4(seed, 4, …)``: a copy per stream, nine of hash4 in a
    bake), each a full compilation on a new install. The arithmetic is typed the same either
    way (a literal integer unifies to int64), so the code computes the same values."""
    from numba.core import types

    typed = dispatcher.get_call_template

    def get_call_template(args, kws):
        return typed(tuple(types.unliteral(a) for a in args),
                     {k: types.unliteral(v) for k, v in kws.items()})

    dispatcher.get_call_template = get_call_template


def _is_physics(obj) -> bool:
    return isinstance(obj, numba.core.registry.CPUDispatcher) and any(
        obj is d for d in PHYSICS.values()
    )


def retarget(dispatcher, compile_fn, cache: dict):
    """Rebuild ``dispatcher.py_func`` with its physics callees replaced by ``compile_fn`` results.

    Only the names the function's code refers to are looked at; module constants stay as they
    are (numba freezes global scalars into both targets).
    """
    py = dispatcher.py_func
    key = f"{py.__module__}.{py.__qualname__}"
    if key in cache:
        return cache[key]
    globs = dict(py.__globals__)
    for name in py.__code__.co_names:
        obj = globs.get(name)
        if obj is not None and _is_physics(obj):
            globs[name] = retarget(obj, compile_fn, cache)
    cache[key] = compile_fn(clone_function(py, globs))
    return cache[key]


def clone_function(py, globs: dict, qualname: str | None = None):
    """``py`` with the same code over ``globs``; a new ``qualname`` gives numba's on-disk cache
    a file of its own (it names cache files by qualname and line, so two compilations of one
    function with different callees or options would otherwise overwrite each other)."""
    clone = types.FunctionType(py.__code__, globs, py.__name__, py.__defaults__, py.__closure__)
    clone.__qualname__ = qualname or py.__qualname__
    clone.__module__ = py.__module__
    return clone


def cuda_device(dispatcher):
    """The CUDA device-function compilation of a registered physics function.

    Imports numba.cuda only when called: a CPU bake never gets here. Under the CUDA simulator
    (NUMBA_ENABLE_CUDASIM=1) see :func:`_simulated`.
    """
    from numba import config, cuda

    if config.ENABLE_CUDASIM:
        return _simulated(dispatcher)
    return retarget(dispatcher, lambda f: cuda.jit(device=True)(f), _CUDA_CACHE)


def _simulated(dispatcher):
    """The simulator's stand-in for a device function: the CPU compilation of the same source,
    called with the simulator's device arrays unwrapped to the NumPy arrays they hold.

    The simulator runs kernels as Python, and NumPy 2's scalar rules are not numba's (a float32
    times a Python float is float32 in NumPy, float64 on both compiled targets), which would
    move arrival steps and so integer states. Compiled, the physics keeps the arithmetic the
    CUDA target types it with; the launchers (grid-stride loops, grid syncs, serial stages,
    streams, copies) still run in the simulator. tests/test_cuda_ptx.py compiles the physics
    for the real target.
    """
    from numba.cuda.simulator.cudadrv.devicearray import (FakeCUDAArray,
                                                          FakeWithinKernelCUDAArray)

    def host(a):
        if isinstance(a, FakeWithinKernelCUDAArray):
            a = a._item
        return a._ary if isinstance(a, FakeCUDAArray) else a

    def call(*args):
        return dispatcher(*[host(a) for a in args])

    call.__name__ = call.__qualname__ = dispatcher.py_func.__name__
    return call
