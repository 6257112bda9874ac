"""The surface's look per vertex: albedo (displayColor) and glow (burn:emission), kept apart.

Albedo is what the surface reflects: the base colour browns through `scorch` to `char` as the
fuel goes (patchily: coherent noise bends each spot's progress), then greys to `ash` long after
burning out; INERT material never chars but takes the scorch colour as an oxide tint while it
cools. Emission is light the surface gives off, linear and HDR, exactly 0 when COLD: a
blackbody-like ramp of temperature (a table built from the preset, burnbake.model.glow), brightest in
a thin band where the surface has just caught, then glowing embers in the char behind it: a
network of cracks (the ridges of value noise) that pulse, each patch at its own phase (a second,
smoother noise field), fading as the char cools. So the pattern is coherent in space and time.

The noise is sampled once per vertex at preparation (look_noise_vertex: three fields in the
(V, NOISE_FIELDS) `noise` array, static in the rest frame as the char's cracks are); a frame
only reads it. The constants below index the (LOOK_COUNT,) float64 `look` array the model builds
from the preset (times in steps, frequencies per rest unit).
"""

import math

from burnbake.physics.jit import device
from burnbake.physics import BURNING, BURNT, COLD, INERT, READY
from burnbake.physics.noise import value_noise

# look layout
ASH_STEPS = 0  # steps after burning out to full ash (0: no ash)
SPOTS = 1  # 0..1: how patchily the char spreads
SPOT_FREQUENCY = 2  # noise cells per unit of the char spots
FRONT_GAIN = 3  # extra glow of a surface that has just caught, × the ramp
FRONT_STEPS = 4  # steps the front band fades over (e-folding)
EMBER_COVERAGE = 5  # 0..1: share of the char that glows as embers
EMBER_FREQUENCY = 6  # noise cells per unit of the ember pattern
EMBER_RATE = 7  # pulses per step of the embers' glow (their flicker)
EMBER_FLOOR = 8  # glow of the char between embers, × the ramp
CHAR_BY = 9  # (0, 1]: the share of the burn by which the albedo has reached char
LOOK_COUNT = 10

# noise fields per vertex (look_noise_vertex)
NOISE_SPOT = 0  # the char spots, at SPOT_FREQUENCY
NOISE_CRACK = 1  # the ember cracks, at EMBER_FREQUENCY
NOISE_PHASE = 2  # the embers' pulse phase, at EMBER_FREQUENCY · PHASE_SCALE
NOISE_FIELDS = 3

# palette rows (3 linear RGB colours): the albedo's stages after the base colour
SCORCH = 0
CHAR = 1
ASH = 2

# Seed offsets of the noise fields (independent lattices, and not the heat boundary's Θ)
SPOT_SEED = 7919
EMBER_SEED = 104729
# Half-width of the ember mask's soft edge in noise value
EMBER_SOFT = 0.04
# The cracks' cut for a coverage c is 1 − EMBER_CUT_A·c − EMBER_CUT_B·c²: the ridge field's
# quantile 1 − c to within 0.05 for c ≤ 0.9 (measured over 6000 points)
EMBER_CUT_A = 0.42
EMBER_CUT_B = 0.1
# The cracks' domain is warped by up to CRACK_WARP / 2 cells by fields WARP_SCALE as fine
CRACK_WARP = 1.2
WARP_SCALE = 0.5
# READY surface glows faintly ahead of the front: READY_GLOW · t⁴ of the ramp; and browns
# as it heats, up to READY_SCORCH of the way to the scorch colour (char progress ½·READY_SCORCH)
READY_GLOW = 0.3
READY_SCORCH = 0.6
# The phase field is this much smoother than the cracks and spans PHASE_TURNS pulses, so
# neighbouring cracks pulse nearly together and distant ones apart
PHASE_SCALE = 0.35
PHASE_TURNS = 3.0
# An ember's glow pulses between this share of full and full
EMBER_STEADY = 0.5


@device(inline=True)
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


@device(inline=True)
def look_noise_vertex(v, noise, rest, seed, spot_frequency, ember_frequency):
    """Vertex v's noise fields (noise (V, NOISE_FIELDS) float32) at its rest point (rest (V, 3)
    float32), each on its own lattice: value noise at spot_frequency (cells per unit); the
    phase, value noise at ember_frequency·PHASE_SCALE; and the cracks, two octaves of value
    noise at ember_frequency, their domain warped by CRACK_WARP cells (by the phase and two
    more smooth fields), so the ridges wander like the cracks of char rather than follow the
    lattice's axes."""
    x = rest[v, 0]
    y = rest[v, 1]
    z = rest[v, 2]
    f = spot_frequency
    noise[v, NOISE_SPOT] = value_noise(seed + SPOT_SEED, x * f, y * f, z * f)
    f = ember_frequency
    qx = x * f
    qy = y * f
    qz = z * f
    s = PHASE_SCALE
    phase = value_noise(seed + EMBER_SEED + 1, qx * s, qy * s, qz * s)
    noise[v, NOISE_PHASE] = phase
    s = WARP_SCALE
    qx += CRACK_WARP * (value_noise(seed + EMBER_SEED + 2, qx * s, qy * s, qz * s) - 0.5)
    qy += CRACK_WARP * (value_noise(seed + EMBER_SEED + 3, qx * s, qy * s + 17.3, qz * s) - 0.5)
    qz += CRACK_WARP * (phase - 0.5)
    noise[v, NOISE_CRACK] = (0.7 * value_noise(seed + EMBER_SEED, qx, qy, qz)
                             + 0.3 * value_noise(seed + EMBER_SEED + 4, 2.1 * qx, 2.1 * qy,
                                                 2.1 * qz))


@device(inline=True)
def ember_level(crack, phase, n, look):
    """How strongly the char glows at step n, in [floor, 1], where the noise fields read crack
    and phase: on the ridges of the crack field (1 − |2·crack − 1|, high along its mid-level:
    a network of lines, like the cracks of burning char), thresholded to the EMBER_COVERAGE
    share, pulsing EMBER_RATE times a step between EMBER_STEADY and full at the phase's
    offset."""
    m = 1.0 - abs(2.0 * crack - 1.0)
    c = look[EMBER_COVERAGE]
    cut = 1.0 - EMBER_CUT_A * c - EMBER_CUT_B * c * c
    pulse = 0.5 + 0.5 * math.sin(2.0 * math.pi * (n * look[EMBER_RATE] + PHASE_TURNS * phase))
    floor = look[EMBER_FLOOR]
    lit = smoothstep(cut - EMBER_SOFT, cut + EMBER_SOFT, m)
    return floor + (1.0 - floor) * lit * (EMBER_STEADY + (1.0 - EMBER_STEADY) * pulse)


@device(inline=True)
def char_progress(spot, ch, look):
    """The albedo's char progress for char level ch where the spot field reads `spot`: x^k
    with x = ch / CHAR_BY (capped at 1: plastic soots black by half its burn, wood chars over
    the whole of it) and k = 2^(SPOTS·(4·spot − 2)), so spots run ahead or lag behind while 0
    stays 0 and a vertex CHAR_BY through its burn is fully charred."""
    x = ch / look[CHAR_BY]
    if x <= 0.0 or x >= 1.0:
        return min(max(x, 0.0), 1.0)
    return math.pow(x, math.pow(2.0, look[SPOTS] * (4.0 * spot - 2.0)))


@device(inline=True)
def surface_albedo(state, n, hs, delay, l0, c, base_r, base_g, base_b, palette,
                   look):
    """Albedo (r, g, b) for char progress c ∈ [0, 1] (char_progress): base → scorch (c = ½) →
    char (c = 1), then toward ash over ASH_STEPS after burning out; READY browns as it heats
    (READY_SCORCH of the way to scorch at ignition); INERT: base → scorch over the delay after
    the front reaches it (the oxide scale forms while it is red hot, so the glow shows over a
    dark surface, not as pink over grey; it never chars). palette (3, 3) float32."""
    if state == INERT:
        s = min(max((n - hs + 1.0) / (delay + 1.0), 0.0), 1.0)
        return (base_r + s * (palette[SCORCH, 0] - base_r),
                base_g + s * (palette[SCORCH, 1] - base_g),
                base_b + s * (palette[SCORCH, 2] - base_b))
    if state == READY:
        c = 0.5 * READY_SCORCH * min(max((n - hs + 1.0) / (delay + 1.0), 0.0), 1.0)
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


@device(inline=True)
def surface_emission(state, n, hs, delay, t, crack, phase, ramp, look):
    """Emission (r, g, b), linear HDR, of a vertex in `state` at temperature t, its noise
    fields reading crack and phase (ember_level): 0 when COLD or cooled (t = 0); READY glows
    faintly as it heats (× READY_GLOW·t⁴); BURNING: the ramp times the front band b = e^(−s/FRONT_STEPS),
    s steps after catching (FRONT_GAIN·b over an even glow), handing over to the embers'
    pattern as the band fades: the thin bright line of the front, then glowing cracks in the
    char behind it; BURNT: embers only, fading with t (the ramp falls to 0 as it cools);
    INERT: the ramp."""
    if state == COLD or t <= 0.0:
        return 0.0, 0.0, 0.0
    r, g, b = glow_color(ramp, t)
    if state == READY:
        k = READY_GLOW * t * t * t * t
    elif state == INERT:
        k = 1.0
    else:
        e = ember_level(crack, phase, n, look)
        if state == BURNING:
            band = math.exp(-(n - (hs + delay)) / look[FRONT_STEPS])
            k = look[FRONT_GAIN] * band + e + band * (1.0 - e)
        else:  # BURNT
            k = e
    return k * r, k * g, k * b
