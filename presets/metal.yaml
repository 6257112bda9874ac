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

refine:
  max_edge: 0.03           # D

look:
  base_color: [0.56, 0.57, 0.58]     # steel grey
  char_color: [0.22, 0.20, 0.19]     # heat tint and soot
  ember_color: [1.0, 0.35, 0.10]     # red-hot
  roughness: 0.35                    # metallic sheen

regions: []
