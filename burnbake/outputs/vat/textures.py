"""The tracks' textures in the layout's encodings (docs/vat.md) and their part of NAME.json."""

from __future__ import annotations

import numpy as np

from burnbake.outputs.vat.images import SUFFIX, write_texture
from burnbake.outputs.vat.layout import Grid, bounds, normalise, oct_encode


def _rgba(rgb: np.ndarray, alpha) -> np.ndarray:
    """(F, N, 3) and a scalar or (F, N) alpha → (F, N, 4) float32."""
    a = np.broadcast_to(np.asarray(alpha, np.float32), rgb.shape[:2])[..., None]
    return np.concatenate([rgb.astype(np.float32), a], -1)


def _scale(values: np.ndarray, precision: str) -> float:
    """emission_scale: 1 for EXR (HDR as is); for png16 the largest value (so RGB lies in [0, 1])."""
    if precision != "png16":
        return 1.0
    top = float(values.max()) if values.size else 0.0
    return top if top > 0 else 1.0


def _files(name: str, precision: str, **stems) -> dict[str, str]:
    return {key: f"{name}_{stem}{SUFFIX[precision]}" for key, stem in stems.items()}


def write_mesh_textures(folder, name: str, track, grid: Grid, precision: str) -> dict:
    """Write NAME_pos/nrm/col/emi of ``track`` (MeshTrack) into ``folder``; the JSON "mesh"
    entry (without the carrier)."""
    lo, hi = bounds(track.points)
    scale = _scale(track.emission, precision)
    files = _files(name, precision, position="pos", normal="nrm", albedo="col", emission="emi")
    octa = (oct_encode(track.normals) + 1.0) * 0.5
    images = {
        "position": _rgba(normalise(track.points, lo, hi), 1.0),
        "normal": _rgba(np.concatenate([octa, np.zeros(octa.shape[:2] + (1,))], -1), 1.0),
        "albedo": _rgba(track.albedo, 1.0),
        "emission": _rgba(track.emission / scale, 1.0),
    }
    for key, per_frame in images.items():
        write_texture(folder / files[key], grid.texture(per_frame), precision)
    return {"vertex_count": grid.items, "face_count": int(len(track.triangles)), **grid.to_json(),
            "bounds_min": lo.tolist(), "bounds_max": hi.tolist(), "emission_scale": scale,
            "textures": files,
            "encodings": {"position": "rgb=(p-min)/extent", "normal": "octahedral rg=(oct+1)/2",
                          "albedo": "linear rgb",
                          "emission": "linear rgb * emission_scale"}}


def write_sprite_textures(folder, name: str, layer: str, track, grid: Grid,
                          precision: str) -> dict:
    """Write NAME_LAYER_pos/col of ``track`` (SpriteTrack) into ``folder``; its JSON entry
    (without the carrier). Dead slots are 0 in every channel."""
    live = track.live
    lo, hi = bounds(track.centre, live)
    size_max = float(track.size.max()) if track.size.size else 0.0
    live_f = live.astype(np.float32)
    size = track.size / size_max if size_max > 0 else np.zeros_like(track.size)
    position = _rgba(normalise(track.centre, lo, hi) * live_f[..., None], size)
    if layer == "fire":
        scale = _scale(track.color, precision)
        color = _rgba(track.color / scale, live_f)
        encodings = {"position": "rgb=(c-min)/extent, a=size/size_max (0 = dead)",
                     "color": "linear rgb * emission_scale (emission), a=1 (0 = dead)"}
    else:
        scale = 1.0
        color = _rgba(track.color, track.opacity * live_f)
        encodings = {"position": "rgb=(c-min)/extent, a=size/size_max (0 = dead)",
                     "color": "linear rgb (displayColor), a=opacity"}
    files = _files(name, precision, position=f"{layer}_pos", color=f"{layer}_col")
    write_texture(folder / files["position"], grid.texture(position), precision)
    write_texture(folder / files["color"], grid.texture(color * live_f[..., None]), precision)
    return {"slot_count": grid.items, **grid.to_json(), "bounds_min": lo.tolist(),
            "bounds_max": hi.tolist(), "size_max": size_max, "emission_scale": scale,
            "textures": files, "encodings": encodings}
