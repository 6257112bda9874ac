"""Whole bakes: a 100 K-vertex bake against writing its arrays alone; a warm 1-frame bake."""

from __future__ import annotations

import pathlib
import time

import numpy as np

from burnbake.tools.bench.common import geodesic_sphere


def bench_bake(frequency: int, frames: int, workdir: pathlib.Path, log=print,
               device: str = "cpu") -> dict:
    """A whole bake on ``device`` against its replay floor (replay_samples: the time to write
    exactly its own samples again, no simulation), and against writing arrays of its mesh's
    shapes through CacheWriter (the floor before: no emission, blocks or particles)."""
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
    # the replay floor: the bake's own samples, every attribute's at every frame, authored
    # again through Sdf into a new crate layer saved as often as the bake's writer saves
    t_write, t_read, saves = replay_samples(out, workdir / "replay.usdc")
    # the old floor beside it: arrays of the bake's shapes through CacheWriter (no emission,
    # no blocks or particles), each frame different (identical frames would let the crate
    # store one copy and flatter the writer)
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
    t_arrays = time.perf_counter() - t0
    return {
        "case": f"bake {len(v) // 1000}K x {frames}", "vertices": len(v), "frames": frames,
        "bake_s": t_bake, "prepare_s": report.prepare_seconds,
        "simulate_s": report.simulate_seconds, "frame_s": report.frame_seconds,
        "steps": report.steps, "write_only_s": t_write, "replay_read_s": t_read,
        "replay_saves": saves, "arrays_write_s": t_arrays,
        "vs_write": t_bake / t_write, "vs_arrays_write": t_bake / t_arrays,
        "cache_mb": out.stat().st_size / 1e6,
        "bytes_to_host_per_frame": report.bytes_to_host / frames,
        "bytes_to_device_per_frame": report.bytes_to_device / frames,
    }



def replay_samples(cache: pathlib.Path, target: pathlib.Path) -> tuple[float, float, int]:
    """Write every time sample of ``cache`` again into a new crate layer ``target``: the static
    specs copied first (untimed), then frame by frame each attribute's sample, set on the layer
    (Sdf.Layer.SetTimeSample, the fastest authoring path: no stage, no composition), with the
    layer saved every config.SAVE_EVERY_FRAMES frames, capped by bytes as CacheWriter caps it,
    and at the end. Reading the samples back is timed apart and left out.

    Returns (seconds authoring and saving, seconds reading the samples, saves)."""
    from pxr import Sdf

    from burnbake.base import config

    source = Sdf.Layer.FindOrOpen(str(cache))
    timed = []  # (path, {time: value}) of every attribute with samples

    def visit(path):
        if path.IsPropertyPath() and source.GetNumTimeSamplesForPath(path):
            timed.append(path)

    source.Traverse(Sdf.Path.absoluteRootPath, visit)
    times = sorted(source.ListAllTimeSamples())
    layer = Sdf.Layer.CreateNew(str(target))
    layer.TransferContent(source)
    for path in timed:  # the static scene alone, saved before the frames as the writer does
        spec = layer.GetAttributeAtPath(path)
        spec.ClearInfo("timeSamples")
    layer.Save()
    frame_bytes = max(1, cache.stat().st_size // max(1, len(times)))
    save_every = max(1, min(config.SAVE_EVERY_FRAMES, config.SAVE_EVERY_BYTES // frame_bytes))
    t_write = t_read = 0.0
    saves = 0
    for i, t in enumerate(times):
        t0 = time.perf_counter()
        values = [(path, source.QueryTimeSample(path, t)) for path in timed
                  if t in source.ListTimeSamplesForPath(path)]
        t1 = time.perf_counter()
        with Sdf.ChangeBlock():
            for path, value in values:
                layer.SetTimeSample(path, t, value)
        if (i + 1) % save_every == 0 or i + 1 == len(times):
            layer.Save()
            saves += 1
        t_read += t1 - t0
        t_write += time.perf_counter() - t1
    return t_write, t_read, saves
