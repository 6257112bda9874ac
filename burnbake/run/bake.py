"""``bake()``: a mesh and a preset in, a time-sampled USD cache out (the documented Python API).

The simulation runs on the calling thread (its kernels release the GIL, and one kernel call runs
all of a frame's substeps); frames go through a short queue to a writer thread, so writing the
cache overlaps simulating the next frames. (A writer process was tried: USD's saves then no
longer stall the kernel launches, but on two cores the extra process and the copies through
shared memory cost more than they saved.)
"""

from __future__ import annotations

import contextlib
import math
import os
import pathlib
import queue
import sys
import threading
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from burnbake.base import config, interrupt
from burnbake.base.version import __version__
from burnbake.base.errors import InputError
from burnbake.run.frames import parse_frames
from burnbake.model.build import FrameOutputs, build_model
from burnbake.physics import BURNT, STATE_NAMES
from burnbake.physics.particles import SIZE as P_SIZE
from burnbake.physics.rng import reduce_seed
from burnbake.run.sim import Simulation, lowest_vertex, snap_to_vertices


@dataclass
class BakeReport:
    """What a bake did; ``to_json()`` is what ``burnbake bake --json`` prints."""

    output: str
    source: str
    preset: str
    preset_hash: str
    inputs_hash: str
    seed: int
    device: str
    start_frame: int
    end_frame: int
    fps: float
    substeps: int
    steps: int
    vertices: int
    faces: int
    blocks: int
    output_vertices: int = 0
    topology: str = "constant"
    blocks_removed: int = 0
    fire_count: int = 0
    smoke_count: int = 0
    fire_live_max: int = 0
    smoke_live_max: int = 0
    sources: list = field(default_factory=list)
    estimated_bytes: int = 0
    seconds: float = 0.0
    prepare_seconds: float = 0.0  # everything before the first frame: load + compile_seconds
    load_seconds: float = 0.0  # the preset and the mesh read
    compile_seconds: float = 0.0  # the model built, the kernels compiled or loaded, frame 1 out
    compiled: bool = False  # kernels were compiled (a cold numba cache), not loaded
    simulate_seconds: float = 0.0  # the simulation steps alone
    frame_seconds: float = 0.0  # the frames' outputs (normals, colours, skinning, particles);
    # 0 on CUDA, where they overlap the steps and count in simulate_seconds
    steps_per_second: float = 0.0  # steps / simulate_seconds: compile and load excluded
    burnt_fraction: float = 0.0
    state_fractions: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)
    bytes_to_device: int = 0  # host → device traffic (CUDA), model and state included
    bytes_to_host: int = 0  # device → host: the frames and the summary (CUDA)
    threads: int = 0

    def to_json(self) -> dict:
        return asdict(self)


def _phase(progress, name: str, **info) -> None:
    """Tell ``progress`` what the bake is doing, if it listens (an object with .phase()):
    "load", then "compile" (kernels not in numba's cache: the first run) or "prepare", then
    "bake" (frames follow), then "finish" (the last frames written, the file committed)."""
    listen = getattr(progress, "phase", None)
    if listen is not None:
        listen(name, **info)


# tests: called on the writer thread as writer_hook(thread, frame) before each frame is written
# (a signal sent at an exact moment of the commit: tests/test_faults.py)
writer_hook = None


class _WriterThread:
    """Feeds frames to a CacheWriter on its own thread; errors surface on the next put/finish.

    The CacheWriter is only ever touched by this thread until finish() or cancel() has seen it
    end, so closing or aborting the writer afterwards never races a frame being written. The
    end is its own Event, not Thread.is_alive(): on Python < 3.13 a signal that interrupts
    Thread.join() marks a thread that still runs as stopped, and aborting then dropped the
    layer under the frame being written (a USD abort, exit 134).
    """

    def __init__(self, writer):
        self.writer = writer
        self.queue: queue.Queue = queue.Queue(maxsize=config.WRITER_QUEUE_FRAMES)
        self.error: BaseException | None = None
        self.cancelled = False
        self.writing = False  # a frame in hand (busy: that, or one queued)
        self.done = threading.Event()
        self.thread = threading.Thread(target=self._run, name="burnbake-writer", daemon=True)
        self.thread.start()

    @property
    def running(self) -> bool:
        return not self.done.is_set()

    @property
    def busy(self) -> bool:
        """Writing a frame, or one is waiting: the writer wants a core now."""
        return self.writing or not self.queue.empty()

    def _run(self):
        try:
            while True:
                item = self.queue.get()
                if item is None:
                    return
                if self.error is not None or self.cancelled:
                    continue  # drain after a failure or a cancel
                try:
                    frame, arrays = item
                    self.writing = True
                    if writer_hook is not None:
                        writer_hook(self, frame)
                    self.writer.write_frame(frame, **arrays)
                except BaseException as e:  # handed to the simulating thread
                    self.error = e
                finally:
                    self.writing = False
        finally:
            self.done.set()

    def put(self, frame, arrays):
        if self.error is not None:
            raise self.error
        self.queue.put((frame, arrays))

    def finish(self):
        self.queue.put(None)
        self.done.wait()  # a signal here raises, and cancel() then waits for the frame in hand
        self.thread.join()
        if self.error is not None:
            raise self.error

    def cancel(self):
        """Stop writing (the bake failed or was interrupted) and wait for the thread to end.
        Signals cannot stop this wait: a second one never raises (burnbake.base.interrupt)."""
        self.cancelled = True
        while self.running:
            try:
                self.queue.put(None, timeout=0.05)  # the thread drains what is queued
                break
            except queue.Full:
                continue
        self.done.wait()
        self.thread.join()


def _live(pool: dict | None) -> int:
    """Live particles in a pool's frame dict (0 for no pool)."""
    return 0 if pool is None else len(pool["ids"]) - len(pool["invisible_ids"])


def prepare(rest_mesh, the_preset, backend, *, fps: float, substeps: int, seed: int, ignite=(),
            up_axis: str = "Y", before_kernels=None):
    """Refine, resolve the preset, build the Model and a Simulation with its heat sources.

    ignite: absolute points (snapped to vertices); default: the preset's sources, else the
    lowest vertex along up. before_kernels: called with the refined mesh once the inputs are
    checked (refinement, regions), before the first kernel is launched (compiled on a cold
    cache).
    Returns (model, simulation).
    """
    from burnbake.inputs.mesh import refine
    from burnbake.model.params import refine_length, resolve

    seed = reduce_seed(seed)
    max_edge = refine_length(the_preset, rest_mesh)
    if max_edge is not None:
        rest_mesh = refine(rest_mesh, max_edge)
    params = resolve(the_preset, rest_mesh, fps=fps, substeps=substeps)
    if before_kernels is not None:
        before_kernels(rest_mesh)
    model = build_model(rest_mesh, params, seed=seed, up_axis=up_axis, theta_fn=backend.theta,
                        noise_fn=backend.look_noise)
    points = [np.asarray(p, np.float64) for p in ignite] if ignite else list(params.sources)
    sources = snap_to_vertices(model.rest, points) if points else [lowest_vertex(model.rest, model.up)]
    sim = Simulation(
        model, backend, ignite=sources, spread=params.spread, metric=params.metric,
        spawn_interval=params.spawn_interval, min_spacing=params.min_spacing,
        max_sources=params.max_sources,
    )
    return model, sim


def _free_bytes(folder: pathlib.Path) -> int:
    st = os.statvfs(folder)
    return st.f_bavail * st.f_frsize


def bake(mesh, *, output, preset="wood", frames="1:240", fps: float = 24.0,
         substeps: int | None = None, seed: int = 0, ignite=(), overrides=(),
         device: str = "auto", up_axis: str = "Y", meters_per_unit: float = 1.0,
         progress=None, quiet: bool = True, wait: bool = False,
         crease_angle: float | None = None, threads: int | None = None) -> BakeReport:
    """Burn ``mesh`` (a path trimesh reads) with ``preset`` (a built-in name or a YAML path) and
    write a USD cache to ``output`` (.usdc).

    frames: 'START:END' or (start, end), inclusive; frame START is the state at t = 0 and each
    later frame is ``substeps`` steps of 1 / (fps · substeps) s. ignite: absolute points (x, y, z)
    snapped to the nearest vertex (default: the preset's sources, else the lowest vertex along
    up). overrides: 'key.path=value' strings applied to the preset. progress: called as
    progress(done_frames, total_frames, steps, seconds) after each frame; if it also has a
    phase(name, **info) method, that is called as each phase starts (see _phase). seed: any
    integer (rng.reduce_seed). wait: when another bake holds the target's lock, wait for it
    (else TargetBusy, a BurnbakeError naming it). crease_angle: degrees, the preset's
    look.crease_angle when None (edges sharper keep hard normals). threads: numba threads for
    the kernels (default: BURNBAKE_THREADS, else the CPUs this process may use, see
    burnbake.base.threads; for a mesh under config.WRITER_CORE_VERTICES vertices one fewer,
    the writer thread's core).
    Raises InputError for bad input (nothing is written), including a cache estimated larger
    than the free space of its file system, and BurnbakeError if the bake fails.
    """
    from burnbake.backends import select_backend
    from burnbake.outputs.usd import check_target
    from burnbake.outputs.usd.target import refuse_if_busy
    from burnbake.inputs.mesh import load_mesh
    from burnbake.inputs.preset import load_preset, preset_warnings
    from burnbake.base.memory import check_address_space
    from burnbake.base.threads import apply_threads, asked_for, resolve_threads

    t_start = time.perf_counter()
    clamped: list[str] = []  # a thread count above the CPUs: the report's first warning
    # under ulimit -v a bake segfaulted once numba's pool started: refuse it in one line first
    check_address_space(resolve_threads(threads))
    by_default = not asked_for(threads)
    threads = apply_threads(threads, warn=clamped.append)
    start, end = parse_frames(frames)
    _check_stage_numbers(fps, up_axis, meters_per_unit)
    seed = reduce_seed(seed)
    mesh_path = pathlib.Path(mesh)
    folder = check_target(output).parent
    if not wait:  # another bake of this target: fail now, not after loading (else wait below)
        _say_removed(refuse_if_busy(output), quiet)
    backend = select_backend(device, quiet=True)
    overrides = _with_crease_angle(overrides, crease_angle)
    _phase(progress, "load", mesh=str(mesh_path))
    the_preset = load_preset(preset, overrides)
    substeps = int(substeps if substeps is not None else the_preset.substeps)
    if not 1 <= substeps <= 64:
        raise InputError("--substeps", f"expected an integer in [1, 64], got {substeps}")

    rest_mesh = load_mesh(mesh_path, up_axis=up_axis, count=False)
    interrupt.checkpoint()
    warnings = clamped + list(preset_warnings(the_preset, rest_mesh))
    compiled_before = getattr(backend, "kernels_compiled", lambda: 0)()
    t_load = t_start

    def kernels_next(refined):  # the inputs are checked: the rest compiles (or loads) them
        nonlocal t_load, threads
        t_load = time.perf_counter()
        if by_default and backend.name == "cpu":  # before the kernels' variants are picked
            threads = _writer_core(threads, len(refined.vertices))
        cached = getattr(backend, "kernels_cached", lambda sizes: None)(
            _kernel_sizes(the_preset, refined))
        _phase(progress, "prepare" if cached else "compile", cached=cached)

    model, sim = prepare(rest_mesh, the_preset, backend, fps=fps, substeps=substeps, seed=seed,
                         ignite=ignite, up_axis=up_axis, before_kernels=kernels_next)
    interrupt.checkpoint()
    # every kernel compiled (or loaded) now, and frame 1 out: the frame loop times the bake alone
    sim.warm()
    first = sim.outputs()
    interrupt.checkpoint()
    report, metadata = _new_report(
        output, mesh_path, rest_mesh, the_preset, model, sim, backend, frames=(start, end),
        fps=fps, substeps=substeps, seed=seed, ignite=ignite, up_axis=up_axis,
        meters_per_unit=meters_per_unit, warnings=warnings, threads=threads)
    report.load_seconds = t_load - t_start
    report.compile_seconds = time.perf_counter() - t_load
    report.compiled = getattr(backend, "kernels_compiled", lambda: 0)() > compiled_before
    _check_space(report, model, the_preset, folder, quiet)

    if device == "auto" and not quiet:
        print(f"burnbake: device auto: using {backend.summary}", file=sys.stderr)
    writer = _open_writer(report, model, the_preset, metadata, up_axis=up_axis,
                          meters_per_unit=meters_per_unit, wait=wait, quiet=quiet)
    _say_removed(writer.removed, quiet)
    report.prepare_seconds = time.perf_counter() - t_start
    total = end - start + 1
    _phase(progress, "bake", total=total, steps_per_frame=substeps)
    t_sim, t_frames = _write_frames(sim, writer, first, report, progress, t_start)
    _summarise(report, sim, model, backend, t_sim, t_frames, t_start)
    return report


def _writer_core(threads: int, vertices: int) -> int:
    """The default thread count for a mesh of ``vertices``: under config.WRITER_CORE_VERTICES
    one fewer than ``threads`` (at least 1), so the kernels and the writer thread each have a
    core; set on this thread for numba, which picks the kernels' variants by it. The caches do
    not depend on it (every element is written by its own iteration alone)."""
    if threads <= 1 or vertices >= config.WRITER_CORE_VERTICES:
        return threads
    import numba

    numba.set_num_threads(threads - 1)
    return threads - 1


def _kernel_sizes(the_preset, refined) -> tuple[int, int, int, int]:
    """(vertices, blocks, fire, smoke) as the model will have them, before it is built: what
    picks the steps kernel's variant. Blocks: the preset's cells (an upper bound: empty ones
    are dropped), or its block_size's along the diagonal, capped as the model caps them."""
    st, pool = the_preset.structure, the_preset.particles
    if not st.enabled:
        blocks = 0
    elif st.blocks is not None:
        blocks = int(np.prod(st.blocks))
    else:
        size = st.block_size if the_preset.units == "absolute" else st.block_size * refined.diagonal
        # the smallest block_size (5e-324) underflows to 0 or divides to inf: the cap, as the
        # model's grid_dims caps it (int(inf) raised OverflowError)
        cells = refined.diagonal / size if size > 0 else math.inf
        blocks = int(min(config.MAX_BLOCK_CELLS, max(1.0, cells))) ** 3
    return len(refined.vertices), blocks, pool.fire.count, pool.smoke.count


def _check_stage_numbers(fps, up_axis, meters_per_unit) -> None:
    """The bake's own numbers (the preset checks its): fps in its range, the up axis, the
    units. fps sets the step, 1 / (fps · substeps): 1e-300 made it 1e300 s and the cache NaN,
    1e308 made it 0."""
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
        raise InputError("--fps", f"expected a finite number > 0, got {fps}")
    if not config.MIN_FPS <= fps <= config.MAX_FPS:
        raise InputError("--fps", f"expected frames per second in [{config.MIN_FPS:g}, "
                                  f"{config.MAX_FPS:g}], got {fps:g}")
    if up_axis not in ("Y", "Z"):
        raise InputError("--up-axis", f"expected Y or Z, got {up_axis!r}")
    if not (math.isfinite(meters_per_unit) and meters_per_unit > 0):
        raise InputError("--meters-per-unit",
                         f"expected a finite number > 0, got {meters_per_unit}")


def _with_crease_angle(overrides, crease_angle):
    """--crease-angle as the look.crease_angle override it stands for (checked here, to name
    the flag)."""
    if crease_angle is None:
        return overrides
    if not (isinstance(crease_angle, (int, float)) and 0.0 <= crease_angle <= 180.0):
        raise InputError("--crease-angle", f"expected degrees in [0, 180], got {crease_angle}")
    return list(overrides) + [f"look.crease_angle={float(crease_angle)!r}"]


def _new_report(output, mesh_path, rest_mesh, the_preset, model, sim, backend, *, frames, fps,
                substeps, seed, ignite, up_axis, meters_per_unit, warnings, threads):
    """The report before the frames (what is known once the model is built) and the cache's
    metadata: (BakeReport, metadata dict)."""
    from burnbake.run.cachekey import inputs_key

    start, end = frames
    sources = [v for v, _ in sim.state.sources]
    inputs_hash = inputs_key(mesh_path, the_preset.hash(), frames=(start, end), fps=fps,
                             substeps=substeps, seed=seed, ignite=ignite, up_axis=up_axis,
                             meters_per_unit=meters_per_unit)
    metadata = {
        "burnbake": {
            "version": __version__,
            "preset": the_preset.name,
            "preset_hash": the_preset.hash(),
            "inputs_hash": inputs_hash,
            "seed": int(seed),
            "source": rest_mesh.source,
            "vertices": model.vertex_count,
            "substeps": substeps,
            "units": the_preset.units,
            "diagonal": float(model.diagonal),
            "ignite": ",".join(str(v) for v in sources),
        }
    }
    report = BakeReport(
        output=str(output), source=rest_mesh.source, preset=the_preset.name,
        preset_hash=the_preset.hash(), inputs_hash=inputs_hash, seed=int(seed),
        device=backend.name, start_frame=start, end_frame=end, fps=float(fps),
        substeps=substeps, steps=0, vertices=model.vertex_count, faces=model.face_count,
        blocks=model.blocks.count if model.structure else 0, sources=[], warnings=warnings,
        output_vertices=model.topology.vertex_count,
        topology="varying" if model.topology.mode == "varying" else "constant",
        fire_count=model.particles.fire_count, smoke_count=model.particles.smoke_count,
        threads=threads,
    )
    return report, metadata


def _check_space(report, model, the_preset, folder, quiet: bool) -> None:
    """Estimate the cache (report.estimated_bytes) and refuse one larger than the free space."""
    from burnbake.outputs.usd.scene import cache_bytes
    from burnbake.outputs.usd.target import size_text

    start, end = report.start_frame, report.end_frame
    total = end - start + 1
    frame_bytes, report.estimated_bytes = cache_bytes(
        frames=total, vertices=model.topology.vertex_count, faces=len(model.topology.faces),
        uv=model.face_uv is not None, topology=report.topology,
        blocks=model.blocks.count if model.structure else 0,
        fire=report.fire_count, smoke=report.smoke_count, primvars=the_preset.cache.primvars,
        velocities=the_preset.cache.velocities, particle_schema=the_preset.particles.schema)
    if pathlib.Path(report.output).suffix.lower() == ".usda":
        # the text export: numbers as text take up to TEXT_BYTES_PER_BYTE times their binary
        # size, and it is written beside the crate it is exported from (both on disk at once)
        frame_bytes = int(frame_bytes * (1 + config.TEXT_BYTES_PER_BYTE))
        report.estimated_bytes = int(report.estimated_bytes * (1 + config.TEXT_BYTES_PER_BYTE))
    free = _free_bytes(folder)
    if report.estimated_bytes > free:
        raise InputError("--frames", (
            f"{start}:{end} is {total:,} frames of about {size_text(frame_bytes)}, "
            f"{size_text(report.estimated_bytes)} in all; expected a cache that fits the "
            f"{size_text(free)} free in {folder}"))
    if not quiet:
        print(f"burnbake: will write up to about {size_text(report.estimated_bytes)} "
              f"({total:,} frames) to {report.output}", file=sys.stderr)


def _open_writer(report, model, the_preset, metadata, *, up_axis, meters_per_unit, wait: bool,
                 quiet: bool):
    """The CacheWriter of the report's output (it takes the target's lock, waiting if asked)."""
    from burnbake.outputs.usd import BlocksSpec, CacheWriter, ParticleSpec

    output = report.output
    blocks = None
    if model.structure:
        g = model.blocks
        blocks = BlocksSpec(midpoints=g.midpoint.astype(np.float32),
                            scales=np.tile(g.cell.astype(np.float32), (g.count, 1)),
                            ids=np.arange(g.count, dtype=np.int64),
                            color=tuple(float(c) for c in model.guide_color))
    return CacheWriter(
        output, faces=model.topology.faces, face_uv=model.face_uv, fps=report.fps,
        start_frame=report.start_frame, end_frame=report.end_frame, up_axis=up_axis,
        meters_per_unit=meters_per_unit, metadata=metadata,
        roughness=the_preset.look.roughness, topology=report.topology, blocks=blocks,
        fire=ParticleSpec(model.particles.fire_count, float(model.particles.fire[P_SIZE])),
        smoke=ParticleSpec(model.particles.smoke_count, float(model.particles.smoke[P_SIZE])),
        particle_schema=the_preset.particles.schema, primvars=the_preset.cache.primvars,
        velocities=the_preset.cache.velocities,
        wait=wait, on_wait=None if quiet else (
            lambda holder: print(f"burnbake: waiting for {holder}, which is writing {output}",
                                 file=sys.stderr)),
    )


def _beside(thread, threads: int):
    """The kernels' threads cap while the writer thread is busy: one core left to it. On two
    cores, two kernel threads beside the writer made every parallel region wait for the
    thread the writer displaced (a bake's steps ran slower on two threads than on one)."""
    from burnbake.backends.twins import cap_threads

    busy = threads > 1 and thread.busy
    return cap_threads(threads - 1) if busy else contextlib.nullcontext()


def _write_frames(sim, writer, first, report, progress, t_start):
    """Simulate and hand every frame to a writer thread, then commit the cache (or abort it:
    nothing is left behind); the kernels run on one thread fewer while the writer is busy
    (_beside). Returns (simulate seconds, frame-output seconds)."""
    start, substeps = report.start_frame, report.substeps
    total = report.end_frame - start + 1
    t_sim = t_frames = 0.0
    timing = getattr(progress, "timing", None)
    thread = _WriterThread(writer)
    threads = max(1, int(report.threads or 1))
    try:
        # fresh arrays each frame (the writer thread still holds the previous ones); frame
        # i + 1's steps are launched before frame i is collected, so on a GPU they run while
        # frame i's outputs come back (frame START's came out before the loop)
        collect = lambda: first  # noqa: E731
        for i in range(total):
            interrupt.checkpoint()
            t0 = time.perf_counter()
            if i + 1 < total:
                with _beside(thread, threads):
                    sim.advance(substeps)
            t1 = time.perf_counter()
            data = collect()
            if i + 1 < total:
                with _beside(thread, threads):
                    collect = sim.request_outputs()
            out = data.mesh
            t_sim += t1 - t0
            t_frames += time.perf_counter() - t1
            thread.put(start + i, dict(points=out.points, normals=out.normals,
                                       colors=out.colors, emission=out.emission,
                                       temperature=out.temperature,
                                       char=out.char, state=out.state, faces=data.faces,
                                       face_ids=data.face_ids, blocks=data.blocks,
                                       fire=data.fire, smoke=data.smoke))
            report.fire_live_max = max(report.fire_live_max, _live(data.fire))
            report.smoke_live_max = max(report.smoke_live_max, _live(data.smoke))
            if timing is not None:  # the simulation's own seconds, the writer's backlog
                timing(t_sim, thread.queue.qsize())
            if progress is not None:
                progress(i + 1, total, substeps * i, time.perf_counter() - t_start)
        _phase(progress, "finish", output=report.output)
        thread.finish()
        writer.close()
    except BaseException:
        if thread.running:
            thread.cancel()
        writer.abort()  # nothing is left behind
        raise
    return t_sim, t_frames


def _summarise(report, sim, model, backend, t_sim, t_frames, t_start) -> None:
    """The report's closing figures: states, removed blocks, steps, rates, traffic."""
    backend.to_host(sim.state)  # the device's state, for the summary below
    # states over the welded vertices (output copies would count split vertices twice)
    welded_state = sim.frame(FrameOutputs.empty(model.vertex_count)).state
    counts = np.bincount(welded_state, minlength=len(STATE_NAMES)) / max(1, model.vertex_count)
    report.blocks_removed = int(sim.state.removed().sum()) if model.structure else 0
    report.steps = sim.state.step
    report.sources = [list(s) for s in sim.state.sources]
    report.seconds = time.perf_counter() - t_start
    if getattr(backend, "asynchronous", False):
        # the host launches a GPU's steps and waits for them with the frames: one figure
        t_sim, t_frames = t_sim + t_frames, 0.0
    report.simulate_seconds = t_sim
    report.frame_seconds = t_frames
    report.steps_per_second = sim.state.step / t_sim if t_sim > 0 else 0.0
    if getattr(backend, "fused_problem", None):
        report.warnings.append(f"the fused CUDA step kernel is unavailable here "
                               f"({backend.fused_problem}); each step ran as one launch per pass")
    report.bytes_to_device = int(getattr(backend, "bytes_to_device", 0))
    report.bytes_to_host = int(getattr(backend, "bytes_to_host", 0))
    report.burnt_fraction = float(counts[BURNT])
    report.state_fractions = {name: float(c) for name, c in zip(STATE_NAMES, counts)}


def _say_removed(removed, quiet: bool) -> None:
    from burnbake.outputs.usd.target import removed_lines

    for line in () if quiet else removed_lines(removed):
        print(f"burnbake: {line}", file=sys.stderr)
