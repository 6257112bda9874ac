"""What every bench case shares: the geodesic sphere, best-of timing, saved states."""

from __future__ import annotations

import time

import numpy as np


def geodesic_sphere(frequency: int):
    """A unit geodesic sphere: each icosahedron face cut into frequency² triangles, projected.

    Returns (vertices (V, 3) float64, faces (F, 3) int32), V = 10 frequency² + 2.
    """
    import trimesh

    from burnbake.inputs.mesh import weld

    ico = trimesh.creation.icosahedron()
    n = int(frequency)
    ii, jj = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
    keep = ii + jj <= n
    i, j = ii[keep], jj[keep]
    index = -np.ones((n + 1, n + 1), np.int64)
    index[i, j] = np.arange(len(i))
    # two triangles per lattice cell where they fit, counter-clockwise like the parent face
    a0, b0 = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    up = a0 + b0 <= n - 1
    dn = a0 + b0 <= n - 2
    tri_up = np.stack([index[a0[up], b0[up]], index[a0[up] + 1, b0[up]], index[a0[up], b0[up] + 1]], 1)
    tri_dn = np.stack([index[a0[dn] + 1, b0[dn]], index[a0[dn] + 1, b0[dn] + 1],
                       index[a0[dn], b0[dn] + 1]], 1)
    local = np.concatenate([tri_up, tri_dn])
    verts, faces = [], []
    for k, (a, b, c) in enumerate(ico.faces):
        pa, pb, pc = ico.vertices[a], ico.vertices[b], ico.vertices[c]
        p = pa + (i[:, None] / n) * (pb - pa) + (j[:, None] / n) * (pc - pa)
        verts.append(p / np.linalg.norm(p, axis=1, keepdims=True))
        faces.append(local + k * len(i))
    v, f = weld(np.concatenate(verts), np.concatenate(faces).astype(np.int32), 1e-9)
    return v, f


def best_seconds(fn, repeats: int, min_seconds: float = 0.2) -> float:
    """Best-of-`repeats` seconds per call, each timing at least `min_seconds` of calls."""
    fn()  # warm (compile, caches)
    best = float("inf")
    for _ in range(repeats):
        calls, t0 = 0, time.perf_counter()
        while True:
            fn()
            calls += 1
            elapsed = time.perf_counter() - t0
            if elapsed >= min_seconds:
                break
        best = min(best, elapsed / calls)
    return best


def kernel_seconds(fn, before, repeats: int, min_seconds: float = 0.2) -> float:
    """Best-of-`repeats` seconds per call of ``fn`` alone: ``before()`` (the state it starts
    from) runs before every call and is not timed, so nothing is measured by subtraction."""
    before()
    fn()  # warm (compile, caches)
    best = float("inf")
    for _ in range(repeats):
        calls, spent = 0, 0.0
        while spent < min_seconds:
            before()
            t0 = time.perf_counter()
            fn()
            spent += time.perf_counter() - t0
            calls += 1
        best = min(best, spent / calls)
    return best


def put_mid_bake(model, state) -> None:
    """Put the state where a default bake is half way: half the vertices heated, each with the
    fuel it would have left (L falls by one per step from ignition)."""
    n = int(np.median(state.heat_step))
    burnt_steps = np.clip(n - (state.heat_step.astype(np.int64) + model.delay), 0, None)
    state.L[:] = np.clip(model.L0 - burnt_steps, 0, None).astype(np.int32)
    state.step = n


def state_arrays(state) -> dict:
    """Copies of every array a State holds (what a timed step changes and a restore puts back)."""
    return {k: v.copy() for k, v in vars(state).items() if isinstance(v, np.ndarray)}
