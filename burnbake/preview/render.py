"""The renderer's host driver: buffers, launch order, binning, the back-to-front sort.

One frame: project the mesh, bin its triangles into tiles and rasterise them (z-buffer,
triangle id, perspective-correct weights); the same for the key light's shadow map; shade every
pixel (mesh, else ground, else nothing); then the particles: shape, project and look each
sprite, sort them back to front (ties by index: deterministic), bin and splat them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from burnbake.base import config
from burnbake.preview import kernels as k
from burnbake.preview.camera import Camera, KeyLight
from burnbake.preview.frames import MeshFrame, SpriteFrame
from burnbake.preview.tonemap import srgb_lut
from burnbake.preview.shade import (AXIS_U, AXIS_V, BOUNCE, EMBER_INTENSITY, EMBER_KELVIN_HI, EMBER_KELVIN_LO,
                    EYE, FLOOR, GROUND_ALBEDO, GROUND_CELL, GROUND_CENTER, GROUND_CONTRAST,
                    GROUND_ON, GROUND_RADIUS, HAS_EMISSION, KEY, KEY_DIR, N_SCENE, SHADOW_BIAS,
                    SHADOW_OFFSET, SKY, UP)


@dataclass
class Ground:
    """The ground disc: floor height along up, centre (3,), radius, checker cell, and the two
    horizontal unit axes (3,) its checker runs along."""

    floor: float
    centre: np.ndarray
    radius: float
    cell: float
    axis_u: np.ndarray
    axis_v: np.ndarray


@dataclass
class Image:
    """A rendered frame: rgba (H, W, 4) float32 premultiplied linear, z (H, W) float32
    camera-space depth (inf: nothing), heat (H, W) float32 emission luminance."""

    rgba: np.ndarray
    z: np.ndarray
    heat: np.ndarray


def _tiles(width, height, tile):
    return (width + tile - 1) // tile, (height + tile - 1) // tile


class Renderer:
    """Renders MeshFrame + SpriteFrame through a Camera into an Image of (width, height)."""

    def __init__(self, width: int, height: int, *, shadow_size: int = config.PREVIEW_SHADOW_SIZE,
                 tile: int = config.PREVIEW_TILE):
        self.width, self.height, self.tile = int(width), int(height), int(tile)
        n = self.width * self.height
        self.depth = np.empty(n, np.float32)
        self.tri = np.zeros(n, np.int32)
        self.bary = np.zeros((n, 2), np.float32)
        self.shadow_size = int(shadow_size)
        self.smap = np.empty(self.shadow_size * self.shadow_size, np.float32)
        self._no_tri = np.zeros(1, np.int32)
        self._no_bary = np.zeros((1, 2), np.float32)
        self._lut = srgb_lut()

    def _raster(self, mesh: MeshFrame, cam: Camera, width, height, depth, tri, bary,
                depth_only):
        screen = np.empty((len(mesh.points), 4), np.float32)
        k.project_kernel(mesh.points, cam.view, cam.intr, cam.ortho, screen)
        rect = np.empty((len(mesh.corners), 4), np.int32)
        k.rect_kernel(mesh.corners, screen, np.float32(cam.near), width, height, rect)
        tx, ty = _tiles(width, height, self.tile)
        ptr, items = k.bin_rects(rect, np.arange(len(rect), dtype=np.int64), self.tile, tx, ty)
        k.raster_kernel(ptr, items, self.tile, tx, width, height, mesh.corners, screen,
                        cam.ortho, rect, depth, tri, bary, depth_only)

    def rasterize(self, mesh: MeshFrame, cam: Camera):
        """The camera's z-buffer of ``mesh`` alone: depth (H, W) float32 (inf: no triangle),
        tri (H, W) int32 and bary (H, W, 2) float32 perspective-correct weights of corners 1
        and 2 (valid where depth is finite). Views of the renderer's buffers."""
        w, h = self.width, self.height
        self._raster(mesh, cam, w, h, self.depth, self.tri, self.bary, False)
        return (self.depth.reshape(h, w), self.tri.reshape(h, w), self.bary.reshape(h, w, 2))

    def shadow_map(self, mesh: MeshFrame, light: KeyLight) -> np.ndarray:
        """The key light's depth map of ``mesh``: (S, S) float32 (a view of the buffer)."""
        self._raster(mesh, light.shadow, self.shadow_size, self.shadow_size, self.smap,
                     self._no_tri, self._no_bary, True)
        return self.smap.reshape(self.shadow_size, self.shadow_size)

    def scene_array(self, cam: Camera, light: KeyLight, ground: Ground | None, up,
                    has_emission: bool) -> np.ndarray:
        """The shading constants (shade.N_SCENE,) float32 of one frame."""
        s = np.zeros(N_SCENE, np.float32)
        s[EYE:EYE + 3] = cam.eye
        s[UP:UP + 3] = up
        s[KEY_DIR:KEY_DIR + 3] = light.direction
        s[KEY:KEY + 3] = config.PREVIEW_KEY
        s[SKY:SKY + 3] = config.PREVIEW_SKY
        s[BOUNCE:BOUNCE + 3] = config.PREVIEW_BOUNCE
        if ground is not None:
            s[GROUND_ON] = 1.0
            s[FLOOR] = ground.floor
            s[GROUND_CENTER:GROUND_CENTER + 3] = ground.centre
            s[GROUND_RADIUS] = ground.radius
            s[GROUND_CELL] = ground.cell
            s[AXIS_U:AXIS_U + 3] = ground.axis_u
            s[AXIS_V:AXIS_V + 3] = ground.axis_v
        s[GROUND_ALBEDO] = config.PREVIEW_GROUND_ALBEDO
        s[GROUND_CONTRAST] = config.PREVIEW_GROUND_CONTRAST
        s[SHADOW_BIAS] = 1.5 * light.texel
        s[SHADOW_OFFSET] = 1.0 * light.texel
        s[EMBER_KELVIN_LO], s[EMBER_KELVIN_HI] = config.PREVIEW_EMBER_KELVIN
        s[EMBER_INTENSITY] = config.PREVIEW_EMBER_INTENSITY
        s[HAS_EMISSION] = 1.0 if has_emission else 0.0
        return s

    def render(self, mesh: MeshFrame, sprites: SpriteFrame, cam: Camera, light: KeyLight,
               ground: Ground | None, up) -> Image:
        """One frame. ``up`` (3,) the unit up axis. The returned Image owns fresh arrays."""
        w, h = self.width, self.height
        self.shadow_map(mesh, light)
        self.rasterize(mesh, cam)
        rgba = np.empty((w * h, 4), np.float32)
        z = np.empty(w * h, np.float32)
        heat = np.empty(w * h, np.float32)
        scene = self.scene_array(cam, light, ground, up, mesh.has_emission)
        k.shade_kernel(w, self.depth, self.tri, self.bary, mesh.corners, mesh.points,
                       mesh.normals, mesh.n_idx, mesh.albedo, mesh.a_idx, mesh.emission,
                       mesh.e_idx, mesh.temperature, mesh.t_idx, cam.view, cam.intr, cam.ortho,
                       scene, self.smap, self.shadow_size, light.shadow.view, light.shadow.intr,
                       rgba, z, heat)
        if sprites.count:
            self._sprites(sprites, cam, light, z, rgba, heat)
        return Image(rgba.reshape(h, w, 4), z.reshape(h, w), heat.reshape(h, w))

    def _sprites(self, sp: SpriteFrame, cam: Camera, light: KeyLight, zbuf, rgba, heat):
        n = sp.count
        w, h = self.width, self.height
        centers = np.empty((n, 3), np.float32)
        axes = np.empty((n, 3, 3), np.float32)
        vel = np.empty((n, 3), np.float32)
        radius = np.empty(n, np.float32)
        k.axes_kernel(sp.positions, sp.orientations, sp.scales, sp.proto, sp.bounds, sp.pool,
                      sp.xforms, sp.velocities, centers, axes, vel, radius)
        screen = np.zeros((n, 4), np.float32)
        conic = np.zeros((n, 3), np.float32)
        rect = np.empty((n, 4), np.int32)
        k.sprite_kernel(centers, axes, vel, radius, cam.view, cam.intr, cam.ortho,
                        np.float32(config.PREVIEW_FIRE_STRETCH), np.float32(cam.near), w, h,
                        screen, conic, rect)
        emit = np.empty((n, 3), np.float32)
        tint = np.empty((n, 3), np.float32)
        opacity = np.empty(n, np.float32)
        lo, hi = config.PREVIEW_FIRE_KELVIN
        k.flame_kernel(0, sp.fire_temperature, sp.fire_colors, sp.use_temperature,
                       np.float32(lo), np.float32(hi), np.float32(config.PREVIEW_FIRE_INTENSITY),
                       emit, tint, opacity)
        smoke_light = (np.asarray(config.PREVIEW_SKY, np.float32)
                       + np.float32(config.PREVIEW_SMOKE_KEY) * np.asarray(config.PREVIEW_KEY,
                                                                           np.float32))
        k.puff_kernel(sp.n_fire, sp.smoke_colors, sp.smoke_alpha, smoke_light,
                      np.float32(config.PREVIEW_SMOKE_DENSITY), emit, tint, opacity)
        # back to front; equal depths in index order
        order = np.lexsort((np.arange(n), -screen[:, 2].astype(np.float64))).astype(np.int64)
        tx, ty = _tiles(w, h, self.tile)
        ptr, items = k.bin_rects(rect, order, self.tile, tx, ty)
        k.splat_kernel(ptr, items, self.tile, tx, w, h, rect, screen, conic, emit, tint,
                       opacity, np.float32(config.PREVIEW_SOFT_DEPTH), zbuf, rgba, heat)

    def tonemap(self, image: Image, exposure: float = config.PREVIEW_EXPOSURE,
                background=config.PREVIEW_BACKGROUND) -> np.ndarray:
        """(H, W, 3) uint8 sRGB of ``image`` over ``background``."""
        h, w = image.z.shape
        out = np.empty((h * w, 3), np.uint8)
        k.tonemap_kernel(image.rgba.reshape(-1, 4), np.asarray(background, np.float32),
                         np.float32(2.0 ** exposure), self._lut, out)
        return out.reshape(h, w, 3)
