"""The surface's look per vertex: albedo (displayColor) and glow (burn:emission), kept apart.

Albedo is what the surface reflects: the base colour browns through `scorch` to `char` as the
fuel goes (patchily: coherent noise bends each spot's progress), then greys to `ash` long after
burning out; INERT material never chars but takes the scorch colour as an oxide tint while it
cools. Emission is light the surface gives off, linear and HDR, exactly 0 when COLD: a
blackbody-like ramp of temperature (a table built from the preset, burnbake.glow), brightest in
a thin band where the surface has just caught, then glowing embers in the char behind it whose
pattern is value noise moving through space and time, fading as the char cools.

The constants below index the (LOOK_COUNT,) float64 `look` array the model builds from the
preset (times in steps, frequencies per rest unit).
"""

import math

from ..jit import device
from . import BURNING, BURNT, COLD, INERT, READY
from .noise import value_noise

# look layout
ASH_STEPS = 0  # steps after burning out to full ash (0: no ash)
SPOTS = 1  # 0..1: how patchily the char spreads
SPOT_FREQUENCY = 2  # noise cells per unit of the char spots
FRONT_GAIN = 3  # extra glow of a surface that has just caught, × the ramp
FRONT_STEPS = 4  # steps the front band fades over (e-folding)
EMBER_COVERAGE = 5  # 0..1: share of the char that glows as embers
EMBER_FREQUENCY = 6  # noise cells per unit of the ember pattern
EMBER_DRIFT = 7  # noise cells per step the ember pattern moves by (its flicker)
EMBER_FLOOR = 8  # glow of the char between embers, × the ramp
LOOK_COUNT = 9

# palette rows (3 linear RGB colours): the albedo's stages after the base colour
SCORCH = 0
CHAR = 1
ASH = 2

# Seed offsets of the two noise fields (independent lattices, and not the heat boundary's Θ)
SPOT_SEED = 7919
EMBER_SEED = 104729
# Half-width of the ember mask's soft edge in noise value
EMBER_SOFT = 0.05
# The ember pattern's cut for a coverage c is EMBER_CUT − EMBER_CUT_SLOPE·c: the pattern's
# quantile 1 − c to within a few percent (measured over 4000 points)
EMBER_CUT = 0.86
EMBER_CUT_SLOPE = 0.52


@device
def glow_color(ramp, t):
    """Linear RGB emission at temperature t ∈ [0, 1]: ramp (R, 3) float32 sampled at
    t = i / (R − 1), linearly interpolated (ramp[0] is 0: no glow at zero temperature)."""
    last = ramp.shape[0] - 1
    x = min(max(t, 0.0), 1.0) * last
    i = min(int(x), last - 1)
    f = x - i
    return (ramp[i, 0] + f * (ramp[i + 1, 0] - ramp[i, 0]),
            ramp[i, 1] + f * (ramp[i + 1, 1] - ramp[i, 1]),
            ramp[i, 2] + f * (ramp[i + 1, 2] - ramp[i, 2]))


@device
def smoothstep(a, b, x):
    """0 below a, 1 above b, the cubic Hermite step between."""
    if b <= a:
        return 1.0 if x >= b else 0.0
    s = min(max((x - a) / (b - a), 0.0), 1.0)
    return s * s * (3.0 - 2.0 * s)


@device
def ember_level(seed, x, y, z, n, look):
    """How strongly the char at rest point (x, y, z) glows at step n, in [floor, 1]: ridges of
    value noise (1 − |2·noise − 1|, high along the noise's mid-level: veins, like the cracks of
    burning char) at EMBER_FREQUENCY drifting EMBER_DRIFT cells a step, a second, finer field
    moving across the first so the pattern churns rather than scrolls, thresholded to the
    EMBER_COVERAGE share."""
    f = look[EMBER_FREQUENCY]
    tau = n * look[EMBER_DRIFT]
    a = value_noise(seed + EMBER_SEED, x * f, y * f + tau, z * f)
    b = value_noise(seed + EMBER_SEED + 1, 2.0 * x * f - tau, 2.0 * y * f, 2.0 * z * f + tau)
    m = 0.7 * (1.0 - abs(2.0 * a - 1.0)) + 0.3 * b
    cut = EMBER_CUT - EMBER_CUT_SLOPE * look[EMBER_COVERAGE]
    floor = look[EMBER_FLOOR]
    return floor + (1.0 - floor) * smoothstep(cut - EMBER_SOFT, cut + EMBER_SOFT, m)


@device
def char_progress(seed, x, y, z, ch, look):
    """The albedo's char progress at rest point (x, y, z) for char level ch: ch^k with
    k = 2^(SPOTS·(2·noise − 1)), so spots run ahead or lag behind while 0 stays 0 and a burnt
    out vertex (ch = 1) is fully charred."""
    if ch <= 0.0 or ch >= 1.0:
        return min(max(ch, 0.0), 1.0)
    f = look[SPOT_FREQUENCY]
    u = value_noise(seed + SPOT_SEED, x * f, y * f, z * f)
    return math.pow(ch, math.pow(2.0, look[SPOTS] * (4.0 * u - 2.0)))


@device
def surface_albedo(state, n, hs, delay, l0, cooldown, c, base_r, base_g, base_b, palette,
                   look):
    """Albedo (r, g, b) for char progress c ∈ [0, 1] (char_progress): base → scorch (c = ½) →
    char (c = 1), then toward ash over ASH_STEPS after burning out; INERT: base → scorch as it
    cools after the front passed (an oxide tint, never char). palette (3, 3) float32."""
    if state == INERT:
        s = min(max((n - hs - delay) / (cooldown + 1.0), 0.0), 1.0)
        return (base_r + s * (palette[SCORCH, 0] - base_r),
                base_g + s * (palette[SCORCH, 1] - base_g),
                base_b + s * (palette[SCORCH, 2] - base_b))
    if c < 0.5:
        s = 2.0 * c
        r = base_r + s * (palette[SCORCH, 0] - base_r)
        g = base_g + s * (palette[SCORCH, 1] - base_g)
        b = base_b + s * (palette[SCORCH, 2] - base_b)
    else:
        s = 2.0 * c - 1.0
        r = palette[SCORCH, 0] + s * (palette[CHAR, 0] - palette[SCORCH, 0])
        g = palette[SCORCH, 1] + s * (palette[CHAR, 1] - palette[SCORCH, 1])
        b = palette[SCORCH, 2] + s * (palette[CHAR, 2] - palette[SCORCH, 2])
    ash_steps = look[ASH_STEPS]
    if state == BURNT and ash_steps > 0.0:
        a = smoothstep(0.0, ash_steps, n - (hs + delay + l0))
        r += a * (palette[ASH, 0] - r)
        g += a * (palette[ASH, 1] - g)
        b += a * (palette[ASH, 2] - b)
    return r, g, b


@device
def surface_emission(state, n, hs, delay, t, seed, x, y, z, ramp, look):
    """Emission (r, g, b), linear HDR, of a vertex in `state` at temperature t, rest point
    (x, y, z): 0 when COLD; READY glows faintly as it heats (× t²); BURNING: the ramp times
    the front band b = e^(−s/FRONT_STEPS), s steps after catching (FRONT_GAIN·b over an even
    glow), handing over to the embers' pattern as the band fades: the thin bright line of the
    front, then glowing cracks in the char behind it; BURNT: embers only, fading with t (the
    ramp falls to 0 as it cools); INERT: the ramp."""
    if state == COLD:
        return 0.0, 0.0, 0.0
    r, g, b = glow_color(ramp, t)
    if state == READY:
        k = t * t
    elif state == INERT:
        k = 1.0
    else:
        e = ember_level(seed, x, y, z, n, look)
        if state == BURNING:
            band = math.exp(-(n - (hs + delay)) / look[FRONT_STEPS])
            k = look[FRONT_GAIN] * band + e + band * (1.0 - e)
        else:  # BURNT
            k = e
    return k * r, k * g, k * b
