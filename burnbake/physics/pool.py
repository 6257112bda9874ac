"""The particle pools' parameter layout (MODEL §8): one (PARAM_COUNT,) float64 array per
pool, in absolute units, indexed by the constants below (burnbake.model.particles.
ParticleParams builds it from the preset), and the hash draws' offsets."""

# params layout, shared by both pools
LIFETIME = 0  # s, the mean life
JITTER = 1  # life = lifetime·(1 + jitter·(2u − 1))
SIZE = 2  # units: fire's peak diameter, smoke's diameter at birth
OFFSET = 3  # units: spawn distance off the surface along the normal
SPEED = 4  # units/s: initial speed along the normal
BUOYANCY = 5  # units/s² along up
TURBULENCE = 6  # units/s²: RMS curl-noise acceleration per axis
FREQUENCY = 7  # noise lattice cells per unit
NOISE_SPEED = 8  # lattice cells per second the noise field drifts up by
DRAG = 9  # 1/s, towards the wind
WIND_X = 10  # units/s; WIND_X + 1, WIND_X + 2 for y and z
HANDOFF = 13  # fire: probability that a dying flame becomes smoke
GROWTH = 14  # smoke: diameter at death = size·(1 + growth)
OPACITY = 15  # smoke: opacity at birth, fading to 0
SMOLDER_RATE = 16  # smoke: puffs per second per unit² of cooling BURNT surface
DT = 17  # s, the step (both pools)
DENSITY = 18  # fire: live flames per unit² of burning surface (the pool caps them)
AREA_UNIT = 19  # units² of rest surface per integer area weight (both pools)
MARGIN = 20  # units: how far off the surface the interior test keeps particles
FLOOR = 21  # units along up: the rest floor
USE_FLOOR = 22  # 1: particles stay above the floor, 0: no floor
DEEP = 23  # units: a particle deeper inside than this is culled rather than pushed out
DELAY = 24  # steps a heated vertex is READY (the model's; for the emitters' states)
COOLDOWN = 25  # steps a BURNT vertex cools, so smoulders for (the model's)
RIGID = 26  # 1: rigid skinning (the model's), where spawn sites are on the surface
COLOR_R = 27  # smoke: linear colour; COLOR_R + 1, COLOR_R + 2 for g and b
PARAM_COUNT = 30

# A slot's hash draws at step n use step index n·DRAWS + one of these.
DRAW_SITE = 0  # where it spawns
DRAW_LIFE = 1  # its lifetime
DRAW_GATE = 2  # fire: the smoke hand-off when it dies; smoke: the smoulder respawn
DRAW_RESPAWN = 3  # fire: whether a dead slot respawns this step
DRAWS = 4

# death_step of a slot that has not died since it last spawned (or never spawned)
ALIVE_OR_NEW = -1
