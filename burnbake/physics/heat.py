"""The heat boundary (paper §3.1, MODEL §2).

For a source s started at step n_s the radius after step n is R = Δr (n − n_s). A vertex v is
inside when f_s(v) = |A (sin(π Θ_v / Δr) + sin(π Θ_v)) + ψ d(v, p_s)²| ≤ R². Since R only grows,
each source's boundary is reduced once to an arrival step per vertex instead of a test per step.
"""

import math

from burnbake.physics.jit import device
from burnbake.physics import NEVER
from burnbake.physics.noise import value_noise
from burnbake.physics.rng import STREAM_THETA, uniform


@device
def theta(seed, v, x, y, z, frequency):
    """Θ_v ∈ [0, 1): white noise per vertex, or coherent noise at `frequency` (lattice / length)."""
    if frequency > 0.0:
        return value_noise(seed, x * frequency, y * frequency, z * frequency)
    return uniform(seed, STREAM_THETA, v, 0)


@device
def boundary_value(theta_v, amplitude, delta_r, psi, dist2):
    """f_s(v), the paper's left-hand side: irregular term plus ψ d²."""
    irregular = amplitude * (math.sin(math.pi * theta_v / delta_r) + math.sin(math.pi * theta_v))
    return abs(irregular + psi * dist2)


@device
def arrival_step(f, delta_r, start_step):
    """First step n with (Δr (n − n_s))² ≥ f, or NEVER if that lies past int32."""
    if not (f < 1e300):  # an unreachable vertex (infinite surface distance)
        return NEVER
    n = start_step + math.ceil(math.sqrt(f) / delta_r)
    if n >= NEVER:
        return NEVER
    return int(n)
