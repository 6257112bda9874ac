"""Device memory of a CUDA bake: the Model's and the State's arrays on the GPU, and the frame
buffers whose outputs come back through pinned host memory. Host-side only; kernels see the
device arrays, never these objects.

Shapes and dtypes are those of model.Model, model.State and model.FrameOutputs; every array is
copied once (DeviceModel, DeviceState) and stays on the device for the whole bake.
"""

from __future__ import annotations

from dataclasses import fields

import numpy as np
from numba import cuda

from burnbake.base import config
from burnbake.model.build import FrameOutputs, State
from burnbake.model.particles import interior_arrays

# Model arrays the kernels read, and the block grid's
_MODEL = ("rest", "L0", "meltability", "theta", "base_color", "palette", "glow_ramp",
          "flame_ramp", "look", "noise", "fan_ptr", "fan_a", "fan_c", "beta", "rho", "phi",
          "gamma", "outward", "below")
_GRID = ("vertex_block", "member_ptr", "members", "midpoint", "neighbor_ptr", "neighbors",
         "lookup", "dims", "to_grid", "radius", "support_ptr", "support", "box", "flat_cell",
         "centroid", "spread")
# the output topology's (topology.OutputTopology), "faces" under the name out_faces
_TOPOLOGY = ("src", "block", "group", "group_ptr", "group_corner")
# every array of the State (but its pools); X / X_next pairs ping-pong on the device as on the
# host (State.swap)
STATE_ARRAYS = tuple(f.name for f in fields(State) if f.name not in ("pools", "step", "sources"))
_PAIRS = tuple((name, f"{name}_next") for name in STATE_ARRAYS if f"{name}_next" in STATE_ARRAYS)


def _up(array, stream):
    return cuda.to_device(np.ascontiguousarray(array), stream=stream)


class DeviceModel:
    """The Model's arrays on the device (attributes of the same names; the grid's and the
    output topology's too, the topology's faces as out_faces), model.weight as area_weight,
    the interior's (sdf, sdims, to_voxel, voxel_block, voxel_vertex: particles.
    interior_arrays) and the two
    pools' parameter vectors."""

    def __init__(self, model, stream):
        self.nbytes = 0
        topo = model.topology
        arrays = [(k, getattr(model, k)) for k in _MODEL]
        arrays += [(k, getattr(model.blocks, k)) for k in _GRID]
        arrays += [(k, getattr(topo, k)) for k in _TOPOLOGY]
        arrays += list(zip(("sdf", "sdims", "to_voxel", "voxel_block", "voxel_vertex"),
                           interior_arrays(model.interior), strict=True))
        arrays += [("out_faces", topo.faces), ("area_weight", model.weight),
                   ("fire_params", model.particles.fire), ("smoke_params", model.particles.smoke),
                   ("no_surface", np.zeros(1, np.float64))]
        for name, a in arrays:
            setattr(self, name, _up(a, stream))
            self.nbytes += a.nbytes


class DeviceState:
    """A State's arrays on the device, the pools (fire, smoke: device arrays in Pool.arrays()
    order) and the particles' scratch per step: fire_emitting, smoke_emitting (B,) int64 the
    blocks' emitting weights, fire_prefix, smoke_prefix (B+1,) int64 their running sums,
    fire_dead, smoke_dead (⌈N / CUDA_DEAD_CHUNK⌉,) int32 dead slots per chunk, fire_chance,
    smoke_chance (1,) float64 the birth chances (cuda_particles.particles_step)."""

    def __init__(self, state, stream):
        self.nbytes = 0
        for name in STATE_ARRAYS:
            setattr(self, name, _up(getattr(state, name), stream))
            self.nbytes += getattr(state, name).nbytes
        self.fire = [_up(a, stream) for a in state.pools.fire.arrays()]
        self.smoke = [_up(a, stream) for a in state.pools.smoke.arrays()]
        self.clear = [_up(a, stream) for a in state.pools.clears()]  # (fire's, smoke's)
        self.nbytes += sum(a.nbytes for a in state.pools.arrays() + state.pools.clears())
        nb = len(state.weight)
        for pool in ("fire", "smoke"):
            slots = getattr(state.pools, pool).count
            chunks = max(1, -(-slots // config.CUDA_DEAD_CHUNK))
            setattr(self, f"{pool}_emitting", cuda.device_array(nb, np.int64, stream=stream))
            setattr(self, f"{pool}_prefix", cuda.device_array(nb + 1, np.int64, stream=stream))
            setattr(self, f"{pool}_dead", cuda.device_array(chunks, np.int32, stream=stream))
            setattr(self, f"{pool}_chance", cuda.device_array(1, np.float64, stream=stream))

    def scratch(self) -> tuple:
        """The particles' scratch in cuda_particles.particles_step's order."""
        return (self.fire_emitting, self.smoke_emitting, self.fire_prefix, self.smoke_prefix,
                self.fire_dead, self.smoke_dead, self.fire_chance, self.smoke_chance)

    def swap(self) -> None:
        for a, b in _PAIRS:
            first, second = getattr(self, a), getattr(self, b)
            setattr(self, a, second)
            setattr(self, b, first)

    def pool_arrays(self) -> list:
        """fire's then smoke's (pos, vel, age, life, ids, alive, death_step, site):
        particles_step's arguments after n."""
        return self.fire + self.smoke

    def clears(self) -> list:
        """fire's and smoke's clearances (Pool.clear): the steps kernels' last arguments."""
        return list(self.clear)

    def to_host(self, state, names, stream) -> int:
        """Copy the named arrays (STATE_ARRAYS names, or "pools") into the host State; enqueued
        on ``stream`` (the caller synchronises). Returns the bytes copied."""
        copied = 0
        for name in names:
            if name == "pools":
                pairs = zip(self.pool_arrays() + self.clears(),
                            state.pools.arrays() + state.pools.clears())
            else:
                pairs = [(getattr(self, name), getattr(state, name))]
            for dev, host in pairs:
                dev.copy_to_host(host, stream=stream)
                copied += host.nbytes
        return copied


def _device_like(outputs: FrameOutputs) -> FrameOutputs:
    return FrameOutputs(**{f.name: cuda.device_array_like(getattr(outputs, f.name))
                           for f in fields(FrameOutputs)})


# what comes back per pool and frame: particles.particle_frame's arrays but invisible_ids
# (the host picks them from alive), (shape after the slot count, dtype)
_POOL_BACK = {
    "fire": (("positions", (3,), np.float32), ("ids", (), np.int64), ("alive", (), np.uint8),
             ("velocities", (3,), np.float32), ("scales", (3,), np.float32),
             ("orientations", (4,), np.float32), ("temperature", (), np.float32),
             ("colors", (3,), np.float32), ("emission", (3,), np.float32)),
    "smoke": (("positions", (3,), np.float32), ("ids", (), np.int64), ("alive", (), np.uint8),
              ("velocities", (3,), np.float32), ("scales", (), np.float32),
              ("opacity", (), np.float32), ("colors", (3,), np.float32)),
}


class FrameBuffers:
    """One frame's outputs on the device and the pinned host buffers they come back in.

    welded, mesh: FrameOutputs of device arrays over the welded and the output vertices.
    ``back`` pairs each device array that comes back per frame with its pinned twin, by name:
    the mesh's fields ("mesh.points", …), the blocks' orientations, removal steps, world
    midpoints and piece motions, and per pool ("fire.scales", …) its look arrays with snapshots
    of the state arrays the looks do not copy (positions, ids, alive: the next steps change
    the originals while the copies run).
    """

    def __init__(self, model):
        V, Vo, B = model.vertex_count, model.topology.vertex_count, model.block_count
        self.welded = _device_like(FrameOutputs.empty(V))
        self.mesh = _device_like(FrameOutputs.empty(Vo))
        # scratch: the output faces' normals, which the creased normals sum
        self.face_normals = cuda.device_array((len(model.topology.faces), 3), np.float64)
        self.back = {f"mesh.{f.name}": getattr(self.mesh, f.name) for f in fields(FrameOutputs)}
        if model.structure:
            self.back["orient"] = cuda.device_array((B, 4), np.float32)
            self.back["removed_step"] = cuda.device_array(B, np.int32)
            self.back["centre"] = cuda.device_array((B, 3), np.float64)
            self.back["body"] = cuda.device_array((B, 13), np.float64)
        for pool, count in (("fire", model.particles.fire_count),
                            ("smoke", model.particles.smoke_count)):
            if count == 0:
                continue
            for name, shape, dtype in _POOL_BACK[pool]:
                self.back[f"{pool}.{name}"] = cuda.device_array((count,) + shape, dtype)
        self.pinned = {k: cuda.pinned_array(d.shape, d.dtype) for k, d in self.back.items()}
        self.nbytes = sum(p.nbytes for p in self.pinned.values())

    def copy_back(self, stream) -> None:
        """Enqueue every device → pinned copy on ``stream``."""
        for key, dev in self.back.items():
            dev.copy_to_host(self.pinned[key], stream=stream)

    def take(self) -> dict:
        """Fresh host copies of the pinned buffers (after the copies are done): a writer
        thread may hold them while the next frame comes back."""
        return {key: np.array(p) for key, p in self.pinned.items()}
