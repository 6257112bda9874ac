"""CUDA launchers: grid-stride twins of backends/cpu.py's kernels over the same physics.

Every kernel here has the name and the arguments of its CPU twin and calls the same
per-element functions, recompiled for the GPU by ``jit.cuda_device`` from the one Python source
(a formula is never written twice). Each thread loops over the elements a grid apart, so any
grid size covers any input; ``CudaBackend`` (cuda_backend.py) moves the memory and picks the
launch sizes. ``steps_kernel`` runs all of a call's steps in one cooperative launch, its passes
separated by grid syncs: one launch a frame, where a launch per pass would cost ~10 µs of
host-side dispatch ten times a step. Small serial work (removal, the piece labels and support,
the births' prefix sums) runs on one thread between syncs, never on the host.
Nothing that decides a state uses an atomic: each thread writes only its own elements.
"""

from __future__ import annotations

from numba import cuda

from burnbake.physics.jit import cuda_device
from burnbake.physics import blocks as _blocks
from burnbake.physics import look as _look
from burnbake.physics import support as _support
from burnbake.physics import vertex as _vertex
from burnbake.backends.cuda_particles import (birth_pass, dead_chunk, emission_weights, fire_slot, handoff_slot,
                             move_slot, smolder_slot)

# the physics, for the GPU, under the names the CPU launchers call them by
step_vertex = cuda_device(_vertex.step_vertex)
frame_vertex = cuda_device(_vertex.frame_vertex)
output_vertex = cuda_device(_vertex.output_vertex)
face_normal = cuda_device(_vertex.face_normal)
look_noise_vertex = cuda_device(_look.look_noise_vertex)
arrival_vertex = cuda_device(_vertex.arrival_vertex)
theta_vertex = cuda_device(_vertex.theta_vertex)
tally_block = cuda_device(_blocks.tally_block)
turn_block = cuda_device(_blocks.turn_block)
skin_vertex = cuda_device(_blocks.skin_vertex)
world_block = cuda_device(_support.world_block)
# removal, then support or the piece labels: one thread (the order decides what is removed)
pieces_pass = cuda_device(_support.pieces_step)

_JIT = dict(cache=True)


@cuda.jit(**_JIT)
def vertex_kernel(n, pos_in, pos_out, L, heat_step, L0, meltability, vertex_block, beta, rho,
                  phi, fan_ptr, fan_a, fan_c, delay, relative, k_scale, t_max, min_edge, up,
                  floor, use_floor, drop_in, drop_out, rest, outward, below, melt):
    # one vertex pass of step n: the loop steps_kernel runs first each step (CPU: its prange)
    for v in range(cuda.grid(1), pos_in.shape[0], cuda.gridsize(1)):
        step_vertex(v, n, pos_in, pos_out, L, heat_step, L0, meltability, vertex_block, beta,
                    rho, phi, fan_ptr, fan_a, fan_c, delay, relative, k_scale, t_max, min_edge,
                    up, floor, use_floor, drop_in, drop_out, rest, outward, below, melt)


@cuda.jit(**_JIT)
def tally_kernel(n, member_ptr, members, rest, L, heat_step, L0, delay, cooldown, midpoint,
                 orient, removed_step, neighbor_ptr, neighbors, gamma, rho, mode, seed, up,
                 weight, burning, smolder, lost, alive, own):
    for b in range(cuda.grid(1), weight.shape[0], cuda.gridsize(1)):
        tally_block(b, n, member_ptr, members, rest, L, heat_step, L0, delay, cooldown,
                    midpoint, orient, removed_step, neighbor_ptr, neighbors, gamma, rho, mode,
                    seed, up, weight, burning, smolder, lost, alive, own)


@cuda.jit(**_JIT)
def turn_kernel(n, own, own_prev, neighbor_ptr, neighbors, alive, propagation, removed_step,
                orient, max_tilt, link):
    for b in range(cuda.grid(1), orient.shape[0], cuda.gridsize(1)):
        turn_block(b, n, own, own_prev, neighbor_ptr, neighbors, alive, propagation,
                   removed_step, orient, max_tilt, link)


@cuda.jit(**_JIT)
def pieces_kernel(n, removal, support_on, weight, lost, removed_step, member_ptr, neighbor_ptr,
                  neighbors, stamp, target, queue, flags, flat_cell, live, link, piece, order,
                  start, anchored, midpoint, radius, support_ptr, support, pos, frames, mats,
                  squash, to_grid, box, body, crush, contacts, dist, load, up, floor, use_floor,
                  dt, support_params, centroid, spread, centre):
    if cuda.grid(1) == 0:
        pieces_pass(n, removal, support_on, weight, lost, removed_step, member_ptr,
                    neighbor_ptr, neighbors, stamp, target, queue, flags, flat_cell, live, link,
                    piece, order, start, anchored, midpoint, radius, support_ptr, support, pos,
                    frames, mats, squash, to_grid, box, body, crush, contacts, dist, load, up,
                    floor, use_floor, dt, support_params, centroid, spread, centre)


@cuda.jit(**_JIT)
def world_kernel(orient, midpoint, body, crush, support_ptr, support, pos, up, frames, mats,
                 nmats, squash, centre):
    for b in range(cuda.grid(1), orient.shape[0], cuda.gridsize(1)):
        world_block(b, orient, midpoint, body, crush, support_ptr, support, pos, up, frames,
                    mats, nmats, squash, centre)


@cuda.jit(**_JIT)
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
                 to_voxel, voxel_block, voxel_vertex, support_on, link, piece, order, start, anchored, radius,
                 support_ptr, support, frames, nmats, squash, box, body, crush, contacts, dist,
                 load, live, flat_cell, support_params, centroid, spread, centre, fire_emitting,
                 smoke_emitting, fire_prefix, smoke_prefix, fire_dead, smoke_dead, fire_chance,
                 smoke_chance, fire_clear, smoke_clear):
    # the CPU steps_kernel's arguments, then the particles' scratch (cuda_particles.
    # particles_step's; device code allocates nothing). Launched cooperatively: every
    # grid.sync() is a barrier across the whole grid, where the CPU twin ends a prange loop.
    grid = cuda.cg.this_grid()
    first = cuda.grid(1)
    stride = cuda.gridsize(1)
    nb = weight.shape[0]
    chunks = max(fire_dead.shape[0], smoke_dead.shape[0])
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
        for v in range(first, pos_a.shape[0], stride):
            step_vertex(v, n, src, dst, L, heat_step, L0, meltability, vertex_block, beta, rho,
                        phi, fan_ptr, fan_a, fan_c, delay, relative, k_scale, t_max, min_edge,
                        up, floor, use_floor, drop_in, drop_out, rest, outward, below, melt)
        grid.sync()
        if blocks_on or particles_on:
            for b in range(first, nb, stride):
                tally_block(b, n, member_ptr, members, rest, L, heat_step, L0, delay, cooldown,
                            midpoint, orient, removed_step, neighbor_ptr, neighbors, gamma, rho,
                            mode, seed, up, weight, burning, smolder, lost, alive, own)
            # the emitting areas read the vertices alone and the dead counts the pools, which
            # no block pass writes: the same phase (the CPU works them out after the blocks)
            if particles_on:
                for b in range(first, nb, stride):
                    emission_weights(b, n, member_ptr, members, heat_step, L, L0, delay,
                                     cooldown, area_weight, fire_emitting, smoke_emitting)
                for c in range(first, chunks, stride):
                    if c < fire_dead.shape[0]:
                        dead_chunk(c, fire_alive, fire_dead)
                    if c < smoke_dead.shape[0]:
                        dead_chunk(c, smoke_alive, smoke_dead)
            grid.sync()
        if blocks_on:
            for b in range(first, nb, stride):
                turn_block(b, n, own, own_prev, neighbor_ptr, neighbors, alive, propagation,
                           removed_step, orient, max_tilt, link)
            grid.sync()
        # the serial block work and the births' prefix sums read and write disjoint arrays:
        # one phase, on threads of different warps so that they overlap
        if blocks_on and first == 0:
            pieces_pass(n, removal, support_on, weight, lost, removed_step, member_ptr,
                        neighbor_ptr, neighbors, stamp, target, queue, flags, flat_cell, live,
                        link, piece, order, start, anchored, midpoint, radius, support_ptr,
                        support, dst, frames, mats, squash, to_grid, box, body, crush, contacts,
                        dist, load, up, floor, use_floor, dt, support_params, centroid, spread,
                        centre)
        if particles_on and first == min(32, stride - 1):
            birth_pass(fire_emitting, smoke_emitting, fire_prefix, smoke_prefix, fire_dead,
                       smoke_dead, fire_params, smoke_params, fire_chance, smoke_chance)
        if blocks_on or particles_on:
            grid.sync()
        if blocks_on:  # every block's transform, from its tilt and its piece's motion
            for b in range(first, nb, stride):
                world_block(b, orient, midpoint, body, crush, support_ptr, support, dst, up,
                            frames, mats, nmats, squash, centre)
            grid.sync()
        if not particles_on:
            continue
        chance = fire_chance[0]
        for i in range(first, fire_pos.shape[0], stride):
            move_slot(i, n, fire_pos, fire_vel, fire_age, fire_life, fire_alive, fire_death,
                      fire_params, seed, up, sdf, sdims, to_voxel, voxel_block, removed_step,
                      mats, fire_site, L, heat_step, L0, live, dims, to_grid, rest, dst,
                      voxel_vertex, fire_clear)
            fire_slot(i, n, fire_pos, fire_vel, fire_age, fire_life, fire_alive, fire_death,
                      fire_params, seed, up, fire_ids, fire_prefix, member_ptr, members, rest,
                      dst, L, heat_step, L0, fan_ptr, fan_a, fan_c, live, dims, to_grid, mats,
                      fire_site, area_weight, chance)
        grid.sync()
        # smoke after the whole fire pool; smoulder reads only its own slot after the hand-off,
        # so it shares the pass (the CPU twin's separate smolder_kernel is for typing, not order)
        chance = smoke_chance[0]
        for q in range(first, smoke_pos.shape[0], stride):
            move_slot(q, n, smoke_pos, smoke_vel, smoke_age, smoke_life, smoke_alive,
                      smoke_death, smoke_params, seed, up, sdf, sdims, to_voxel, voxel_block,
                      removed_step, mats, smoke_site, L, heat_step, L0, live, dims, to_grid,
                      rest, dst, voxel_vertex, smoke_clear)
            handoff_slot(q, n, smoke_pos, smoke_vel, smoke_age, smoke_life, smoke_alive,
                         smoke_death, smoke_params, seed, up, sdf, sdims, to_voxel, voxel_block,
                         removed_step, mats, smoke_site, L, heat_step, L0, live, dims, to_grid,
                         smoke_ids, fire_pos, fire_vel, fire_death, fire_params)
            smolder_slot(q, n, smoke_pos, smoke_vel, smoke_age, smoke_life, smoke_alive,
                         smoke_death, smoke_params, seed, up, smoke_ids, smoke_prefix,
                         member_ptr, members, rest, dst, L, heat_step, L0, fan_ptr, fan_a,
                         fan_c, live, dims, to_grid, mats, smoke_site, area_weight, chance)
        grid.sync()  # the next step's vertex pass writes L, which the spawns just read


@cuda.jit(**_JIT)
def skin_kernel(n, src, block, collapse, rigid, rest, pos, normals_in, colors_in, temp_in,
                char_in, state_in, piece, midpoint, lookup, dims, to_grid, mats, up, floor,
                use_floor, points, normals, colors, temp, char, state, nmats):
    for o in range(cuda.grid(1), src.shape[0], cuda.gridsize(1)):
        skin_vertex(o, n, src, block, collapse, rigid, rest, pos, normals_in, colors_in,
                    temp_in, char_in, state_in, piece, midpoint, lookup, dims, to_grid,
                    mats, up, floor, use_floor, points, normals, colors, temp, char, state,
                    nmats)


@cuda.jit(**_JIT)
def frame_kernel(n, pos, noise, L, heat_step, L0, delay, cooldown, ember, fan_ptr, fan_a, fan_c,
                 base_color, palette, ramp, look, up, normals, colors, emission, temp_out,
                 char_out, state_out):
    for v in range(cuda.grid(1), pos.shape[0], cuda.gridsize(1)):
        frame_vertex(v, n, pos, noise, L, heat_step, L0, delay, cooldown, ember, fan_ptr, fan_a,
                     fan_c, base_color, palette, ramp, look, up, normals, colors, emission,
                     temp_out, char_out, state_out)


@cuda.jit(**_JIT)
def gather_kernel(src, points_in, normals_in, colors_in, temp_in, char_in, state_in, points,
                  normals, colors, temp, char, state):
    # blocks off: output vertex o copies welded vertex src[o] (the CPU's np.take), on the device
    for o in range(cuda.grid(1), src.shape[0], cuda.gridsize(1)):
        v = src[o]
        for c in range(3):
            points[o, c] = points_in[v, c]
            normals[o, c] = normals_in[v, c]
            colors[o, c] = colors_in[v, c]
        temp[o] = temp_in[v]
        char[o] = char_in[v]
        state[o] = state_in[v]


@cuda.jit(**_JIT)
def face_kernel(faces, points, face_normals):
    for f in range(cuda.grid(1), faces.shape[0], cuda.gridsize(1)):
        face_normal(f, faces, points, face_normals)


@cuda.jit(**_JIT)
def output_kernel(src, group, group_ptr, group_corner, face_normals, emission_in, fallback,
                  normals, emission):
    for o in range(cuda.grid(1), src.shape[0], cuda.gridsize(1)):
        output_vertex(o, src, group, group_ptr, group_corner, face_normals, emission_in,
                      fallback, normals, emission)


@cuda.jit(**_JIT)
def look_noise_kernel(noise, rest, seed, spot_frequency, ember_frequency):
    for v in range(cuda.grid(1), rest.shape[0], cuda.gridsize(1)):
        look_noise_vertex(v, noise, rest, seed, spot_frequency, ember_frequency)


@cuda.jit(**_JIT)
def arrival_kernel(heat_step, rest, theta, src, amplitude, delta_r, psi, start_step,
                   surface_dist, use_surface):
    for v in range(cuda.grid(1), rest.shape[0], cuda.gridsize(1)):
        arrival_vertex(v, heat_step, rest, theta, src, amplitude, delta_r, psi, start_step,
                       surface_dist, use_surface)


@cuda.jit(**_JIT)
def theta_kernel(out, rest, seed, frequency):
    for v in range(cuda.grid(1), rest.shape[0], cuda.gridsize(1)):
        theta_vertex(v, out, rest, seed, frequency)
