# metal: INERT. Heat spreads through it and it sags a little while hot, but it never burns and is
# never consumed (burn_time 0 means L = 0 from the start, MODEL §3). Useful as a region too.
name: metal
description: "Metal: inert (never burns), heats and sags slightly, metallic grey"
units: relative            # lengths in D, speeds in D/s, positions as AABB fractions
substeps: 2                # simulation steps per frame

heat:
  heat_index: 40.0         # ψ_rel
  spread_speed: 0.15       # D/s: heat conducts quickly through metal
  metric: euclidean        # euclidean | surface
  spread: single
  spawn:
    interval: 1.0          # s (spread: multi only)
    min_spacing: 0.15      # D
    max_sources: 8
  irregularity:
    amplitude: 0.5         # A: an even heat front
    frequency: 0.0         # white noise
  sources: []              # AABB fractions; empty = the lowest vertex

burn:
  burn_time: 0.0           # s: 0 = INERT, heated but never burning
  ignition_delay: 0.3      # s (no effect on INERT vertices)
  cooldown: 5.0            # s: metal holds its heat
  ember_temperature: 0.3   # dull red heat glow

deform:
  displacement_scale: 0.05 # β: no burning, so (almost) no displacement
  density: 0.9             # ρ: dense
  bond_strength: 0.9       # φ: strong
  meltability: 0.003       # ε: sags slightly while hot
  t_max: 0.3
  gravity: 1.0             # D/s²
  floor: auto              # auto | none
  viscosity: 30.0          # 1/s: a hot vertex is drawn down with its neighbours' sag
  stretch: 1.0             # the melt lengthens an edge by at most this share of it
  spread: 3.0              # what reaches the floor flows out and pools

structure:                 # blocks: structural deformation and removal (MODEL §5, §6)
  enabled: true            # false = no blocks: no tilting, no removal, the welded mesh as is
  blocks: [6, 6, 6]        # cells along the OBB's axes
  rotation: weighted       # weighted | random (either way barely visible here)
  rotation_scale: 0.02     # γ: tiny, metal holds its shape
  propagation: 0.1         # stiff: almost nothing passes on to neighbours
  skinning: trilinear      # trilinear: no cracks | rigid: cracks along block faces
  topology: constant       # constant: split per block | varying: welded, faces per frame
  removal: false           # metal is never consumed, nothing falls away
  max_tilt: 20.0           # degrees two joined blocks may differ by: stiff
  support: true            # pieces rest, break, fall and tip (MODEL §5.6):
                           # never burns, so no link ever gives way
  gravity: 20.0            # D/s² pieces fall at (~40 is real gravity at 25 cm)
  strength: 100.0          # a block holds this many times its fresh weight
  friction: 0.4            # Coulomb µ where pieces touch
  damping: 2.0             # 1/s on a piece's motion
  compaction: 0.5          # share of its height a burnt-out block loses (ash)
  guide_color: [0.2, 0.6, 1.0]       # the /Burn/Blocks guide cubes

particles:                 # procedural fire and smoke (MODEL §8): lengths in D, speeds in D/s
  wind: [0.0, 0.0, 0.0]    # D/s
  fire:
    count: 200             # small: only burning regions (paint, a wooden grip) ever flame
    lifetime: 0.6          # s
    lifetime_jitter: 0.3   # life = lifetime·(1 ± jitter·u)
    size: 0.02             # D: small licks
    offset: 0.005          # D
    speed: 0.05            # D/s
    buoyancy: 0.8          # D/s²
    turbulence: 0.4        # D/s²
    noise_frequency: 4.0   # per D
    noise_speed: 0.5       # 1/s
    drag: 2.0              # 1/s
    smoke_handoff: 0.2     # little smoke from the few flames
    density: 2000.0        # only burning regions (paint, a wooden grip) ever flame
  smoke:
    count: 300             # small pool: a faint haze at most
    lifetime: 2.0          # s
    lifetime_jitter: 0.3   # life = lifetime·(1 ± jitter·u)
    size: 0.03             # D at birth
    growth: 1.5            # diameter at death = size·(1 + growth)
    offset: 0.01           # D
    speed: 0.02            # D/s
    buoyancy: 0.3          # D/s²
    turbulence: 0.12       # D/s²: eddies, under half the buoyancy so smoke never sinks
    noise_frequency: 2.0   # per D
    noise_speed: 0.3       # 1/s
    drag: 1.0              # 1/s
    opacity: 0.3           # thin heat haze
    color: [0.3, 0.3, 0.3]
    smolder_rate: 0.0      # inert metal leaves nothing to smoulder

refine:
  max_edge: 0.03           # D

look:                      # albedo (displayColor) and glow (burn:emission), kept apart
  base_color: [0.56, 0.57, 0.58]     # steel grey
  scorch_color: [0.13, 0.13, 0.15]   # black oxide scale, formed while red hot (never chars)
  char_color: [0.22, 0.20, 0.19]     # (burning regions only)
  ash_color: [0.22, 0.20, 0.19]
  ash_time: 0.0            # s: no ash
  char_spots: 0.0
  spot_frequency: 12.0     # per D
  roughness: 0.35          # metallic sheen
  glow_kelvin: [700, 1050] # red heat: dull red to cherry
  glow_intensity: 0.25     # emission luminance while hottest: a deep red, not a blaze
  front_gain: 0.0          # no burning front on metal
  front_time: 0.2          # s
  ember_coverage: 1.0      # (burning regions only)
  ember_frequency: 25.0    # per D
  ember_flicker: 1.0       # Hz
  ember_floor: 0.5
  flame_kelvin: [1100, 1800]
  flame_intensity: 5.0
  crease_angle: 40.0       # degrees

regions: []
