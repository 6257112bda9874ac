"""`burnbake preview` of the paper's scene: read, render, encode, and whole previews."""

from __future__ import annotations

import os
import pathlib
import time

import numpy as np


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
