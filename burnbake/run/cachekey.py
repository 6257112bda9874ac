"""The inputs key of a bake: what a cache was made from, for make-like up-to-date checks.

sha256 over the mesh's bytes (and the files it references: an OBJ's material libraries, a
glTF's buffers and images), the resolved preset (every value, overrides applied), the bake
settings that change the result (frames, fps, substeps, seed, ignition points as given, up
axis, metres per unit) and the burnbake version. Not the device: every backend gives the same
cache. Computed without building the model, so ``burnbake batch`` can tell which caches are
current without importing numba; ``bake()`` writes the same key into the cache it makes.
"""

from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path

from burnbake.physics.seeds import reduce_seed
from burnbake.base.version import __version__

_MTLLIB = re.compile(rb"^[ \t]*mtllib[ \t]+(.+?)[ \t]*$", re.MULTILINE)


def referenced_files(mesh: Path) -> list[Path]:
    """Files beside ``mesh`` that its loader also reads (the ones that exist, in order)."""
    out: list[Path] = []
    suffix = mesh.suffix.lower()
    try:
        if suffix == ".obj":
            with open(mesh, "rb") as f:
                head = f.read(1 << 20)  # mtllib lines come first in every exporter we know
            names = [m.decode("utf-8", "replace") for m in _MTLLIB.findall(head)]
        elif suffix == ".gltf":
            doc = json.loads(mesh.read_text(encoding="utf-8"))
            names = [item["uri"] for key in ("buffers", "images") for item in doc.get(key, [])
                     if isinstance(item, dict) and isinstance(item.get("uri"), str)
                     and not item["uri"].startswith("data:")]
        else:
            return out
    except (OSError, ValueError, AttributeError):
        return out  # the loader will say what is wrong with the file
    for name in names:
        path = mesh.parent / name
        if path.is_file() and path not in out:
            out.append(path)
    return out


def inputs_key(mesh, preset_hash: str, *, frames: tuple[int, int], fps: float, substeps: int,
               seed: int, ignite=(), up_axis: str = "Y", meters_per_unit: float = 1.0) -> str:
    """The key (64 hex digits). ``ignite``: the points as given (empty: the preset's sources);
    ``seed`` reduced as the bake reduces it, so 2**64 + 1 and 1 are one key."""
    mesh = Path(mesh)
    h = hashlib.sha256()
    for i, path in enumerate([mesh, *referenced_files(mesh)]):
        h.update(f"file {i} {path.name if i else ''}\n".encode())
        with open(path, "rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                h.update(chunk)
    settings = dict(frames=[int(frames[0]), int(frames[1])], fps=float(fps),
                    substeps=int(substeps), seed=reduce_seed(seed),
                    ignite=[[float(c) for c in p] for p in ignite], up_axis=str(up_axis),
                    meters_per_unit=float(meters_per_unit))
    h.update(f"\npreset {preset_hash}\n".encode())
    h.update(json.dumps(settings, sort_keys=True).encode())
    h.update(f"\nburnbake {__version__}".encode())
    return h.hexdigest()
