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

refine:
  max_edge: 0.03           # D

look:
  base_color: [0.62, 0.63, 0.65]     # grey plastic
  char_color: [0.10, 0.10, 0.11]     # sooty black
  ember_color: [1.0, 0.45, 0.12]
  roughness: 0.4                     # smooth, a little glossy

regions: []
