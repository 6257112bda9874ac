"""The carriers: the rest mesh and the sprite quads as .glb files that point into the VAT.

Mesh: the first exported frame's points and normals, TEXCOORD_0 the cache's uv (vertices split
where the uv has seams), TEXCOORD_1 each vertex's VAT texel (layout.Grid.texcoord). glTF core
reads PNG and JPEG only, so the material cannot reference the EXR textures: it embeds 8-bit sRGB
PNGs of the first exported frame's albedo and emission (W x R texels, one frame) sampled through
TEXCOORD_1 with KHR_texture_transform's scale (1, F), which maps v_top at frame 0 onto that
one-frame image. A plain glTF viewer shows the first frame's colours; the VAT shaders take the
animated ones from the textures.
"""

from __future__ import annotations

import numpy as np

from burnbake.outputs.vat.glb import ARRAY_BUFFER, GlbBuilder
from burnbake.outputs.vat.images import png_bytes, srgb8
from burnbake.outputs.vat.layout import Grid

TRANSFORM = "KHR_texture_transform"
EMISSIVE_STRENGTH = "KHR_materials_emissive_strength"


def split_uv_seams(triangles: np.ndarray, corner_uv: np.ndarray | None):
    """(source vertex (K,) int64, uv (K, 2) float32 or None, triangles (T, 3) into the K) of
    the carrier: one carrier vertex per distinct (vertex, uv) pair."""
    if corner_uv is None:
        return np.arange(int(triangles.max()) + 1 if len(triangles) else 0), None, triangles
    corners = triangles.reshape(-1).astype(np.uint32)
    uv = np.ascontiguousarray(corner_uv.reshape(-1, 2), np.float32)
    key = np.concatenate([corners[:, None], uv.view(np.uint32)], 1)
    unique, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    return (unique[:, 0].astype(np.int64), uv[first],
            inverse.reshape(-1).astype(np.int64).reshape(-1, 3))


def _frame0_texture(builder: GlbBuilder, grid: Grid, values: np.ndarray) -> int:
    """A one-frame (R x W) sRGB PNG of (N, 3) linear ``values`` in [0, 1], embedded."""
    planes = Grid(grid.items, 1, grid.max_width).planes(np.uint8, lambda _f: srgb8(values))
    image = np.ascontiguousarray(np.moveaxis(planes, 0, -1))
    return builder.texture(png_bytes(image))


def _texture_info(index: int, grid: Grid) -> dict:
    return {"index": index, "texCoord": 1,
            "extensions": {TRANSFORM: {"scale": [1.0, float(grid.frames)], "texCoord": 1}}}


def mesh_carrier(track, grid: Grid, *, name: str, json_name: str) -> tuple[bytes, str]:
    """(the .glb bytes, "cache st" or "vat") of the mesh carrier of ``track`` (MeshTrack)."""
    n = track.points.shape[1]
    source, uv, triangles = split_uv_seams(track.triangles, track.corner_uv)
    texel = grid.texcoord()[source]
    uv_kind = "cache st" if uv is not None else "vat"
    b = GlbBuilder("burnbake export (burnbake-vat/1)")
    attributes = {
        "POSITION": b.accessor(track.points[0][source], target=ARRAY_BUFFER, bounds=True),
        "NORMAL": b.accessor(track.normals[0][source], target=ARRAY_BUFFER),
        # without a uv of its own TEXCOORD_0 repeats the texel: glTF's sets start at 0
        "TEXCOORD_0": b.accessor(uv if uv is not None else texel, target=ARRAY_BUFFER),
        "TEXCOORD_1": b.accessor(texel, target=ARRAY_BUFFER),
    }
    b.use_extension(TRANSFORM)
    material = {"name": f"{name}_vat",
                "pbrMetallicRoughness": {
                    "baseColorTexture": _texture_info(
                        _frame0_texture(b, grid, track.albedo[0]), grid),
                    "metallicFactor": 0.0, "roughnessFactor": 1.0}}
    strength = float(track.emission[0].max()) if n else 0.0
    if strength > 0:
        index = _frame0_texture(b, grid, track.emission[0] / strength)
        material["emissiveTexture"] = _texture_info(index, grid)
        material["emissiveFactor"] = [1.0, 1.0, 1.0]
        if strength > 1:
            b.use_extension(EMISSIVE_STRENGTH)
            material["extensions"] = {EMISSIVE_STRENGTH: {"emissiveStrength": strength}}
    b.mesh_node(name, attributes, b.indices(triangles, len(source)), material,
                extras={"burnbake_vat": {"json": json_name, "layer": "mesh"}})
    return b.to_bytes(), uv_kind


def sprite_carrier(grid: Grid, lo: np.ndarray, hi: np.ndarray, *, name: str, layer: str,
                   json_name: str, color) -> bytes:
    """The .glb of S = grid.items quads: TEXCOORD_0 the corner in {0,1}^2, TEXCOORD_1 the slot's
    texel. POSITION spans the pool's bounds (lo, hi) diagonally so an engine's culling box
    holds every sprite; the VAT shader places each quad at its centre, facing the camera."""
    s = grid.items
    corner = np.tile(np.array([[0, 0], [1, 0], [1, 1], [0, 1]], np.float32), (s, 1))
    lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
    pick = np.stack([corner[:, 0], corner[:, 1], corner[:, 0]], 1)  # x, y, z along the diagonal
    position = (lo + pick * (hi - lo)).astype(np.float32)
    texel = np.repeat(grid.texcoord(), 4, axis=0)
    quads = np.arange(s)[:, None] * 4 + np.array([0, 1, 2, 0, 2, 3])
    b = GlbBuilder("burnbake export (burnbake-vat/1)")
    attributes = {"POSITION": b.accessor(position, target=ARRAY_BUFFER, bounds=True),
                  "TEXCOORD_0": b.accessor(corner, target=ARRAY_BUFFER),
                  "TEXCOORD_1": b.accessor(texel, target=ARRAY_BUFFER)}
    material = {"name": f"{name}_{layer}_vat", "alphaMode": "BLEND", "doubleSided": True,
                "pbrMetallicRoughness": {"baseColorFactor": [*map(float, color), 1.0],
                                         "metallicFactor": 0.0, "roughnessFactor": 1.0}}
    b.mesh_node(f"{name}_{layer}", attributes, b.indices(quads.reshape(-1, 3), 4 * s), material,
                extras={"burnbake_vat": {"json": json_name, "layer": layer}})
    return b.to_bytes()
