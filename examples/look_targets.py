"""Issues 9's and 18's targets, measured on caches from the command line (a script, not a test).

    python examples/look_targets.py CACHE.usdc [CACHE.usdc ...] [--json] [--every N] [--inside-every N] [--span A:B] [--char-only]

prints, per cache: the median albedo luminance of BURNT vertices at the frame where 30% are
BURNT; the mean burn:emission luminance over BURNING vertices at the busiest frame; the largest
emission on a COLD vertex; the share of face corners whose normal is within 25° of their
face's at frame 1 (and the worst sampled frame); the largest share of visible flames inside
the surface (generalised winding number > 0.5) over the sampled frames; Spearman(live flames,
BURNING vertices) over the bake; the largest share of the fire pool alive while under 2% of
the vertices burn; with --span A:B, those two over frames A to B as well. Then issue 18's figures
of the char (lookstats.char_look_stats): at the frame with the most BURNING vertices whose char is
≥ ½, the share of them emitting under 0.01 (char_dark: black) and over 0.3 (char_glow: the
cracks); the front band's width in D (band_width); at the last frame the median albedo
luminance of vertices with char ≥ ½ (charred_albedo_end: plastic's soot) and of BURNT ones
(burnt_albedo_end: paper's ash). Which targets apply depends on the cache's preset (CHAR_TARGETS).
The figures come from burnbake.tools.lookstats, which reads the cache as a renderer would.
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


# issue 18's, by preset: black char with glowing cracks for wood, paper and charcoal; soot for
# plastic; grey ash for paper
_CRACKS = {"char_dark": (">=", 0.6), "char_glow": ("in", (0.1, 0.3)), "band_width": ("<=", 0.03)}
CHAR_TARGETS = {
    "wood": _CRACKS,
    "charcoal": _CRACKS,
    "paper": dict(_CRACKS, burnt_albedo_end=("in", (0.25, 0.4))),
    "plastic": {"charred_albedo_end": ("<=", 0.05)},
}
CHAR_KEYS = ("char_dark", "char_glow", "band_width", "charred_albedo_end", "burnt_albedo_end")


def _ok(value, test, bound):
    if value is None:
        return "-"
    if test == "in":
        return bound[0] <= value <= bound[1]
    return {"<=": value <= bound, ">=": value >= bound, "==": value == bound}[test]


def _cell(value, target) -> str:
    flag = _ok(value, *target) if target else True
    return f"{'-' if value is None else f'{value:.3f}'}{'' if flag is True else ' !':>2}".rjust(16)


def main(argv=None) -> int:
    from burnbake.tools.lookstats import char_look_stats, look_stats

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("caches", nargs="+")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--every", type=int, default=6, help="frames between sampled mesh frames")
    ap.add_argument("--inside-every", type=int, default=12,
                    help="frames between the frames whose flames are tested")
    ap.add_argument("--span", default=None,
                    help="A:B, frames for a second Spearman and early share")
    ap.add_argument("--char-only", action="store_true", help="only issue 18's char figures")
    args = ap.parse_args(argv)
    span = tuple(int(x) for x in args.span.split(":")) if args.span else None
    rows, chars = {}, {}
    for cache in args.caches:
        if not args.char_only:
            rows[cache] = look_stats(cache, every=args.every, inside_every=args.inside_every,
                                     span=span)
        chars[cache] = char_look_stats(cache, every=max(1, args.every // 3))
    if args.json:
        print(json.dumps({"look": rows, "char": chars}, indent=1))
        return 0
    print(f"{'cache':<34}{'preset':>10}" + "".join(f"{k[:14]:>16}" for k in CHAR_KEYS))
    for cache, r in chars.items():
        targets = CHAR_TARGETS.get(r.get("preset"), {})
        print(f"{cache.split('/')[-1]:<34}{str(r.get('preset')):>10}"
              + "".join(_cell(r.get(k), targets.get(k)) for k in CHAR_KEYS))
    if args.char_only:
        return 0
    print()
    keys = list(TARGETS) + (["spearman_span", "early_pool_span"] if span else [])
    TARGETS.update(spearman_span=TARGETS["spearman"], early_pool_span=TARGETS["early_pool"])
    print(f"{'cache':<34}" + "".join(f"{k[:14]:>16}" for k in keys))
    for cache, r in rows.items():
        print(f"{cache.split('/')[-1]:<34}" + "".join(_cell(r.get(k), TARGETS[k]) for k in keys))
    return 0


if __name__ == "__main__":
    sys.exit(main())
