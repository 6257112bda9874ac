"""The step loop's owner: a Model, a State, a backend, and the heat sources (MODEL §2).

``Simulation.step()`` is the whole physics of one step; nothing else mutates the state. Spawning
a new heat source (``spread: multi``) happens here on the host: it is rare (once per
``spawn.interval``) and reads only per-block counts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from burnbake.base import config
from burnbake.model.build import FrameArrays, FrameOutputs, Model, State
from burnbake.physics.rng import STREAM_SPAWN, uniform


def snap_to_vertices(rest: np.ndarray, points) -> list[int]:
    """Indices of the rest vertices nearest to each point (ties: the lowest index)."""
    out = []
    for p in points:
        d = rest.astype(np.float64) - np.asarray(p, np.float64)
        scale = np.abs(d).max()
        if scale > 0:  # a point 1e308 away: squares would overflow, ratios do not
            d /= scale
        out.append(int(np.argmin(np.sum(d * d, axis=1))))
    return out


def lowest_vertex(rest: np.ndarray, up: int) -> int:
    """The default ignition point: the lowest vertex along up (ties: the lowest index)."""
    return int(np.argmin(rest[:, up]))


class Simulation:
    """Burns one Model on one backend.

    spread: "single" or "multi"; metric: "euclidean" or "surface"; spawn_*: MODEL §2's
    spawn_interval (steps), min_spacing (rest units) and max_sources.
    """

    def __init__(self, model: Model, backend, *, ignite: list[int], spread: str = "single",
                 metric: str = "euclidean", spawn_interval: int = 0, min_spacing: float = 0.0,
                 max_sources: int = 1):
        self.model = model
        self.backend = backend
        self.state = State.initial(model)
        self.spread = spread
        self.metric = metric
        self.spawn_interval = int(spawn_interval)
        self.min_spacing = float(min_spacing)
        self.max_sources = int(max_sources)
        self._graph = None
        if metric == "surface":
            import scipy.sparse  # only the surface metric's geodesics need it

            e = model.edges
            w = np.linalg.norm(
                model.rest[e[:, 0]].astype(np.float64) - model.rest[e[:, 1]], axis=1
            )
            w = np.maximum(w, 1e-30)  # csgraph treats an explicit 0 as "no edge"
            n = model.vertex_count
            self._graph = scipy.sparse.coo_matrix((w, (e[:, 0], e[:, 1])), shape=(n, n)).tocsr()
        for v in ignite:
            self.add_source(v, 0)

    def add_source(self, vertex: int, start_step: int) -> None:
        """Start a heat source at rest vertex ``vertex`` at ``start_step``."""
        dist = None
        if self._graph is not None:
            import scipy.sparse.csgraph

            dist = scipy.sparse.csgraph.dijkstra(self._graph, directed=False, indices=int(vertex))
        self.backend.arrival(self.model, self.state, int(vertex), int(start_step), dist)
        self.state.sources.append((int(vertex), int(start_step)))

    def burning_mask(self) -> np.ndarray:
        """(V,) bool: vertices BURNING at the current step."""
        s, m = self.state, self.model
        self.backend.to_host(s, ("heat_step", "L"))  # on a GPU the device copy is the live one
        n = s.step
        return (m.L0 > 0) & (s.heat_step <= n - m.delay) & (s.L > 0)

    def _maybe_spawn(self) -> None:
        """spread: multi (paper Fig. 2): a new source at a burning vertex, its block drawn with
        probability ∝ the block's burning count, at least min_spacing from the others."""
        s, m = self.state, self.model
        if len(s.sources) >= self.max_sources or s.step % self.spawn_interval:
            return
        burning = self.burning_mask()
        if not burning.any():
            return
        vb = m.blocks.vertex_block
        counts = np.bincount(vb[burning], minlength=m.blocks.count).astype(np.float64)
        cdf = np.cumsum(counts)
        existing = m.rest[[v for v, _ in s.sources]].astype(np.float64)
        for attempt in range(config.SPAWN_TRIES):
            key = s.step * config.SPAWN_TRIES + attempt
            u = uniform(m.seed, STREAM_SPAWN, key, 0)
            block = int(np.searchsorted(cdf, u * cdf[-1], side="right"))
            block = min(block, len(cdf) - 1)
            members = m.blocks.members[m.blocks.member_ptr[block]:m.blocks.member_ptr[block + 1]]
            candidates = members[burning[members]]
            if len(candidates) == 0:
                continue
            w = uniform(m.seed, STREAM_SPAWN, key, 1)
            v = int(candidates[min(int(w * len(candidates)), len(candidates) - 1)])
            gap = np.sqrt(((existing - m.rest[v]) ** 2).sum(axis=1)).min()
            if gap >= self.min_spacing:
                self.add_source(v, s.step)
                return

    def warm(self) -> None:
        """Compile (or load from numba's cache) everything a step calls, taking no step: the
        backend's kernels, and the host-side draw that places spawned sources."""
        getattr(self.backend, "warm", lambda model, state: None)(self.model, self.state)
        if self.spread == "multi":
            uniform(self.model.seed, STREAM_SPAWN, 0, 0)  # the types _maybe_spawn passes

    def step(self) -> None:
        self.advance(1)

    def advance(self, count: int) -> None:
        """``count`` steps; launched as few kernels as the spawn checks allow."""
        multi = self.spread == "multi" and self.spawn_interval > 0
        while count > 0:
            run = count
            if multi:
                self._maybe_spawn()  # only acts on multiples of spawn_interval
                run = min(count, self.spawn_interval - self.state.step % self.spawn_interval)
            self.backend.step(self.model, self.state, run)
            count -= run

    def frame(self, out: FrameOutputs) -> FrameOutputs:
        """The welded mesh's outputs at the current step, rest frame (no block transforms)."""
        self.backend.frame(self.model, self.state, out)
        return out

    def outputs(self) -> "FrameData":
        """What the cache stores for the current step, in fresh arrays (a writer may hold them).

        With blocks on, the mesh is skinned by the block transforms onto the output topology;
        removed faces collapse (constant) or are left out (varying). Either way the output
        vertices are split along creases and their normals come from the final surface.
        """
        return self.request_outputs()()

    def request_outputs(self):
        """Start the current step's outputs; returns the function that waits for them and
        returns the FrameData. On a GPU the output kernels and copies are only enqueued here,
        so steps advanced before that function is called overlap the copies."""
        collect = self.backend.outputs(self.model, self.state)
        return lambda: self._frame_data(collect())

    def _frame_data(self, f: FrameArrays) -> "FrameData":
        m = self.model
        if not m.structure:
            return FrameData(mesh=f.mesh, fire=f.fire, smoke=f.smoke)
        removed = f.removed_step <= f.step
        # a block sits where its transform takes its midpoint, turned by its piece and its tilt
        turn = quat_multiply(f.piece_turn, f.orient)
        data = FrameData(mesh=f.mesh, fire=f.fire, smoke=f.smoke, blocks=dict(
            positions=f.centre.astype(np.float32),
            orientations=quat_multiply(turn, m.blocks.axes).astype(np.float32),
            invisible_ids=np.nonzero(removed)[0].astype(np.int64),
        ))
        if m.topology.mode == "varying":
            keep = ~removed[m.topology.face_block]
            data.face_ids = np.nonzero(keep)[0].astype(np.int32)
            data.faces = m.topology.faces[keep]
        return data


@dataclass
class FrameData:
    """One frame for the writer: mesh (FrameOutputs over the output vertices); faces (F', 3)
    int32 and face_ids (F',) int32 into the model's faces (varying topology only); blocks:
    positions (B, 3) float32, orientations (B, 4) float32 (i, j, k, real), invisible_ids (K,)
    int64 (removed blocks), or None with blocks off. fire, smoke: the pools' dicts from
    particles.particle_frame (None for a pool of 0)."""

    mesh: FrameOutputs
    faces: np.ndarray | None = None
    face_ids: np.ndarray | None = None
    blocks: dict | None = None
    fire: dict | None = None
    smoke: dict | None = None


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a ⊗ b for (..., 4) quaternions stored (i, j, k, real), in float64."""
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack([aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw,
                     aw * bw - ax * bx - ay * by - az * bz], axis=-1)
