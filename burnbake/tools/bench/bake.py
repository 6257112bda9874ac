"""Whole bakes: a 100 K-vertex bake against writing its arrays alone; a warm 1-frame bake."""

from __future__ import annotations

import pathlib
import time

import numpy as np

from burnbake.tools.bench.common import geodesic_sphere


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
        "simulate_s": report.simulate_seconds, "frame_s": report.frame_seconds,
        "steps": report.steps, "write_only_s": t_write,
        "vs_write": t_bake / t_write, "cache_mb": out.stat().st_size / 1e6,
        "bytes_to_host_per_frame": report.bytes_to_host / frames,
        "bytes_to_device_per_frame": report.bytes_to_device / frames,
    }

