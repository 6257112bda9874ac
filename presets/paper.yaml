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

refine:
  max_edge: 0.02           # D: finer, curls need triangles

look:
  base_color: [0.92, 0.90, 0.84]     # off-white paper
  char_color: [0.08, 0.07, 0.06]     # black ash
  ember_color: [1.0, 0.55, 0.15]     # bright orange edge
  roughness: 0.9

regions: []
