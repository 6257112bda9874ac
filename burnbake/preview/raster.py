"""Z-buffered triangle rasterisation: per-vertex projection and per-triangle coverage of a tile.

A camera is a view matrix ``view`` (3, 4) float32 (rows: right, up, forward; camera space
x = view[0]·(p, 1) and so on, forward = +z) and intrinsics ``intr`` (4,) float32 (fx, fy, cx,
cy) in pixels; ``ortho`` selects the orthographic projection (the key light's shadow map).
Pixel (i, j) has its centre at (i + 0.5, j + 0.5); screen y grows downwards.

Coverage is decided on vertex positions snapped to 1/SUBPIXEL of a pixel with exact integer
edge functions and a tie rule, so a pixel centre on an edge shared by two triangles is drawn by
exactly one of them: no cracks, no double coverage, the same result on every target.
"""

from __future__ import annotations

import math

from burnbake.physics.jit import device

SUBPIXEL = 256.0
# beyond this many pixels off screen a projected corner is a near-plane artefact, not geometry
GUARD_PX = 1.0e6


@device(inline=True)
def project_vertex(v, points, view, intr, ortho, screen):
    """screen[v] = (x px, y px, depth, 1/depth) of points[v] (V, 3) float32; depth is the
    camera-space z (scene units along the view axis). screen (V, 4) float32. With a
    perspective camera a point at or behind the eye gets depth ≤ 0 (its triangles are left out)."""
    x = points[v, 0]
    y = points[v, 1]
    z = points[v, 2]
    cx = view[0, 0] * x + view[0, 1] * y + view[0, 2] * z + view[0, 3]
    cy = view[1, 0] * x + view[1, 1] * y + view[1, 2] * z + view[1, 3]
    cz = view[2, 0] * x + view[2, 1] * y + view[2, 2] * z + view[2, 3]
    if ortho:
        screen[v, 0] = intr[2] + intr[0] * cx
        screen[v, 1] = intr[3] - intr[1] * cy
        screen[v, 2] = cz
        screen[v, 3] = 1.0
    elif cz > 0.0:
        iz = 1.0 / cz
        screen[v, 0] = intr[2] + intr[0] * cx * iz
        screen[v, 1] = intr[3] - intr[1] * cy * iz
        screen[v, 2] = cz
        screen[v, 3] = iz
    else:
        screen[v, 0] = 0.0
        screen[v, 1] = 0.0
        screen[v, 2] = cz
        screen[v, 3] = 0.0


@device(inline=True)
def triangle_rect(t, corners, screen, near, width, height, rect):
    """rect[t] = (x0, y0, x1, y1) int32, the inclusive pixel range triangle t can cover, or
    x0 > x1 when it covers none: a corner nearer than ``near``, a corner far off screen, zero
    area (a removed face collapsed to a point) or no pixel centre inside its box.
    corners (T, 3) int32 vertex indices; screen (V, 4) float32 from project_vertex."""
    rect[t, 0] = 1
    rect[t, 1] = 1
    rect[t, 2] = 0
    rect[t, 3] = 0
    xmin = 1.0e30
    ymin = 1.0e30
    xmax = -1.0e30
    ymax = -1.0e30
    for k in range(3):
        v = corners[t, k]
        if not screen[v, 2] >= near:  # also NaN
            return
        x = screen[v, 0]
        y = screen[v, 1]
        if not (abs(x) < GUARD_PX and abs(y) < GUARD_PX):
            return
        xmin = min(xmin, x)
        xmax = max(xmax, x)
        ymin = min(ymin, y)
        ymax = max(ymax, y)
    # pixels whose centres i + 0.5 lie in [min, max]
    x0 = max(0, int(math.ceil(xmin - 0.5)))
    x1 = min(width - 1, int(math.floor(xmax - 0.5)))
    y0 = max(0, int(math.ceil(ymin - 0.5)))
    y1 = min(height - 1, int(math.floor(ymax - 0.5)))
    if x0 > x1 or y0 > y1:
        return
    rect[t, 0] = x0
    rect[t, 1] = y0
    rect[t, 2] = x1
    rect[t, 3] = y1


@device(inline=True)
def owns_edge(ex, ey):
    """The tie rule: a pixel centre exactly on an edge belongs to the triangle that runs the edge
    in the direction (ex, ey) that is 'positive' (down, or right along a horizontal edge); its
    neighbour runs the same edge the other way."""
    return ey > 0 or (ey == 0 and ex > 0)


@device(inline=True)
def cover_triangle(t, corners, screen, ortho, rect, x0, y0, x1, y1, width, depth, tri, bary,
                   depth_only):
    """Rasterise triangle t into the pixels of rect[t] ∩ [x0, x1] × [y0, y1] with a z-test.

    depth (H·W,) float32 keeps the nearest camera-space depth; where triangle t is nearer it is
    written, with tri (H·W,) int32 ← t and bary (H·W, 2) float32 ← the perspective-correct
    weights of corners 1 and 2 (corner 0's is 1 − both), unless depth_only (the shadow map).
    Ties in depth keep the earlier triangle, so drawing a tile's triangles in index order is
    deterministic.
    """
    ax0 = max(rect[t, 0], x0)
    ax1 = min(rect[t, 2], x1)
    ay0 = max(rect[t, 1], y0)
    ay1 = min(rect[t, 3], y1)
    if ax0 > ax1 or ay0 > ay1:
        return
    i0 = corners[t, 0]
    i1 = corners[t, 1]
    i2 = corners[t, 2]
    # snapped integer positions (exact edge functions)
    xa = int(math.floor(screen[i0, 0] * SUBPIXEL + 0.5))
    ya = int(math.floor(screen[i0, 1] * SUBPIXEL + 0.5))
    xb = int(math.floor(screen[i1, 0] * SUBPIXEL + 0.5))
    yb = int(math.floor(screen[i1, 1] * SUBPIXEL + 0.5))
    xc = int(math.floor(screen[i2, 0] * SUBPIXEL + 0.5))
    yc = int(math.floor(screen[i2, 1] * SUBPIXEL + 0.5))
    area = (xb - xa) * (yc - ya) - (yb - ya) * (xc - xa)
    if area == 0:
        return
    # orient so that inside means every edge function ≥ 0; swap corners 1 and 2 if needed and
    # remember it for the weights
    swapped = area < 0
    if swapped:
        xb, xc = xc, xb
        yb, yc = yc, yb
        area = -area
    inv_area = 1.0 / area
    if ortho:
        z0 = screen[i0, 2]
        z1 = screen[i1, 2]
        z2 = screen[i2, 2]
    else:
        z0 = screen[i0, 3]
        z1 = screen[i1, 3]
        z2 = screen[i2, 3]
    if swapped:
        z1, z2 = z2, z1
    own_a = owns_edge(xc - xb, yc - yb)  # edge b→c: the weight of a
    own_b = owns_edge(xa - xc, ya - yc)  # edge c→a: the weight of b
    own_c = owns_edge(xb - xa, yb - ya)  # edge a→b: the weight of c
    step = int(SUBPIXEL)
    half = step // 2
    for py in range(ay0, ay1 + 1):
        sy = py * step + half
        for px in range(ax0, ax1 + 1):
            sx = px * step + half
            ea = (xc - xb) * (sy - yb) - (yc - yb) * (sx - xb)
            eb = (xa - xc) * (sy - yc) - (ya - yc) * (sx - xc)
            ec = (xb - xa) * (sy - ya) - (yb - ya) * (sx - xa)
            if ea < 0 or eb < 0 or ec < 0:
                continue
            if (ea == 0 and not own_a) or (eb == 0 and not own_b) or (ec == 0 and not own_c):
                continue
            wa = ea * inv_area
            wb = eb * inv_area
            wc = ec * inv_area
            if ortho:
                d = wa * z0 + wb * z1 + wc * z2
                pb = wb
                pc = wc
            else:
                # 1/z is linear in screen space; the attributes' weights are w_k/z_k normalised
                iz = wa * z0 + wb * z1 + wc * z2
                if not iz > 0.0:
                    continue
                d = 1.0 / iz
                pb = wb * z1 * d
                pc = wc * z2 * d
            p = py * width + px
            if d < depth[p]:
                depth[p] = d
                if not depth_only:
                    tri[p] = t
                    if swapped:
                        bary[p, 0] = pc
                        bary[p, 1] = pb
                    else:
                        bary[p, 0] = pb
                        bary[p, 1] = pc


@device(inline=True)
def raster_tile(k, ptr, items, tile, tiles_x, width, height, corners, screen, ortho, rect,
                depth, tri, bary, depth_only):
    """Tile k (row-major, ``tile`` pixels a side): clear its depths to inf, then cover its
    triangles items[ptr[k]:ptr[k + 1]] in that order (see cover_triangle)."""
    x0 = (k % tiles_x) * tile
    y0 = (k // tiles_x) * tile
    x1 = min(x0 + tile, width) - 1
    y1 = min(y0 + tile, height) - 1
    for y in range(y0, y1 + 1):
        for x in range(x0, x1 + 1):
            depth[y * width + x] = math.inf
    for m in range(ptr[k], ptr[k + 1]):
        cover_triangle(items[m], corners, screen, ortho, rect, x0, y0, x1, y1, width, depth,
                       tri, bary, depth_only)
