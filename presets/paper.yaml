# paper: thin and fast. The front races across, each spot flashes for under a second, and the
# sheet curls strongly (high displacement) without melting.
name: paper
description: "Paper: fast front (~3 s across), 0.8 s flash burn, strong curling, light colours"
units: relative            # lengths in D, speeds in D/s, positions as AABB fractions
substeps: 2                # simulation steps per frame

heat:
  heat_index: 40.0         # ψ_rel: distance dominates the noise
  spread_speed: 0.3        # D/s: fast
  metric: euclidean        # euclidean | surface
  spread: single           # one source (the paper's approximation)
  spawn:
    interval: 1.0          # s between new sources (spread: multi only)
    min_spacing: 0.15      # D
    max_sources: 8
  irregularity:
    amplitude: 1.0         # A: ragged edge
    frequency: 0.0         # white noise: a fine, torn-looking burn edge
  sources: []              # AABB fractions; empty = the lowest vertex

burn:
  burn_time: 0.8           # s: a flash
  ignition_delay: 0.1      # s: catches almost at once
  cooldown: 1.5            # s: thin ash cools fast
  ember_temperature: 0.3   # faint glow on the ash edge

deform:
  displacement_scale: 0.95 # β: high, the sheet shrivels and curls
  density: 0.9             # ρ: thin fibres, all of it burns
  bond_strength: 0.3       # φ: weak, neighbours barely hold it
  meltability: 0.001       # ε: paper does not melt
  t_max: 0.6               # allow larger moves for the curl
  gravity: 1.0             # D/s²
  floor: auto              # auto | none
  viscosity: 30.0          # 1/s: a hot vertex is drawn down with its neighbours' sag
  stretch: 1.0             # the melt lengthens an edge by at most this share of it
  spread: 3.0              # what reaches the floor flows out and pools

structure:                 # blocks: structural deformation and removal (MODEL §5, §6)
  enabled: true            # false = no blocks: no tilting, no removal, the welded mesh as is
  blocks: [8, 8, 8]        # finer cells: the sheet tears in smaller pieces
  rotation: weighted       # the burnt edge drops, so the sheet slumps towards the flame
  rotation_scale: 0.9      # γ: high, thin pieces tilt and curl away quickly
  propagation: 0.5         # weak sheet: a tilting piece drags its neighbours along
  skinning: trilinear      # trilinear: no cracks | rigid: visible tears along block faces
  topology: constant       # constant: split per block | varying: welded, faces per frame
  removal: true            # burnt-out pieces fall away as ash
  max_tilt: 40.0           # degrees two joined blocks may differ by: a sheet curls more
  support: true            # pieces rest, break, fall and tip (MODEL §5.6):
                           # a charred sheet tears under its own weight and drops
  gravity: 20.0            # D/s² pieces fall at (~40 is real gravity at 25 cm)
  strength: 8.0            # a block holds this many times its fresh weight
  friction: 0.5            # Coulomb µ where pieces touch
  damping: 3.0             # 1/s on a piece's motion
  compaction: 0.95         # share of its height a burnt-out block loses (ash)
  guide_color: [0.2, 0.6, 1.0]       # the /Burn/Blocks guide cubes

particles:                 # procedural fire and smoke (MODEL §8): lengths in D, speeds in D/s
  wind: [0.0, 0.0, 0.0]    # D/s
  fire:
    count: 3000            # a bright flash along the front
    lifetime: 0.4          # s: flares and is gone
    lifetime_jitter: 0.3   # life = lifetime·(1 ± jitter·u)
    size: 0.025            # D: small, fast tongues
    offset: 0.003          # D: hugs the thin sheet
    speed: 0.08            # D/s: leaps off the surface
    buoyancy: 1.6          # D/s²: hot, light flames shoot up
    turbulence: 0.6        # D/s²: lively flicker
    noise_frequency: 5.0   # per D: fine flicker
    noise_speed: 0.8       # 1/s
    drag: 2.0              # 1/s
    smoke_handoff: 0.1     # paper burns clean: few flames leave smoke
    density: 6000.0        # a bright sheet of flame along the front
  smoke:
    count: 600             # little smoke
    lifetime: 2.0          # s: thin wisps that clear quickly
    lifetime_jitter: 0.3   # life = lifetime·(1 ± jitter·u)
    size: 0.03             # D at birth
    growth: 1.5            # diameter at death = size·(1 + growth)
    offset: 0.005          # D
    speed: 0.02            # D/s
    buoyancy: 0.4          # D/s²: rides the hot air up
    turbulence: 0.15       # D/s²: eddies, under half the buoyancy so smoke never sinks
    noise_frequency: 2.5   # per D
    noise_speed: 0.4       # 1/s
    drag: 1.0              # 1/s
    opacity: 0.3           # pale wisps
    color: [0.5, 0.5, 0.5]             # pale grey
    smolder_rate: 100.0    # the ash cools fast and barely smokes

refine:
  max_edge: 0.02           # D: finer, curls need triangles

look:                      # albedo (displayColor) and glow (burn:emission), kept apart
  base_color: [0.92, 0.90, 0.84]     # off-white paper
  scorch_color: [0.50, 0.34, 0.16]   # browned edge ahead of the burn
  char_color: [0.04, 0.035, 0.03]    # black char
  ash_color: [0.33, 0.33, 0.32]      # grey ash (luminance ~0.33): paper ash is grey, not white
  ash_time: 1.5            # s: the char greys to ash almost at once
  char_spots: 0.4
  char_by: 0.5             # black by half its burn
  spot_frequency: 18.0     # per D
  roughness: 0.9
  glow_kelvin: [1000, 1700]
  glow_intensity: 4.0
  front_gain: 4.0          # a sharp bright burning edge
  front_time: 0.05         # s: thin (~0.015 D behind the front), gone by half the burn
  ember_coverage: 0.15     # thin glowing cracks and sparks in the char
  ember_frequency: 12.0    # per D: plates ~4 edges across
  ember_flicker: 3.0       # Hz: sparks of glow come and go
  ember_floor: 0.002       # between them the char is black
  flame_kelvin: [1200, 2000]
  flame_intensity: 8.0
  crease_angle: 40.0       # degrees

regions: []
