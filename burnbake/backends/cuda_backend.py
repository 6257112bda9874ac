"""The CUDA backend: the host driver of backends/cuda*.py's kernels.

``CudaBackend`` has CpuBackend's methods. The first call for a State copies it (and its Model)
to the device, where it stays for the whole bake; the host State's arrays are then a snapshot,
refreshed by ``to_host`` (a spawn check, the end of a bake, a test). Kernels run on one compute
stream in order, so a step never waits for the host. ``outputs`` enqueues a frame's output
kernels, then copies their results into pinned host buffers on a second stream while the next
steps run on the first; the host waits once a frame, in the function it returns.
"""

from __future__ import annotations

import math

import numpy as np
from numba import config as numba_config
from numba import cuda

from burnbake.base import config
from burnbake.model.build import FrameArrays, FrameOutputs
from burnbake.model.particles import pool_frame
from burnbake.physics.look import NOISE_FIELDS
from burnbake.backends import cuda as K
from burnbake.backends import cuda_particles as KP
from burnbake.backends.cuda_state import STATE_ARRAYS, DeviceModel, DeviceState, FrameBuffers

STAGES = ("vertices", "blocks", "particles")


def simulated() -> bool:
    """Whether numba.cuda is the simulator (NUMBA_ENABLE_CUDASIM=1): kernels run as Python."""
    return bool(numba_config.ENABLE_CUDASIM)


class CudaBackend:
    """Runs the physics on the current CUDA device; the state lives in device memory.

    bytes_to_device, bytes_to_host: host↔device traffic so far (the bench's per-frame figure).
    """

    name = "cuda"
    asynchronous = True  # step() and outputs() only enqueue: the host waits in collect()

    def __init__(self):
        dev = cuda.get_current_device()
        cc = ".".join(str(c) for c in dev.compute_capability)
        label = "the simulator" if simulated() else getattr(dev, "name", b"GPU")
        label = label.decode() if isinstance(label, bytes) else label
        self.summary = f"the CUDA backend on {label} (compute capability {cc})"
        self.stream = cuda.stream()
        self.copy_stream = cuda.stream()
        self.bytes_to_device = 0
        self.bytes_to_host = 0
        self._model = self._dm = self._state = self._ds = self._fb = None
        self._keep = []  # temporaries a queued kernel still reads (freed after the next wait)
        self._cooperative = {}  # tpb → (specialised steps_kernel, most co-resident blocks)
        # why the fused step kernel could not be built here (then every step is one launch
        # per pass: the same results, slower), or None
        self.fused_problem = None

    # -- memory --------------------------------------------------------------------------------

    def _bind(self, model, state):
        """The device copies of model and state, made on first sight. Moving to another State
        first brings the previous one's arrays back to its host copy."""
        if self._model is not model:
            self._dm = DeviceModel(model, self.stream)
            self._fb = FrameBuffers(model)
            self.bytes_to_device += self._dm.nbytes
            self._model = model
        if self._state is not state:
            if self._state is not None:
                self.to_host(self._state)
            self._ds = DeviceState(state, self.stream)
            self.bytes_to_device += self._ds.nbytes
            self._state = state
        return self._dm, self._ds

    def to_device(self, model, state) -> None:
        """Copy the host State into device memory (after the host changed it: a bench reset)."""
        self._state = None
        self._bind(model, state)

    def to_host(self, state, names=None) -> None:
        """Copy the device state into the host State's arrays: ``names`` from State's fields
        (and "pools"), or all. Waits for the compute stream."""
        if state is not self._state:
            return  # never bound: the host copy is the state
        names = STATE_ARRAYS + ("pools",) if names is None else names
        self.bytes_to_host += self._ds.to_host(state, names, self.stream)
        self.stream.synchronize()
        self._keep.clear()

    def saved(self, model, state):
        """The device state copied aside; returns the function that restores it (copies on
        the device, enqueued, and state.step): a bench's reset between timed launches."""
        dm, ds = self._bind(model, state)
        names = STATE_ARRAYS + ("fire", "smoke", "clear")
        aside = {}
        for name in names:
            arrays = getattr(ds, name)
            for i, a in enumerate(arrays if isinstance(arrays, list) else [arrays]):
                aside[name, i] = cuda.device_array_like(a, stream=self.stream)
                aside[name, i].copy_to_device(a, stream=self.stream)
        n = state.step

        def restore():
            for (name, i), a in aside.items():
                arrays = getattr(ds, name)
                (arrays[i] if isinstance(arrays, list) else arrays).copy_to_device(
                    a, stream=self.stream)
            state.step = n

        return restore

    def _launch(self, kernel, elements: int):
        """``kernel`` configured on the compute stream for a grid-stride loop over elements."""
        tpb = config.CUDA_THREADS_PER_BLOCK
        blocks = min(max(1, math.ceil(elements / tpb)), config.CUDA_MAX_BLOCKS)
        return kernel[blocks, tpb, self.stream]

    def _launch_cooperative(self, args, elements: int):
        """steps_kernel configured for a cooperative launch: at most as many blocks as can be
        resident at once (a grid sync needs every block running), at most what elements need."""
        tpb = config.CUDA_THREADS_PER_BLOCK
        if tpb not in self._cooperative:
            if simulated():  # the simulator runs a cooperative grid as one block
                self._cooperative[tpb] = (K.steps_kernel, 1)
            else:
                kernel = K.steps_kernel.specialize(*args)
                overload = next(iter(kernel.overloads.values()))
                self._cooperative[tpb] = (kernel, overload.max_cooperative_grid_blocks(tpb))
        kernel, most = self._cooperative[tpb]
        blocks = min(most, max(1, math.ceil(elements / tpb)), config.CUDA_MAX_BLOCKS)
        return kernel[blocks, tpb, self.stream]

    # -- CpuBackend's methods ------------------------------------------------------------------

    def theta(self, rest, seed: int, frequency: float) -> np.ndarray:
        rest_d = cuda.to_device(np.ascontiguousarray(rest, np.float32), stream=self.stream)
        out = cuda.device_array(len(rest), np.float32, stream=self.stream)
        self._launch(K.theta_kernel, len(rest))(out, rest_d, np.int64(seed), float(frequency))
        host = out.copy_to_host(stream=self.stream)
        self.stream.synchronize()
        self.bytes_to_device += rest_d.nbytes
        self.bytes_to_host += host.nbytes
        return host

    def look_noise(self, rest, seed: int, spot_frequency: float, ember_frequency: float
                   ) -> np.ndarray:
        """(V, NOISE_FIELDS) float32: the look's noise fields per vertex (physics.look)."""
        rest_d = cuda.to_device(np.ascontiguousarray(rest, np.float32), stream=self.stream)
        out = cuda.device_array((len(rest), NOISE_FIELDS), np.float32, stream=self.stream)
        self._launch(K.look_noise_kernel, len(rest))(out, rest_d, np.int64(seed),
                                                     float(spot_frequency), float(ember_frequency))
        host = out.copy_to_host(stream=self.stream)
        self.stream.synchronize()
        self.bytes_to_device += rest_d.nbytes
        self.bytes_to_host += host.nbytes
        return host

    def arrival(self, model, state, vertex: int, start_step: int, surface_dist=None) -> None:
        """Fold a heat source at rest vertex ``vertex`` from ``start_step`` into heat_step."""
        dm, ds = self._bind(model, state)
        use_surface = surface_dist is not None
        dist = dm.no_surface
        if use_surface:
            dist = cuda.to_device(np.ascontiguousarray(surface_dist, np.float64),
                                  stream=self.stream)
            self.bytes_to_device += dist.nbytes
            self._keep.append(dist)
        self._launch(K.arrival_kernel, model.vertex_count)(
            ds.heat_step, dm.rest, dm.theta, int(vertex), model.amplitude, model.delta_r,
            model.psi, int(start_step), dist, use_surface)

    def step(self, model, state, count: int = 1) -> None:
        """Advance the state by ``count`` steps: enqueued, not waited for. ``count`` 0 takes
        no step but compiles the step kernel for these arrays (warm())."""
        if count < 0:
            return
        dm, ds = self._bind(model, state)
        if config.CUDA_FUSED_STEPS and self.fused_problem is None:
            args = (count, state.step, ds.pos, ds.pos_next, *self._step_args(model, dm, ds))
            elements = max(model.vertex_count, model.block_count, model.particles.fire_count,
                           model.particles.smoke_count)
            try:  # a launch fails before it starts, or not at all (its errors are the host's)
                self._launch_cooperative(args, elements)(*args)
            except Exception as e:  # no cooperative launch here (compile, link, driver)
                self.fused_problem = f"{type(e).__name__}: {e}".replace("\n", " ")
                return self.step(model, state, count)
        else:
            for s in range(count):
                self._step_staged(model, dm, ds, state.step + s + 1, s % 2 == 1)
        if count % 2:
            ds.swap()
        state.step += count

    def warm(self, model, state) -> None:
        """Compile (or load from numba's disk cache) the step kernel without taking a step."""
        self.step(model, state, 0)

    def _step_args(self, model, dm, ds) -> tuple:
        """steps_kernel's arguments after count, n0, pos_a, pos_b (CpuBackend._launch's order,
        the particles' scratch, then their clearances, last)."""
        return (ds.L, ds.heat_step, dm.L0, dm.meltability, dm.vertex_block, dm.beta, dm.rho,
                dm.phi, dm.fan_ptr, dm.fan_a, dm.fan_c, model.delay, model.relative,
                model.k_scale, model.t_max, model.min_edge, model.gravity, model.dt, model.up,
                model.floor, model.use_floor, ds.drop, ds.drop_next, dm.outward, dm.below,
                model.melt, model.structure, dm.member_ptr, dm.members, dm.rest, model.cooldown,
                dm.midpoint, ds.orient, ds.removed_step, dm.neighbor_ptr, dm.neighbors,
                dm.gamma, model.rotation_mode, model.seed, ds.weight, ds.burning, ds.smolder,
                ds.lost, ds.alive, ds.own, ds.own_next, model.propagation, model.removal,
                model.max_tilt, ds.stamp, ds.target, ds.queue, ds.flags, model.particles_on,
                ds.mats, dm.lookup, dm.dims, dm.to_grid, model.rigid, *ds.pool_arrays(),
                dm.fire_params, dm.smoke_params, dm.area_weight, dm.sdf, dm.sdims, dm.to_voxel,
                dm.voxel_block, dm.voxel_vertex, model.support, ds.link, ds.piece, ds.order, ds.start,
                ds.anchored, dm.radius, dm.support_ptr, dm.support, ds.frames, ds.nmats,
                ds.squash, dm.box, ds.body, ds.crush, ds.contacts, ds.dist, ds.load, ds.live,
                dm.flat_cell, model.support_params, dm.centroid, dm.spread, ds.centre,
                *ds.scratch(), *ds.clears())

    def _step_staged(self, model, dm, ds, n: int, odd: bool) -> None:
        """Step n as one launch per pass (the fused kernel's passes, in its order)."""
        pairs = [(ds.pos, ds.pos_next), (ds.own, ds.own_next), (ds.drop, ds.drop_next)]
        (src, dst), (own_prev, own), (drop_in, drop_out) = [
            (b, a) if odd else (a, b) for a, b in pairs]
        self._passes(model, dm, ds, n, src, dst, own_prev, own, drop_in, drop_out, STAGES)

    def _passes(self, model, dm, ds, n, src, dst, own_prev, own, drop_in, drop_out,
                stages) -> None:
        """The passes of step n in ``stages`` (of STAGES), positions src → dst, the melt's
        drops drop_in → drop_out and the blocks' own rotations own_prev → own."""
        nb = model.block_count
        if "vertices" in stages:
            self._launch(K.vertex_kernel, model.vertex_count)(
                n, src, dst, ds.L, ds.heat_step, dm.L0, dm.meltability, dm.vertex_block,
                dm.beta, dm.rho, dm.phi, dm.fan_ptr, dm.fan_a, dm.fan_c, model.delay,
                model.relative, model.k_scale, model.t_max, model.min_edge, model.up,
                model.floor, model.use_floor, drop_in, drop_out, dm.rest, dm.outward, dm.below,
                model.melt)
        if "blocks" in stages and (model.structure or model.particles_on):
            self._launch(K.tally_kernel, nb)(
                n, dm.member_ptr, dm.members, dm.rest, ds.L, ds.heat_step, dm.L0, model.delay,
                model.cooldown, dm.midpoint, ds.orient, ds.removed_step, dm.neighbor_ptr,
                dm.neighbors, dm.gamma, dm.rho, model.rotation_mode, model.seed, model.up,
                ds.weight, ds.burning, ds.smolder, ds.lost, ds.alive, own)
        if "blocks" in stages and model.structure:
            self._launch(K.turn_kernel, nb)(n, own, own_prev, dm.neighbor_ptr, dm.neighbors,
                                            ds.alive, model.propagation, ds.removed_step,
                                            ds.orient, model.max_tilt, ds.link)
            self._launch(K.pieces_kernel, 1)(
                n, model.removal, model.support, ds.weight, ds.lost, ds.removed_step,
                dm.member_ptr, dm.neighbor_ptr, dm.neighbors, ds.stamp, ds.target, ds.queue,
                ds.flags, dm.flat_cell, ds.live, ds.link, ds.piece, ds.order, ds.start,
                ds.anchored, dm.midpoint, dm.radius, dm.support_ptr, dm.support, dst, ds.frames,
                ds.mats, ds.squash, dm.to_grid, dm.box, ds.body, ds.crush, ds.contacts, ds.dist,
                ds.load, model.up, model.floor, model.use_floor, model.dt, model.support_params,
                dm.centroid, dm.spread, ds.centre)
            self._world(model, dm, ds, dst)
        if "particles" in stages and model.particles_on:
            KP.particles_step(
                self._launch, n, *ds.pool_arrays(), dm.fire_params, dm.smoke_params,
                dm.member_ptr, dm.members, dm.rest, dst, ds.L, ds.heat_step, dm.L0, dm.fan_ptr,
                dm.fan_a, dm.fan_c, ds.live, dm.dims, dm.to_grid, ds.mats, model.delay,
                model.cooldown, model.seed, model.up, dm.area_weight, dm.sdf, dm.sdims,
                dm.to_voxel, dm.voxel_block, dm.voxel_vertex, ds.removed_step, *ds.scratch(),
                *ds.clears())

    def _world(self, model, dm, ds, pos) -> None:
        """Enqueue world_kernel: every block's transforms from the positions ``pos``."""
        self._launch(K.world_kernel, model.block_count)(
            ds.orient, dm.midpoint, ds.body, ds.crush, dm.support_ptr, dm.support, pos, model.up,
            ds.frames, ds.mats, ds.nmats, ds.squash, ds.centre)

    # one step's stages on their own, as CpuBackend's (burnbake bench times each): step
    # n = state.step + 1 is left half taken (the new positions in the device's pos_next, no
    # swap, state.step unchanged); call them in this order. Enqueued, not waited for.

    def vertex_stage(self, model, state) -> None:
        """Step n's vertex pass (heat, burn, internal deformation)."""
        self._stage(model, state, "vertices")

    def blocks_stage(self, model, state) -> None:
        """Step n's blocks after its vertex pass: the tally, the turns, the removal test."""
        self._stage(model, state, "blocks")

    def particles_stage(self, model, state) -> None:
        """Step n's fire and smoke after its blocks: the block transforms, both pools."""
        self._stage(model, state, "particles")

    def _stage(self, model, state, stage: str) -> None:
        dm, ds = self._bind(model, state)
        self._passes(model, dm, ds, state.step + 1, ds.pos, ds.pos_next, ds.own, ds.own_next,
                     ds.drop, ds.drop_next, (stage,))

    def frame(self, model, state, out) -> None:
        """Fill a host FrameOutputs with the state's points, smooth normals, albedo, emission,
        temperature, char and states per welded vertex (rest frame); waits for the copies."""
        dm, ds = self._bind(model, state)
        w = self._fb.welded
        self._enqueue_frame(model, state, dm, ds, w)
        ds.pos.copy_to_host(out.points, stream=self.stream)
        for f in _LOOKS:
            getattr(w, f).copy_to_host(getattr(out, f), stream=self.stream)
        self.stream.synchronize()
        self.bytes_to_host += sum(getattr(out, f).nbytes for f in ("points",) + _LOOKS)

    def _enqueue_frame(self, model, state, dm, ds, w) -> None:
        self._launch(K.frame_kernel, model.vertex_count)(
            state.step, ds.pos, dm.noise, ds.L, ds.heat_step, dm.L0, model.delay,
            float(model.cooldown), model.ember, dm.fan_ptr, dm.fan_a, dm.fan_c, dm.base_color,
            dm.palette, dm.glow_ramp, dm.look, model.up, w.normals, w.colors, w.emission,
            w.temperature, w.char, w.state)

    def output(self, model, welded, out) -> None:
        """The output vertices' creased normals (from out.points, final) and emission (from
        welded's), host arrays in and out as CpuBackend's; out.normals holds the smooth ones on
        entry. (outputs() runs this pass on the device without the round trip.)"""
        o, w = self._fb.mesh, self._fb.welded
        w.emission.copy_to_device(welded.emission, stream=self.stream)
        o.points.copy_to_device(out.points, stream=self.stream)
        o.normals.copy_to_device(out.normals, stream=self.stream)
        self._enqueue_output(model, self._dm, w, o)
        o.normals.copy_to_host(out.normals, stream=self.stream)
        o.emission.copy_to_host(out.emission, stream=self.stream)
        self.stream.synchronize()

    def _enqueue_output(self, model, dm, w, o) -> None:
        faces = self._fb.face_normals
        self._launch(K.face_kernel, len(model.topology.faces))(dm.out_faces, o.points, faces)
        self._launch(K.output_kernel, model.topology.vertex_count)(
            dm.src, dm.group, dm.group_ptr, dm.group_corner, faces, w.emission, o.normals,
            o.normals, o.emission)

    def block_matrices(self, model, state) -> None:
        """The device state's mats, nmats, frames, squash and centre (physics.support.
        world_block) from the blocks' tilts, their pieces' motion and compaction."""
        dm, ds = self._bind(model, state)
        self._world(model, dm, ds, ds.pos)

    def skin(self, model, state, welded, out) -> None:
        """Output vertices in world space (MODEL §5.5) from the host ``welded`` outputs into the
        host ``out``; needs block_matrices() first. (outputs() skins on the device without the
        round trip.)"""
        dm, ds = self._bind(model, state)
        w = self._fb.welded
        for f in _SKINNED:
            getattr(w, f).copy_to_device(getattr(welded, f), stream=self.stream)
        self._enqueue_skin(model, state, dm, ds, w, self._fb.mesh)
        for f in ("points",) + _SKINNED:
            getattr(self._fb.mesh, f).copy_to_host(getattr(out, f), stream=self.stream)
        self.stream.synchronize()

    def _enqueue_skin(self, model, state, dm, ds, w, o) -> None:
        self._launch(K.skin_kernel, model.topology.vertex_count)(
            state.step, dm.src, dm.block, model.topology.mode == "constant", model.rigid, dm.rest,
            ds.pos, w.normals, w.colors, w.temperature, w.char, w.state, ds.piece, dm.midpoint,
            dm.lookup, dm.dims, dm.to_grid, ds.mats, model.up, model.floor, model.use_floor,
            o.points, o.normals, o.colors, o.temperature, o.char, o.state, ds.nmats)

    # -- the frame pipeline --------------------------------------------------------------------

    def outputs(self, model, state):
        """Enqueue this step's frame outputs and their copies to pinned host memory; returns a
        function that waits for the copies and returns them (model.FrameArrays). Steps
        launched before it is called run while the copies do."""
        dm, ds = self._bind(model, state)
        fb, s = self._fb, self.stream
        w, o = fb.welded, fb.mesh
        self._enqueue_frame(model, state, dm, ds, w)
        if model.structure:
            self._world(model, dm, ds, ds.pos)
            self._enqueue_skin(model, state, dm, ds, w, o)
            for name in ("orient", "removed_step", "centre", "body"):
                fb.back[name].copy_to_device(getattr(ds, name), stream=s)
        else:  # the output vertices copy their welded ones
            self._launch(K.gather_kernel, model.topology.vertex_count)(
                dm.src, ds.pos, w.normals, w.colors, w.temperature, w.char, w.state, o.points,
                o.normals, o.colors, o.temperature, o.char, o.state)
        self._enqueue_output(model, dm, w, o)
        for name, pool, params in (("fire", ds.fire, dm.fire_params),
                                   ("smoke", ds.smoke, dm.smoke_params)):
            if f"{name}.ids" not in fb.back:
                continue
            pos, vel, age, life, ids, alive = pool[:6]
            b = {k.split(".", 1)[1]: d for k, d in fb.back.items() if k.startswith(name + ".")}
            if name == "fire":
                self._launch(KP.fire_frame_kernel, len(ids))(
                    vel, age, life, alive, params, dm.flame_ramp, model.up, b["velocities"],
                    b["scales"], b["orientations"], b["temperature"], b["colors"],
                    b["emission"])
            else:
                self._launch(KP.smoke_frame_kernel, len(ids))(
                    vel, age, life, alive, params, b["velocities"], b["scales"], b["opacity"],
                    b["colors"])
            b["positions"].copy_to_device(pos, stream=s)
            b["ids"].copy_to_device(ids, stream=s)
            b["alive"].copy_to_device(alive, stream=s)
        # the copies wait for the output kernels, not for the steps enqueued after them
        ready = cuda.event()
        ready.record(s)
        ready.wait(self.copy_stream)
        fb.copy_back(self.copy_stream)
        done = cuda.event()
        done.record(self.copy_stream)
        self.bytes_to_host += fb.nbytes
        step = state.step

        def collect() -> FrameArrays:
            done.synchronize()
            got = fb.take()
            mesh = FrameOutputs(**{k.split(".", 1)[1]: a for k, a in got.items()
                                   if k.startswith("mesh.")})
            fire, smoke = (
                pool_frame(got.pop(f"{p}.positions"), got.pop(f"{p}.ids"),
                           got.pop(f"{p}.alive"),
                           {k.split(".", 1)[1]: a for k, a in got.items()
                            if k.startswith(p + ".")})
                if f"{p}.ids" in got else None
                for p in ("fire", "smoke"))
            body = got.get("body")
            return FrameArrays(mesh=mesh, orient=got.get("orient"),
                               removed_step=got.get("removed_step"), centre=got.get("centre"),
                               piece_turn=None if body is None else body[:, 0:4].copy(),
                               fire=fire, smoke=smoke, step=step)

        return collect


# a welded vertex's frame outputs the skinning carries over, and those with the emission
_SKINNED = ("normals", "colors", "temperature", "char", "state")
_LOOKS = _SKINNED + ("emission",)
