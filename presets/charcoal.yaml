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

refine:
  max_edge: 0.03           # D

look:
  base_color: [0.06, 0.055, 0.05]    # near-black charcoal
  char_color: [0.02, 0.02, 0.02]     # burnt out
  ember_color: [1.0, 0.32, 0.05]     # deep orange glow
  roughness: 0.95

regions: []
