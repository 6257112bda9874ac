"""The engine decoders of the burnbake-vat/1 layout, shipped in the package (shaders/) and
written into every export folder's shaders/.

GLSL has no #include: the WebGL 2 vertex shaders carry a ``//#include burnbake_vat.glsl`` line
that ``shader_files`` replaces by the decoder, so every file written is self-contained and the
decoder exists once. Godot includes its .gdshaderinc itself (relative to the shader).
"""

from __future__ import annotations

import os
import pathlib
from importlib import resources

INCLUDE_LINE = "//#include burnbake_vat.glsl"
GLSL_DECODER = "burnbake_vat.glsl"
# every file of shaders/, by what it is
GODOT = ("burnbake_vat.gdshaderinc", "burnbake_vat.gdshader", "burnbake_vat_fire.gdshader",
         "burnbake_vat_smoke.gdshader")
UNITY = ("BurnbakeVAT.hlsl",)
UNREAL = ("burnbake_vat_unreal.hlsl", "burnbake_vat_unreal_sprite.hlsl")
WEBGL = (GLSL_DECODER, "burnbake_vat_mesh.vert", "burnbake_vat_mesh.frag",
         "burnbake_vat_sprite.vert", "burnbake_vat_sprite.frag")
ALL = GODOT + UNITY + UNREAL + WEBGL


def _source(name: str) -> str:
    return resources.files("burnbake.outputs.vat").joinpath("shaders", name).read_text("utf-8")


def shader_files() -> dict[str, str]:
    """{file name: text} of shaders/ as written into an export folder (includes resolved)."""
    decoder = _source(GLSL_DECODER).rstrip("\n")
    return {name: _source(name).replace(INCLUDE_LINE, decoder) for name in ALL}


def write_shaders(folder) -> list[pathlib.Path]:
    """Write shaders/ into ``folder`` (an export's temporary folder); returns the paths."""
    target = pathlib.Path(folder) / "shaders"
    target.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, text in shader_files().items():
        path = target / name
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(text, "utf-8")
        os.replace(tmp, path)
        paths.append(path)
    return paths
