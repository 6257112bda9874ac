"""What is asked of a cache's frames and layers, checked before any work (the preview's and the
exports' --frames and --layers).

Frames are usdrecord FrameSpecs: ``START:END`` (inclusive), ``START:ENDxSTRIDE``, a single
frame, or several of these separated by commas. Layers are some of mesh, fire and smoke.
"""

from __future__ import annotations

import re

from burnbake.base.errors import InputError

LAYERS = ("mesh", "fire", "smoke")
_RANGE = re.compile(r"^\s*(-?\d+)\s*(?::\s*(-?\d+)\s*(?:x\s*(\d+)\s*)?)?$")


def parse_frame_spec(spec, available: list[int]) -> list[int]:
    """The frames ``spec`` names (None: every frame of the cache), in order, without repeats.
    InputError naming --frames for a malformed spec or a frame the cache does not have."""
    if spec is None:
        return list(available)
    if isinstance(spec, (list, tuple)):
        parts = [str(int(f)) for f in spec]
    else:
        parts = str(spec).split(",")
    frames: list[int] = []
    for part in parts:
        m = _RANGE.match(part)
        if not m:
            raise InputError("--frames", f"expected START:END[xSTRIDE] (e.g. 1:240x4), got {spec!r}")
        start = int(m.group(1))
        end = int(m.group(2)) if m.group(2) is not None else start
        stride = int(m.group(3)) if m.group(3) is not None else 1
        if end < start:
            raise InputError("--frames", f"expected START <= END, got {part.strip()!r}")
        if stride < 1:
            raise InputError("--frames", f"expected a stride >= 1, got {part.strip()!r}")
        for f in range(start, end + 1, stride):
            if f not in frames:
                frames.append(f)
    have = set(available)
    missing = [f for f in frames if f not in have]
    if missing:
        span = f"{available[0]}:{available[-1]}" if available else "none"
        raise InputError("--frames", f"frame {missing[0]} is not in the cache (its frames: {span})")
    return frames


def parse_layers(layers) -> tuple[str, ...]:
    """'mesh,fire,smoke' (any of them, any order) or a sequence → a tuple of layer names."""
    items = [s.strip() for s in (layers.split(",") if isinstance(layers, str) else layers)]
    items = [s for s in items if s]
    bad = [s for s in items if s not in LAYERS]
    if bad or not items:
        raise InputError("--layers", f"expected a comma-separated subset of {','.join(LAYERS)}, "
                         f"got {layers!r}")
    return tuple(dict.fromkeys(items))
