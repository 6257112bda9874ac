# charcoal: a slow glow. The front creeps, each spot smoulders for 10 s with bright embers that
# cool slowly, and the shape barely changes.
name: charcoal
description: "Charcoal: slow creeping front, 10 s smoulder, bright long-lived embers, near-black"
units: relative            # lengths in D, speeds in D/s, positions as AABB fractions
substeps: 2                # simulation steps per frame

heat:
  heat_index: 40.0         # ψ_rel
  spread_speed: 0.04       # D/s: slow
  metric: euclidean        # euclidean | surface
  spread: multi            # glowing patches start here and there
  spawn:
    interval: 2.0          # s between new sources
    min_spacing: 0.2       # D
    max_sources: 6
  irregularity:
    amplitude: 1.0         # A
    frequency: 6.0         # per D: coherent noise, glowing lobes
  sources: []              # AABB fractions; empty = the lowest vertex

burn:
  burn_time: 10.0          # s: smoulders long
  ignition_delay: 0.5      # s
  cooldown: 8.0            # s: embers cool slowly
  ember_temperature: 0.8   # bright embers

deform:
  displacement_scale: 0.1  # β: little displacement, the shape holds
  density: 0.4             # ρ
  bond_strength: 0.6       # φ
  meltability: 0.002       # ε: no melting
  t_max: 0.5
  gravity: 1.0             # D/s²
  floor: auto              # auto | none
  viscosity: 30.0          # 1/s: a hot vertex is drawn down with its neighbours' sag
  stretch: 1.0             # the melt lengthens an edge by at most this share of it
  spread: 3.0              # what reaches the floor flows out and pools

structure:                 # blocks: structural deformation and removal (MODEL §5, §6)
  enabled: true            # false = no blocks: no tilting, no removal, the welded mesh as is
  blocks: [6, 6, 6]        # cells along the OBB's axes
  rotation: random         # no directed slump, just a settling crumble (and cheaper)
  rotation_scale: 0.1      # γ: small, the shape barely changes
  propagation: 0.15        # brittle: little passes on to neighbours
  skinning: trilinear      # trilinear: no cracks | rigid: cracks along block faces
  topology: constant       # constant: split per block | varying: welded, faces per frame
  removal: true            # burnt-out lumps crumble away to ash
  max_tilt: 30.0           # degrees two joined blocks may differ by: they tilt, never flip
  support: true            # pieces rest, break, fall and tip (MODEL §5.6):
                           # brittle lumps crumble and settle
  gravity: 20.0            # D/s² pieces fall at (~40 is real gravity at 25 cm)
  strength: 12.0           # a block holds this many times its fresh weight
  friction: 0.7            # Coulomb µ where pieces touch
  damping: 2.0             # 1/s on a piece's motion
  compaction: 0.9          # share of its height a burnt-out block loses (ash)
  guide_color: [0.2, 0.6, 1.0]       # the /Burn/Blocks guide cubes

particles:                 # procedural fire and smoke (MODEL §8): lengths in D, speeds in D/s
  wind: [0.0, 0.0, 0.0]    # D/s
  fire:
    count: 600             # barely flames: a few small blue-orange licks
    lifetime: 0.4          # s: short
    lifetime_jitter: 0.3   # life = lifetime·(1 ± jitter·u)
    size: 0.015            # D: small
    offset: 0.003          # D: close to the glowing surface
    speed: 0.02            # D/s
    buoyancy: 0.5          # D/s²
    turbulence: 0.3        # D/s²
    noise_frequency: 4.0   # per D
    noise_speed: 0.5       # 1/s
    drag: 2.0              # 1/s
    smoke_handoff: 0.6     # most flames end as smoke
    density: 1500.0        # barely flames: a few small licks over the embers
  smoke:
    count: 2400            # smokes more than it flames
    lifetime: 5.0          # s: long-lived, lazy wisps
    lifetime_jitter: 0.3   # life = lifetime·(1 ± jitter·u)
    size: 0.035            # D at birth
    growth: 3.0            # spreads wide: diameter at death = size·(1 + growth)
    offset: 0.01           # D
    speed: 0.01            # D/s: seeps off the surface
    buoyancy: 0.2          # D/s²: cool smoke rises slowly
    turbulence: 0.08       # D/s²: eddies, under half the buoyancy so smoke never sinks
    noise_frequency: 1.5   # per D: broad, slow curls
    noise_speed: 0.2       # 1/s
    drag: 1.0              # 1/s
    opacity: 0.5           # grey, translucent
    color: [0.35, 0.35, 0.35]          # light grey
    smolder_rate: 800.0    # high: the smouldering embers keep feeding smoke

refine:
  max_edge: 0.03           # D

look:                      # albedo (displayColor) and glow (burn:emission), kept apart
  base_color: [0.06, 0.055, 0.05]    # near-black charcoal
  scorch_color: [0.045, 0.04, 0.037]
  char_color: [0.02, 0.02, 0.02]     # burnt out
  ash_color: [0.62, 0.61, 0.58]      # white ash skin
  ash_time: 12.0           # s: white ash creeps over the cooling coal
  char_spots: 0.5
  spot_frequency: 15.0     # per D
  roughness: 0.95
  glow_kelvin: [800, 1250] # deep red to orange: coals glow, they do not blaze yellow
  glow_intensity: 3.0
  front_gain: 1.0          # a soft front: the glow creeps
  front_time: 0.6          # s
  ember_coverage: 0.25     # the coal glows in a network of cracks
  ember_frequency: 14.0    # per D: plates ~2.5 edges across (the logs are thin)
  ember_flicker: 0.4       # Hz: a slow breathing glow
  ember_floor: 0.002       # between the cracks the coal is black
  flame_kelvin: [1200, 1800]
  flame_intensity: 4.0
  crease_angle: 40.0       # degrees

regions: []
