"""Vertex-animation textures (the burnbake-vat/1 layout, docs/vat.md) made from a cache.

The package, by what its modules hold: layout (the texel grid, bounds, octahedral normals),
collect (the cache's frames as per-vertex and per-slot arrays), images (EXR and 16-bit PNG
files), textures (the tracks in the layout's encodings), glb and carriers (the glTF carriers),
export (the folder, whole or not at all).
"""

from burnbake.outputs.vat.export import write_vat

__all__ = ["write_vat"]
