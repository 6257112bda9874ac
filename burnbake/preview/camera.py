"""Cameras and the key light: the auto turntable, a camera prim of the cache, the shadow view.

A Camera is what the kernels take (see raster): ``view`` (3, 4) float32 rows right, up,
forward with their translations, ``intr`` (4,) float32 (fx, fy, cx, cy) in pixels, ``ortho``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from burnbake.base import config

UP_VECTORS = {"Y": np.array([0.0, 1.0, 0.0]), "Z": np.array([0.0, 0.0, 1.0])}
# the direction from the object to the camera at azimuth 0, and the one a quarter turn on:
# Y-up looks from +Z (the front of most Y-up assets), Z-up from -Y (Blender's front view)
FRONTS = {"Y": (np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])),
          "Z": (np.array([0.0, -1.0, 0.0]), np.array([1.0, 0.0, 0.0]))}


@dataclass
class Camera:
    """One frame's view: see the module docstring. eye (3,) float64 the position (for an
    orthographic camera a point on its view axis); near: nothing nearer is drawn."""

    view: np.ndarray
    intr: np.ndarray
    ortho: bool
    eye: np.ndarray
    near: float
    width: int
    height: int

    @property
    def forward(self) -> np.ndarray:
        return self.view[2, :3].astype(np.float64)

    @property
    def right(self) -> np.ndarray:
        return self.view[0, :3].astype(np.float64)

    def project(self, points) -> np.ndarray:
        """(N, 3) pixel x, y and depth of world points (N, 3), as project_vertex computes them."""
        p = np.asarray(points, np.float64) @ self.view[:, :3].T.astype(np.float64) + self.view[:, 3]
        f = self.intr.astype(np.float64)
        if self.ortho:
            return np.stack([f[2] + f[0] * p[:, 0], f[3] - f[1] * p[:, 1], p[:, 2]], 1)
        return np.stack([f[2] + f[0] * p[:, 0] / p[:, 2], f[3] - f[1] * p[:, 1] / p[:, 2],
                         p[:, 2]], 1)


def _view(eye, right, up, forward) -> np.ndarray:
    rot = np.stack([right, up, forward])
    return np.concatenate([rot, (-rot @ eye)[:, None]], 1).astype(np.float32)


def look_at(eye, target, up) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit (right, up, forward) of a camera at ``eye`` looking at ``target``, ``up`` kept up."""
    f = np.asarray(target, np.float64) - eye
    f /= np.linalg.norm(f)
    r = np.cross(f, up)
    if np.linalg.norm(r) < 1e-9:  # looking straight along up: any right will do
        r = np.cross(f, np.roll(up, 1))
    r /= np.linalg.norm(r)
    return r, np.cross(r, f), f


def look_camera(eye, target, up, *, width: int, height: int, fov: float | None = None,
                half_height: float | None = None) -> Camera:
    """A camera at ``eye`` looking at ``target``: perspective with a vertical ``fov`` (degrees),
    or orthographic showing ``half_height`` scene units above and below the centre."""
    eye = np.asarray(eye, np.float64)
    r, u, f = look_at(eye, target, np.asarray(up, np.float64))
    if half_height is not None:
        s = height / (2.0 * half_height)
        intr = np.array([s, s, width / 2.0, height / 2.0], np.float32)
        return Camera(_view(eye, r, u, f), intr, True, eye, -np.inf, width, height)
    fy = height / (2.0 * math.tan(math.radians(fov) / 2.0))
    intr = np.array([fy, fy, width / 2.0, height / 2.0], np.float32)
    distance = float(np.linalg.norm(np.asarray(target, np.float64) - eye))
    return Camera(_view(eye, r, u, f), intr, False, eye, distance * 1e-3, width, height)


def box_corners(box) -> np.ndarray:
    """(8, 3) corners of a (2, 3) box."""
    box = np.asarray(box, np.float64)
    return np.array([[box[i, 0], box[j, 1], box[k, 2]]
                     for i in (0, 1) for j in (0, 1) for k in (0, 1)])


def turn_angles(frames, turns: float) -> np.ndarray:
    """Azimuth (radians) of each frame: ``turns`` whole turns over the range, so the frame after
    the last would be the first again (a loop)."""
    f = np.asarray(frames, np.float64)
    if len(f) < 2:
        return np.zeros(len(f))
    span = (f[-1] - f[0]) * len(f) / (len(f) - 1)
    return 2.0 * math.pi * turns * (f - f[0]) / span


def orbit_cameras(boxes, angles, *, width: int, height: int, elevation: float, up_axis: str,
                  fov: float = config.PREVIEW_FOV, margin: float = config.PREVIEW_MARGIN):
    """One perspective Camera per azimuth in ``angles``, circling the centre of ``boxes``
    ((2, 3) or one per frame (K, 2, 3)) at ``elevation`` degrees, all at the one distance that
    keeps every corner of every box (grown by ``margin`` about the centre) inside every frame:
    the framing never changes while it turns. Per-frame boxes frame tighter than their union
    (smoke high up late and a wide object low down early need not share one box)."""
    up = UP_VECTORS[up_axis]
    front, side = FRONTS[up_axis]
    boxes = np.asarray(boxes, np.float64).reshape(-1, 2, 3)
    boxes = boxes[np.isfinite(boxes).all(axis=(1, 2)) & (boxes[:, 1] >= boxes[:, 0]).all(1)]
    centre = 0.5 * (boxes[:, 0].min(0) + boxes[:, 1].max(0))
    q = (np.concatenate([box_corners(b) for b in boxes]) - centre) * margin
    ty = math.tan(math.radians(fov) / 2.0)
    tx = ty * width / height
    el = math.radians(elevation)
    bases = []
    distance = 1e-9
    for a in angles:
        h = math.cos(a) * front + math.sin(a) * side
        f = -(math.cos(el) * h + math.sin(el) * up)
        r, u, f = look_at(centre - f, centre, up)
        x, y, z = q @ r, q @ u, q @ f
        # corner k is inside when |x| ≤ (d + z)·tx and |y| ≤ (d + z)·ty
        distance = max(distance, float(np.max(np.maximum(np.abs(x) / tx, np.abs(y) / ty) - z)))
        bases.append((r, u, f))
    fy = height / (2.0 * ty)
    intr = np.array([fy, fy, width / 2.0, height / 2.0], np.float32)
    cams = []
    for r, u, f in bases:
        eye = centre - distance * f
        cams.append(Camera(_view(eye, r, u, f), intr, False, eye, distance * 1e-3, width, height))
    return cams


def prim_camera(info: dict, *, width: int, height: int) -> Camera:
    """A Camera from CacheReader.camera's dict: the aperture's width fills the image width
    (square pixels); an orthographic camera keeps its aperture in scene units (tenths, as USD)."""
    m = info["transform"]  # camera-to-world, row vectors: rows 0..2 are its x, y, z axes
    r = m[0, :3] / np.linalg.norm(m[0, :3])
    u = m[1, :3] / np.linalg.norm(m[1, :3])
    f = -m[2, :3] / np.linalg.norm(m[2, :3])
    eye = m[3, :3].astype(np.float64)
    aperture = info["horizontal_aperture"]
    if not aperture > 0:
        raise ValueError("camera: horizontal aperture must be > 0")
    if info["projection"] == "orthographic":
        fx = width / (aperture * 0.1)  # USD apertures are in tenths of a scene unit
        ortho = True
    else:
        fx = width * info["focal_length"] / aperture
        ortho = False
    intr = np.array([fx, fx, width / 2.0, height / 2.0], np.float32)
    return Camera(_view(eye, r, u, f), intr, ortho, eye, 1e-6, width, height)


@dataclass
class KeyLight:
    """The key light for one frame: direction (3,) float64 towards the light and its shadow
    camera (orthographic, ``size`` texels a side, over the sphere around the animation's box);
    texel: one shadow texel in scene units."""

    direction: np.ndarray
    shadow: Camera
    texel: float


def key_light(camera: Camera, box, up_axis: str, size: int = config.PREVIEW_SHADOW_SIZE,
              azimuth: float = config.PREVIEW_KEY_AZIMUTH,
              elevation: float = config.PREVIEW_KEY_ELEVATION) -> KeyLight:
    """A key light ``azimuth`` degrees to the camera's left and ``elevation`` above the
    horizon: it turns with the camera, so every frame is lit from the same side."""
    up = UP_VECTORS[up_axis]
    f = camera.forward
    h = -(f - np.dot(f, up) * up)  # towards the camera, horizontal
    if np.linalg.norm(h) < 1e-9:
        h = -np.cross(camera.right, up)
    h /= np.linalg.norm(h)
    right = np.cross(-h, up)
    a, el = math.radians(azimuth), math.radians(elevation)
    hk = math.cos(a) * h - math.sin(a) * right
    direction = math.cos(el) * hk + math.sin(el) * up
    box = np.asarray(box, np.float64)
    centre = box.mean(0)
    radius = max(float(np.linalg.norm(box[1] - box[0])) / 2.0, 1e-6)
    eye = centre + direction * 2.0 * radius
    r, u, fw = look_at(eye, centre, up)
    intr = np.array([size / (2 * radius), size / (2 * radius), size / 2.0, size / 2.0],
                    np.float32)
    shadow = Camera(_view(eye, r, u, fw), intr, True, eye, 0.0, size, size)
    return KeyLight(direction, shadow, 2.0 * radius / size)
