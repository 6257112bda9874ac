"""The preview renderer's CPU launchers (it runs on the CPU only, so they live with it): ``prange`` loops over vertices, tiles, pixels, sprites.

Each kernel runs a per-element function of burnbake.preview (raster, shade, sprites, tonemap)
for every element, the way a CUDA launcher will. Triangles and sprites are binned into square
screen tiles first (``bin_rects``, sequential); one thread draws a whole tile, its triangles in
index order and its sprites in the given order, so no two threads touch a pixel and the image
does not depend on the thread count.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import prange

from burnbake.physics.jit import FASTMATH
from burnbake.preview.raster import project_vertex, raster_tile, triangle_rect
from burnbake.preview.shade import shade_pixel
from burnbake.preview.sprites import flame_look, instance_axes, project_sprite, puff_look, splat_tile
from burnbake.preview.tonemap import tonemap_pixel

# No NRT: the kernels and the functions they call allocate nothing (as on a GPU)
_JIT = dict(parallel=True, cache=True, nogil=True, error_model="numpy", fastmath=FASTMATH,
            _nrt=False)
# The per-vertex and per-sprite passes take well under a millisecond: threads would cost more
# than they save (each parallel region ends in a barrier, and on a busy 2-core machine a
# descheduled thread holds the other up for a whole time slice)
_SERIAL = dict(_JIT, parallel=False)


@numba.njit(**_SERIAL)
def project_kernel(points, view, intr, ortho, screen):
    for v in prange(points.shape[0]):
        project_vertex(v, points, view, intr, ortho, screen)


@numba.njit(**_SERIAL)
def rect_kernel(corners, screen, near, width, height, rect):
    for t in prange(corners.shape[0]):
        triangle_rect(t, corners, screen, near, width, height, rect)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def bin_rects(rect, order, tile, tiles_x, tiles_y):
    """Tile lists of the rectangles rect (N, 4) int32 taken in ``order`` (N,) int64: items
    [ptr[k], ptr[k + 1]) of tile k = ty·tiles_x + tx, each list in ``order``'s order. Returns
    (ptr (tiles + 1,) int64, items (M,) int32). Empty rectangles (x0 > x1) are left out."""
    n_tiles = tiles_x * tiles_y
    counts = np.zeros(n_tiles + 1, np.int64)
    for k in range(order.shape[0]):
        i = order[k]
        if rect[i, 0] > rect[i, 2] or rect[i, 1] > rect[i, 3]:
            continue
        for ty in range(rect[i, 1] // tile, rect[i, 3] // tile + 1):
            for tx in range(rect[i, 0] // tile, rect[i, 2] // tile + 1):
                counts[ty * tiles_x + tx + 1] += 1
    ptr = np.cumsum(counts)
    fill = ptr[:-1].copy()
    items = np.empty(ptr[-1], np.int32)
    for k in range(order.shape[0]):
        i = order[k]
        if rect[i, 0] > rect[i, 2] or rect[i, 1] > rect[i, 3]:
            continue
        for ty in range(rect[i, 1] // tile, rect[i, 3] // tile + 1):
            for tx in range(rect[i, 0] // tile, rect[i, 2] // tile + 1):
                j = ty * tiles_x + tx
                items[fill[j]] = i
                fill[j] += 1
    return ptr, items


@numba.njit(**_JIT)
def raster_kernel(ptr, items, tile, tiles_x, width, height, corners, screen, ortho, rect,
                  depth, tri, bary, depth_only):
    for k in prange(ptr.shape[0] - 1):
        raster_tile(k, ptr, items, tile, tiles_x, width, height, corners, screen, ortho, rect,
                    depth, tri, bary, depth_only)


@numba.njit(**_JIT)
def shade_kernel(width, depth, tri, bary, corners, points, normals, n_idx, albedo, a_idx,
                 emission, e_idx, temperature, t_idx, view, intr, ortho, scene, smap, smap_size,
                 light_view, light_intr, rgba, zout, heat):
    for p in prange(depth.shape[0]):
        shade_pixel(p, width, depth, tri, bary, corners, points, normals, n_idx, albedo, a_idx,
                    emission, e_idx, temperature, t_idx, view, intr, ortho, scene, smap,
                    smap_size, light_view, light_intr, rgba, zout, heat)


@numba.njit(**_SERIAL)
def axes_kernel(positions, orientations, scales, proto, bounds, pool, xforms, velocities,
                centers, axes, vel_out, radius):
    for i in prange(positions.shape[0]):
        instance_axes(i, positions, orientations, scales, proto, bounds, pool, xforms,
                      velocities, centers, axes, vel_out, radius)


@numba.njit(**_SERIAL)
def sprite_kernel(centers, axes, vel, radius, view, intr, ortho, stretch, near, width, height,
                  screen, conic, rect):
    for i in prange(centers.shape[0]):
        project_sprite(i, centers, axes, vel, radius, view, intr, ortho, stretch, near, width,
                       height, screen, conic, rect)


@numba.njit(**_SERIAL)
def flame_kernel(first, temperature, colors, use_temperature, kelvin_lo, kelvin_hi, intensity,
                 emit, tint, opacity):
    # the flames are sprites first .. first + F
    for i in prange(first, first + temperature.shape[0]):
        flame_look(i, first, temperature, colors, use_temperature, kelvin_lo, kelvin_hi,
                   intensity, emit, tint, opacity)


@numba.njit(**_SERIAL)
def puff_kernel(first, colors, alpha, light, density, emit, tint, opacity):
    for i in prange(first, first + alpha.shape[0]):
        puff_look(i, first, colors, alpha, light, density, emit, tint, opacity)


@numba.njit(**_JIT)
def splat_kernel(ptr, items, tile, tiles_x, width, height, rect, screen, conic, emit, tint,
                 opacity, soft, zbuf, rgba, heat):
    # one tile a thread, its sprites in the order they were binned (back to front)
    for k in prange(ptr.shape[0] - 1):
        splat_tile(k, ptr, items, tile, tiles_x, width, height, rect, screen, conic, emit,
                   tint, opacity, soft, zbuf, rgba, heat)


@numba.njit(**_SERIAL)
def tonemap_kernel(rgba, background, scale, lut, out):
    # serial: it runs on the preview's writer thread, beside the renderer's parallel kernels
    # (numba's workqueue threading layer cannot launch from two threads at once), in ~2 ms
    for p in range(rgba.shape[0]):
        tonemap_pixel(p, rgba, background, scale, lut, out)
