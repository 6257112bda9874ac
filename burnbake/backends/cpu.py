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

from ..jit import FASTMATH
from ..physics.blocks import (block_matrix, remove_blocks, skin_vertex, tally_block,
                              turn_block)
from ..particles import interior_arrays
from ..physics.look import NOISE_FIELDS, look_noise_vertex
from ..physics.vertex import (arrival_vertex, frame_vertex, output_vertex, step_vertex,
                              theta_vertex)
from .cpu_particles import fire_frame_kernel, particles_step, smoke_frame_kernel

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
                orient):
    for b in prange(orient.shape[0]):
        turn_block(b, n, own, own_prev, neighbor_ptr, neighbors, alive, propagation,
                   removed_step, orient)


@numba.njit(**_JIT)
def matrix_kernel(orient, midpoint, mats):
    for b in prange(orient.shape[0]):
        block_matrix(b, orient, midpoint, mats)


@numba.njit(**_JIT)
def steps_kernel(count, n0, pos_a, pos_b, L, heat_step, L0, meltability, vertex_block, beta, rho,
                 phi, fan_ptr, fan_a, fan_c, delay, relative, k_scale, t_max, min_edge, gravity,
                 dt, up, floor, use_floor, blocks_on, member_ptr, members, rest, cooldown,
                 midpoint, orient, removed_step, neighbor_ptr, neighbors, gamma, mode, seed,
                 weight, burning, smolder, lost, alive, own_a, own_b, propagation, removal,
                 stamp, target, queue, flags, particles_on, mats, lookup, dims, to_grid, rigid,
                 fire_pos, fire_vel, fire_age, fire_life, fire_ids, fire_alive, fire_death,
                 fire_site, smoke_pos, smoke_vel, smoke_age, smoke_life, smoke_ids, smoke_alive,
                 smoke_death, smoke_site, fire_params, smoke_params, area_weight, sdf, sdims,
                 to_voxel, voxel_block):
    # `count` steps in one call (one GIL hand-off a frame, not one a step); positions and the
    # blocks' own rotations ping-pong between their a and b buffers, so after an odd count the
    # results are in the b buffers
    for s in range(count):
        n = n0 + s + 1
        if s % 2 == 0:
            src, dst = pos_a, pos_b
            own_prev, own = own_a, own_b
        else:
            src, dst = pos_b, pos_a
            own_prev, own = own_b, own_a
        for v in prange(pos_a.shape[0]):
            step_vertex(v, n, src, dst, L, heat_step, L0, meltability, vertex_block,
                        beta, rho, phi, fan_ptr, fan_a, fan_c, delay, relative, k_scale, t_max,
                        min_edge, gravity, dt, up, floor, use_floor)
        if blocks_on or particles_on:
            # after the vertex pass: the blocks' counts (flames are drawn by them too)
            tally_kernel(n, member_ptr, members, rest, L, heat_step, L0, delay, cooldown,
                         midpoint, orient, removed_step, neighbor_ptr, neighbors, gamma, rho,
                         mode, seed, up, weight, burning, smolder, lost, alive, own)
        if blocks_on:
            # own rotations, then turns (MODEL §5), removal (§6)
            turn_kernel(n, own, own_prev, neighbor_ptr, neighbors, alive, propagation,
                        removed_step, orient)
            if removal:
                remove_blocks(n, weight, lost, removed_step, neighbor_ptr, neighbors, stamp,
                              target, queue, flags)
        if particles_on:
            # flames start on the surface where this step leaves it (MODEL §8)
            if blocks_on:
                matrix_kernel(orient, midpoint, mats)
            particles_step(n, fire_pos, fire_vel, fire_age, fire_life, fire_ids, fire_alive,
                           fire_death, fire_site, smoke_pos, smoke_vel, smoke_age, smoke_life,
                           smoke_ids, smoke_alive, smoke_death, smoke_site, fire_params,
                           smoke_params, member_ptr, members, rest, dst, L, heat_step, L0,
                           fan_ptr, fan_a, fan_c, lookup, dims, to_grid, mats, delay, cooldown,
                           seed, up, area_weight, sdf, sdims, to_voxel, voxel_block,
                           removed_step)


@numba.njit(**_JIT)
def skin_kernel(n, src, block, collapse, rigid, rest, pos, normals_in, colors_in, temp_in,
                char_in, state_in, removed_step, midpoint, lookup, dims, to_grid, mats, up, floor,
                use_floor, points, normals, colors, temp, char, state):
    for o in prange(src.shape[0]):
        skin_vertex(o, n, src, block, collapse, rigid, rest, pos, normals_in, colors_in,
                    temp_in, char_in, state_in, removed_step, midpoint, lookup, dims, to_grid,
                    mats, up, floor, use_floor, points, normals, colors, temp, char, state)


@numba.njit(**_JIT)
def frame_kernel(n, pos, noise, L, heat_step, L0, delay, cooldown, ember, fan_ptr, fan_a, fan_c,
                 base_color, palette, ramp, look, up, normals, colors, emission, temp_out,
                 char_out, state_out):
    for v in prange(pos.shape[0]):
        frame_vertex(v, n, pos, noise, L, heat_step, L0, delay, cooldown, ember, fan_ptr, fan_a,
                     fan_c, base_color, palette, ramp, look, up, normals, colors, emission,
                     temp_out, char_out, state_out)


@numba.njit(**_JIT)
def output_kernel(src, group, group_ptr, group_corner, faces, points, emission_in, fallback,
                  normals, emission):
    for o in prange(src.shape[0]):
        output_vertex(o, src, group, group_ptr, group_corner, faces, points, emission_in,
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


_NO_SURFACE = np.zeros(1, dtype=np.float64)


class CpuBackend:
    """Runs the physics on the CPU; arrays stay in host memory (no copies)."""

    name = "cpu"

    def theta(self, rest, seed: int, frequency: float) -> np.ndarray:
        out = np.empty(len(rest), dtype=np.float32)
        theta_kernel(out, np.ascontiguousarray(rest, np.float32), np.int64(seed), float(frequency))
        return out

    def look_noise(self, rest, seed: int, spot_frequency: float, ember_frequency: float
                   ) -> np.ndarray:
        """(V, NOISE_FIELDS) float32: the look's noise fields per vertex (physics.look)."""
        out = np.empty((len(rest), NOISE_FIELDS), dtype=np.float32)
        look_noise_kernel(out, np.ascontiguousarray(rest, np.float32), np.int64(seed),
                          float(spot_frequency), float(ember_frequency))
        return out

    def arrival(self, model, state, vertex: int, start_step: int, surface_dist=None) -> None:
        """Fold a heat source at rest vertex ``vertex`` starting at ``start_step`` into heat_step."""
        use_surface = surface_dist is not None
        dist = np.ascontiguousarray(surface_dist, np.float64) if use_surface else _NO_SURFACE
        arrival_kernel(state.heat_step, model.rest, model.theta, int(vertex), model.amplitude,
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
        steps_kernel(count, state.step, state.pos, state.pos_next, state.L, state.heat_step,
                     model.L0, model.meltability, g.vertex_block, model.beta,
                     model.rho, model.phi, model.fan_ptr, model.fan_a, model.fan_c, model.delay,
                     model.relative, model.k_scale, model.t_max, model.min_edge, model.gravity,
                     model.dt, model.up, model.floor, model.use_floor, blocks_on,
                     g.member_ptr, g.members, model.rest, model.cooldown, g.midpoint,
                     state.orient, state.removed_step, g.neighbor_ptr, g.neighbors, model.gamma,
                     model.rotation_mode, model.seed, state.weight, state.burning, state.smolder,
                     state.lost, state.alive, state.own, state.own_next, model.propagation,
                     model.removal, state.stamp, state.target, state.queue, state.flags,
                     particles_on, state.mats, g.lookup, g.dims, g.to_grid, model.rigid,
                     *state.pools.arrays(), model.particles.fire, model.particles.smoke,
                     model.weight, *interior_arrays(model.interior))

    # -- one step's stages on their own, as the fused loop runs them for its first step
    # (burnbake bench times each directly). Step n = state.step + 1 is left half taken: the new
    # positions in state.pos_next, no swap, state.step unchanged; call them in this order.

    def vertex_stage(self, model, state) -> None:
        """Step n's vertex pass (heat, burn, internal deformation): L and state.pos_next."""
        self._launch(model, state, 1, False, False)

    def blocks_stage(self, model, state) -> None:
        """Step n's blocks after its vertex pass: the tally, the turns, the removal test."""
        g, n = model.blocks, state.step + 1
        tally_kernel(n, g.member_ptr, g.members, model.rest, state.L, state.heat_step, model.L0,
                     model.delay, model.cooldown, g.midpoint, state.orient, state.removed_step,
                     g.neighbor_ptr, g.neighbors, model.gamma, model.rho, model.rotation_mode,
                     model.seed, model.up, state.weight, state.burning, state.smolder,
                     state.lost, state.alive, state.own_next)
        turn_kernel(n, state.own_next, state.own, g.neighbor_ptr, g.neighbors, state.alive,
                    model.propagation, state.removed_step, state.orient)
        if model.removal:
            remove_blocks(n, state.weight, state.lost, state.removed_step, g.neighbor_ptr,
                          g.neighbors, state.stamp, state.target, state.queue, state.flags)

    def particles_stage(self, model, state) -> None:
        """Step n's fire and smoke after its blocks: the block transforms, both pools."""
        g, n = model.blocks, state.step + 1
        if model.structure:
            matrix_kernel(state.orient, g.midpoint, state.mats)
        particles_step(n, *state.pools.arrays(), model.particles.fire, model.particles.smoke,
                       g.member_ptr, g.members, model.rest, state.pos_next, state.L,
                       state.heat_step, model.L0, model.fan_ptr, model.fan_a, model.fan_c,
                       g.lookup, g.dims, g.to_grid, state.mats, model.delay, model.cooldown,
                       model.seed, model.up, model.weight, *interior_arrays(model.interior),
                       state.removed_step)

    def warm(self, model, state) -> None:
        """Compile (or load from numba's disk cache) the step kernel for this model's arrays
        without taking a step, so a bake's first frames time the simulation alone."""
        self.step(model, state, 0)

    @staticmethod
    def kernels_cached() -> bool | None:
        """Whether numba's disk cache already holds every kernel a bake launches (a warm
        start: loading them takes a second or two); False when they will be compiled (the
        first run, or after an upgrade); None when numba's cache cannot be inspected."""
        try:  # numba's own index of cached overloads; empty when the source changed
            return all(k._cache._cache_file._load_index() for k in _BAKE_KERNELS)
        except Exception:
            return None

    @staticmethod
    def kernels_compiled() -> int:
        """How many kernel compilations this process has done (not loaded from the cache)."""
        return sum(sum(k.stats.cache_misses.values()) for k in _BAKE_KERNELS)

    def frame(self, model, state, out) -> None:
        """Fill a FrameOutputs with the state's smooth normals, albedo, emission, temperature,
        char and states per welded vertex (rest frame)."""
        frame_kernel(state.step, state.pos, model.noise, state.L, state.heat_step, model.L0,
                     model.delay, float(model.cooldown), model.ember, model.fan_ptr, model.fan_a,
                     model.fan_c, model.base_color, model.palette, model.glow_ramp, model.look,
                     model.up, out.normals, out.colors, out.emission, out.temperature, out.char,
                     out.state)

    def output(self, model, welded, out) -> None:
        """The output vertices' creased normals (from out.points, final) and emission (from
        welded's); out.normals holds the smooth ones on entry, kept where faces collapsed."""
        topo = model.topology
        output_kernel(topo.src, topo.group, topo.group_ptr, topo.group_corner, topo.faces,
                      out.points, welded.emission, out.normals, out.normals, out.emission)

    def block_matrices(self, model, state) -> None:
        """state.mats (B, 3, 4) from the blocks' orientations."""
        matrix_kernel(state.orient, model.blocks.midpoint, state.mats)

    def skin(self, model, state, welded, out) -> None:
        """Output vertices in world space (MODEL §5.5): ``welded`` per welded vertex (from
        frame()) in, ``out`` per output vertex; needs block_matrices() first."""
        g, topo = model.blocks, model.topology
        skin_kernel(state.step, topo.src, topo.block, topo.mode == "constant", model.rigid,
                    model.rest, state.pos, welded.normals, welded.colors, welded.temperature,
                    welded.char, welded.state, state.removed_step, g.midpoint, g.lookup, g.dims,
                    g.to_grid, state.mats, model.up, model.floor, model.use_floor, out.points,
                    out.normals, out.colors, out.temperature, out.char, out.state)


# what a bake launches from the host (the step kernel's callees compile into it)
_BAKE_KERNELS = (steps_kernel, frame_kernel, skin_kernel, matrix_kernel, arrival_kernel,
                 theta_kernel, fire_frame_kernel, smoke_frame_kernel, output_kernel,
                 look_noise_kernel)
