"""NAME.html: the self-contained WebGL 2 player of an export folder (no network; opens from
file://). The page embeds NAME.json, the carriers' TEXCOORD_0/1 and indices, every texture as
half floats (uploaded as RGB16F/RGBA16F) and the GLSL decoder of shaders/; web/player.js
draws the mesh and the sprites with it from the JSON's camera (the preview's). Arrays are
zlib-deflated, then base64 (the browser inflates them with DecompressionStream); textures
store each frame as its difference from the one before (see _texture_payload).

``write_player(folder, name)`` reads what the exporter already wrote into ``folder`` (the
JSON, the .glb carriers and the textures), so the page plays the files as an engine would get
them; the exporter may hand over ``meta`` and ``textures`` it still holds to skip reading back.
"""

from __future__ import annotations

import base64
import functools
import json
import os
import pathlib
import struct
import zlib
from concurrent.futures import ThreadPoolExecutor
from importlib import resources

import numpy as np

from burnbake.outputs.vat.shaders import shader_files

# what the page uploads of each texture: its channels (the rest of RGBA is constant in the
# layout) and how it stores them. Positions, emission and the sprites stay half floats; the
# albedo goes as 8-bit sRGB (an SRGB8 texture: texelFetch gives back linear values, and 8-bit
# sRGB is what a display shows of a base colour anyway) and the octahedral normals as 8-bit
# unorm (within a degree): together a third of the page for a crate.
TEXTURES = {("mesh", "position"): (3, "half"), ("mesh", "normal"): (2, "unorm8"),
            ("mesh", "albedo"): (3, "srgb8"), ("mesh", "emission"): (3, "half"),
            ("fire", "position"): (4, "half"), ("fire", "color"): (3, "half"),
            ("smoke", "position"): (4, "half"), ("smoke", "color"): (4, "half")}
LAYERS = ("mesh", "fire", "smoke")
WEB_SHADERS = ("burnbake_vat_mesh.vert", "burnbake_vat_mesh.frag", "burnbake_vat_sprite.vert",
               "burnbake_vat_sprite.frag")
_GLB_MAGIC, _JSON_CHUNK, _BIN_CHUNK = 0x46546C67, 0x4E4F534A, 0x004E4942
_COMPONENTS = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32,
               5126: np.float32}
_WIDTHS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}


def read_glb(path) -> dict[str, np.ndarray]:
    """The first mesh of a .glb, its primitives concatenated: {'indices': (T*3,) uint32, and
    per attribute name (TEXCOORD_0, TEXCOORD_1, POSITION, ...) (V, k) float32}."""
    blob = pathlib.Path(path).read_bytes()
    magic, _, total = struct.unpack_from("<III", blob, 0)
    if magic != _GLB_MAGIC or total > len(blob):
        raise ValueError(f"{path}: not a whole glTF binary")
    gltf, binary, offset = None, b"", 12
    while offset < total:
        length, kind = struct.unpack_from("<II", blob, offset)
        chunk = blob[offset + 8: offset + 8 + length]
        if kind == _JSON_CHUNK:
            gltf = json.loads(chunk)
        elif kind == _BIN_CHUNK:
            binary = chunk
        offset += 8 + length

    def accessor(index: int) -> np.ndarray:
        acc = gltf["accessors"][index]
        view = gltf["bufferViews"][acc["bufferView"]]
        dtype = np.dtype(_COMPONENTS[acc["componentType"]]).newbyteorder("<")
        width = _WIDTHS[acc["type"]]
        start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
        stride = view.get("byteStride") or dtype.itemsize * width
        rows = np.ndarray((acc["count"], width), dtype, binary, start, (stride, dtype.itemsize))
        if acc.get("normalized"):
            return rows.astype(np.float32) / np.iinfo(dtype).max
        return rows.astype(np.float32 if dtype.kind == "f" else np.uint32)

    out: dict[str, list] = {}
    base = 0
    for prim in gltf["meshes"][0]["primitives"]:
        attrs = {name: accessor(i) for name, i in prim["attributes"].items()}
        count = len(next(iter(attrs.values())))
        idx = (accessor(prim["indices"]).reshape(-1) if "indices" in prim
               else np.arange(count, dtype=np.uint32))
        out.setdefault("indices", []).append(idx + base)
        for name, a in attrs.items():
            out.setdefault(name, []).append(a)
        base += count
    return {k: np.concatenate(v) for k, v in out.items()}


def read_texture(path) -> np.ndarray:
    """(H, W, C) values of an export's texture, row 0 the image's top row: an EXR's channels
    (R, G, B, A) in their stored type (half or float, through OpenEXR: 4x faster than
    OpenImageIO's conversion), a 16-bit PNG's as float32 stored / 65535."""
    path = pathlib.Path(path)
    if path.suffix.lower() == ".exr":
        import OpenEXR

        with OpenEXR.File(str(path), separate_channels=True) as exr:
            channels = exr.channels()
            names = [c for c in "RGBA" if c in channels] or sorted(channels)
            return np.stack([channels[c].pixels for c in names], axis=-1)
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise ValueError(f"{path}: {oiio.geterror()}")
    try:
        pixels = inp.read_image(0, 0, 0, inp.spec().nchannels, "float")
    finally:
        inp.close()
    if pixels is None:
        raise ValueError(f"{path}: unreadable image")
    return np.asarray(pixels, np.float32)


# zlib level 1: on these arrays level 6 is 15% smaller but 4x slower, and the page is written
# inside the export's time
DEFLATE_LEVEL = 1


def _b64(array: np.ndarray) -> str:
    """base64 of the zlib-deflated little-endian bytes of ``array``."""
    raw = np.ascontiguousarray(array).astype(array.dtype.newbyteorder("<")).tobytes()
    return base64.b64encode(zlib.compress(raw, DEFLATE_LEVEL)).decode("ascii")


@functools.cache
def _byte_table(storage: str) -> np.ndarray:
    """(65536,) uint8: the 8-bit storage of every half float, by its bit pattern (a table: the
    sRGB power over a whole texture takes seconds, a lookup a fraction of one)."""
    v = np.arange(65536, dtype=np.uint16).view(np.float16).astype(np.float64)
    v = np.clip(np.nan_to_num(v, nan=0.0), 0.0, 1.0)
    if storage == "srgb8":
        v = np.where(v <= 0.0031308, 12.92 * v, 1.055 * v ** (1.0 / 2.4) - 0.055)
    return np.round(v * 255.0).astype(np.uint8)


def _encode(values: np.ndarray, storage: str) -> np.ndarray:
    """(H, W, C) texture values -> the page's integers: half-float bit patterns (uint16), or
    uint8 (unorm8: round(v * 255); srgb8: the sRGB encoding of linear v), from the halves."""
    if values.dtype != np.float16:  # float EXR or PNG: to half, inf beyond its range
        values = np.clip(values, -65504.0, 65504.0).astype(np.float16)
    bits = np.ascontiguousarray(values).view(np.uint16)
    return bits if storage == "half" else _byte_table(storage)[bits]


def _texture_payload(image: np.ndarray, channels: int, storage: str, frame_count: int) -> dict:
    """A texture as the page holds it: ``channels`` of the (H, W, C) image encoded as
    ``storage`` (see TEXTURES), each frame's block of rows stored as its difference from the
    previous frame's (wrapping integers; the page adds them back up). deflate's 32 KB window
    cannot reach the previous frame of a wide texture, and a vertex that did not move, or whose
    colour did not change, differs by 0: a crate's positions deflate to 0.4x of the plain halves."""
    h, w = image.shape[:2]
    img = image.reshape(h, w, -1)
    if img.shape[2] < channels:  # a grey or RGB file where the page takes more: pad with 1
        img = np.concatenate([img, np.ones((h, w, channels - img.shape[2]), img.dtype)], 2)
    frames = _encode(img[:, :, :channels], storage).reshape(frame_count, -1)
    delta = frames.copy()
    delta[1:] -= frames[:-1]
    return {"width": int(w), "height": int(h), "channels": channels, "storage": storage,
            "frame_values": int(frames.shape[1]), "data": _b64(delta)}


def _carrier_payload(folder: pathlib.Path, layer: str, info: dict) -> dict:
    glb = read_glb(folder / info["carrier"])
    carrier = {"uv1": _b64(glb["TEXCOORD_1"][:, :2].astype(np.float32)),
               "indices": _b64(glb["indices"].astype(np.uint32)),
               "index_count": int(len(glb["indices"]))}
    if layer != "mesh":
        carrier["uv0"] = _b64(glb["TEXCOORD_0"][:, :2].astype(np.float32))
    return carrier


def _payload(folder: pathlib.Path, meta: dict, textures: dict) -> dict:
    """{layer: {carrier, textures: {kind: texture payload}}} of the layers the JSON lists. The
    textures are read and deflated on threads (OpenImageIO and zlib release the GIL)."""
    jobs = []
    for layer in LAYERS:
        info = meta.get(layer)
        if isinstance(info, dict):
            jobs += [(layer, kind, name) for kind, name in info["textures"].items()
                     if (layer, kind) in TEXTURES]

    def texture(job):
        layer, kind, name = job
        image = textures.get(name)
        if image is None:
            image = read_texture(folder / name)
        return _texture_payload(image, *TEXTURES[(layer, kind)], int(meta["frame_count"]))

    out = {layer: {"carrier": _carrier_payload(folder, layer, meta[layer]), "textures": {}}
           for layer in LAYERS if isinstance(meta.get(layer), dict)}
    with ThreadPoolExecutor(max_workers=min(4, os.cpu_count() or 1)) as pool:
        for (layer, kind, _), payload in zip(jobs, pool.map(texture, jobs)):
            out[layer]["textures"][kind] = payload
    return out


def _web(name: str) -> str:
    return resources.files("burnbake.outputs.vat").joinpath("web", name).read_text("utf-8")


def player_html(folder, name: str, meta: dict | None = None, textures: dict | None = None) -> str:
    """The page's text for the export ``name`` in ``folder`` (see the module docstring)."""
    folder = pathlib.Path(folder)
    if meta is None:
        meta = json.loads((folder / f"{name}.json").read_text("utf-8"))
    textures = textures or {}
    shaders = shader_files()
    data = {"meta": meta, "shaders": {k: shaders[k] for k in WEB_SHADERS},
            **_payload(folder, meta, textures)}
    # "</" cannot close the <script> that holds the JSON once escaped
    text = json.dumps(data, separators=(",", ":")).replace("</", "<\\/")
    page = _web("player.html")
    title = str(meta.get("source", name)).replace("&", "&amp;").replace("<", "&lt;")
    return (page.replace("__TITLE__", title).replace("__SCRIPT__", _web("player.js"))
            .replace("__DATA__", text))


def write_player(folder, name: str, meta: dict | None = None,
                 textures: dict | None = None) -> pathlib.Path:
    """Write ``folder``/``name``.html (whole or not at all) and return its path.

    folder: the export folder holding NAME.json, the carriers and the textures (the exporter's
    temporary folder); meta: NAME.json's dict (read from the folder when None); textures:
    {file name in the JSON: (H, W, C) float32 as written, row 0 the top row} for any the
    caller still holds (the rest are read from the folder)."""
    path = pathlib.Path(folder) / f"{name}.html"
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(player_html(folder, name, meta, textures), "utf-8")
    os.replace(tmp, path)
    return path
