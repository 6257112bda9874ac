"""CUDA launchers: grid-stride twins of backends/cpu.py's kernels over the same physics.

Every kernel here has the name and the arguments of its CPU twin and calls the same
per-element functions, recompiled for the GPU by ``jit.cuda_device`` from the one Python source
(a formula is never written twice). Each thread loops over the elements a grid apart, so any
grid size covers any input; ``CudaBackend`` (cuda_backend.py) moves the memory and picks the
launch sizes. ``steps_kernel`` runs all of a call's steps in one cooperative launch, its passes
separated by grid syncs: one launch a frame, where a launch per pass would cost ~10 µs of
host-side dispatch ten times a step. Small serial work (removal, the piece labels and support,
the emission prefix sums) runs on one thread between syncs, never on the host.
Nothing that decides a state uses an atomic: each thread writes only its own elements.
"""

from __future__ import annotations

from numba import cuda

from ..jit import cuda_device
from ..physics import blocks as _blocks
from ..physics import support as _support
from ..physics import vertex as _vertex
from .cuda_particles import emission_prefix, fire_slot, handoff_slot, move_slot, smolder_slot

# the physics, for the GPU, under the names the CPU launchers call them by
step_vertex = cuda_device(_vertex.step_vertex)
frame_vertex = cuda_device(_vertex.frame_vertex)
arrival_vertex = cuda_device(_vertex.arrival_vertex)
theta_vertex = cuda_device(_vertex.theta_vertex)
tally_block = cuda_device(_blocks.tally_block)
turn_block = cuda_device(_blocks.turn_block)
remove_blocks = cuda_device(_blocks.remove_blocks)
remove_burnt = cuda_device(_blocks.remove_burnt)
forget_removed = cuda_device(_blocks.forget_removed)
skin_vertex = cuda_device(_blocks.skin_vertex)
world_block = cuda_device(_support.world_block)
label_pieces = cuda_device(_support.label_pieces)
support_step = cuda_device(_support.support_step)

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


@cuda.jit(device=True)
def pieces_pass(n, removal, support_on, weight, lost, removed_step, member_ptr, neighbor_ptr,
                neighbors, stamp, target, queue, flags, flat_cell, live, link, piece, order,
                start, anchored, midpoint, radius, support_ptr, support, pos, frames, mats,
                squash, to_grid, box, body, crush, contacts, dist, load, up, floor, use_floor,
                dt, support_params, centroid, spread, centre):
    """Step n's serial block work after the turns, as the CPU steps_kernel runs it: removal
    (MODEL §6; with support, §5.6's), the live lookup, then support or the piece labels. One
    thread: the order of the blocks decides what is removed."""
    if removal:
        if support_on:
            remove_burnt(n, weight, removed_step, piece, neighbor_ptr, neighbors, anchored, dist)
        else:
            remove_blocks(n, weight, lost, removed_step, neighbor_ptr, neighbors, stamp, target,
                          queue, flags)
        forget_removed(n, removed_step, flat_cell, live)
    if support_on:
        support_step(n, removed_step, weight, member_ptr, neighbor_ptr, neighbors, link, piece,
                     order, start, anchored, midpoint, radius, support_ptr, support, pos, frames,
                     mats, squash, to_grid, box, body, crush, contacts, dist, queue, load, up,
                     floor, use_floor, dt, support_params, centroid, spread, centre)
    else:
        label_pieces(n, removed_step, neighbor_ptr, neighbors, link, piece, order, start)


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
                 smoke_pos, smoke_vel, smoke_age, smoke_life, smoke_ids, smoke_alive,
                 smoke_death, fire_params, smoke_params, support_on, link, piece, order, start,
                 anchored, radius, support_ptr, support, frames, nmats, squash, box, body, crush,
                 contacts, dist, load, live, flat_cell, support_params, centroid, spread,
                 centre, fire_prefix, smoke_prefix):
    # the CPU steps_kernel's arguments, then the emission prefix sums' scratch (B+1,) int64
    # each (device code allocates nothing). Launched cooperatively: every grid.sync() is a
    # barrier across the whole grid, where the CPU twin ends a prange loop.
    grid = cuda.cg.this_grid()
    first = cuda.grid(1)
    stride = cuda.gridsize(1)
    nb = weight.shape[0]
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
            grid.sync()
        if blocks_on:
            for b in range(first, nb, stride):
                turn_block(b, n, own, own_prev, neighbor_ptr, neighbors, alive, propagation,
                           removed_step, orient, max_tilt, link)
            grid.sync()
        # the serial block work and the emission prefix sums read and write disjoint arrays:
        # one phase, on threads of different warps so that they overlap
        if blocks_on and first == 0:
            pieces_pass(n, removal, support_on, weight, lost, removed_step, member_ptr,
                        neighbor_ptr, neighbors, stamp, target, queue, flags, flat_cell, live,
                        link, piece, order, start, anchored, midpoint, radius, support_ptr,
                        support, dst, frames, mats, squash, to_grid, box, body, crush, contacts,
                        dist, load, up, floor, use_floor, dt, support_params, centroid, spread,
                        centre)
        if particles_on and first == min(32, stride - 1):
            emission_prefix(burning, smolder, fire_prefix, smoke_prefix)
        if blocks_on or particles_on:
            grid.sync()
        if blocks_on:  # every block's transform, from its tilt and its piece's motion
            for b in range(first, nb, stride):
                world_block(b, orient, midpoint, body, crush, support_ptr, support, dst, up,
                            frames, mats, nmats, squash, centre)
            grid.sync()
        if not particles_on:
            continue
        for i in range(first, fire_pos.shape[0], stride):
            move_slot(i, n, fire_pos, fire_vel, fire_age, fire_life, fire_alive, fire_death,
                      fire_params, seed, up)
            fire_slot(i, n, fire_pos, fire_vel, fire_age, fire_life, fire_alive, fire_death,
                      fire_params, seed, up, fire_ids, fire_prefix, member_ptr, members, rest,
                      dst, L, heat_step, L0, fan_ptr, fan_a, fan_c, live, dims, to_grid, mats,
                      delay, rigid)
        grid.sync()
        # smoke after the whole fire pool; smoulder reads only its own slot after the hand-off,
        # so it shares the pass (the CPU twin's separate smolder_kernel is for typing, not order)
        for q in range(first, smoke_pos.shape[0], stride):
            move_slot(q, n, smoke_pos, smoke_vel, smoke_age, smoke_life, smoke_alive,
                      smoke_death, smoke_params, seed, up)
            handoff_slot(q, n, smoke_pos, smoke_vel, smoke_age, smoke_life, smoke_alive,
                         smoke_death, smoke_params, seed, smoke_ids, fire_pos, fire_vel,
                         fire_death, fire_params)
            smolder_slot(q, n, smoke_pos, smoke_vel, smoke_age, smoke_life, smoke_alive,
                         smoke_death, smoke_params, seed, up, smoke_ids, smoke_prefix,
                         member_ptr, members, rest, dst, L, heat_step, L0, fan_ptr, fan_a,
                         fan_c, live, dims, to_grid, mats, delay, cooldown, rigid)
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
def frame_kernel(n, pos, L, heat_step, L0, delay, cooldown, ember, fan_ptr, fan_a, fan_c,
                 base_color, char_color, ember_color, up, normals, colors, temp_out, char_out,
                 state_out):
    for v in range(cuda.grid(1), pos.shape[0], cuda.gridsize(1)):
        frame_vertex(v, n, pos, L, heat_step, L0, delay, cooldown, ember, fan_ptr, fan_a, fan_c,
                     base_color, char_color, ember_color, up, normals, colors, temp_out,
                     char_out, state_out)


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
