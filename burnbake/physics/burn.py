"""The vertex state machine, temperature and char (paper Fig. 3, MODEL §3).

A vertex's state is a function of the step, its heating step and its flammability L, so every
backend derives it the same way and nothing but L and the heating step has to be stored.
"""

from burnbake.physics.jit import device
from burnbake.physics import BURNING, BURNT, COLD, INERT, READY


@device
def vertex_state(n, heat_step, delay, L, L0):
    """The state at step n: COLD outside the boundary, INERT if it never had fuel, READY during
    the ignition delay, BURNING while L > 0, then BURNT."""
    if heat_step > n:
        return COLD
    if L0 == 0:
        return INERT
    if n < heat_step + delay:
        return READY
    if L > 0:
        return BURNING
    return BURNT


@device
def temperature(state, n, heat_step, delay, L, L0, cooldown, ember):
    """Temperature ∈ [0, 1]: rises through READY, 1 at ignition, falls with L to `ember`, then
    cools to 0 over `cooldown` steps after BURNT. INERT material heats up the same way and cools
    once the front has passed (no fuel to keep it hot)."""
    if state == COLD:
        return 0.0
    if state == READY:
        return (n - heat_step + 1.0) / (delay + 1.0)
    if state == BURNING:
        return ember + (1.0 - ember) * L / L0
    if state == BURNT:
        since = n - (heat_step + delay + L0)  # L fell by one per step from ignition
        return max(0.0, ember * (1.0 - since / cooldown))
    # INERT
    since = n - heat_step
    if since < delay:
        return (since + 1.0) / (delay + 1.0)
    return max(0.0, 1.0 - (since - delay) / cooldown)


@device
def char_level(L, L0):
    """char = 1 − L / L₀ for flammable vertices, 0 for INERT ones."""
    if L0 == 0:
        return 0.0
    return 1.0 - L / L0
