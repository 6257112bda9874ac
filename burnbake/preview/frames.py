"""One frame of a cache as the plain arrays the renderer draws (no numba here).

The mesh: world points, triangles (faces fan-triangulated where they are not triangles
already; removed faces are absent from a varying topology, collapsed to zero area in a constant
one, and draw nothing either way) and, per attribute, its values and a (T, 3) corner index into
them, so vertex, face-varying, uniform and constant primvars all interpolate the same way. The
particles: the live instances (ids not in invisibleIds) of /Burn/Fire and /Burn/Smoke with
their positions, orientations, scales, velocities and prototype boxes, and per-instance looks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from burnbake.base import config
from burnbake.base.framespec import LAYERS
from burnbake.outputs.usd.faces import triangulate
from burnbake.outputs.usd.names import DEFAULT_ALBEDO, DEFAULT_SMOKE
from burnbake.physics import BURNING, BURNT, INERT

EMISSION_PRIMVAR = "burn:emission"  # HDR linear colour3f, authored by newer caches
# states whose temperature shows as glow when the cache has no emission primvar (READY is
# only warming up; INERT metal glows when hot)
GLOWING_STATES = (BURNING, BURNT, INERT)


@dataclass
class MeshFrame:
    """points (V, 3) float32 world; corners (T, 3) int32 vertex indices; for each attribute
    its values and (T, 3) int32 corner indices into them: normals (N, 3) (a (1, 3) zero row
    where none are authored: flat shading), albedo (A, 3), emission (E, 3) and temperature
    (M,) float32 (the burn temperature where the vertex glows, else 0); has_emission says
    which of the two the shading uses."""

    points: np.ndarray
    corners: np.ndarray
    normals: np.ndarray
    n_idx: np.ndarray
    albedo: np.ndarray
    a_idx: np.ndarray
    emission: np.ndarray
    e_idx: np.ndarray
    temperature: np.ndarray
    t_idx: np.ndarray
    has_emission: bool

    @staticmethod
    def empty() -> "MeshFrame":
        z3 = np.zeros((1, 3), np.float32)
        zi = np.zeros((0, 3), np.int32)
        return MeshFrame(z3, zi, z3, zi, z3, zi, z3, zi, np.zeros(1, np.float32), zi, False)

    @staticmethod
    def from_arrays(points, faces, *, normals=None, colors=None, emission=None,
                    temperature=None) -> "MeshFrame":
        """A MeshFrame of per-vertex arrays: points (V, 3), faces (T, 3); normals, colors,
        emission (V, 3) and temperature (V,) where given (grey, no glow, flat shading else)."""
        faces = np.ascontiguousarray(faces, np.int32).reshape(-1, 3)
        const = np.zeros_like(faces)

        def per_vertex(a, default):
            """(values, corner index): the array per vertex, or one default value for all."""
            if a is None:
                return np.array([default], np.float32), const
            return np.ascontiguousarray(a, np.float32), faces

        nrm, n_idx = per_vertex(normals, (0.0, 0.0, 0.0))
        albedo, a_idx = per_vertex(colors, DEFAULT_ALBEDO)
        em, e_idx = per_vertex(emission, (0.0, 0.0, 0.0))
        temp, t_idx = per_vertex(temperature, 0.0)
        return MeshFrame(np.ascontiguousarray(points, np.float32), faces, nrm, n_idx, albedo,
                         a_idx, em, e_idx, temp, t_idx, emission is not None)


@dataclass
class SpriteFrame:
    """The live particles of both pools, flames first: positions, scales, velocities (N, 3)
    float32; orientations (N, 4) float32 (i, j, k, real); proto, pool (N,) int32 into bounds
    (P, 2, 3) float32 and xforms (K, 3, 4) float32. Looks: n_fire flames with fire_temperature
    (F,) and fire_colors (F, 3) float32 (use_temperature: burn:temperature is authored); the
    puffs' smoke_colors (S, 3) and smoke_alpha (S,) float32."""

    positions: np.ndarray
    orientations: np.ndarray
    scales: np.ndarray
    velocities: np.ndarray
    proto: np.ndarray
    pool: np.ndarray
    bounds: np.ndarray
    xforms: np.ndarray
    n_fire: int
    fire_temperature: np.ndarray
    fire_colors: np.ndarray
    use_temperature: bool
    smoke_colors: np.ndarray
    smoke_alpha: np.ndarray

    @property
    def count(self) -> int:
        return len(self.positions)

    @staticmethod
    def from_arrays(*, fire=None, smoke=None) -> "SpriteFrame":
        """A SpriteFrame of sphere-like particles (prototype box [-0.5, 0.5]³, no instancer
        transform): ``fire`` and ``smoke`` are dicts with positions (N, 3) and optionally
        scales (N, 3) (diameters), orientations (N, 4), velocities (N, 3); fire's temperature
        (N,), smoke's colors (N, 3) and opacity (N,)."""
        empty = {"positions": np.zeros((0, 3), np.float32)}
        fire, smoke = fire or empty, smoke or empty
        nf, ns = len(fire["positions"]), len(smoke["positions"])

        def column(key, default):
            parts = [np.broadcast_to(np.float32(d.get(key, default)), (len(d["positions"]),
                                                                        len(default)))
                     for d in (fire, smoke)]
            return np.ascontiguousarray(np.concatenate(parts), np.float32)

        return SpriteFrame(
            positions=column("positions", (0.0, 0.0, 0.0)),
            orientations=column("orientations", (0.0, 0.0, 0.0, 1.0)),
            scales=column("scales", (1.0, 1.0, 1.0)),
            velocities=column("velocities", (0.0, 0.0, 0.0)),
            proto=np.zeros(nf + ns, np.int32),
            pool=np.repeat(np.arange(2, dtype=np.int32), [nf, ns]),
            bounds=np.array([[[-0.5] * 3, [0.5] * 3]], np.float32),
            xforms=np.stack([_affine(None)] * 2), n_fire=nf,
            fire_temperature=np.ascontiguousarray(fire.get("temperature", np.zeros(nf)),
                                                  np.float32),
            fire_colors=np.ones((nf, 3), np.float32), use_temperature="temperature" in fire,
            smoke_colors=np.ascontiguousarray(smoke.get("colors", np.full((ns, 3), 0.3)),
                                              np.float32).reshape(-1, 3),
            smoke_alpha=np.ascontiguousarray(smoke.get("opacity", np.ones(ns)), np.float32))


def _affine(m: np.ndarray | None) -> np.ndarray:
    """(3, 4) float32 column-vector affine of a USD (row-vector) 4 × 4 matrix; identity for None."""
    out = np.zeros((3, 4), np.float32)
    if m is None:
        out[:, :3] = np.eye(3)
    else:
        out[:, :3] = m[:3, :3].T
        out[:, 3] = m[3, :3]
    return out


class FrameLoader:
    """Turns a CacheReader's frames into MeshFrame and SpriteFrame arrays. A constant topology's
    triangulation and corner indices are made once."""

    def __init__(self, reader, layers=LAYERS):
        self.reader = reader
        self.layers = tuple(layers)
        self._topology_key = None
        self._corner_cache: dict = {}

    def _topology(self, counts, indices):
        key = (id(counts), id(indices)) if not self.reader.varying else None
        if key is None or key != self._topology_key:
            tri_corner, tri_face = triangulate(counts, indices)
            self._corner_cache = {"faceVarying": tri_corner.astype(np.int32),
                                  "uniform": np.repeat(tri_face[:, None], 3, 1).astype(np.int32),
                                  "constant": np.zeros((len(tri_face), 3), np.int32)}
            if len(counts) and (np.asarray(counts) == 3).all():
                corners = np.asarray(indices, np.int32).reshape(-1, 3)
            else:
                corners = np.asarray(indices, np.int32)[tri_corner]
            self._corner_cache["vertex"] = self._corner_cache["varying"] = corners
            self._topology_key = key
        return self._corner_cache

    def mesh(self, frame: int) -> MeshFrame:
        """The mesh at ``frame``."""
        m = self.reader.mesh_frame(frame)
        idx = self._topology(m["counts"], m["indices"])
        corners = idx["vertex"]
        n_points = len(m["points"])
        if len(corners) and (corners.min() < 0 or corners.max() >= n_points):
            raise ValueError(f"frame {frame}: faceVertexIndices outside the {n_points} points")
        points = m["points"]
        xf = m["xform"]
        normals = m.get("normals")
        if xf is not None:
            points = (points @ xf[:3, :3] + xf[3, :3]).astype(np.float32)
            if normals is not None:
                normals = (normals @ np.linalg.inv(xf[:3, :3]).T).astype(np.float32)

        def attribute(value, interpolation, width, default):
            """(values, corner index) of a primvar, or of ``default`` where it does not fit."""
            if value is not None:
                a = np.ascontiguousarray(value, np.float32)
                a = a.reshape(-1, width) if width > 1 else a.reshape(-1)
                index = idx.get(interpolation)
                if index is not None and len(a) and (not len(index) or index.max() < len(a)):
                    return a, index
            a = np.array([default], np.float32)
            return a, idx["constant"]

        pv = m["primvars"]
        get = lambda name: pv.get(name, (None, "constant"))  # noqa: E731
        if normals is not None:
            nrm, n_idx = attribute(normals, m["normals_interpolation"], 3, (0.0, 0.0, 0.0))
        else:
            nrm, n_idx = np.zeros((1, 3), np.float32), idx["constant"]
        albedo, a_idx = attribute(*get("displayColor"), 3, DEFAULT_ALBEDO)
        has_emission = EMISSION_PRIMVAR in pv
        emission, e_idx = attribute(*get(EMISSION_PRIMVAR), 3, (0.0, 0.0, 0.0))
        temp_value, temp_interp = get("burn:temperature")
        state_value, state_interp = get("burn:state")
        if temp_value is not None and state_value is not None and state_interp == temp_interp \
                and len(state_value) == len(temp_value):
            # only burning, burnt and inert surface glows
            temp_value = np.where(np.isin(state_value, GLOWING_STATES), temp_value, 0.0)
        temperature, t_idx = attribute(temp_value, temp_interp, 1, 0.0)
        return MeshFrame(np.ascontiguousarray(points, np.float32), corners, nrm, n_idx, albedo,
                         a_idx, emission, e_idx, temperature, t_idx, has_emission)

    def sprites(self, frame: int) -> SpriteFrame:
        """The live flames and puffs at ``frame`` (of the pools the layers show)."""
        pools = []
        for name, layer in (("Fire", "fire"), ("Smoke", "smoke")):
            if layer in self.layers and name in self.reader.pools:
                pools.append((name, _live_instances(self.reader.pool_frame(name, frame))))
            else:
                pools.append((name, None))
        parts = {k: [] for k in ("positions", "orientations", "scales", "velocities", "proto",
                                 "pool", "bounds", "xforms")}
        fire_t = np.zeros(0, np.float32)
        fire_c = np.zeros((0, 3), np.float32)
        smoke_c = np.zeros((0, 3), np.float32)
        smoke_a = np.zeros(0, np.float32)
        use_temperature = False
        n_fire = 0
        n_protos = 0
        for k, (name, live) in enumerate(pools):
            if live is None:
                parts["xforms"].append(_affine(None))
                continue
            n = len(live["positions"])
            for key in ("positions", "orientations", "scales", "velocities"):
                parts[key].append(live[key])
            parts["proto"].append(live["proto_indices"] + n_protos)
            parts["pool"].append(np.full(n, k, np.int32))
            parts["bounds"].append(live["bounds"])
            parts["xforms"].append(_affine(live["xform"]))
            n_protos += len(live["bounds"])
            if name == "Fire":
                n_fire = n
                use_temperature = "burn:temperature" in live
                fire_t = live.get("burn:temperature", np.zeros(n, np.float32))
                fire_c = live.get("displayColor", np.ones((n, 3), np.float32))
            else:
                smoke_c = live.get("displayColor",
                                   np.tile(np.float32(DEFAULT_SMOKE), (n, 1)))
                smoke_a = live.get("burn:opacity", live.get("displayOpacity",
                                                           np.ones(n, np.float32)))

        def cat(key, shape, dtype):
            items = parts[key]
            return (np.ascontiguousarray(np.concatenate(items), dtype) if items
                    else np.zeros(shape, dtype))

        return SpriteFrame(
            positions=cat("positions", (0, 3), np.float32),
            orientations=cat("orientations", (0, 4), np.float32),
            scales=cat("scales", (0, 3), np.float32),
            velocities=cat("velocities", (0, 3), np.float32),
            proto=cat("proto", (0,), np.int32), pool=cat("pool", (0,), np.int32),
            bounds=cat("bounds", (1, 2, 3), np.float32),
            xforms=np.ascontiguousarray(np.stack(parts["xforms"]), np.float32),
            n_fire=n_fire, fire_temperature=np.ascontiguousarray(fire_t, np.float32),
            fire_colors=np.ascontiguousarray(fire_c, np.float32).reshape(-1, 3),
            use_temperature=use_temperature,
            smoke_colors=np.ascontiguousarray(smoke_c, np.float32).reshape(-1, 3),
            smoke_alpha=np.ascontiguousarray(smoke_a, np.float32))

    def extent(self, frame: int, layers=None) -> np.ndarray:
        """(2, 3) float64 world bounds at ``frame`` of what ``layers`` (default: the loader's)
        show: the mesh's extent and each live particle's bounding sphere (its scaled prototype
        box, turned any way); smoke under PREVIEW_EXTENT_OPACITY is left out. Empty: inf / -inf."""
        layers = self.layers if layers is None else layers
        lo = np.full(3, np.inf)
        hi = np.full(3, -np.inf)
        if "mesh" in layers:
            box = self.reader.mesh_extent(frame)
            lo, hi = np.minimum(lo, box[0]), np.maximum(hi, box[1])
        for name, layer in (("Fire", "fire"), ("Smoke", "smoke")):
            if layer not in layers or name not in self.reader.pools:
                continue
            live = _live_instances(self.reader.pool_frame(name, frame))
            alpha = live.get("burn:opacity", live.get("displayOpacity"))
            if alpha is not None:  # nearly transparent smoke does not count
                keep = alpha >= config.PREVIEW_EXTENT_OPACITY
                live = {k: (v[keep] if isinstance(v, np.ndarray) and len(v) == len(keep)
                            and k != "bounds" else v) for k, v in live.items()}
            if not len(live["positions"]):
                continue
            xf = _affine(live["xform"])
            # the instance's ellipsoid lies within |centre offset| + its longest half-axis of
            # its position, however it is turned
            b = live["bounds"][live["proto_indices"]]  # (N, 2, 3)
            s = np.abs(live["scales"])
            radius = (np.linalg.norm(0.5 * (b[:, 0] + b[:, 1]) * s, axis=1)
                      + (0.5 * (b[:, 1] - b[:, 0]) * s).max(axis=1))
            radius *= np.abs(xf[:, :3]).sum(axis=1).max()
            centres = live["positions"] @ xf[:, :3].T + xf[:, 3]
            lo = np.minimum(lo, (centres - radius[:, None]).min(0))
            hi = np.maximum(hi, (centres + radius[:, None]).max(0))
        return np.stack([lo, hi])


def _per_instance(value, interpolation, n, mask, width):
    """A per-instance primvar's values for the live instances, or None where it does not fit
    (a constant one is repeated)."""
    a = np.asarray(value, np.float32)
    a = a.reshape(-1, width) if width > 1 else a.reshape(-1)
    if interpolation == "constant" and len(a):
        return np.repeat(a[:1], int(mask.sum()), axis=0)
    if len(a) == n:
        return a[mask]
    return None


def _live_instances(d: dict) -> dict:
    """The instances of pool frame ``d`` (CacheReader.pool_frame) that are drawn:
    ids not in invisibleIds, a valid protoIndex; each array filled in where not authored
    (identity orientation, unit scale, zero velocity)."""
    positions = d.get("positions", np.zeros((0, 3), np.float32))
    n = len(positions)
    ids = d.get("ids")
    ids = np.arange(n) if ids is None or len(ids) != n else ids
    proto = d.get("proto_indices", np.zeros(n, np.int32))
    bounds = d["bounds"]
    mask = ~np.isin(ids, d["invisible_ids"]) if len(d["invisible_ids"]) else np.ones(n, bool)
    if len(proto) == n:
        mask &= (proto >= 0) & (proto < len(bounds))
    else:
        proto = np.zeros(n, np.int32)
    mask &= np.isfinite(positions).all(axis=1)

    def array(key, default):
        a = d.get(key)
        if a is None or len(a) != n:
            return np.ascontiguousarray(np.broadcast_to(np.float32(default),
                                                        (int(mask.sum()), len(default))))
        return np.ascontiguousarray(a[mask], np.float32)

    out = {"positions": np.ascontiguousarray(positions[mask], np.float32),
           "orientations": array("orientations", (0.0, 0.0, 0.0, 1.0)),
           "scales": array("scales", (1.0, 1.0, 1.0)),
           "velocities": array("velocities", (0.0, 0.0, 0.0)),
           "proto_indices": np.ascontiguousarray(proto[mask], np.int32),
           "bounds": bounds if len(bounds) else np.zeros((1, 2, 3)),
           "xform": d["xform"]}
    for key, width in (("burn:temperature", 1), ("displayColor", 3), ("burn:opacity", 1),
                       ("displayOpacity", 1)):
        if key in d:
            value, interpolation = d[key]
            a = _per_instance(value, interpolation, n, mask, width)
            if a is not None:
                out[key] = a
    return out
