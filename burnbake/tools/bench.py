"""``burnbake bench``: the kernels and a whole bake, measured (never asserted in tests).

Cases (full / --quick):
- kernel step on the bunny (../shared/models/bunny.ply) and on a geodesic sphere of ~1 M
  vertices (100 K with --quick), every vertex BURNING (the worst case): steps/s,
  vertex-updates/s, the ratio to the NumPy oracle's step and to a bandwidth floor (a numba
  parallel pass that reads and writes as many bytes as the step must);
- a whole bake of a ~100 K-vertex sphere, 240 frames (24 with --quick), against writing the
  same arrays through the same USD writer with no simulation;
- blocks on and off half way through a bake (steps/s, frame outputs);
- the paper's scene: the bunny with 3000 fire and 1800 smoke particles, the whole step and
  each of its stages (vertices, blocks, particles) timed on its own;
- `burnbake preview` of that scene at 512x512: per frame the read through pxr, the render and
  the EXR encode, and whole previews to EXR and PNG (frames per second);
- support (pieces resting, breaking, falling) late in a wood bake of the bunny, on and off;
- a warm 1-frame bake as a subprocess of the installed command (wall time);
- threads: the paper's scene and a mid-size bake on 1..N threads, alone and beside a busy
  process (a CPU-bound subprocess, bounded in time and killed after each column).
"""

from __future__ import annotations

import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
import time

import numba
import numpy as np
from numba import prange

from burnbake.physics.particles import keep_outside


GOALS = {
    "vs_numpy": 30.0,  # ≥ 30 × the NumPy step
    "updates_per_s_1m": 50e6,  # ≥ 50 M vertex-updates/s at 1 M vertices on 2 cores
    "bake_vs_write": 1.3,  # whole bake ≤ 1.3 × write-only
    "warm_1_frame_s": 2.0,  # warm 1-frame bake ≤ 2 s wall
    "scene_steps_per_s": 2000.0,  # the paper's bunny scene, whole step, ≥ 2000 steps/s
    "preview_fps": 30.0,  # burnbake preview of the bunny scene at 512x512, ≥ 30 frames/s
}


def geodesic_sphere(frequency: int):
    """A unit geodesic sphere: each icosahedron face cut into frequency² triangles, projected.

    Returns (vertices (V, 3) float64, faces (F, 3) int32), V = 10 frequency² + 2.
    """
    import trimesh

    from burnbake.inputs.mesh import weld

    ico = trimesh.creation.icosahedron()
    n = int(frequency)
    ii, jj = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
    keep = ii + jj <= n
    i, j = ii[keep], jj[keep]
    index = -np.ones((n + 1, n + 1), np.int64)
    index[i, j] = np.arange(len(i))
    # two triangles per lattice cell where they fit, counter-clockwise like the parent face
    a0, b0 = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    up = a0 + b0 <= n - 1
    dn = a0 + b0 <= n - 2
    tri_up = np.stack([index[a0[up], b0[up]], index[a0[up] + 1, b0[up]], index[a0[up], b0[up] + 1]], 1)
    tri_dn = np.stack([index[a0[dn] + 1, b0[dn]], index[a0[dn] + 1, b0[dn] + 1],
                       index[a0[dn], b0[dn] + 1]], 1)
    local = np.concatenate([tri_up, tri_dn])
    verts, faces = [], []
    for k, (a, b, c) in enumerate(ico.faces):
        pa, pb, pc = ico.vertices[a], ico.vertices[b], ico.vertices[c]
        p = pa + (i[:, None] / n) * (pb - pa) + (j[:, None] / n) * (pc - pa)
        verts.append(p / np.linalg.norm(p, axis=1, keepdims=True))
        faces.append(local + k * len(i))
    v, f = weld(np.concatenate(verts), np.concatenate(faces).astype(np.int32), 1e-9)
    return v, f


@numba.njit(parallel=True, cache=True, nogil=True)
def _floor_kernel(src, dst, ratio):
    # each output word is the sum of `ratio` input words: reads src once, writes dst once
    for j in prange(dst.shape[0]):
        acc = np.float32(0.0)
        base = j * ratio
        for k in range(ratio):
            acc += src[base + k]
        dst[j] = acc


def _step_bytes(model) -> tuple[int, int]:
    """Bytes one step must read and write at least once (every vertex BURNING)."""
    V = model.vertex_count
    read = (model.rest.nbytes  # positions in
            + 4 * V * 4  # L, heat_step, L0, vertex_block
            + model.meltability.nbytes + model.fan_ptr.nbytes
            + model.fan_a.nbytes + model.fan_c.nbytes)
    write = model.rest.nbytes + 4 * V  # positions out, L
    return read, write


def _best(fn, repeats: int, min_seconds: float = 0.2) -> float:
    """Best-of-`repeats` seconds per call, each timing at least `min_seconds` of calls."""
    fn()  # warm (compile, caches)
    best = float("inf")
    for _ in range(repeats):
        calls, t0 = 0, time.perf_counter()
        while True:
            fn()
            calls += 1
            elapsed = time.perf_counter() - t0
            if elapsed >= min_seconds:
                break
        best = min(best, elapsed / calls)
    return best


def stage_times(backend, model, state, restore, time_ms) -> dict:
    """Milliseconds of one step's stages, each on its own from the state the earlier ones leave
    (vertices_ms, blocks_ms, particles_ms, their sum stages_ms), and of the whole step
    (step_ms), each timed by time_ms(fn, before) from restore()'s state: the CPU's and the CUDA
    bench's split of the paper's scene."""
    stages = [("vertices", backend.vertex_stage), ("blocks", backend.blocks_stage),
              ("particles", backend.particles_stage)]
    out = {}
    for i, (label, stage) in enumerate(stages):
        def before(earlier=stages[:i]):
            restore()
            for _, run in earlier:
                run(model, state)

        out[f"{label}_ms"] = time_ms(lambda: stage(model, state), before)
    out["stages_ms"] = sum(out[f"{label}_ms"] for label, _ in stages)
    out["step_ms"] = time_ms(lambda: backend.step(model, state), restore)
    return out


def _kernel_time(fn, before, repeats: int, min_seconds: float = 0.2) -> float:
    """Best-of-`repeats` seconds per call of ``fn`` alone: ``before()`` (the state it starts
    from) runs before every call and is not timed, so nothing is measured by subtraction."""
    before()
    fn()  # warm (compile, caches)
    best = float("inf")
    for _ in range(repeats):
        calls, spent = 0, 0.0
        while spent < min_seconds:
            before()
            t0 = time.perf_counter()
            fn()
            spent += time.perf_counter() - t0
            calls += 1
        best = min(best, spent / calls)
    return best


def _mid_bake(model, state) -> None:
    """Put the state where a default bake is half way: half the vertices heated, each with the
    fuel it would have left (L falls by one per step from ignition)."""
    n = int(np.median(state.heat_step))
    burnt_steps = np.clip(n - (state.heat_step.astype(np.int64) + model.delay), 0, None)
    state.L[:] = np.clip(model.L0 - burnt_steps, 0, None).astype(np.int32)
    state.step = n


def bench_kernel(name, rest_mesh, *, repeats=3, log=print, mid_bake=False) -> dict:
    """Kernel step against the NumPy oracle and the bandwidth floor: every vertex BURNING (the
    worst case), or with ``mid_bake`` the state half way through a default wood bake. Blocks
    are off here (the oracle's step has none); bench_blocks measures what they add."""
    from burnbake.backends.cpu import CpuBackend
    from burnbake.run.bake import prepare
    from burnbake.inputs.preset import load_preset
    from burnbake.tools.oracles.steps import reference_step

    backend = CpuBackend()
    overrides = ["refine.max_edge=null", "heat.spread=single", "structure.enabled=false",
                 "particles.fire.count=0", "particles.smoke.count=0"]
    if not mid_bake:
        overrides += ["burn.burn_time=100000", "burn.ignition_delay=0"]
    preset = load_preset("wood", overrides)
    model, sim = prepare(rest_mesh, preset, backend, fps=24.0, substeps=2, seed=0)
    state = sim.state
    if mid_bake:
        _mid_bake(model, state)
    else:
        state.heat_step[:] = 0  # everything inside the boundary and burning from step 1
    burning = float(np.mean(sim.burning_mask()))
    V = model.vertex_count
    log(f"bench {name}: {V:,} vertices, {model.face_count:,} triangles, {burning:.0%} burning")
    n = state.step
    L_saved = state.L.copy()

    def reset():
        # the same step every time, so a repeated measurement does not drift into a burnt mesh
        state.step = n
        np.copyto(state.L, L_saved)

    # one step a call, the reset before it untimed
    t_step = _kernel_time(lambda: backend.step(model, state), reset, repeats)
    state.step = n
    t_ref = _best(lambda: reference_step(model, state.pos, state.L, state.heat_step, n,
                                         state.drop),
                  1 if V > 200_000 else repeats, min_seconds=0.0)
    read, write = _step_bytes(model)
    ratio = max(1, int(round(read / write)))
    src = np.ones(write // 4 * ratio, np.float32)
    dst = np.empty(write // 4, np.float32)
    t_floor = _best(lambda: _floor_kernel(src, dst, ratio), repeats)
    return {
        "case": name, "vertices": V, "triangles": model.face_count, "burning": burning,
        "step_ms": t_step * 1e3, "steps_per_s": 1.0 / t_step,
        "vertex_updates_per_s": V / t_step,
        "numpy_step_ms": t_ref * 1e3, "vs_numpy": t_ref / t_step,
        "floor_ms": t_floor * 1e3, "bytes_per_step": read + write,
        "vs_floor": t_step / t_floor,
    }


def bench_blocks(name, rest_mesh, *, repeats=3, log=print) -> dict:
    """Steps/s and frame-output time half way through a default wood bake, blocks off and on
    (particles off in both: bench_scene measures them).

    On: the blocks' counts, turns and removal test every step (MODEL §5–6), and the skinning
    onto the split output mesh every frame. The state is reset before each timed step, so
    every repeat sees the same vertices burn out.
    """
    from burnbake.backends.cpu import CpuBackend
    from burnbake.run.bake import prepare
    from burnbake.inputs.preset import load_preset

    backend = CpuBackend()
    out = {"case": name}
    for label, on in (("off", False), ("on", True)):
        preset = load_preset("wood", ["refine.max_edge=null", "heat.spread=single",
                                      "particles.fire.count=0", "particles.smoke.count=0",
                                      f"structure.enabled={'true' if on else 'false'}"])
        model, sim = prepare(rest_mesh, preset, backend, fps=24.0, substeps=2, seed=0)
        state = sim.state
        _mid_bake(model, state)
        n = state.step
        saved = _state_arrays(state)

        def reset():
            state.step = n
            for k, a in saved.items():
                np.copyto(getattr(state, k), a)

        t_step = _kernel_time(lambda: backend.step(model, state), reset, repeats)
        reset()
        backend.step(model, state, 8)  # a few steps in, so some blocks have turned
        t_frame = _best(sim.outputs, repeats)
        out[f"step_ms_{label}"] = t_step * 1e3
        out[f"frame_ms_{label}"] = t_frame * 1e3
        out["vertices"] = model.vertex_count
        if on:
            out["blocks"] = model.block_count
            out["output_vertices"] = model.topology.vertex_count
    out["step_overhead"] = out["step_ms_on"] / out["step_ms_off"] - 1.0
    log(f"bench blocks {name}: {out['step_ms_off']:.3f} ms off, {out['step_ms_on']:.3f} ms on")
    return out


def _state_arrays(state) -> dict:
    """Copies of every array a State holds (what a timed step changes and a restore puts back)."""
    return {k: v.copy() for k, v in vars(state).items() if isinstance(v, np.ndarray)}


def bench_scene(name, rest_mesh, *, steps_in: int = 120, repeats=5, log=print) -> dict:
    """The paper's scene: a wood bake of ``rest_mesh`` ignited at its base, ``steps_in`` steps
    in (the bunny: ~60% of it burning, the pools full). Each stage's kernels are timed on their
    own from the same saved state (the stages before it run untimed first): vertices (heat,
    burn, internal deformation), blocks (tally, turns, removal), particles (block transforms,
    3000 fire and 1800 smoke); then the whole fused step, also timed directly.
    """
    from burnbake.backends.cpu import CpuBackend
    from burnbake.run.bake import prepare
    from burnbake.inputs.preset import load_preset

    backend = CpuBackend()
    model, sim = prepare(rest_mesh, load_preset("wood", ["refine.max_edge=null"]), backend,
                         fps=24.0, substeps=2, seed=0)
    sim.advance(steps_in)
    state = sim.state
    saved = _state_arrays(state)
    pools = state.pools.copy()
    n = state.step

    def restore():
        for k, a in saved.items():
            np.copyto(getattr(state, k), a)
        for a, b in zip(state.pools.arrays(), pools.arrays()):
            np.copyto(a, b)
        state.step = n

    out = {"case": name, "steps_in": steps_in}
    out.update(stage_times(backend, model, state, restore,
                           lambda fn, before: _kernel_time(fn, before, repeats) * 1e3))
    restore()
    out["fire_live"] = int(pools.fire.alive.sum())
    out["smoke_live"] = int(pools.smoke.alive.sum())
    out["fire_count"] = model.particles.fire_count
    out["smoke_count"] = model.particles.smoke_count
    out["vertices"] = model.vertex_count
    out["triangles"] = model.face_count
    out["burning"] = float(np.mean(sim.burning_mask()))
    out["frame_ms"] = _best(sim.outputs, repeats) * 1e3
    out.update(_look_costs(model, sim, backend, repeats))
    out["steps_per_s"] = 1e3 / out["step_ms"]
    log(f"bench scene {name}: {out['step_ms']:.3f} ms a whole step")
    return out


@numba.njit(parallel=True, cache=True, nogil=True)
def _inside_kernel(n, pos, vel, alive, death, params, up, sdf, sdims, to_voxel, voxel_block,
                   removed_step, mats, lookup, dims, to_grid, rest, vpos, voxel_vertex, site):
    # the particles' inside test alone, over the live slots (as move_slot runs it)
    for i in prange(pos.shape[0]):
        if alive[i]:
            keep_outside(i, n, pos, vel, alive, death, params, up, sdf, sdims, to_voxel,
                         voxel_block, removed_step, mats, lookup, dims, to_grid, rest, vpos,
                         voxel_vertex, site[i])


def _look_costs(model, sim, backend, repeats) -> dict:
    """What the look's work costs (issue 9), in ms: per step, the particles' inside test (over
    both pools' live slots) and the emitting-area pass; per frame, the surface's albedo and
    glow (the welded frame pass), the creased normals (the output pass) and the flames'
    shapes and glow (particle_frame)."""
    from burnbake.backends.cpu_particles import weights_kernel
    from burnbake.model.build import FrameOutputs
    from burnbake.backends.cpu_pools import particle_frame
    from burnbake.model.particles import interior_arrays

    state, g = sim.state, model.blocks
    out = {}
    sdf, sdims, to_voxel, voxel_block, voxel_vertex = interior_arrays(model.interior)
    pools = [(p.pos.copy(), p.vel.copy(), p.alive.copy(), p.death_step.copy(), p.site, params)
             for p, params in ((state.pools.fire, model.particles.fire),
                               (state.pools.smoke, model.particles.smoke))]

    def inside():
        for pos, vel, alive, death, site, params in pools:
            _inside_kernel(state.step, pos, vel, alive, death, params, model.up, sdf, sdims,
                           to_voxel, voxel_block, state.removed_step, state.mats, g.lookup,
                           g.dims, g.to_grid, model.rest, state.pos, voxel_vertex, site)

    out["inside_ms"] = _best(inside, repeats) * 1e3
    fire_w = np.empty(g.count, np.int64)
    smoke_w = np.empty(g.count, np.int64)

    def weights():
        weights_kernel(state.step, g.member_ptr, g.members, state.heat_step, state.L, model.L0,
                       model.delay, model.cooldown, model.weight, fire_w, smoke_w)

    out["weights_ms"] = _best(weights, repeats) * 1e3
    welded = FrameOutputs.empty(model.vertex_count)
    out["look_frame_ms"] = _best(lambda: backend.frame(model, state, welded), repeats) * 1e3
    data = sim.outputs()
    out["normals_frame_ms"] = _best(lambda: backend.output(model, welded, data.mesh),
                                    repeats) * 1e3
    out["flames_frame_ms"] = _best(
        lambda: particle_frame(state.pools, model.particles, state.step, model.flame_ramp,
                               model.up), repeats) * 1e3
    return out


def bench_support(name, rest_mesh, *, frames_in: int = 110, repeats=5, log=print) -> dict:
    """What support (MODEL §5.6) costs late in a default wood bake, when the object has broken
    into pieces and some are falling: one whole step (particles off) with support on and, on
    the same state, off (the paper's blocks), each from the same saved state."""
    import dataclasses

    from burnbake.backends.cpu import CpuBackend
    from burnbake.run.bake import prepare
    from burnbake.inputs.preset import load_preset

    backend = CpuBackend()
    preset = load_preset("wood", ["particles.fire.count=0", "particles.smoke.count=0"])
    model, sim = prepare(rest_mesh, preset, backend, fps=24.0, substeps=preset.substeps, seed=0)
    sim.advance(frames_in * model.substeps)
    state = sim.state
    saved = _state_arrays(state)
    n = state.step

    def restore():
        for k, a in saved.items():
            np.copyto(getattr(state, k), a)
        state.step = n

    out = {"case": name, "frames_in": frames_in, "vertices": model.vertex_count,
           "blocks": model.block_count, "pieces": int(state.piece.max()) + 1,
           "removed": int(state.removed().sum()), "broken": int((state.link == 0).sum() // 2)}
    centre = np.einsum("bij,bj->bi", state.mats[:, :, :3], model.blocks.midpoint)
    centre += state.mats[:, :, 3]
    speed = np.linalg.norm(state.body[:, 7:10] + np.cross(state.body[:, 10:13], centre), axis=1)
    out["moving"] = len(np.unique(state.piece[(speed > 1e-3 * model.diagonal)
                                              & (state.piece >= 0)]))
    for label, m in (("on", model), ("off", dataclasses.replace(model, support=False))):
        out[f"step_ms_{label}"] = _kernel_time(lambda m=m: backend.step(m, state), restore,
                                               repeats) * 1e3
    restore()
    out["overhead"] = out["step_ms_on"] / out["step_ms_off"] - 1.0
    log(f"bench support {name}: {out['step_ms_on']:.3f} ms on, {out['step_ms_off']:.3f} off")
    return out


def bench_bake(frequency: int, frames: int, workdir: pathlib.Path, log=print,
               device: str = "cpu") -> dict:
    """A whole bake on ``device`` against writing the same arrays through the same writer, no
    simulation."""
    import trimesh

    from burnbake.run.bake import bake
    from burnbake.outputs.usd import CacheWriter

    v, f = geodesic_sphere(frequency)
    path = workdir / "sphere.ply"
    trimesh.Trimesh(v, f, process=False).export(path)
    out = workdir / "bake.usdc"
    log(f"bench bake: {len(v):,} vertices, {frames} frames on {device}")
    t0 = time.perf_counter()
    report = bake(path, output=out, preset="wood", frames=f"1:{frames}",
                  overrides=["refine.max_edge=null"], device=device)
    t_bake = time.perf_counter() - t0
    # write-only: arrays of the bake's shapes through the same writer, each frame different
    # (identical frames would let the crate store one copy and flatter the writer)
    rng = np.random.default_rng(0)
    base = dict(points=v.astype(np.float32), normals=v.astype(np.float32),
                colors=rng.random((len(v), 3), dtype=np.float32),
                temperature=rng.random(len(v), dtype=np.float32),
                char=rng.random(len(v), dtype=np.float32),
                state=rng.integers(0, 5, len(v)).astype(np.int32))
    t0 = time.perf_counter()
    w = CacheWriter(workdir / "write.usdc", faces=f, fps=24.0, start_frame=1, end_frame=frames)
    for i in range(frames):
        w.write_frame(1 + i, **{k: (a + np.float32(i * 1e-4)) if a.dtype == np.float32
                                else (a + i) % 5 for k, a in base.items()})
    w.close()
    t_write = time.perf_counter() - t0
    return {
        "case": f"bake {len(v) // 1000}K x {frames}", "vertices": len(v), "frames": frames,
        "bake_s": t_bake, "prepare_s": report.prepare_seconds,
        "simulate_s": report.simulate_seconds, "write_only_s": t_write,
        "vs_write": t_bake / t_write, "cache_mb": out.stat().st_size / 1e6,
        "bytes_to_host_per_frame": report.bytes_to_host / frames,
        "bytes_to_device_per_frame": report.bytes_to_device / frames,
    }


def bench_warm(workdir: pathlib.Path, log=print) -> dict:
    """Wall time of `burnbake bake … --frames 1:1` as a new process, after one warm-up run."""
    import trimesh

    path = workdir / "warm.ply"
    trimesh.creation.icosphere(4).export(path)
    exe = shutil.which("burnbake")
    cmd = [exe] if exe else [sys.executable, "-c", "import sys; from burnbake.cli.main import main; sys.exit(main())"]
    cmd += ["bake", str(path), "--preset", "wood", "--output", str(workdir / "warm.usdc"),
            "--frames", "1:1", "--quiet", "--device", "cpu"]
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True, cwd=workdir)
        times.append(time.perf_counter() - t0)
    log(f"bench warm 1-frame bake: {times}")
    return {"case": "warm 1-frame bake", "first_s": times[0], "warm_s": min(times[1:])}


def bench_preview(mesh_path: pathlib.Path, workdir: pathlib.Path, *, frames: int = 60,
                  size: int = 512, log=print) -> dict:
    """`burnbake preview` of a wood bake of ``mesh_path`` (the bunny: 3000 fire + 1800 smoke
    particles), the last ``frames`` of 120 (the pools full), at size x size: per frame, reading
    it through pxr into arrays, rendering it, encoding it as EXR; and whole previews (the
    writer thread overlapping encoding with the next frame's read and render) to EXR and PNG,
    frames per second after preparation."""
    from burnbake.run.bake import bake
    from burnbake.outputs.usd import CacheReader
    from burnbake.preview import preview
    from burnbake.preview.api import _union, make_ground, scene_boxes
    from burnbake.preview.camera import UP_VECTORS, key_light, orbit_cameras, turn_angles
    from burnbake.preview.exr import write_exr
    from burnbake.preview.frames import FrameLoader
    from burnbake.preview.render import Renderer

    cache = workdir / "preview.usdc"
    bake(mesh_path, output=cache, preset="wood", frames="1:120", device="cpu")
    first = 121 - frames
    spec = f"{first}:120"
    preview(cache, output=workdir / "warm.####.exr", frames=f"{first}:{first + 1}",
            size=(size, size))  # loads the compiled kernels
    reader = CacheReader(cache)
    loader = FrameLoader(reader)
    boxes = scene_boxes(loader, reader.frames)
    box = _union(boxes)
    up_axis = reader.up_axis
    ground = make_ground(loader, box, up_axis)
    renderer = Renderer(size, size)
    sample = list(range(first, 121, max(1, frames // 12)))
    cams = orbit_cameras(boxes, turn_angles(sample, 1.0), width=size, height=size,
                         elevation=20.0, up_axis=up_axis)
    # wall and process CPU seconds (all threads) of each stage: on a shared machine the CPU
    # time says what the work costs when the wall time is someone else's
    stages = {"read": [], "render": [], "encode": []}
    live = []
    for f, cam in zip(sample, cams):
        marks = [(time.perf_counter(), time.process_time())]
        mesh, sprites = loader.mesh(f), loader.sprites(f)
        marks.append((time.perf_counter(), time.process_time()))
        image = renderer.render(mesh, sprites, cam, key_light(cam, box, up_axis), ground,
                                UP_VECTORS[up_axis])
        marks.append((time.perf_counter(), time.process_time()))
        write_exr(workdir / "one.exr", image.rgba, image.z, image.heat)
        marks.append((time.perf_counter(), time.process_time()))
        for k, name in enumerate(stages):
            stages[name].append((marks[k + 1][0] - marks[k][0], marks[k + 1][1] - marks[k][1]))
        live.append(sprites.count)
    whole = {}
    for fmt in ("exr", "png"):
        best = None
        for _ in range(2):
            r = preview(cache, output=workdir / f"pv.####.{fmt}", frames=spec, size=(size, size))
            best = r if best is None or r.frames_per_second > best.frames_per_second else best
        whole[fmt] = best.frames_per_second
    out = {"case": f"bunny {size}x{size}", "frames": frames, "triangles": len(mesh.corners),
           "sprites": int(np.mean(live)), "exr_fps": whole["exr"], "png_fps": whole["png"],
           "load": os.getloadavg()[0]}
    for name, times in stages.items():
        out[f"{name}_ms"] = 1e3 * float(np.median([t[0] for t in times]))
        out[f"{name}_cpu_ms"] = 1e3 * float(np.median([t[1] for t in times]))
    out["read_render_fps"] = 1e3 / (out["read_ms"] + out["render_ms"])
    log(f"bench preview: {out['exr_fps']:.1f} fps to EXR")
    return out


# A busy neighbour for the threads table: one CPU-bound process that ends by itself
_BUSY = "import time\nend = time.time() + {seconds}\nwhile time.time() < end:\n    pass\n"


class _Busy:
    """A CPU-burning subprocess for the duration of a ``with`` block (at most ``seconds``)."""

    def __init__(self, on: bool, seconds: float = 300.0):
        self.on, self.seconds, self.process = on, seconds, None

    def __enter__(self):
        if self.on:
            self.process = subprocess.Popen([sys.executable, "-c",
                                             _BUSY.format(seconds=self.seconds)])
            time.sleep(0.2)  # running before the timing starts
        return self

    def __exit__(self, *exc):
        if self.process is not None:
            self.process.kill()
            self.process.wait()


def bench_threads(rest_mesh, workdir: pathlib.Path, *, quick=False, log=print) -> dict:
    """Steps/s of the paper's scene (``rest_mesh``, particles on, 120 steps in) and the seconds
    of a whole mid-size bake (a ~40 K-vertex sphere, 48 frames; 10 K and 12 with --quick) on
    1..N threads (N: numba's pool), alone and beside one CPU-bound process."""
    import trimesh

    from burnbake.backends.cpu import CpuBackend
    from burnbake.run.bake import bake, prepare
    from burnbake.inputs.preset import load_preset

    backend = CpuBackend()
    model, sim = prepare(rest_mesh, load_preset("wood", ["refine.max_edge=null"]), backend,
                         fps=24.0, substeps=2, seed=0)
    sim.advance(120)
    state = sim.state
    saved = _state_arrays(state)
    pools = state.pools.copy()
    n = state.step

    def scene(steps=48):
        for k, a in saved.items():
            np.copyto(getattr(state, k), a)
        for a, b in zip(state.pools.arrays(), pools.arrays()):
            np.copyto(a, b)
        state.step = n
        t0 = time.perf_counter()
        for _ in range(steps // 2):
            backend.step(model, state, 2)  # a frame's call, as in a bake
        return steps / (time.perf_counter() - t0)

    v, f = geodesic_sphere(32 if quick else 63)
    mesh = workdir / "mid.ply"
    trimesh.Trimesh(v, f, process=False).export(mesh)
    frames = "1:12" if quick else "1:48"

    def whole(threads):
        t0 = time.perf_counter()
        bake(mesh, output=workdir / "mid.usdc", preset="wood", frames=frames, device="cpu",
             overrides=["refine.max_edge=null"], threads=threads)
        return time.perf_counter() - t0

    top = numba.config.NUMBA_NUM_THREADS
    previous = numba.get_num_threads()
    rows = []
    try:
        for busy in (False, True):
            with _Busy(busy):
                for k in range(1, top + 1):
                    numba.set_num_threads(k)
                    scene(8)
                    rate = float(np.median([scene() for _ in range(3 if quick else 5)]))
                    whole(k)  # warm: the variants for k threads compiled and loaded
                    seconds = min(whole(k) for _ in range(1 if quick else 2))
                    rows.append({"threads": k, "busy": busy, "scene_steps_per_s": rate,
                                 "bake_s": seconds})
                    log(f"bench threads {k}{' beside a busy process' if busy else ''}: "
                        f"{rate:,.0f} steps/s, bake {seconds:.2f} s")
    finally:
        numba.set_num_threads(previous)
    return {"scene": f"{rest_mesh.source} ({model.vertex_count:,} vertices, "
                     f"{model.particles.fire_count} + {model.particles.smoke_count} particles)",
            "bake": f"{len(v) // 1000}K-vertex sphere, frames {frames}", "rows": rows,
            "layer": numba.threading_layer(), "wait_policy": os.environ.get("OMP_WAIT_POLICY")}


def run_bench(quick: bool = False, models=None, log=print, device: str = "cpu") -> dict:
    """Run every case on ``device`` (cpu, cuda, or all: both side by side); returns a JSON-able
    dict with the results, the goals and the machine. InputError for cuda without a GPU."""
    import trimesh

    from burnbake.inputs.mesh import from_arrays, load_mesh
    from burnbake.base.threads import available_cpus

    if device not in ("cpu", "cuda", "all"):
        from burnbake.base.errors import InputError

        raise InputError("--device", f"expected cpu, cuda or all, got {device!r}")
    if device != "cpu":
        from burnbake.backends import select_backend

        select_backend("cuda", quiet=True)  # no GPU: one line and exit 2, before any work

    models = pathlib.Path(models) if models else (
        pathlib.Path(__file__).resolve().parents[1].parent / "shared" / "models")
    if not (models / "bunny.ply").exists():
        models = pathlib.Path.cwd().parent / "shared" / "models"
    cpu = device in ("cpu", "all")
    kernels = []
    bunny = models / "bunny.ply"
    mesh = load_mesh(bunny) if bunny.exists() else None
    if mesh is not None and cpu:
        kernels.append(bench_kernel("bunny", mesh, log=log))
        kernels.append(bench_kernel("bunny mid-bake", mesh, log=log, mid_bake=True))
    elif mesh is None:
        log(f"bench: {bunny} not found; skipping the bunny case")
    freq = 100 if quick else 316
    v, f = geodesic_sphere(freq)
    sphere = from_arrays(v, f, source="sphere")
    label = f"sphere {len(v) / 1e6:.2f}M" if len(v) > 500_000 else f"sphere {len(v) // 1000}K"
    blocks = []
    scene = whole = warm = cuda = support = None
    if cpu:
        kernels.append(bench_kernel(label, sphere, repeats=2 if quick else 3, log=log))
        kernels.append(bench_kernel(f"{label} mid-bake", sphere, repeats=2 if quick else 3,
                                    log=log, mid_bake=True))
        if mesh is not None:
            blocks.append(bench_blocks("bunny mid-bake", mesh, log=log))
            scene = bench_scene("bunny", mesh, log=log)
            support = bench_support("bunny", mesh, log=log)
        blocks.append(bench_blocks(f"{label} mid-bake", sphere, repeats=2 if quick else 3,
                                   log=log))
    with tempfile.TemporaryDirectory(prefix="burnbake-bench-") as tmp:
        tmp = pathlib.Path(tmp)
        frames = 24 if quick else 240
        view = threads = None
        if cpu:
            whole = bench_bake(100, frames, tmp, log=log)
            warm = bench_warm(tmp, log=log)
            view = bench_preview(bunny, tmp, frames=24 if quick else 60, log=log) \
                if bunny.exists() else None
            threads = bench_threads(mesh if bunny.exists() else sphere, tmp, quick=quick,
                                    log=log)
        if device != "cpu":
            from burnbake.tools.bench_cuda import run_cuda_bench

            cuda = run_cuda_bench(mesh, sphere, label,
                                  lambda d: bench_bake(100, frames, tmp, log=log, device=d),
                                  quick=quick, log=log)
    return {
        "quick": quick, "device": device,
        "machine": {"cpus": os.cpu_count(), "cpus_available": available_cpus(),
                    "numba_threads": numba.get_num_threads(),
                    "numba": numba.__version__, "numpy": np.__version__,
                    "trimesh": trimesh.__version__},
        "kernels": kernels, "blocks": blocks, "scene": scene, "support": support, "bake": whole,
        "warm": warm, "threads": threads, "goals": GOALS, "cuda": cuda, "preview": view,
    }


def _threads_table(t: dict | None) -> list[str]:
    if not t:
        return []
    by = {(row["threads"], row["busy"]): row for row in t["rows"]}
    lines = ["", f"threads ({t['layer']} layer, OMP_WAIT_POLICY {t['wait_policy']}): the "
             f"paper's scene, {t['scene']}, steps/s; a bake of a {t['bake']}, seconds",
             f"{'threads':>7}{'scene alone':>13}{'scene busy':>12}{'bake s alone':>14}"
             f"{'bake s busy':>13}"]
    for k in sorted({k for k, _ in by}):
        a, b = by.get((k, False)), by.get((k, True))
        lines.append(f"{k:>7}{a['scene_steps_per_s']:>13,.0f}{b['scene_steps_per_s']:>12,.0f}"
                     f"{a['bake_s']:>14.2f}{b['bake_s']:>13.2f}")
    return lines


def format_table(r: dict) -> str:
    """The results as plain-text tables (what the closing notes quote)."""
    lines = [f"burnbake bench ({'quick' if r['quick'] else 'full'}; "
             f"{r['machine']['numba_threads']} numba threads)", ""]
    if r["kernels"]:
        lines.append(f"{'case':<24}{'burning':>8}{'vertices':>10}{'step ms':>10}{'steps/s':>10}"
                     f"{'Mupd/s':>9}{'numpy ms':>10}{'x numpy':>9}{'floor ms':>10}{'x floor':>9}")
    for k in r["kernels"]:
        lines.append(
            f"{k['case']:<24}{k['burning']:>8.0%}{k['vertices']:>10,}{k['step_ms']:>10.3f}{k['steps_per_s']:>10,.0f}"
            f"{k['vertex_updates_per_s'] / 1e6:>9.1f}{k['numpy_step_ms']:>10.1f}"
            f"{k['vs_numpy']:>9.0f}{k['floor_ms']:>10.3f}{k['vs_floor']:>9.2f}")
    if r.get("blocks"):
        lines += ["", f"{'blocks (MODEL 5-6)':<24}{'blocks':>7}{'out verts':>11}{'step ms off':>13}"
                  f"{'on':>8}{'steps/s off':>13}{'on':>8}{'frame ms off':>14}{'on':>8}"]
        for k in r["blocks"]:
            lines.append(
                f"{k['case']:<24}{k['blocks']:>7,}{k['output_vertices']:>11,}{k['step_ms_off']:>13.3f}"
                f"{k['step_ms_on']:>8.3f}{1e3 / k['step_ms_off']:>13,.0f}{1e3 / k['step_ms_on']:>8,.0f}"
                f"{k['frame_ms_off']:>14.2f}{k['frame_ms_on']:>8.2f}")
    sc = r.get("scene")
    if sc:
        total = sc["stages_ms"]
        lines += ["", f"the paper's scene: {sc['case']}, {sc['triangles']:,} triangles, "
                  f"{sc['fire_count']} fire + {sc['smoke_count']} smoke particles "
                  f"({sc['fire_live']} + {sc['smoke_live']} alive), {sc['burning']:.0%} burning, "
                  f"{sc['steps_in']} steps in; each stage timed on its own",
                  f"{'stage':<28}{'ms/step':>9}{'share':>8}"]
        for key, label in (("vertices", "vertices (heat, burn, §4)"), ("blocks", "blocks (§5-6)"),
                           ("particles", "particles (§8)")):
            ms = sc[f"{key}_ms"]
            lines.append(f"{label:<28}{ms:>9.3f}{ms / total:>8.0%}")
        lines += [f"{'the stages, one by one':<28}{total:>9.3f}",
                  f"{'whole step (fused, timed)':<28}{sc['step_ms']:>9.3f}{'':>8}  = "
                  f"{sc['steps_per_s']:,.0f} steps/s",
                  f"{'frame outputs (per frame)':<28}{sc['frame_ms']:>9.3f}",
                  "the look's share (issue 9): per step, of the whole step",
                  f"{'  inside test (§8)':<28}{sc['inside_ms']:>9.3f}"
                  f"{sc['inside_ms'] / sc['step_ms']:>8.0%}",
                  f"{'  emitting-area pass':<28}{sc['weights_ms']:>9.3f}"
                  f"{sc['weights_ms'] / sc['step_ms']:>8.0%}",
                  "  per frame, of the frame outputs",
                  f"{'  albedo, glow (welded)':<28}{sc['look_frame_ms']:>9.3f}"
                  f"{sc['look_frame_ms'] / sc['frame_ms']:>8.0%}",
                  f"{'  creased normals':<28}{sc['normals_frame_ms']:>9.3f}"
                  f"{sc['normals_frame_ms'] / sc['frame_ms']:>8.0%}",
                  f"{'  flame shapes, glow':<28}{sc['flames_frame_ms']:>9.3f}"
                  f"{sc['flames_frame_ms'] / sc['frame_ms']:>8.0%}"]
    su = r.get("support")
    if su:
        lines += ["", f"support (MODEL 5.6): {su['case']} {su['frames_in']} frames into a wood "
                  f"bake, {su['pieces']} pieces ({su['moving']} moving), {su['broken']} links "
                  f"broken, {su['removed']} of {su['blocks']} blocks removed: a whole step "
                  f"{su['step_ms_on']:.3f} ms with support, {su['step_ms_off']:.3f} ms without "
                  f"({su['overhead']:+.0%})"]
    if r.get("cuda"):
        from burnbake.tools.bench_cuda import format_cuda_table

        lines += format_cuda_table(r)
    b = r.get("bake")
    if not b:  # --device cuda: the CPU cases were not run
        return "\n".join(lines)
    lines += ["", f"{'case':<22}{'bake s':>8}{'simulate s':>12}{'write-only s':>14}{'x write':>9}"
              f"{'cache MB':>10}",
              f"{b['case']:<22}{b['bake_s']:>8.2f}{b['simulate_s']:>12.2f}{b['write_only_s']:>14.2f}"
              f"{b['vs_write']:>9.2f}{b['cache_mb']:>10.1f}"]
    w = r["warm"]
    lines += ["", f"warm 1-frame bake: {w['warm_s']:.2f} s wall (first run {w['first_s']:.2f} s)"]
    pv = r.get("preview")
    if pv:
        lines += ["", f"preview {pv['case']} (a wood bake, 3000 + 1800 particles, "
                  f"{pv['sprites']:,} alive; {pv['triangles']:,} triangles; load average "
                  f"{pv['load']:.1f})",
                  f"{'stage':<32}{'wall ms':>9}{'cpu ms':>9}",
                  f"{'read the frame through pxr':<32}{pv['read_ms']:>9.1f}{pv['read_cpu_ms']:>9.1f}",
                  f"{'render (all kernels)':<32}{pv['render_ms']:>9.1f}{pv['render_cpu_ms']:>9.1f}",
                  f"{'EXR encode + write (OpenEXR)':<32}{pv['encode_ms']:>9.1f}{pv['encode_cpu_ms']:>9.1f}",
                  f"read + render alone: {pv['read_render_fps']:.1f} fps; whole previews of "
                  f"{pv['frames']} frames (encoding on the writer thread): {pv['exr_fps']:.1f} fps "
                  f"to EXR, {pv['png_fps']:.1f} fps to PNG"]
    lines += ["", "goals: >= 30x numpy; >= 50 M vertex-updates/s at 1 M vertices; "
              "bake <= 1.3x write-only; warm 1-frame bake <= 2 s; "
              "paper's scene >= 2000 steps/s; preview >= 30 fps at 512x512"]
    return "\n".join(lines)
