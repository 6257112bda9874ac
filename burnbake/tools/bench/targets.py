"""Issue 21's targets, each beside what this run measured: met, missed, or not measured.

A target names the measure in run_bench's results it reads (a function of the results dict,
None where this run did not measure it), how it compares and the bound. `--json` carries the
same rows under "targets".
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable


def _get(r: dict, *path):
    for key in path:
        if r is None:
            return None
        if isinstance(key, int):
            r = r[key] if isinstance(r, list) and len(r) > key else None
        else:
            r = r.get(key) if isinstance(r, dict) else None
    return r


def _kernel(r: dict, suffix: str, key: str):
    for k in r.get("kernels") or []:
        if k["case"].startswith("sphere") and k["case"].endswith(suffix):
            return k[key]
    return None


def _per(r: dict, section: str, seconds: str, count: str, scale: float = 1.0):
    s = r.get(section)
    if not s or not s.get(count):
        return None
    return s[seconds] / s[count] * scale


@dataclass(frozen=True)
class Target:
    key: str
    what: str
    at_least: bool  # True: measure >= bound; False: measure <= bound
    bound: float
    unit: str
    measure: Callable[[dict], float | None]

    def row(self, r: dict) -> dict:
        value = self.measure(r)
        met = None if value is None else (value >= self.bound if self.at_least
                                          else value <= self.bound)
        return {"key": self.key, "what": self.what, "target": f"{'>=' if self.at_least else '<='} "
                f"{_value(self.bound, self.unit)} {self.unit}", "bound": self.bound,
                "at_least": self.at_least,
                "unit": self.unit, "measure": value, "met": met}


TARGETS = (
    Target("scene_bake_steps_per_s", "the paper's scene in a real 240-frame bake, default threads",
           True, 2500.0, "steps/s", lambda r: _get(r, "scene_bake", "steps_per_s")),
    Target("bake_vs_replay", "100K-vertex bake / writing its own samples alone", False, 1.5, "x",
           lambda r: _get(r, "bake", "vs_write")),
    Target("frame_ms_100k", "frame outputs of the 100K-vertex bake", False, 8.0, "ms/frame",
           lambda r: _per(r, "bake", "frame_s", "frames", 1e3)),
    Target("step_ms_100k", "the 100K-vertex bake's step, mean over the bake", False, 4.0, "ms",
           lambda r: _per(r, "bake", "simulate_s", "steps", 1e3)),
    Target("updates_per_s_1m", "the 1M-vertex sphere's step mid-bake", True, 50e6,
           "vertex updates/s", lambda r: _kernel(r, "M mid-bake", "vertex_updates_per_s")),
    Target("warm_1_frame_s", "warm 1-frame bake of the bunny, wall", False, 1.2, "s",
           lambda r: _get(r, "warm", "warm_s")),
    Target("help_s", "burnbake --help, wall", False, 0.1, "s",
           lambda r: _get(r, "help", "help_s")),
    Target("first_compile_s", "first bake on a new install (empty numba cache), wall", False, 20.0,
           "s", lambda r: _get(r, "cold", "wall_s")),
    Target("prepare_100k_s", "preparation of the 100K-vertex mesh (warm kernels)", False, 1.0, "s",
           lambda r: _get(r, "bake", "prepare_s")),
    Target("preview_exr_fps", "whole preview of the bunny to EXR at 512x512", True, 30.0,
           "frames/s", lambda r: _get(r, "preview", "exr_fps")),
)


def target_rows(r: dict) -> list[dict]:
    """Every target's row for results ``r`` (run_bench's dict)."""
    return [t.row(r) for t in TARGETS]


def _value(v: float, unit: str) -> str:
    if unit == "vertex updates/s":
        return f"{v / 1e6:,.1f} M"
    if v == int(v):
        return f"{v:,.0f}"
    return f"{v:,.0f}" if abs(v) >= 100 else f"{v:.3g}" if abs(v) < 1 else f"{v:.2f}"


def targets_table(rows: list[dict]) -> list[str]:
    """The rows as the table `burnbake bench` ends with."""
    lines = ["", "targets (issue 21)",
             f"{'target':<62}{'bound':>22}{'measured':>12}  result"]
    for t in rows:
        got = "-" if t["measure"] is None else _value(t["measure"], t["unit"])
        verdict = "not measured" if t["met"] is None else ("met" if t["met"] else "MISSED")
        lines.append(f"{t['what']:<62}{t['target']:>22}{got:>12}  {verdict}")
    return lines
