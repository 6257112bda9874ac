"""``burnbake bench``: the kernels and a whole bake, measured (never asserted in tests).

Cases (full / --quick):
- kernel step on the bunny (../shared/models/bunny.ply) and on a geodesic sphere of ~1 M
  vertices (100 K with --quick), every vertex BURNING (the worst case): steps/s,
  vertex-updates/s, the ratio to the NumPy oracle's step and to a bandwidth floor (a numba
  parallel pass that reads and writes as many bytes as the step must);
- a whole bake of a ~100 K-vertex sphere, 240 frames (24 with --quick), against writing the
  same arrays through the same USD writer with no simulation;
- blocks on and off half way through a bake (steps/s, frame outputs);
- the paper's scene: the bunny with 3000 fire and 1800 smoke particles, the whole step and
  each of its stages (vertices, blocks, particles) timed on its own;
- `burnbake preview` of that scene at 512x512: per frame the read through pxr, the render and
  the EXR encode, and whole previews to EXR and PNG (frames per second);
- support (pieces resting, breaking, falling) late in a wood bake of the bunny, on and off;
- a warm 1-frame bake as a subprocess of the installed command (wall time);
- threads: the paper's scene and a mid-size bake on 1..N threads, alone and beside a busy
  process (a CPU-bound subprocess, bounded in time and killed after each column).
"""

from burnbake.tools.bench.bake import bench_bake
from burnbake.tools.bench.common import geodesic_sphere
from burnbake.tools.bench.suite import GOALS, run_bench
from burnbake.tools.bench.table import format_table

__all__ = ["GOALS", "bench_bake", "format_table", "geodesic_sphere", "run_bench"]
