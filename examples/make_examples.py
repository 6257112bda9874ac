"""Build burnbake's own example meshes with trimesh.creation and write them as OBJ.

    python examples/make_examples.py

writes, next to this script:

- ``crate.obj``: an open wooden crate, 0.6 m a side: corner posts, rails, side slats, floor boards
  and diagonal braces (33 planks, 396 triangles, objects ``frame``, ``slats``, ``floor``,
  ``braces``), each plank a box that slightly overlaps its neighbours.
- ``logpile.obj``: six logs about 0.8 m long stacked 3-2-1 (20-sided cylinders, objects ``log_1``
  to ``log_6``).

Y-up, metres. Both have UVs (planar along each plank's grain; cylindrical bark and planar end
grain on the logs). The output is deterministic: the only randomness has a fixed seed and the
numbers are written with fixed precision.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

HERE = Path(__file__).resolve().parent
# Digits written for positions and UVs: sub-micrometre, and the files stay small and stable.
DIGITS = 6


# ---------------------------------------------------------------------------------------------
# parts: (vertices (n, 3) float64 world, faces (m, 3) int64, face_uv (m, 3, 2) float64)


def plank(size, center, rotation=None):
    """A box part of ``size`` (3,) metres at ``center``; optional (3, 3) rotation about it.

    UVs are planar per face in the box's own frame, u along the box's longest axis (the grain),
    scaled so u spans [0, 1] over the plank's length.
    """
    size = np.asarray(size, dtype=np.float64)
    box = trimesh.creation.box(extents=size)
    local = np.asarray(box.vertices, dtype=np.float64)
    faces = np.asarray(box.faces, dtype=np.int64)
    normals = np.asarray(box.face_normals)
    along = int(np.argmax(size))
    uv = np.empty((len(faces), 3, 2))
    for k, face in enumerate(faces):
        axis = int(np.argmax(np.abs(normals[k])))
        # u follows the grain unless this face looks down the grain (end grain: the other two).
        rest = [a for a in range(3) if a != axis]
        u_axis = along if along != axis else rest[0]
        v_axis = next(a for a in rest if a != u_axis)
        corners = local[face] + size / 2.0
        uv[k, :, 0] = corners[:, u_axis] / size[along]
        uv[k, :, 1] = corners[:, v_axis] / size[along]
    world = local if rotation is None else local @ np.asarray(rotation).T
    return world + np.asarray(center, dtype=np.float64), faces, uv


def log(radius, length, center, yaw, sections=20):
    """A log: a capped cylinder along X (turned by ``yaw`` radians about Y) at ``center``.

    UVs: bark wraps u once around (seam faces unwrapped per corner), v runs along the length with
    square texels; the end caps get planar end-grain UVs.
    """
    cylinder = trimesh.creation.cylinder(radius=radius, height=length, sections=sections)
    local = np.asarray(cylinder.vertices, dtype=np.float64)  # axis along Z, centred
    faces = np.asarray(cylinder.faces, dtype=np.int64)
    normals = np.asarray(cylinder.face_normals)
    corners = local[faces]  # (m, 3, 3)
    cap = np.abs(normals[:, 2]) > 0.9
    uv = np.empty((len(faces), 3, 2))
    u = np.arctan2(corners[..., 1], corners[..., 0]) / (2.0 * np.pi) + 0.5
    # A face straddling the seam would wrap u from ~1 back to 0: lift its low corners by 1.
    wraps = (u.max(axis=1) - u.min(axis=1)) > 0.5
    u = np.where(wraps[:, None] & (u < 0.5), u + 1.0, u)
    uv[..., 0] = u
    uv[..., 1] = (corners[..., 2] + length / 2.0) / (2.0 * np.pi * radius)
    uv[cap] = corners[cap][..., :2] / (2.0 * radius) + 0.5
    # Z-axis cylinder -> X axis, then the yaw about Y.
    to_x = trimesh.transformations.rotation_matrix(np.pi / 2.0, [0.0, 1.0, 0.0])[:3, :3]
    turn = trimesh.transformations.rotation_matrix(yaw, [0.0, 1.0, 0.0])[:3, :3]
    world = local @ (turn @ to_x).T + np.asarray(center, dtype=np.float64)
    return world, faces, uv


# ---------------------------------------------------------------------------------------------
# the two assets


def crate(size=0.6, post=0.05, board=0.015, overlap=0.003):
    """{object name: [parts]} of an open crate ``size`` metres a side standing on y = 0."""
    h = size / 2.0
    inner = size - 2.0 * post  # clear span between posts
    span = inner + 2.0 * overlap  # rails and boards reach slightly into the posts
    corners = [(sx * (h - post / 2), sz * (h - post / 2)) for sx in (-1, 1) for sz in (-1, 1)]

    frame = [plank((post, size, post), (x, h, z)) for x, z in corners]
    for y in (post / 2.0, size - post / 2.0):  # bottom and top rails round the four sides
        for s in (-1, 1):
            frame.append(plank((span, post, post), (0.0, y, s * (h - post / 2))))
            frame.append(plank((post, post, span), (s * (h - post / 2), y, 0.0)))

    slats = []
    n_slats, slat = 3, 0.12
    gap = (inner - n_slats * slat) / (n_slats + 1)
    face_at = h - 0.005 - board / 2.0  # just inside the posts' outer faces
    for i in range(n_slats):
        y = post + gap + slat / 2.0 + i * (slat + gap)
        for s in (-1, 1):
            slats.append(plank((span, slat, board), (0.0, y, s * face_at)))
            slats.append(plank((board, slat, span), (s * face_at, y, 0.0)))

    floor = []
    n_boards, margin = 5, 0.005
    # Four 1 cm gaps between boards, and a margin to the rails so no board edge coincides with a
    # rail edge (welding would join them along a non-manifold edge).
    width = (inner - 2 * margin - 4 * 0.01) / n_boards
    for i in range(n_boards):
        z = -inner / 2.0 + margin + width / 2.0 + i * (width + 0.01)
        floor.append(plank((span, board, width), (0.0, post - board / 2.0, z)))

    braces = []
    diagonal = np.hypot(inner, inner)
    out = h - 0.005 + board / 2.0  # on the outside of the slats
    for s in (-1, 1):
        # Front/back braces lie in XY (turn about Z); side braces lie in ZY (turn about X).
        turn_z = trimesh.transformations.rotation_matrix(s * np.pi / 4, [0, 0, 1])[:3, :3]
        braces.append(plank((diagonal, 0.07, board), (0.0, h, s * out), turn_z))
        turn_x = trimesh.transformations.rotation_matrix(s * np.pi / 4, [1, 0, 0])[:3, :3]
        braces.append(plank((board, 0.07, diagonal), (s * out, h, 0.0), turn_x))
    return {"frame": frame, "slats": slats, "floor": floor, "braces": braces}


def logpile(seed=7, sections=20, sink=0.003):
    """{object name: [part]} of six logs stacked 3-2-1 on y = 0, resting in each other's grooves.

    Radii, lengths, yaws and end offsets vary a little (fixed ``seed``); each upper log rests on
    the two below it, sunk ``sink`` metres into them so the pile touches rather than floats.
    """
    rng = np.random.default_rng(seed)
    radii = 0.07 + 0.01 * rng.random(6)
    lengths = 0.76 + 0.08 * rng.random(6)
    yaws = np.radians(rng.uniform(-4.0, 4.0, 6))
    shifts = rng.uniform(-0.04, 0.04, 6)
    rows = [[0, 1, 2], [3, 4], [5]]

    zs, ys = np.zeros(6), np.zeros(6)
    bottom = rows[0]
    pitch = 2.0 * radii[bottom].mean() - sink
    for i, k in enumerate(bottom):
        zs[k], ys[k] = (i - 1) * pitch, radii[k]
    for lower, upper in zip(rows[:-1], rows[1:]):
        for i, k in enumerate(upper):
            a, b = lower[i], lower[i + 1]
            zs[k] = 0.5 * (zs[a] + zs[b])
            # Highest point where this log touches either log below (circles in the ZY section).
            ys[k] = max(
                ys[j] + np.sqrt(max((radii[j] + radii[k]) ** 2 - (zs[k] - zs[j]) ** 2, 0.0))
                for j in (a, b)
            ) - sink
    return {
        f"log_{k + 1}": [
            log(radii[k], lengths[k], (shifts[k], ys[k], zs[k]), yaws[k], sections)
        ]
        for k in range(6)
    }


# ---------------------------------------------------------------------------------------------
# writing


def write_obj(path: Path, objects: dict, title: str) -> None:
    """Write {name: [(vertices, faces, face_uv)]} as one OBJ with an `o` block per name.

    Positions and UVs are rounded to ``DIGITS`` decimals; UVs are shared between corners that are
    equal after rounding, so the file stays small.
    """
    lines = [
        f"# {title}",
        "# generated by examples/make_examples.py (burnbake); Y-up, metres",
    ]
    v_base, vt_base = 1, 1
    for name, parts in objects.items():
        vertices = np.concatenate([p[0] for p in parts])
        offsets = np.cumsum([0] + [len(p[0]) for p in parts])[:-1]
        faces = np.concatenate([p[1] + off for p, off in zip(parts, offsets)])
        face_uv = np.round(np.concatenate([p[2] for p in parts]), DIGITS).reshape(-1, 2)
        face_uv[face_uv == 0.0] = 0.0  # no "-0.000000" in the file
        uvs, uv_index = np.unique(face_uv, axis=0, return_inverse=True)
        uv_index = uv_index.reshape(-1, 3)
        vertices = np.round(vertices, DIGITS)
        vertices[vertices == 0.0] = 0.0
        lines.append(f"o {name}")
        lines += [f"v {x:.{DIGITS}f} {y:.{DIGITS}f} {z:.{DIGITS}f}" for x, y, z in vertices]
        lines += [f"vt {u:.{DIGITS}f} {v:.{DIGITS}f}" for u, v in uvs]
        for face, tex in zip(faces + v_base, uv_index + vt_base):
            lines.append("f " + " ".join(f"{a}/{t}" for a, t in zip(face, tex)))
        v_base += len(vertices)
        vt_base += len(uvs)
    path.write_text("\n".join(lines) + "\n", encoding="ascii")


def write_examples(folder: Path = HERE) -> list[Path]:
    """Write crate.obj and logpile.obj into ``folder``; returns their paths."""
    folder = Path(folder)
    crate_path, logs_path = folder / "crate.obj", folder / "logpile.obj"
    write_obj(crate_path, crate(), "burnbake example: an open wooden crate, 0.6 m")
    write_obj(logs_path, logpile(), "burnbake example: six logs stacked 3-2-1")
    return [crate_path, logs_path]


def main() -> None:
    for path in write_examples():
        print(f"wrote {path} ({path.stat().st_size / 1024:.0f} KiB)")


if __name__ == "__main__":
    main()
