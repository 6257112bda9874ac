"""Each vertex's fan in ring order, so the vertex pass reads each ring vertex once.

Around an interior vertex of a consistently wound surface, triangle i's corner after B (C) is
triangle i+1's corner before it (A). Ordered that way, physics.vertex.step_vertex carries a ring
vertex's position, edge and cevian fraction from one triangle to the next instead of loading
and computing them twice (it checks fan_c[i] == fan_a[i + 1] and starts afresh where the ring
breaks: a boundary, a non-manifold vertex, a flipped triangle), so any order stays correct.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def ring_order(fan_ptr, fan_a, fan_c):
    """(fan_a, fan_c) reordered within each vertex's CSR range: chains of triangles with
    fan_c[i] == fan_a[i + 1], each chain starting where nothing leads into it (an open fan's
    first triangle) or, for a closed ring, at its triangle that came first."""
    out_a = np.empty_like(fan_a)
    out_c = np.empty_like(fan_c)
    for v in range(fan_ptr.shape[0] - 1):
        s = fan_ptr[v]
        m = fan_ptr[v + 1] - s
        used = np.zeros(m, np.bool_)
        k = s
        while k < s + m:
            start = -1
            for i in range(m):  # an unused triangle that no unused triangle leads into
                if used[i]:
                    continue
                led = False
                for j in range(m):
                    if j != i and not used[j] and fan_c[s + j] == fan_a[s + i]:
                        led = True
                        break
                if not led:
                    start = i
                    break
            if start < 0:  # only closed rings left: start one at its first triangle
                for i in range(m):
                    if not used[i]:
                        start = i
                        break
            i = start
            while i >= 0:
                used[i] = True
                out_a[k] = fan_a[s + i]
                out_c[k] = fan_c[s + i]
                k += 1
                follow = -1
                for j in range(m):
                    if not used[j] and fan_a[s + j] == fan_c[s + i]:
                        follow = j
                        break
                i = follow
    return out_a, out_c
