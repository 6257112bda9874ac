# plastic: melts and sags. A slow front, a long burn, little contraction; the heated surface droops
# under gravity (high meltability) and weak bonds let it deform.
name: plastic
description: "Plastic: slow front, 6 s burn, melts and sags (high meltability), grey"
units: relative            # lengths in D, speeds in D/s, positions as AABB fractions
substeps: 2                # simulation steps per frame

heat:
  heat_index: 30.0         # ψ_rel
  spread_speed: 0.06       # D/s: slower than wood
  metric: euclidean        # euclidean | surface
  spread: single
  spawn:
    interval: 1.0          # s (spread: multi only)
    min_spacing: 0.15      # D
    max_sources: 8
  irregularity:
    amplitude: 0.5         # A: a smoother front than wood
    frequency: 4.0         # coherent Θ: neighbours heat together, so the melt flows rather than spikes
  sources: []              # AABB fractions; empty = the lowest vertex

burn:
  burn_time: 6.0           # s: burns long
  ignition_delay: 0.8      # s: softens before it catches
  cooldown: 4.0            # s
  ember_temperature: 0.25  # little glow

deform:
  displacement_scale: 0.15 # β: little contraction, the sag does the work
  density: 0.6             # ρ
  bond_strength: 0.2       # φ: low, the melt flows
  meltability: 0.05        # ε: high, sags visibly while hot
  t_max: 0.5
  gravity: 1.0             # D/s²
  floor: auto              # auto: pools on the floor | none
  viscosity: 30.0          # 1/s: a hot vertex is drawn down with its neighbours' sag
  stretch: 1.0             # the melt lengthens an edge by at most this share of it
  spread: 3.0              # what reaches the floor flows out and pools

structure:                 # blocks: structural deformation and removal (MODEL §5, §6)
  enabled: true            # false = no blocks: no tilting, no removal, the welded mesh as is
  blocks: [6, 6, 6]        # cells along the OBB's axes
  rotation: weighted       # the melted-away side drops: the part slumps towards the burn
  rotation_scale: 0.4      # γ: a little more than wood, the softened part gives way
  propagation: 0.4         # soft melt: a slumping block pulls its neighbours with it
  skinning: trilinear      # trilinear: a smooth melt, no cracks | rigid: cracks
  topology: constant       # constant: split per block | varying: welded, faces per frame
  removal: true            # burnt-out blocks drop away
  max_tilt: 30.0           # degrees two joined blocks may differ by: they tilt, never flip
  support: true            # pieces rest, break, fall and tip (MODEL §5.6):
                           # melted-through parts sink, break off and settle
  gravity: 20.0            # D/s² pieces fall at (~40 is real gravity at 25 cm)
  strength: 20.0           # a block holds this many times its fresh weight
  friction: 0.6            # Coulomb µ where pieces touch
  damping: 2.0             # 1/s on a piece's motion
  compaction: 0.9          # share of its height a burnt-out block loses (ash)
  guide_color: [0.2, 0.6, 1.0]       # the /Burn/Blocks guide cubes

particles:                 # procedural fire and smoke (MODEL §8): lengths in D, speeds in D/s
  wind: [0.0, 0.0, 0.0]    # D/s
  fire:
    count: 2500            # steady, lazy flames
    lifetime: 1.0          # s: long, slow tongues
    lifetime_jitter: 0.3   # life = lifetime·(1 ± jitter·u)
    size: 0.035            # D: fat flames
    offset: 0.005          # D
    speed: 0.04            # D/s
    buoyancy: 0.6          # D/s²: a heavy, sooty flame rises slowly
    turbulence: 0.3        # D/s²
    noise_frequency: 3.0   # per D
    noise_speed: 0.4       # 1/s
    drag: 2.0              # 1/s
    smoke_handoff: 0.7     # most dying flames turn to soot
    density: 4000.0        # lazy, sooty flames
  smoke:
    count: 3000            # lots of smoke
    lifetime: 4.5          # s: thick plumes linger
    lifetime_jitter: 0.3   # life = lifetime·(1 ± jitter·u)
    size: 0.05             # D at birth
    growth: 2.5            # billows: diameter at death = size·(1 + growth)
    offset: 0.01           # D
    speed: 0.02            # D/s
    buoyancy: 0.25         # D/s²: heavy soot rises slowly
    turbulence: 0.1        # D/s²: eddies, under half the buoyancy so smoke never sinks
    noise_frequency: 1.5   # per D: broad, rolling plumes
    noise_speed: 0.3       # 1/s
    drag: 1.0              # 1/s
    opacity: 0.9           # dense, dark soot
    color: [0.03, 0.03, 0.03]          # black: burning plastic smokes soot
    smolder_rate: 500.0    # hot melt keeps fuming after the flames

refine:
  max_edge: 0.03           # D

look:                      # albedo (displayColor) and glow (burn:emission), kept apart
  base_color: [0.62, 0.63, 0.65]     # grey plastic
  scorch_color: [0.16, 0.10, 0.05]   # browns fast as it softens and burns, then soots black
  char_color: [0.04, 0.04, 0.045]    # sooty black
  ash_color: [0.04, 0.04, 0.045]     # no ash: plastic leaves soot
  ash_time: 0.0            # never ashes
  char_spots: 0.6          # blisters: the browning runs ahead in bubbles
  char_by: 0.5             # soot-black by half its burn
  spot_frequency: 35.0     # per D: small blisters
  roughness: 0.4           # smooth, a little glossy
  glow_kelvin: [850, 1300] # a dull, smoky glow
  glow_intensity: 0.5      # molten plastic barely glows: its flames give the light
  front_gain: 1.0
  front_time: 0.3          # s
  ember_coverage: 0.2      # little glows in the melt
  ember_frequency: 20.0    # per D
  ember_flicker: 0.8       # Hz
  ember_floor: 0.03
  flame_kelvin: [1000, 1600]         # sooty orange flames
  flame_intensity: 5.0
  crease_angle: 40.0       # degrees

regions: []
