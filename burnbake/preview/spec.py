"""What a preview is asked for, checked before any work: frames, output names, size, layers.

Frames are usdrecord FrameSpecs: ``START:END`` (inclusive), ``START:ENDxSTRIDE``, a single
frame, or several of these separated by commas. Output names carry a ``#`` run that becomes the
frame number, zero-padded to the run's length (``turntable.####.exr`` → ``turntable.0009.exr``).
"""

from __future__ import annotations

import pathlib
import re

from burnbake.base.errors import InputError
# frames and layers are what every consumer of a cache is asked for (the exports too), so they
# live on the base floor; re-exported here under the preview's names
from burnbake.base.framespec import LAYERS, parse_frame_spec, parse_layers  # noqa: F401

FORMATS = {".exr": "exr", ".png": "png"}
MAX_SIZE = 8192


class OutputPattern:
    """An output name with one ``#`` run for the frame number; ``path(frame)`` fills it in.

    The format is the suffix's (.exr or .png), checked against ``fmt`` when one is given. A name
    without ``#`` is accepted for a single frame only. InputError naming --output otherwise.
    """

    def __init__(self, pattern, frames: list[int], fmt: str | None = None):
        self.pattern = str(pattern)
        name = pathlib.Path(self.pattern).name
        runs = re.findall(r"#+", name)
        if "#" in str(pathlib.Path(self.pattern).parent):
            raise InputError("--output", f"the frame placeholder must be in the file name, got {self.pattern!r}")
        if len(runs) > 1:
            raise InputError("--output", f"expected one run of '#' for the frame number, got {name!r}")
        if not runs and len(frames) > 1:
            raise InputError("--output", f"{len(frames)} frames need a '#' placeholder for the frame "
                             f"number (e.g. turntable.####.exr), got {name!r}")
        suffix = pathlib.Path(self.pattern).suffix.lower()
        if suffix not in FORMATS:
            raise InputError("--output", f"expected a .exr or .png file name, got {name!r}")
        self.format = FORMATS[suffix]
        if fmt is not None and fmt != self.format:
            raise InputError("--format", f"{fmt} does not match the output name {name!r} "
                             f"(expected a .{fmt} name)")
        self.width = len(runs[0]) if runs else 0

    def path(self, frame: int) -> pathlib.Path:
        if not self.width:
            return pathlib.Path(self.pattern)
        number = f"{frame:0{self.width}d}" if frame >= 0 else f"-{-frame:0{self.width}d}"
        parent = pathlib.Path(self.pattern).parent
        return parent / re.sub(r"#+", number, pathlib.Path(self.pattern).name)


def parse_size(size) -> tuple[int, int]:
    """'WxH' or (w, h) → (w, h), each in [16, MAX_SIZE]."""
    if isinstance(size, (tuple, list)) and len(size) == 2:
        w, h = size
    else:
        m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", str(size))
        if not m:
            raise InputError("--size", f"expected WIDTHxHEIGHT (e.g. 512x512), got {size!r}")
        w, h = m.groups()
    w, h = int(w), int(h)
    if not (16 <= w <= MAX_SIZE and 16 <= h <= MAX_SIZE):
        raise InputError("--size", f"expected each side in [16, {MAX_SIZE}], got {w}x{h}")
    return w, h
