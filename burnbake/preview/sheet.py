"""The contact sheet: one PNG grid of tone-mapped frames, each labelled with its frame number."""

from __future__ import annotations

import math
import os
import pathlib

import numpy as np

from burnbake.base import config
from burnbake.preview.exr import temporary_beside

LABEL_PX = 14  # label text height at a 256-pixel-wide thumbnail (scaled with it)
GAP = 4  # pixels between thumbnails
SHEET_BACKGROUND = (24, 24, 28)


class ContactSheet:
    """Collects thumbnails of (H, W, 3) uint8 frames as they are rendered; save() writes the grid.

    Thumbnails are at most ``thumb`` pixels wide (aspect kept); the grid has about as many
    columns as rows."""

    def __init__(self, path, thumb: int = config.PREVIEW_SHEET_THUMB):
        self.path = pathlib.Path(path)
        self.thumb = int(thumb)
        self.items: list[tuple[int, object]] = []

    def add(self, frame: int, rgb: np.ndarray) -> None:
        from PIL import Image

        im = Image.fromarray(rgb)
        if im.width > self.thumb:
            im = im.resize((self.thumb, max(1, round(im.height * self.thumb / im.width))),
                           Image.LANCZOS)
        self.items.append((int(frame), im))

    def save(self) -> pathlib.Path:
        """Write the sheet (temporary beside it, then renamed); returns its path."""
        from PIL import Image, ImageDraw, ImageFont

        n = len(self.items)
        tw = max(im.width for _, im in self.items)
        th = max(im.height for _, im in self.items)
        cols = max(1, math.ceil(math.sqrt(n * th / tw)))
        rows = math.ceil(n / cols)
        sheet = Image.new("RGB", (cols * tw + (cols + 1) * GAP, rows * th + (rows + 1) * GAP),
                          SHEET_BACKGROUND)
        draw = ImageDraw.Draw(sheet)
        size = max(9, round(LABEL_PX * tw / 256))
        try:
            font = ImageFont.load_default(size=size)
        except TypeError:  # Pillow before 10.1: one small bitmap font
            font = ImageFont.load_default()
        for k, (frame, im) in enumerate(self.items):
            x = GAP + (k % cols) * (tw + GAP)
            y = GAP + (k // cols) * (th + GAP)
            sheet.paste(im, (x, y))
            label = f"{frame}"
            box = draw.textbbox((0, 0), label, font=font)
            pad = max(2, size // 4)
            draw.rectangle([x, y, x + box[2] + 2 * pad, y + box[3] + 2 * pad], fill=(0, 0, 0))
            draw.text((x + pad, y + pad), label, fill=(255, 255, 255), font=font)
        tmp = temporary_beside(self.path)
        try:
            sheet.save(tmp, format="PNG")
            os.replace(tmp, self.path)
        finally:
            if tmp.exists():
                tmp.unlink()
        return self.path
