"""The static Model (mesh, adjacency, constants, block grid) and the moving State (MODEL §1–4).

Shapes use V vertices, F triangles, E edges, B nonempty blocks. Arrays are C-contiguous numpy
arrays of the dtypes given; kernels take them directly.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from burnbake.base import config
from burnbake.model.blockgrid import BlockGrid, build_block_grid
from burnbake.model.fans import ring_order
from burnbake.model.melt import melt_geometry
from burnbake.inputs.mesh import mesh_edges
from burnbake.model.particles import ParticleParams, ParticlePools, area_weights
from burnbake.model.params import Parameters
from burnbake.physics import NEVER
from burnbake.model.interior import BAND, Interior, build_interior, buried_vertices
from burnbake.physics.support import label_pieces
from burnbake.model.topology import OutputTopology, build_output_topology, face_blocks, smoothing_groups

UP_INDEX = {"X": 0, "Y": 1, "Z": 2}


@dataclass(frozen=True)
class Model:
    """Everything that does not change during a bake.

    rest (V, 3) float32: rest positions. faces (F, 3) int32. edges (E, 2) int32 (i < j).
    face_uv (F, 3, 2) float32 or None: face-varying st.
    fan_ptr (V+1,) int32, fan_a, fan_c (3F,) int32: each vertex's incident triangles as the
    corners before and after it in winding order (MODEL §4's A and C), CSR by vertex.
    L0 (V,) int32: initial flammability (steps). meltability (V,) float32: ε, mean of the
    vertex's edges. theta (V,) float32: Θ_v. base_color (V, 3) float32.
    blocks: the block grid; beta, rho, phi, gamma (B,) float32: β, ρ, φ, γ per block.
    structure: blocks on (tilt, removal, skinning; MODEL §5–6); rotation_mode
    (physics.blocks.ROTATION_*); propagation; rigid (skinning); removal; max_tilt (radians: the
    most two neighbouring blocks' turns differ by). support: pieces rest, break, fall and tip
    (MODEL §5.6); support_params: the tuple physics.support takes (P_* there; scene units).
    topology: the output mesh (topology.OutputTopology). guide_color (3,) float32.
    particles: the fire and smoke pools' sizes and parameters (particles.ParticleParams).
    weight (V,) int32: each vertex's area weight (particles.area_weights), what flames are
    drawn by, 0 where the surface is buried inside another part; interior: the inside test
    particles keep out of (interior.Interior), None without particles.
    palette (3, 3) float32: scorch, char and ash albedo (physics.look); glow_ramp, flame_ramp
    (RAMP_SIZE, 3) float32: the surface's and the flames' emission over temperature
    (burnbake.model.glow); look (LOOK_COUNT,) float64: physics.look's constants, times in steps;
    noise (V, NOISE_FIELDS) float32: the look's noise fields per vertex (look_noise_vertex).
    Scalars: diagonal D, mean_edge h̄ (rest units); dt (s); substeps; fps; delay and cooldown
    (steps); ember (temperature); psi (ψ, 1/units²); delta_r (Δr per step); amplitude (A);
    relative (β's reading, see physics.vertex.step_vertex); k_scale; t_max; min_edge (units);
    gravity (units/s²); up (axis index); floor (units along up); use_floor; seed.
    The melt (physics.deform.melt_drop, burnbake.model.melt): outward (V, 4) float32, per vertex the
    horizontal part of its rest unit normal (0:3, where what the floor stops flows) and its
    shortest rest edge (3); below (V,) int32, the vertex holding up each top (−1: none);
    viscosity (the share of its ring's extra sag a fully hot vertex takes per step), stretch,
    spread.
    """

    rest: np.ndarray
    faces: np.ndarray
    edges: np.ndarray
    face_uv: np.ndarray | None
    fan_ptr: np.ndarray
    fan_a: np.ndarray
    fan_c: np.ndarray
    L0: np.ndarray
    meltability: np.ndarray
    theta: np.ndarray
    base_color: np.ndarray
    blocks: BlockGrid
    beta: np.ndarray
    rho: np.ndarray
    phi: np.ndarray
    gamma: np.ndarray
    structure: bool
    rotation_mode: int
    propagation: float
    rigid: bool
    removal: bool
    max_tilt: float
    support: bool
    support_params: tuple
    topology: OutputTopology
    guide_color: np.ndarray
    particles: ParticleParams
    weight: np.ndarray
    interior: Interior | None
    palette: np.ndarray
    glow_ramp: np.ndarray
    flame_ramp: np.ndarray
    look: np.ndarray
    noise: np.ndarray
    diagonal: float
    mean_edge: float
    dt: float
    substeps: int
    fps: float
    delay: int
    cooldown: int
    ember: float
    psi: float
    delta_r: float
    amplitude: float
    relative: bool
    k_scale: float
    t_max: float
    min_edge: float
    gravity: float
    up: int
    floor: float
    use_floor: bool
    seed: int
    outward: np.ndarray
    below: np.ndarray
    viscosity: float
    stretch: float
    spread: float

    @property
    def vertex_count(self) -> int:
        return len(self.rest)

    @property
    def melt(self) -> tuple:
        """(cooldown, ember, viscosity, stretch, spread, gravity, dt) as floats, as step_vertex
        takes them."""
        return (float(self.cooldown), float(self.ember), float(self.viscosity),
                float(self.stretch), float(self.spread), float(self.gravity), float(self.dt))

    @property
    def face_count(self) -> int:
        return len(self.faces)

    @property
    def block_count(self) -> int:
        return self.blocks.count

    @property
    def particles_on(self) -> bool:
        return self.particles.fire_count + self.particles.smoke_count > 0


@dataclass
class State:
    """What a step changes.

    pos (V, 3) float32: current positions (rest frame). pos_next (V, 3) float32: the step's
    output buffer (the kernels ping-pong between the two; pos holds the result).
    drop, drop_next (V,) float32: how far each vertex has sunk along gravity by the melt
    (ping-pong like pos: the melt gathers its ring's previous drops).
    L (V,) int32: flammability left.
    heat_step (V,) int32: the step at which the vertex is first inside a heat boundary (NEVER if
    no source reaches it yet). step: steps taken. sources: (vertex, start step) per heat source.

    Blocks (MODEL §5–6), B = model.block_count:
    orient (B, 4) float32: unit quaternion (i, j, k, real) of each block's rotation.
    own (B, 3) float32: each block's own rotation vector from the last step; own_next (B, 3)
    float32: the next step's buffer (ping-pong like pos). weight (B,) int32: N_b, members not
    BURNT. burning, smolder (B,) int32: members BURNING next step; BURNT members still hot.
    lost (B,) int32: members consumed in the last step. alive (B,) int32: M_b, neighbours not
    removed. removed_step (B,) int32: the step a block was removed at the end of (NEVER: not
    removed). mats (B, 3, 4) float64: block transforms [A | t] (support.world_block: tilt, the
    piece's motion, compaction; filled each step and by block_matrices); nmats (B, 3, 3)
    float64: what they do to normals; frames (B, 3, 4) float64: their rigid part; squash (B, 2)
    float64; centre (B, 3) float64: where they take the blocks' midpoints. stamp, target (B,) int64, queue (B,) int32, flags (2,) int64: the removal test's
    scratch. Support (MODEL §5.6), K = the neighbour CSR's length, S = support points:
    body (B, 13) float64: each block's piece motion (physics.support). link (K,) uint8: 1 while
    a link holds. piece (B,) int32: each block's piece (−1: removed); order (B,), start (B+1,)
    int32: the blocks piece by piece. anchored (B,) uint8: 1 while nothing in or under its piece
    has changed (it stays as modelled). crush (B,) float32: the share of its height a block has
    lost. contacts (S, 8) float64, dist (B,) int32, load (B,) float64: scratch. live (nx·ny·nz,)
    int32: the cell → block lookup without the removed blocks (what particles are skinned by).
    pools: the fire and smoke particle pools (particles.ParticlePools: struct of arrays).
    """

    pos: np.ndarray
    pos_next: np.ndarray
    L: np.ndarray
    heat_step: np.ndarray
    orient: np.ndarray
    own: np.ndarray
    own_next: np.ndarray
    weight: np.ndarray
    burning: np.ndarray
    smolder: np.ndarray
    lost: np.ndarray
    alive: np.ndarray
    removed_step: np.ndarray
    mats: np.ndarray
    stamp: np.ndarray
    target: np.ndarray
    queue: np.ndarray
    flags: np.ndarray
    pools: ParticlePools
    drop: np.ndarray
    drop_next: np.ndarray
    nmats: np.ndarray
    frames: np.ndarray
    squash: np.ndarray
    centre: np.ndarray
    body: np.ndarray
    link: np.ndarray
    piece: np.ndarray
    order: np.ndarray
    start: np.ndarray
    anchored: np.ndarray
    crush: np.ndarray
    contacts: np.ndarray
    dist: np.ndarray
    load: np.ndarray
    live: np.ndarray
    step: int = 0
    sources: list = field(default_factory=list)

    @classmethod
    def initial(cls, model: Model) -> "State":
        nb = model.block_count
        orient = np.zeros((nb, 4), np.float32)
        orient[:, 3] = 1.0
        g = model.blocks
        mats = np.zeros((nb, 3, 4), np.float64)
        mats[:, 0, 0] = mats[:, 1, 1] = mats[:, 2, 2] = 1.0  # identity until blocks turn
        body = np.zeros((nb, 13), np.float64)
        body[:, 3] = 1.0  # every piece where it was modelled, at rest
        piece = np.zeros(nb, np.int32)
        order = np.zeros(nb, np.int32)
        start = np.zeros(nb + 1, np.int32)
        label_pieces(-1, np.full(nb, NEVER, np.int32), g.neighbor_ptr, g.neighbors,
                     np.ones(len(g.neighbors), np.uint8), piece, order, start)
        return cls(
            pos=model.rest.copy(),
            pos_next=model.rest.copy(),
            L=model.L0.copy(),
            heat_step=np.full(model.vertex_count, NEVER, dtype=np.int32),
            orient=orient,
            own=np.zeros((nb, 3), np.float32),
            own_next=np.zeros((nb, 3), np.float32),
            weight=np.diff(g.member_ptr).astype(np.int32),  # every vertex starts COLD
            burning=np.zeros(nb, np.int32),
            smolder=np.zeros(nb, np.int32),
            lost=np.zeros(nb, np.int32),
            alive=np.diff(g.neighbor_ptr).astype(np.int32),
            removed_step=np.full(nb, NEVER, np.int32),
            mats=mats,
            stamp=np.zeros(nb, np.int64),
            target=np.zeros(nb, np.int64),
            queue=np.zeros(nb, np.int32),
            flags=np.zeros(2, np.int64),
            pools=ParticlePools.empty(model.particles.fire_count, model.particles.smoke_count),
            drop=np.zeros(model.vertex_count, np.float32),
            drop_next=np.zeros(model.vertex_count, np.float32),
            nmats=np.ascontiguousarray(mats[:, :, :3]),
            frames=mats.copy(),
            squash=np.tile(np.array([0.0, 1.0]), (nb, 1)),
            centre=np.ascontiguousarray(g.midpoint, np.float64).copy(),
            body=body,
            link=np.ones(len(g.neighbors), np.uint8),
            piece=piece,
            order=order,
            start=start,
            anchored=np.ones(nb, np.uint8),
            crush=np.zeros(nb, np.float32),
            contacts=np.zeros((len(g.support), 8), np.float64),
            dist=np.zeros(nb, np.int32),
            load=np.zeros(nb, np.float64),
            live=g.lookup.copy(),
        )

    def swap(self) -> None:
        self.pos, self.pos_next = self.pos_next, self.pos
        self.own, self.own_next = self.own_next, self.own
        self.drop, self.drop_next = self.drop_next, self.drop

    def removed(self) -> np.ndarray:
        """(B,) bool: blocks removed by the current step."""
        return self.removed_step <= self.step


@dataclass
class FrameOutputs:
    """Per-frame arrays a writer takes: points, normals, colors (albedo), emission (linear HDR
    glow) (V, 3) float32; temperature, char (V,) float32; state (V,) int32 (physics.COLD …
    INERT). V is the welded or the output vertex count, whichever the arrays are for."""

    points: np.ndarray
    normals: np.ndarray
    colors: np.ndarray
    temperature: np.ndarray
    char: np.ndarray
    state: np.ndarray
    emission: np.ndarray | None = None

    @classmethod
    def empty(cls, vertex_count: int) -> "FrameOutputs":
        return cls(
            points=np.zeros((vertex_count, 3), np.float32),
            normals=np.zeros((vertex_count, 3), np.float32),
            colors=np.zeros((vertex_count, 3), np.float32),
            temperature=np.zeros(vertex_count, np.float32),
            char=np.zeros(vertex_count, np.float32),
            state=np.zeros(vertex_count, np.int32),
            emission=np.zeros((vertex_count, 3), np.float32),
        )


@dataclass
class FrameArrays:
    """What a backend hands back for one frame, in fresh host arrays (a writer may hold them).

    mesh: FrameOutputs over the output vertices (the welded ones with blocks off). The blocks'
    (None with blocks off): orient (B, 4) float32, removed_step (B,) int32, centre (B, 3)
    float64 (where their transforms take their midpoints) and piece_turn (B, 4) float64 (their
    pieces' rotations, State.body[:, 0:4]). fire, smoke: particles.particle_frame's dicts (None
    for a pool of 0). step: the step they are of.
    """

    mesh: FrameOutputs
    orient: np.ndarray | None
    removed_step: np.ndarray | None
    centre: np.ndarray | None
    piece_turn: np.ndarray | None
    fire: dict | None
    smoke: dict | None
    step: int


def vertex_fans(faces: np.ndarray, vertex_count: int):
    """CSR of incident triangles per vertex: (fan_ptr (V+1,), fan_a (3F,), fan_c (3F,)) int32.

    For the corner B = faces[f, c], A = faces[f, c−1] and C = faces[f, c+1] (winding order);
    each vertex's triangles in ring order (model.fans), C of one the A of the next.
    """
    b = faces.reshape(-1)
    a = np.roll(faces, 1, axis=1).reshape(-1)
    c = np.roll(faces, -1, axis=1).reshape(-1)
    order = np.argsort(b, kind="stable")
    counts = np.bincount(b, minlength=vertex_count)
    ptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int32)
    fan_a, fan_c = ring_order(ptr, a[order].astype(np.int32), c[order].astype(np.int32))
    return ptr, fan_a, fan_c


def edge_mean_to_vertex(edges: np.ndarray, edge_values: np.ndarray, vertex_count: int) -> np.ndarray:
    """Mean of each vertex's incident edge values (vertices on no edge get 0)."""
    sums = np.bincount(edges[:, 0], edge_values, vertex_count) + np.bincount(
        edges[:, 1], edge_values, vertex_count
    )
    counts = np.bincount(edges.reshape(-1), minlength=vertex_count)
    return np.where(counts > 0, sums / np.maximum(counts, 1), 0.0)


def block_means(vertex_block: np.ndarray, values: np.ndarray, block_count: int) -> np.ndarray:
    """Mean of a per-vertex value over each block's members, (B,) float32."""
    sums = np.bincount(vertex_block, values.astype(np.float64), block_count)
    counts = np.bincount(vertex_block, minlength=block_count)
    return (sums / np.maximum(counts, 1)).astype(np.float32)


def build_model(mesh, params: Parameters, *, seed: int, up_axis: str, theta_fn,
                noise_fn) -> Model:
    """Assemble the Model from a RestMesh and the Parameters resolved for it (model.params).

    ``theta_fn(rest, seed, frequency) -> (V,) float32`` draws Θ and ``noise_fn(rest, seed,
    spot_frequency, ember_frequency) -> (V, NOISE_FIELDS) float32`` the look's noise on the
    chosen backend.
    """
    rest64 = np.ascontiguousarray(mesh.vertices, dtype=np.float64)
    rest = rest64.astype(np.float32)
    faces = np.ascontiguousarray(mesh.faces, dtype=np.int32)
    V = len(rest)
    edges = mesh_edges(faces)
    edge_len = np.linalg.norm(rest64[edges[:, 0]] - rest64[edges[:, 1]], axis=1)
    mean_edge = float(edge_len.mean()) if len(edge_len) else params.diagonal
    up = UP_INDEX[up_axis]
    blocks, block_values, topology, face_block = _structure(mesh, rest64, faces, params)
    particles, weight, interior = _particles(rest64, faces, face_block, blocks, params, up)
    if getattr(mesh, "vertex_color", None) is not None:
        base = np.asarray(mesh.vertex_color, np.float32)[:, :3]
    else:
        base = np.tile(params.base_color, (V, 1))
    outward, below = melt_geometry(rest64, faces, edges, edge_len, up, mean_edge)
    fan_ptr, fan_a, fan_c = vertex_fans(faces, V)
    D = params.diagonal
    return Model(
        rest=rest, faces=faces, edges=edges, face_uv=mesh.face_uv,
        fan_ptr=fan_ptr, fan_a=fan_a, fan_c=fan_c,
        L0=np.ascontiguousarray(params.vertex.flammability, dtype=np.int32),
        meltability=_edge_meltability(params.vertex.meltability, edges, V),
        theta=np.ascontiguousarray(theta_fn(rest, int(seed), params.frequency), np.float32),
        base_color=np.ascontiguousarray(base),
        blocks=blocks, **block_values,
        structure=params.structure, rotation_mode=params.rotation_mode,
        propagation=params.propagation, rigid=params.rigid, removal=params.removal,
        max_tilt=params.max_tilt, support=params.support, support_params=params.support_params,
        topology=topology, guide_color=params.guide_color,
        particles=particles, weight=weight, interior=interior,
        palette=params.palette, glow_ramp=params.glow_ramp, flame_ramp=params.flame_ramp,
        look=params.look,
        noise=np.ascontiguousarray(noise_fn(rest, int(seed), params.spot_frequency,
                                            params.ember_frequency), np.float32),
        diagonal=D, mean_edge=mean_edge, dt=params.dt, substeps=params.substeps,
        fps=params.fps, delay=params.delay, cooldown=params.cooldown, ember=params.ember,
        psi=params.psi, delta_r=params.delta_r, amplitude=params.amplitude,
        relative=params.relative,
        # relative: β = fraction of a mean edge contracted per second at full fuel (see step_vertex)
        k_scale=(mean_edge * mean_edge * params.dt) if params.relative else 1.0,
        t_max=params.t_max, min_edge=config.MIN_EDGE * D, gravity=params.gravity, up=up,
        floor=float(rest64[:, up].min()), use_floor=params.use_floor, seed=int(seed),
        outward=outward, below=below, viscosity=params.viscosity, stretch=params.stretch,
        spread=params.melt_spread,
    )


def _edge_meltability(eps_v: np.ndarray, edges: np.ndarray, vertex_count: int) -> np.ndarray:
    """ε lives on edges (MODEL §7): an edge takes the mean of its ends, a vertex the mean of its
    edges. (V,) float32."""
    eps_v = eps_v.astype(np.float64)
    eps_edge = 0.5 * (eps_v[edges[:, 0]] + eps_v[edges[:, 1]])
    return edge_mean_to_vertex(edges, eps_edge, vertex_count).astype(np.float32)


def _structure(mesh, rest64, faces, params: Parameters):
    """The block grid, its per-block β, ρ, φ, γ, the output topology and each face's block."""
    if params.block_size is not None:
        blocks = build_block_grid(rest64, size=params.block_size)
    else:
        blocks = build_block_grid(rest64, params.block_counts)
    nb, vb, vp = blocks.count, blocks.vertex_block, params.vertex
    values = dict(beta=block_means(vb, vp.displacement_scale, nb),
                  rho=block_means(vb, vp.density, nb),
                  phi=block_means(vb, vp.bond_strength, nb),
                  gamma=block_means(vb, vp.rotation_scale, nb))
    if params.structure:
        mode = params.topology
        face_block = face_blocks(rest64, faces, blocks)
    else:  # no blocks: the welded mesh as it is
        mode = "welded"
        face_block = vb[faces[:, 0]] if len(faces) else np.zeros(0, np.int32)
    corner_group, group_vertex = smoothing_groups(
        rest64, faces, params.crease_angle, getattr(mesh, "corner_normal", None))
    topology = build_output_topology(faces, face_block, vb, len(rest64), mode, corner_group,
                                     group_vertex)
    return blocks, values, topology, face_block


def _particles(rest64, faces, face_block, blocks, params: Parameters, up: int):
    """(ParticleParams, area weights (V,) int32, Interior or None): the pools' parameters with
    the scene's entries, what flames are drawn by, and the inside test they keep out of."""
    weight, area_unit = area_weights(rest64, faces)
    interior = None
    margin = deep = 0.0
    if params.particles:
        interior = build_interior(rest64, faces, face_block, blocks)
        # a voxel's worth off the surface (the distance is exact to about half of one), and
        # culled beyond most of the distance band
        margin, deep = 0.75 * interior.h, (BAND - 0.5) * interior.h
        # surface buried inside another part never emits (area weight 0)
        weight[buried_vertices(interior, rest64, faces, margin)] = 0
    particles = ParticleParams.for_scene(
        params.fire_table, params.smoke_table, params.fire_count, params.smoke_count, params.dt,
        area_unit=area_unit, margin=margin, deep=deep, floor=float(rest64[:, up].min()),
        use_floor=params.use_floor, delay=params.delay, cooldown=params.cooldown,
        rigid=params.rigid)
    return particles, weight, interior
