# wood: the default tempo for games. The front crosses any object in about 5 s, each spot burns
# for about 2 s, the surface contracts and chars, slumps a little, and burnt-out blocks drop away.
# Lengths are fractions of D (the bounding-box diagonal), speeds D per second (MODEL §0).
name: wood
description: "Dry wood: a steady front (~5 s across), 2 s burn, contracts, slumps, burnt blocks fall away"
units: relative            # lengths in D, speeds in D/s, positions as AABB fractions
substeps: 2                # simulation steps per frame

heat:                      # the heat boundary (MODEL §2)
  heat_index: 40.0         # ψ_rel: how strongly distance (vs. noise) shapes the front
  spread_speed: 0.2        # D/s: the front crosses the whole object in ~5 s
  metric: euclidean        # euclidean (the paper) | surface (along edges, no jumping gaps)
  spread: multi            # new sources start where the flame has spread (paper Fig. 2)
  spawn:
    interval: 1.5          # s between new sources
    min_spacing: 0.15      # D: new sources at least this far from existing ones
    max_sources: 8         # never more sources than this
  irregularity:
    amplitude: 1.0         # A: how ragged the front is (the paper's 1)
    frequency: 6.0         # per D: coherent noise, so the front advances in lobes
  sources: []              # AABB fractions [x, y, z]; empty = the lowest vertex

burn:                      # the vertex state machine (MODEL §3)
  burn_time: 2.0           # s a vertex burns (L = burn_time / dt)
  ignition_delay: 0.3      # s heated before it catches
  cooldown: 3.0            # s for burnt wood to cool
  ember_temperature: 0.4   # glow left in the embers, 0..1

deform:                    # internal deformation (MODEL §4)
  displacement_scale: 0.7  # β: fraction of an edge a burning corner contracts per second
  density: 0.8             # ρ
  bond_strength: 0.5       # φ: how much heated neighbours hold a vertex back
  meltability: 0.006       # ε: sag under gravity while hot (small: wood slumps a little)
  t_max: 0.5               # cap on the cevian fraction (keeps B' inside its triangle)
  gravity: 1.0             # D/s²
  floor: auto              # auto: never sag below the rest mesh's lowest point | none
  viscosity: 30.0          # 1/s: a hot vertex is drawn down with its neighbours' sag
  stretch: 1.0             # the melt lengthens an edge by at most this share of it
  spread: 3.0              # what reaches the floor flows out and pools

structure:                 # blocks: structural deformation and removal (MODEL §5, §6)
  enabled: true            # false = no blocks: no tilting, no removal, the welded mesh as is
  blocks: [6, 6, 6]        # cells along the OBB's axes (or block_size: a cell edge in D)
  rotation: weighted       # weighted: the burnt-out side drops (paper) | random: cheaper
  rotation_scale: 0.3      # γ: blocks tilt gently as they lose vertices
  propagation: 0.25        # share of a neighbour's rotation passed on each step
  skinning: trilinear      # trilinear: blended, no cracks | rigid: cracks along block faces (paper)
  topology: constant       # constant: split per block, engine-friendly | varying: welded, faces per frame
  removal: true            # burnt-out blocks fall away (MODEL §6)
  max_tilt: 30.0           # degrees two joined blocks may differ by: they tilt, never flip
  support: true            # pieces rest, break, fall and tip (MODEL §5.6):
                           # charred posts give way: what they held falls and settles
  gravity: 20.0            # D/s² pieces fall at (~40 is real gravity at 25 cm)
  strength: 20.0           # a block holds this many times its fresh weight
  friction: 0.6            # Coulomb µ where pieces touch
  damping: 2.0             # 1/s on a piece's motion
  compaction: 0.9          # share of its height a burnt-out block loses (ash)
  guide_color: [0.2, 0.6, 1.0]       # the /Burn/Blocks guide cubes

particles:                 # procedural fire and smoke (MODEL §8): lengths in D, speeds in D/s
  wind: [0.0, 0.0, 0.0]    # D/s, pushes fire and smoke alike
  fire:
    count: 3000            # the paper's pool; 0 = no fire
    lifetime: 0.8          # s (mean)
    lifetime_jitter: 0.3   # each life is lifetime·(1 ± jitter·u)
    size: 0.03             # D: peak diameter
    offset: 0.005          # D off the surface along the normal
    speed: 0.05            # D/s along the normal at birth
    buoyancy: 0.8          # D/s²: flames lick upwards
    turbulence: 0.4        # D/s²: curl-noise flicker
    noise_frequency: 4.0   # per D
    noise_speed: 0.5       # 1/s: how fast the flicker pattern drifts
    drag: 2.0              # 1/s
    smoke_handoff: 0.3     # share of dying flames that turn to smoke
    density: 5000.0        # live flames per D² of burning surface: the fire grows with the front
  smoke:
    count: 1800            # the paper's pool; 0 = no smoke
    lifetime: 3.0          # s (mean)
    lifetime_jitter: 0.3   # life = lifetime·(1 ± jitter·u)
    size: 0.04             # D: diameter at birth
    growth: 2.0            # diameter at death = size·(1 + growth)
    offset: 0.01           # D
    speed: 0.02            # D/s
    buoyancy: 0.3          # D/s²: rises slower than flame
    turbulence: 0.12       # D/s²: eddies, under half the buoyancy so smoke never sinks
    noise_frequency: 2.0   # per D: broader swirls than flame
    noise_speed: 0.3       # 1/s
    drag: 1.0              # 1/s
    opacity: 0.6           # at birth, fading to 0 at death
    color: [0.3, 0.3, 0.3]             # linear: wood smoke's grey
    smolder_rate: 300.0    # puffs/s per D² of cooling char, after the flames
  schema: both             # in the cache: instancer | points (live particles) | both

refine:
  max_edge: 0.03           # D: subdivide until no edge is longer (null = off)

look:                      # albedo (displayColor) and glow (burn:emission), kept apart
  base_color: [0.55, 0.36, 0.20]     # raw wood
  scorch_color: [0.22, 0.11, 0.05]   # browned, half-way to char
  char_color: [0.03, 0.025, 0.02]    # charcoal black (luminance ~0.026)
  ash_color: [0.40, 0.39, 0.37]      # grey ash
  ash_time: 20.0           # s after burning out to full ash: the char stays black for the burn
  char_spots: 0.3          # the char spreads a little patchily
  char_by: 0.5             # share of the burn by which it is char-black
  spot_frequency: 12.0     # per D
  roughness: 0.8
  glow_kelvin: [900, 1500] # blackbody hue from cooling embers (deep red) to a fresh burn (orange)
  glow_intensity: 3.0      # emission luminance at temperature 1
  front_gain: 6.0          # the thin band where the wood has just caught glows 7x
  front_time: 0.1          # s the band lasts (~0.02 D behind the front)
  ember_coverage: 0.15     # share of the char glowing, in thin cracks
  ember_frequency: 8.0     # per D: the char's plates between the cracks, ~4 edges across
  ember_flicker: 1.5       # Hz: the embers pulse
  ember_floor: 0.002       # between the cracks the char is black
  flame_kelvin: [1100, 1900]         # flames: dying red to yellow-white at birth
  flame_intensity: 6.0     # flame emission luminance at birth
  crease_angle: 40.0       # degrees: sharper edges keep hard normals (planks, boxes)

regions: []                # per-vertex overrides (box / sphere / material / vertex_color)

cache:                     # what the USD cache stores besides points, normals, topology
  primvars: [displayColor, "burn:emission", "burn:temperature", "burn:char", "burn:state"]
  velocities: true         # mesh velocities (units/s) for motion blur
