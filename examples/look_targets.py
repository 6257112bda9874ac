"""Issue 9's targets, measured on caches from the command line (a script, not a test).

    python examples/look_targets.py CACHE.usdc [CACHE.usdc ...] [--json] [--every N] [--inside-every N] [--span A:B]

prints, per cache: the median albedo luminance of BURNT vertices at the frame where 30% are
BURNT; the mean burn:emission luminance over BURNING vertices at the busiest frame; the largest
emission on a COLD vertex; the share of face corners whose normal is within 25° of their
face's at frame 1 (and the worst sampled frame); the largest share of visible flames inside
the surface (generalised winding number > 0.5) over the sampled frames; Spearman(live flames,
BURNING vertices) over the bake; the largest share of the fire pool alive while under 2% of
the vertices burn; with --span A:B, those two over frames A to B as well. The figures come from
burnbake.tools.lookstats, which reads the cache as a renderer would.
"""

from __future__ import annotations

import argparse
import json
import sys

TARGETS = {  # the issue's: (figure, test, bound)
    "albedo_burnt_median": ("<=", 0.05),
    "emission_burning_mean": (">=", 1.0),
    "emission_cold_max": ("==", 0.0),
    "corner_share": (">=", 0.98),
    "inside_max": ("<=", 0.10),
    "spearman": (">=", 0.6),
    "early_pool": ("<=", 0.25),
}


def _ok(value, test, bound):
    if value is None:
        return "-"
    return {"<=": value <= bound, ">=": value >= bound, "==": value == bound}[test]


def main(argv=None) -> int:
    from burnbake.tools.lookstats import look_stats

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("caches", nargs="+")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--every", type=int, default=6, help="frames between sampled mesh frames")
    ap.add_argument("--inside-every", type=int, default=12,
                    help="frames between the frames whose flames are tested")
    ap.add_argument("--span", default=None,
                    help="A:B, frames for a second Spearman and early share")
    args = ap.parse_args(argv)
    span = tuple(int(x) for x in args.span.split(":")) if args.span else None
    rows = {}
    for cache in args.caches:
        rows[cache] = look_stats(cache, every=args.every, inside_every=args.inside_every,
                                 span=span)
    if args.json:
        print(json.dumps(rows, indent=1))
        return 0
    keys = list(TARGETS) + (["spearman_span", "early_pool_span"] if span else [])
    TARGETS.update(spearman_span=TARGETS["spearman"], early_pool_span=TARGETS["early_pool"])
    print(f"{'cache':<34}" + "".join(f"{k[:14]:>16}" for k in keys))
    for cache, r in rows.items():
        cells = []
        for k in keys:
            v = r.get(k)
            flag = _ok(v, *TARGETS[k])
            cells.append(f"{'-' if v is None else f'{v:.3f}'}{'' if flag is True else ' !':>2}"
                         .rjust(16))
        print(f"{cache.split('/')[-1]:<34}" + "".join(cells))
    return 0


if __name__ == "__main__":
    sys.exit(main())
