"""``warmup()``: compile (or load) every kernel a bake, a preview and an export launch, so a CI
image or a farm node pays the first-run compile once, when it is built, not in its first job.

numba keeps compiled kernels on disk (its cache): beside the installed package's sources
(``__pycache__`` folders) when that folder is writable, else in the user's cache
(``$XDG_CACHE_HOME/numba`` or ``~/.cache/numba``), or wherever ``NUMBA_CACHE_DIR`` names. A
warmup run with the same ``NUMBA_CACHE_DIR`` (and the same burnbake, numba and CPU) as the
later jobs leaves them nothing to compile.

What it runs, on small meshes so only the compile costs time: a bake with every built-in preset
(each preset's options pick their own kernel variants), on a mesh small enough for the serial
twins of the launchers and on one big enough for the parallel ones (burnbake.backends.twins);
then previews of a cache to EXR and PNG. An export (`burnbake export`) launches no numba kernel,
so there is nothing of it to warm.
"""

from __future__ import annotations

import pathlib
import tempfile
import time
from dataclasses import asdict, dataclass, field


@dataclass
class WarmupReport:
    """seconds: the whole warmup; steps: what ran, each {"what", "seconds"}; cache_dir: the
    folder numba cached the step kernel in (None where numba does not say)."""

    seconds: float = 0.0
    steps: list = field(default_factory=list)
    cache_dir: str | None = None

    def to_json(self) -> dict:
        return asdict(self)


def _sphere(path: pathlib.Path, subdivisions: int) -> pathlib.Path:
    import trimesh

    trimesh.creation.icosphere(subdivisions).export(path)
    return path


def warmup(*, log=None, threads: int | None = None) -> WarmupReport:
    """Bake and preview small inputs once, so numba's cache holds every kernel they launch.
    log: called with one line per step; threads: as bake()'s."""
    from burnbake.inputs.preset.loading import builtin_presets
    from burnbake.preview import preview
    from burnbake.run.bake import bake

    from burnbake.base.threads import resolve_threads

    report = WarmupReport()
    t_start = time.perf_counter()
    # the count asked for, or the CPUs' default itself: a bake's default for a small mesh is
    # one thread fewer (run/bake.py), which would leave the parallel launchers cold
    threads = resolve_threads(threads)

    def timed(what, fn):
        t0 = time.perf_counter()
        fn()
        report.steps.append({"what": what, "seconds": time.perf_counter() - t0})
        if log is not None:
            log(f"warmup: {what} ({report.steps[-1]['seconds']:.1f} s)")

    with tempfile.TemporaryDirectory(prefix="burnbake-warmup-") as tmp:
        tmp = pathlib.Path(tmp)
        small = _sphere(tmp / "small.ply", 3)  # 642 vertices: the serial twins
        # 10,242 vertices, over config.PARALLEL_MIN_ITEMS: the parallel launchers
        big = _sphere(tmp / "big.ply", 5)
        for name in builtin_presets():
            timed(f"bake, preset {name}",
                  lambda name=name: bake(small, output=tmp / f"{name}.usdc", preset=name,
                                         frames="1:3", device="cpu", threads=threads))
        timed("bake, a mesh over the parallel threshold",
              lambda: bake(big, output=tmp / "big.usdc", preset="wood", frames="1:2",
                           device="cpu", threads=threads))
        for fmt in ("exr", "png"):
            timed(f"preview to {fmt.upper()}",
                  lambda fmt=fmt: preview(tmp / "wood.usdc", output=tmp / f"pv.####.{fmt}",
                                          frames="2:3", size=(64, 64), threads=threads))
    report.seconds = time.perf_counter() - t_start
    report.cache_dir = cache_folder()
    return report


def cache_folder() -> str | None:
    """Where numba keeps the bake's step kernel (its locator's choice: NUMBA_CACHE_DIR, beside
    the sources, or the user's cache), None where numba does not say (a private attribute)."""
    from burnbake.backends.cpu import steps_kernel

    try:
        return str(steps_kernel._cache._cache_path)
    except AttributeError:
        return None
