"""Per-pixel shading: the visible triangle's interpolated attributes lit by a shadowed key light
and a sky fill, plus its emission; the ground plane where no triangle is nearer.

The scene constants travel in one float32 array ``scene`` (the indices below), the camera as
``view``/``intr``/``ortho`` (see raster), the key light's shadow map as ``smap`` (S·S,) float32
depths seen through ``light_view``/``light_intr`` (orthographic).
"""

from __future__ import annotations

import math

from burnbake.physics.jit import device
from burnbake.preview.color import ember_glow, luminance

# scene (N_SCENE,) float32: where each constant lives
EYE = 0  # camera position (3); for an orthographic camera, a point on its view axis
UP = 3  # unit up axis (3)
KEY_DIR = 6  # unit vector towards the key light (3)
KEY = 9  # key light radiance (3)
SKY = 12  # sky fill from above (3)
BOUNCE = 15  # ground bounce from below (3)
FLOOR = 18  # the ground's height along up
GROUND_ON = 19  # 1 draws the ground plane
GROUND_CENTER = 20  # centre of the ground disc (3)
GROUND_RADIUS = 23
GROUND_CELL = 24  # checker cell size
GROUND_ALBEDO = 25
GROUND_CONTRAST = 26
AXIS_U = 27  # the ground's two horizontal axes (3 each), for the checker
AXIS_V = 30
SHADOW_BIAS = 33  # depth bias of the shadow test (scene units)
SHADOW_OFFSET = 34  # the surface point is pushed this far along its normal before the test
EMBER_KELVIN_LO = 35
EMBER_KELVIN_HI = 36
EMBER_INTENSITY = 37
HAS_EMISSION = 38  # 1: the cache's emission primvar; 0: ember_glow of the temperature
N_SCENE = 39


@device(inline=True)
def shadow_visibility(x, y, z, smap, size, light_view, light_intr, bias):
    """Share of the key light reaching point (x, y, z): the depth test against the four nearest
    shadow-map texels, weighted bilinearly (a soft one-texel edge instead of stairs); 1 outside
    the map (nothing there casts a shadow)."""
    lx = light_view[0, 0] * x + light_view[0, 1] * y + light_view[0, 2] * z + light_view[0, 3]
    ly = light_view[1, 0] * x + light_view[1, 1] * y + light_view[1, 2] * z + light_view[1, 3]
    lz = light_view[2, 0] * x + light_view[2, 1] * y + light_view[2, 2] * z + light_view[2, 3]
    # texel centres at i + 0.5
    u = light_intr[2] + light_intr[0] * lx - 0.5
    v = light_intr[3] - light_intr[1] * ly - 0.5
    i0 = int(math.floor(u))
    j0 = int(math.floor(v))
    fu = u - i0
    fv = v - j0
    lit = 0.0
    for dj in range(2):
        for di in range(2):
            i = i0 + di
            j = j0 + dj
            w = (fu if di else 1.0 - fu) * (fv if dj else 1.0 - fv)
            if i < 0 or j < 0 or i >= size or j >= size or lz - bias <= smap[j * size + i]:
                lit += w
    return lit


@device(inline=True)
def pixel_ray(px, py, view, intr, ortho, scene):
    """Origin and direction (6 floats) of the ray through pixel (px, py)'s centre. The
    direction is not normalised: its forward (camera z) part is 1, so the ray parameter of a
    hit is its camera-space depth."""
    dx = (px + 0.5 - intr[2]) / intr[0]
    dy = -(py + 0.5 - intr[3]) / intr[1]
    if ortho:
        ox = scene[EYE] + dx * view[0, 0] + dy * view[1, 0]
        oy = scene[EYE + 1] + dx * view[0, 1] + dy * view[1, 1]
        oz = scene[EYE + 2] + dx * view[0, 2] + dy * view[1, 2]
        return ox, oy, oz, view[2, 0], view[2, 1], view[2, 2]
    rx = dx * view[0, 0] + dy * view[1, 0] + view[2, 0]
    ry = dx * view[0, 1] + dy * view[1, 1] + view[2, 1]
    rz = dx * view[0, 2] + dy * view[1, 2] + view[2, 2]
    return scene[EYE], scene[EYE + 1], scene[EYE + 2], rx, ry, rz


@device(inline=True)
def sky_fill(nx, ny, nz, scene):
    """Hemisphere light for normal n: the sky above blended into the bounce below."""
    s = 0.5 + 0.5 * (nx * scene[UP] + ny * scene[UP + 1] + nz * scene[UP + 2])
    return (scene[SKY] * s + scene[BOUNCE] * (1.0 - s),
            scene[SKY + 1] * s + scene[BOUNCE + 1] * (1.0 - s),
            scene[SKY + 2] * s + scene[BOUNCE + 2] * (1.0 - s))


@device(inline=True)
def ground_hit(ox, oy, oz, rx, ry, rz, scene):
    """Where the ray (origin o, direction r) meets the floor plane inside the ground disc, in
    front of the camera: (depth, gu, gv, x, y, z), the depth inf where it misses; gu, gv the
    hit's coordinates along the ground's axes from its centre."""
    ux = scene[UP]
    uy = scene[UP + 1]
    uz = scene[UP + 2]
    d_ground = math.inf
    gu = 0.0
    gv = 0.0
    hit_x = 0.0
    hit_y = 0.0
    hit_z = 0.0
    if scene[GROUND_ON] > 0.0:
        rd = rx * ux + ry * uy + rz * uz
        if rd != 0.0:
            s = (scene[FLOOR] - (ox * ux + oy * uy + oz * uz)) / rd
            if s > 0.0:
                hit_x = ox + rx * s
                hit_y = oy + ry * s
                hit_z = oz + rz * s
                hx = hit_x - scene[GROUND_CENTER]
                hy = hit_y - scene[GROUND_CENTER + 1]
                hz = hit_z - scene[GROUND_CENTER + 2]
                gu = hx * scene[AXIS_U] + hy * scene[AXIS_U + 1] + hz * scene[AXIS_U + 2]
                gv = hx * scene[AXIS_V] + hy * scene[AXIS_V + 1] + hz * scene[AXIS_V + 2]
                if gu * gu + gv * gv < scene[GROUND_RADIUS] * scene[GROUND_RADIUS]:
                    d_ground = s  # the ray's forward part is 1
    return d_ground, gu, gv, hit_x, hit_y, hit_z


@device(inline=True)
def shade_mesh(p, rx, ry, rz, tri, bary, corners, points, normals, n_idx, albedo, a_idx,
               emission, e_idx, temperature, t_idx, scene, smap, smap_size, light_view,
               light_intr, rgba, heat):
    """Pixel p where the ray r meets the mesh first: its triangle's interpolated attributes lit
    by the key light and the sky fill, plus its emission (rgba[p], heat[p]; see shade_pixel)."""
    lkx = scene[KEY_DIR]
    lky = scene[KEY_DIR + 1]
    lkz = scene[KEY_DIR + 2]
    t = tri[p]
    w1 = bary[p, 0]
    w2 = bary[p, 1]
    w0 = 1.0 - w1 - w2
    a = corners[t, 0]
    b = corners[t, 1]
    c = corners[t, 2]
    x = w0 * points[a, 0] + w1 * points[b, 0] + w2 * points[c, 0]
    y = w0 * points[a, 1] + w1 * points[b, 1] + w2 * points[c, 1]
    z = w0 * points[a, 2] + w1 * points[b, 2] + w2 * points[c, 2]
    # geometric normal (for the shadow offset, and where the shading normal is degenerate)
    e1x = points[b, 0] - points[a, 0]
    e1y = points[b, 1] - points[a, 1]
    e1z = points[b, 2] - points[a, 2]
    e2x = points[c, 0] - points[a, 0]
    e2y = points[c, 1] - points[a, 1]
    e2z = points[c, 2] - points[a, 2]
    gx = e1y * e2z - e1z * e2y
    gy = e1z * e2x - e1x * e2z
    gz = e1x * e2y - e1y * e2x
    gl = math.sqrt(gx * gx + gy * gy + gz * gz)
    if gl > 0.0:
        gx /= gl
        gy /= gl
        gz /= gl
    ia = n_idx[t, 0]
    ib = n_idx[t, 1]
    ic = n_idx[t, 2]
    nx = w0 * normals[ia, 0] + w1 * normals[ib, 0] + w2 * normals[ic, 0]
    ny = w0 * normals[ia, 1] + w1 * normals[ib, 1] + w2 * normals[ic, 1]
    nz = w0 * normals[ia, 2] + w1 * normals[ib, 2] + w2 * normals[ic, 2]
    nl = math.sqrt(nx * nx + ny * ny + nz * nz)
    if nl > 1e-12:
        nx /= nl
        ny /= nl
        nz /= nl
    else:
        nx = gx
        ny = gy
        nz = gz
    # two-sided: the side of the triangle the viewer sees, and the shading normal turned to
    # that side (not to the viewer: at a silhouette it may face a little away, as it does)
    if gx * rx + gy * ry + gz * rz > 0.0:
        gx = -gx
        gy = -gy
        gz = -gz
    if nx * gx + ny * gy + nz * gz < 0.0:
        nx = -nx
        ny = -ny
        nz = -nz
    ia = a_idx[t, 0]
    ib = a_idx[t, 1]
    ic = a_idx[t, 2]
    ar = w0 * albedo[ia, 0] + w1 * albedo[ib, 0] + w2 * albedo[ic, 0]
    ag = w0 * albedo[ia, 1] + w1 * albedo[ib, 1] + w2 * albedo[ic, 1]
    ab = w0 * albedo[ia, 2] + w1 * albedo[ib, 2] + w2 * albedo[ic, 2]
    if scene[HAS_EMISSION] > 0.0:
        ia = e_idx[t, 0]
        ib = e_idx[t, 1]
        ic = e_idx[t, 2]
        er = w0 * emission[ia, 0] + w1 * emission[ib, 0] + w2 * emission[ic, 0]
        eg = w0 * emission[ia, 1] + w1 * emission[ib, 1] + w2 * emission[ic, 1]
        eb = w0 * emission[ia, 2] + w1 * emission[ib, 2] + w2 * emission[ic, 2]
    else:
        temp = (w0 * temperature[t_idx[t, 0]] + w1 * temperature[t_idx[t, 1]]
                + w2 * temperature[t_idx[t, 2]])
        er, eg, eb = ember_glow(temp, scene[EMBER_KELVIN_LO], scene[EMBER_KELVIN_HI],
                                scene[EMBER_INTENSITY])
    ndl = nx * lkx + ny * lky + nz * lkz
    vis = 0.0
    if ndl > 0.0:
        off = scene[SHADOW_OFFSET]
        vis = shadow_visibility(x + gx * off, y + gy * off, z + gz * off, smap, smap_size,
                                light_view, light_intr, scene[SHADOW_BIAS])
    else:
        ndl = 0.0
    fr, fg, fb = sky_fill(nx, ny, nz, scene)
    k = ndl * vis
    rgba[p, 0] = ar * (scene[KEY] * k + fr) + er
    rgba[p, 1] = ag * (scene[KEY + 1] * k + fg) + eg
    rgba[p, 2] = ab * (scene[KEY + 2] * k + fb) + eb
    rgba[p, 3] = 1.0
    heat[p] = luminance(er, eg, eb)


@device(inline=True)
def shade_ground(p, d_ground, gu, gv, hit_x, hit_y, hit_z, intr, ortho, scene, smap,
                 smap_size, light_view, light_intr, rgba, heat):
    """Pixel p where the ray meets the ground disc first (at depth d_ground, ground coordinates
    gu, gv, point hit): the checker lit by the key light and the sky, fading out at the rim."""
    r = math.sqrt(gu * gu + gv * gv) / scene[GROUND_RADIUS]
    # the disc fades out over its outer third
    alpha = min(1.0, max(0.0, (1.0 - r) * 3.0))
    alpha = alpha * alpha * (3.0 - 2.0 * alpha)
    cell = scene[GROUND_CELL]
    parity = (int(math.floor(gu / cell)) + int(math.floor(gv / cell))) & 1
    # the checker fades where a cell gets under a few pixels (no moiré at the horizon)
    footprint = (1.0 if ortho else d_ground) / intr[1]
    fade = min(1.0, max(0.0, (cell / footprint - 3.0) / 6.0))
    albedo_g = scene[GROUND_ALBEDO] * (1.0 + scene[GROUND_CONTRAST] * fade
                                       * (1.0 if parity else -1.0))
    ndl = (scene[UP] * scene[KEY_DIR] + scene[UP + 1] * scene[KEY_DIR + 1]
           + scene[UP + 2] * scene[KEY_DIR + 2])
    vis = 0.0
    if ndl > 0.0:
        vis = shadow_visibility(hit_x, hit_y, hit_z, smap, smap_size, light_view,
                                light_intr, scene[SHADOW_BIAS])
    else:
        ndl = 0.0
    k = ndl * vis
    rgba[p, 0] = alpha * albedo_g * (scene[KEY] * k + scene[SKY])
    rgba[p, 1] = alpha * albedo_g * (scene[KEY + 1] * k + scene[SKY + 1])
    rgba[p, 2] = alpha * albedo_g * (scene[KEY + 2] * k + scene[SKY + 2])
    rgba[p, 3] = alpha
    heat[p] = 0.0


@device(inline=True)
def shade_pixel(p, width, depth, tri, bary, corners, points, normals, n_idx, albedo, a_idx,
                emission, e_idx, temperature, t_idx, view, intr, ortho, scene, smap, smap_size,
                light_view, light_intr, rgba, zout, heat):
    """Pixel p's premultiplied linear RGBA (rgba (H·W, 4) float32), depth (zout (H·W,) float32,
    camera-space z of the nearest opaque surface, inf where none) and heat (H·W,) float32
    (the luminance of its emission).

    The triangle tri[p] (where depth[p] is finite) is interpolated with bary[p]: points (V, 3)
    through corners (T, 3) int32, and normals, albedo (displayColor), emission (each (·, 3)
    float32) and temperature (·,) float32 through their own corner indices n_idx, a_idx, e_idx,
    t_idx (T, 3) int32, so vertex, face-varying, uniform and constant primvars all work.
    """
    px = p % width
    py = p // width
    ox, oy, oz, rx, ry, rz = pixel_ray(px, py, view, intr, ortho, scene)
    d_mesh = depth[p]
    d_ground, gu, gv, hit_x, hit_y, hit_z = ground_hit(ox, oy, oz, rx, ry, rz, scene)
    if d_mesh < d_ground:
        shade_mesh(p, rx, ry, rz, tri, bary, corners, points, normals, n_idx, albedo, a_idx,
                   emission, e_idx, temperature, t_idx, scene, smap, smap_size, light_view,
                   light_intr, rgba, heat)
        zout[p] = d_mesh
    elif d_ground < math.inf:
        shade_ground(p, d_ground, gu, gv, hit_x, hit_y, hit_z, intr, ortho, scene, smap,
                     smap_size, light_view, light_intr, rgba, heat)
        zout[p] = d_ground
    else:
        rgba[p, 0] = 0.0
        rgba[p, 1] = 0.0
        rgba[p, 2] = 0.0
        rgba[p, 3] = 0.0
        zout[p] = math.inf
        heat[p] = 0.0
