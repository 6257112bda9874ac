"""A slow, obvious NumPy implementation of one step and of a frame's outputs (MODEL §2–4).

It shares no code with the kernels: it is the oracle the backends are tested against and the
baseline ``burnbake bench`` compares them with. Written for clarity: whole-array expressions
over every triangle corner, then a per-vertex mean.
"""

from __future__ import annotations

import numpy as np

from .physics import BURNING, BURNT, COLD, INERT, NEVER, READY


def reference_states(n, heat_step, L, L0, delay):
    """(V,) int32 states at step n (MODEL §3)."""
    state = np.full(len(L), BURNT, dtype=np.int32)
    state[(L > 0)] = BURNING
    state[n < heat_step.astype(np.int64) + delay] = READY
    state[L0 == 0] = INERT
    state[heat_step > n] = COLD
    return state


def reference_arrival(model, heat_step, src, start_step, surface_dist=None):
    """heat_step lowered by a source at vertex src starting at start_step (a new array)."""
    rest = model.rest.astype(np.float64)
    if surface_dist is None:
        dist2 = np.sum((rest - rest[src]) ** 2, axis=1)
    else:
        dist2 = np.asarray(surface_dist, np.float64) ** 2
    th = model.theta.astype(np.float64)
    f = np.abs(model.amplitude * (np.sin(np.pi * th / model.delta_r) + np.sin(np.pi * th))
               + model.psi * dist2)
    with np.errstate(invalid="ignore", over="ignore"):
        steps = start_step + np.ceil(np.sqrt(f) / model.delta_r)
    steps = np.where(np.isfinite(steps) & (steps < NEVER), steps, NEVER).astype(np.int64)
    steps[src] = start_step
    return np.minimum(heat_step, steps).astype(np.int32)


def reference_step(model, pos, L, heat_step, n):
    """One step n from positions ``pos`` (V, 3): returns (new positions float32, new L int32)."""
    V = len(pos)
    p = pos.astype(np.float64)
    state = reference_states(n, heat_step, L, model.L0, model.delay)
    new = p.copy()

    # --- internal deformation of BURNING vertices: every corner B of every triangle ---------
    faces = model.faces
    B = faces.reshape(-1)
    A = np.roll(faces, 1, axis=1).reshape(-1)  # the corner before B in winding order
    C = np.roll(faces, -1, axis=1).reshape(-1)  # the corner after B
    burning_corner = state[B] == BURNING
    b, a, c = B[burning_corner], A[burning_corner], C[burning_corner]
    pb, pa, pc = p[b], p[a], p[c]
    d2 = np.linalg.norm(pa - pb, axis=1)  # |BA|
    d1 = np.linalg.norm(pc - pb, axis=1)  # |BC|
    blk = model.blocks.vertex_block[b]
    beta, rho, phi = model.beta[blk], model.rho[blk], model.phi[blk]
    if model.relative:
        fuel = L[b] / model.L0[b] * model.k_scale
    else:
        fuel = L[b] * model.k_scale
    k = beta.astype(np.float64) * rho * fuel
    a_inside = heat_step[a] <= n
    c_inside = heat_step[c] <= n
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = np.where(a_inside, phi * k, k) / d2
        mu = np.where(c_inside, phi * k, k) / d1
        t2 = np.clip(lam / d2, 0.0, model.t_max)
        t1 = np.clip(mu / d1, 0.0, model.t_max)
    ok = (d1 >= model.min_edge) & (d2 >= model.min_edge)
    t1, t2 = np.where(ok, t1, 0.0), np.where(ok, t2, 0.0)
    b_new = pb + (
        (t2 * (1 - t1))[:, None] * (pa - pb) + (t1 * (1 - t2))[:, None] * (pc - pb)
    ) / (1 - t1 * t2)[:, None]
    sums = np.zeros((V, 3))
    counts = np.zeros(V)
    np.add.at(sums, b[ok], b_new[ok])
    np.add.at(counts, b[ok], 1)
    moved = counts > 0
    new[moved] = sums[moved] / counts[moved, None]
    L_new = L.copy()
    L_new[state == BURNING] -= 1

    # --- gravity melt of every heated vertex, never below the floor ------------------------
    heated = state != COLD
    up = model.up
    new[heated, up] -= model.meltability[heated] * model.gravity * model.dt
    if model.use_floor:
        new[heated, up] = np.maximum(new[heated, up], model.floor)
    return new.astype(np.float32), L_new.astype(np.int32)


def reference_frame(model, pos, L, heat_step, n):
    """(normals, colors, temperature, char, state) at step n, as the frame kernel computes them."""
    L0 = model.L0
    state = reference_states(n, heat_step, L, L0, model.delay)
    hs = heat_step.astype(np.float64)
    delay, cool, ember = model.delay, float(model.cooldown), model.ember
    temp = np.zeros(len(L))
    with np.errstate(divide="ignore", invalid="ignore"):
        r = state == READY
        temp[r] = (n - hs[r] + 1.0) / (delay + 1.0)
        bu = state == BURNING
        temp[bu] = ember + (1 - ember) * L[bu] / L0[bu]
        bt = state == BURNT
        temp[bt] = np.maximum(0.0, ember * (1 - (n - (hs[bt] + delay + L0[bt])) / cool))
        it = state == INERT
        since = n - hs[it]
        temp[it] = np.where(since < delay, (since + 1.0) / (delay + 1.0),
                            np.maximum(0.0, 1 - (since - delay) / cool))
        char = np.where(L0 > 0, 1.0 - L / np.maximum(L0, 1), 0.0)
    charred = model.base_color + char[:, None] * (model.char_color[None, :] - model.base_color)
    colors = charred + (temp ** 2)[:, None] * (model.ember_color[None, :] - charred)
    p = pos.astype(np.float64)
    f = model.faces
    fn = np.cross(p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]])
    normals = np.zeros_like(p)
    for j in range(3):
        np.add.at(normals, f[:, j], fn)
    length = np.linalg.norm(normals, axis=1)
    flat = length == 0
    normals[~flat] /= length[~flat, None]
    normals[flat] = 0.0
    normals[flat, model.up] = 1.0
    return (normals.astype(np.float32), colors.astype(np.float32), temp.astype(np.float32),
            char.astype(np.float32), state)
