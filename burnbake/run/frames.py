"""Frame ranges as the command line and manifests give them (no numba here: batch plans with it)."""

from __future__ import annotations

from burnbake.base.errors import InputError

# Frame numbers a cache may hold: USD time codes are doubles and burnbake's counts int32, so a
# frame beyond ±(2³¹ − 1) is refused before any arithmetic on it (2⁶³ − 2 once divided by zero).
FRAME_LIMIT = 2**31 - 1


def parse_frames(spec) -> tuple[int, int]:
    """'A:B' (inclusive) or 'N' (frames 1..N is not implied: a single frame N) → (start, end)."""
    if isinstance(spec, (tuple, list)):
        start, end = (int(spec[0]), int(spec[1]))
    else:
        text = str(spec).strip()
        try:
            if ":" in text:
                a, b = text.split(":", 1)
                start, end = int(a), int(b)
            else:
                start = end = int(text)
        except ValueError:
            raise InputError("--frames", f"expected START:END (e.g. 1:240), got {spec!r}") from None
    if end < start:
        raise InputError("--frames", f"expected START <= END, got {start}:{end}")
    if not (-FRAME_LIMIT <= start and end <= FRAME_LIMIT):
        raise InputError("--frames", f"expected frames in [{-FRAME_LIMIT}, {FRAME_LIMIT}], got "
                                     f"{start}:{end}")
    return start, end
