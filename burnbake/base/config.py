"""Every tunable that is not a preset value, in one place (tests patch these)."""

# Vertices closer than this fraction of the bounding-box diagonal D are welded (MODEL §1.2).
WELD_TOLERANCE = 1e-6
# Triangles with an edge shorter than this fraction of D are skipped by the displacement (MODEL §4).
MIN_EDGE = 1e-9
# A mesh's bounding-box diagonal D must lie in this range (file units): trimesh's hull and box
# fits lose a smaller mesh to their absolute tolerances, and a larger one overflows the float32
# squares of distances in the kernels.
MIN_DIAGONAL = 1e-6
MAX_DIAGONAL = 1e12
# Refinement may not grow the mesh past this many triangles (a max_edge that is too small).
MAX_REFINED_FACES = 6_000_000
# --fps: the step 1 / (fps · substeps) must be a representable, finite time the kernels integrate
# stably (a second at most, at 1 fps and 1 substep; 1/64,000 s at the top)
# address space a bake maps before its mesh counts (base/memory.py; VmPeak of a one-thread bake
# of a small mesh is 1.8 GB), and what each thread more adds (its stack and malloc arena)
BAKE_ADDRESS_SPACE = 2 << 30
THREAD_ADDRESS_SPACE = 72 << 20
# a .usda's text over the binary arrays it holds, at most: a float32 (4 bytes) prints as up to
# 13 characters with its separator ("-0.123456789, "), an int32 as up to 13 too
TEXT_BYTES_PER_BYTE = 3.5
MIN_FPS = 1.0
MAX_FPS = 1000.0
# A face is degenerate when twice its area is below this fraction of D²: a right triangle with legs
# 1e-7·D, well under the weld tolerance, so no real triangle is lost (float64 cross products of
# collinear points round to ~1e-16·D²).
DEGENERATE_AREA = 1e-14
# Preset files larger than this are refused before parsing.
MAX_PRESET_BYTES = 1 << 20
# Batch manifests larger than this are refused before parsing (thousands of jobs fit).
MAX_MANIFEST_BYTES = 4 << 20
# A real preset has a few hundred YAML nodes; these bound what a hostile file can make the loader
# build (after alias expansion) and how deep the validator recurses.
MAX_PRESET_NODES = 100_000
MAX_PRESET_DEPTH = 32
# Maximum number of YAML alias expansions in a preset (alias bombs are refused fast).
MAX_PRESET_ALIASES = 64
# Presets an `extends` chain may hold (a cycle is refused anyway; this bounds a long one).
MAX_PRESET_EXTENDS = 16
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
# CUDA launch sizes (backends/cuda*.py; tests patch tiny values so small inputs cross block
# boundaries): threads per block of every kernel, and at most this many blocks per grid-stride
# launch (each thread then loops over elements a grid apart).
CUDA_THREADS_PER_BLOCK = 256
CUDA_MAX_BLOCKS = 4096
# The step loop in one cooperative launch per call (passes separated by grid syncs), or one
# launch per pass per step (what `burnbake bench` times stage by stage).
CUDA_FUSED_STEPS = True
# Slots per thread when the CUDA step counts a pool's dead slots (its birth chance): partial
# counts a thread each, summed by one thread.
CUDA_DEAD_CHUNK = 64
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

# --- preview (burnbake preview): the renderer's look and launch sizes ---
# Square screen tiles the rasteriser and the sprite pass are binned into (one thread a tile).
PREVIEW_TILE = 32
# Shadow map texels a side (the key light's orthographic depth map over the animation's box).
PREVIEW_SHADOW_SIZE = 1024
# Vertical field of view of the auto camera (degrees) and the margin around the extent.
PREVIEW_FOV = 30.0
PREVIEW_MARGIN = 1.08
# Key light: degrees left of the camera and above the horizon, and its linear RGB intensity;
# the sky (from above) and the ground bounce (from below) fill.
PREVIEW_KEY_AZIMUTH = 40.0
PREVIEW_KEY_ELEVATION = 50.0
PREVIEW_KEY = (1.25, 1.18, 1.05)
PREVIEW_SKY = (0.26, 0.29, 0.35)
PREVIEW_BOUNCE = (0.10, 0.09, 0.08)
# Ground: a disc this many times the extent's horizontal radius, a faint checker of cells this
# fraction of the diagonal, albedo and checker contrast.
PREVIEW_GROUND_RADIUS = 3.0
PREVIEW_GROUND_CELL = 0.125
PREVIEW_GROUND_ALBEDO = 0.25
PREVIEW_GROUND_CONTRAST = 0.12
# Ember glow of the surface where no burn:emission primvar is authored: a blackbody of
# temperature MIN + (MAX - MIN)·t (kelvin), radiance INTENSITY·t³.
PREVIEW_EMBER_KELVIN = (900.0, 1500.0)
PREVIEW_EMBER_INTENSITY = 3.0
# Flames: blackbody kelvin over burn:temperature 0 → 1, peak radiance, the seconds of motion a
# sprite is stretched over (along its velocity) and the soft-depth fade (in sprite radii).
PREVIEW_FIRE_KELVIN = (1100.0, 2200.0)
PREVIEW_FIRE_INTENSITY = 1.2
PREVIEW_FIRE_STRETCH = 0.12
PREVIEW_SOFT_DEPTH = 1.0
# Smoke: how much of its opacity a puff's centre blocks, and the key light's share on it.
PREVIEW_SMOKE_DENSITY = 0.5
PREVIEW_SMOKE_KEY = 0.5
# Tone mapping (PNG and the contact sheet): exposure in stops (-0.75: the ×0.6 the ACES fit
# expects in front of it), and the background the
# premultiplied image is laid over (linear RGB).
PREVIEW_EXPOSURE = -0.75
PREVIEW_BACKGROUND = (0.05, 0.055, 0.065)
# Contact sheet thumbnails are at most this many pixels wide.
PREVIEW_SHEET_THUMB = 256
# Smoke fainter than this opacity does not count towards the auto camera's extent (a dying
# puff drifting far would otherwise shrink everything else in the frame).
PREVIEW_EXTENT_OPACITY = 0.1
# A CPU kernel region of fewer elements (vertices, blocks, particle slots) than this runs on the
# calling thread (backends/twins.py). Measured on 2 cores with sleeping (passive) OpenMP
# threads: a region costs ~14 µs more than the same loop run serially, which 4096 elements of
# 5-140 ns each repay; the blocks' few hundred and the default pools' few thousand stay serial.
PARALLEL_MIN_ITEMS = 4096
# A bake of a mesh with fewer vertices than this runs its kernels, by default (no --threads,
# BURNBAKE_THREADS or NUMBA_NUM_THREADS), on one thread fewer than the CPUs, the writer thread
# on the core left (burnbake.run.bake). On 2 cores the bunny (8 K vertices) baked slower on two
# kernel threads than on one: its vertex pass barely pays for a second thread, and each of its
# parallel regions waited for the thread the writer displaced; a 39 K-vertex sphere tied.
WRITER_CORE_VERTICES = 32_768
# How long `burnbake batch --scheduler` waits to reach the Dask scheduler.
DASK_CONNECT_TIMEOUT_S = 30.0
