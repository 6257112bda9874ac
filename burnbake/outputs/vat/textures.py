"""The tracks' textures in the layout's encodings (docs/vat.md) and their part of NAME.json.

Each image is built a frame at a time straight into the channel planes of the type its file
stores (images.STORED), so a 240-frame export holds one image and the tracks, not float64
copies of them; constant channels (A = 1, the normal's B = 0) are filled, not converted.
"""

from __future__ import annotations

import numpy as np

from burnbake.outputs.vat.images import STORED, SUFFIX, encode
from burnbake.outputs.vat.layout import Grid, bounds, extent, oct_encode


def _scale(values: np.ndarray, precision: str) -> float:
    """emission_scale: 1 for EXR (HDR as is); for png16 the largest value (so RGB lies in [0, 1])."""
    if precision != "png16":
        return 1.0
    top = float(values.max()) if values.size else 0.0
    return top if top > 0 else 1.0


def _files(name: str, precision: str, **stems) -> dict[str, str]:
    return {key: f"{name}_{stem}{SUFFIX[precision]}" for key, stem in stems.items()}


def _write(writer, path, grid: Grid, precision: str, values, constants=()) -> None:
    """Write (images.TextureWriter) the texture whose frame f holds ``values(f)`` → (N, k)
    floats, then the ``constants`` channels (4 channels in all)."""
    writer.write(path, grid.planes(STORED[precision], values, constants,
                                   encode=lambda v: encode(v, precision)), precision)


def _rgba(rgb: np.ndarray, alpha) -> np.ndarray:
    """(N, 3) and a scalar or (N,) alpha → (N, 4) float32."""
    out = np.empty((len(rgb), 4), np.float32)
    out[:, :3] = rgb
    out[:, 3] = alpha
    return out


def write_mesh_textures(writer, folder, name: str, track, grid: Grid, precision: str) -> dict:
    """Write NAME_pos/nrm/col/emi of ``track`` (MeshTrack) into ``folder``; the JSON "mesh"
    entry (without the carrier)."""
    lo, hi = bounds(track.points)
    inverse = (1.0 / extent(lo, hi)).astype(np.float32)
    low = lo.astype(np.float32)
    scale = _scale(track.emission, precision)
    files = _files(name, precision, position="pos", normal="nrm", albedo="col", emission="emi")

    _write(writer, folder / files["position"], grid, precision,
           lambda f: (track.points[f] - low) * inverse, (1.0,))
    # octahedral rg in [0, 1]; b = 0, a = 1
    _write(writer, folder / files["normal"], grid, precision,
           lambda f: (oct_encode(track.normals[f]) + 1.0) * 0.5, (0.0, 1.0))
    _write(writer, folder / files["albedo"], grid, precision, lambda f: track.albedo[f], (1.0,))
    _write(writer, folder / files["emission"], grid, precision,
           lambda f: track.emission[f] / np.float32(scale), (1.0,))
    return {"vertex_count": grid.items, "face_count": int(len(track.triangles)), **grid.to_json(),
            "bounds_min": lo.tolist(), "bounds_max": hi.tolist(), "emission_scale": scale,
            "textures": files,
            "encodings": {"position": "rgb=(p-min)/extent", "normal": "octahedral rg=(oct+1)/2",
                          "albedo": "linear rgb",
                          "emission": "linear rgb * emission_scale"}}


def write_sprite_textures(writer, folder, name: str, layer: str, track, grid: Grid,
                          precision: str) -> dict:
    """Write NAME_LAYER_pos/col of ``track`` (SpriteTrack) into ``folder``; its JSON entry
    (without the carrier). Dead slots are 0 in every channel."""
    live = track.live.astype(np.float32)
    lo, hi = bounds(track.centre, track.live)
    inverse = 1.0 / extent(lo, hi)
    size_max = float(track.size.max()) if track.size.size else 0.0
    fire = layer == "fire"
    scale = _scale(track.color, precision) if fire else 1.0

    def position(f):
        return _rgba((track.centre[f] - lo) * inverse * live[f][:, None],
                     track.size[f] / size_max if size_max > 0 else 0.0)

    def color(f):
        alpha = live[f] if fire else track.opacity[f] * live[f]
        return _rgba(track.color[f] / scale * live[f][:, None], alpha)

    files = _files(name, precision, position=f"{layer}_pos", color=f"{layer}_col")
    _write(writer, folder / files["position"], grid, precision, position)
    _write(writer, folder / files["color"], grid, precision, color)
    encodings = {"position": "rgb=(c-min)/extent, a=size/size_max (0 = dead)",
                 "color": ("linear rgb * emission_scale (emission), a=1 (0 = dead)" if fire
                           else "linear rgb (displayColor), a=opacity (0 = dead)")}
    return {"slot_count": grid.items, **grid.to_json(), "bounds_min": lo.tolist(),
            "bounds_max": hi.tolist(), "size_max": size_max, "emission_scale": scale,
            "textures": files, "encodings": encodings}
