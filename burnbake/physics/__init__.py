"""Per-element physics: plain functions with the paper's names, compiled for CPU and CUDA.

"MODEL §N" throughout the code is section N of docs/model.md, the model as implemented.

rng      counter-based hash random numbers (MODEL §9)
noise    coherent 3-D value noise (heat boundary, MODEL §2) and curl noise (particles, §8)
heat     heat boundary and arrival steps (MODEL §2)
burn     the vertex state machine, temperature and char (MODEL §3)
look     the surface's albedo and glow per vertex (emission apart from colour)
deform   cevian internal deformation and gravity melt (MODEL §4)
vertex   one vertex's whole step and its per-frame outputs (composition of the above)
blocks   block tally, turns, removal and skinning (MODEL §5–6)
particles  fire and smoke slots: emission, motion, looks (MODEL §8)
"""

# Vertex states (MODEL §3); also the values of the cache's burn:state primvar.
COLD = 0
READY = 1
BURNING = 2
BURNT = 3
INERT = 4
STATE_NAMES = ("cold", "ready", "burning", "burnt", "inert")

# Heating step of a vertex that no source reaches.
NEVER = 2**31 - 1
