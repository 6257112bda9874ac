"""Every tunable that is not a preset value, in one place (tests patch these)."""

# Vertices closer than this fraction of the bounding-box diagonal D are welded (MODEL §1.2).
WELD_TOLERANCE = 1e-6
# Triangles with an edge shorter than this fraction of D are skipped by the displacement (MODEL §4).
MIN_EDGE = 1e-9
# Refinement may not grow the mesh past this many triangles (a max_edge that is too small).
MAX_REFINED_FACES = 6_000_000
# A face is degenerate when twice its area is below this fraction of D²: a right triangle with legs
# 1e-7·D, well under the weld tolerance, so no real triangle is lost (float64 cross products of
# collinear points round to ~1e-16·D²).
DEGENERATE_AREA = 1e-14
# Preset files larger than this are refused before parsing.
MAX_PRESET_BYTES = 1 << 20
# A real preset has a few hundred YAML nodes; these bound what a hostile file can make the loader
# build (after alias expansion) and how deep the validator recurses.
MAX_PRESET_NODES = 100_000
MAX_PRESET_DEPTH = 32
# Maximum number of YAML alias expansions in a preset (alias bombs are refused fast).
MAX_PRESET_ALIASES = 64
# The .usdc cache is saved every this many frames (a crate appends on save: memory stays flat).
SAVE_EVERY_FRAMES = 24
# ... or sooner, once this many bytes of frames are unsaved (keeps RSS flat on big meshes).
SAVE_EVERY_BYTES = 160 << 20
# Frames buffered between the simulation and the writer thread.
WRITER_QUEUE_FRAMES = 4
# Block grid (MODEL §5) when a caller gives none (presets carry structure.blocks).
DEFAULT_BLOCKS = (6, 6, 6)
# Cells per OBB axis at most (structure.block_size on a long object): 64³ blocks is plenty and
# keeps the dense cell lookup at 1 MiB.
MAX_BLOCK_CELLS = 64
# The block grid's OBB is fitted to at most this many convex-hull vertices (see blockgrid):
# trimesh's fit costs ~0.25 s at 2,000 and the box barely changes below that.
OBB_SAMPLE = 500
# Tries to place a spawned heat source at least min_spacing from the others (MODEL §2, multi).
SPAWN_TRIES = 16
# Support (MODEL §5.6): a support point this close (fraction of D) to what is below it touches
# it; a piece sunk into what holds it rises out at most this fast (D/s); a point deeper than
# this (D) inside another piece's block did not land on it (blocks side by side that tilted into
# each other): it is not pushed up out of it.
CONTACT_SLOP = 0.002
CONTACT_LIFT = 0.2
CONTACT_DEPTH = 0.006
# Contact solver passes per step (sequential impulses).
CONTACT_ITERATIONS = 8
# More damping (1/s) of a piece's turning while it touches something: rolling resistance.
ROLLING_DAMPING = 6.0
# How fast a charred block with nothing joined above compacts (share of its height per second).
CRUSH_RATE = 1.0
# The share of its fresh weight a burnt-out block keeps (charcoal and ash).
ASH_WEIGHT = 0.3
