# wood: the default tempo for games. The front crosses any object in about 10 s, each spot burns
# for about 3 s, the surface contracts and chars, and slumps a little.
# Lengths are fractions of D (the bounding-box diagonal), speeds D per second (MODEL §0).
name: wood
description: "Dry wood: a steady front (~10 s across), 3 s burn, contracts and slumps a little"
units: relative            # lengths in D, speeds in D/s, positions as AABB fractions
substeps: 2                # simulation steps per frame

heat:                      # the heat boundary (MODEL §2)
  heat_index: 40.0         # ψ_rel: how strongly distance (vs. noise) shapes the front
  spread_speed: 0.1        # D/s: the front crosses the whole object in ~10 s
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
  burn_time: 3.0           # s a vertex burns (L = burn_time / dt)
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

refine:
  max_edge: 0.03           # D: subdivide until no edge is longer (null = off)

look:                      # displayColor: base → char → ember glow
  base_color: [0.55, 0.36, 0.20]     # raw wood
  char_color: [0.05, 0.04, 0.035]    # charred
  ember_color: [1.0, 0.38, 0.08]     # glowing embers
  roughness: 0.8

regions: []                # per-vertex overrides (box / sphere / material / vertex_color)
