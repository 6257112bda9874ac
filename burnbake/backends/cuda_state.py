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

from ..model import FrameOutputs, State

# Model arrays the kernels read, and the block grid's
_MODEL = ("rest", "L0", "meltability", "theta", "base_color", "char_color", "ember_color",
          "fan_ptr", "fan_a", "fan_c", "beta", "rho", "phi", "gamma", "outward", "below")
_GRID = ("vertex_block", "member_ptr", "members", "midpoint", "neighbor_ptr", "neighbors",
         "lookup", "dims", "to_grid", "radius", "support_ptr", "support", "box", "flat_cell",
         "centroid", "spread")
# every array of the State (but its pools); X / X_next pairs ping-pong on the device as on the
# host (State.swap)
STATE_ARRAYS = tuple(f.name for f in fields(State) if f.name not in ("pools", "step", "sources"))
_PAIRS = tuple((name, f"{name}_next") for name in STATE_ARRAYS if f"{name}_next" in STATE_ARRAYS)
_POOL = ("pos", "vel", "age", "life", "ids", "alive", "death_step")  # particles.Pool.arrays()


def _up(array, stream):
    return cuda.to_device(np.ascontiguousarray(array), stream=stream)


class DeviceModel:
    """The Model's arrays on the device (attributes of the same names; the grid's and the
    output topology's src, block too), and the two pools' parameter vectors."""

    def __init__(self, model, stream):
        self.nbytes = 0
        arrays = [(k, getattr(model, k)) for k in _MODEL]
        arrays += [(k, getattr(model.blocks, k)) for k in _GRID]
        arrays += [("src", model.topology.src), ("block", model.topology.block),
                   ("fire_params", model.particles.fire), ("smoke_params", model.particles.smoke),
                   ("no_surface", np.zeros(1, np.float64))]
        for name, a in arrays:
            setattr(self, name, _up(a, stream))
            self.nbytes += a.nbytes


class DeviceState:
    """A State's arrays on the device, the emission prefix sums' scratch (fire_prefix,
    smoke_prefix (B+1,) int64) and the pools (fire, smoke: device arrays in Pool.arrays()
    order)."""

    def __init__(self, state, stream):
        self.nbytes = 0
        for name in STATE_ARRAYS:
            setattr(self, name, _up(getattr(state, name), stream))
            self.nbytes += getattr(state, name).nbytes
        self.fire = [_up(a, stream) for a in state.pools.fire.arrays()]
        self.smoke = [_up(a, stream) for a in state.pools.smoke.arrays()]
        self.nbytes += sum(a.nbytes for a in state.pools.arrays())
        nb1 = len(state.weight) + 1
        self.fire_prefix = cuda.device_array(nb1, np.int64, stream=stream)
        self.smoke_prefix = cuda.device_array(nb1, np.int64, stream=stream)

    def swap(self) -> None:
        for a, b in _PAIRS:
            first, second = getattr(self, a), getattr(self, b)
            setattr(self, a, second)
            setattr(self, b, first)

    def pool_arrays(self) -> list:
        """fire's then smoke's (pos, vel, age, life, ids, alive, death_step): particles_step's
        arguments after n."""
        return self.fire + self.smoke

    def to_host(self, state, names, stream) -> int:
        """Copy the named arrays (STATE_ARRAYS names, or "pools") into the host State; enqueued
        on ``stream`` (the caller synchronises). Returns the bytes copied."""
        copied = 0
        for name in names:
            if name == "pools":
                pairs = zip(self.pool_arrays(), state.pools.arrays())
            else:
                pairs = [(getattr(self, name), getattr(state, name))]
            for dev, host in pairs:
                dev.copy_to_host(host, stream=stream)
                copied += host.nbytes
        return copied


def _device_like(outputs: FrameOutputs) -> FrameOutputs:
    return FrameOutputs(**{f.name: cuda.device_array_like(getattr(outputs, f.name))
                           for f in fields(FrameOutputs)})


class FrameBuffers:
    """One frame's outputs on the device and the pinned host buffers they come back in.

    welded, mesh: FrameOutputs of device arrays over the welded and the output vertices (the
    same object with blocks off). ``back`` pairs each device array that comes back per frame
    with its pinned twin, by name: the mesh's fields ("mesh.points", …), the blocks'
    orientations, removal steps, world midpoints and piece motions, and per pool its look arrays with snapshots of the state
    arrays the looks do not copy (positions, ids, alive: the next steps change the originals
    while the copies run).
    """

    def __init__(self, model):
        V, Vo, B = model.vertex_count, model.topology.vertex_count, model.block_count
        self.welded = _device_like(FrameOutputs.empty(V))
        self.mesh = _device_like(FrameOutputs.empty(Vo)) if model.structure else self.welded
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
            for name, shape, dtype in (("positions", (count, 3), np.float32),
                                       ("ids", count, np.int64), ("alive", count, np.uint8),
                                       ("velocities", (count, 3), np.float32),
                                       ("scales", count, np.float32),
                                       ("values", count, np.float32),
                                       ("colors", (count, 3), np.float32)):
                self.back[f"{pool}.{name}"] = cuda.device_array(shape, dtype)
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
