"""Measure the structure targets (issue 10) on caches baked by the CLI.

    python examples/structure_targets.py CACHE.usdc [CACHE.usdc ...]
    python examples/structure_targets.py --bake OUTDIR      # bake the standard set first

Per cache, over every frame (D = the first frame's bounding-box diagonal, the floor its lowest
point along up, "the surface" the faces that still have area):

- rise: how far the area-weighted centre of the surface climbs above its first-frame height (D);
- gap: how far the lowest point of the surface is above the floor (D);
- stretch: the 99.5th percentile of edge length / first-frame length over the surface's edges;
- volume: the enclosed (signed) volume over the first frame's, min and max;
- tilt: the largest turn of a block relative to a 26-neighbour still joined to it (degrees).
  Neighbours count as joined until the first frame where, seen from either block's own frame,
  the other is no longer where it was at rest (its distance changed by more than 1%, or its
  direction by more than 20°: the most a block's own tilt can turn it is 15°), or their
  relative turn changes by 5° or more from one frame to the next: what two pieces that parted
  soon show.

Reads through burnbake.outputs.usd.reader; bakes with the installed `burnbake` command.
"""

from __future__ import annotations

import argparse
import pathlib
import shutil
import subprocess
import sys

import numpy as np

from burnbake.outputs.usd.reader import read_cache_info, read_instancer_frame, read_mesh_frame
from burnbake.tools.oracles.support import rotations

MODELS = pathlib.Path(__file__).resolve().parents[2] / "shared" / "models"
EXAMPLES = pathlib.Path(__file__).resolve().parent

# (name, mesh, preset, frames, extra CLI arguments)
STANDARD = [
    ("bunny_wood", MODELS / "bunny.ply", "wood", 168, []),
    ("bunny_plastic", MODELS / "bunny.ply", "plastic", 120, []),
    ("crate_wood", EXAMPLES / "crate.obj", "wood", 168, []),
    ("rabbit_wood", MODELS / "rabbit.obj", "wood", 168, []),
    ("chair_wood", MODELS / "chair_model.obj", "wood", 168, []),
    ("duck_wood", MODELS / "Duck.glb", "wood", 168, []),
    ("truck_wood", MODELS / "CesiumMilkTruck.glb", "wood", 168, []),
    ("torus_wood", MODELS / "torus.STL", "wood", 168, ["--up-axis", "Z"]),
]


def face_areas(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    p = points.astype(np.float64)
    a, b, c = p[faces[:, 0]], p[faces[:, 1]], p[faces[:, 2]]
    return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)


def signed_volume(points: np.ndarray, faces: np.ndarray) -> float:
    p = points.astype(np.float64)
    a, b, c = p[faces[:, 0]], p[faces[:, 1]], p[faces[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def unique_edges(faces: np.ndarray) -> np.ndarray:
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    return np.unique(np.sort(e, axis=1), axis=0)


def _quat_conj_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """conj(a) ⊗ b for (N, 4) quaternions (i, j, k, real)."""
    ax, ay, az, aw = (-a[:, 0], -a[:, 1], -a[:, 2], a[:, 3])
    bx, by, bz, bw = b.T
    return np.stack([aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw,
                     aw * bw - ax * bx - ay * by - az * bz], axis=1)


def block_pairs(positions: np.ndarray, orientation: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """(K, 2) 26-neighbour pairs of blocks from their first-frame centres, grid axes and size."""
    rot = rotations(orientation[None])[0]
    cells = np.rint(positions.astype(np.float64) @ rot / scale.astype(np.float64)).astype(np.int64)
    diff = np.abs(cells[:, None, :] - cells[None, :, :]).max(axis=2)
    i, j = np.nonzero(np.triu(diff == 1))
    return np.stack([i, j], axis=1)


def measure(path) -> dict:
    info = read_cache_info(path)
    up = "XYZ".index(info.up_axis)
    frames = info.frames
    first = read_mesh_frame(path, frames[0])
    rest = first["points"].astype(np.float64)
    D = float(np.linalg.norm(rest.max(axis=0) - rest.min(axis=0)))
    floor = float(rest[:, up].min())
    tiny = 1e-12 * D * D
    area0 = face_areas(rest, first["faces"])
    centre0 = float((area0 * rest[first["faces"]][:, :, up].mean(axis=1)).sum() / area0.sum())
    volume0 = signed_volume(rest, first["faces"])
    blocks = info.blocks > 0
    if blocks:
        b0 = read_instancer_frame(path, "Blocks", frames[0])
        pairs = block_pairs(b0["positions"], b0["orientations"][0], b0["scales"][0])
        p0 = b0["positions"].astype(np.float64)
        r0 = rotations(b0["orientations"])
        # each block's neighbour as its own frame sees it at rest
        seen0 = np.einsum("kji,kj->ki", r0[pairs[:, 0]], p0[pairs[:, 1]] - p0[pairs[:, 0]])
        joined = np.ones(len(pairs), bool)
        last_angle = np.zeros(len(pairs))
    rise, gap, stretch, tilt = [], [], [], []
    volume = []
    for f in frames:
        m = read_mesh_frame(path, f)
        p = m["points"].astype(np.float64)
        faces = m["faces"]
        area = face_areas(p, faces)
        live = area > tiny
        if not live.any():
            continue
        lf = faces[live]
        rise.append((float((area[live] * p[lf][:, :, up].mean(axis=1)).sum() / area[live].sum())
                     - centre0) / D)
        gap.append((float(p[np.unique(lf), up].min()) - floor) / D)
        e = unique_edges(lf)
        length0 = np.linalg.norm(rest[e[:, 0]] - rest[e[:, 1]], axis=1)
        ok = length0 > 1e-9 * D
        ratio = np.linalg.norm(p[e[ok, 0]] - p[e[ok, 1]], axis=1) / length0[ok]
        stretch.append(float(np.percentile(ratio, 99.5)))
        volume.append(signed_volume(p, faces) / volume0 if volume0 else float("nan"))
        if blocks:
            b = read_instancer_frame(path, "Blocks", f)
            gone = np.zeros(len(b["positions"]), bool)
            gone[np.searchsorted(b["ids"], b["invisible_ids"])] = True
            pos = b["positions"].astype(np.float64)
            rot = rotations(b["orientations"])
            joined &= ~gone[pairs[:, 0]] & ~gone[pairs[:, 1]]
            for one, other in ((0, 1), (1, 0)):
                seen = np.einsum("kji,kj->ki", rot[pairs[:, one]],
                                 pos[pairs[:, other]] - pos[pairs[:, one]])
                at_rest = seen0 if one == 0 else -np.einsum(
                    "kji,kj->ki", r0[pairs[:, 1]], p0[pairs[:, 1]] - p0[pairs[:, 0]])
                length, length0 = np.linalg.norm(seen, axis=1), np.linalg.norm(at_rest, axis=1)
                cos = np.einsum("ki,ki->k", seen, at_rest) / np.maximum(length * length0, 1e-30)
                joined &= (np.abs(length - length0) < 0.01 * length0) & (cos > np.cos(
                    np.radians(20.0)))
            q = b["orientations"].astype(np.float64)
            rel = _quat_conj_mul(q[pairs[:, 0]], q[pairs[:, 1]])
            angle = 2.0 * np.degrees(np.arccos(np.clip(np.abs(rel[:, 3]), 0.0, 1.0)))
            # a tilt grows a few degrees a frame at most; pieces that part turn faster
            joined &= np.abs(angle - last_angle) < 5.0
            last_angle = angle
            if joined.any():
                tilt.append(float(angle[joined].max()))
    rise, gap, stretch = np.array(rise), np.array(gap), np.array(stretch)
    return dict(
        cache=str(path), frames=len(frames), D=D,
        max_rise=float(rise.max()), rise_frame=int(frames[int(rise.argmax())]),
        max_gap=float(gap.max()), gap_frame=int(frames[int(gap.argmax())]),
        stretch_p995=float(stretch.max()), stretch_frame=int(frames[int(stretch.argmax())]),
        volume_min=float(np.nanmin(volume)), volume_max=float(np.nanmax(volume)),
        max_tilt_deg=float(max(tilt)) if tilt else 0.0,
    )


def bake_standard(outdir: pathlib.Path) -> list[pathlib.Path]:
    exe = shutil.which("burnbake") or str(pathlib.Path(sys.executable).with_name("burnbake"))
    outdir.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, mesh, preset, frames, extra in STANDARD:
        out = outdir / f"{name}.usdc"
        print(f"baking {name}", file=sys.stderr, flush=True)
        subprocess.run([exe, "bake", str(mesh), "--preset", preset, "--frames", f"1:{frames}",
                        "--output", str(out), "--quiet", *extra], check=True)
        paths.append(out)
    return paths


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("caches", nargs="*", type=pathlib.Path)
    ap.add_argument("--bake", type=pathlib.Path, metavar="OUTDIR",
                    help="bake the standard set into OUTDIR first, then measure it")
    args = ap.parse_args(argv)
    caches = list(args.caches)
    if args.bake:
        caches += bake_standard(args.bake)
    print(f"{'cache':<22}{'frames':>7}{'max rise D':>12}{'max gap D':>11}{'stretch p99.5':>15}"
          f"{'volume':>15}{'tilt deg':>10}")
    for path in caches:
        r = measure(path)
        print(f"{pathlib.Path(path).stem:<22}{r['frames']:>7}"
              f"{r['max_rise']:>8.3f}@{r['rise_frame']:<3}{r['max_gap']:>7.3f}@{r['gap_frame']:<3}"
              f"{r['stretch_p995']:>11.2f}@{r['stretch_frame']:<3}"
              f"{r['volume_min']:>8.2f}-{r['volume_max']:<6.2f}{r['max_tilt_deg']:>10.1f}",
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
