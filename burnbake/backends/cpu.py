"""The CPU backend: numba ``prange`` launchers over the per-element physics functions.

Kernels take arrays and scalars only; ``CpuBackend`` unpacks Model and State for them. Each
``X_kernel`` runs ``X_vertex(v, ...)`` for every vertex v, which is how the CUDA launchers will
call the same functions.
``cache=True`` keeps a second bake from recompiling; ``nogil=True`` lets the USD writer thread
run while a kernel does.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import prange

from burnbake.physics.jit import FASTMATH
from burnbake.model.build import FrameArrays, FrameOutputs
from burnbake.backends.cpu_pools import particle_frame
from burnbake.model.particles import interior_arrays
from burnbake.backends import twins
from burnbake.backends.twins import VERTEX_CHUNK, vertex_chunks
from burnbake.physics.blocks import skin_vertex, tally_block, turn_block
from burnbake.physics.look import NOISE_FIELDS, look_noise_vertex
from burnbake.physics.support import pieces_step, world_block
from burnbake.physics.vertex import (arrival_vertex, face_normal, frame_vertex, output_vertex,
                                     step_vertex, theta_vertex)
from burnbake.backends.cpu_particles import (fire_frame_kernel, fire_kernel, particles_step, smoke_frame_kernel,
                            smoke_kernel, smolder_kernel)

_JIT = dict(parallel=True, cache=True, nogil=True, error_model="numpy", fastmath=FASTMATH)


@numba.njit(**_JIT)
def tally_kernel(n, member_ptr, members, rest, L, heat_step, L0, delay, cooldown, midpoint,
                 orient, removed_step, neighbor_ptr, neighbors, gamma, rho, mode, seed, up,
                 weight, burning, smolder, lost, alive, own):
    for b in prange(weight.shape[0]):
        tally_block(b, n, member_ptr, members, rest, L, heat_step, L0, delay, cooldown,
                    midpoint, orient, removed_step, neighbor_ptr, neighbors, gamma, rho, mode,
                    seed, up, weight, burning, smolder, lost, alive, own)


@numba.njit(**_JIT)
def turn_kernel(n, own, own_prev, neighbor_ptr, neighbors, alive, propagation, removed_step,
                orient, max_tilt, link):
    for b in prange(orient.shape[0]):
        turn_block(b, n, own, own_prev, neighbor_ptr, neighbors, alive, propagation,
                   removed_step, orient, max_tilt, link)


@numba.njit(**_JIT)
def world_kernel(orient, midpoint, body, crush, support_ptr, support, pos, up, frames, mats,
                 nmats, squash, centre):
    for b in prange(orient.shape[0]):
        world_block(b, orient, midpoint, body, crush, support_ptr, support, pos, up, frames,
                    mats, nmats, squash, centre)


@numba.njit(**_JIT)
def steps_kernel(count, n0, pos_a, pos_b, L, heat_step, L0, meltability, vertex_block, beta, rho,
                 phi, fan_ptr, fan_a, fan_c, delay, relative, k_scale, t_max, min_edge, gravity,
                 dt, up, floor, use_floor, drop_a, drop_b, outward, below, melt, blocks_on,
                 member_ptr, members, rest, cooldown,
                 midpoint, orient, removed_step, neighbor_ptr, neighbors, gamma, mode, seed,
                 weight, burning, smolder, lost, alive, own_a, own_b, propagation, removal,
                 max_tilt,
                 stamp, target, queue, flags, particles_on, mats, lookup, dims, to_grid, rigid,
                 fire_pos, fire_vel, fire_age, fire_life, fire_ids, fire_alive, fire_death,
                 fire_site, smoke_pos, smoke_vel, smoke_age, smoke_life, smoke_ids, smoke_alive,
                 smoke_death, smoke_site, fire_params, smoke_params, area_weight, sdf, sdims,
                 to_voxel, voxel_block, voxel_vertex, support_on, link, piece, order, start,
                 anchored, radius, support_ptr, support, frames, nmats, squash, box, body, crush,
                 contacts, dist, load, live, flat_cell, support_params, centroid, spread, centre,
                 fire_clear, smoke_clear):
    # `count` steps in one call (one GIL hand-off a frame, not one a step); positions, the melt's
    # drops and the blocks' own rotations ping-pong between their a and b buffers, so after an
    # odd count the results are in the b buffers
    for s in range(count):
        n = n0 + s + 1
        if s % 2 == 0:
            src, dst = pos_a, pos_b
            own_prev, own = own_a, own_b
            drop_in, drop_out = drop_a, drop_b
        else:
            src, dst = pos_b, pos_a
            own_prev, own = own_b, own_a
            drop_in, drop_out = drop_b, drop_a
        # the heated vertices lie where the fire is, often one end of the index range (the
        # bench's 1M sphere half way: 22% heated in the first half, 81% in the second), so the
        # threads' shares of the pass are chunks strewn over the range, not one half each
        chunks, stride = vertex_chunks(pos_a.shape[0])
        for j in prange(chunks):
            first = ((j * stride) % chunks) * VERTEX_CHUNK
            for v in range(first, min(first + VERTEX_CHUNK, pos_a.shape[0])):
                step_vertex(v, n, src, dst, L, heat_step, L0, meltability, vertex_block,
                            beta, rho, phi, fan_ptr, fan_a, fan_c, delay, relative, k_scale,
                            t_max, min_edge, up, floor, use_floor, drop_in, drop_out, rest,
                            outward, below, melt)
        if blocks_on or particles_on:
            # after the vertex pass: the blocks' counts (flames are drawn by them too)
            tally_kernel(n, member_ptr, members, rest, L, heat_step, L0, delay, cooldown,
                         midpoint, orient, removed_step, neighbor_ptr, neighbors, gamma, rho,
                         mode, seed, up, weight, burning, smolder, lost, alive, own)
        if blocks_on:
            # own rotations, then turns (MODEL §5), removal (§6)
            turn_kernel(n, own, own_prev, neighbor_ptr, neighbors, alive, propagation,
                        removed_step, orient, max_tilt, link)
            # removal; pieces rest, break, fall and tip (MODEL §5.6); then every block's transform
            pieces_step(n, removal, support_on, weight, lost, removed_step, member_ptr,
                        neighbor_ptr, neighbors, stamp, target, queue, flags, flat_cell, live,
                        link, piece, order, start, anchored, midpoint, radius, support_ptr,
                        support, dst, frames, mats, squash, to_grid, box, body, crush, contacts,
                        dist, load, up, floor, use_floor, dt, support_params, centroid, spread,
                        centre)
            world_kernel(orient, midpoint, body, crush, support_ptr, support, dst, up, frames,
                         mats, nmats, squash, centre)
        if particles_on:
            # flames start on the surface where this step leaves it (MODEL §8)
            particles_step(n, fire_pos, fire_vel, fire_age, fire_life, fire_ids, fire_alive,
                           fire_death, fire_site, smoke_pos, smoke_vel, smoke_age, smoke_life,
                           smoke_ids, smoke_alive, smoke_death, smoke_site, fire_params,
                           smoke_params, member_ptr, members, rest, dst, L, heat_step, L0,
                           fan_ptr, fan_a, fan_c, live, dims, to_grid, mats, delay, cooldown,
                           seed, up, area_weight, sdf, sdims, to_voxel, voxel_block,
                           voxel_vertex, removed_step, fire_clear, smoke_clear)


@numba.njit(**_JIT)
def skin_kernel(n, src, block, collapse, rigid, rest, pos, normals_in, colors_in, temp_in,
                char_in, state_in, piece, midpoint, lookup, dims, to_grid, mats, up, floor,
                use_floor, points, normals, colors, temp, char, state, nmats):
    for o in prange(src.shape[0]):
        skin_vertex(o, n, src, block, collapse, rigid, rest, pos, normals_in, colors_in,
                    temp_in, char_in, state_in, piece, midpoint, lookup, dims, to_grid,
                    mats, up, floor, use_floor, points, normals, colors, temp, char, state,
                    nmats)


@numba.njit(**_JIT)
def frame_kernel(n, pos, noise, L, heat_step, L0, delay, cooldown, ember, fan_ptr, fan_a, fan_c,
                 base_color, palette, ramp, look, up, normals, colors, emission, temp_out,
                 char_out, state_out):
    for v in prange(pos.shape[0]):
        frame_vertex(v, n, pos, noise, L, heat_step, L0, delay, cooldown, ember, fan_ptr, fan_a,
                     fan_c, base_color, palette, ramp, look, up, normals, colors, emission,
                     temp_out, char_out, state_out)


@numba.njit(**_JIT)
def face_kernel(faces, points, face_normals):
    for f in prange(faces.shape[0]):
        face_normal(f, faces, points, face_normals)


@numba.njit(**_JIT)
def output_kernel(src, group, group_ptr, group_corner, face_normals, emission_in, fallback,
                  normals, emission):
    # after face_kernel: every face's normal is read by the corners of several groups
    for o in prange(src.shape[0]):
        output_vertex(o, src, group, group_ptr, group_corner, face_normals, emission_in,
                      fallback, normals, emission)


@numba.njit(**_JIT)
def look_noise_kernel(noise, rest, seed, spot_frequency, ember_frequency):
    for v in prange(rest.shape[0]):
        look_noise_vertex(v, noise, rest, seed, spot_frequency, ember_frequency)


@numba.njit(**_JIT)
def arrival_kernel(heat_step, rest, theta, src, amplitude, delta_r, psi, start_step,
                   surface_dist, use_surface):
    for v in prange(rest.shape[0]):
        arrival_vertex(v, heat_step, rest, theta, src, amplitude, delta_r, psi, start_step,
                       surface_dist, use_surface)


@numba.njit(**_JIT)
def theta_kernel(out, rest, seed, frequency):
    for v in prange(rest.shape[0]):
        theta_vertex(v, out, rest, seed, frequency)


def steps_variant(vertices: bool, blocks: bool, fire: bool, smoke: bool):
    """steps_kernel with the per-step regions not worth threads (backends.twins) on serial
    twins: the blocks' tally (V elements), their turns and transforms (B), the fire pool and
    the smoke pool. The vertex pass itself stays a prange, whose threads the caller sets (its
    serial compilation runs a third slower). All four parallel: steps_kernel itself."""
    if vertices and blocks and fire and smoke:
        return steps_kernel
    serial = "".join(c for c, on in zip("tbfs", (vertices, blocks, fire, smoke)) if not on)
    keep = lambda kernel, on: kernel if on else twins.serial(kernel)  # noqa: E731
    particles = particles_step if fire and smoke else twins.variant(
        particles_step, "s_" + serial.replace("t", "").replace("b", ""), parallel=False, swaps={
            "fire_kernel": keep(fire_kernel, fire), "smoke_kernel": keep(smoke_kernel, smoke),
            "smolder_kernel": keep(smolder_kernel, smoke)})
    return twins.variant(steps_kernel, "s_" + serial, parallel=True, swaps={
        "tally_kernel": keep(tally_kernel, vertices), "turn_kernel": keep(turn_kernel, blocks),
        "world_kernel": keep(world_kernel, blocks), "particles_step": particles})


_NO_SURFACE = np.zeros(1, dtype=np.float64)


class CpuBackend:
    """Runs the physics on the CPU; arrays stay in host memory (no copies)."""

    name = "cpu"
    summary = "the CPU backend"

    def __init__(self):
        self._welded = None  # scratch for the welded outputs the skinning reads
        self._face_normals = None  # scratch (F, 3) float64: the output faces' normals

    def to_host(self, state, names=None) -> None:
        """Nothing to copy: the host State is the state (CudaBackend copies it back)."""

    def to_device(self, model, state) -> None:
        """Nothing to copy: the host State is the state."""

    def theta(self, rest, seed: int, frequency: float) -> np.ndarray:
        out = np.empty(len(rest), dtype=np.float32)
        theta_launch = twins.pick(theta_kernel, len(rest))
        theta_launch(out, np.ascontiguousarray(rest, np.float32), np.int64(seed), float(frequency))
        return out

    def look_noise(self, rest, seed: int, spot_frequency: float, ember_frequency: float
                   ) -> np.ndarray:
        """(V, NOISE_FIELDS) float32: the look's noise fields per vertex (physics.look)."""
        out = np.empty((len(rest), NOISE_FIELDS), dtype=np.float32)
        look_noise_launch = twins.pick(look_noise_kernel, len(rest))
        look_noise_launch(out, np.ascontiguousarray(rest, np.float32), np.int64(seed),
                          float(spot_frequency), float(ember_frequency))
        return out

    def arrival(self, model, state, vertex: int, start_step: int, surface_dist=None) -> None:
        """Fold a heat source at rest vertex ``vertex`` starting at ``start_step`` into heat_step."""
        use_surface = surface_dist is not None
        dist = np.ascontiguousarray(surface_dist, np.float64) if use_surface else _NO_SURFACE
        arrival_launch = twins.pick(arrival_kernel, model.vertex_count)
        arrival_launch(state.heat_step, model.rest, model.theta, int(vertex), model.amplitude,
                       model.delta_r, model.psi, int(start_step), dist, use_surface)

    def step(self, model, state, count: int = 1) -> None:
        """Advance the state by ``count`` steps (positions and own rotations double-buffered).
        ``count`` 0 takes no step but compiles the kernel for these arrays (warm())."""
        if count < 0:
            return
        self._launch(model, state, count, model.structure, model.particles_on)
        if count % 2:
            state.swap()
        state.step += count

    def _launch(self, model, state, count: int, blocks_on: bool, particles_on: bool) -> None:
        g = model.blocks
        sizes = (model.vertex_count, g.count, model.particles.fire_count,
                 model.particles.smoke_count)
        worth = [twins.worth_parallel(n) for n in sizes]
        # one thread for the whole call unless the vertices or a pool are worth more
        steps_launch = twins.threads_for(steps_variant(*worth), worth[0] or worth[2] or worth[3])
        steps_launch(count, state.step, state.pos, state.pos_next, state.L, state.heat_step,
                     model.L0, model.meltability, g.vertex_block, model.beta,
                     model.rho, model.phi, model.fan_ptr, model.fan_a, model.fan_c, model.delay,
                     model.relative, model.k_scale, model.t_max, model.min_edge, model.gravity,
                     model.dt, model.up, model.floor, model.use_floor, state.drop,
                     state.drop_next, model.outward, model.below, model.melt, blocks_on,
                     g.member_ptr, g.members, model.rest, model.cooldown, g.midpoint,
                     state.orient, state.removed_step, g.neighbor_ptr, g.neighbors, model.gamma,
                     model.rotation_mode, model.seed, state.weight, state.burning, state.smolder,
                     state.lost, state.alive, state.own, state.own_next, model.propagation,
                     model.removal, model.max_tilt, state.stamp, state.target, state.queue,
                     state.flags, particles_on, state.mats, g.lookup, g.dims, g.to_grid,
                     model.rigid, *state.pools.arrays(), model.particles.fire,
                     model.particles.smoke, model.weight, *interior_arrays(model.interior),
                     model.support, state.link, state.piece, state.order,
                     state.start, state.anchored, g.radius, g.support_ptr, g.support,
                     state.frames, state.nmats, state.squash, g.box, state.body, state.crush,
                     state.contacts, state.dist, state.load, state.live, g.flat_cell,
                     model.support_params, g.centroid, g.spread, state.centre,
                     *state.pools.clears())

    # -- one step's stages on their own, as the fused loop runs them for its first step
    # (burnbake bench times each directly). Step n = state.step + 1 is left half taken: the new
    # positions in state.pos_next, no swap, state.step unchanged; call them in this order.

    def vertex_stage(self, model, state) -> None:
        """Step n's vertex pass (heat, burn, internal deformation): L and state.pos_next."""
        self._launch(model, state, 1, False, False)

    def blocks_stage(self, model, state) -> None:
        """Step n's blocks after its vertex pass: the tally, the turns, the removal, support
        (MODEL §5.6) and the block transforms; as the fused loop, with blocks off the tally
        alone (particles on) or nothing."""
        g, n = model.blocks, state.step + 1
        if not (model.structure or model.particles_on):
            return
        tally_kernel(n, g.member_ptr, g.members, model.rest, state.L, state.heat_step, model.L0,
                     model.delay, model.cooldown, g.midpoint, state.orient, state.removed_step,
                     g.neighbor_ptr, g.neighbors, model.gamma, model.rho, model.rotation_mode,
                     model.seed, model.up, state.weight, state.burning, state.smolder,
                     state.lost, state.alive, state.own_next)
        if not model.structure:
            return
        turn_kernel(n, state.own_next, state.own, g.neighbor_ptr, g.neighbors, state.alive,
                    model.propagation, state.removed_step, state.orient, model.max_tilt,
                    state.link)
        pieces_step(n, model.removal, model.support, state.weight, state.lost,
                    state.removed_step, g.member_ptr, g.neighbor_ptr, g.neighbors, state.stamp,
                    state.target, state.queue, state.flags, g.flat_cell, state.live, state.link,
                    state.piece, state.order, state.start, state.anchored, g.midpoint, g.radius,
                    g.support_ptr, g.support, state.pos_next, state.frames, state.mats,
                    state.squash, g.to_grid, g.box, state.body, state.crush, state.contacts,
                    state.dist, state.load, model.up, model.floor, model.use_floor, model.dt,
                    model.support_params, g.centroid, g.spread, state.centre)
        world_kernel(state.orient, g.midpoint, state.body, state.crush, g.support_ptr,
                     g.support, state.pos_next, model.up, state.frames, state.mats, state.nmats,
                     state.squash, state.centre)

    def particles_stage(self, model, state) -> None:
        """Step n's fire and smoke after its blocks (whose transforms blocks_stage left in
        state.mats): both pools."""
        g, n = model.blocks, state.step + 1
        particles_step(n, *state.pools.arrays(), model.particles.fire, model.particles.smoke,
                       g.member_ptr, g.members, model.rest, state.pos_next, state.L,
                       state.heat_step, model.L0, model.fan_ptr, model.fan_a, model.fan_c,
                       state.live, g.dims, g.to_grid, state.mats, model.delay, model.cooldown,
                       model.seed, model.up, model.weight, *interior_arrays(model.interior),
                       state.removed_step, *state.pools.clears())

    def warm(self, model, state) -> None:
        """Compile (or load from numba's disk cache) the step kernel for this model's arrays
        without taking a step, so a bake's first frames time the simulation alone."""
        self.step(model, state, 0)

    @staticmethod
    def kernels_cached(sizes=(0, 0, 0, 0)) -> bool | None:
        """Whether numba's disk cache already holds every kernel a bake launches (a warm
        start: loading them takes a second or two); False when they will be compiled (the
        first run, or after an upgrade); None when numba's cache cannot be inspected.

        sizes: (vertices, blocks, fire, smoke) of the bake, which pick the steps kernel's
        variant (steps_variant) it launches: asking for steps_kernel itself, which only a big
        multi-threaded bake launches, made every warm bake say it was compiling."""
        steps = steps_variant(*(twins.worth_parallel(int(n)) for n in sizes))
        count = dict(zip(("vertices", "blocks", "fire", "smoke"), (int(n) for n in sizes)))
        # what twins.pick launches for each region: a launcher, or its serial twin (the output
        # vertices counted as the welded ones, which they are at least)
        picked = [twins.pick(k, count[region]) for k, region in _LAUNCH_REGION.items()]
        launched = [getattr(k, "kernel", k) for k in picked]
        try:  # numba's own index of cached overloads; empty when the source changed
            return all(k._cache._cache_file._load_index() for k in (steps, *launched))
        except Exception:
            return None

    @staticmethod
    def kernels_compiled() -> int:
        """How many kernel compilations this process has done (not loaded from the cache),
        the steps kernel's variants and twins included."""
        kernels = {id(k): k for k in _BAKE_KERNELS}
        kernels.update({id(k): k for family in twins._FAMILY.values() for k in family})
        return sum(sum(k.stats.cache_misses.values()) for k in kernels.values())

    def frame(self, model, state, out) -> None:
        """Fill a FrameOutputs with the state's smooth normals, albedo, emission, temperature,
        char and states per welded vertex (rest frame)."""
        frame_launch = twins.pick(frame_kernel, model.vertex_count)
        frame_launch(state.step, state.pos, model.noise, state.L, state.heat_step, model.L0,
                     model.delay, float(model.cooldown), model.ember, model.fan_ptr, model.fan_a,
                     model.fan_c, model.base_color, model.palette, model.glow_ramp, model.look,
                     model.up, out.normals, out.colors, out.emission, out.temperature, out.char,
                     out.state)
        out.points[...] = state.pos

    def output(self, model, welded, out) -> None:
        """The output vertices' creased normals (from out.points, final) and emission (from
        welded's); out.normals holds the smooth ones on entry, kept where faces collapsed."""
        topo = model.topology
        if self._face_normals is None or len(self._face_normals) != len(topo.faces):
            self._face_normals = np.empty((len(topo.faces), 3), np.float64)
        face_launch = twins.pick(face_kernel, topo.vertex_count)  # as kernels_cached asks
        face_launch(topo.faces, out.points, self._face_normals)
        output_launch = twins.pick(output_kernel, topo.vertex_count)
        output_launch(topo.src, topo.group, topo.group_ptr, topo.group_corner,
                      self._face_normals, welded.emission, out.normals, out.normals,
                      out.emission)

    def block_matrices(self, model, state) -> None:
        """state.mats (B, 3, 4) and nmats, frames, squash from the blocks' tilts, their pieces'
        motion and compaction (physics.support.world_block)."""
        g = model.blocks
        world_launch = twins.pick(world_kernel, g.count)
        world_launch(state.orient, g.midpoint, state.body, state.crush, g.support_ptr,
                     g.support, state.pos, model.up, state.frames, state.mats, state.nmats,
                     state.squash, state.centre)

    def skin(self, model, state, welded, out) -> None:
        """Output vertices in world space (MODEL §5.5): ``welded`` per welded vertex (from
        frame()) in, ``out`` per output vertex; needs block_matrices() first."""
        g, topo = model.blocks, model.topology
        skin_launch = twins.pick(skin_kernel, topo.vertex_count)
        skin_launch(state.step, topo.src, topo.block, topo.mode == "constant", model.rigid,
                    model.rest, state.pos, welded.normals, welded.colors, welded.temperature,
                    welded.char, welded.state, state.piece, g.midpoint, g.lookup, g.dims,
                    g.to_grid, state.mats, model.up, model.floor, model.use_floor, out.points,
                    out.normals, out.colors, out.temperature, out.char, out.state, state.nmats)

    def outputs(self, model, state):
        """This step's frame outputs (model.FrameArrays in fresh arrays), computed now; returns
        the function that returns them (CudaBackend's waits for its copies there).

        With blocks on, the mesh is skinned by the block transforms onto the output topology;
        either way the output vertices are split along creases and their normals come from the
        final surface.
        """
        fire, smoke = particle_frame(state.pools, model.particles, state.step, model.flame_ramp,
                                     model.up)
        orient = removed_step = centre = piece_turn = None
        if self._welded is None or len(self._welded.state) != model.vertex_count:
            self._welded = FrameOutputs.empty(model.vertex_count)
        welded, topo = self._welded, model.topology
        self.frame(model, state, welded)
        mesh = FrameOutputs.empty(topo.vertex_count)
        if not model.structure:
            for name in ("points", "normals", "colors", "temperature", "char", "state"):
                np.take(getattr(welded, name), topo.src, axis=0, out=getattr(mesh, name))
        else:
            self.block_matrices(model, state)
            self.skin(model, state, welded, mesh)
            orient, removed_step = state.orient.copy(), state.removed_step.copy()
            centre, piece_turn = state.centre.copy(), state.body[:, 0:4].copy()
        self.output(model, welded, mesh)
        arrays = FrameArrays(mesh=mesh, orient=orient, removed_step=removed_step, centre=centre,
                             piece_turn=piece_turn, fire=fire, smoke=smoke, step=state.step)
        return lambda: arrays


# what a bake launches from the host besides the steps kernel (whose callees compile into
# it), each with the region whose size makes twins.pick choose the launcher or its serial twin
# (the output faces' pass is sized by the output vertices too)
_LAUNCH_REGION = {frame_kernel: "vertices", skin_kernel: "vertices", world_kernel: "blocks",
                  arrival_kernel: "vertices", theta_kernel: "vertices", fire_frame_kernel: "fire",
                  smoke_frame_kernel: "smoke", face_kernel: "vertices", output_kernel: "vertices",
                  look_noise_kernel: "vertices"}
_BAKE_KERNELS = (steps_kernel, *_LAUNCH_REGION)
