"""A minimal glTF 2.0 binary (.glb) builder: one buffer, accessors, images, one mesh node.

glTF is JSON plus one little-endian binary chunk, so NumPy, json and struct write it exactly
(pygltflib would add a dependency for the same few dictionaries). Every bufferView starts on a
4-byte boundary, as the format requires of vertex data.
"""

from __future__ import annotations

import json
import struct

import numpy as np

_COMPONENT = {np.dtype(np.float32): 5126, np.dtype(np.uint32): 5125, np.dtype(np.uint16): 5123,
              np.dtype(np.uint8): 5121}
_TYPE = {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4"}
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963
NEAREST, CLAMP_TO_EDGE = 9728, 33071


class GlbBuilder:
    """Collects accessors and images into one buffer; ``to_bytes`` gives the .glb."""

    def __init__(self, generator: str):
        self.gltf: dict = {"asset": {"version": "2.0", "generator": generator},
                           "buffers": [], "bufferViews": [], "accessors": []}
        self.blob = bytearray()

    def _view(self, data: bytes, target: int | None = None) -> int:
        self.blob.extend(b"\0" * (-len(self.blob) % 4))
        view = {"buffer": 0, "byteOffset": len(self.blob), "byteLength": len(data)}
        if target is not None:
            view["target"] = target
        self.blob.extend(data)
        self.gltf["bufferViews"].append(view)
        return len(self.gltf["bufferViews"]) - 1

    def accessor(self, array: np.ndarray, *, target: int, bounds: bool = False) -> int:
        """An accessor over (n,) or (n, k) ``array`` (float32, uint32, uint16); ``bounds`` adds
        min and max (POSITION needs them)."""
        a = np.ascontiguousarray(array)
        width = 1 if a.ndim == 1 else a.shape[1]
        acc = {"bufferView": self._view(a.astype(a.dtype.newbyteorder("<")).tobytes(), target),
               "componentType": _COMPONENT[a.dtype], "count": int(len(a)), "type": _TYPE[width]}
        if bounds:
            flat = a.reshape(len(a), width).astype(np.float64)
            acc["min"] = [float(v) for v in flat.min(0)]
            acc["max"] = [float(v) for v in flat.max(0)]
        self.gltf["accessors"].append(acc)
        return len(self.gltf["accessors"]) - 1

    def indices(self, triangles: np.ndarray, vertex_count: int) -> int:
        """The index accessor of (T, 3) ``triangles``: uint16 where the vertices fit, else uint32."""
        dtype = np.uint16 if vertex_count <= 65535 else np.uint32
        return self.accessor(np.asarray(triangles).reshape(-1).astype(dtype),
                             target=ELEMENT_ARRAY_BUFFER)

    def texture(self, png: bytes) -> int:
        """A texture of embedded PNG bytes, sampled at texel centres (nearest, clamped)."""
        g = self.gltf
        if "samplers" not in g:
            g["samplers"] = [{"magFilter": NEAREST, "minFilter": NEAREST,
                              "wrapS": CLAMP_TO_EDGE, "wrapT": CLAMP_TO_EDGE}]
        g.setdefault("images", []).append({"bufferView": self._view(png), "mimeType": "image/png"})
        g.setdefault("textures", []).append({"sampler": 0, "source": len(g["images"]) - 1})
        return len(g["textures"]) - 1

    def mesh_node(self, name: str, attributes: dict[str, int], indices: int,
                  material: dict, extras: dict | None = None) -> None:
        """The scene: one node holding one mesh of one triangle primitive."""
        g = self.gltf
        g["materials"] = [material]
        g["meshes"] = [{"name": name, "primitives": [
            {"attributes": attributes, "indices": indices, "material": 0, "mode": 4}]}]
        node = {"name": name, "mesh": 0}
        if extras:
            node["extras"] = extras
        g["nodes"] = [node]
        g["scenes"] = [{"name": name, "nodes": [0]}]
        g["scene"] = 0

    def use_extension(self, name: str) -> None:
        used = self.gltf.setdefault("extensionsUsed", [])
        if name not in used:
            used.append(name)

    def to_bytes(self) -> bytes:
        """The .glb: header, JSON chunk (space-padded), BIN chunk (zero-padded)."""
        self.blob.extend(b"\0" * (-len(self.blob) % 4))
        self.gltf["buffers"] = [{"byteLength": len(self.blob)}]
        text = json.dumps(self.gltf, separators=(",", ":")).encode()
        text += b" " * (-len(text) % 4)
        total = 12 + 8 + len(text) + 8 + len(self.blob)
        return (struct.pack("<III", 0x46546C67, 2, total)
                + struct.pack("<II", len(text), 0x4E4F534A) + text
                + struct.pack("<II", len(self.blob), 0x004E4942) + bytes(self.blob))
