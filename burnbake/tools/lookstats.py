"""How a cache looks, measured (issues 9 and 18): plain numpy over the arrays a cache holds.

    winding_numbers(points, faces, queries) -> (Q,) generalised winding numbers
    luminance(rgb) -> (...,) linear Rec. 709 luminance
    corner_normal_share(points, normals, faces, degrees) -> share of face corners whose
        normal is within `degrees` of their face's
    spearman(a, b) -> rank correlation
    look_stats(cache, ...) -> dict of every figure, from a cache file
    char_look_stats(cache, ...) -> dict of the char's figures (black char, glowing cracks, the
        front band's width, soot and ash), from a cache file

No numba and no physics: a cache is judged by what it holds, as a renderer would see it.
"""

from __future__ import annotations

import math

import numpy as np

# Rec. 709 / sRGB primaries, linear: the weights of Y
LUMA = np.array([0.2126, 0.7152, 0.0722])
# queries per block of the solid-angle sum (bounds memory at ~Q·F·24 bytes)
_CHUNK = 32


def luminance(rgb) -> np.ndarray:
    """Linear luminance of (..., 3) linear RGB."""
    return np.asarray(rgb, np.float64) @ LUMA


def winding_numbers(points, faces, queries) -> np.ndarray:
    """Generalised winding number (Jacobson et al. 2013) of the triangle mesh (points (V, 3),
    faces (F, 3)) at each query (Q, 3): the sum of the triangles' signed solid angles / 4π
    (Van Oosterom and Strackee's formula). 1 inside a closed outward mesh, 0 outside, about
    ½ on the surface and between 0 and 1 near holes. Zero-area faces add nothing."""
    p = np.asarray(points, np.float64)
    tri = p[np.asarray(faces, np.int64)]  # (F, 3, 3)
    q = np.asarray(queries, np.float64).reshape(-1, 3)
    out = np.zeros(len(q))
    for s in range(0, len(q), _CHUNK):
        d = tri[None, :, :, :] - q[s:s + _CHUNK, None, None, :]  # (C, F, 3, 3)
        a, b, c = d[:, :, 0], d[:, :, 1], d[:, :, 2]
        la, lb, lc = (np.linalg.norm(x, axis=-1) for x in (a, b, c))
        det = np.einsum("cfi,cfi->cf", a, np.cross(b, c))
        den = (la * lb * lc + np.einsum("cfi,cfi->cf", a, b) * lc
               + np.einsum("cfi,cfi->cf", a, c) * lb + np.einsum("cfi,cfi->cf", b, c) * la)
        out[s:s + _CHUNK] = 2.0 * np.arctan2(det, den).sum(axis=1)
    return out / (4.0 * math.pi)


def face_normals(points, faces) -> tuple[np.ndarray, np.ndarray]:
    """(unit normals (F, 3), twice the areas (F,)) of the triangles; a zero-area face's normal
    is 0."""
    p = np.asarray(points, np.float64)
    f = np.asarray(faces, np.int64)
    n = np.cross(p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]])
    area2 = np.linalg.norm(n, axis=1)
    unit = np.divide(n, area2[:, None], out=np.zeros_like(n), where=area2[:, None] > 0)
    return unit, area2


def corner_normal_share(points, normals, faces, degrees: float = 25.0) -> float:
    """The share of face corners (of faces with area) whose vertex normal is within `degrees`
    of the face's own normal: 1 where shading follows the facets, low where normals averaged
    across sharp edges bend the shading."""
    unit, area2 = face_normals(points, faces)
    keep = area2 > 0
    f = np.asarray(faces, np.int64)[keep]
    n = np.asarray(normals, np.float64)[f]  # (F', 3, 3)
    n /= np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-30)
    cos = np.einsum("fci,fi->fc", n, unit[keep])
    return float((cos >= math.cos(math.radians(degrees))).mean()) if len(f) else 1.0


def spearman(a, b) -> float:
    """Spearman's rank correlation of two equal-length sequences (ties get mean ranks); 0 when
    either is constant."""
    from scipy.stats import rankdata

    ra, rb = rankdata(a), rankdata(b)
    if np.ptp(ra) == 0 or np.ptp(rb) == 0:
        return 0.0
    return float(np.corrcoef(ra, rb)[0, 1])


def look_stats(cache, *, every: int = 6, inside_every: int = 12, corner_degrees: float = 25.0,
               span: tuple[int, int] | None = None) -> dict:
    """Issue 9's figures from a cache file.

    albedo_burnt_median: median albedo (displayColor) luminance of BURNT vertices at the first
    frame where ≥ 30% of the vertices are BURNT (None if none is); emission_burning_mean: the
    mean burn:emission luminance over BURNING vertices at the frame with the most of them;
    emission_cold_max: the largest emission component on a COLD vertex, any sampled frame;
    corner_share: corner_normal_share at the first frame (and corner_share_min over the
    sampled frames); inside_max: the largest share of visible flames with winding number > 0.5
    on that frame's mesh, every `inside_every` frames (inside_frames: each frame's share);
    spearman: rank correlation of live flames with BURNING vertices over every frame;
    early_pool: the largest share of the fire pool alive while under 2% of vertices burn;
    with span (first, last frame), spearman_span and early_pool_span over those frames too.
    States, like the figures, count output vertices (the cache's).
    """
    from pxr import Usd

    from burnbake.outputs.usd import read_cache_info, read_instancer_frame, read_mesh_frame
    from burnbake.physics import BURNING, BURNT, COLD

    info = read_cache_info(str(cache))
    stage = Usd.Stage.Open(str(cache))
    frames = info.frames
    burning = np.asarray(info.state_fractions["burning"])
    burnt = np.asarray(info.state_fractions["burnt"])
    live = np.asarray(info.fire_live, np.float64) if info.fire_live else np.zeros(len(frames))
    pool = 0
    if info.fire_live:
        pool = len(read_instancer_frame(stage, "Fire", frames[0])["ids"])
    out: dict = {"frames": len(frames), "vertices": info.vertices}

    at30 = np.flatnonzero(burnt >= 0.3)
    out["albedo_burnt_median"] = None
    if len(at30):
        m = read_mesh_frame(stage, frames[at30[0]])
        out["albedo_burnt_median"] = float(np.median(luminance(m["colors"][m["state"] == BURNT])))
        out["frame_30_burnt"] = frames[at30[0]]
    busy = int(np.argmax(burning))
    m = read_mesh_frame(stage, frames[busy])
    e = m.get("emission")
    out["busiest_frame"] = frames[busy]
    out["emission_burning_mean"] = (float(luminance(e[m["state"] == BURNING]).mean())
                                    if e is not None and (m["state"] == BURNING).any() else None)
    out["corner_share"] = corner_normal_share(*(read_mesh_frame(stage, frames[0])[k]
                                                for k in ("points", "normals", "faces")),
                                              corner_degrees)
    cold_max, corner_min = 0.0, 1.0
    for f in frames[::every]:
        m = read_mesh_frame(stage, f)
        if m.get("emission") is not None and (m["state"] == COLD).any():
            cold_max = max(cold_max, float(np.abs(m["emission"][m["state"] == COLD]).max()))
        corner_min = min(corner_min, corner_normal_share(m["points"], m["normals"], m["faces"],
                                                         corner_degrees))
    out["emission_cold_max"] = cold_max
    out["corner_share_min"] = corner_min

    inside = {}
    if pool:
        for f in frames[::inside_every]:
            fire = read_instancer_frame(stage, "Fire", f)
            visible = ~np.isin(fire["ids"], fire["invisible_ids"])
            if not visible.any():
                continue
            m = read_mesh_frame(stage, f)
            w = winding_numbers(m["points"], m["faces"], fire["positions"][visible])
            inside[f] = float((w > 0.5).mean())
    out["inside_frames"] = inside
    out["inside_max"] = max(inside.values()) if inside else 0.0
    def fire_figures(sel):
        early = sel & (burning < 0.02)
        return (spearman(live[sel], burning[sel]),
                float(live[early].max() / pool) if pool and early.any() else 0.0)

    out["spearman"], out["early_pool"] = fire_figures(np.ones(len(frames), bool))
    if span is not None:
        f = np.asarray(frames)
        out["spearman_span"], out["early_pool_span"] = fire_figures((f >= span[0])
                                                                    & (f <= span[1]))
    out["pool"] = pool
    out["live_max"] = float(live.max()) if len(live) else 0.0
    return out


def char_look_stats(cache, *, every: int = 2) -> dict:
    """Issue 18's figures of the char, from a cache file.

    At the sampled frame (every `every`) with the most BURNING vertices whose burn:char ≥ ½
    (the front has passed; char_frame), over those vertices: the emission luminance's
    quartiles (char_emission_q25, _median, _q75), the share under 0.01 (char_dark: black, less
    than the key light reflects off char) and over 0.3 (char_glow: the cracks). The front band
    (band_width, in D): at the sampled frame with the most vertices caught within the preset's
    look.front_time (burn:char·burn_time ≤ front_time: the band's e-folding time), the 90th
    percentile of their distance to the nearest vertex the front has not reached (COLD or
    READY). At the last frame: the median albedo luminance of BURNT vertices (burnt_albedo_end;
    plastic's soot, paper's ash) and of every vertex with burn:char ≥ ½ (charred_albedo_end).
    """
    from pxr import Usd
    from scipy.spatial import cKDTree

    from burnbake.inputs.preset import load_preset
    from burnbake.outputs.usd import read_cache_info, read_mesh_frame
    from burnbake.physics import BURNING, BURNT, COLD, READY

    info = read_cache_info(str(cache))
    stage = Usd.Stage.Open(str(cache))
    frames = list(info.frames)
    burn = info.metadata.get("burnbake", {}) if "burnbake" in info.metadata else info.metadata
    preset = load_preset(str(burn.get("preset", "wood")))
    band_char = (preset.look.front_time / preset.burn.burn_time
                 if preset.burn.burn_time > 0 else 0.0)
    diagonal = float(burn.get("diagonal", 0.0)) or 1.0
    best = (-1, None)
    band_best = (-1, None)
    for f in frames[::every] + [frames[-1]]:
        m = read_mesh_frame(stage, f)
        state, char = m["state"], m["char"]
        passed = (state == BURNING) & (char >= 0.5)
        if passed.sum() > best[0]:
            best = (int(passed.sum()), f)
        band = (state == BURNING) & (char <= band_char)
        if band.sum() > band_best[0] and ((state == COLD) | (state == READY)).any():
            band_best = (int(band.sum()), f)
    out: dict = {"preset": preset.name, "char_frame": best[1], "char_vertices": best[0],
                 "band_char": band_char}
    m = read_mesh_frame(stage, best[1])
    passed = (m["state"] == BURNING) & (m["char"] >= 0.5)
    lum = luminance(m["emission"][passed]) if passed.any() else np.zeros(1)
    out["char_emission_q25"], out["char_emission_median"], out["char_emission_q75"] = (
        float(q) for q in np.percentile(lum, [25, 50, 75]))
    out["char_dark"] = float((lum < 0.01).mean())
    out["char_glow"] = float((lum > 0.3).mean())
    out["band_width"] = None
    if band_best[1] is not None and band_best[0] > 0:
        m = read_mesh_frame(stage, band_best[1])
        ahead = (m["state"] == COLD) | (m["state"] == READY)
        band = (m["state"] == BURNING) & (m["char"] <= band_char)
        d, _ = cKDTree(m["points"][ahead]).query(m["points"][band])
        out["band_frame"] = band_best[1]
        out["band_vertices"] = band_best[0]
        out["band_width"] = float(np.percentile(d, 90)) / diagonal
    m = read_mesh_frame(stage, frames[-1])
    burnt = m["state"] == BURNT
    charred = m["char"] >= 0.5
    out["burnt_albedo_end"] = (float(np.median(luminance(m["colors"][burnt])))
                               if burnt.any() else None)
    out["charred_albedo_end"] = (float(np.median(luminance(m["colors"][charred])))
                                 if charred.any() else None)
    return out
