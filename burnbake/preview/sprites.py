"""Fire and smoke as soft camera-facing sprites: per-instance shape, projection, look, splat.

Each particle instance is read generally (PointInstancer: position, orientation, non-uniform
scale, its prototype's box; the instancer's own transform) and drawn as the ellipse its box's
ellipsoid projects to, stretched along its velocity: a flame moving fast becomes a streak, one
with a tall Mesh prototype a tall flame. Flames add their blackbody radiance; smoke is laid
over what is behind it with its opacity, so the caller draws the sprites back to front.

Arrays (N sprites): positions, scales, velocities (N, 3) float32; orientations (N, 4) float32
(i, j, k, real); proto, pool (N,) int32; bounds (P, 2, 3) float32 prototype boxes; xforms
(K, 3, 4) float32 one affine transform per pool (the instancer's local-to-world).
"""

from __future__ import annotations

import math

from burnbake.physics.jit import device
from burnbake.preview.color import blackbody, luminance


@device(inline=True)
def instance_axes(i, positions, orientations, scales, proto, bounds, pool, xforms, velocities,
                  centers, axes, vel_out, radius):
    """Instance i's world ellipsoid: centers (N, 3) float32, axes (N, 3, 3) float32 (axes[i, k]
    the half-axis along the prototype's local axis k, after scale, orientation and the
    instancer's transform), vel_out (N, 3) float32 its world velocity, radius (N,) float32 the
    longest half-axis. A PointInstancer applies scale, then orientation, then position."""
    qx = orientations[i, 0]
    qy = orientations[i, 1]
    qz = orientations[i, 2]
    qw = orientations[i, 3]
    qn = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    if qn > 0.0:
        qx /= qn
        qy /= qn
        qz /= qn
        qw /= qn
    else:
        qw = 1.0
    # rotation matrix of the unit quaternion (columns are the turned local axes)
    r00 = 1.0 - 2.0 * (qy * qy + qz * qz)
    r01 = 2.0 * (qx * qy - qz * qw)
    r02 = 2.0 * (qx * qz + qy * qw)
    r10 = 2.0 * (qx * qy + qz * qw)
    r11 = 1.0 - 2.0 * (qx * qx + qz * qz)
    r12 = 2.0 * (qy * qz - qx * qw)
    r20 = 2.0 * (qx * qz - qy * qw)
    r21 = 2.0 * (qy * qz + qx * qw)
    r22 = 1.0 - 2.0 * (qx * qx + qy * qy)
    j = proto[i]
    m = pool[i]
    # the prototype box's centre and half size, scaled
    c0 = 0.5 * (bounds[j, 0, 0] + bounds[j, 1, 0]) * scales[i, 0]
    c1 = 0.5 * (bounds[j, 0, 1] + bounds[j, 1, 1]) * scales[i, 1]
    c2 = 0.5 * (bounds[j, 0, 2] + bounds[j, 1, 2]) * scales[i, 2]
    lx = positions[i, 0] + r00 * c0 + r01 * c1 + r02 * c2
    ly = positions[i, 1] + r10 * c0 + r11 * c1 + r12 * c2
    lz = positions[i, 2] + r20 * c0 + r21 * c1 + r22 * c2
    for a in range(3):
        centers[i, a] = (xforms[m, a, 0] * lx + xforms[m, a, 1] * ly + xforms[m, a, 2] * lz
                         + xforms[m, a, 3])
        vel_out[i, a] = (xforms[m, a, 0] * velocities[i, 0] + xforms[m, a, 1] * velocities[i, 1]
                         + xforms[m, a, 2] * velocities[i, 2])
    longest = 0.0
    for k in range(3):
        h = 0.5 * (bounds[j, 1, k] - bounds[j, 0, k]) * abs(scales[i, k])
        if k == 0:
            ax = r00 * h
            ay = r10 * h
            az = r20 * h
        elif k == 1:
            ax = r01 * h
            ay = r11 * h
            az = r21 * h
        else:
            ax = r02 * h
            ay = r12 * h
            az = r22 * h
        wx = xforms[m, 0, 0] * ax + xforms[m, 0, 1] * ay + xforms[m, 0, 2] * az
        wy = xforms[m, 1, 0] * ax + xforms[m, 1, 1] * ay + xforms[m, 1, 2] * az
        wz = xforms[m, 2, 0] * ax + xforms[m, 2, 1] * ay + xforms[m, 2, 2] * az
        axes[i, k, 0] = wx
        axes[i, k, 1] = wy
        axes[i, k, 2] = wz
        longest = max(longest, math.sqrt(wx * wx + wy * wy + wz * wz))
    radius[i] = longest


@device(inline=True)
def project_sprite(i, centers, axes, vel, radius, view, intr, ortho, stretch, near, width,
                   height, screen, conic, rect):
    """Sprite i on screen: screen[i] = (x px, y px, depth, world radius) float32; conic[i] =
    (a, b, c) with the ellipse q = a·dx² + 2b·dx·dy + c·dy² ≤ 1; rect[i] = inclusive pixel
    bounds (x0 > x1: nothing to draw). The ellipse is the sum of the projected half-axes' outer
    products, plus the velocity times ``stretch`` seconds (the streak), plus half a pixel
    (so a far sprite stays a smooth dot rather than flickering between pixels)."""
    rect[i, 0] = 1
    rect[i, 1] = 1
    rect[i, 2] = 0
    rect[i, 3] = 0
    cx = centers[i, 0]
    cy = centers[i, 1]
    cz = centers[i, 2]
    x = view[0, 0] * cx + view[0, 1] * cy + view[0, 2] * cz + view[0, 3]
    y = view[1, 0] * cx + view[1, 1] * cy + view[1, 2] * cz + view[1, 3]
    z = view[2, 0] * cx + view[2, 1] * cy + view[2, 2] * cz + view[2, 3]
    screen[i, 2] = z
    screen[i, 3] = radius[i]
    if not radius[i] > 0.0:
        return
    if ortho:
        sx = intr[2] + intr[0] * x
        sy = intr[3] - intr[1] * y
        j00 = intr[0]
        j02 = 0.0
        j11 = -intr[1]
        j12 = 0.0
    else:
        if not z - radius[i] > near:  # reaches behind the near plane: left out
            return
        iz = 1.0 / z
        sx = intr[2] + intr[0] * x * iz
        sy = intr[3] - intr[1] * y * iz
        # the projection's Jacobian at the centre (camera space → pixels)
        j00 = intr[0] * iz
        j02 = -intr[0] * x * iz * iz
        j11 = -intr[1] * iz
        j12 = intr[1] * y * iz * iz
    screen[i, 0] = sx
    screen[i, 1] = sy
    sxx = 0.25
    sxy = 0.0
    syy = 0.25
    for k in range(4):
        if k < 3:
            wx = axes[i, k, 0]
            wy = axes[i, k, 1]
            wz = axes[i, k, 2]
        else:
            wx = vel[i, 0] * stretch
            wy = vel[i, 1] * stretch
            wz = vel[i, 2] * stretch
        vx = view[0, 0] * wx + view[0, 1] * wy + view[0, 2] * wz
        vy = view[1, 0] * wx + view[1, 1] * wy + view[1, 2] * wz
        vz = view[2, 0] * wx + view[2, 1] * wy + view[2, 2] * wz
        px = j00 * vx + j02 * vz
        py = j11 * vy + j12 * vz
        sxx += px * px
        sxy += px * py
        syy += py * py
    det = sxx * syy - sxy * sxy
    if not det > 0.0:
        return
    conic[i, 0] = syy / det
    conic[i, 1] = -sxy / det
    conic[i, 2] = sxx / det
    rx = math.sqrt(sxx)
    ry = math.sqrt(syy)
    x0 = max(0, int(math.ceil(sx - rx - 0.5)))
    x1 = min(width - 1, int(math.floor(sx + rx - 0.5)))
    y0 = max(0, int(math.ceil(sy - ry - 0.5)))
    y1 = min(height - 1, int(math.floor(sy + ry - 0.5)))
    if x0 > x1 or y0 > y1:
        return
    rect[i, 0] = x0
    rect[i, 1] = y0
    rect[i, 2] = x1
    rect[i, 3] = y1


@device(inline=True)
def flame_look(i, first, temperature, colors, use_temperature, kelvin_lo, kelvin_hi, intensity,
               emit, tint, opacity):
    """Sprite i's radiance emit (N, 3) float32, sprite i being flame j = i − first of the pool's
    temperature (F,) and colors (F, 3) float32: a blackbody of kelvin_lo + (kelvin_hi −
    kelvin_lo)·t for burn:temperature t (1 at birth → 0), as bright as intensity·t; without a
    temperature its displayColor times intensity. Flames only add: tint and opacity are 0."""
    j = i - first
    if use_temperature:
        t = min(max(temperature[j], 0.0), 1.0)
        r, g, b = blackbody(kelvin_lo + (kelvin_hi - kelvin_lo) * t)
        e = intensity * t
        emit[i, 0] = r * e
        emit[i, 1] = g * e
        emit[i, 2] = b * e
    else:
        emit[i, 0] = colors[j, 0] * intensity
        emit[i, 1] = colors[j, 1] * intensity
        emit[i, 2] = colors[j, 2] * intensity
    for c in range(3):
        tint[i, c] = 0.0
    opacity[i] = 0.0


@device(inline=True)
def puff_look(i, first, colors, alpha, light, density, emit, tint, opacity):
    """Sprite i, puff j = i − first of the pool's colors (S, 3) and alpha (S,) float32: tint
    (N, 3) float32 its displayColor lit by ``light`` (3,) (the sky fill and a share of the key:
    smoke scatters, it has no facing), opacity (N,) float32 its opacity (burn:opacity or
    displayOpacity) times density. Smoke emits nothing."""
    j = i - first
    for c in range(3):
        tint[i, c] = colors[j, c] * light[c]
        emit[i, c] = 0.0
    opacity[i] = min(1.0, max(0.0, alpha[j] * density))


@device(inline=True)
def splat_sprite(i, rect, x0, y0, x1, y1, width, screen, conic, emit, tint, opacity, soft,
                 zbuf, rgba, heat):
    """Lay sprite i over the pixels of rect[i] ∩ [x0, x1] × [y0, y1] of rgba (H·W, 4) float32
    (premultiplied) and heat (H·W,) float32: weight w = (1 − q)² inside the ellipse, faded where
    the sprite's front (a sphere of its radius) nears the opaque depth zbuf (H·W,) float32 (soft
    particles: no hard line where a flame meets the surface, nothing drawn behind it); then
    rgba ← rgba·(1 − α) + tint·α + emit·w with α = opacity·w."""
    ax0 = max(rect[i, 0], x0)
    ax1 = min(rect[i, 2], x1)
    ay0 = max(rect[i, 1], y0)
    ay1 = min(rect[i, 3], y1)
    if ax0 > ax1 or ay0 > ay1:
        return
    sx = screen[i, 0]
    sy = screen[i, 1]
    z = screen[i, 2]
    r = screen[i, 3]
    ca = conic[i, 0]
    cb = conic[i, 1]
    cc = conic[i, 2]
    er = emit[i, 0]
    eg = emit[i, 1]
    eb = emit[i, 2]
    el = luminance(er, eg, eb)
    tr = tint[i, 0]
    tg = tint[i, 1]
    tb = tint[i, 2]
    op = opacity[i]
    inv_soft = 1.0 / (soft * r)
    for py in range(ay0, ay1 + 1):
        dy = py + 0.5 - sy
        for px in range(ax0, ax1 + 1):
            dx = px + 0.5 - sx
            q = ca * dx * dx + 2.0 * cb * dx * dy + cc * dy * dy
            if q >= 1.0:
                continue
            p = py * width + px
            front = z - r * math.sqrt(1.0 - q)
            fade = (zbuf[p] - front) * inv_soft
            if not fade > 0.0:
                continue
            w = (1.0 - q) * (1.0 - q) * min(fade, 1.0)
            a = op * w
            keep = 1.0 - a
            rgba[p, 0] = rgba[p, 0] * keep + tr * a + er * w
            rgba[p, 1] = rgba[p, 1] * keep + tg * a + eg * w
            rgba[p, 2] = rgba[p, 2] * keep + tb * a + eb * w
            rgba[p, 3] = rgba[p, 3] * keep + a
            heat[p] = heat[p] * keep + el * w


@device(inline=True)
def splat_tile(k, ptr, items, tile, tiles_x, width, height, rect, screen, conic, emit, tint,
               opacity, soft, zbuf, rgba, heat):
    """Tile k: splat its sprites items[ptr[k]:ptr[k + 1]] in that order (back to front)."""
    x0 = (k % tiles_x) * tile
    y0 = (k // tiles_x) * tile
    x1 = min(x0 + tile, width) - 1
    y1 = min(y0 + tile, height) - 1
    for m in range(ptr[k], ptr[k + 1]):
        splat_sprite(items[m], rect, x0, y0, x1, y1, width, screen, conic, emit, tint, opacity,
                     soft, zbuf, rgba, heat)
