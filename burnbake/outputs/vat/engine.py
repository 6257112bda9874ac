"""What an export folder gets for the engines: shaders/ (the decoders) and NAME.html (the web
player). The exporter calls ``write_engine_files`` last, into its temporary folder, once
NAME.json, the carriers and the textures are there."""

from __future__ import annotations

import pathlib

from burnbake.outputs.vat.player import write_player
from burnbake.outputs.vat.shaders import write_shaders


def write_engine_files(folder, name: str, meta: dict | None = None,
                       textures: dict | None = None) -> list[pathlib.Path]:
    """Write ``folder``/shaders/* and ``folder``/``name``.html; returns their paths. meta:
    NAME.json's dict (read from the folder when None); textures: see write_player."""
    return write_shaders(folder) + [write_player(folder, name, meta, textures)]
